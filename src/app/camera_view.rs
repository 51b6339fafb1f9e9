//! The camera view: an image with zoom (wheel about the cursor, fit, 1:1,
//! up to 32x with a pixel grid), pan (drag), a cursor readout in the
//! FORMATS.md pixel convention, and an overlay layer.
//!
//! The view owns only display state (texture, transform, display range);
//! the image itself is shared (`Arc`) with whatever produced it.

use std::sync::Arc;

use egui::{Color32, ColorImage, Rect, Sense, Stroke, TextureHandle, TextureOptions, Vec2};

use super::overlay::OverlayLayer;
use super::view_transform::{ViewTransform, GRID_ZOOM};
use crate::pipeline::image::GrayImage;

/// How gray values map to display brightness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisplayRange {
    /// 0 → black, the saturation value → white.
    #[default]
    Full,
    /// The image's darkest value → black, its brightest → white.
    MinMax,
}

/// What the cursor points at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CursorReadout {
    /// Image x (column) coordinate.
    pub x: f64,
    /// Image y (row) coordinate.
    pub y: f64,
    /// The gray value of the pixel under the cursor, if inside the image.
    pub gray: Option<u16>,
}

impl CursorReadout {
    /// The status text: `x 812.431  y 640.118  gray 203`.
    pub fn text(&self) -> String {
        match self.gray {
            Some(g) => format!("x {:.3}  y {:.3}  gray {g}", self.x, self.y),
            None => format!("x {:.3}  y {:.3}", self.x, self.y),
        }
    }
}

/// The camera view's state.
#[derive(Default)]
pub struct CameraView {
    image: Option<Arc<GrayImage>>,
    texture: Option<TextureHandle>,
    texture_stale: bool,
    /// Display mapping of gray values.
    pub display: DisplayRange,
    transform: Option<ViewTransform>,
    fit_pending: bool,
    /// The view is at "fit" (not zoomed or panned by the user since), so
    /// it fits again when the view changes size.
    fitted: bool,
    /// The view's size at the last frame (points).
    last_size: Option<Vec2>,
    pending_zoom: Option<f32>,
    pending_look: Option<(f64, f64, f32)>,
    /// The latest cursor readout (None when the cursor is outside).
    pub cursor: Option<CursorReadout>,
    /// Overlays drawn over the image.
    pub overlays: OverlayLayer,
}

impl CameraView {
    /// Shows `image`, fitted to the view.
    pub fn set_image(&mut self, image: Arc<GrayImage>) {
        self.image = Some(image);
        self.texture_stale = true;
        self.fit_pending = true;
    }

    /// The image shown, if any.
    pub fn image(&self) -> Option<&Arc<GrayImage>> {
        self.image.as_ref()
    }

    /// The current zoom (screen points per pixel), once drawn.
    pub fn zoom(&self) -> Option<f32> {
        self.transform.map(|t| t.zoom)
    }

    /// Centres the image pixel (`x`, `y`) at `zoom` on the next frame.
    pub fn look_at(&mut self, x: f64, y: f64, zoom: f32) {
        self.pending_look = Some((x, y, zoom));
    }

    fn texture(&mut self, ctx: &egui::Context) -> Option<TextureHandle> {
        let image = self.image.as_ref()?;
        if self.texture_stale || self.texture.is_none() {
            let (lo, hi) = match self.display {
                DisplayRange::Full => (0u16, image.saturation()),
                DisplayRange::MinMax => {
                    let lo = image.data().iter().copied().min().unwrap_or(0);
                    let hi = image.data().iter().copied().max().unwrap_or(1);
                    (lo, hi.max(lo + 1))
                }
            };
            let span = (hi - lo) as f32;
            let gray: Vec<u8> = image
                .data()
                .iter()
                .map(|&v| {
                    ((v.saturating_sub(lo)) as f32 / span * 255.0)
                        .round()
                        .min(255.0) as u8
                })
                .collect();
            let color =
                ColorImage::from_gray([image.width() as usize, image.height() as usize], &gray);
            self.texture = Some(ctx.load_texture("camera-view", color, TextureOptions::NEAREST));
            self.texture_stale = false;
        }
        self.texture.clone()
    }

