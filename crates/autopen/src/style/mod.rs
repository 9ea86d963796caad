//! Styles: what autopen learns from a writer's samples, and the `autopen-style` file.
//!
//! A [`Style`] holds a morphable model per character (with allographs), the writer's start and
//! finish groups and cursive probabilities, the learned joining trajectories with the shape
//! parameters that preceded them, and the layout statistics. It is trained by [`train::train`]
//! from `Ink` and saved as versioned JSON that round-trips exactly.

pub mod borrow;
pub mod builtin;
pub mod check;
pub mod clean;
pub mod compose;
pub mod drawn;
pub mod joins;
pub mod layout;
pub mod letters;
pub mod lines;
pub mod marks;
pub mod model;
pub mod pca;
pub mod punct;
pub mod samples;
pub mod shape_context;
pub mod spread;
pub mod summary;
pub mod train;

use crate::error::{Error, Result};
use joins::{Cursive, JoinSample};
use layout::Layout;
use model::Variant;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The `format` field of a style file.
pub const FORMAT: &str = "autopen-style";
/// The version this build reads and writes.
pub const VERSION: u32 = 1;

/// Where (part of) a style's data came from, for credit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// The writer.
    pub writer: String,
    /// Dataset and files.
    pub dataset: String,
    /// License of the data.
    pub license: String,
    /// Which characters of the style came from this writer.
    pub characters: String,
}

/// The model of one character: its allographs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CharModel {
    /// The variants, most frequent first.
    pub variants: Vec<Variant>,
    /// The writer whose samples it was built from.
    pub source: String,
    /// For a character this style's writer never wrote: the hand it was borrowed from and
    /// how it was fitted to this one ([`borrow`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub borrowed: Option<borrow::Borrowing>,
    /// For a character composed from the style's own glyphs (a letter with a diacritic, a
    /// typographic mark): what it was composed of ([`compose`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub composed: Option<compose::Composition>,
}

impl CharModel {
    /// Training instances over all variants.
    pub fn count(&self) -> usize {
        self.variants.iter().map(|v| v.count).sum()
    }

    /// True for a character of the writer's own hand: neither borrowed from another hand
    /// nor composed from the style's glyphs. Only such letters are joined to their
    /// neighbours (the writer's joins were learned between their own letters).
    pub fn is_own(&self) -> bool {
        self.borrowed.is_none() && self.composed.is_none()
    }
}

/// A learned handwriting style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Style {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`] for files this build writes (a file without one is read as the
    /// current version: early files had none).
    #[serde(default = "current_version")]
    pub version: u32,
    /// A short name for the style.
    pub name: String,
    /// The writer whose hand this is.
    pub writer: String,
    /// Where the data came from and under which license.
    pub sources: Vec<Source>,
    /// Per-character models, keyed by the character.
    pub chars: BTreeMap<String, CharModel>,
    /// Groups and cursive probabilities.
    pub cursive: Cursive,
    /// Learned joins per pair ("th"), in the order they were seen.
    pub joins: BTreeMap<String, Vec<JoinSample>>,
    /// Layout statistics.
    pub layout: Layout,
    /// How the style was trained (options and counts), for the summary.
    pub training: train::TrainingRecord,
    /// How much of a chosen sample's own shape a new letter keeps (the weight of the
    /// writer's instance in Eq. 6's α): faithfulness against legibility. A trained style
    /// imitates its writer ([`IMITATE_INSTANCE_WEIGHT`]: 0.7 brings every shared writer's
    /// letters to a realism AUC under 0.60 over seeds: jhkim 0.56–0.59, where 0.5 left him at
    /// 0.58–0.60); a style without it, as the built-in
    /// hands, reads well ([`crate::synth::glyph::INSTANCE_WEIGHT`], 0.2: smoother letters
    /// that lose the printed hand no legibility).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance_weight: Option<f64>,
    /// The joins by the start group of their second letter, built on first use: synthesis
    /// looks for joins like a pair's at every pair without joins of its own. Not saved; a
    /// clone starts empty (so a copy whose joins are changed indexes them anew).
    #[serde(skip)]
    pub join_index: JoinIndex,
}

