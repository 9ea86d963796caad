//! Benchmark: synthesize 10,000 characters of text (several pages) with the built-in style,
//! in release; prints the median of several runs. Target: under 1 s (the paper: 769
//! characters in 190 s). `cargo run --release --example bench_write [RUNS]`.

use autopen::style::builtin;
use autopen::synth::page::{Margins, MissingPolicy, PageOptions};
use autopen::synth::{WriteOptions, write};
use std::time::Instant;

const PARAGRAPH: &str = "It was a bright cold day in April, and the garden behind the old house was full of \
light. She wrote to her brother about the roses, the long walks by the river and the small \
things of every day, as she had done each week for many years.";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    let style = builtin::style()?;
    let mut text = String::new();
    while text.chars().filter(|c| !c.is_whitespace()).count() < 10_000 {
        text.push_str(PARAGRAPH);
        text.push_str("\n\n");
    }
    let chars = text.chars().filter(|c| !c.is_whitespace()).count();
    let opts = WriteOptions {
        seed: 1,
        page: PageOptions {
            paper: autopen::machine::paper::parse("a4")?,
            margins: Margins::uniform(20.0),
            missing: MissingPolicy::Skip,
            ..PageOptions::default()
        },
    };
    let mut times = Vec::new();
    let mut pages = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let out = write(&text, &style, None, &opts)?;
        times.push(t.elapsed().as_secs_f64());
        pages = out.len();
        std::hint::black_box(out);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{chars} characters on {pages} A4 pages: median {:.1} ms over {runs} runs (min {:.1}, max {:.1}); target < 1000 ms; paper: 769 characters in 190 s",
        1e3 * times[runs / 2],
        1e3 * times[0],
        1e3 * times[runs - 1]
    );
    Ok(())
}
