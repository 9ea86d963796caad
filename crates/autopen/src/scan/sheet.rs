//! Printing the sample sheet: each page of a [`SheetLayout`] becomes a list of [`Shape`]s
//! (marks, id code, boxes, guides, labels), written as SVG, as a minimal PDF of our own
//! (standard Helvetica, no embedded fonts), or rasterized (for synthetic scans in tests).

use super::layout::{
    CellKind, ID_BITS, ID_CELL, MARK_SIZE, PageLayout, SheetLayout, id_cell_centre,
};
use crate::geom::{Point, Rect};
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Grey level of the box borders (0 black – 1 white): faint, so binarization drops it.
pub const BORDER_GREY: f64 = 0.78;
/// Grey level of the baseline and x-height guides.
pub const GUIDE_GREY: f64 = 0.80;
/// Grey level of the sheet's title line (the labels' and prompts' is the layout
/// version's, [`super::layout::Geometry::label_grey`]).
pub const LABEL_GREY: f64 = 0.3;

/// One thing printed on a page, in page millimetres.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A filled black rectangle (registration marks, id cells).
    Fill(Rect),
    /// A rectangle outline.
    Outline {
        /// The rectangle.
        rect: Rect,
        /// Grey level, 0–1.
        grey: f64,
        /// Line width, mm.
        width: f64,
    },
    /// A straight line, solid or dashed.
    Line {
        /// Start.
        from: Point,
        /// End.
        to: Point,
        /// Grey level, 0–1.
        grey: f64,
        /// Line width, mm.
        width: f64,
        /// Dash length (and gap), mm; `None` for solid.
        dash: Option<f64>,
    },
    /// Text in Helvetica, its left end on its baseline at `at`.
    Text {
        /// Left end of the baseline.
        at: Point,
        /// Font size (em height), mm.
        size: f64,
        /// The text.
        text: String,
        /// Grey level, 0–1.
        grey: f64,
    },
}

/// Everything printed on a page.
pub fn page_shapes(page: &PageLayout) -> Vec<Shape> {
    let mut out = Vec::new();
    let h = MARK_SIZE / 2.0;
    for c in page.marks() {
        out.push(Shape::Fill(Rect {
            min: c - Point::new(h, h),
            max: c + Point::new(h, h),
        }));
    }
    let bits = page.id().bits();
    for (i, &b) in bits.iter().enumerate().take(ID_BITS) {
        if b {
            let c = id_cell_centre(i);
            let e = ID_CELL / 2.0;
            out.push(Shape::Fill(Rect {
                min: c - Point::new(e, e),
                max: c + Point::new(e, e),
            }));
        }
    }
    let (w, _) = page.size();
    out.push(Shape::Text {
        at: Point::new(w - 95.0, 13.5),
        size: 3.2,
        text: format!(
            "autopen sample sheet, page {} of {} (layout {})",
            page.number, page.of, page.version
        ),
        grey: LABEL_GREY,
    });
    for cell in &page.cells {
        let r = cell.rect;
        if cell.kind == CellKind::Char {
            out.push(Shape::Outline {
                rect: r,
                grey: BORDER_GREY,
                width: 0.2,
            });
        }
        out.push(Shape::Line {
            from: Point::new(r.min.x, cell.baseline),
            to: Point::new(r.max.x, cell.baseline),
            grey: GUIDE_GREY,
            width: 0.2,
            dash: None,
        });
        out.push(Shape::Line {
            from: Point::new(r.min.x, cell.x_line),
            to: Point::new(r.max.x, cell.x_line),
            grey: GUIDE_GREY,
            width: 0.15,
            dash: Some(1.0),
        });
        out.push(Shape::Text {
            at: cell.label_at,
            size: if cell.kind == CellKind::Char {
                2.6
            } else {
                3.0
            },
            text: cell.text.clone(),
            grey: page.geometry().label_grey,
        });
    }
    out
}

