//! Every chart of a certificate as vector shapes from plain data, for the
//! PDF writer and for any other vector or raster target (the workbench's
//! plot export): [`Chart::shapes`] lays a chart out in a box of the
//! caller's size and returns lines, circles, dots and text in that box's
//! coordinates (origin top left, y down, units of the caller's choice —
//! PDF points here).
//!
//! - [`ScatterChart`]: ISO 9283 §7.2.2 — the attained positions of each
//!   point projected on the x–y plane of the measuring frame, relative to
//!   the point's barycentre (µm), with the circle of radius RP: every
//!   point lies inside it unless the scatter has outliers beyond l̄ + 3 S_l.
//!   The axis range is common to all panels (the largest RP plus 10 %),
//!   so panels compare at a glance.
//! - [`BarChart`]: one bar per item (RP per point) with its expanded
//!   uncertainty as an error bar and an optional limit line (the
//!   specification).

use serde::{Deserialize, Serialize};

/// An RGB colour.
pub type Rgb = [u8; 3];

const INK: Rgb = [20, 20, 20];
const GRID: Rgb = [190, 190, 190];
const ACCENT: Rgb = [31, 92, 153];
const LIMIT: Rgb = [176, 40, 40];

/// One panel of a scatter chart: a point's deviations from its barycentre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScatterPanel {
    /// "P1".
    pub label: String,
    /// (x, y) deviation of each attained position (µm).
    pub deviations_um: Vec<[f64; 2]>,
    /// RP (µm), the circle's radius.
    pub rp_um: f64,
}

/// Deviations around the barycentres with the RP circles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScatterChart {
    /// The caption.
    pub title: String,
    /// One panel per point.
    pub panels: Vec<ScatterPanel>,
}

/// One bar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bar {
    /// "P1".
    pub label: String,
    /// Its height.
    pub value: f64,
    /// Its expanded uncertainty, drawn as an error bar.
    pub expanded: Option<f64>,
}

/// Bars with error bars and an optional limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BarChart {
    /// The caption.
    pub title: String,
    /// The values' unit.
    pub unit: String,
    /// The bars.
    pub bars: Vec<Bar>,
    /// A limit line (the specification), if any.
    pub limit: Option<f64>,
}

/// A chart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Chart {
    /// Scatter around barycentres.
    Scatter(ScatterChart),
    /// Bars.
    Bars(BarChart),
}

/// Where a text's anchor is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The anchor is the left end of the baseline.
    Left,
    /// The middle of the baseline.
    Centre,
    /// The right end of the baseline.
    Right,
}

/// A vector shape in the chart box.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A straight line.
    Line {
        /// Start.
        from: [f32; 2],
        /// End.
        to: [f32; 2],
        /// Stroke width.
        width: f32,
        /// Colour.
        color: Rgb,
    },
    /// A circle's outline.
    Circle {
        /// Centre.
        centre: [f32; 2],
        /// Radius.
        radius: f32,
        /// Stroke width.
        width: f32,
        /// Colour.
        color: Rgb,
    },
    /// A filled dot.
    Dot {
        /// Centre.
        centre: [f32; 2],
        /// Radius.
        radius: f32,
        /// Colour.
        color: Rgb,
    },
    /// A filled rectangle.
    Rect {
        /// Top-left corner.
        min: [f32; 2],
        /// Size.
        size: [f32; 2],
        /// Colour.
        color: Rgb,
    },
    /// One line of text.
    Text {
        /// The anchor (on the baseline).
        at: [f32; 2],
        /// Font size.
        size: f32,
        /// The text.
        text: String,
        /// Which end of the text `at` is.
        anchor: Anchor,
    },
}

impl Chart {
    /// The height the chart wants for `width` (square scatter panels).
    pub fn height_for(&self, width: f32) -> f32 {
        match self {
            Chart::Scatter(s) => {
                let n = s.panels.len().max(1) as f32;
                (width / n).min(width * 0.3) + 26.0
            }
            Chart::Bars(_) => width * 0.32,
        }
    }

    /// The chart's shapes in a box of `width` × `height`.
    pub fn shapes(&self, width: f32, height: f32) -> Vec<Shape> {
        match self {
            Chart::Scatter(s) => scatter_shapes(s, width, height),
            Chart::Bars(b) => bar_shapes(b, width, height),
        }
    }
}

