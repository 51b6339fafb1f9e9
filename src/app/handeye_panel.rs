//! The "Hand-eye calibration" wizard (issue 6 item 7): choose the robot,
//! the measuring system and the tool; plan the stations with live
//! diagnostics; capture them one by one in a job while the solution
//! updates; compare every method with the e_m-vs-stations study; accept X
//! and Y with their 1σ uncertainties into the project.
//!
//! All numbers come from `pipeline::handeye` and `sim::handeye_stations`;
//! the panel only chooses plan parameters and formats results.

use std::sync::mpsc::{self, Receiver, Sender};

use nalgebra::{Isometry3, Translation3};

use crate::jobs::{Job, JobError, JobState, Progress};
use crate::pipeline::geometry::pose::{euler_deg_from_rotation, rotation_from_euler_deg};
use crate::pipeline::handeye::convergence::{convergence_study, ConvergencePoint};
use crate::pipeline::handeye::{
    calibrate, calibrate_all, prepare, HandEyeOptions, HandEyeSolution, Method, MethodResults,
    MotionDiagnostics, PoseUncertainty, Station, Warning,
};
use crate::project::CalibrationRecord;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};
use crate::sim::robot::models;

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

/// The measuring system that sees the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasuringSystem {
    /// The virtual IR stereo system (the rig's default).
    VirtualStereo,
    /// A virtual laser tracker with a 6-DoF probe.
    VirtualTracker,
}

impl MeasuringSystem {
    fn name(self) -> &'static str {
        match self {
            MeasuringSystem::VirtualStereo => "virtual IR stereo system",
            MeasuringSystem::VirtualTracker => "virtual laser tracker (6-DoF probe)",
        }
    }

    /// Noise (mm, deg) per axis, volume centre z and half extents (mm):
    /// data-sheet-like figures of the two kinds of instrument.
    fn figures(self) -> (f64, f64, f64, [f64; 3]) {
        match self {
            MeasuringSystem::VirtualStereo => (0.02, 0.01, 2500.0, [200.0, 200.0, 150.0]),
            MeasuringSystem::VirtualTracker => (0.015, 0.003, 4000.0, [400.0, 400.0, 300.0]),
        }
    }
}

/// The target carried on the flange (the X to find).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// Spindle with retro-reflective targets 180 mm below the flange.
    SpindleTarget,
    /// A short target plate 60 mm from the flange.
    TargetPlate,
}

impl Tool {
    fn name(self) -> &'static str {
        match self {
            Tool::SpindleTarget => "spindle target (≈180 mm)",
            Tool::TargetPlate => "target plate (≈60 mm)",
        }
    }

    /// The virtual rig's true X for this tool.
    fn flange_from_target(self) -> Isometry3<f64> {
        match self {
            Tool::SpindleTarget => StationPlan::default().flange_from_target,
            Tool::TargetPlate => Isometry3::from_parts(
                Translation3::new(-5.0, 20.0, 60.0),
                rotation_from_euler_deg(0.5, 1.0, -90.0),
            ),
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

/// One captured station with its residual under the latest solution.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureRow {
    /// The station.
    pub station: Station,
    /// Translation residual (mm) under the latest solution.
    pub distance_mm: Option<f64>,
    /// Rotation residual (deg) under the latest solution.
    pub angle_deg: Option<f64>,
    /// Flagged as an outlier.
    pub outlier: bool,
}

/// What the capture job streams after each station.
struct CaptureUpdate {
    station: Station,
    total: usize,
    solution: Option<Result<HandEyeSolution, String>>,
}

/// The result of the compare job.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Every method's solution or error.
    pub methods: MethodResults,
    /// e_m against station count for every method.
    pub convergence: Vec<ConvergencePoint>,
}

/// The captured stations and the last solve (or why it failed).
type Captured = (Vec<Station>, Option<Result<HandEyeSolution, String>>);

enum JobOutput {
    /// Boxed: a solution is large next to the comparison's vectors.
    Captured(Box<Captured>),
    Compared(Comparison),
}

