//! The "Targets" tab: circular (retro-reflective) targets in an image — a
//! virtual-rig frame or the Camera view's image — located with one of the
//! five methods of seed 001 or all of them, drawn (ellipse, centre, id) over
//! the image, listed with their 1σ centre uncertainty, and compared between
//! methods (centre differences per target, and the error against the
//! renderer's truth for a virtual frame, like the seed's study).
//!
//! All numbers come from [`crate::workflows::target_measurement`] (the
//! pipeline's locators, the error against the truth) and the virtual rig's
//! frame from the rig factory; this file arranges and draws them.

use std::sync::Arc;

use egui::Color32;

use super::image_measurement::{ImageMeasurement, Presented};
use super::image_source_bar::{source_bar, SourceLabels, SourceRequest};
use super::overlay::{OverlayLayer, Shape};
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{Method, Params, TargetReport, ThresholdUsed};
use crate::workflows::job::JobError;
use crate::workflows::target_measurement::{
    measure_targets, measure_virtual_frame, TargetMeasurement,
};

/// What a finished job hands back.
pub struct TargetsOutcome {
    /// The image measured.
    pub image: Arc<GrayImage>,
    /// One report per method run (the selected one, or all six).
    pub reports: Vec<TargetReport>,
    /// Per report, the RMS error against the renderer's truth (virtual frame).
    pub truth_rms_px: Vec<Option<f64>>,
    /// Whether the image came with the renderer's truth.
    pub has_truth: bool,
}

impl TargetsOutcome {
    fn new(image: Arc<GrayImage>, m: TargetMeasurement) -> Self {
        Self {
            image,
            reports: m.reports,
            truth_rms_px: m.truth_rms_px,
            has_truth: m.has_truth,
        }
    }
}

impl TargetsOutcome {
    /// The report drawn over the image: point-line if it was run.
    pub fn shown_report(&self) -> Option<&TargetReport> {
        self.reports
            .iter()
            .find(|r| r.method == Method::PointLine)
            .or(self.reports.first())
    }
}

impl Presented for TargetsOutcome {
    fn image(&self) -> Arc<GrayImage> {
        self.image.clone()
    }

    fn overlays(&self) -> OverlayLayer {
        overlays(self.shown_report())
    }
}

/// The tab's state.
pub struct TargetsPanel {
    /// The method shown; `None` runs all of them.
    pub method: Option<Method>,
    /// Seed of the virtual frame.
    pub seed: u64,
    /// The image, its overlays, the last outcome and the running job.
    pub measurement: ImageMeasurement<TargetsOutcome>,
}

impl Default for TargetsPanel {
    fn default() -> Self {
        Self {
            method: None,
            seed: 1,
            measurement: ImageMeasurement::default(),
        }
    }
}

impl TargetsPanel {
    /// Renders a virtual-rig frame and locates its targets in the background.
    pub fn measure_demo(&mut self, repaint: impl Fn() + Send + Sync + 'static) {
        let (seed, method) = (self.seed, self.method);
        self.measurement
            .spawn("Targets (virtual frame)", repaint, move |ctx| {
                ctx.progress(0.1, "rendering and locating");
                let (image, m) = measure_virtual_frame(seed, method)
                    .map_err(|e| JobError::Failed(e.to_string()))?;
                Ok(TargetsOutcome::new(Arc::new(image), m))
            });
    }

    /// Locates the targets of `image` in the background.
    pub fn measure_image(
        &mut self,
        image: Arc<GrayImage>,
        repaint: impl Fn() + Send + Sync + 'static,
    ) {
        let method = self.method;
        self.measurement.spawn("Targets", repaint, move |_| {
            let m = measure_targets(&image, method, &Params::default(), None)
                .map_err(|e| JobError::Failed(e.to_string()))?;
            Ok(TargetsOutcome::new(image, m))
        });
    }

    /// The running job, for the status bar.
    pub fn job_status(&self) -> Option<crate::workflows::job::JobStatus> {
        self.measurement.job_status()
    }

    /// Waits for the running job and applies it (tests only).
    pub fn finish_jobs_blocking(&mut self) {
        self.measurement.finish_blocking();
    }

    /// Draws the tab; `camera_image` is the Camera view's image, if any.
    pub fn ui(&mut self, ui: &mut egui::Ui, camera_image: Option<Arc<GrayImage>>) {
        self.measurement.poll();
        let repaint = {
            let c = ui.ctx().clone();
            move || c.request_repaint()
        };
        if self.measurement.is_untouched() {
            self.measure_demo(repaint.clone());
        }
        let labels = SourceLabels {
            render: "Render and locate",
            camera_image: "Locate in Camera view image",
        };
        let method = &mut self.method;
        let request = source_bar(
            ui,
            &mut self.seed,
            &labels,
            camera_image.is_some(),
            self.measurement.is_running(),
            |ui| {
                egui::ComboBox::new("targets-method", "Method")
                    .selected_text(method.map_or("all methods", |m| m.name()))
                    .show_ui(ui, |ui| {
                        ui.selectable_value(method, None, "all methods");
                        for m in Method::ALL {
                            ui.selectable_value(method, Some(m), m.name());
                        }
                    });
            },
        );
        match (request, camera_image) {
            (SourceRequest::Render, _) => self.measure_demo(repaint),
            (SourceRequest::CameraImage, Some(img)) => self.measure_image(img, repaint),
            _ => {}
        }
        egui::Panel::bottom("targets-table")
            .resizable(true)
            .min_size(340.0)
            .default_size(340.0)
            .show(ui, |ui| {
                egui::ScrollArea::both().show(ui, |ui| self.tables_ui(ui));
            });
        egui::CentralPanel::default().show(ui, |ui| self.measurement.view.ui(ui));
    }

