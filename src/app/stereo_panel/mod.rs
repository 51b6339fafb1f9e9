//! The "Stereo" panel: the virtual IR stereo system end to end. A job runs
//! the capture session `workflows::stereo_capture` (the same function as
//! `poselab stereo-capture`): it calibrates both cameras from the seed's
//! 5x5x5 tracker grid (observation level), grabs both cameras' frames of a
//! 3D target set from the rig factory's virtual cameras, locates the
//! targets, matches them between the cameras
//! (`pipeline::geometry::stereo_matching`) and triangulates, and
//! triangulates the identified targets again with the perspective bias of
//! their ellipse centres removed; the panel only holds state and draws. A toggle picks
//! which of the two results the panel shows, and the table gives each
//! point's correction (px per camera, µm in 3D). The panel shows the two
//! images with the located ellipses and ids, the points in top and side
//! views, per-point reprojection errors and the calibration with 1σ per
//! parameter.
//!
//! A third view runs the seed's own experiments (§3.2–3.4) on the virtual
//! rig in a job and shows their tables.
//!
//! Files: `views.rs` the camera images and the
//! Images & points layout, `plots.rs` the top and side views, `tables.rs`
//! the points table and the calibration view, `experiments.rs` the seed
//! experiments.

mod experiments;
mod plots;
mod tables;
mod views;

use egui::Color32;

use super::camera_view::CameraView;
use crate::pipeline::targets::Method;
use crate::workflows::job::{take_finished_tracking, Job, Progress};
use crate::workflows::stereo_capture::{run_capture, StereoCapture, StereoSettings};

pub use experiments::SeedExperiments;

/// Which part of the panel is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StereoView {
    /// Images, 3D views and reprojection errors.
    #[default]
    Points,
    /// The calibration result.
    Calibration,
    /// Seed 001 §3.2–3.4 on the virtual rig.
    Experiments,
}

/// The Stereo panel's state.
pub struct StereoPanel {
    /// Settings of the next capture.
    pub settings: StereoSettings,
    /// The part shown.
    pub view: StereoView,
    /// Show the triangulation of the bias-corrected centres.
    pub correct_bias: bool,
    /// The last capture.
    pub capture: Option<StereoCapture>,
    /// The last failure.
    pub error: Option<String>,
    /// The seed experiments.
    pub experiments: SeedExperiments,
    /// Whether a capture was ever started (the first open starts one).
    started: bool,
    job: Option<Job<StereoCapture>>,
    progress: Progress,
    cameras: [CameraView; 2],
}

impl Default for StereoPanel {
    fn default() -> Self {
        Self {
            settings: StereoSettings::default(),
            view: StereoView::default(),
            correct_bias: true,
            capture: None,
            error: None,
            experiments: SeedExperiments::default(),
            started: false,
            job: None,
            progress: Progress::default(),
            cameras: Default::default(),
        }
    }
}

const MATCHED: Color32 = Color32::from_rgb(60, 220, 90);
const UNMATCHED: Color32 = Color32::from_rgb(255, 160, 40);

impl StereoPanel {
    /// Starts a capture with the current settings (cancels a running one).
    pub fn start(&mut self, ctx: &egui::Context) {
        if let Some(job) = &self.job {
            job.cancel();
        }
        self.started = true;
        self.error = None;
        self.progress = Progress::default();
        let settings = self.settings;
        let c = ctx.clone();
        self.job = Some(Job::spawn(
            "Stereo capture",
            move || c.request_repaint(),
            move |job| run_capture(settings, job),
        ));
    }

    /// Whether a capture is running.
    pub fn is_running(&self) -> bool {
        self.job.is_some()
    }

    /// The running capture and experiments, for the status bar.
    pub fn job_statuses(&self) -> Vec<crate::workflows::job::JobStatus> {
        [
            self.job.as_ref().and_then(|j| j.status()),
            self.experiments.job_status(),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// Waits for the running capture and applies it (tests only).
    pub fn finish_jobs_blocking(&mut self) {
        if let Some(job) = self.job.take() {
            let result = job.wait();
            self.apply(result);
        }
    }

    fn poll(&mut self) {
        if let Some(result) = take_finished_tracking(&mut self.job, &mut self.progress) {
            self.apply(result);
        }
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if !self.started {
            self.start(ui.ctx());
        }
        self.poll();
        self.experiments.poll();
        self.toolbar_ui(ui);
        ui.separator();
        if self.view == StereoView::Experiments {
            self.experiments.ui(ui);
            return;
        }
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        if self.capture.is_none() {
            ui.label("No capture yet.");
            return;
        }
        match self.view {
            StereoView::Points => self.points_ui(ui),
            StereoView::Calibration => self.calibration_ui(ui),
            StereoView::Experiments => {}
        }
    }

    fn toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let running = self.job.is_some();
            if ui
                .add_enabled(!running, egui::Button::new("Capture"))
                .on_hover_text("Render both cameras of the virtual rig, locate, match, triangulate")
                .clicked()
            {
                self.start(ui.ctx());
            }
            egui::ComboBox::new("stereo-method", "Method")
                .selected_text(self.settings.method.name())
                .show_ui(ui, |ui| {
                    for m in Method::ALL {
                        ui.selectable_value(&mut self.settings.method, m, m.name());
                    }
                });
            ui.checkbox(&mut self.correct_bias, "Correct perspective bias")
                .on_hover_text(
                    "Triangulate the identified targets from ellipse centres corrected for the \
                     perspective bias (known radius and layout)",
                );
            ui.separator();
            ui.selectable_value(&mut self.view, StereoView::Points, "Images & points");
            ui.selectable_value(&mut self.view, StereoView::Calibration, "Calibration");
            ui.selectable_value(&mut self.view, StereoView::Experiments, "Seed experiments");
            ui.separator();
            if running {
                ui.add(
                    egui::ProgressBar::new(self.progress.fraction)
                        .desired_width(200.0)
                        .text(self.progress.text.as_str()),
                );
                if ui.button("Cancel").clicked() {
                    if let Some(job) = &self.job {
                        job.cancel();
                    }
                }
            } else if let Some(c) = &self.capture {
                let found: Vec<String> = c
                    .reports
                    .iter()
                    .map(|r| r.targets.len().to_string())
                    .collect();
                ui.label(format!(
                    "{} of {} targets triangulated · located {} (cameras 0/1) · {}",
                    c.points.len(),
                    c.layout_len,
                    found.join("/"),
                    c.settings.method.name()
                ));
            }
        });
    }
}
