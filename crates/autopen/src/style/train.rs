//! Training: from ink to a [`Style`].

use super::joins::{Cursive, JoinSample, PairCount, ZONES, group_index, pair_key, zone};
use super::layout::measure;
use super::model::{ModelOptions, Variant, VariantKey, build_variant, variant_key};
use super::samples::{Context, Instance, Samples, extract, median_of};
use super::spread;
use super::{CharModel, FORMAT, Source, Style, VERSION};
use crate::error::{Error, Result};
use crate::geom::Point;
use crate::geom::polyline::resample_count;
use crate::ink::{Hand, Ink};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which isolated sessions to learn letter forms from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HandChoice {
    /// Printed sessions only.
    Printed,
    /// Cursive sessions only.
    Cursive,
    /// Both, kept apart as allographs.
    #[default]
    Both,
}

/// Training settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Which isolated sessions to use.
    pub hand: HandChoice,
    /// Model building settings.
    pub model: ModelOptions,
    /// A name for the style (default: the writer's id).
    pub name: Option<String>,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            hand: HandChoice::Both,
            model: ModelOptions::default(),
            name: None,
        }
    }
}

/// What training saw, kept in the style for its summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    /// The settings used.
    pub hand: HandChoice,
    /// Fit tolerance used, in x-heights.
    pub fit_tolerance: f64,
    /// Variance share the PCA kept.
    pub variance_share: f64,
    /// Isolated character instances used.
    pub isolated: usize,
    /// Letters cut from words used.
    pub in_words: usize,
    /// Words used.
    pub words: usize,
    /// Adjacent letter pairs inside words.
    pub adjacent_pairs: usize,
    /// Of those, written joined.
    pub joined_pairs: usize,
    /// The samples left out of training, each with its place and the reason (a letter
    /// mis-cut from its word, an isolated character with a neighbour's stray stroke or far
    /// off its other instances).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub left_out: Vec<String>,
}

/// Longest stored joining trajectory, in points.
const LIGATURE_POINTS: usize = 12;

/// Train a style from ink (all of one writer).
pub fn train(inks: &[Ink], opts: &TrainOptions) -> Result<Style> {
    check_inks(inks)?;
    let mut samples = extract(inks);
    // Only isolated instances are filtered, and extraction lists all word letters before any
    // isolated character, so the words' instance indices stay valid.
    samples.instances.retain(|i| {
        !matches!(
            (opts.hand, i.context),
            (HandChoice::Printed, Context::Isolated(Some(Hand::Cursive)))
                | (HandChoice::Cursive, Context::Isolated(Some(Hand::Printed)))
        )
    });
    if samples.instances.is_empty() {
        return Err(Error::Invalid(
            "no labelled characters found in the training ink (are the segment labels there?)"
                .into(),
        ));
    }
    let (mut chars, placement) = build_models(&samples, &opts.model)?;
    // Before the joins are learned: their β then have the lent modes' coordinates too.
    let spread =
        spread::measure(chars.values().flat_map(|m| &m.variants)).unwrap_or(spread::DEFAULT);
    for v in chars.values_mut().flat_map(|m| m.variants.iter_mut()) {
        if spread::lend(v, &spread) {
            quantize_variant(v);
        }
    }
    let cursive = learn_cursive(&samples);
    let joins = learn_joins(&samples, &chars, &placement);
    let layout = measure(&samples);
    let writer = majority_writer(inks);
    let sources = sources(inks, &chars);
    let record = TrainingRecord {
        hand: opts.hand,
        fit_tolerance: opts.model.fit_tolerance,
        variance_share: opts.model.variance_share,
        isolated: samples
            .instances
            .iter()
            .filter(|i| i.context != Context::Word)
            .count(),
        in_words: samples
            .instances
            .iter()
            .filter(|i| i.context == Context::Word)
            .count(),
        words: samples.words.len(),
        adjacent_pairs: samples.words.iter().map(|w| w.joined.len()).sum(),
        joined_pairs: samples
            .words
            .iter()
            .map(|w| w.joined.iter().filter(|j| **j).count())
            .sum(),
        left_out: samples.skipped.clone(),
    };
    Ok(Style {
        format: FORMAT.to_string(),
        version: VERSION,
        name: opts.name.clone().unwrap_or_else(|| writer.clone()),
        writer,
        sources,
        chars,
        cursive,
        joins,
        layout,
        training: record,
        join_index: Default::default(),
        instance_weight: Some(super::IMITATE_INSTANCE_WEIGHT),
    })
}

/// Refuse ink whose references or numbers are broken (the readers check what they read;
/// ink built in memory by a program gets the same guarantee here), naming its source.
fn check_inks(inks: &[Ink]) -> Result<()> {
    for (i, ink) in inks.iter().enumerate() {
        ink.check().map_err(|m| {
            let name = ink.source.clone().unwrap_or_else(|| format!("ink {i}"));
            Error::Invalid(format!("{name}: {m}"))
        })?;
    }
    Ok(())
}

/// Where each instance landed: (character, variant index, row in the variant's coords).
type Placement = Vec<Option<(char, usize, usize)>>;

