//! The sample sheet's geometry: where the registration marks, the sheet-id code, the
//! isolated-character boxes and the word and paragraph lines are, in page millimetres
//! (origin top-left, y down). The same layout drives printing ([`super::sheet`]) and reading
//! ([`super::read`]), so a scan is cut exactly where the form was printed.

use crate::geom::{Point, Rect};

/// Version of this layout, printed in every page's id code. Change it whenever a position,
/// size or text below changes, so that an old printed form is not cut with a new layout.
pub const LAYOUT_VERSION: u8 = 2;

/// Side of a (filled, square) registration mark, mm.
pub const MARK_SIZE: f64 = 8.0;
/// Distance from each page edge to the centre of the nearest marks, mm.
pub const MARK_INSET: f64 = 12.0;
/// Number of cells of the sheet-id code.
pub const ID_BITS: usize = 16;
/// Side of one filled id cell, mm.
pub const ID_CELL: f64 = 3.0;
/// Pitch of the id cells, mm.
pub const ID_PITCH: f64 = 4.0;
/// x of the first id cell's centre, mm.
pub const ID_X0: f64 = 40.0;
/// Margin around a box or line that is cut with it, for writing that strays, mm.
pub const CUT_MARGIN: f64 = 1.4;

/// Left and right page margin of the content, mm.
const SIDE: f64 = 20.0;
/// Top of the content, mm.
const TOP: f64 = 28.0;
/// Bottom margin of the content, mm.
const BOTTOM: f64 = 22.0;
/// Character box size and pitch, mm.
const BOX_W: f64 = 14.0;
const BOX_H: f64 = 18.0;
const BOX_PITCH: f64 = 17.0;
/// Room above a box (or line) for its printed label, mm.
pub const LABEL_ROOM: f64 = 6.0;
/// Baseline and x-height line of a character box, below its top, mm.
const BOX_BASELINE: f64 = 12.0;
const BOX_XLINE: f64 = 8.0;
/// Baseline and x-height line of a word or paragraph writing line, below its top, mm.
const LINE_BASELINE: f64 = 9.0;
const LINE_XLINE: f64 = 5.0;

/// What changed between layout versions: the height of a writing line (room below its
/// baseline for descenders) and how dark the printed prompts are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Height of a word or paragraph writing line, mm.
    pub line_h: f64,
    /// Grey level of the printed labels and prompts (0 black – 1 white).
    pub label_grey: f64,
}

impl Geometry {
    /// The geometry of a layout version, `None` for a version this build does not know.
    ///
    /// Version 1 left 5 mm (and the 1.4 mm cut margin) below a line's baseline, and printed
    /// the next line's prompt in dark grey just under it: a writer's descenders of 6–7 mm
    /// ran into the prompt, and the prompt, read as ink, made the reader reject the line.
    /// Version 2 leaves 7 mm and prints prompts in a drop-out grey that binarization leaves
    /// out (lighter than [`super::read::ScanOptions::contrast`] of the paper), readable to the
    /// writer but never ink to the reader.
    pub fn of(version: u8) -> Option<Geometry> {
        match version {
            1 => Some(Self::V1),
            2 => Some(Self::V2),
            _ => None,
        }
    }

    /// The geometry of [`LAYOUT_VERSION`].
    pub fn current() -> Geometry {
        Self::V2
    }

    const V1: Geometry = Geometry {
        line_h: 14.0,
        label_grey: 0.3,
    };
    const V2: Geometry = Geometry {
        line_h: 16.0,
        label_grey: 0.7,
    };
}

/// How many times each isolated character is asked for.
pub const REPEATS: usize = 2;

/// The isolated characters, in the order of the boxes (each repeated [`REPEATS`] times).
pub const CHARACTERS: &str = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";

/// The words of the word lines: picked greedily from the pair table's corpus (words of at
/// least 30 occurrences, 3–8 letters, not names) to add the most pair frequency the paragraph
/// misses (see `config/pairs/README.md`).
pub const DEFAULT_WORDS: &[&str] = &[
    "raiment", "sitting", "redeem", "cannot", "younger", "precious", "first", "divide", "kingdoms",
    "trespass", "curtains", "ephod", "gave", "bullock", "gifts",
];

/// The paragraph (our own text), pre-broken into the lines the writer copies, one printed
/// line each.
pub const DEFAULT_PARAGRAPH: &[&str] = &[
    "Every morning my neighbour walks her small grey dog",
    "along the river, past the old mill where the",
    "children play. She says the light there is softer",
    "than anywhere else in town, and I believe her.",
    "Yesterday we stopped at the bakery on the corner and",
    "bought warm bread, a jar of honey and two pieces of",
    "cake. Then we sat upon a bench by the water and",
    "talked about our families, the people we knew, and",
    "the journey she took to Egypt and Africa long ago.",
    "The quick brown fox jumps over the lazy dog while a",
    "wizard quietly vexes the chumps at the back of the hall.",
];

