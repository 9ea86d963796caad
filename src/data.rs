//! Where the real handwriting data lives (`../shared/data` beside the repository, or
//! `$AUTOPEN_DATA`), for tests, benchmarks and examples.

use std::path::PathBuf;

/// The environment variable that overrides the data location.
pub const DATA_ENV: &str = "AUTOPEN_DATA";

/// The shared data folder, if it exists: `$AUTOPEN_DATA`, else `../shared/data` relative to
/// the crate root.
pub fn shared_data_dir() -> Option<PathBuf> {
    let candidate = match std::env::var_os(DATA_ENV) {
        Some(v) => PathBuf::from(v),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"),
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
