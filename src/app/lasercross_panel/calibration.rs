//! "Calibrate screens": the virtual rig renders a dot-grid image on each
//! of its three screens (through the screens' true cameras), a job
//! calibrates each screen's `image_from_screen` from its image
//! ([`crate::pipeline::lasercross::dot_grid`]), and the result replaces the
//! believed map in the rig the measurement uses. The panel shows the RMS
//! residual per screen, each dot's residual as a magnified vector over the
//! dot-grid image, and (the virtual rig knows the truth) how far the
//! believed map was from the true one before and after.

use std::sync::Arc;

use egui::Color32;
use nalgebra::Vector2;

use super::views::{binned, display_bin, to_display};
use super::{LaserCrossPanel, ViewMode, SEED};
use crate::app::camera_view::CameraView;
use crate::app::overlay::Shape;
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::{
    calibrate_screen_from_image, DotGridCalibration, DotGridOptions, DotGridSpec,
};
use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::lasercross::ScreenId;
use crate::sim::lasercross_rig::VirtualLaserCrossRig;
use crate::sim::screen_dot_grid::{default_look, render_screen_dot_grid};
use crate::workflows::job::{Job, JobError, JobState};

/// The magnification of the residual vectors: the largest 1-2-5 number
/// that draws the RMS residual at most 0.4 pitches long.
fn residual_scale(rms_px: f64, pitch_px: f64) -> f64 {
    let target = 0.4 * pitch_px / rms_px.max(1e-9);
    let decade = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&v| v <= target)
        .unwrap_or(decade)
}

/// One calibrated screen.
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

/// The largest difference between two maps over a screen's active area
/// (`half_extent_mm`, a 2 mm raster), in µm on the screen: the pixel
/// difference over the local scale of `truth`.
fn map_difference_um(
    a: &ImageFromScreen,
    truth: &ImageFromScreen,
    half_extent_mm: [f64; 2],
) -> f64 {
    let mut worst = 0.0f64;
    let steps = |h: f64| (h / 2.0).floor() as i32;
    for i in -steps(half_extent_mm[0])..=steps(half_extent_mm[0]) {
        for j in -steps(half_extent_mm[1])..=steps(half_extent_mm[1]) {
            let s = Vector2::new(2.0 * i as f64, 2.0 * j as f64);
            let (Some(x), Some((t, jac))) = (a.image_from_screen(s), truth.map_with_jacobian(s))
            else {
                continue;
            };
            if let Some(inv) = jac.try_inverse() {
                worst = worst.max((inv * (x - t)).norm() * 1000.0);
            }
        }
    }
    worst
}

/// The job: render, calibrate and compare every screen.
fn calibrate_screens(
    rig: &VirtualLaserCrossRig,
    max_side: usize,
    ctx: &crate::workflows::job::JobContext,
) -> Result<[CalibratedScreen; 3], JobError> {
    let spec = DotGridSpec::default();
    let mut out = Vec::with_capacity(3);
    for id in ScreenId::ALL {
        ctx.checkpoint()?;
        let i = id.index();
        ctx.progress(
            i as f32 / 3.0,
            format!("screen {id}: rendering the dot grid"),
        );
        let grid = render_screen_dot_grid(rig, id, &spec, &default_look(), SEED)
            .map_err(|e| JobError::Failed(format!("screen {id}: {e}")))?;
        ctx.checkpoint()?;
        ctx.progress((i as f32 + 0.5) / 3.0, format!("screen {id}: calibrating"));
        let result = calibrate_screen_from_image(&grid.image, &spec, &DotGridOptions::default())
            .map_err(|e| JobError::Failed(format!("screen {id}: {e}")))?;
        let screen = &rig.truth.screens[i];
        let truth = &screen.image_from_screen;
        let believed = &rig.nominal.screens[i].image_from_screen;
        let before_um = map_difference_um(believed, truth, screen.half_extent_mm);
        let after_um = map_difference_um(
            &result.calibration.image_from_screen,
            truth,
            screen.half_extent_mm,
        );
        let bin = display_bin(grid.image.width().max(grid.image.height()), max_side);
        let image = Arc::new(grid.image);
        let display = binned(&image, bin).map_or(image, Arc::new);
        let map = &result.calibration.image_from_screen;
        let pitch_px = map
            .map_with_jacobian(Vector2::zeros())
            .map_or(1.0, |(_, j)| j.determinant().abs().sqrt() * spec.pitch_mm);
        let residual_scale = residual_scale(result.calibration.rms_px, pitch_px);
        out.push(CalibratedScreen {
            result,
            display,
            display_bin: bin,
            before_um,
            after_um,
            residual_scale,
        });
    }
    out.try_into()
        .map_err(|_| JobError::Failed("three screens expected".into()))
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
            calibrate_screens(&rig, max_side, ctx)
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
                rig.nominal.screens[i].image_from_screen =
                    screens[i].result.calibration.image_from_screen.clone();
                show_grid(&mut self.grid_views[i], &screens[i]);
            }
        }
        self.screens_calibrated = Some(screens);
        self.view_mode = ViewMode::DotGrids;
        self.history.clear();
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
