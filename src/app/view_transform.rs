//! The mapping between image coordinates and screen points of the camera
//! view, kept apart from drawing so that it can be tested exactly.
//!
//! Image coordinates follow FORMATS.md: the centre of the top-left pixel is
//! (0, 0) and pixel (row i, col j) covers [j−0.5, j+0.5] × [i−0.5, i+0.5].
//! The view is described by the screen position of image point (0, 0) and
//! the zoom (screen points per image pixel):
//!
//! screen = origin + zoom · (x, y).
//!
//! So the texture of a w × h image is painted on the rectangle from
//! image (−0.5, −0.5) to (w − 0.5, h − 0.5), and an overlay marker at an
//! integer coordinate lands exactly in the middle of its pixel at any zoom.
//! Overlays are converted from f64 at this edge only.

use egui::{Pos2, Rect, Vec2};

/// Smallest zoom (screen points per pixel).
pub const MIN_ZOOM: f32 = 1.0 / 64.0;
/// Largest zoom: 32x, where single pixels are 32 points wide.
pub const MAX_ZOOM: f32 = 32.0;
/// From this zoom on the pixel grid is drawn.
pub const GRID_ZOOM: f32 = 8.0;

/// Image ↔ screen mapping of the camera view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewTransform {
    /// Screen position of image point (0, 0) (the top-left pixel's centre).
    pub origin: Pos2,
    /// Screen points per image pixel.
    pub zoom: f32,
}

impl ViewTransform {
    /// The screen point of image point (x, y).
    pub fn to_screen(&self, x: f64, y: f64) -> Pos2 {
        // Subtract in f64 first so that large coordinates at high zoom keep
        // their sub-pixel part.
        Pos2::new(
            (self.origin.x as f64 + self.zoom as f64 * x) as f32,
            (self.origin.y as f64 + self.zoom as f64 * y) as f32,
        )
    }

    /// The image point under screen point `p`.
    pub fn to_image(&self, p: Pos2) -> (f64, f64) {
        (
            (p.x as f64 - self.origin.x as f64) / self.zoom as f64,
            (p.y as f64 - self.origin.y as f64) / self.zoom as f64,
        )
    }

    /// The screen rectangle covered by a `width` × `height` image.
    pub fn image_rect(&self, width: u32, height: u32) -> Rect {
        Rect::from_min_max(
            self.to_screen(-0.5, -0.5),
            self.to_screen(width as f64 - 0.5, height as f64 - 0.5),
        )
    }

    /// The transform that shows the whole image centred in `viewport`.
    pub fn fit(viewport: Rect, width: u32, height: u32) -> Self {
        let zoom = (viewport.width() / width.max(1) as f32)
            .min(viewport.height() / height.max(1) as f32)
            .clamp(MIN_ZOOM, MAX_ZOOM);
        Self::centred(viewport, width, height, zoom)
    }

    /// The transform at `zoom` with the image centre at the viewport centre.
    pub fn centred(viewport: Rect, width: u32, height: u32, zoom: f32) -> Self {
        let centre = Vec2::new(width as f32 - 1.0, height as f32 - 1.0) * 0.5;
        Self {
            origin: viewport.center() - centre * zoom,
            zoom,
        }
    }

    /// Zooms by `factor` keeping the image point under `anchor` fixed.
    pub fn zoomed_about(&self, anchor: Pos2, factor: f32) -> Self {
        let zoom = (self.zoom * factor).clamp(MIN_ZOOM, MAX_ZOOM);
        let (x, y) = self.to_image(anchor);
        Self {
            origin: Pos2::new(anchor.x - zoom * x as f32, anchor.y - zoom * y as f32),
            zoom,
        }
    }

    /// Shifted by a screen-space `delta` (panning).
    pub fn panned(&self, delta: Vec2) -> Self {
        Self {
            origin: self.origin + delta,
            zoom: self.zoom,
        }
    }

    /// The integer pixel (col, row) under image point (x, y), if inside a
    /// `width` × `height` image (pixel j covers [j − 0.5, j + 0.5)).
    pub fn pixel_at(x: f64, y: f64, width: u32, height: u32) -> Option<(u32, u32)> {
        let col = (x + 0.5).floor();
        let row = (y + 0.5).floor();
        (col >= 0.0 && row >= 0.0 && col < width as f64 && row < height as f64)
            .then_some((col as u32, row as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_centre_marker_sits_in_the_middle_of_its_pixel_at_every_zoom() {
        for &zoom in &[0.25f32, 1.0, 3.0, 8.0, 32.0] {
            let t = ViewTransform {
                origin: Pos2::new(100.25, 40.5),
                zoom,
            };
            let img = t.image_rect(640, 480);
            // Pixel (row 7, col 11) covers this screen rectangle:
            let left = img.min.x + 11.0 * zoom;
            let top = img.min.y + 7.0 * zoom;
            let marker = t.to_screen(11.0, 7.0);
            assert!((marker.x - (left + zoom / 2.0)).abs() < 1e-4, "zoom {zoom}");
            assert!((marker.y - (top + zoom / 2.0)).abs() < 1e-4, "zoom {zoom}");
        }
    }

    #[test]
    fn round_trip_and_zoom_about_keep_the_anchor() {
        let t = ViewTransform {
            origin: Pos2::new(-300.0, 12.0),
            zoom: 2.5,
        };
        let (x, y) = t.to_image(Pos2::new(333.0, 222.0));
        let p = t.to_screen(x, y);
        assert!((p.x - 333.0).abs() < 1e-4 && (p.y - 222.0).abs() < 1e-4);
        let anchor = Pos2::new(400.0, 300.0);
        let before = t.to_image(anchor);
        let z = t.zoomed_about(anchor, 4.0);
        let after = z.to_image(anchor);
        assert!((before.0 - after.0).abs() < 1e-3 && (before.1 - after.1).abs() < 1e-3);
        assert_eq!(z.zoom, 10.0);
        assert_eq!(t.zoomed_about(anchor, 1000.0).zoom, MAX_ZOOM);
    }

    #[test]
    fn fit_shows_the_whole_image_centred() {
        let viewport = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(800.0, 400.0));
        let t = ViewTransform::fit(viewport, 2048, 1536);
        let r = t.image_rect(2048, 1536);
        assert!(viewport.expand(1e-3).contains_rect(r));
        assert!((r.center().x - viewport.center().x).abs() < 1e-3);
        assert!((r.height() - 400.0).abs() < 1e-3, "height-limited fit");
    }

    #[test]
    fn pixel_under_a_point_uses_the_centre_convention() {
        assert_eq!(ViewTransform::pixel_at(-0.49, -0.5, 4, 4), Some((0, 0)));
        assert_eq!(ViewTransform::pixel_at(0.5, 2.49, 4, 4), Some((1, 2)));
        assert_eq!(ViewTransform::pixel_at(-0.51, 0.0, 4, 4), None);
        assert_eq!(ViewTransform::pixel_at(3.5, 0.0, 4, 4), None);
    }
}