/// The wizard's state.
pub struct HandEyePanel {
    /// The shown step.
    pub step: Step,
    /// Index into [`models::all`].
    pub robot: usize,
    /// The measuring system.
    pub measuring: MeasuringSystem,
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
    /// Simulated robot move time per station (ms); 0 in tests.
    pub move_time_ms: u64,
    /// Where measured poses come from.
    pub source: Source,
    csv_path: String,
    /// The planned stations' diagnostics (or why the plan is unusable).
    pub plan_check: Option<Result<(MotionDiagnostics, Vec<Warning>), String>>,
    plan_key: Option<(usize, MeasuringSystem, Tool, usize, u64, u64)>,
    /// Captured stations with residuals.
    pub captured: Vec<CaptureRow>,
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
            measuring: MeasuringSystem::VirtualStereo,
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

fn robot_specs() -> Vec<models::RobotSpec> {
    models::all()
}

fn warn_color(ui: &egui::Ui) -> egui::Color32 {
    ui.visuals().warn_fg_color
}

/// 1σ of a pose's translation in µm and rotation in arc-seconds.
fn sigma_um_arcsec(u: &PoseUncertainty) -> ([f64; 3], [f64; 3]) {
    (
        u.sigma_mm.map(|s| s * 1000.0),
        u.sigma_deg.map(|s| s * 3600.0),
    )
}

impl HandEyePanel {
    /// The station plan of the current choices.
    pub fn station_plan(&self) -> StationPlan {
        let specs = robot_specs();
        let rp = specs.get(self.robot).map_or(0.03, |s| s.datasheet_rp_mm);
        let (noise_mm, noise_deg, z, half) = self.measuring.figures();
        let base = StationPlan::default();
        StationPlan {
            count: self.count,
            orientation_spread_deg: self.spread_deg,
            volume_center_mm: nalgebra::Vector3::new(0.0, 0.0, z),
            volume_half_extent_mm: nalgebra::Vector3::from(half),
            flange_from_target: self.tool.flange_from_target(),
            meas_noise_mm: noise_mm,
            meas_noise_rad: noise_deg.to_radians(),
            // The reported flange pose scatters by about a third of the
            // data-sheet repeatability per axis (RP is a ~3σ figure); the
            // rotation as that over a 500 mm lever.
            robot_noise_mm: rp / 3.0,
            robot_noise_rad: rp / 3.0 / 500.0,
            seed: self.seed,
            ..base
        }
    }

    fn robot_name(&self) -> String {
        robot_specs()
            .get(self.robot)
            .map_or_else(|| "robot".into(), |s| s.name.clone())
    }

    /// Re-checks the plan when a choice changed (fast: a simulation of the
    /// planned poses and the pre-solve diagnostics, microseconds).
    fn refresh_plan(&mut self) {
        let key = (
            self.robot,
            self.measuring,
            self.tool,
            self.count,
            self.spread_deg.to_bits(),
            self.seed,
        );
        if self.plan_key == Some(key) {
            return;
        }
        self.plan_key = Some(key);
        let options = HandEyeOptions::default();
        self.plan_check = Some(
            simulate_stations(&self.station_plan())
                .map_err(|e| e.to_string())
                .and_then(|sim| {
                    prepare(&sim.stations, &options)
                        .map(|p| (p.diagnostics, p.warnings))
                        .map_err(|e| e.to_string())
                }),
        );
    }

    /// Whether a job is running.
    pub fn is_busy(&self) -> bool {
        self.job.is_some()
    }

    /// The accepted calibration, once (the workbench adds it to the project).
    pub fn take_accepted(&mut self) -> Option<CalibrationRecord> {
        self.accepted.take()
    }

    /// Starts the capture job (virtual rig or CSV import).
    pub fn start_capture(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        self.captured.clear();
        self.solution = None;
        self.solve_error = None;
        self.comparison = None;
        self.error = None;
        let plan = self.station_plan();
        let source = self.source.clone();
        let every = self.resolve_every.max(1);
        let move_ms = self.move_time_ms;
        let (tx, rx) = mpsc::channel();
        let job = Job::spawn("Hand-eye capture", notify, move |job| {
            capture(job, &plan, &source, every, move_ms, &tx)
        });
        self.progress = Progress::default();
        self.job = Some((job, rx));
    }