/// How many words go on one word line.
const WORDS_PER_LINE: usize = 4;

/// Paper sizes the sheet is laid out for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Paper {
    /// ISO A4, 210 × 297 mm.
    A4,
    /// US Letter, 8.5 × 11 in.
    Letter,
}

impl Paper {
    /// Width and height, mm.
    pub fn size(self) -> (f64, f64) {
        match self {
            Paper::A4 => (210.0, 297.0),
            Paper::Letter => (215.9, 279.4),
        }
    }

    /// The bit that codes the paper in the sheet id.
    pub fn code(self) -> u8 {
        match self {
            Paper::A4 => 0,
            Paper::Letter => 1,
        }
    }

    /// The paper of a code bit.
    pub fn from_code(c: u8) -> Paper {
        if c == 0 { Paper::A4 } else { Paper::Letter }
    }
}

/// What a cell of the form asks the writer for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellKind {
    /// One isolated character in a box.
    Char,
    /// A line of separate words.
    Words,
    /// A line of the paragraph.
    Paragraph,
}

/// One place to write: a character box or a writing line.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Box or line.
    pub kind: CellKind,
    /// The text to write there (one character for a box).
    pub text: String,
    /// The writing area (the printed box, or the line's band), mm.
    pub rect: Rect,
    /// y of the printed baseline, mm.
    pub baseline: f64,
    /// y of the printed x-height line, mm.
    pub x_line: f64,
    /// Where the label (the text to copy) is printed: its left end on its baseline, mm.
    pub label_at: Point,
}

impl Cell {
    /// The region cut from a scan for this cell: the writing area plus [`CUT_MARGIN`].
    pub fn cut(&self) -> Rect {
        Rect {
            min: self.rect.min - Point::new(CUT_MARGIN, CUT_MARGIN),
            max: self.rect.max + Point::new(CUT_MARGIN, CUT_MARGIN),
        }
    }
}

/// One printed page.
#[derive(Clone, Debug, PartialEq)]
pub struct PageLayout {
    /// Paper.
    pub paper: Paper,
    /// Page number, 1-based.
    pub number: u8,
    /// Number of pages of the sheet.
    pub of: u8,
    /// The places to write on this page.
    pub cells: Vec<Cell>,
    /// The layout version it was laid out by.
    pub version: u8,
}

impl PageLayout {
    /// Width and height, mm.
    pub fn size(&self) -> (f64, f64) {
        self.paper.size()
    }

    /// Centres of the registration marks: top-left, top-right, bottom-right, bottom-left.
    pub fn marks(&self) -> [Point; 4] {
        mark_centres(self.paper)
    }

    /// The id code of this page.
    pub fn id(&self) -> SheetId {
        SheetId {
            version: self.version,
            paper: self.paper,
            page: self.number,
        }
    }

    /// Its version's geometry.
    pub fn geometry(&self) -> Geometry {
        Geometry::of(self.version).unwrap_or_else(Geometry::current)
    }
}

/// Centres of the four marks of a paper: top-left, top-right, bottom-right, bottom-left.
pub fn mark_centres(paper: Paper) -> [Point; 4] {
    let (w, h) = paper.size();
    [
        Point::new(MARK_INSET, MARK_INSET),
        Point::new(w - MARK_INSET, MARK_INSET),
        Point::new(w - MARK_INSET, h - MARK_INSET),
        Point::new(MARK_INSET, h - MARK_INSET),
    ]
}

/// Centre of id cell `i`, mm.
pub fn id_cell_centre(i: usize) -> Point {
    Point::new(ID_X0 + i as f64 * ID_PITCH, MARK_INSET)
}

/// What a page's id code says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SheetId {
    /// Layout version.
    pub version: u8,
    /// Paper.
    pub paper: Paper,
    /// Page number, 1-based (1–15).
    pub page: u8,
}

/// The fixed pattern at the start of the id code (tells a sheet from any other page).
const ID_MAGIC: [bool; 4] = [true, false, true, true];

impl SheetId {
    fn checksum(version: u8, paper: u8, page: u8) -> u8 {
        (version.wrapping_mul(3) ^ paper.wrapping_mul(5) ^ page.wrapping_mul(7) ^ 9) & 15
    }

