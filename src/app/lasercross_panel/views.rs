//! The three camera views side by side, with the found crosses (or the
//! dot grids of the screen calibration) overlaid.

use egui::Color32;

use super::{LaserCrossPanel, ViewMode};
use crate::app::camera_view::CameraView;
use crate::app::overlay::Shape;
use crate::pipeline::lasercross::ScreenId;
use crate::pipeline::stripe::CrossResult;

/// A camera pixel coordinate in the binned display image (pixel centres
/// at integers in both, FORMATS.md).
pub(super) fn to_display(x: f64, bin: u32) -> f64 {
    let f = bin.max(1) as f64;
    (x - (f - 1.0) / 2.0) / f
}

/// Section centres (every 100th, outliers all), fitted lines and the centre.
pub(super) fn push_cross_overlays(view: &mut CameraView, r: &CrossResult, bin: u32) {
    let d = |x: f64| to_display(x, bin);
    let inlier = Color32::from_rgb(250, 220, 60);
    let outlier = Color32::from_rgb(240, 60, 60);
    for line in [&r.h_line, &r.v_line] {
        for (k, p) in line.points.iter().enumerate() {
            if !p.inlier {
                view.overlays
                    .point(d(p.point.x_px), d(p.point.y_px), outlier);
            } else if k % 100 == 0 {
                view.overlays
                    .point(d(p.point.x_px), d(p.point.y_px), inlier);
            }
        }
    }
    for (line, color) in [
        (&r.h_line, Color32::from_rgb(80, 200, 255)),
        (&r.v_line, Color32::from_rgb(230, 110, 255)),
    ] {
        view.overlays.push(
            Shape::Line {
                point: (d(line.fit.point_x_px), d(line.fit.point_y_px)),
                angle_deg: line.fit.dir_y.atan2(line.fit.dir_x).to_degrees(),
            },
            color,
            1.0,
        );
    }
    let g = &r.geometry;
    view.overlays.push(
        Shape::Point {
            x: d(g.center_x_px),
            y: d(g.center_y_px),
        },
        Color32::from_rgb(60, 255, 120),
        2.0,
    );
}

impl LaserCrossPanel {
    /// The row of the three camera views.
    pub(super) fn views_row(&mut self, ui: &mut egui::Ui) {
        if self.screens_calibrated.is_some() {
            ui.horizontal(|ui| {
                ui.label("Show:");
                ui.radio_value(&mut self.view_mode, ViewMode::Crosses, "Laser crosses");
                ui.radio_value(&mut self.view_mode, ViewMode::DotGrids, "Dot grids");
            });
        }
        let grids = self.view_mode == ViewMode::DotGrids && self.screens_calibrated.is_some();
        let view_height = (ui.available_height() * 0.45).clamp(160.0, 420.0);
        // Each view draws into a child of a fixed rectangle, clipped to it:
        // the camera toolbar is wider than a third of a small window, and
        // its overflow must not push the next view (or the panel) wider.
        let (row, _) = ui.allocate_exact_size(
            egui::vec2(ui.available_width(), view_height + 52.0),
            egui::Sense::hover(),
        );
        let gap = ui.spacing().item_spacing.x;
        let each = (row.width() - 2.0 * gap) / 3.0;
        for id in ScreenId::ALL {
            let x0 = row.min.x + id.index() as f32 * (each + gap);
            let rect = egui::Rect::from_min_size(
                egui::pos2(x0, row.min.y),
                egui::vec2(each, row.height()),
            );
            let mut child = ui.new_child(
                egui::UiBuilder::new()
                    .max_rect(rect)
                    .id_salt(("lasercross-view", id.index()))
                    .layout(egui::Layout::top_down(egui::Align::Min)),
            );
            child.set_clip_rect(rect.intersect(ui.clip_rect()));
            child.strong(format!("Screen {id}"));
            let bin = if grids {
                child.small(self.grid_caption(id));
                self.screens_calibrated
                    .as_ref()
                    .map_or(1, |s| s[id.index()].display_bin)
            } else {
                child.small(self.cross_caption(id));
                self.latest_frame.as_ref().map_or(1, |f| f.display_bin)
            };
            if bin > 1 {
                child.small(format!(
                    "shown {bin}×{bin} binned (GPU texture limit); cursor in binned px"
                ));
            }
            if grids {
                self.grid_views[id.index()].ui(&mut child);
            } else {
                self.views[id.index()].ui(&mut child);
            }
        }
    }

    fn grid_caption(&self, id: ScreenId) -> String {
        let Some(screens) = &self.screens_calibrated else {
            return String::new();
        };
        let r = &screens[id.index()].result;
        format!(
            "dot grid: {} dots used ({} partial, {} off the lattice), RMS {:.3} µm; residuals ×{}",
            r.calibration.dots,
            r.partial,
            r.off_lattice,
            r.calibration.rms_um,
            screens[id.index()].residual_scale
        )
    }

    pub(super) fn cross_caption(&self, id: ScreenId) -> String {
        let Some(frame) = &self.latest_frame else {
            return "no image yet".into();
        };
        let g = &frame.pose.found.results[id.index()].geometry;
        format!(
            "centre ({:.3}, {:.3}) px, fit σ ({:.4}, {:.4}) px; h {:.4}°, v {:.4}°",
            g.center_x_px,
            g.center_y_px,
            g.sigma_center_x_px,
            g.sigma_center_y_px,
            g.h_angle_deg,
            g.v_angle_deg
        )
    }
}