    /// Starts the comparison job on the captured stations.
    pub fn start_compare(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let stations: Vec<Station> = self.captured.iter().map(|r| r.station).collect();
        self.error = None;
        let (_tx, rx) = mpsc::channel();
        let job = Job::spawn("Hand-eye method comparison", notify, move |job| {
            let options = HandEyeOptions::default();
            job.progress(0.05, "all methods on all stations");
            let methods = calibrate_all(&stations, &options)
                .map_err(|e| JobError::Failed(format!("the station set cannot be solved: {e}")))?;
            let counts: Vec<usize> = (1..)
                .map(|k| 5 * k)
                .take_while(|&k| k <= stations.len())
                .collect();
            let mut convergence = Vec::with_capacity(counts.len());
            for (i, &k) in counts.iter().enumerate() {
                job.checkpoint()?;
                job.progress(
                    0.1 + 0.9 * i as f32 / counts.len() as f32,
                    format!("convergence study: first {k} stations"),
                );
                convergence.extend(convergence_study(&stations, &[k], &options));
            }
            Ok(JobOutput::Compared(Comparison {
                methods,
                convergence,
            }))
        });
        self.progress = Progress::default();
        self.job = Some((job, rx));
    }

    fn apply_update(&mut self, u: CaptureUpdate) {
        self.progress.fraction = self.captured.len() as f32 / u.total.max(1) as f32;
        self.captured.push(CaptureRow {
            station: u.station,
            distance_mm: None,
            angle_deg: None,
            outlier: false,
        });
        if let Some(solved) = u.solution {
            self.apply_solution(solved);
        }
    }

    fn apply_solution(&mut self, solved: Result<HandEyeSolution, String>) {
        match solved {
            Ok(s) => {
                for row in &mut self.captured {
                    let r = s.stations.iter().find(|r| r.row == row.station.row);
                    row.distance_mm = r.map(|r| r.distance_mm);
                    row.angle_deg = r.map(|r| r.angle_deg);
                    row.outlier = r.is_some_and(|r| r.outlier);
                }
                self.solve_error = None;
                self.solution = Some(s);
            }
            Err(e) => self.solve_error = Some(e),
        }
    }

