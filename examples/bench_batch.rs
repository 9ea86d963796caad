//! Benchmark (issue 17, item 5): a 300-row mail merge — a letter of about 400 characters
//! on A5 and a C6 envelope per row, SVG, G-code for grbl-servo with each sheet's plot time
//! estimated, the manifest and the contact sheets — run the way `autopen batch` runs it.
//! Prints the CPU time per row (target: under 50 ms of autopen CPU per letter) and the wall
//! time, medians of several runs, and where the CPU goes (writing and SVG alone, then with
//! G-code). `cargo run --release --example bench_batch [ROWS] [RUNS]`.

use clap::Parser;
use std::time::Instant;

const LETTER: &str = "Dear {name},\n\nthank you so much for your kind letter about {topic}. It \
was lovely to hear from you, and I have been meaning to write back for weeks. The spring has \
been busy here: the garden is full of tulips, the children are growing fast, and we finally \
painted the kitchen door a cheerful blue.\n\nI hope we can meet again soon. Do give my best \
wishes to everyone at home.\n\nWith warm regards,\nJo\n";

const FIRST: [&str; 8] = [
    "Ada", "Alan", "Grace", "Mary", "Charles", "Edsger", "Barbara", "Donald",
];
const LAST: [&str; 8] = [
    "Lovelace",
    "Turing",
    "Hopper",
    "Somerville",
    "Babbage",
    "Dijkstra",
    "Liskov",
    "Knuth",
];
const TOWNS: [&str; 6] = ["Bath", "York", "Leeds", "Oxford", "Bristol", "Norwich"];
const TOPICS: [&str; 4] = ["the garden", "your visit", "the book", "the concert"];

/// Seconds of CPU this process has used (user + system), from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // the fields after the command name (which is in parentheses and may hold spaces)
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name
    (ticks(11) + ticks(12)) / 100.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn recipients(rows: usize) -> String {
    let mut csv = String::from("name,address,topic\n");
    for i in 0..rows {
        csv.push_str(&format!(
            "{} {},\"{} Mill Lane\n{}\",{}\n",
            FIRST[i % 8],
            LAST[(i / 8) % 8],
            i % 97 + 1,
            TOWNS[i % 6],
            TOPICS[i % 4]
        ));
    }
    csv
}

/// One run of `autopen batch` in-process: (CPU seconds, wall seconds).
fn run(dir: &std::path::Path, k: usize, gcode: bool) -> Result<(f64, f64), autopen::Error> {
    let out = dir.join(format!("out-{k}-{gcode}"));
    let mut args: Vec<String> = [
        "autopen",
        "batch",
        "letter.txt",
        "people.csv",
        "-o",
        out.to_str().unwrap_or("out"),
        "--envelope",
        "c6",
        "--return-address",
        "Jo Writer, 3 Lane, Bath",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if gcode {
        args.push("--gcode".into());
    }
    let cli = autopen_cli::cli::Cli::parse_from(args);
    let (c0, t0) = (cpu_seconds(), Instant::now());
    autopen_cli::cli::run(cli)?;
    let r = (cpu_seconds() - c0, t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&out);
    Ok(r)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut a = std::env::args().skip(1);
    let rows: usize = a.next().and_then(|s| s.parse().ok()).unwrap_or(300).max(1);
    let runs: usize = a.next().and_then(|s| s.parse().ok()).unwrap_or(3).max(1);
    let dir = tempfile::tempdir()?;
    std::fs::write(dir.path().join("letter.txt"), LETTER)?;
    std::fs::write(dir.path().join("people.csv"), recipients(rows))?;
    std::env::set_current_dir(dir.path())?;
    for gcode in [false, true] {
        let mut cpu = Vec::new();
        let mut wall = Vec::new();
        for k in 0..runs {
            let (c, w) = run(dir.path(), k, gcode)?;
            cpu.push(c);
            wall.push(w);
        }
        let (c, w) = (median(cpu), median(wall));
        println!(
            "{rows} rows, letter + C6 envelope, SVG{}: CPU {c:.2} s = {:.1} ms per row, wall {w:.2} s (median of {runs})",
            if gcode {
                " + G-code + plot-time estimates"
            } else {
                ""
            },
            1000.0 * c / rows as f64
        );
    }
    println!("target: under 50 ms of autopen CPU per letter (with G-code)");
    Ok(())
}