    /// The code's cells (true = filled): magic 4 bits, version 3, paper 1, page 4, checksum 4.
    pub fn bits(&self) -> [bool; ID_BITS] {
        let mut b = [false; ID_BITS];
        b[..4].copy_from_slice(&ID_MAGIC);
        let put = |b: &mut [bool; ID_BITS], at: usize, n: usize, v: u8| {
            for k in 0..n {
                b[at + k] = (v >> (n - 1 - k)) & 1 == 1;
            }
        };
        put(&mut b, 4, 3, self.version);
        put(&mut b, 7, 1, self.paper.code());
        put(&mut b, 8, 4, self.page);
        put(
            &mut b,
            12,
            4,
            Self::checksum(self.version, self.paper.code(), self.page),
        );
        b
    }

    /// Decode cells read from an image; `None` when the magic or the checksum is wrong.
    pub fn from_bits(b: &[bool; ID_BITS]) -> Option<SheetId> {
        if b[..4] != ID_MAGIC {
            return None;
        }
        let get = |at: usize, n: usize| (0..n).fold(0u8, |v, k| (v << 1) | b[at + k] as u8);
        let (version, paper, page, sum) = (get(4, 3), get(7, 1), get(8, 4), get(12, 4));
        (sum == Self::checksum(version, paper, page) && page > 0).then_some(SheetId {
            version,
            paper: Paper::from_code(paper),
            page,
        })
    }
}

/// The whole form: every page.
#[derive(Clone, Debug, PartialEq)]
pub struct SheetLayout {
    /// Paper.
    pub paper: Paper,
    /// The pages in order.
    pub pages: Vec<PageLayout>,
}

/// Something to place: a row of boxes or one line.
enum Block {
    Boxes(Vec<char>),
    Line(CellKind, String),
}

impl SheetLayout {
    /// The default form (this layout version) on a paper.
    pub fn new(paper: Paper) -> Self {
        let words: Vec<String> = DEFAULT_WORDS
            .chunks(WORDS_PER_LINE)
            .map(|c| c.join("  "))
            .collect();
        let paragraph: Vec<String> = DEFAULT_PARAGRAPH.iter().map(|s| s.to_string()).collect();
        Self::with_texts(paper, &words, &paragraph)
    }

    /// A form with the standard boxes and the given word lines and paragraph lines.
    pub fn with_texts(paper: Paper, word_lines: &[String], paragraph: &[String]) -> Self {
        let chars: Vec<char> = (0..REPEATS).flat_map(|_| CHARACTERS.chars()).collect();
        Self::custom(paper, &chars, word_lines, paragraph)
    }

    /// The default form of an earlier (or this) layout version, as printed sheets of that
    /// version were laid out; `None` for a version this build does not know.
    pub fn of_version(paper: Paper, version: u8) -> Option<Self> {
        let words: Vec<String> = DEFAULT_WORDS
            .chunks(WORDS_PER_LINE)
            .map(|c| c.join("  "))
            .collect();
        let paragraph: Vec<String> = DEFAULT_PARAGRAPH.iter().map(|s| s.to_string()).collect();
        let chars: Vec<char> = (0..REPEATS).flat_map(|_| CHARACTERS.chars()).collect();
        Geometry::of(version)
            .map(|_| Self::custom_version(paper, version, &chars, &words, &paragraph))
    }

    /// A form of this layout version with any boxes (one per character of `boxes`, in
    /// order), word lines and paragraph lines: the same geometry as the default form, only
    /// the texts differ. A form printed this way is read back by passing it as
    /// [`super::read::ScanOptions::form`] (its page ids are those of the default form).
    pub fn custom(
        paper: Paper,
        boxes: &[char],
        word_lines: &[String],
        paragraph: &[String],
    ) -> Self {
        Self::custom_version(paper, LAYOUT_VERSION, boxes, word_lines, paragraph)
    }

