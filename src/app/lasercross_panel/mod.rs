//! The "Laser cross rig" tab (issue #7 item 9): the three camera views of
//! the laser-cross rig side by side with the found crosses overlaid, the
//! live 6-DoF deviation from a reference pose in µm and arc-seconds with
//! 1σ uncertainties and the seed's redundancy residuals, and a rolling plot
//! of the six components while the virtual robot returns to a taught pose
//! again and again.
//!
//! Every number comes from the workflows
//! ([`crate::workflows::lasercross_capture`]: frames → crosses → deviation;
//! [`crate::workflows::screen_calibration`]: the dot-grid maps), the
//! devices from the rig factory ([`crate::sim::rig::VirtualLaserCross`]:
//! the fixture and its three cameras). Grabbing and the cross search (three
//! 5 MP images per pose) run in jobs; only the inverse (well under a
//! millisecond) runs on the UI thread, so that "Set reference pose" takes
//! effect at once, also while streaming. "Calibrate screens" calibrates the
//! three cameras' maps from dot-grid images in a job and stores them in
//! the rig.
//!
//! One file per concern: `capture.rs` (jobs: capture, stream, measure),
//! `views.rs` (the three camera views and their overlays), `readout.rs`
//! (the 6-DoF readout), `plot.rs` (the rolling plot), `calibration.rs`
//! (the screen calibration).

mod calibration;
mod capture;
mod plot;
mod readout;
mod views;

use std::collections::VecDeque;
use std::sync::mpsc::Receiver;

use egui::Color32;

use super::camera_view::CameraView;
use crate::pipeline::lasercross::chain::ChainOptions;
use crate::sim::rig::{VirtualLaserCross, VirtualRig};
use crate::workflows::job::Job;

/// One measured sample: a frame against the reference.
pub use crate::workflows::lasercross_capture::DeviationSample as Sample;
pub use calibration::CalibratedScreen;

/// Samples kept in the rolling plot.
pub const HISTORY_LEN: usize = 120;
/// Seed of the virtual rig, its trajectory and its image noise.
const SEED: u64 = 7;

/// One pose as the cameras saw it, with its images as shown.
pub use crate::workflows::lasercross_stream::DisplayedPose as Frame;

/// What the three camera views show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewMode {
    /// The laser crosses of the latest pose.
    Crosses,
    /// The dot grids of the screen calibration with their residuals.
    DotGrids,
}

struct Stream {
    job: Job<()>,
    frames: Receiver<Frame>,
}

/// The panel's state.
pub struct LaserCrossPanel {
    rig: Option<VirtualLaserCross>,
    /// Why there is no rig, or the last failure.
    pub error: Option<String>,
    options: ChainOptions,
    views: [CameraView; 3],
    /// The reference frame.
    pub reference: Option<Frame>,
    /// The latest frame.
    pub latest_frame: Option<Frame>,
    /// The latest measured sample.
    pub latest: Option<Sample>,
    /// The rolling history (oldest first).
    pub history: VecDeque<Sample>,
    /// Pose indices where the screens were calibrated: that pose is
    /// measured before and after, later ones with the new calibration.
    pub calibration_marks: Vec<f64>,
    capture: Option<Job<(Frame, Frame)>>,
    capture_progress: (f32, String),
    max_texture_side: usize,
    stream: Option<Stream>,
    next_index: u64,
    started: bool,
    /// Show the per-step timing (off in snapshot tests: it varies run to run).
    pub timing_visible: bool,
    calibration: Option<Job<[CalibratedScreen; 3]>>,
    calibration_progress: (f32, String),
    /// The last screen calibration, stored in the rig.
    pub screens_calibrated: Option<[CalibratedScreen; 3]>,
    /// What the views show.
    pub view_mode: ViewMode,
    grid_views: [CameraView; 3],
}

