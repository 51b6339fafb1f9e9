//! The certificate as a PDF: A4, PDF/A-3b (validated by krilla), DejaVu
//! Sans embedded as subsets, vector charts ([`super::charts`]).
//!
//! PDF/A-3b rather than 2b: the signed content travels inside the PDF as
//! an attached file (PDF/A-3 allows attachments that PDF/A-2 does not, and
//! no PDF/A string may exceed 32 767 bytes, so it cannot go in the
//! metadata).
//!
//! # Layout
//!
//! Every page: a running header (laboratory, "Certificate ID") and a
//! footer ("Certificate ID · page N of M", the producer). Page 1 opens with
//! the title, the id and the header block (laboratory, customer, item,
//! method, dates). Then the sections in order; a table that reaches the
//! bottom margin continues on the next page under a repeated header row;
//! a chart or a block of fields never splits. The close: deviations,
//! conformity, the statements of ISO/IEC 17025 §7.8.2.1, the
//! authorisation, the record's SHA-256, the key's fingerprint and the
//! signature.
//!
//! Layout runs once into pages of drawing operations, so that M is known
//! before the first page is drawn; text widths come from the font's
//! advance widths (ttf-parser).
//!
//! # Determinism and what is embedded
//!
//! The fonts are compiled into poselab (`assets/fonts`), the creation date
//! is the date of issue and krilla writes nothing time- or
//! machine-dependent, so one signed certificate always renders to the same
//! bytes. An uncompressed attachment `poselab-certificate.txt`
//! (relationship `Data`: the pages are derived from it) carries
//! `poselab-payload=HEX` (the signed canonical content,
//! [`super::signing`]), `poselab-signature=HEX` and `poselab-key=HEX`
//! (the public key), one per line; [`super::verify`] reads them back and
//! re-renders.

use krilla::color::rgb;
use krilla::configure::{Archival, ConfigurationBuilder};
use krilla::embed::{AssociationKind, EmbeddedFile, MimeType};
use krilla::geom::{PathBuilder, Point};
use krilla::metadata::{DateTime, Metadata};
use krilla::num::NormalizedF32;
use krilla::page::PageSettings;
use krilla::paint::{Fill, Stroke};
use krilla::text::{Font, TextDirection};
use krilla::{Document, SerializeSettings};

use super::canonical::hex;
use super::charts::{Anchor, Rgb, Shape};
use super::model::{Align, Certificate, Content, Field, Table, CLOSING_STATEMENTS};
use super::signing::{canonical_certificate_bytes, SignedCertificate};
use super::ReportError;

static REGULAR: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

/// A4 in PostScript points.
const PAGE_W: f32 = 595.276;
const PAGE_H: f32 = 841.89;
const MARGIN_X: f32 = 48.0;
const CONTENT_TOP: f32 = 64.0;
const CONTENT_BOTTOM: f32 = PAGE_H - 56.0;
const CONTENT_W: f32 = PAGE_W - 2.0 * MARGIN_X;
const BODY: f32 = 8.0;
const LINE: f32 = 10.5;
const INK: Rgb = [20, 20, 20];
const MUTED: Rgb = [90, 90, 90];
const RULE: Rgb = [150, 150, 150];
const HEAD_FILL: Rgb = [228, 232, 238];

/// The keyword prefixes of the embedded payload.
pub const PAYLOAD_KEY: &str = "poselab-payload=";
/// The keyword prefix of the signature.
pub const SIGNATURE_KEY: &str = "poselab-signature=";
/// The keyword prefix of the public key.
pub const PUBLIC_KEY_KEY: &str = "poselab-key=";

/// One drawing operation of a laid-out page.
#[derive(Debug, Clone, PartialEq)]
enum Op {
    Text {
        x: f32,
        y: f32,
        size: f32,
        bold: bool,
        text: String,
        color: Rgb,
    },
    Line {
        from: [f32; 2],
        to: [f32; 2],
        width: f32,
        color: Rgb,
    },
    Rect {
        min: [f32; 2],
        size: [f32; 2],
        color: Rgb,
    },
    Shapes {
        origin: [f32; 2],
        shapes: Vec<Shape>,
    },
}

/// Text measurement from the embedded fonts.
struct Metrics {
    regular: ttf_parser::Face<'static>,
    bold: ttf_parser::Face<'static>,
}

