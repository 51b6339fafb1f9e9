//! "Calibrate screens": a job runs the screen-calibration session
//! ([`crate::workflows::screen_calibration::calibrate_screens`]: each
//! screen's camera images a dot-grid plate, its `image_from_screen` is
//! calibrated from the image, and, the virtual rig knowing the truth, the
//! believed and the calibrated map are compared with the true one), and
//! the result replaces the believed map in the rig the measurement uses.
//! The panel shows the RMS residual per screen, each dot's residual as a
//! magnified vector over the dot-grid image, and the map errors before and
//! after.

use std::sync::Arc;

use egui::Color32;

use super::views::to_display;
use super::{LaserCrossPanel, ViewMode};
use crate::app::camera_view::CameraView;
use crate::app::overlay::Shape;
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::{DotGridCalibration, DotGridOptions, DotGridSpec};
use crate::pipeline::lasercross::ScreenId;
use crate::workflows::job::{Job, JobError, JobState};
use crate::workflows::lasercross_stream::binned_for_display;
use crate::workflows::screen_calibration::calibrate_screens;

/// One calibrated screen, as shown.
#[derive(Clone)]
pub struct CalibratedScreen {
    /// The pipeline's result (map, residuals, covariance, timing).
    pub result: DotGridCalibration,
    /// The dot-grid image as shown (binned like the cross images).
    pub display: Arc<GrayImage>,
    /// The display binning factor.
    pub display_bin: u32,
    /// Largest distance of the map the rig believed before from the true
    /// map over the screen's active area (µm on the screen).
    pub before_um: f64,
    /// The same for the calibrated map (µm).
    pub after_um: f64,
    /// Residual vectors are drawn this many times their length.
    pub residual_scale: f64,
}

/// The dot-grid view of one screen: the image, every dot's residual as a
/// vector magnified [`CalibratedScreen::residual_scale`] times, outliers
/// in red.
fn show_grid(view: &mut CameraView, screen: &CalibratedScreen) {
    view.set_image(screen.display.clone());
    view.overlays.items.clear();
    let bin = screen.display_bin;
    let scale = screen.residual_scale;
    for d in &screen.result.dots {
        let (x, y) = (d.corrected_px[0], d.corrected_px[1]);
        let tip = (x + scale * d.residual_px[0], y + scale * d.residual_px[1]);
        let color = if d.outlier {
            Color32::from_rgb(240, 60, 60)
        } else {
            Color32::from_rgb(80, 220, 255)
        };
        view.overlays.push(
            Shape::Segment {
                a: (to_display(x, bin), to_display(y, bin)),
                b: (to_display(tip.0, bin), to_display(tip.1, bin)),
            },
            color,
            1.5,
        );
    }
}

impl LaserCrossPanel {
    /// Starts the screen calibration of the three screens.
    pub fn start_screen_calibration(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let Some(rig) = self.rig.clone() else {
            return;
        };
        if self.calibration.is_some() {
            return;
        }
        let max_side = self.max_texture_side;
        self.calibration = Some(Job::spawn("screen calibration", notify, move |ctx| {
            let screens = calibrate_screens(
                &rig,
                &DotGridSpec::default(),
                &DotGridOptions::default(),
                ctx,
            )?;
            Ok(screens.map(|s| {
                let (display, bin) = binned_for_display(s.image, max_side);
                CalibratedScreen {
                    result: s.calibration.result,
                    display,
                    display_bin: bin,
                    before_um: s.before_um,
                    after_um: s.after_um,
                    residual_scale: s.calibration.residual_scale,
                }
            }))
        }));
    }

    /// Whether the screen calibration runs.
    pub fn is_calibrating(&self) -> bool {
        self.calibration.is_some()
    }

    /// Waits for the screen calibration and applies it (for tests).
    pub fn finish_calibration_blocking(&mut self) {
        if let Some(job) = self.calibration.take() {
            self.apply_calibration(job.wait());
        }
    }

    pub(super) fn poll_calibration(&mut self) {
        let Some(job) = &mut self.calibration else {
            return;
        };
        match job.poll() {
            JobState::Running(p) => self.calibration_progress = (p.fraction, p.text),
            JobState::Finished(result) => {
                self.calibration = None;
                self.apply_calibration(result);
            }
            JobState::Done => self.calibration = None,
        }
    }

    /// Stores the calibrated maps in the rig, shows the dot grids and
    /// measures the latest pose again with the new rig (the samples before
    /// used the old maps, so the plot starts again).
    fn apply_calibration(&mut self, result: Result<[CalibratedScreen; 3], JobError>) {
        let screens = match result {
            Ok(s) => s,
            Err(JobError::Cancelled) => return,
            Err(e) => {
                self.error = Some(format!("screen calibration: {e}"));
                return;
            }
        };
        if let Some(rig) = &mut self.rig {
            for id in ScreenId::ALL {
                let i = id.index();
                rig.set_believed_map(id, screens[i].result.calibration.image_from_screen.clone());
                show_grid(&mut self.grid_views[i], &screens[i]);
            }
        }
        self.screens_calibrated = Some(screens);
        self.view_mode = ViewMode::DotGrids;
        // The history stays: later samples use the new calibration, and the
        // plots mark where it changed.
        self.calibration_marks
            .push(self.next_index.saturating_sub(1) as f64);
        if let Some(frame) = self.latest_frame.clone() {
            self.apply_frame(frame);
        }
    }

    /// The calibration table (screen, dots, RMS, largest residual, k1,
    /// map error before and after).
    pub(super) fn calibration_table(&self, ui: &mut egui::Ui) {
        let Some(screens) = &self.screens_calibrated else {
            return;
        };
        ui.add_space(4.0);
        ui.strong("Screen calibration (dot grid, 5 mm pitch; stored in the rig)");
        egui::Grid::new("lasercross-screen-calibration")
            .num_columns(7)
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "screen",
                    "dots",
                    "RMS",
                    "max",
                    "k1 ± 1σ",
                    "map error before",
                    "after (vs truth)",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (id, s) in ScreenId::ALL.iter().zip(screens) {
                    let c = &s.result.calibration;
                    ui.label(format!("{id}"));
                    ui.monospace(format!("{}", c.dots));
                    ui.monospace(format!("{:.3} µm", c.rms_um));
                    ui.monospace(format!("{:.3} µm", c.max_residual_um));
                    let k1 = c.image_from_screen.distortion.k1;
                    let sigma = c.parameter_sigma.get(8).copied().unwrap_or(f64::NAN);
                    ui.monospace(format!("{k1:+.5} ± {sigma:.5}"));
                    ui.monospace(format!("{:.2} µm", s.before_um));
                    ui.monospace(format!("{:.3} µm", s.after_um));
                    ui.end_row();
                }
            });
        ui.small(
            "Each dot's residual (model − measured centre) is drawn magnified over the dot-grid images (outliers red).",
        );
    }
}