fn svg_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn grey_hex(g: f64) -> String {
    let v = (g.clamp(0.0, 1.0) * 255.0).round() as u8;
    format!("#{v:02x}{v:02x}{v:02x}")
}

/// One page as an SVG document (millimetre user units).
pub fn page_svg(page: &PageLayout) -> String {
    let (w, h) = page.size();
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(
        s,
        r#"<rect x="0" y="0" width="{w}" height="{h}" fill="white"/>"#
    );
    for sh in page_shapes(page) {
        let _ = match sh {
            Shape::Fill(r) => writeln!(
                s,
                r#"<rect x="{:.3}" y="{:.3}" width="{:.3}" height="{:.3}" fill="black"/>"#,
                r.min.x,
                r.min.y,
                r.width(),
                r.height()
            ),
            Shape::Outline { rect, grey, width } => writeln!(
                s,
                r#"<rect x="{:.3}" y="{:.3}" width="{:.3}" height="{:.3}" fill="none" stroke="{}" stroke-width="{width}"/>"#,
                rect.min.x,
                rect.min.y,
                rect.width(),
                rect.height(),
                grey_hex(grey)
            ),
            Shape::Line {
                from,
                to,
                grey,
                width,
                dash,
            } => writeln!(
                s,
                r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{}" stroke-width="{width}"{}/>"#,
                from.x,
                from.y,
                to.x,
                to.y,
                grey_hex(grey),
                dash.map(|d| format!(r#" stroke-dasharray="{d} {d}""#))
                    .unwrap_or_default()
            ),
            Shape::Text {
                at,
                size,
                text,
                grey,
            } => writeln!(
                s,
                r#"<text x="{:.3}" y="{:.3}" font-family="Helvetica, Arial, sans-serif" font-size="{size}" fill="{}">{}</text>"#,
                at.x,
                at.y,
                grey_hex(grey),
                svg_escape(&text)
            ),
        };
    }
    s.push_str("</svg>\n");
    s
}

fn pdf_escape(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '(' | ')' | '\\' => format!("\\{c}"),
            c if c.is_ascii() && !c.is_ascii_control() => c.to_string(),
            _ => "?".to_string(),
        })
        .collect()
}

/// The PDF content stream of one page (points, y up).
fn page_pdf_content(page: &PageLayout) -> String {
    let (_, h) = page.size();
    let k = 72.0 / 25.4;
    let x = |v: f64| v * k;
    let y = |v: f64| (h - v) * k;
    let mut s = String::new();
    for sh in page_shapes(page) {
        let _ = match sh {
            Shape::Fill(r) => writeln!(
                s,
                "0 g {:.3} {:.3} {:.3} {:.3} re f",
                x(r.min.x),
                y(r.max.y),
                x(r.width()),
                x(r.height())
            ),
            Shape::Outline { rect, grey, width } => writeln!(
                s,
                "[] 0 d {grey:.3} G {:.3} w {:.3} {:.3} {:.3} {:.3} re S",
                x(width),
                x(rect.min.x),
                y(rect.max.y),
                x(rect.width()),
                x(rect.height())
            ),
            Shape::Line {
                from,
                to,
                grey,
                width,
                dash,
            } => writeln!(
                s,
                "{} {grey:.3} G {:.3} w {:.3} {:.3} m {:.3} {:.3} l S",
                dash.map(|d| format!("[{:.3} {:.3}] 0 d", x(d), x(d)))
                    .unwrap_or_else(|| "[] 0 d".into()),
                x(width),
                x(from.x),
                y(from.y),
                x(to.x),
                y(to.y)
            ),
            Shape::Text {
                at,
                size,
                text,
                grey,
            } => writeln!(
                s,
                "{grey:.3} g BT /F1 {:.3} Tf {:.3} {:.3} Td ({}) Tj ET",
                x(size),
                x(at.x),
                y(at.y),
                pdf_escape(&text)
            ),
        };
    }
    s
}