    fn finished(&mut self, result: Result<JobOutput, JobError>) {
        match result {
            Ok(JobOutput::Captured(captured)) => {
                let (stations, solved) = *captured;
                // The streamed rows may lag behind; the final list is whole.
                if stations.len() != self.captured.len() {
                    self.captured = stations
                        .into_iter()
                        .map(|station| CaptureRow {
                            station,
                            distance_mm: None,
                            angle_deg: None,
                            outlier: false,
                        })
                        .collect();
                }
                if let Some(s) = solved {
                    self.apply_solution(s);
                }
            }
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

    /// What "Accept" does: hands the record to the workbench, which adds
    /// it to the project on its next frame ([`Self::take_accepted`]).
    pub fn accept(&mut self) {
        self.accepted = self.record();
        self.accepted_name = self.accepted.as_ref().map(|r| r.name.clone());
    }

    /// The record "Accept" adds to the project.
    pub fn record(&self) -> Option<CalibrationRecord> {
        let s = self.solution.as_ref()?;
        let mut summary = vec![
            ("robot".to_string(), self.robot_name()),
            (
                "measuring system".to_string(),
                self.measuring.name().to_string(),
            ),
            ("tool".to_string(), self.tool.name().to_string()),
            ("method".to_string(), s.method.name().to_string()),
            ("stations".to_string(), s.stations.len().to_string()),
        ];
        let pose = |name: &str, p: &Isometry3<f64>, u: Option<&PoseUncertainty>| {
            let t = p.translation.vector;
            let (a, b, c) = euler_deg_from_rotation(&p.rotation);
            let mut v = vec![(
                format!("{name} x, y, z (mm) / a, b, c (deg)"),
                format!(
                    "{:.4}, {:.4}, {:.4} / {:.5}, {:.5}, {:.5}",
                    t.x, t.y, t.z, a, b, c
                ),
            )];
            if let Some(u) = u {
                v.push((
                    format!("{name} 1σ (mm) / (deg)"),
                    format!(
                        "{:.5}, {:.5}, {:.5} / {:.6}, {:.6}, {:.6}",
                        u.sigma_mm[0],
                        u.sigma_mm[1],
                        u.sigma_mm[2],
                        u.sigma_deg[0],
                        u.sigma_deg[1],
                        u.sigma_deg[2]
                    ),
                ));
            }
            v
        };
        let u = s.uncertainty.as_ref();
        summary.extend(pose(
            "X flange_from_target",
            &s.flange_from_target,
            u.map(|u| &u.flange_from_target),
        ));
        summary.extend(pose(
            "Y meas_from_base",
            &s.meas_from_base,
            u.map(|u| &u.meas_from_base),
        ));
        summary.push((
            "residual".to_string(),
            format!(
                "e_m {:.5}, RMS {:.4} mm, {:.5} deg",
                s.residual.e_m, s.residual.rms_mm, s.residual.rms_deg
            ),
        ));
        for w in &s.warnings {
            summary.push(("warning".to_string(), w.to_string()));
        }
        Some(CalibrationRecord {
            name: "hand-eye".to_string(),
            kind: "hand-eye".to_string(),
            date: today_iso(),
            summary,
        })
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
            if ui
                .add_enabled(i + 1 < Step::ALL.len(), egui::Button::new("Next ▶"))
                .clicked()
            {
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

    fn setup_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Robot, measuring system and tool");
        ui.label("The unknowns: X = flange_from_target (the tool's target on the flange) and Y = meas_from_base (the robot base in the measuring frame), meas_i = Y · robot_i · X.");
        ui.add_space(6.0);
        let specs = robot_specs();
        let current = specs.get(self.robot).map_or("?", |s| s.name.as_str());
        egui::ComboBox::new("handeye-robot", "Robot")
            .selected_text(format!("virtual {current}"))
            .width(300.0)
            .show_ui(ui, |ui| {
                for (i, s) in specs.iter().enumerate() {
                    ui.selectable_value(&mut self.robot, i, format!("virtual {}", s.name));
                }
            });
        if let Some(s) = specs.get(self.robot) {
            ui.label(format!(
                "    data-sheet repeatability RP {:.0} µm, payload {} kg: reported flange poses scatter {:.0} µm (1σ per axis)",
                s.datasheet_rp_mm * 1000.0,
                s.rated_payload_kg,
                s.datasheet_rp_mm / 3.0 * 1000.0
            ));
        }
        ui.add_space(4.0);
        egui::ComboBox::new("handeye-meas", "Measuring system")
            .selected_text(self.measuring.name())
            .width(300.0)
            .show_ui(ui, |ui| {
                for m in [
                    MeasuringSystem::VirtualStereo,
                    MeasuringSystem::VirtualTracker,
                ] {
                    ui.selectable_value(&mut self.measuring, m, m.name());
                }
            });
        let (mm, deg, z, half) = self.measuring.figures();
        ui.label(format!(
            "    noise {:.0} µm, {:.0}″ (1σ per axis); measurement volume {:.0} x {:.0} x {:.0} mm at {:.1} m",
            mm * 1000.0,
            deg * 3600.0,
            2.0 * half[0],
            2.0 * half[1],
            2.0 * half[2],
            z / 1000.0
        ));
        ui.add_space(4.0);
        egui::ComboBox::new("handeye-tool", "Tool")
            .selected_text(self.tool.name())
            .width(300.0)
            .show_ui(ui, |ui| {
                for t in [Tool::SpindleTarget, Tool::TargetPlate] {
                    ui.selectable_value(&mut self.tool, t, t.name());
                }
            });
        ui.add_space(8.0);
        ui.strong("Measured poses from");
        let virt = matches!(self.source, Source::Virtual);
        if ui
            .radio(
                virt,
                "virtual rig (the robot moves, the measuring system measures)",
            )
            .clicked()
        {
            self.source = Source::Virtual;
        }
        if ui
            .radio(!virt, "CSV import (FORMATS.md handeye stations)")
            .clicked()
        {
            self.source = Source::Csv(self.csv_path.clone());
        }
        if matches!(self.source, Source::Csv(_)) {
            ui.horizontal(|ui| {
                let label = ui.label("CSV file");
                if ui
                    .text_edit_singleline(&mut self.csv_path)
                    .labelled_by(label.id)
                    .changed()
                {
                    self.source = Source::Csv(self.csv_path.clone());
                }
            });
        }
    }

    fn plan_ui(&mut self, ui: &mut egui::Ui) {
        self.refresh_plan();
        ui.heading("Station plan");
        ui.label("Each station puts the target at a random position inside the measurement volume with a, b, c uniform in ±spread about its nominal orientation, so that it keeps facing the measuring system (seed 001 §4.1).");
        ui.add(egui::Slider::new(&mut self.count, 3..=120).text("stations"));
        ui.add(
            egui::Slider::new(&mut self.spread_deg, 0.0..=30.0).text("orientation spread ± (deg)"),
        );
        ui.add(
            egui::Slider::new(&mut self.resolve_every, 1..=10).text("re-solve every n stations"),
        );
        ui.add_space(6.0);
        ui.strong("Diagnostics of the planned set (before solving)");
        match &self.plan_check {
            Some(Ok((d, warnings))) => {
                egui::Grid::new("handeye-plan-diag")
                    .num_columns(2)
                    .striped(true)
                    .show(ui, |ui| {
                        for (k, v) in [
                            ("relative motions", d.motions.to_string()),
                            (
                                "rotation axis spread",
                                format!("{:.2}° (warned below 5°)", d.axis_spread_deg),
                            ),
                            (
                                "median rotation between stations",
                                format!("{:.2}° (warned below 5°)", d.median_rotation_deg),
                            ),
                            (
                                "largest |θA − θB|",
                                format!("{:.1}″", d.max_angle_diff_deg * 3600.0),
                            ),
                            (
                                "largest |dA − dB|",
                                format!("{:.1} µm", d.max_pitch_diff_mm * 1000.0),
                            ),
                        ] {
                            ui.label(k);
                            ui.label(v);
                            ui.end_row();
                        }
                    });
                warnings_ui(ui, warnings);
                if warnings.is_empty() {
                    ui.label("No warnings: the plan determines X and Y.");
                }
            }
            Some(Err(e)) => {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("This plan cannot determine X: {e}"),
                );
            }
            None => {}
        }
    }

    fn capture_ui(&mut self, ui: &mut egui::Ui, notify: impl Fn() + Send + Sync + 'static) {
        ui.heading("Capture");
        ui.horizontal(|ui| {
            let text = match &self.source {
                Source::Virtual => format!("Capture {} stations", self.count),
                Source::Csv(_) => "Import CSV".to_string(),
            };
            if ui
                .add_enabled(!self.is_busy(), egui::Button::new(text))
                .clicked()
            {
                self.start_capture(notify);
            }
            ui.label(match &self.source {
                Source::Virtual => format!(
                    "{} → {}; refined re-solved every {} stations",
                    self.robot_name(),
                    self.measuring.name(),
                    self.resolve_every
                ),
                Source::Csv(p) => format!("from {p}"),
            });
        });
        if let Some(e) = &self.solve_error {
            ui.colored_label(warn_color(ui), format!("Not solved yet: {e}"));
        }
        if let Some(s) = &self.solution {
            ui.label(format!(
                "Solution (refined, {} stations): e_m {:.4}, RMS {:.1} µm, {:.2}″",
                s.stations.len(),
                s.residual.e_m,
                s.residual.rms_mm * 1000.0,
                s.residual.rms_deg * 3600.0
            ));
            warnings_ui(ui, &s.warnings);
        }
        ui.add_space(4.0);
        egui::Grid::new("handeye-capture")
            .num_columns(6)
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "row",
                    "robot x, y, z (mm)",
                    "measured x, y, z (mm)",
                    "residual (µm)",
                    "residual (″)",
                    "",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for r in &self.captured {
                    let t = r.station.base_from_flange.translation.vector;
                    let m = r.station.meas_from_target.translation.vector;
                    ui.label(r.station.row.to_string());
                    ui.monospace(format!("{:9.3} {:9.3} {:9.3}", t.x, t.y, t.z));
                    ui.monospace(format!("{:9.3} {:9.3} {:9.3}", m.x, m.y, m.z));
                    ui.monospace(
                        r.distance_mm
                            .map_or("—".into(), |d| format!("{:7.1}", d * 1000.0)),
                    );
                    ui.monospace(
                        r.angle_deg
                            .map_or("—".into(), |a| format!("{:7.2}", a * 3600.0)),
                    );
                    if r.outlier {
                        ui.colored_label(warn_color(ui), "outlier");
                    } else {
                        ui.label("");
                    }
                    ui.end_row();
                }
            });
    }

