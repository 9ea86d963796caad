//! How well transcript alignment finds the letters of tablet ink (issue 18): the shared
//! data whose letters were segmented by hand (ART writer08's words and lines, the kai
//! writers' words) is stripped to its transcript, aligned, and compared with the true
//! segments, per writer. Run with `cargo run --release --example bench_align`.

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::Ink;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen_eval::align::{Boundary, Scores, Unit, compare, strip};
use std::path::Path;
use std::time::Instant;

const KAI: [&str; 10] = [
    "hykim", "jhjung", "jhkim", "ktum", "scoh", "yklyu", "ykryu", "yslee", "jspark", "kclee",
];

fn read(data: &Path, writer: &str) -> autopen::Result<Vec<Ink>> {
    let opts = ReadOptions {
        writer: Some(writer.into()),
        ..ReadOptions::default()
    };
    Ok(read_paths(&[data.join("unipen/data")], &opts)?.inks)
}

/// Align the stripped inks (every word kept, to measure all of them) and compare.
fn measure(inks: &[Ink], unit: Unit) -> (Scores, f64) {
    let mut stripped: Vec<Ink> = inks.iter().map(|i| strip(i, unit)).collect();
    let opts = AlignOptions::default();
    let t = Instant::now();
    align_inks(&mut stripped, &opts);
    let secs = t.elapsed().as_secs_f64();
    let mut all = Scores::default();
    for (truth, found) in inks.iter().zip(&stripped) {
        all.add(&compare(truth, found, unit, 0.2));
    }
    (all, secs)
}

fn print(name: &str, s: &Scores, secs: f64) {
    println!(
        "{name:<18} strokes right {:5.1}% ({}/{})  boundaries {:5.1}% ({}/{})  precision {:.3} recall {:.3}  kept {}/{} words  {:.2} s",
        100.0 * s.stroke_accuracy(),
        s.strokes_right,
        s.strokes,
        100.0 * s.boundary_accuracy(),
        s.boundaries_right,
        s.boundaries,
        s.precision(),
        s.recall(),
        s.kept,
        s.words,
        secs
    );
}

/// The value at share `f` (0..1) of some values in order (NaN without any).
fn quantile(mut v: Vec<f64>, f: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * f).round() as usize]
}

/// Where the misplaced boundaries are (at pen lifts or inside joins) and how far off
/// (x-heights along the pen path), the tolerance that would take 90 % of all boundaries,
/// and the median length of the true ligature segments.
fn print_misses(s: &Scores) {
    let wrong: Vec<&Boundary> = s.boundary_list.iter().filter(|b| !b.right).collect();
    let lifts = wrong.iter().filter(|b| b.at_lift).count();
    let mut buckets = [0usize; 5];
    for b in &wrong {
        buckets[match b.error.map(f64::abs) {
            None => 4,
            Some(e) if e <= 0.5 => 0,
            Some(e) if e <= 1.0 => 1,
            Some(e) if e <= 2.0 => 2,
            Some(_) => 3,
        }] += 1;
    }
    let off = s.boundary_list.iter().map(|b| match b.error {
        _ if b.in_ligature => 0.0,
        Some(e) => e.abs(),
        None => f64::INFINITY,
    });
    let ligs = s
        .boundary_list
        .iter()
        .map(|b| b.ligature)
        .filter(|l| *l > 0.0);
    println!(
        "{:<18} wrong {}: {} at pen lifts, {} in joins; off 0.2-0.5 {}, 0.5-1 {}, 1-2 {}, >2 {}, missing {} x-heights; 90 % within {:.2}; median ligature {:.2}",
        "",
        wrong.len(),
        lifts,
        wrong.len() - lifts,
        buckets[0],
        buckets[1],
        buckets[2],
        buckets[3],
        buckets[4],
        quantile(off.collect(), 0.9),
        quantile(ligs.collect(), 0.5),
    );
}

/// The joins: boundaries right or on the true joining stroke, how long that stroke is
/// and where along it the annotators put the boundary, and the best any fixed rule
/// placing the cut along it would do.
fn print_joins(s: &Scores) {
    let joins: Vec<(f64, f64)> = s.boundary_list.iter().filter_map(|b| b.join).collect();
    let at: Vec<f64> = joins.iter().map(|j| j.1).collect();
    println!(
        "{:<18} right or on the true joining stroke {:5.1}%; {} joins, joining stroke {:.2} x-heights (median), true boundary along it at {:.2}/{:.2}/{:.2} (quartiles)",
        "",
        100.0 * s.join_accuracy(),
        joins.len(),
        quantile(joins.iter().map(|j| j.0).collect(), 0.5),
        quantile(at.clone(), 0.25),
        quantile(at.clone(), 0.5),
        quantile(at, 0.75)
    );
    println!(
        "{:<18} a fixed cut rule on the true joining stroke would get at best: {}",
        "",
        convention_ceiling(s)
    );
}