impl Metrics {
    fn new() -> Result<Self, ReportError> {
        let parse = |data: &'static [u8]| {
            ttf_parser::Face::parse(data, 0)
                .map_err(|e| ReportError::Pdf(format!("embedded font: {e}")))
        };
        Ok(Self {
            regular: parse(REGULAR)?,
            bold: parse(BOLD)?,
        })
    }

    fn width(&self, text: &str, size: f32, bold: bool) -> f32 {
        let face = if bold { &self.bold } else { &self.regular };
        let units = f32::from(face.units_per_em());
        text.chars()
            .map(|c| {
                face.glyph_index(c)
                    .and_then(|g| face.glyph_hor_advance(g))
                    .map_or(0.0, f32::from)
            })
            .sum::<f32>()
            * size
            / units
    }

    /// Breaks `text` into lines no wider than `width` (words, and long
    /// words such as hex digests by characters).
    fn wrap(&self, text: &str, width: f32, size: f32, bold: bool) -> Vec<String> {
        let mut lines = Vec::new();
        for paragraph in text.split('\n') {
            let mut line = String::new();
            for word in paragraph.split(' ') {
                let candidate = if line.is_empty() {
                    word.to_string()
                } else {
                    format!("{line} {word}")
                };
                if self.width(&candidate, size, bold) <= width {
                    line = candidate;
                    continue;
                }
                if !line.is_empty() {
                    lines.push(std::mem::take(&mut line));
                }
                // A word wider than the line is cut by characters.
                for c in word.chars() {
                    let mut next = line.clone();
                    next.push(c);
                    if self.width(&next, size, bold) > width && !line.is_empty() {
                        lines.push(std::mem::take(&mut line));
                        line.push(c);
                    } else {
                        line = next;
                    }
                }
            }
            lines.push(line);
        }
        lines
    }
}

/// The layout state: finished pages and the cursor on the current one.
struct Layout<'a> {
    metrics: &'a Metrics,
    pages: Vec<Vec<Op>>,
    y: f32,
}

impl<'a> Layout<'a> {
    fn new(metrics: &'a Metrics) -> Self {
        Self {
            metrics,
            pages: vec![Vec::new()],
            y: CONTENT_TOP,
        }
    }

    fn ops(&mut self) -> &mut Vec<Op> {
        let last = self.pages.len() - 1;
        &mut self.pages[last]
    }

    fn new_page(&mut self) {
        self.pages.push(Vec::new());
        self.y = CONTENT_TOP;
    }

    /// Starts a new page unless `height` still fits.
    fn ensure(&mut self, height: f32) {
        if self.y + height > CONTENT_BOTTOM && self.y > CONTENT_TOP {
            self.new_page();
        }
    }

    fn text(&mut self, x: f32, size: f32, bold: bool, text: &str, color: Rgb) {
        let y = self.y;
        self.ops().push(Op::Text {
            x,
            y,
            size,
            bold,
            text: text.to_string(),
            color,
        });
    }

    fn paragraph(&mut self, text: &str, size: f32, bold: bool) {
        let lines = self.metrics.wrap(text, CONTENT_W, size, bold);
        for line in lines {
            self.ensure(LINE);
            self.y += LINE;
            self.text(MARGIN_X, size, bold, &line, INK);
        }
        self.y += 3.0;
    }

    fn heading(&mut self, text: &str) {
        // Keep a heading with at least three lines of what follows.
        self.ensure(18.0 + 3.0 * LINE);
        self.y += 16.0;
        self.text(MARGIN_X, 10.5, true, text, INK);
        self.y += 3.0;
        let y = self.y;
        self.ops().push(Op::Line {
            from: [MARGIN_X, y],
            to: [MARGIN_X + CONTENT_W, y],
            width: 0.5,
            color: RULE,
        });
        self.y += 1.0;
    }