    fn compare_ui(&mut self, ui: &mut egui::Ui, notify: impl Fn() + Send + Sync + 'static) {
        ui.heading("Compare methods");
        ui.horizontal(|ui| {
            let ready = self.captured.len() >= 3 && !self.is_busy();
            if ui
                .add_enabled(ready, egui::Button::new("Compare all methods"))
                .clicked()
            {
                self.start_compare(notify);
            }
            ui.label(format!(
                "{} captured stations; the convergence study scores the first k stations' X on all motions (seed Fig. 13)",
                self.captured.len()
            ));
        });
        let Some(c) = &self.comparison else {
            return;
        };
        egui::Grid::new("handeye-compare")
            .num_columns(8)
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "method",
                    "X x, y, z (mm)",
                    "X a, b, c (deg)",
                    "Y x, y, z (mm)",
                    "Y a, b, c (deg)",
                    "e_m (eq. 19)",
                    "RMS (µm)",
                    "RMS (″)",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (m, r) in &c.methods {
                    ui.label(m.name());
                    match r {
                        Ok(s) => {
                            for (p, wt, wr) in
                                [(&s.flange_from_target, 8, 7), (&s.meas_from_base, 9, 8)]
                            {
                                let t = p.translation.vector;
                                let (a, b, cc) = euler_deg_from_rotation(&p.rotation);
                                // Fixed widths per column so that rows align.
                                ui.monospace(format!("{:wt$.4} {:wt$.4} {:wt$.4}", t.x, t.y, t.z));
                                ui.monospace(format!("{a:wr$.4} {b:wr$.4} {cc:wr$.4}"));
                            }
                            ui.monospace(format!("{:.5}", s.residual.e_m));
                            ui.monospace(format!("{:.1}", s.residual.rms_mm * 1000.0));
                            ui.monospace(format!("{:.2}", s.residual.rms_deg * 3600.0));
                        }
                        Err(e) => {
                            ui.colored_label(ui.visuals().error_fg_color, e.to_string());
                        }
                    }
                    ui.end_row();
                }
            });
        ui.add_space(6.0);
        ui.strong("e_m against the number of stations");
        let lines: Vec<(Method, Vec<[f64; 2]>)> = Method::ALL
            .iter()
            .map(|&m| {
                let pts = c
                    .convergence
                    .iter()
                    .filter_map(|p| {
                        p.e_m
                            .iter()
                            .find(|(mm, _)| *mm == m)
                            .and_then(|(_, e)| *e)
                            .filter(|e| *e > 0.0)
                            .map(|e| [p.stations as f64, e.log10()])
                    })
                    .collect();
                (m, pts)
            })
            .collect();
        egui_plot::Plot::new("handeye-convergence")
            .height(300.0)
            .legend(egui_plot::Legend::default())
            .x_axis_label("stations used")
            .y_axis_label("e_m (log scale)")
            .y_axis_formatter(|mark, _| format!("{:.3}", 10f64.powf(mark.value)))
            .show(ui, |plot| {
                for (m, pts) in lines {
                    plot.line(egui_plot::Line::new(m.name(), pts));
                }
            });
    }

    fn accept_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Accept X and Y");
        let Some(s) = &self.solution else {
            ui.label("Capture stations first (step 3).");
            return;
        };
        ui.label(format!(
            "{} on {} stations, {} → {}, tool {}",
            s.method.name(),
            s.stations.len(),
            self.robot_name(),
            self.measuring.name(),
            self.tool.name()
        ));
        warnings_ui(ui, &s.warnings);
        let u = s.uncertainty.as_ref();
        for (title, p, pu) in [
            (
                "X = flange_from_target (in the flange frame)",
                &s.flange_from_target,
                u.map(|u| &u.flange_from_target),
            ),
            (
                "Y = meas_from_base (in the measuring frame)",
                &s.meas_from_base,
                u.map(|u| &u.meas_from_base),
            ),
        ] {
            ui.add_space(6.0);
            ui.strong(title);
            let t = p.translation.vector;
            let (a, b, c) = euler_deg_from_rotation(&p.rotation);
            let sig = pu.map(sigma_um_arcsec);
            egui::Grid::new(title)
                .num_columns(4)
                .striped(true)
                .show(ui, |ui| {
                    for h in ["", "value", "1σ", ""] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for (k, name) in ["x", "y", "z"].iter().enumerate() {
                        ui.label(format!("{name} (mm)"));
                        ui.monospace(format!("{:.4}", t[k]));
                        ui.monospace(sig.map_or("—".into(), |s| format!("± {:.1} µm", s.0[k])));
                        ui.label("");
                        ui.end_row();
                    }
                    for (k, (name, v)) in [("a", a), ("b", b), ("c", c)].iter().enumerate() {
                        ui.label(format!("{name} (deg)"));
                        ui.monospace(format!("{v:.5}"));
                        ui.monospace(sig.map_or("—".into(), |s| format!("± {:.2}″", s.1[k])));
                        ui.label(format!("σ of the rotation about {}", ["x", "y", "z"][k]));
                        ui.end_row();
                    }
                });
        }
        if u.is_none() {
            ui.colored_label(
                warn_color(ui),
                "No uncertainty: the refined covariance is unavailable.",
            );
        }
        ui.add_space(8.0);
        ui.horizontal(|ui| {
            if ui.button("Accept into project").clicked() {
                self.accept();
            }
            if self.accepted_name.is_some() {
                ui.label("accepted: added to the project's calibrations (Project tab)");
            }
        });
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

