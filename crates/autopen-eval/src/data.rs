//! Where the real handwriting data lives (`../shared/data` beside the repository, or
//! `$AUTOPEN_DATA`), for tests, benchmarks and examples.

use std::path::PathBuf;

/// The environment variable that overrides the data location.
pub const DATA_ENV: &str = "AUTOPEN_DATA";

/// The shared data folder, if it exists: `$AUTOPEN_DATA`, else `../shared/data` relative to
/// the repository root.
pub fn shared_data_dir() -> Option<PathBuf> {
    let candidate = match std::env::var_os(DATA_ENV) {
        Some(v) => PathBuf::from(v),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    candidate.join("unipen").is_dir().then_some(candidate)
}

/// The data folder for a test: `Some(dir)` when present; `None` (after printing why) when
/// absent outside CI. Panics when absent and `CI` is set, since CI must test on real data.
pub fn for_test(test: &str) -> Option<PathBuf> {
    match shared_data_dir() {
        Some(d) => Some(d),
        None if std::env::var_os("CI").is_some() => panic!(
            "{test}: the real handwriting data is missing (set {DATA_ENV} or put shared/data beside the repository); CI requires it"
        ),
        None => {
            eprintln!("skipping {test}: real handwriting data not found (set {DATA_ENV})");
            None
        }
    }
}

/// A style trained on one writer of the shared UNIPEN data, for a test (`None`, after
/// printing why, when the data is absent outside CI; see [`for_test`]). Tests of the
/// synthesis's mechanics use a fixed real writer (the joined kai writer `scoh`, say)
/// rather than a built-in hand, which may be rebuilt from another writer.
pub fn trained_for_test(test: &str, writer: &str) -> Option<autopen::style::Style> {
    let data = for_test(test)?;
    let opts = autopen::ink::read::ReadOptions {
        writer: Some(writer.into()),
        ..Default::default()
    };
    let ink = autopen::ink::read::read_paths(&[data.join("unipen/data")], &opts)
        .unwrap_or_else(|e| panic!("{test}: the shared data does not read: {e}"));
    Some(
        autopen::style::train::train(&ink.inks, &Default::default())
            .unwrap_or_else(|e| panic!("{test}: {writer} does not train: {e}")),
    )
}