    fn fields(&mut self, fields: &[Field], label_w: f32) {
        let value_w = CONTENT_W - label_w;
        let wrapped: Vec<Vec<String>> = fields
            .iter()
            .map(|f| self.metrics.wrap(&f.value, value_w, BODY, false))
            .collect();
        let total = wrapped
            .iter()
            .map(|l| l.len().max(1) as f32 * LINE)
            .sum::<f32>();
        if total < CONTENT_BOTTOM - CONTENT_TOP {
            self.ensure(total);
        }
        for (field, lines) in fields.iter().zip(wrapped) {
            self.ensure(lines.len().max(1) as f32 * LINE);
            self.y += LINE;
            self.text(MARGIN_X, BODY, true, &field.label, INK);
            for (i, line) in lines.iter().enumerate() {
                if i > 0 {
                    self.y += LINE;
                }
                self.text(MARGIN_X + label_w, BODY, false, line, INK);
            }
        }
        self.y += 3.0;
    }

    fn table(&mut self, table: &Table) {
        let total_weight: f32 = table
            .columns
            .iter()
            .map(|c| c.weight)
            .sum::<f32>()
            .max(1e-3);
        let widths: Vec<f32> = table
            .columns
            .iter()
            .map(|c| c.weight / total_weight * CONTENT_W)
            .collect();
        let pad = 2.5;
        let header_lines: Vec<Vec<String>> = table
            .columns
            .iter()
            .zip(&widths)
            .map(|(c, w)| self.metrics.wrap(&c.title, w - 2.0 * pad, BODY, true))
            .collect();
        let header_h = header_lines.iter().map(Vec::len).max().unwrap_or(1) as f32 * LINE + 2.0;
        let draw_header = |layout: &mut Layout| {
            let y = layout.y;
            layout.ops().push(Op::Rect {
                min: [MARGIN_X, y],
                size: [CONTENT_W, header_h],
                color: HEAD_FILL,
            });
            let mut x = MARGIN_X;
            for ((col, lines), w) in table.columns.iter().zip(&header_lines).zip(&widths) {
                for (i, line) in lines.iter().enumerate() {
                    let tx = match col.align {
                        Align::Left => x + pad,
                        Align::Right => x + w - pad - layout.metrics.width(line, BODY, true),
                    };
                    layout.ops().push(Op::Text {
                        x: tx,
                        y: y + (i as f32 + 1.0) * LINE - 1.5,
                        size: BODY,
                        bold: true,
                        text: line.clone(),
                        color: INK,
                    });
                }
                x += w;
            }
            layout.y += header_h;
        };
        self.ensure(header_h + LINE + 2.0);
        self.y += 2.0;
        draw_header(self);
        for row in &table.rows {
            let cells: Vec<Vec<String>> = row
                .iter()
                .zip(&widths)
                .map(|(cell, w)| self.metrics.wrap(cell, w - 2.0 * pad, BODY, false))
                .collect();
            let row_h = cells.iter().map(Vec::len).max().unwrap_or(1) as f32 * LINE;
            if self.y + row_h > CONTENT_BOTTOM {
                self.new_page();
                draw_header(self);
            }
            let y = self.y;
            let mut x = MARGIN_X;
            for ((col, lines), w) in table.columns.iter().zip(&cells).zip(&widths) {
                for (i, line) in lines.iter().enumerate() {
                    let tx = match col.align {
                        Align::Left => x + pad,
                        Align::Right => x + w - pad - self.metrics.width(line, BODY, false),
                    };
                    self.ops().push(Op::Text {
                        x: tx,
                        y: y + (i as f32 + 1.0) * LINE - 2.0,
                        size: BODY,
                        bold: false,
                        text: line.clone(),
                        color: INK,
                    });
                }
                x += w;
            }
            self.y += row_h;
            let y = self.y;
            self.ops().push(Op::Line {
                from: [MARGIN_X, y],
                to: [MARGIN_X + CONTENT_W, y],
                width: 0.25,
                color: RULE,
            });
        }
        self.y += 4.0;
    }

    fn chart(&mut self, chart: &super::charts::Chart) {
        let h = chart.height_for(CONTENT_W);
        self.ensure(h + 6.0);
        self.y += 6.0;
        let origin = [MARGIN_X, self.y];
        self.ops().push(Op::Shapes {
            origin,
            shapes: chart.shapes(CONTENT_W, h),
        });
        self.y += h;
    }
}