/// The capture job: station by station from the virtual rig (or the CSV
/// file), streaming each with a re-solve every `every` stations.
fn capture(
    job: &crate::jobs::JobContext,
    plan: &StationPlan,
    source: &Source,
    every: usize,
    move_ms: u64,
    tx: &Sender<CaptureUpdate>,
) -> Result<JobOutput, JobError> {
    job.progress(0.0, "preparing");
    let all = match source {
        Source::Virtual => {
            simulate_stations(plan)
                .map_err(|e| JobError::Failed(e.to_string()))?
                .stations
        }
        Source::Csv(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| JobError::Failed(format!("cannot read {path}: {e}")))?;
            crate::cli::handeye::read_stations(&text, path)
                .map_err(|e| JobError::Failed(e.to_string()))?
        }
    };
    let options = HandEyeOptions::default();
    let solve = |s: &[Station]| calibrate(s, Method::Refined, &options).map_err(|e| e.to_string());
    let total = all.len();
    let mut last = None;
    for (i, station) in all.iter().enumerate() {
        job.checkpoint()?;
        job.progress(
            i as f32 / total.max(1) as f32,
            format!("station {}/{total}: robot moving, measuring", i + 1),
        );
        if move_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(move_ms));
        }
        let n = i + 1;
        let solution = (n >= 3 && (n % every == 0 || n == total)).then(|| solve(&all[..n]));
        last = solution.clone().or(last);
        // The owner may be gone (panel dropped); then nobody needs updates.
        let _ = tx.send(CaptureUpdate {
            station: *station,
            total,
            solution,
        });
    }
    job.progress(1.0, "done");
    Ok(JobOutput::Captured(Box::new((all, last))))
}

/// Today's UTC date (ISO 8601), from the system clock.
fn today_iso() -> String {
    // The date part of the project's time stamp.
    crate::project::now_iso8601()[..10].to_string()
}