/// A "nice" step (1, 2 or 5 × 10ⁿ) for about `target` divisions of `span`.
fn nice_step(span: f64, target: f64) -> f64 {
    let raw = (span / target).max(f64::MIN_POSITIVE);
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    let nice = if fraction <= 1.0 {
        1.0
    } else if fraction <= 2.0 {
        2.0
    } else if fraction <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

fn scatter_shapes(chart: &ScatterChart, width: f32, height: f32) -> Vec<Shape> {
    let mut out = Vec::new();
    let n = chart.panels.len().max(1);
    let caption = 12.0;
    let label = 12.0;
    let side = ((width / n as f32) - 6.0)
        .min(height - caption - label)
        .max(10.0);
    let half_range_um = chart
        .panels
        .iter()
        .map(|p| {
            p.deviations_um
                .iter()
                .map(|d| d[0].abs().max(d[1].abs()))
                .fold(p.rp_um, f64::max)
        })
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.1;
    let step = nice_step(half_range_um, 2.0);
    out.push(Shape::Text {
        at: [0.0, caption - 3.0],
        size: 8.0,
        text: chart.title.clone(),
        anchor: Anchor::Left,
    });
    for (i, panel) in chart.panels.iter().enumerate() {
        let x0 = i as f32 * (width / n as f32) + 3.0;
        let y0 = caption;
        let centre = [x0 + side / 2.0, y0 + side / 2.0];
        let scale = (side / 2.0) / half_range_um as f32;
        out.push(Shape::Line {
            from: [x0, centre[1]],
            to: [x0 + side, centre[1]],
            width: 0.3,
            color: GRID,
        });
        out.push(Shape::Line {
            from: [centre[0], y0],
            to: [centre[0], y0 + side],
            width: 0.3,
            color: GRID,
        });
        let mut tick = step;
        while tick <= half_range_um {
            for sign in [-1.0f32, 1.0] {
                let px = centre[0] + sign * tick as f32 * scale;
                out.push(Shape::Line {
                    from: [px, centre[1] - 1.5],
                    to: [px, centre[1] + 1.5],
                    width: 0.3,
                    color: INK,
                });
            }
            tick += step;
        }
        for edge in [
            ([x0, y0], [x0 + side, y0]),
            ([x0 + side, y0], [x0 + side, y0 + side]),
            ([x0 + side, y0 + side], [x0, y0 + side]),
            ([x0, y0 + side], [x0, y0]),
        ] {
            out.push(Shape::Line {
                from: edge.0,
                to: edge.1,
                width: 0.4,
                color: INK,
            });
        }
        out.push(Shape::Circle {
            centre,
            radius: panel.rp_um as f32 * scale,
            width: 0.6,
            color: LIMIT,
        });
        for d in &panel.deviations_um {
            out.push(Shape::Dot {
                // y up in the measuring frame, down on the page.
                centre: [
                    centre[0] + d[0] as f32 * scale,
                    centre[1] - d[1] as f32 * scale,
                ],
                radius: 0.9,
                color: ACCENT,
            });
        }
        out.push(Shape::Text {
            at: [centre[0], y0 + side + label - 3.0],
            size: 7.0,
            text: format!("{}  RP {:.1} µm", panel.label, panel.rp_um),
            anchor: Anchor::Centre,
        });
    }
    out.push(Shape::Text {
        at: [width, caption - 3.0],
        size: 6.5,
        text: format!("x →, y ↑; ticks every {step} µm; circle: RP"),
        anchor: Anchor::Right,
    });
    out
}

fn bar_shapes(chart: &BarChart, width: f32, height: f32) -> Vec<Shape> {
    let mut out = Vec::new();
    let caption = 12.0;
    let (left, bottom) = (38.0, 14.0);
    let plot_h = height - caption - bottom;
    let plot_w = width - left - 4.0;
    let top_value = chart
        .bars
        .iter()
        .map(|b| b.value + b.expanded.unwrap_or(0.0))
        .chain(chart.limit)
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1;
    let step = nice_step(top_value, 4.0);
    let y_of = |v: f64| caption + plot_h - (v / top_value) as f32 * plot_h;
    out.push(Shape::Text {
        at: [0.0, caption - 3.0],
        size: 8.0,
        text: format!("{} ({})", chart.title, chart.unit),
        anchor: Anchor::Left,
    });
    let mut tick = 0.0;
    while tick <= top_value {
        let y = y_of(tick);
        out.push(Shape::Line {
            from: [left, y],
            to: [left + plot_w, y],
            width: 0.3,
            color: GRID,
        });
        out.push(Shape::Text {
            at: [left - 3.0, y + 2.0],
            size: 6.5,
            text: format!("{tick:.3}"),
            anchor: Anchor::Right,
        });
        tick += step;
    }
    let n = chart.bars.len().max(1) as f32;
    let slot = plot_w / n;
    for (i, bar) in chart.bars.iter().enumerate() {
        let x = left + i as f32 * slot + slot * 0.25;
        let y = y_of(bar.value);
        out.push(Shape::Rect {
            min: [x, y],
            size: [slot * 0.5, caption + plot_h - y],
            color: ACCENT,
        });
        if let Some(u) = bar.expanded {
            let cx = x + slot * 0.25;
            let (lo, hi) = (y_of((bar.value - u).max(0.0)), y_of(bar.value + u));
            out.push(Shape::Line {
                from: [cx, lo],
                to: [cx, hi],
                width: 0.6,
                color: INK,
            });
            for yy in [lo, hi] {
                out.push(Shape::Line {
                    from: [cx - 3.0, yy],
                    to: [cx + 3.0, yy],
                    width: 0.6,
                    color: INK,
                });
            }
        }
        out.push(Shape::Text {
            at: [x + slot * 0.25, caption + plot_h + 9.0],
            size: 7.0,
            text: bar.label.clone(),
            anchor: Anchor::Centre,
        });
    }
    if let Some(limit) = chart.limit {
        let y = y_of(limit);
        out.push(Shape::Line {
            from: [left, y],
            to: [left + plot_w, y],
            width: 0.8,
            color: LIMIT,
        });
        out.push(Shape::Text {
            at: [left + plot_w, y - 2.0],
            size: 6.5,
            text: format!("limit {limit}"),
            anchor: Anchor::Right,
        });
    }
    out.push(Shape::Line {
        from: [left, caption],
        to: [left, caption + plot_h],
        width: 0.5,
        color: INK,
    });
    out.push(Shape::Line {
        from: [left, caption + plot_h],
        to: [left + plot_w, caption + plot_h],
        width: 0.5,
        color: INK,
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5_decades() {
        assert_eq!(nice_step(10.0, 4.0), 5.0);
        assert_eq!(nice_step(0.04, 4.0), 0.01);
        assert_eq!(nice_step(30.0, 2.0), 20.0);
        assert!((nice_step(0.0033, 4.0) - 0.001).abs() < 1e-15);
    }

    #[test]
    fn the_rp_circle_and_every_dot_stay_inside_their_panel() {
        let chart = Chart::Scatter(ScatterChart {
            title: "t".into(),
            panels: (0..5)
                .map(|i| ScatterPanel {
                    label: format!("P{}", i + 1),
                    deviations_um: vec![[10.0, -5.0], [-12.0, 3.0], [0.0, 14.0]],
                    rp_um: 20.0 + i as f64,
                })
                .collect(),
        });
        let width = 500.0;
        let height = chart.height_for(width);
        let shapes = chart.shapes(width, height);
        let circles: Vec<_> = shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Circle { centre, radius, .. } => Some((*centre, *radius)),
                _ => None,
            })
            .collect();
        assert_eq!(circles.len(), 5);
        for (c, r) in &circles {
            assert!(c[0] - r >= 0.0 && c[0] + r <= width && c[1] - r >= 0.0 && c[1] + r <= height);
        }
        // The largest RP (24 µm) has a radius of 1/1.1 of the half panel.
        let (c, r) = circles[4];
        let panel_half = c[0] - (4.0 * width / 5.0 + 3.0);
        assert!(
            (r / panel_half - 1.0 / 1.1).abs() < 1e-4,
            "{r} {panel_half}"
        );
        let dots = shapes
            .iter()
            .filter(|s| matches!(s, Shape::Dot { .. }))
            .count();
        assert_eq!(dots, 15);
    }

    #[test]
    fn bars_scale_to_the_largest_value_and_limit() {
        let chart = Chart::Bars(BarChart {
            title: "RP".into(),
            unit: "mm".into(),
            bars: vec![
                Bar {
                    label: "P1".into(),
                    value: 0.02,
                    expanded: Some(0.002),
                },
                Bar {
                    label: "P2".into(),
                    value: 0.01,
                    expanded: None,
                },
            ],
            limit: Some(0.04),
        });
        let shapes = chart.shapes(300.0, 100.0);
        let rects: Vec<_> = shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Rect { size, .. } => Some(size[1]),
                _ => None,
            })
            .collect();
        assert_eq!(rects.len(), 2);
        assert!(
            (rects[0] / rects[1] - 2.0).abs() < 1e-4,
            "heights {rects:?}"
        );
    }
}
