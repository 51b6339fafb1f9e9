//! The "Laser cross" tab: find the laser cross in an image (a rendered
//! virtual-rig image, or the image of the Camera view) with a selectable
//! centre method, and show the section centres (bisquare inliers and
//! rejected outliers), both fitted centrelines, the cross centre, the tilt
//! with its uncertainty, and the residuals along each line.
//!
//! All numbers come from [`crate::workflows::cross_measurement`] (the
//! stripe pipeline, the errors against the drawn cross) and the demo image
//! from the rig factory; this file arranges and draws them.

use std::sync::Arc;

use egui::Color32;
use egui_plot::{Legend, Plot, PlotPoints, Points};

use super::image_measurement::{ImageMeasurement, Presented};
use super::image_source_bar::{source_bar, SourceLabels, SourceRequest};
use super::overlay::Shape;
use crate::pipeline::image::GrayImage;
use crate::pipeline::stripe::{CenterMethod, CrossResult, LineResult};
use crate::sim::rig::TrueCross;
use crate::workflows::cross_measurement::{
    cross_params, measure_cross, measure_virtual_cross, CrossErrors, CrossMeasurement,
};
use crate::workflows::job::JobError;

/// The laser speckle contrast of the demo image with "speckle" ticked.
const SPECKLE_CONTRAST: f64 = 0.25;

/// What a finished job hands back.
pub struct CrossOutcome {
    /// The image measured.
    pub image: Arc<GrayImage>,
    /// The exact cross, for a rendered image.
    pub truth: Option<TrueCross>,
    /// The measurement, or why there is none.
    pub result: Result<CrossResult, String>,
    /// The measurement minus the truth, when both exist.
    pub errors: Option<CrossErrors>,
}

impl CrossOutcome {
    fn new(image: Arc<GrayImage>, m: CrossMeasurement) -> Self {
        Self {
            image,
            truth: m.truth,
            result: m.result,
            errors: m.errors,
        }
    }
}

impl Presented for CrossOutcome {
    fn image(&self) -> Arc<GrayImage> {
        self.image.clone()
    }

    fn overlays(&self) -> super::overlay::OverlayLayer {
        overlays(self.result.as_ref().ok())
    }
}

/// The tab's state.
pub struct StripePanel {
    /// The centre estimator.
    pub method: CenterMethod,
    /// Seed of the demo image.
    pub seed: u64,
    /// Demo image: add laser speckle (contrast 0.25).
    pub speckle: bool,
    /// The image, its overlays, the last outcome and the running job.
    pub measurement: ImageMeasurement<CrossOutcome>,
}

impl Default for StripePanel {
    fn default() -> Self {
        Self {
            method: CenterMethod::default(),
            seed: 1,
            speckle: false,
            measurement: ImageMeasurement::default(),
        }
    }
}

impl StripePanel {
    /// Renders the demo cross and measures it in the background.
    pub fn measure_demo(&mut self, repaint: impl Fn() + Send + Sync + 'static) {
        let (seed, method) = (self.seed, self.method);
        let speckle = self.speckle.then_some(SPECKLE_CONTRAST);
        self.measurement
            .spawn("Laser cross (virtual rig image)", repaint, move |ctx| {
                ctx.progress(0.1, "rendering and finding the cross");
                let (image, m) = measure_virtual_cross(seed, speckle, method)
                    .map_err(|e| JobError::Failed(e.to_string()))?;
                Ok(CrossOutcome::new(Arc::new(image), m))
            });
    }