/// The best share of boundaries a cut placed by one fixed rule on the true joining
/// stroke would get right (at a fixed share of its length, or a fixed distance from its
/// start or its end), pen lifts counted right: how far the annotators' own placement
/// along joins allows the 0.2 x-height tolerance to be met by any consistent rule.
fn convention_ceiling(s: &Scores) -> String {
    let lifts = s.boundary_list.iter().filter(|b| b.join.is_none()).count();
    // Per join: its length and the window of positions counted right, from its start.
    let joins: Vec<(f64, f64, f64)> = s
        .boundary_list
        .iter()
        .filter_map(|b| {
            let (len, at) = b.join?;
            let t = at * len;
            Some((len, t - b.ligature.max(0.2), t + 0.2))
        })
        .collect();
    let total = s.boundary_list.len().max(1) as f64;
    let best = |place: &dyn Fn(f64, f64) -> f64| {
        (0..=40)
            .map(|k| {
                let g = k as f64 / 40.0;
                let hits = joins
                    .iter()
                    .filter(|(len, lo, hi)| (*lo..=*hi).contains(&place(g, *len)))
                    .count();
                ((lifts + hits) as f64 / total, g)
            })
            .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    };
    let share = best(&|g, len| g * len);
    let from_start = best(&|g, _| 2.0 * g);
    let from_end = best(&|g, len| len - 2.0 * g);
    format!(
        "{:.1}% at {:.2} of its length, {:.1}% at {:.2} x-heights from its start, {:.1}% at {:.2} from its end",
        100.0 * share.0,
        share.1,
        100.0 * from_start.0,
        2.0 * from_start.1,
        100.0 * from_end.0,
        2.0 * from_end.1
    )
}

const AGA: [&str; 9] = [
    "amywldrp", "crlmtchl", "dawnmrsh", "drdvlllb", "elsbthey", "jamesmor", "lzbthwht", "nikkshmn",
    "shrncrtr",
];

/// The ink with only the lines `keep` chooses (by their number).
fn with_lines(inks: &[Ink], keep: impl Fn(usize) -> bool) -> Vec<Ink> {
    inks.iter()
        .map(|i| {
            let mut i = i.clone();
            let lines = std::mem::take(&mut i.lines);
            i.lines = lines
                .into_iter()
                .enumerate()
                .filter(|(k, _)| keep(*k))
                .map(|x| x.1)
                .collect();
            i
        })
        .collect()
}

/// Align whatever lines the inks have and train; the style and the seconds it took.
fn train(mut inks: Vec<Ink>) -> autopen::Result<(autopen::style::Style, f64)> {
    let t = Instant::now();
    align_inks(&mut inks, &AlignOptions::default());
    let style = autopen::style::train::train(&inks, &Default::default())?;
    Ok((style, t.elapsed().as_secs_f64()))
}

/// Characters modelled from at least three instances.
fn well_modelled(s: &autopen::style::Style) -> usize {
    s.chars.values().filter(|m| m.count() >= 3).count()
}

/// What the lines add to each AT&T writer's grid (issue 18).
fn lines_add(data: &Path) -> autopen::Result<()> {
    println!(
        "\nAT&T writers: grid only / grid + even lines; word space and line angle learned from the even lines vs measured on the odd ones; time to align and train grid + all lines"
    );
    for w in AGA {
        let file = data.join(format!("unipen/data/2/aga/{w}.dat"));
        let lines_file = data.join(format!("unipen/data/8/aga/{w}.dat"));
        let inks = read_paths(&[file, lines_file], &ReadOptions::default())?.inks;
        let (grid, _) = train(with_lines(&inks, |_| false))?;
        let (half, _) = train(with_lines(&inks, |k| k % 2 == 0))?;
        let (held, _) = train(with_lines(&inks, |k| k % 2 == 1))?;
        let (_, secs) = train(inks.clone())?;
        let lines = inks.iter().map(|i| i.lines.len()).sum::<usize>();
        let (lh, lk) = (&half.layout, &held.layout);
        println!(
            "{w:<9} {lines} lines  ≥3 instances: {} -> {} chars  word space {:.2} vs {:.2} x-heights  line angle {:.2}° vs {:.2}°  {:.2} s",
            well_modelled(&grid),
            well_modelled(&half),
            lh.word_space.mean,
            lk.word_space.mean,
            lh.line_angle_deg.mean,
            lk.line_angle_deg.mean,
            secs
        );
    }
    Ok(())
}

fn main() -> autopen::Result<()> {
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let art = read(&data, "writer08")?;
    for (unit, name) in [
        (Unit::Words, "writer08 words"),
        (Unit::Lines, "writer08 lines"),
    ] {
        let (s, t) = measure(&art, unit);
        print(name, &s, t);
    }
    let mut total = Scores::default();
    for w in KAI {
        let inks = read(&data, w)?;
        let (s, t) = measure(&inks, Unit::Words);
        print(w, &s, t);
        print_misses(&s);
        print_joins(&s);
        total.add(&s);
    }
    print("kai (all)", &total, 0.0);
    print_misses(&total);
    print_joins(&total);
    lines_add(&data)
}
