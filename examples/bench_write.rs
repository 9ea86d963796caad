//! Benchmark: synthesize 10,000 characters of text (several pages) with each built-in hand,
//! in release, and write them as SVG the way `autopen write` does (pages streamed out one
//! at a time); prints medians of several runs and characters per second. Targets: 10,000
//! characters in under 1 s (the paper: 769 characters in 190 s), and at least 50,000
//! characters per second (issue 16). `cargo run --release --example bench_write [RUNS]`.

use autopen::ink::Ink;
use autopen::render::RenderOptions;
use autopen::style::builtin;
use autopen::synth::page::{Margins, MissingPolicy, PageOptions, PageProgress};
use autopen::synth::{WriteOptions, write_into};
use std::time::Instant;

const PARAGRAPH: &str = "It was a bright cold day in April, and the garden behind the old house was full of \
light. She wrote to her brother about the roses, the long walks by the river and the small \
things of every day, as she had done each week for many years.";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7)
        .max(1);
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
    let render = RenderOptions::default();
    println!("{chars} characters (not counting spaces) on A4, median of {runs} runs:");
    println!("| hand | synthesis ms | chars/s | + SVG ms | chars/s |");
    println!("| --- | --- | --- | --- | --- |");
    for name in builtin::names() {
        let style = builtin::load(name)?;
        let (mut synth, mut svg) = (Vec::new(), Vec::new());
        let mut pages = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let mut count = 0;
            write_into(
                &text,
                &style,
                None,
                &opts,
                &mut |p: Ink, _: PageProgress| {
                    count += 1;
                    std::hint::black_box(p);
                    Ok(())
                },
            )?;
            synth.push(t.elapsed().as_secs_f64());
            pages = count;
            let t = Instant::now();
            let mut bytes = 0;
            write_into(
                &text,
                &style,
                None,
                &opts,
                &mut |p: Ink, _: PageProgress| {
                    bytes += autopen::render::svg::to_string(&p, &render).len();
                    Ok(())
                },
            )?;
            std::hint::black_box(bytes);
            svg.push(t.elapsed().as_secs_f64());
        }
        let (s, e) = (median(synth), median(svg));
        println!(
            "| {name} ({pages} pages) | {:.0} | {:.0} | {:.0} | {:.0} |",
            1e3 * s,
            chars as f64 / s,
            1e3 * e,
            chars as f64 / e
        );
    }
    println!("targets: < 1000 ms, >= 50000 chars/s; paper: 769 characters in 190 s");
    Ok(())
}