    /// [`Self::custom`] in the geometry of layout `version` (the current one when unknown).
    fn custom_version(
        paper: Paper,
        version: u8,
        boxes: &[char],
        word_lines: &[String],
        paragraph: &[String],
    ) -> Self {
        let line_h = Geometry::of(version)
            .unwrap_or_else(Geometry::current)
            .line_h;
        let (w, h) = paper.size();
        let per_row = Self::boxes_per_row(paper);
        let chars = boxes;
        let mut blocks: Vec<Block> = chars
            .chunks(per_row)
            .map(|c| Block::Boxes(c.to_vec()))
            .collect();
        blocks.extend(
            word_lines
                .iter()
                .map(|l| Block::Line(CellKind::Words, l.clone())),
        );
        blocks.extend(
            paragraph
                .iter()
                .map(|l| Block::Line(CellKind::Paragraph, l.clone())),
        );
        let mut pages: Vec<Vec<Cell>> = vec![Vec::new()];
        let mut y = TOP;
        for b in blocks {
            let height = LABEL_ROOM
                + match b {
                    Block::Boxes(_) => BOX_H,
                    Block::Line(..) => line_h,
                };
            if y + height > h - BOTTOM {
                pages.push(Vec::new());
                y = TOP;
            }
            let top = y + LABEL_ROOM;
            let page = pages.last_mut().expect("pages is never empty");
            match b {
                Block::Boxes(cs) => {
                    for (i, c) in cs.into_iter().enumerate() {
                        let x = SIDE + i as f64 * BOX_PITCH;
                        page.push(Cell {
                            kind: CellKind::Char,
                            text: c.to_string(),
                            rect: Rect {
                                min: Point::new(x, top),
                                max: Point::new(x + BOX_W, top + BOX_H),
                            },
                            baseline: top + BOX_BASELINE,
                            x_line: top + BOX_XLINE,
                            label_at: Point::new(x + 0.5, top - 2.5),
                        });
                    }
                }
                Block::Line(kind, text) => page.push(Cell {
                    kind,
                    text,
                    rect: Rect {
                        min: Point::new(SIDE, top),
                        max: Point::new(w - SIDE, top + line_h),
                    },
                    baseline: top + LINE_BASELINE,
                    x_line: top + LINE_XLINE,
                    label_at: Point::new(SIDE + 0.5, top - 2.5),
                }),
            }
            y += height;
        }
        let of = pages.len() as u8;
        SheetLayout {
            paper,
            pages: pages
                .into_iter()
                .enumerate()
                .map(|(i, cells)| PageLayout {
                    paper,
                    number: i as u8 + 1,
                    of,
                    cells,
                    version,
                })
                .collect(),
        }
    }

    /// How many character boxes fit in one row on `paper`.
    pub fn boxes_per_row(paper: Paper) -> usize {
        let w = paper.size().0;
        (((w - 2.0 * SIDE + (BOX_PITCH - BOX_W)) / BOX_PITCH).floor() as usize).max(1)
    }

    /// Length of a word or paragraph line on `paper`, mm.
    pub fn line_length(paper: Paper) -> f64 {
        paper.size().0 - 2.0 * SIDE
    }

    /// The page with a given 1-based number.
    pub fn page(&self, number: u8) -> Option<&PageLayout> {
        self.pages.iter().find(|p| p.number == number)
    }

    /// All the text the form asks for outside the boxes (words and paragraph), for coverage.
    pub fn line_text(&self) -> String {
        let mut s = String::new();
        for c in self.pages.iter().flat_map(|p| &p.cells) {
            if c.kind != CellKind::Char {
                s.push_str(&c.text);
                s.push('\n');
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_round_trips_and_detects_errors() {
        for paper in [Paper::A4, Paper::Letter] {
            for page in 1..=15 {
                let id = SheetId {
                    version: LAYOUT_VERSION,
                    paper,
                    page,
                };
                let b = id.bits();
                assert_eq!(SheetId::from_bits(&b), Some(id));
                for k in 4..ID_BITS {
                    let mut bad = b;
                    bad[k] = !bad[k];
                    assert_ne!(SheetId::from_bits(&bad), Some(id), "flip {k}");
                }
            }
        }
    }

    #[test]
    fn default_texts_cover_ninety_percent_of_pair_frequency() {
        let table = crate::pairs::PairTable::default_table().unwrap();
        let l = SheetLayout::new(Paper::A4);
        let text = l.line_text();
        let c = table.coverage(&text);
        assert!(c.share >= 0.90, "coverage {:.3}", c.share);
        let para = table.coverage(&DEFAULT_PARAGRAPH.join(" "));
        assert!(para.share < c.share, "the words add coverage");
    }

    #[test]
    fn cells_fit_on_the_page_and_do_not_overlap() {
        for paper in [Paper::A4, Paper::Letter] {
            let l = SheetLayout::new(paper);
            let (w, h) = paper.size();
            let boxes: usize = l
                .pages
                .iter()
                .map(|p| p.cells.iter().filter(|c| c.kind == CellKind::Char).count())
                .sum();
            assert_eq!(boxes, CHARACTERS.len() * REPEATS);
            for p in &l.pages {
                for (i, a) in p.cells.iter().enumerate() {
                    let ca = a.cut();
                    assert!(ca.min.x > MARK_INSET && ca.max.x < w - MARK_INSET);
                    assert!(ca.min.y > MARK_INSET + MARK_SIZE && ca.max.y < h - MARK_INSET);
                    for b in &p.cells[i + 1..] {
                        let cb = b.cut();
                        let overlap = ca.min.x < cb.max.x
                            && cb.min.x < ca.max.x
                            && ca.min.y < cb.max.y
                            && cb.min.y < ca.max.y;
                        assert!(!overlap, "{:?} and {:?}", a.text, b.text);
                    }
                }
            }
        }
    }
}