/// Lays the certificate out into pages of operations (without the running
/// header and footer, which need the page count).
fn layout(signed: &SignedCertificate, metrics: &Metrics) -> Vec<Vec<Op>> {
    let c = &signed.certificate;
    let mut l = Layout::new(metrics);
    l.y += 14.0;
    l.text(MARGIN_X, 18.0, true, &c.title, INK);
    l.y += 16.0;
    l.text(MARGIN_X, 11.0, true, &format!("Certificate {}", c.id), INK);
    l.y += 6.0;
    let mut header = c.header.clone();
    header.push(Field::new("Record SHA-256", c.record_sha256.clone()));
    l.fields(&header, 118.0);
    for section in &c.sections {
        l.heading(&section.title);
        for block in &section.content {
            match block {
                Content::Fields(f) => l.fields(f, 118.0),
                Content::Paragraph(p) => l.paragraph(p, BODY, false),
                Content::Table(t) => l.table(t),
                Content::Chart(ch) => l.chart(ch),
            }
        }
    }
    l.heading("Deviations from the method");
    if c.deviations.is_empty() {
        l.paragraph("None.", BODY, false);
    }
    for d in &c.deviations {
        l.paragraph(&format!("• {d}"), BODY, false);
    }
    if let Some(conformity) = &c.conformity {
        l.heading("Statement of conformity");
        l.paragraph(conformity, BODY, false);
    }
    l.heading("Authorisation and signature");
    for s in CLOSING_STATEMENTS {
        l.paragraph(s, BODY, false);
    }
    l.fields(
        &[
            Field::new("Authorised by", c.authorised_by.clone()),
            Field::new("Date of issue", c.issued_on.clone()),
            Field::new(
                "Record SHA-256",
                format!(
                    "{} (SHA-256 of record {} as compact JSON)",
                    c.record_sha256, c.record_id
                ),
            ),
            Field::new("Key fingerprint", signed.fingerprint()),
            Field::new("Signature (Ed25519)", signed.signature_hex()),
            Field::new(
                "Verification",
                "poselab verify-certificate THIS.pdf PROJECT.ron".to_string(),
            ),
        ],
        118.0,
    );
    l.pages
}

/// The header and footer of page `n` of `m`.
fn page_frame(c: &Certificate, n: usize, m: usize, metrics: &Metrics) -> Vec<Op> {
    let lab = c
        .header
        .first()
        .map(|f| f.value.split(',').next().unwrap_or("").to_string())
        .unwrap_or_default();
    let id = format!("Certificate {}", c.id);
    let footer = format!("Certificate {} · page {n} of {m}", c.id);
    vec![
        Op::Text {
            x: MARGIN_X,
            y: 38.0,
            size: 8.0,
            bold: true,
            text: lab,
            color: MUTED,
        },
        Op::Text {
            x: PAGE_W - MARGIN_X - metrics.width(&id, 8.0, false),
            y: 38.0,
            size: 8.0,
            bold: false,
            text: id,
            color: MUTED,
        },
        Op::Line {
            from: [MARGIN_X, 44.0],
            to: [PAGE_W - MARGIN_X, 44.0],
            width: 0.5,
            color: RULE,
        },
        Op::Line {
            from: [MARGIN_X, PAGE_H - 44.0],
            to: [PAGE_W - MARGIN_X, PAGE_H - 44.0],
            width: 0.5,
            color: RULE,
        },
        Op::Text {
            x: (PAGE_W - metrics.width(&footer, 8.0, false)) / 2.0,
            y: PAGE_H - 32.0,
            size: 8.0,
            bold: false,
            text: footer,
            color: MUTED,
        },
        Op::Text {
            x: MARGIN_X,
            y: PAGE_H - 22.0,
            size: 6.5,
            bold: false,
            text: format!("{}; PDF/A-3b", c.producer),
            color: MUTED,
        },
    ]
}

fn color(c: Rgb) -> krilla::paint::Paint {
    rgb::Color::new(c[0], c[1], c[2]).into()
}

fn fill(c: Rgb) -> Fill {
    Fill {
        paint: color(c),
        opacity: NormalizedF32::ONE,
        ..Default::default()
    }
}

fn stroke(c: Rgb, width: f32) -> Stroke {
    Stroke {
        paint: color(c),
        width,
        ..Default::default()
    }
}

