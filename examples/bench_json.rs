//! Benchmark: write 100,000 characters (not counting spaces) with the built-in cursive
//! hand, the way `autopen write` does (pages streamed out one at a time), encoded as the
//! native JSON ink and as SVG; prints the median of several runs of each, with and
//! without synthesis, and the bytes written. Target (issue 24): JSON at least as fast as
//! SVG (before the compact writer: JSON 3.1 s, SVG 1.1 s for the whole write).
//! `cargo run --release --example bench_json [RUNS]`.

use autopen::ink::Ink;
use autopen::render::{Format, RenderOptions, encode};
use autopen::style::builtin;
use autopen::synth::page::{Margins, MissingPolicy, PageOptions, PageProgress};
use autopen::synth::{WriteOptions, write_into};
use std::time::{Duration, Instant};

const PARAGRAPH: &str = "It was a bright cold day in April, and the garden behind the old house was full of \
light. She wrote to her brother about the roses, the long walks by the river and the small \
things of every day, as she had done each week for many years.";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// How a page is encoded: one of the writers `autopen write` uses, or the JSON writer
/// before the compact one (serde_json, pretty-printed, full precision), for comparison.
#[derive(Clone, Copy)]
enum Encoding {
    Native(Format),
    PrettyJson,
}

/// One full write: (total seconds, seconds spent encoding, bytes).
fn run(
    text: &str,
    style: &autopen::style::Style,
    opts: &WriteOptions,
    encoding: Encoding,
) -> Result<(f64, f64, usize), Box<dyn std::error::Error>> {
    let render = RenderOptions::default();
    let (mut bytes, mut encoding_time) = (0, Duration::ZERO);
    let t = Instant::now();
    write_into(text, style, None, opts, &mut |p: Ink, _: PageProgress| {
        let e = Instant::now();
        bytes += match encoding {
            Encoding::Native(format) => std::hint::black_box(encode(&p, format, &render)?).len(),
            Encoding::PrettyJson => std::hint::black_box(
                serde_json::to_string_pretty(&p)
                    .map_err(|e| autopen::Error::Invalid(e.to_string()))?,
            )
            .len(),
        };
        encoding_time += e.elapsed();
        Ok(())
    })?;
    Ok((
        t.elapsed().as_secs_f64(),
        encoding_time.as_secs_f64(),
        bytes,
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5)
        .max(1);
    let mut text = String::new();
    while text.chars().filter(|c| !c.is_whitespace()).count() < 100_000 {
        text.push_str(PARAGRAPH);
        text.push_str("\n\n");
    }
    let chars = text.chars().filter(|c| !c.is_whitespace()).count();
    let opts = WriteOptions {
        seed: 1,
        page: PageOptions {
            paper: autopen::machine::paper::parse("a5")?,
            margins: Margins::uniform(15.0),
            missing: MissingPolicy::Skip,
            ..PageOptions::default()
        },
    };
    let style = builtin::load("cursive")?;
    println!("{chars} characters, cursive, A5:");
    println!("| format | whole write s (median of {runs}) | MB | chars/s |");
    println!("| --- | --- | --- | --- |");
    for (name, encoding) in [
        ("JSON", Encoding::Native(Format::Json)),
        ("SVG", Encoding::Native(Format::Svg)),
        ("JSON before (pretty, full precision)", Encoding::PrettyJson),
    ] {
        let (mut total, mut bytes) = (Vec::new(), 0);
        for _ in 0..runs {
            let (t, _, b) = run(&text, &style, &opts, encoding)?;
            total.push(t);
            bytes = b;
        }
        let t = median(total);
        println!(
            "| {name} | {t:.2} | {:.1} | {:.0} |",
            bytes as f64 / 1e6,
            chars as f64 / t
        );
    }
    encoding_only(&text, &style, &opts, runs.max(5) * 2)?;
    println!("target: JSON no slower than SVG");
    Ok(())
}

/// Encoding alone, on the same synthesized pages, JSON and SVG alternating round by round
/// so that a busy machine slows both alike: medians and their ratio.
fn encoding_only(
    text: &str,
    style: &autopen::style::Style,
    opts: &WriteOptions,
    rounds: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut pages = Vec::new();
    write_into(text, style, None, opts, &mut |p: Ink, _: PageProgress| {
        pages.push(p);
        Ok(())
    })?;
    let render = RenderOptions::default();
    let (mut json, mut svg) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        for (format, times) in [(Format::Json, &mut json), (Format::Svg, &mut svg)] {
            let t = Instant::now();
            for page in &pages {
                std::hint::black_box(encode(page, format, &render)?);
            }
            times.push(t.elapsed().as_secs_f64());
        }
    }
    let (j, s) = (median(json), median(svg));
    println!(
        "encoding only, {} pages, median of {rounds} alternating rounds: JSON {j:.3} s, SVG {s:.3} s, JSON/SVG {:.3}",
        pages.len(),
        j / s
    );
    Ok(())
}
