//! The "Hand-eye calibration" wizard (issue 6 item 7): choose the robot,
//! the measuring system and the tool; plan the stations with live
//! diagnostics; capture them one by one in a job while the solution
//! updates; compare every method with the e_m-vs-stations study; accept X
//! and Y with their 1σ uncertainties into the project.
//!
//! One file per step ([`setup`], [`plan`], [`capture`], [`compare`],
//! [`accept`]) over the shared state here. All numbers come from
//! `pipeline::handeye` and `workflows::handeye_capture` (the virtual robot moves,
//! the virtual stereo system or tracker measures); the panel only chooses
//! parameters and formats results.

mod accept;
mod capture;
mod compare;
mod plan;
mod setup;

use std::sync::mpsc::Receiver;

use nalgebra::Isometry3;

use crate::pipeline::handeye::{HandEyeSolution, Station, Warning};
use crate::project::CalibrationRecord;
use crate::workflows::job::{Job, JobError, JobState, Progress};

pub use crate::workflows::handeye_capture::{CaptureRow, SkippedStation};
pub use compare::Comparison;
pub use plan::PlanCheck;
pub use setup::{Instrument, Tool};

use crate::workflows::handeye_capture::{CaptureUpdate, Captured};

/// The wizard's steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Robot, measuring system, tool.
    Setup,
    /// Station plan with live diagnostics.
    Plan,
    /// Station-by-station capture.
    Capture,
    /// Every method compared.
    Compare,
    /// X and Y with uncertainties, accept.
    Accept,
}

impl Step {
    /// Every step, in order.
    pub const ALL: [Step; 5] = [
        Step::Setup,
        Step::Plan,
        Step::Capture,
        Step::Compare,
        Step::Accept,
    ];

    /// The step's title.
    pub fn title(self) -> &'static str {
        match self {
            Step::Setup => "1 Set-up",
            Step::Plan => "2 Plan stations",
            Step::Capture => "3 Capture",
            Step::Compare => "4 Compare methods",
            Step::Accept => "5 Accept",
        }
    }
}

/// Where the measured poses come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// The virtual robot and measuring system.
    Virtual,
    /// A FORMATS.md `handeye` station CSV.
    Csv(String),
}

/// What a finished job hands back.
enum JobOutput {
    /// Boxed: a solution is large next to the comparison's vectors.
    Captured(Box<Captured>),
    Compared(Comparison),
}

/// The wizard's state.
pub struct HandEyePanel {
    /// The shown step.
    pub step: Step,
    /// Index into the rig's robot models (`sim::rig::robot_models`).
    pub robot: usize,
    /// The measuring system.
    pub measuring: Instrument,
    /// The tool.
    pub tool: Tool,
    /// Stations to plan.
    pub count: usize,
    /// Orientation spread (± deg per Euler angle).
    pub spread_deg: f64,
    /// Seed of the virtual rig.
    pub seed: u64,
    /// Re-solve after this many new stations.
    pub resolve_every: usize,
    /// Wall-clock pause per station so that the capture can be watched
    /// (ms); 0 in tests.
    pub move_time_ms: u64,
    /// Where measured poses come from.
    pub source: Source,
    csv_path: String,
    /// The planned stations' diagnostics (or why the plan is unusable).
    pub plan_check: Option<Result<PlanCheck, String>>,
    plan_key: Option<(usize, Instrument, Tool, usize, u64, u64)>,
    /// Captured stations with residuals.
    pub captured: Vec<CaptureRow>,
    /// Planned stations that gave no measurement, with the reason.
    pub skipped: Vec<SkippedStation>,
    /// The true X and Y of the virtual rig the last capture ran on.
    pub truth: Option<(Isometry3<f64>, Isometry3<f64>)>,
    /// The latest `refined` solution from the captured stations.
    pub solution: Option<HandEyeSolution>,
    /// Why the latest solve failed.
    pub solve_error: Option<String>,
    /// The comparison of every method.
    pub comparison: Option<Comparison>,
    job: Option<(Job<JobOutput>, Receiver<CaptureUpdate>)>,
    progress: Progress,
    /// The last job error.
    pub error: Option<String>,
    accepted: Option<CalibrationRecord>,
    /// Name of the last accepted record.
    pub accepted_name: Option<String>,
}

impl Default for HandEyePanel {
    fn default() -> Self {
        Self {
            step: Step::Setup,
            robot: 0,
            measuring: Instrument::VirtualStereo,
            tool: Tool::SpindleTarget,
            count: 40,
            spread_deg: 15.0,
            seed: 1,
            resolve_every: 4,
            move_time_ms: 40,
            source: Source::Virtual,
            csv_path: String::new(),
            plan_check: None,
            plan_key: None,
            captured: Vec::new(),
            skipped: Vec::new(),
            truth: None,
            solution: None,
            solve_error: None,
            comparison: None,
            job: None,
            progress: Progress::default(),
            error: None,
            accepted: None,
            accepted_name: None,
        }
    }
}

