//! `autopen coverage`: which letter pairs a text covers, against the committed pair table;
//! and `--build-table` to rebuild that table from a corpus.

use autopen::pairs::PairTable;
use std::path::PathBuf;

/// Arguments of `autopen coverage`.
#[derive(Debug, clap::Args)]
pub struct CoverageArgs {
    /// The text to analyse (with `--build-table`: the corpus to count).
    pub text: PathBuf,
    /// Pair table to compare against (default: the committed English table).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Instead of reporting coverage, count the pairs of TEXT and write a table to `-o`.
    #[arg(long, requires = "output")]
    pub build_table: bool,
    /// Output table file for `--build-table`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Provenance line written at the top of a built table.
    #[arg(long, default_value = "pair counts of a corpus")]
    pub provenance: String,
    /// How many missing pairs to list.
    #[arg(long, default_value_t = 20)]
    pub show_missing: usize,
}

/// Run `autopen coverage`.
pub fn run(a: &CoverageArgs) -> autopen::Result<()> {
    let text = autopen::error::read_text(&a.text)?;
    if a.build_table {
        let out = a
            .output
            .as_ref()
            .ok_or_else(|| autopen::Error::Invalid("--build-table needs -o FILE".into()))?;
        let t = PairTable::from_text(&text, a.provenance.clone());
        autopen::error::write_file(out, t.to_tsv())?;
        println!(
            "{}: {} distinct pairs, {} pair occurrences",
            out.display(),
            t.ranked().len(),
            t.total()
        );
        return Ok(());
    }
    let table = match &a.table {
        Some(p) => PairTable::read(p)?,
        None => PairTable::default_table()?,
    };
    let c = table.coverage(&text);
    println!(
        "{}: {} of {} pairs covered, {:.1}% of pair frequency (table: {})",
        a.text.display(),
        c.covered.len(),
        c.covered.len() + c.missing.len(),
        100.0 * c.share,
        table.provenance
    );
    let total = table.total().max(1) as f64;
    if !c.missing.is_empty() {
        println!("most frequent missing pairs:");
        for (p, n) in c.missing.iter().take(a.show_missing) {
            println!("  {p}  {:.3}%", 100.0 * *n as f64 / total);
        }
    }
    Ok(())
}