/// Build every character's variants (in parallel over characters). A worker that panics
/// fails the whole training: a style silently missing the characters of that worker would
/// otherwise be written (and completed by borrowing) as if nothing had happened.
fn build_models(
    samples: &Samples,
    opts: &ModelOptions,
) -> Result<(BTreeMap<String, CharModel>, Placement)> {
    let mut by_char: BTreeMap<char, Vec<usize>> = BTreeMap::new();
    for (i, inst) in samples.instances.iter().enumerate() {
        by_char.entry(inst.ch).or_default().push(i);
    }
    let jobs: Vec<(char, Vec<usize>)> = by_char.into_iter().collect();
    let results = parallel_map(&jobs, |(c, idx)| {
        let (model, placed) = build_char(&samples.instances, idx, opts);
        (*c, model, placed)
    })
    .map_err(|(part, why)| {
        let names: String = jobs[part].iter().map(|(c, _)| *c).collect();
        Error::Invalid(format!(
            "training failed while modelling the characters `{names}`: {why} (a bug in autopen on this input: please report it)"
        ))
    })?;
    let mut chars = BTreeMap::new();
    let mut placement = vec![None; samples.instances.len()];
    for (c, model, placed) in results {
        for (inst, v, k) in placed {
            placement[inst] = Some((c, v, k));
        }
        chars.insert(c.to_string(), model);
    }
    Ok((chars, placement))
}

/// `work` applied to every job on up to 8 threads, results in job order. When a worker
/// panics, the error holds the range of jobs that worker had and the panic's message.
fn parallel_map<J: Sync, R: Send>(
    jobs: &[J],
    work: impl Fn(&J) -> R + Sync,
) -> std::result::Result<Vec<R>, (std::ops::Range<usize>, String)> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 8);
    let chunk = jobs.len().div_ceil(threads).max(1);
    let work = &work;
    let joined: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().map(work).collect::<Vec<R>>()))
            .collect();
        handles.into_iter().map(|h| h.join()).collect()
    });
    let mut out = Vec::with_capacity(jobs.len());
    for (k, r) in joined.into_iter().enumerate() {
        match r {
            Ok(part) => out.extend(part),
            Err(payload) => {
                let why = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a worker thread panicked".to_string());
                let from = k * chunk;
                return Err((from..(from + chunk).min(jobs.len()), why));
            }
        }
    }
    Ok(out)
}

/// Group a character's instances into variants and build each.
fn build_char(
    instances: &[Instance],
    idx: &[usize],
    opts: &ModelOptions,
) -> (CharModel, Vec<(usize, usize, usize)>) {
    let mut groups: BTreeMap<VariantKey, Vec<usize>> = BTreeMap::new();
    for &i in idx {
        groups
            .entry(variant_key(&instances[i]))
            .or_default()
            .push(i);
    }
    let mut groups: Vec<_> = groups.into_iter().collect();
    // Most frequent first (stable for ties: key order).
    groups.sort_by_key(|g| std::cmp::Reverse(g.1.len()));
    let mut variants: Vec<Variant> = Vec::with_capacity(groups.len());
    let mut placed = Vec::new();
    for (v, (_, members)) in groups.iter().enumerate() {
        let refs: Vec<&Instance> = members.iter().map(|&i| &instances[i]).collect();
        let mut variant = build_variant(&refs, opts);
        quantize_variant(&mut variant);
        variants.push(variant);
        for (k, &i) in members.iter().enumerate() {
            placed.push((i, v, k));
        }
    }
    let source = idx
        .first()
        .map(|&i| {
            instances[i]
                .origin
                .split(' ')
                .next()
                .unwrap_or("")
                .to_string()
        })
        .unwrap_or_default();
    (
        CharModel {
            variants,
            source,
            borrowed: None,
            composed: None,
        },
        placed,
    )
}