    /// Measures `image` in the background.
    pub fn measure_image(
        &mut self,
        image: Arc<GrayImage>,
        repaint: impl Fn() + Send + Sync + 'static,
    ) {
        let method = self.method;
        self.measurement.spawn("Laser cross", repaint, move |_| {
            let m = measure_cross(&image, &cross_params(method), None);
            Ok(CrossOutcome::new(image, m))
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
            render: "Render and measure",
            camera_image: "Measure Camera view image",
        };
        let method = &mut self.method;
        let speckle = &mut self.speckle;
        let request = source_bar(
            ui,
            &mut self.seed,
            &labels,
            camera_image.is_some(),
            self.measurement.is_running(),
            |ui| {
                egui::ComboBox::new("cross-method", "Method")
                    .selected_text(method.name())
                    .show_ui(ui, |ui| {
                        for m in CenterMethod::ALL {
                            ui.selectable_value(method, m, m.name());
                        }
                    });
                ui.checkbox(speckle, "speckle");
            },
        );
        match (request, camera_image) {
            (SourceRequest::Render, _) => self.measure_demo(repaint),
            (SourceRequest::CameraImage, Some(img)) => self.measure_image(img, repaint),
            _ => {}
        }
        egui::Panel::right("cross-readout")
            .resizable(true)
            .default_size(380.0)
            .show(ui, |ui| self.readout_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.measurement.view.ui(ui));
    }

    fn readout_ui(&mut self, ui: &mut egui::Ui) {
        let Some(outcome) = &self.measurement.outcome else {
            match &self.measurement.error {
                Some(e) => ui.colored_label(ui.visuals().error_fg_color, e),
                None => ui.label("Measuring…"),
            };
            return;
        };
        let r = match &outcome.result {
            Ok(r) => r,
            Err(e) => {
                ui.colored_label(ui.visuals().error_fg_color, format!("No cross: {e}"));
                return;
            }
        };
        let g = &r.geometry;
        ui.heading(format!("Cross ({})", r.method.name()));
        egui::Grid::new("cross-grid")
            .striped(true)
            .num_columns(3)
            .show(ui, |ui| {
                let mut row = |name: &str, value: String, truth: Option<String>| {
                    ui.label(name);
                    ui.monospace(value);
                    ui.monospace(truth.unwrap_or_default());
                    ui.end_row();
                };
                let e = outcome.errors;
                row("", "measured ± 1σ".into(), e.map(|_| "error".into()));
                row(
                    "centre x (px)",
                    format!("{:.4} ± {:.4}", g.center_x_px, g.sigma_center_x_px),
                    e.map(|e| format!("{:+.4}", e.center_x_px)),
                );
                row(
                    "centre y (px)",
                    format!("{:.4} ± {:.4}", g.center_y_px, g.sigma_center_y_px),
                    e.map(|e| format!("{:+.4}", e.center_y_px)),
                );
                row(
                    "tilt (°)",
                    format!("{:.5} ± {:.5}", g.tilt_deg, g.sigma_tilt_deg),
                    e.map(|e| format!("{:+.5} ({:+.1}″)", e.tilt_arcsec / 3600.0, e.tilt_arcsec)),
                );
                row(
                    "h line (° from +x)",
                    format!("{:.5} ± {:.5}", g.h_angle_deg, g.sigma_h_angle_deg),
                    e.map(|e| {
                        format!(
                            "{:+.5} ({:+.1}″)",
                            e.h_angle_arcsec / 3600.0,
                            e.h_angle_arcsec
                        )
                    }),
                );
                row(
                    "v line (° from +y)",
                    format!("{:.5} ± {:.5}", g.v_angle_deg, g.sigma_v_angle_deg),
                    e.map(|e| {
                        format!(
                            "{:+.5} ({:+.1}″)",
                            e.v_angle_arcsec / 3600.0,
                            e.v_angle_arcsec
                        )
                    }),
                );
                row(
                    "perpendicularity (″)",
                    format!(
                        "{:.1} ± {:.1}",
                        g.perpendicularity_deg * 3600.0,
                        g.sigma_perpendicularity_deg * 3600.0
                    ),
                    None,
                );
                for (name, line) in [("h", &r.h_line), ("v", &r.v_line)] {
                    row(
                        &format!("{name} sections used / rejected"),
                        format!("{} / {}", line.points_used, line.outliers),
                        None,
                    );
                }
                row("threshold (gray)", r.threshold_gray.to_string(), None);
            });
        for w in &r.warnings {
            ui.colored_label(ui.visuals().warn_fg_color, w);
        }
        ui.separator();
        ui.label("Residuals along each centreline (px; red: rejected by bisquare)");
        residual_plot(ui, "h-residuals", "h line", &r.h_line, true);
        residual_plot(ui, "v-residuals", "v line", &r.v_line, false);
    }
}

const INLIER: Color32 = Color32::from_rgb(60, 220, 90);
const OUTLIER: Color32 = Color32::from_rgb(240, 60, 60);
const LINE: Color32 = Color32::from_rgb(80, 170, 255);

/// The overlay of a measurement: section centres, both lines, the centre.
fn overlays(result: Option<&CrossResult>) -> super::overlay::OverlayLayer {
    let mut layer = super::overlay::OverlayLayer::default();
    let Some(r) = result else { return layer };
    for line in [&r.h_line, &r.v_line] {
        for p in &line.points {
            let color = if p.inlier { INLIER } else { OUTLIER };
            layer.push(
                Shape::Dot {
                    x: p.point.x_px,
                    y: p.point.y_px,
                },
                color,
                // Inliers are dense: a fine dot keeps the stripe visible;
                // rejected sections are rare and must stand out.
                if p.inlier { 0.6 } else { 1.5 },
            );
        }
    }
    let g = &r.geometry;
    layer.push(
        Shape::Line {
            point: (g.center_x_px, g.center_y_px),
            angle_deg: g.h_angle_deg,
        },
        LINE,
        1.0,
    );
    layer.push(
        Shape::Line {
            point: (g.center_x_px, g.center_y_px),
            angle_deg: 90.0 + g.v_angle_deg,
        },
        LINE,
        1.0,
    );
    layer.push(
        Shape::Point {
            x: g.center_x_px,
            y: g.center_y_px,
        },
        Color32::YELLOW,
        2.0,
    );
    layer.push(
        Shape::Label {
            x: g.center_x_px + 8.0,
            y: g.center_y_px + 8.0,
            text: format!("({:.3}, {:.3})", g.center_x_px, g.center_y_px),
        },
        Color32::YELLOW,
        1.0,
    );
    layer
}

fn residual_plot(ui: &mut egui::Ui, id: &str, name: &str, line: &LineResult, along_x: bool) {
    let coordinate = |p: &crate::pipeline::stripe::FittedPoint| {
        if along_x {
            p.point.x_px
        } else {
            p.point.y_px
        }
    };
    let inliers: PlotPoints = line
        .points
        .iter()
        .filter(|p| p.inlier)
        .map(|p| [coordinate(p), p.residual_px])
        .collect();
    let outliers: PlotPoints = line
        .points
        .iter()
        .filter(|p| !p.inlier)
        .map(|p| [coordinate(p), p.residual_px])
        .collect();
    crate::app::plot_style::readable(
        Plot::new(id)
            .height(150.0)
            .legend(Legend::default())
            .allow_scroll(false),
        if along_x { "x (px)" } else { "y (px)" },
        "residual (px)",
    )
    .show(ui, |plot| {
        plot.points(
            Points::new(format!("{name} inliers"), inliers)
                .color(INLIER)
                .radius(1.2),
        );
        plot.points(
            Points::new(format!("{name} rejected"), outliers)
                .color(OUTLIER)
                .radius(2.0),
        );
    });
}