/// The whole sheet as a PDF document (one page per layout page).
pub fn sheet_pdf(sheet: &SheetLayout) -> Vec<u8> {
    let (w, h) = sheet.paper.size();
    let k = 72.0 / 25.4;
    let n = sheet.pages.len();
    // Objects: 1 catalog, 2 pages, 3 font, then per page: page object, content stream.
    let mut objects: Vec<String> = vec![
        "<< /Type /Catalog /Pages 2 0 R >>".into(),
        format!(
            "<< /Type /Pages /Kids [{}] /Count {n} >>",
            (0..n)
                .map(|i| format!("{} 0 R", 4 + 2 * i))
                .collect::<Vec<_>>()
                .join(" ")
        ),
        "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>".into(),
    ];
    for (i, page) in sheet.pages.iter().enumerate() {
        let content = page_pdf_content(page);
        objects.push(format!(
            "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {:.3} {:.3}] /Resources << /Font << /F1 3 0 R >> >> /Contents {} 0 R >>",
            w * k,
            h * k,
            5 + 2 * i
        ));
        objects.push(format!(
            "<< /Length {} >>\nstream\n{content}endstream",
            content.len()
        ));
    }
    let mut out = b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n".to_vec();
    let mut offsets = Vec::new();
    for (i, o) in objects.iter().enumerate() {
        offsets.push(out.len());
        out.extend_from_slice(format!("{} 0 obj\n{o}\nendobj\n", i + 1).as_bytes());
    }
    let xref = out.len();
    let mut tail = format!("xref\n0 {}\n0000000000 65535 f \n", objects.len() + 1);
    for o in offsets {
        let _ = writeln!(tail, "{o:010} 00000 n ");
    }
    let _ = write!(
        tail,
        "trailer\n<< /Size {} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n",
        objects.len() + 1
    );
    out.extend_from_slice(tail.as_bytes());
    out
}

/// Write the sheet: `.pdf` as one multi-page PDF; `.svg` as one SVG per page (`name.svg` for
/// page 1, `name-2.svg`, … for the others). Returns the files written.
pub fn save(sheet: &SheetLayout, path: &Path) -> Result<Vec<std::path::PathBuf>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("pdf") => {
            crate::error::write_file(path, sheet_pdf(sheet))?;
            Ok(vec![path.to_path_buf()])
        }
        Some("svg") => {
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("sheet");
            let mut out = Vec::new();
            for p in &sheet.pages {
                let f = if p.number == 1 {
                    path.to_path_buf()
                } else {
                    path.with_file_name(format!("{stem}-{}.svg", p.number))
                };
                crate::error::write_file(&f, page_svg(p))?;
                out.push(f);
            }
            Ok(out)
        }
        _ => Err(Error::Invalid(format!(
            "{}: the sheet is written as .svg or .pdf",
            path.display()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::layout::Paper;

    #[test]
    fn svg_has_labels_and_marks() {
        let l = SheetLayout::new(Paper::A4);
        let s = page_svg(&l.pages[0]);
        assert!(s.contains(">a</text>") && s.contains(">Z</text>"));
        assert!(s.matches("fill=\"black\"").count() >= 4);
    }

    #[test]
    fn pdf_is_well_formed() {
        let l = SheetLayout::new(Paper::Letter);
        let pdf = sheet_pdf(&l);
        let text: String = pdf
            .iter()
            .map(|&b| if b < 128 { b as char } else { '?' })
            .collect();
        assert!(text.starts_with("%PDF-1.4"));
        assert!(text.contains(&format!("/Count {}", l.pages.len())));
        // The xref offsets point at the objects.
        let xref_at: usize = text
            .rsplit("startxref\n")
            .next()
            .and_then(|t| t.lines().next())
            .and_then(|t| t.parse().ok())
            .unwrap();
        assert!(text[xref_at..].starts_with("xref"));
        let first: usize = text[xref_at..].lines().nth(3).unwrap()[..10]
            .parse()
            .unwrap();
        assert!(text[first..].starts_with("1 0 obj"));
    }
}