    fn tables_ui(&self, ui: &mut egui::Ui) {
        if let Some(e) = &self.measurement.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let Some(outcome) = &self.measurement.outcome else {
            ui.label("Locating…");
            return;
        };
        let Some(main) = outcome.shown_report() else {
            return;
        };
        for w in &main.warnings {
            ui.colored_label(ui.visuals().warn_fg_color, w);
        }
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.strong(format!(
                    "{} targets ({})",
                    main.targets.len(),
                    main.method.name()
                ));
                if let Some(t) = &main.threshold {
                    ui.weak(threshold_text(t));
                }
                egui::Grid::new("targets-grid")
                    .striped(true)
                    .show(ui, |ui| {
                        for h in [
                            "id",
                            "x (px)",
                            "y (px)",
                            "a (px)",
                            "b (px)",
                            "angle (°)",
                            "σ centre (px)",
                            "area (px²)",
                            "at the border",
                        ] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for t in &main.targets {
                            ui.monospace(format!("T{}", t.id));
                            ui.monospace(format!("{:.4}", t.x));
                            ui.monospace(format!("{:.4}", t.y));
                            ui.monospace(format!("{:.3}", t.semi_major));
                            ui.monospace(format!("{:.3}", t.semi_minor));
                            ui.monospace(format!("{:.2}", t.angle_deg));
                            ui.monospace(t.sigma_px.map_or("-".into(), |s| format!("{s:.4}")));
                            ui.monospace(t.area_px.to_string());
                            ui.monospace(if t.partial.is_some() { "partial" } else { "no" });
                            ui.end_row();
                        }
                    });
            });
            if outcome.reports.len() > 1 {
                ui.separator();
                ui.vertical(|ui| comparison_ui(ui, outcome, main));
            }
        });
    }
}

/// Per target, each method's centre minus the point-line centre (px), and,
/// for a virtual frame, each method's RMS error against the truth.
fn comparison_ui(ui: &mut egui::Ui, outcome: &TargetsOutcome, main: &TargetReport) {
    ui.strong("Method comparison: each method's centre minus the point-line centre, Δx Δy (px)");
    egui::Grid::new("targets-compare")
        .striped(true)
        .show(ui, |ui| {
            ui.strong("id");
            for r in &outcome.reports {
                ui.strong(r.method.name());
            }
            ui.end_row();
            if outcome.has_truth {
                ui.strong("RMS vs truth (px)");
                for rms in &outcome.truth_rms_px {
                    ui.monospace(rms.map_or("-".into(), |e| format!("{e:.4}")));
                }
                ui.end_row();
            }
            for t in &main.targets {
                ui.monospace(format!("T{}", t.id));
                for r in &outcome.reports {
                    let text = r
                        .targets
                        .iter()
                        .find(|u| u.id == t.id)
                        .map_or("-".into(), |u| {
                            format!("{:+.3} {:+.3}", u.x - t.x, u.y - t.y)
                        });
                    ui.monospace(text);
                }
                ui.end_row();
            }
        });
}

fn overlays(report: Option<&TargetReport>) -> OverlayLayer {
    let mut layer = OverlayLayer::default();
    let Some(r) = report else { return layer };
    for t in &r.targets {
        let color = if t.partial.is_some() {
            Color32::from_rgb(240, 160, 40)
        } else {
            Color32::from_rgb(60, 220, 90)
        };
        layer.push(
            Shape::Ellipse {
                center: (t.x, t.y),
                semi_major: t.semi_major,
                semi_minor: t.semi_minor,
                angle_deg: t.angle_deg,
            },
            color,
            1.0,
        );
        layer.point(t.x, t.y, Color32::YELLOW);
        layer.push(
            Shape::Label {
                x: t.x + t.semi_major + 2.0,
                y: t.y - t.semi_major - 2.0,
                text: format!("T{}", t.id),
            },
            color,
            1.0,
        );
    }
    layer
}

/// How the detection threshold came about, for the engineer reading the
/// table (a raised threshold means a noisy background next to the targets).
pub fn threshold_text(t: &ThresholdUsed) -> String {
    match t {
        ThresholdUsed::Fixed(v) => format!("threshold {v} (fixed)"),
        ThresholdUsed::Automatic(a) if a.raised() => format!(
            "threshold {}: Otsu's {} raised to background {:.1} + {} × noise {:.2}",
            a.threshold, a.otsu, a.background, a.floor_sigmas, a.noise_sigma
        ),
        ThresholdUsed::Automatic(a) => format!(
            "threshold {} (Otsu; background {:.1}, noise {:.2})",
            a.threshold, a.background, a.noise_sigma
        ),
    }
}