fn circle_path(cx: f32, cy: f32, r: f32) -> Option<krilla::geom::Path> {
    // Four cubic Béziers, κ = 4(√2 − 1)/3.
    let k = 0.552_284_8 * r;
    let mut pb = PathBuilder::new();
    pb.move_to(cx + r, cy);
    pb.cubic_to(cx + r, cy + k, cx + k, cy + r, cx, cy + r);
    pb.cubic_to(cx - k, cy + r, cx - r, cy + k, cx - r, cy);
    pb.cubic_to(cx - r, cy - k, cx - k, cy - r, cx, cy - r);
    pb.cubic_to(cx + k, cy - r, cx + r, cy - k, cx + r, cy);
    pb.close();
    pb.finish()
}

struct Fonts {
    regular: Font,
    bold: Font,
}

fn draw_ops(
    surface: &mut krilla::surface::Surface<'_>,
    ops: &[Op],
    fonts: &Fonts,
    metrics: &Metrics,
) {
    for op in ops {
        match op {
            Op::Text {
                x,
                y,
                size,
                bold,
                text,
                color: c,
            } => {
                if text.is_empty() {
                    continue;
                }
                surface.set_stroke(None);
                surface.set_fill(Some(fill(*c)));
                let font = if *bold { &fonts.bold } else { &fonts.regular };
                surface.draw_text(
                    Point::from_xy(*x, *y),
                    font.clone(),
                    *size,
                    text,
                    false,
                    TextDirection::Auto,
                );
            }
            Op::Line {
                from,
                to,
                width,
                color: c,
            } => {
                let mut pb = PathBuilder::new();
                pb.move_to(from[0], from[1]);
                pb.line_to(to[0], to[1]);
                if let Some(path) = pb.finish() {
                    surface.set_fill(None);
                    surface.set_stroke(Some(stroke(*c, *width)));
                    surface.draw_path(&path);
                }
            }
            Op::Rect {
                min,
                size,
                color: c,
            } => {
                if let Some(rect) = krilla::geom::Rect::from_xywh(min[0], min[1], size[0], size[1])
                {
                    let mut pb = PathBuilder::new();
                    pb.push_rect(rect);
                    if let Some(path) = pb.finish() {
                        surface.set_stroke(None);
                        surface.set_fill(Some(fill(*c)));
                        surface.draw_path(&path);
                    }
                }
            }
            Op::Shapes { origin, shapes } => {
                let [ox, oy] = *origin;
                let mut text_ops = Vec::new();
                for s in shapes {
                    match s {
                        Shape::Line {
                            from,
                            to,
                            width,
                            color: c,
                        } => draw_ops(
                            surface,
                            &[Op::Line {
                                from: [ox + from[0], oy + from[1]],
                                to: [ox + to[0], oy + to[1]],
                                width: *width,
                                color: *c,
                            }],
                            fonts,
                            metrics,
                        ),
                        Shape::Rect {
                            min,
                            size,
                            color: c,
                        } => draw_ops(
                            surface,
                            &[Op::Rect {
                                min: [ox + min[0], oy + min[1]],
                                size: *size,
                                color: *c,
                            }],
                            fonts,
                            metrics,
                        ),
                        Shape::Circle {
                            centre,
                            radius,
                            width,
                            color: c,
                        } => {
                            if let Some(path) = circle_path(ox + centre[0], oy + centre[1], *radius)
                            {
                                surface.set_fill(None);
                                surface.set_stroke(Some(stroke(*c, *width)));
                                surface.draw_path(&path);
                            }
                        }
                        Shape::Dot {
                            centre,
                            radius,
                            color: c,
                        } => {
                            if let Some(path) = circle_path(ox + centre[0], oy + centre[1], *radius)
                            {
                                surface.set_stroke(None);
                                surface.set_fill(Some(fill(*c)));
                                surface.draw_path(&path);
                            }
                        }
                        Shape::Text {
                            at,
                            size,
                            text,
                            anchor,
                        } => {
                            let w = metrics.width(text, *size, false);
                            let x = match anchor {
                                Anchor::Left => at[0],
                                Anchor::Centre => at[0] - w / 2.0,
                                Anchor::Right => at[0] - w,
                            };
                            text_ops.push(Op::Text {
                                x: ox + x,
                                y: oy + at[1],
                                size: *size,
                                bold: false,
                                text: text.clone(),
                                color: INK,
                            });
                        }
                    }
                }
                draw_ops(surface, &text_ops, fonts, metrics);
            }
        }
    }
}