/// Round to 1e-6 style units: keeps files compact; the JSON round trip stays exact.
fn q(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn quantize_variant(v: &mut Variant) {
    for p in &mut v.reference {
        *p = Point::new(q(p.x), q(p.y));
    }
    v.mean.iter_mut().for_each(|x| *x = q(*x));
    v.modes.iter_mut().flatten().for_each(|x| *x = q(*x));
    v.variances
        .iter_mut()
        .for_each(|x| *x = (*x * 1e9).round() / 1e9);
    v.coords.iter_mut().flatten().for_each(|x| *x = q(*x));
    v.explained = q(v.explained);
    v.fit_rms = q(v.fit_rms);
}

/// Start/finish groups and join counts.
fn learn_cursive(samples: &Samples) -> Cursive {
    let mut starts: BTreeMap<char, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    let mut finishes: BTreeMap<char, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    // Prefer the letters' behaviour inside words, where joins happen.
    let has_word: std::collections::BTreeSet<char> = samples
        .instances
        .iter()
        .filter(|i| i.context == Context::Word)
        .map(|i| i.ch)
        .collect();
    for inst in &samples.instances {
        if has_word.contains(&inst.ch) && inst.context != Context::Word {
            continue;
        }
        let s = starts.entry(inst.ch).or_default();
        s.0.push(inst.start.x);
        s.1.push(inst.start.y);
        let f = finishes.entry(inst.ch).or_default();
        f.0.push(inst.finish.x);
        f.1.push(inst.finish.y);
    }
    let groups_of = |m: BTreeMap<char, (Vec<f64>, Vec<f64>)>| -> BTreeMap<String, u8> {
        m.into_iter()
            .map(|(c, (xs, ys))| {
                (
                    c.to_string(),
                    zone(Point::new(median_of(xs), median_of(ys))),
                )
            })
            .collect()
    };
    let start_group = groups_of(starts);
    let finish_group = groups_of(finishes);
    let mut pairs: BTreeMap<String, PairCount> = BTreeMap::new();
    let mut groups = vec![PairCount::default(); ZONES * ZONES];
    let mut overall = PairCount::default();
    for w in &samples.words {
        for (p, &joined) in w.joined.iter().enumerate() {
            let (Some(a), Some(b)) = (w.letters[p], w.letters[p + 1]) else {
                continue;
            };
            let (ca, cb) = (samples.instances[a].ch, samples.instances[b].ch);
            pairs.entry(pair_key(ca, cb)).or_default().add(joined);
            overall.add(joined);
            if let (Some(f), Some(s)) = (
                finish_group.get(&ca.to_string()),
                start_group.get(&cb.to_string()),
            ) {
                groups[group_index(*f, *s)].add(joined);
            }
        }
    }
    Cursive {
        start_group,
        finish_group,
        pairs,
        groups,
        overall,
    }
}

/// The joining trajectories and β parameters of every joined pair.
fn learn_joins(
    samples: &Samples,
    chars: &BTreeMap<String, CharModel>,
    placement: &Placement,
) -> BTreeMap<String, Vec<JoinSample>> {
    let mut joins: BTreeMap<String, Vec<JoinSample>> = BTreeMap::new();
    for w in &samples.words {
        for (p, lig) in w.ligatures.iter().enumerate() {
            let (Some(path), Some(a), Some(b)) = (lig, w.letters[p], w.letters[p + 1]) else {
                continue;
            };
            let Some((ca, v, k)) = placement[a] else {
                continue;
            };
            let cb = samples.instances[b].ch;
            let beta = chars
                .get(&ca.to_string())
                .and_then(|m| m.variants.get(v))
                .and_then(|var| var.coords.get(k))
                .cloned()
                .unwrap_or_default();
            let n = path.len().clamp(2, LIGATURE_POINTS);
            let path: Vec<Point> = resample_count(path, n)
                .into_iter()
                .map(|p| Point::new(q(p.x), q(p.y)))
                .collect();
            joins.entry(pair_key(ca, cb)).or_default().push(JoinSample {
                path,
                variant: v,
                beta,
                next_variant: placement[b].map(|(_, vb, _)| vb),
            });
        }
    }
    joins
}

fn majority_writer(inks: &[Ink]) -> String {
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for ink in inks {
        if let Some(w) = &ink.writer {
            *count.entry(w.as_str()).or_default() += 1;
        }
    }
    count
        .into_iter()
        .max_by_key(|(_, n)| *n)
        .map_or_else(|| "unknown".to_string(), |(w, _)| w.to_string())
}

/// Credit: one source entry per writer, naming the dataset files and the characters.
fn sources(inks: &[Ink], chars: &BTreeMap<String, CharModel>) -> Vec<Source> {
    let mut by_writer: BTreeMap<String, (Vec<String>, String)> = BTreeMap::new();
    for ink in inks {
        let w = ink.writer.clone().unwrap_or_else(|| "unknown".into());
        let e = by_writer.entry(w).or_default();
        if let Some(s) = &ink.source
            && !e.0.contains(s)
        {
            e.0.push(s.clone());
        }
        if let Some(l) = &ink.license {
            e.1 = l.clone();
        }
    }
    by_writer
        .into_iter()
        .map(|(writer, (files, license))| {
            let characters: String = chars
                .iter()
                .filter(|(_, m)| m.source == writer)
                .map(|(c, _)| c.as_str())
                .collect();
            Source {
                dataset: summarize_files(&files),
                license: if license.is_empty() {
                    "unknown".into()
                } else {
                    license
                },
                writer,
                characters,
            }
        })
        .collect()
}

fn summarize_files(files: &[String]) -> String {
    match files.len() {
        0 => "unknown".into(),
        1..=3 => files.join(", "),
        n => format!("{}, … ({n} files)", files[..2].join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_worker_is_an_error_naming_its_jobs() {
        let jobs: Vec<usize> = (0..20).collect();
        let ok = parallel_map(&jobs, |j| j * 2).unwrap();
        assert_eq!(ok, (0..20).map(|j| j * 2).collect::<Vec<_>>());
        let err = parallel_map(&jobs, |&j| {
            if j == 13 {
                panic!("boom at {j}");
            }
            j
        })
        .unwrap_err();
        assert!(err.0.contains(&13), "{err:?}");
        assert_eq!(err.1, "boom at 13");
    }
}