    /// Draws the toolbar and the view into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        // Wrapped: in the narrow side-by-side views (Laser cross rig,
        // Stereo) the readouts go to a second line instead of being cut.
        ui.horizontal_wrapped(|ui| {
            let has_image = self.image.is_some();
            ui.add_enabled_ui(has_image, |ui| {
                if ui
                    .button("Fit")
                    .on_hover_text("Show the whole image")
                    .clicked()
                {
                    self.fit_pending = true;
                }
                if ui
                    .button("1:1")
                    .on_hover_text("One image pixel per screen point")
                    .clicked()
                {
                    self.pending_zoom = Some(1.0);
                }
                if ui.button("8x").clicked() {
                    self.pending_zoom = Some(8.0);
                }
                if ui.button("32x").clicked() {
                    self.pending_zoom = Some(32.0);
                }
                let before = self.display;
                egui::ComboBox::new("display-range", "Display")
                    .selected_text(match self.display {
                        DisplayRange::Full => "Full range",
                        DisplayRange::MinMax => "Min–max",
                    })
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut self.display, DisplayRange::Full, "Full range");
                        ui.selectable_value(&mut self.display, DisplayRange::MinMax, "Min–max");
                    });
                if before != self.display {
                    self.texture_stale = true;
                }
            });
            // Each readout stays whole when the toolbar wraps.
            if let Some(t) = self.transform {
                ui.add(egui::Label::new(format!("zoom {:.3}x", t.zoom)).extend());
            }
            if let Some(img) = &self.image {
                let size = format!(
                    "{}x{} {}-bit",
                    img.width(),
                    img.height(),
                    if img.saturation() > 255 { 16 } else { 8 }
                );
                ui.add(egui::Label::new(size).extend());
            }
            if let Some(c) = self.cursor {
                ui.monospace(c.text());
            }
        });
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(24));
        let Some(texture) = self.texture(ui.ctx()) else {
            self.cursor = None;
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "No image. File > Open image…, or drop a PNG/TIFF here.",
                egui::FontId::proportional(15.0),
                Color32::from_gray(170),
            );
            return;
        };
        let (width, height) = (texture.size()[0] as u32, texture.size()[1] as u32);
        let resized = self.last_size.is_some_and(|s| s != rect.size());
        self.last_size = Some(rect.size());
        let refit = self.fit_pending || (self.fitted && resized);
        let mut t = match self.transform {
            Some(t) if !refit => t,
            _ => {
                self.fitted = true;
                ViewTransform::fit(rect, width, height)
            }
        };
        self.fit_pending = false;
        let before_user = t;
        if let Some(zoom) = self.pending_zoom.take() {
            t = t.zoomed_about(rect.center(), zoom / t.zoom);
        }
        if let Some((x, y, zoom)) = self.pending_look.take() {
            let centred = ViewTransform {
                origin: rect.center(),
                zoom,
            };
            t = centred.panned(-Vec2::new(x as f32, y as f32) * zoom);
        }
        if response.dragged() {
            t = t.panned(response.drag_delta());
        }
        if let Some(hover) = response.hover_pos() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                t = t.zoomed_about(hover, (scroll / 200.0).exp());
            }
            let (x, y) = t.to_image(hover);
            let image = self.image.as_ref();
            let gray = ViewTransform::pixel_at(x, y, width, height)
                .and_then(|(c, r)| image.and_then(|img| img.get(c, r)));
            self.cursor = Some(CursorReadout { x, y, gray });
        } else {
            self.cursor = None;
        }
        if t != before_user {
            self.fitted = false;
        }
        if response.double_clicked() {
            t = ViewTransform::fit(rect, width, height);
            self.fitted = true;
        }
        if self.transform != Some(t) {
            // The toolbar above shows the zoom of the previous transform.
            ui.ctx().request_repaint();
        }
        self.transform = Some(t);

        let image_rect = t.image_rect(width, height);
        painter.image(
            texture.id(),
            image_rect,
            Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            Color32::WHITE,
        );
        if t.zoom >= GRID_ZOOM {
            paint_pixel_grid(&painter, &t, rect, width, height);
        }
        // Infinite lines end at the image border, not the view's.
        self.overlays
            .paint(&painter, &t, rect.intersect(image_rect));
    }
}

/// Pixel borders at x = j − 0.5, y = i − 0.5 over the visible part.
fn paint_pixel_grid(
    painter: &egui::Painter,
    t: &ViewTransform,
    clip: Rect,
    width: u32,
    height: u32,
) {
    let stroke = Stroke::new(1.0, Color32::from_rgba_unmultiplied(128, 128, 128, 90));
    let (x0, y0) = t.to_image(clip.min);
    let (x1, y1) = t.to_image(clip.max);
    let cols = (x0 + 0.5).floor().max(0.0) as u32..=((x1 + 0.5).ceil().min(width as f64)) as u32;
    let rows = (y0 + 0.5).floor().max(0.0) as u32..=((y1 + 0.5).ceil().min(height as f64)) as u32;
    let top = t.to_screen(0.0, (*rows.start() as f64) - 0.5).y;
    let bottom = t.to_screen(0.0, (*rows.end() as f64) - 0.5).y;
    let left = t.to_screen((*cols.start() as f64) - 0.5, 0.0).x;
    let right = t.to_screen((*cols.end() as f64) - 0.5, 0.0).x;
    for j in cols {
        let x = t.to_screen(j as f64 - 0.5, 0.0).x;
        painter.line_segment([egui::pos2(x, top), egui::pos2(x, bottom)], stroke);
    }
    for i in rows {
        let y = t.to_screen(0.0, i as f64 - 0.5).y;
        painter.line_segment([egui::pos2(left, y), egui::pos2(right, y)], stroke);
    }
}