/// The PDF's creation date: the date of issue.
fn creation_date(issued_on: &str) -> DateTime {
    let part = |r: std::ops::Range<usize>| issued_on.get(r).and_then(|s| s.parse::<u16>().ok());
    let mut date = DateTime::new(part(0..4).unwrap_or(1970));
    if let Some(m) = part(5..7) {
        date = date.month(m as u8);
    }
    if let Some(d) = part(8..10) {
        date = date.day(d as u8);
    }
    date
}

/// Writes the signed certificate as PDF bytes; `progress(done, total)`
/// after each page.
pub fn write_pdf(
    signed: &SignedCertificate,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<u8>, ReportError> {
    let c = &signed.certificate;
    let metrics = Metrics::new()?;
    let pages = layout(signed, &metrics);
    let fonts = Fonts {
        regular: Font::new(REGULAR.into(), 0)
            .ok_or_else(|| ReportError::Pdf("the embedded regular font does not load".into()))?,
        bold: Font::new(BOLD.into(), 0)
            .ok_or_else(|| ReportError::Pdf("the embedded bold font does not load".into()))?,
    };
    let configuration = ConfigurationBuilder::new()
        .with_archival_validator(Archival::A3_B)
        .finish()
        .map_err(|e| ReportError::Pdf(format!("PDF/A-3b configuration: {e:?}")))?;
    let settings = SerializeSettings {
        configuration,
        ..Default::default()
    };
    let mut document = Document::new_with(settings);
    let payload = canonical_certificate_bytes(c)?;
    document.set_metadata(
        Metadata::new()
            .title(format!("{} {}", c.title, c.id))
            .authors(vec![c.authorised_by.clone()])
            .creator(c.producer.clone())
            .producer(c.producer.clone())
            .language("en".into())
            .creation_date(creation_date(&c.issued_on))
            .keywords(vec!["poselab certificate".into(), c.id.clone()]),
    );
    let attachment = format!(
        "{PAYLOAD_KEY}{}\n{SIGNATURE_KEY}{}\n{PUBLIC_KEY_KEY}{}\n",
        hex(&payload),
        signed.signature_hex(),
        hex(&signed.public_key)
    );
    document
        .embed_file(EmbeddedFile {
            path: "poselab-certificate.txt".into(),
            mime_type: MimeType::new("text/plain"),
            description: Some(
                "the signed content of this certificate (poselab verify-certificate)".into(),
            ),
            association_kind: AssociationKind::Data,
            data: attachment.into_bytes().into(),
            modification_date: Some(creation_date(&c.issued_on)),
            compress: Some(false),
            location: None,
        })
        .ok_or_else(|| ReportError::Pdf("the signed content could not be attached".into()))?;
    let total = pages.len();
    for (i, ops) in pages.iter().enumerate() {
        let settings = PageSettings::from_wh(PAGE_W, PAGE_H)
            .ok_or_else(|| ReportError::Pdf("bad page size".into()))?;
        let mut page = document.start_page_with(settings);
        let mut surface = page.surface();
        draw_ops(
            &mut surface,
            &page_frame(c, i + 1, total, &metrics),
            &fonts,
            &metrics,
        );
        draw_ops(&mut surface, ops, &fonts, &metrics);
        surface.finish();
        page.finish();
        progress(i + 1, total);
    }
    document
        .finish()
        .map_err(|e| ReportError::Pdf(format!("krilla refused the document: {e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_every_character_and_the_width() {
        let m = Metrics::new().unwrap();
        let text = "Signature 0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef and more words here";
        let lines = m.wrap(text, 120.0, BODY, false);
        assert!(lines.len() > 2, "{lines:?}");
        for l in &lines {
            assert!(m.width(l, BODY, false) <= 120.0 + 1e-3, "{l}");
        }
        let joined: String = lines.concat().chars().filter(|c| *c != ' ').collect();
        let expected: String = text.chars().filter(|c| *c != ' ').collect();
        assert_eq!(joined, expected);
        // DejaVu Sans digits are 0.636 em wide.
        let w = m.width("0000000000", 10.0, false);
        assert!((w - 63.6).abs() < 0.2, "{w}");
    }
}