/// For each start group, the pairs whose second letter starts in it: (first letter, its
/// finish group, the pair's key in [`Style::joins`]), in key order.
pub type JoinsByStart = std::collections::HashMap<u8, Vec<(char, Option<u8>, String)>>;

/// The instance weight of a trained style: it imitates its writer (see
/// [`Style::instance_weight`]).
pub const IMITATE_INSTANCE_WEIGHT: f64 = 0.7;

/// The lazily built [`JoinsByStart`] of a style; all indexes compare equal.
#[derive(Debug, Default)]
pub struct JoinIndex(std::sync::OnceLock<JoinsByStart>);

impl Clone for JoinIndex {
    fn clone(&self) -> Self {
        JoinIndex::default()
    }
}

impl PartialEq for JoinIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Serde default of [`Style::version`].
fn current_version() -> u32 {
    VERSION
}

impl Style {
    /// A style with no characters, the default layout and no joins: the frame for
    /// characters modelled from elsewhere ([`drawn::DrawnGlyphs::to_style`]).
    pub fn empty(name: &str, writer: &str) -> Style {
        Style {
            format: FORMAT.to_string(),
            version: VERSION,
            name: name.to_string(),
            writer: writer.to_string(),
            sources: Vec::new(),
            chars: BTreeMap::new(),
            cursive: Cursive::default(),
            joins: BTreeMap::new(),
            layout: layout::measure(&samples::Samples::default()),
            training: train::TrainingRecord::default(),
            join_index: JoinIndex::default(),
            instance_weight: None,
        }
    }

    /// [`JoinsByStart`] of this style's joins, built on first use.
    pub fn joins_by_start(&self) -> &JoinsByStart {
        self.join_index.0.get_or_init(|| {
            let mut index = JoinsByStart::new();
            for k in self.joins.keys() {
                let mut it = k.chars();
                let (Some(x), Some(y)) = (it.next(), it.next()) else {
                    continue;
                };
                if let Some(sy) = self.cursive.start(y) {
                    index
                        .entry(sy)
                        .or_default()
                        .push((x, self.cursive.finish(x), k.clone()));
                }
            }
            index
        })
    }

    /// The model of a character, if the style has it.
    pub fn char_model(&self, c: char) -> Option<&CharModel> {
        self.chars.get(&c.to_string())
    }

    /// True when the style can write `c`.
    pub fn has(&self, c: char) -> bool {
        self.char_model(c).is_some_and(|m| !m.variants.is_empty())
    }

    /// Serialize as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Parse a style from JSON; `file` names it in errors.
    pub fn from_json(text: &str, file: &Path) -> Result<Style> {
        #[derive(Deserialize)]
        struct Header {
            format: Option<String>,
            version: Option<u32>,
        }
        let json_err = |e: serde_json::Error| Error::parse(file, e.line(), e.to_string());
        let h: Header = serde_json::from_str(text).map_err(json_err)?;
        if h.format.as_deref() != Some(FORMAT) {
            return Err(Error::parse(file, 0, format!("not an {FORMAT} file")));
        }
        if let Some(v) = h.version
            && v != VERSION
        {
            return Err(Error::parse(
                file,
                0,
                format!("style version {v} is not supported (this autopen reads {VERSION})"),
            ));
        }
        let mut style: Style = serde_json::from_str(text).map_err(json_err)?;
        style.version = VERSION;
        check::check(&style).map_err(|m| Error::parse(file, 0, m))?;
        Ok(style)
    }

    /// Read a style file.
    pub fn load(path: &Path) -> Result<Style> {
        Style::from_json(&crate::error::read_text(path)?, path)
    }

    /// Write a style file.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::error::write_file(path, self.to_json())
    }
}