impl HandEyePanel {
    /// Why "Next" is disabled on the current step, if it is: a step needs
    /// what the one before it produces.
    fn next_blocked(&self) -> Option<&'static str> {
        match self.step {
            Step::Capture if self.job.is_some() => Some("The capture is still running"),
            Step::Capture if self.captured.is_empty() => {
                Some("Capture stations first (or import a station table)")
            }
            Step::Compare if self.solution.is_none() => {
                Some("No solution yet: the stations could not be solved")
            }
            _ => None,
        }
    }
}

fn warn_color(ui: &egui::Ui) -> egui::Color32 {
    ui.visuals().warn_fg_color
}

impl HandEyePanel {
    /// Whether a job is running.
    pub fn is_busy(&self) -> bool {
        self.job.is_some()
    }

    /// The running job (capture, method comparison with the e_m study),
    /// for the workbench's status bar; its cancel handle stops the job as
    /// the panel's own Cancel button does.
    pub fn job_status(&self) -> Option<crate::workflows::job::JobStatus> {
        self.job.as_ref().and_then(|(j, _)| j.status())
    }

    /// The accepted calibration, once (the workbench adds it to the project).
    pub fn take_accepted(&mut self) -> Option<CalibrationRecord> {
        self.accepted.take()
    }

    /// The captured stations, in capture order.
    pub fn stations(&self) -> Vec<Station> {
        self.captured.iter().map(|r| r.station).collect()
    }

    fn finished(&mut self, result: Result<JobOutput, JobError>) {
        match result {
            Ok(JobOutput::Captured(captured)) => self.capture_finished(*captured),
            Ok(JobOutput::Compared(c)) => self.comparison = Some(c),
            Err(JobError::Cancelled) => self.error = Some("cancelled".into()),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn poll(&mut self) {
        let Some((job, rx)) = &mut self.job else {
            return;
        };
        let updates: Vec<CaptureUpdate> = rx.try_iter().collect();
        let state = job.poll();
        for u in updates {
            self.apply_update(u);
        }
        match state {
            JobState::Running(p) => self.progress = p,
            JobState::Finished(r) => {
                self.job = None;
                self.finished(r);
            }
            JobState::Done => self.job = None,
        }
    }

    /// Waits for the running job and applies its result (tests only).
    pub fn finish_jobs_blocking(&mut self) {
        if let Some((job, rx)) = self.job.take() {
            let result = job.wait();
            for u in rx.try_iter() {
                self.apply_update(u);
            }
            self.finished(result);
        }
    }

    /// Draws the wizard.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        let notify = {
            let c = ui.ctx().clone();
            move || c.request_repaint()
        };
        ui.horizontal(|ui| {
            for step in Step::ALL {
                if ui
                    .selectable_label(self.step == step, step.title())
                    .clicked()
                {
                    self.step = step;
                }
            }
            ui.separator();
            let i = Step::ALL.iter().position(|s| *s == self.step).unwrap_or(0);
            if ui.add_enabled(i > 0, egui::Button::new("◀ Back")).clicked() {
                self.step = Step::ALL[i - 1];
            }
            let blocked = self.next_blocked();
            let next = ui
                .add_enabled(
                    i + 1 < Step::ALL.len() && blocked.is_none(),
                    egui::Button::new("Next ▶"),
                )
                .on_disabled_hover_text(blocked.unwrap_or("This is the last step"));
            if next.clicked() {
                self.step = Step::ALL[i + 1];
            }
        });
        self.job_bar(ui);
        ui.separator();
        egui::ScrollArea::both().show(ui, |ui| match self.step {
            Step::Setup => self.setup_ui(ui),
            Step::Plan => self.plan_ui(ui),
            Step::Capture => self.capture_ui(ui, notify),
            Step::Compare => self.compare_ui(ui, notify),
            Step::Accept => self.accept_ui(ui),
        });
    }

    fn job_bar(&mut self, ui: &mut egui::Ui) {
        if let Some((job, _)) = &self.job {
            ui.horizontal(|ui| {
                ui.label(job.name());
                ui.add(
                    egui::ProgressBar::new(self.progress.fraction)
                        .desired_width(300.0)
                        .text(self.progress.text.as_str()),
                );
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
            });
        }
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, format!("Job: {e}"));
        }
    }
}

/// Warnings, prominently (degenerate sets are solved only with these).
fn warnings_ui(ui: &mut egui::Ui, warnings: &[Warning]) {
    if warnings.is_empty() {
        return;
    }
    let color = warn_color(ui);
    egui::Frame::group(ui.style())
        .stroke(egui::Stroke::new(1.5, color))
        .show(ui, |ui| {
            ui.colored_label(color, format!("⚠ {} warning(s)", warnings.len()));
            for w in warnings {
                ui.colored_label(color, format!("• {w}"));
            }
        });
}
