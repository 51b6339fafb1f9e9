//! The camera views: each capture's frames with the located ellipses and
//! their ids, and the Images & points layout (images above, the 3D views
//! and the points table below).

use egui::Ui;

use super::plots::top_and_side_views;
use super::tables::{bias_summary, points_table};
use super::{StereoPanel, MATCHED, UNMATCHED};
use crate::app::overlay::Shape;
use crate::workflows::job::JobError;
use crate::workflows::stereo_capture::StereoCapture;

impl StereoPanel {
    pub(super) fn apply(&mut self, result: Result<StereoCapture, JobError>) {
        match result {
            Ok(capture) => {
                for (k, view) in self.cameras.iter_mut().enumerate() {
                    if let Some(img) = capture.images.get(k) {
                        view.set_image(img.clone());
                    }
                    // At fit zoom an 8 px target is 2 screen points: open
                    // at 1:1 on the middle of the located targets instead.
                    if let Some(report) = capture.reports.get(k).filter(|r| !r.targets.is_empty()) {
                        let n = report.targets.len() as f64;
                        let mx = report.targets.iter().map(|t| t.x).sum::<f64>() / n;
                        let my = report.targets.iter().map(|t| t.y).sum::<f64>() / n;
                        view.look_at(mx, my, 1.0);
                    }
                    view.overlays.items.clear();
                    if let Some(report) = capture.reports.get(k) {
                        for (n, t) in report.targets.iter().enumerate() {
                            let point = capture.points.iter().find(|p| p.detections[k] == n);
                            let color = if point.is_some() { MATCHED } else { UNMATCHED };
                            view.overlays.push(
                                Shape::Ellipse {
                                    center: (t.x, t.y),
                                    semi_major: t.semi_major,
                                    semi_minor: t.semi_minor,
                                    angle_deg: t.angle_deg,
                                },
                                color,
                                1.5,
                            );
                            let label = match point.and_then(|p| p.id) {
                                Some(id) => format!("T{id}"),
                                None if point.is_some() => "T?".to_string(),
                                None => "unmatched".to_string(),
                            };
                            view.overlays.push(
                                Shape::Label {
                                    x: t.x + t.semi_major + 6.0,
                                    y: t.y - t.semi_major - 18.0,
                                    text: label,
                                },
                                color,
                                1.0,
                            );
                        }
                    }
                }
                self.capture = Some(capture);
            }
            Err(JobError::Cancelled) => self.error = Some("capture cancelled".into()),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    pub(super) fn points_ui(&mut self, ui: &mut Ui) {
        let Some(capture) = &self.capture else {
            return;
        };
        let corrected = self.correct_bias;
        if corrected {
            match &capture.correction_error {
                Some(e) => {
                    ui.colored_label(ui.visuals().warn_fg_color, e);
                }
                None => {
                    ui.label(bias_summary(capture));
                }
            }
        }
        let avail = ui.available_size();
        let image_h = (avail.y * 0.5).max(150.0);
        let half_w = (avail.x - ui.spacing().item_spacing.x) / 2.0;
        ui.horizontal(|ui| {
            for (k, view) in self.cameras.iter_mut().enumerate() {
                ui.allocate_ui(egui::vec2(half_w, image_h), |ui| {
                    // Both views have a "Display" combo box: separate ids.
                    ui.push_id(("stereo-camera", k), |ui| {
                        ui.vertical(|ui| {
                            ui.strong(format!("Camera {k}"));
                            view.ui(ui);
                        });
                    });
                });
            }
        });
        ui.separator();
        let rest_h = ui.available_height();
        let plot_w = (ui.available_width() * 0.18).max(160.0);
        ui.horizontal(|ui| {
            top_and_side_views(ui, capture, corrected, plot_w, rest_h - 24.0);
            ui.vertical(|ui| {
                ui.strong("Triangulated targets (rig frame)");
                egui::ScrollArea::both()
                    .id_salt("stereo-points-table")
                    .max_height(rest_h - 24.0)
                    .show(ui, |ui| points_table(ui, capture, corrected));
            });
        });
    }
}
