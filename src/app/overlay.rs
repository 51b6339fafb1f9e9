//! Overlay primitives drawn over a camera image, given in image coordinates
//! (FORMATS.md pixel convention, f64) and painted at their exact sub-pixel
//! position at every zoom. Panels turn pipeline results (stripe centres,
//! fitted lines, ellipses, target ids) into an [`OverlayLayer`]; the camera
//! view paints it.

use egui::{Color32, Painter, Pos2, Rect, Stroke, Vec2};

use super::view_transform::ViewTransform;

/// One thing to draw, in image coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A point marker (a small cross of fixed screen size).
    Point {
        /// Column coordinate.
        x: f64,
        /// Row coordinate.
        y: f64,
    },
    /// A small filled dot, for dense point sets (stripe section centres)
    /// where crosses would merge into a band and hide the image.
    Dot {
        /// Column coordinate.
        x: f64,
        /// Row coordinate.
        y: f64,
    },
    /// A line segment from `a` to `b`.
    Segment {
        /// Start (x, y).
        a: (f64, f64),
        /// End (x, y).
        b: (f64, f64),
    },
    /// An infinite line through `point` with direction angle `angle_deg`
    /// (from +x towards +y), clipped to the view.
    Line {
        /// A point on the line.
        point: (f64, f64),
        /// Direction from +x towards +y (deg).
        angle_deg: f64,
    },
    /// An ellipse.
    Ellipse {
        /// Centre (x, y).
        center: (f64, f64),
        /// Semi-major axis (px).
        semi_major: f64,
        /// Semi-minor axis (px).
        semi_minor: f64,
        /// Major-axis direction from +x towards +y (deg).
        angle_deg: f64,
    },
    /// A text label with its top-left corner at (x, y).
    Label {
        /// Column coordinate.
        x: f64,
        /// Row coordinate.
        y: f64,
        /// The text.
        text: String,
    },
}

/// A shape with its colour and stroke width (screen points).
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// What to draw.
    pub shape: Shape,
    /// Colour.
    pub color: Color32,
    /// Stroke width in screen points.
    pub width: f32,
}

/// An ordered list of overlays, drawn first to last.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OverlayLayer {
    /// The overlays.
    pub items: Vec<Overlay>,
}

impl OverlayLayer {
    /// Adds a shape.
    pub fn push(&mut self, shape: Shape, color: Color32, width: f32) {
        self.items.push(Overlay {
            shape,
            color,
            width,
        });
    }

    /// Adds a point marker.
    pub fn point(&mut self, x: f64, y: f64, color: Color32) {
        self.push(Shape::Point { x, y }, color, 1.5);
    }

    /// Paints every overlay with `transform`, clipped to `clip`.
    pub fn paint(&self, painter: &Painter, transform: &ViewTransform, clip: Rect) {
        for item in &self.items {
            paint_one(painter, transform, clip, item);
        }
    }
}

fn paint_one(painter: &Painter, t: &ViewTransform, clip: Rect, item: &Overlay) {
    let stroke = Stroke::new(item.width, item.color);
    match &item.shape {
        Shape::Point { x, y } => {
            let p = t.to_screen(*x, *y);
            // 4 screen points at low zoom so that it stays visible; at high
            // zoom 0.3 px, so that its place inside the pixel stays readable.
            let r = (0.3 * t.zoom).max(4.0);
            painter.line_segment([p - Vec2::new(r, 0.0), p + Vec2::new(r, 0.0)], stroke);
            painter.line_segment([p - Vec2::new(0.0, r), p + Vec2::new(0.0, r)], stroke);
        }
        Shape::Dot { x, y } => {
            // `width` is the radius at low zoom; at high zoom 0.1 px so the
            // sub-pixel place stays readable.
            let r = (0.1 * t.zoom).max(item.width);
            painter.circle_filled(t.to_screen(*x, *y), r, item.color);
        }
        Shape::Segment { a, b } => {
            painter.line_segment([t.to_screen(a.0, a.1), t.to_screen(b.0, b.1)], stroke);
        }
        Shape::Line { point, angle_deg } => {
            if let Some([a, b]) =
                clip_line(t.to_screen(point.0, point.1), angle_deg.to_radians(), clip)
            {
                painter.line_segment([a, b], stroke);
            }
        }
        Shape::Ellipse {
            center,
            semi_major,
            semi_minor,
            angle_deg,
        } => {
            let (s, c) = angle_deg.to_radians().sin_cos();
            // Enough segments that the chord error stays below 0.1 point.
            let radius_pt = (*semi_major * t.zoom as f64).max(1.0);
            let n = ((std::f64::consts::PI / (0.2 / radius_pt).sqrt().acos().max(1e-3)) as usize)
                .clamp(16, 720);
            let points: Vec<Pos2> = (0..n)
                .map(|k| {
                    let phi = k as f64 / n as f64 * std::f64::consts::TAU;
                    let (u, v) = (semi_major * phi.cos(), semi_minor * phi.sin());
                    t.to_screen(center.0 + c * u - s * v, center.1 + s * u + c * v)
                })
                .collect();
            painter.add(egui::Shape::closed_line(points, stroke));
        }
        Shape::Label { x, y, text } => {
            painter.text(
                t.to_screen(*x, *y),
                egui::Align2::LEFT_TOP,
                text,
                egui::FontId::monospace(12.0),
                item.color,
            );
        }
    }
}

/// The part of the infinite line through `p` with direction `angle_rad`
/// inside `clip` (Liang–Barsky against the rectangle), or `None`.
pub fn clip_line(p: Pos2, angle_rad: f64, clip: Rect) -> Option<[Pos2; 2]> {
    let (dy, dx) = angle_rad.sin_cos();
    let (px, py) = (p.x as f64, p.y as f64);
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for (d, lo, hi, v) in [
        (dx, clip.min.x as f64, clip.max.x as f64, px),
        (dy, clip.min.y as f64, clip.max.y as f64, py),
    ] {
        if d.abs() < 1e-12 {
            if v < lo || v > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - v) / d, (hi - v) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 <= t1 && t0.is_finite() && t1.is_finite()).then(|| {
        [
            Pos2::new((px + t0 * dx) as f32, (py + t0 * dy) as f32),
            Pos2::new((px + t1 * dx) as f32, (py + t1 * dy) as f32),
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinite_lines_are_clipped_to_the_view() {
        let clip = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(100.0, 50.0));
        let [a, b] = clip_line(Pos2::new(50.0, 25.0), 0.0, clip).unwrap();
        assert_eq!((a, b), (Pos2::new(0.0, 25.0), Pos2::new(100.0, 25.0)));
        let [a, b] = clip_line(Pos2::new(50.0, 25.0), std::f64::consts::FRAC_PI_2, clip).unwrap();
        assert!((a.x - 50.0).abs() < 1e-4 && a.y.abs() < 1e-4 && (b.y - 50.0).abs() < 1e-4);
        let [a, b] = clip_line(Pos2::new(0.0, 0.0), 45f64.to_radians(), clip).unwrap();
        assert!(a.x.abs() < 1e-4 && (b.x - 50.0).abs() < 1e-3 && (b.y - 50.0).abs() < 1e-3);
        assert!(clip_line(Pos2::new(50.0, 80.0), 0.0, clip).is_none());
    }
}