impl Default for LaserCrossPanel {
    fn default() -> Self {
        let (rig, error) = match VirtualRig::new(SEED).laser_cross() {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(e.to_string())),
        };
        Self {
            rig,
            error,
            options: ChainOptions::default(),
            views: Default::default(),
            reference: None,
            latest_frame: None,
            latest: None,
            history: VecDeque::new(),
            calibration_marks: Vec::new(),
            capture: None,
            capture_progress: (0.0, String::new()),
            // The smallest common GPU limit until the first frame tells.
            max_texture_side: 2048,
            stream: None,
            next_index: 0,
            started: false,
            timing_visible: true,
            calibration: None,
            calibration_progress: (0.0, String::new()),
            screens_calibrated: None,
            view_mode: ViewMode::Crosses,
            grid_views: Default::default(),
        }
    }
}

impl LaserCrossPanel {
    /// Whether a capture or a stream is running.
    pub fn is_busy(&self) -> bool {
        self.capture.is_some() || self.stream.is_some()
    }

    /// Whether the stream is running.
    pub fn is_streaming(&self) -> bool {
        self.stream.is_some()
    }

    /// The running jobs (capture, screen calibration, stream), for the
    /// status bar.
    pub fn job_statuses(&self) -> Vec<crate::workflows::job::JobStatus> {
        [
            self.capture.as_ref().and_then(|j| j.status()),
            self.calibration.as_ref().and_then(|j| j.status()),
            self.stream.as_ref().and_then(|s| s.job.status()),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let notify = {
            let c = ui.ctx().clone();
            move || c.request_repaint()
        };
        self.max_texture_side = ui.ctx().input(|i| i.max_texture_side);
        if !self.started {
            self.start_capture(notify.clone());
        }
        self.poll_jobs();
        self.poll_calibration();
        self.toolbar(ui, notify);
        self.views_row(ui);
        ui.separator();
        ui.columns(2, |cols| {
            // The readout and the calibration table scroll when the window
            // is short; the plots fill their column.
            egui::ScrollArea::vertical()
                .id_salt("lasercross-readout-scroll")
                .show(&mut cols[0], |ui| {
                    self.readout(ui);
                    self.calibration_table(ui);
                });
            self.plots(&mut cols[1]);
        });
    }

    fn toolbar(&mut self, ui: &mut egui::Ui, notify: impl Fn() + Send + Sync + Clone + 'static) {
        ui.horizontal(|ui| {
            let busy = self.is_busy();
            if ui
                .add_enabled(!busy, egui::Button::new("Capture"))
                .on_hover_text("Render and measure a reference and a current pose")
                .clicked()
            {
                self.start_capture(notify.clone());
            }
            if self.is_streaming() {
                if ui.button("Stop").clicked() {
                    self.stop_stream();
                }
            } else if ui
                .add_enabled(
                    !busy && self.reference.is_some(),
                    egui::Button::new("Start"),
                )
                .on_hover_text("Move the virtual robot back to the taught pose again and again")
                .clicked()
            {
                self.start_stream(notify.clone());
            }
            if ui
                .add_enabled(
                    self.latest_frame.is_some() && self.capture.is_none(),
                    egui::Button::new("Set reference pose"),
                )
                .on_hover_text("Measure from the latest pose on")
                .clicked()
            {
                self.set_reference();
            }
            if let Some(job) = &self.capture {
                let p = self.capture_progress.clone();
                ui.add(egui::ProgressBar::new(p.0).text(p.1).desired_width(260.0));
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
            }
            if ui
                .add_enabled(!self.is_calibrating(), egui::Button::new("Calibrate screens"))
                .on_hover_text(
                    "Render a dot grid on each screen, calibrate each camera's map and store it in the rig",
                )
                .clicked()
            {
                self.start_screen_calibration(notify.clone());
            }
            if let Some(job) = &self.calibration {
                let p = self.calibration_progress.clone();
                ui.add(egui::ProgressBar::new(p.0).text(p.1).desired_width(260.0));
                if ui.button("Cancel calibration").clicked() {
                    job.cancel();
                }
            }
            if self.is_streaming() {
                ui.spinner();
                ui.label("streaming");
            }
            ui.label(format!(
                "{} sample(s) since the reference",
                self.history.len()
            ));
            if let Some(r) = &self.reference {
                ui.label(format!("reference: pose {}", r.pose.index));
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(230, 80, 60), e);
        }
    }
}
