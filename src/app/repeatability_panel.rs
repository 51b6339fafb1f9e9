//! The "Repeatability" tab: plan an ISO 9283 pose repeatability test on a
//! virtual robot, run it in the background (every attained pose is appended
//! to the project and the project saved as it comes), and show the results
//! as the seed's Table does (measured against the simulator's true values)
//! with scatter, bar and drift charts.
//!
//! All numbers come from `pipeline::iso9283` and `sim::robot`; this file
//! only arranges and draws them.

use std::sync::mpsc::{self, Receiver};

use egui::Color32;
use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints, Points};
use nalgebra::Vector3;

use super::command::Command;
use crate::jobs::{take_finished_tracking, Job, JobError, Progress};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::iso9283::Attained;
use crate::pipeline::iso9283::{
    plan_test, point_repeatability, CubeSize, PointRepeatability, TestPlan, TestPlanRequest,
};
use crate::project::{MeasurementRun, PoseSample, Project};
use crate::sim::lasercross_meter::LaserCrossPoseMeter;
use crate::sim::pose_meter::VirtualPoseMeter;
use crate::sim::robot::models::{irb2600, ur5e, RobotSpec};
use crate::sim::robot::run::{evaluate_run, execute_run_in_job, samples_by_point, RunResults};
use crate::sim::robot::virtual_robot::{VirtualRobot, VirtualRobotConfig};

/// Arrivals per point for the simulator's true (reference) values: their
/// own standard error is about 1/sqrt(2·2000) ≈ 1.6 % of RP.
const REFERENCE_ARRIVALS: usize = 2000;

/// Which virtual robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotChoice {
    /// ABB IRB 2600 (the seed's robot).
    Irb2600,
    /// Universal Robots UR5e.
    Ur5e,
}

impl RobotChoice {
    fn spec(self) -> RobotSpec {
        match self {
            RobotChoice::Irb2600 => irb2600(),
            RobotChoice::Ur5e => ur5e(),
        }
    }

    fn config(self, seed: u64) -> VirtualRobotConfig {
        match self {
            RobotChoice::Irb2600 => VirtualRobotConfig::irb2600(seed),
            RobotChoice::Ur5e => VirtualRobotConfig::ur5e(seed),
        }
    }
}

/// Measures the robot's attained pose (base_from_flange) for a run.
type MeasureFn = dyn FnMut(&VirtualRobot) -> Result<nalgebra::Isometry3<f64>, String>;

/// Which virtual measuring system measures the attained poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeterChoice {
    /// The laser-cross fixture: rendered camera images, cross finder and
    /// exact inverse per pose (`sim::lasercross_meter`).
    LaserCross,
    /// A pose meter with seed 000's stated noise added to the truth
    /// (`sim::pose_meter`): fast, for planning and demonstrations.
    PoseMeter,
}

impl MeterChoice {
    fn label(self) -> &'static str {
        match self {
            MeterChoice::LaserCross => "laser cross (images)",
            MeterChoice::PoseMeter => "pose meter (0.75 µm, 1″)",
        }
    }

    fn description(self) -> &'static str {
        match self {
            MeterChoice::LaserCross => {
                "Each pose measured through three rendered camera images, the cross \
                 finder and the exact inverse of the virtual laser-cross rig (its \
                 systematic errors uncompensated)."
            }
            MeterChoice::PoseMeter => {
                "Measured by the virtual pose meter (σ 0.75 µm, 1″), seed 000's stated accuracy."
            }
        }
    }
}

/// A finished run: results and the simulator's true values per point.
pub struct RunOutcome {
    /// The ISO 9283 results.
    pub results: RunResults,
    /// RP, RPa, RPb, RPc of the scatter model itself, per point.
    pub reference: Vec<PointRepeatability>,
}

/// The tab's state.
pub struct RepeatabilityPanel {
    /// The robot under test.
    pub robot: RobotChoice,
    /// Cube edge (mm); `None` = the largest cube in the working range.
    pub edge_mm: Option<f64>,
    /// Cycles per point (ISO: 30).
    pub cycles: u32,
    /// Seed of the virtual robot and measuring system.
    pub seed: u64,
    /// Simulated time per move (ms) so a run looks like one; 0 = as fast as possible.
    pub pace_ms: u64,
    /// The measuring system.
    pub meter: MeterChoice,
    /// The current plan, or why there is none.
    pub plan: Option<Result<TestPlan, String>>,
    job: Option<Job<RunOutcome>>,
    progress: Progress,
    incoming: Option<Receiver<PoseSample>>,
    run_index: Option<usize>,
    /// The last finished run's outcome.
    pub outcome: Option<RunOutcome>,
    /// The last error.
    pub error: Option<String>,
    selected_point: usize,
    export_message: Option<String>,
}

impl Default for RepeatabilityPanel {
    fn default() -> Self {
        Self {
            robot: RobotChoice::Irb2600,
            edge_mm: None,
            cycles: 30,
            seed: 1,
            pace_ms: 15,
            meter: MeterChoice::PoseMeter,
            plan: None,
            job: None,
            progress: Progress::default(),
            incoming: None,
            run_index: None,
            outcome: None,
            error: None,
            selected_point: 0,
            export_message: None,
        }
    }
}

impl RepeatabilityPanel {
    /// Plans the test for the current settings.
    pub fn make_plan(&mut self) {
        let spec = self.robot.spec();
        let mut request = TestPlanRequest::seed_layout(
            spec.working_centre_mm,
            spec.test_orientation_abc_deg,
            spec.max_speed_mm_s,
            spec.rated_payload_kg,
            800.0,
        );
        request.cycles = self.cycles;
        if let Some(edge) = self.edge_mm {
            request.size = CubeSize::EdgeMm(edge);
        }
        self.plan = Some(plan_test(&request, &spec).map_err(|e| e.to_string()));
    }

    /// Starts the run of the current plan; samples go into a new run of
    /// `project`.
    pub fn start(&mut self, project: &mut Project, repaint: impl Fn() + Send + Sync + 'static) {
        let Some(Ok(plan)) = self.plan.clone() else {
            return;
        };
        let robot_choice = self.robot;
        let meter_choice = self.meter;
        let seed = self.seed;
        let pace = std::time::Duration::from_millis(self.pace_ms);
        let (tx, rx) = mpsc::channel();
        let name = format!("run-{}", project.runs.len() + 1);
        project.runs.push(MeasurementRun {
            name: name.clone(),
            kind: format!(
                "ISO 9283 repeatability, virtual {}, {}",
                robot_choice.spec().name,
                meter_choice.label()
            ),
            started: crate::project::now_iso8601(),
            samples: Vec::new(),
        });
        self.run_index = Some(project.runs.len() - 1);
        self.incoming = Some(rx);
        self.outcome = None;
        self.error = None;
        let job = Job::spawn(&format!("ISO 9283 {name}"), repaint, move |ctx| {
            let mut robot = VirtualRobot::new(robot_choice.config(seed))
                .map_err(|e| JobError::Failed(e.to_string()))?;
            let mut measure: Box<MeasureFn> = match meter_choice {
                MeterChoice::PoseMeter => {
                    let mut meter = VirtualPoseMeter::seed_000(seed.wrapping_add(1000));
                    Box::new(move |r: &VirtualRobot| Ok(meter.measure(&r.actual_flange_pose())))
                }
                MeterChoice::LaserCross => {
                    ctx.progress(0.0, "reference images");
                    let commanded: Vec<_> =
                        plan.points.iter().map(|p| p.base_from_flange()).collect();
                    let mut meter =
                        LaserCrossPoseMeter::typical(&commanded, seed.wrapping_add(1000))
                            .map_err(|e| JobError::Failed(e.to_string()))?;
                    Box::new(move |r: &VirtualRobot| {
                        meter
                            .measure(&r.actual_flange_pose())
                            .map_err(|e| e.to_string())
                    })
                }
            };
            let samples = execute_run_in_job(ctx, &plan, &mut robot, &mut *measure, |s| {
                std::thread::sleep(pace);
                tx.send(*s)
                    .map_err(|_| "the workbench stopped listening".to_string())
            })?;
            ctx.progress(1.0, "evaluating");
            let results =
                evaluate_run(&plan, &samples, 10).map_err(|e| JobError::Failed(e.to_string()))?;
            let reference = plan
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    let arrivals = robot
                        .scatter_samples(
                            &p.base_from_flange(),
                            REFERENCE_ARRIVALS,
                            seed + 10 + k as u64,
                        )
                        .map_err(|e| JobError::Failed(e.to_string()))?;
                    let attained: Vec<Attained> = arrivals
                        .iter()
                        .enumerate()
                        .map(|(i, pose)| {
                            let (a, b, c) = euler_deg_from_rotation(&pose.rotation);
                            Attained {
                                cycle: i as u32 + 1,
                                position_mm: pose.translation.vector,
                                abc_deg: Vector3::new(a, b, c),
                            }
                        })
                        .collect();
                    point_repeatability(&p.label, &attained)
                        .map_err(|e| JobError::Failed(e.to_string()))
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(RunOutcome { results, reference })
        });
        self.progress = Progress::default();
        self.job = Some(job);
    }

    /// Imports a measurement table (`point,cycle,x,y,z,a,b,c`, from any
    /// measuring system) as a new run of `project` and evaluates it. The
    /// whole file is checked first: a rejected file changes nothing and the
    /// message names the line and column.
    pub fn import_csv(
        &mut self,
        text: &str,
        file: &str,
        project: &mut Project,
    ) -> Result<(), String> {
        let samples = crate::formats::measurement_csv::samples_from_csv(text, file)
            .map_err(|e| e.to_string())?;
        let repeatability = crate::pipeline::iso9283::repeatability(&samples_by_point(&samples))
            .map_err(|e| format!("{file}: {e}"))?;
        project.runs.push(MeasurementRun {
            name: format!("import-{}", project.runs.len() + 1),
            kind: format!("ISO 9283 repeatability, imported from {file}"),
            started: crate::project::now_iso8601(),
            samples,
        });
        self.run_index = Some(project.runs.len() - 1);
        self.incoming = None;
        self.error = None;
        // An imported table has no commanded poses (no AP) and no simulator
        // truth to compare with.
        self.outcome = Some(RunOutcome {
            results: RunResults {
                repeatability,
                accuracy: Vec::new(),
                drift: Vec::new(),
            },
            reference: Vec::new(),
        });
        Ok(())
    }

    /// Appends arrived samples to the project's run; returns whether any came.
    fn drain(&mut self, project: &mut Project) -> bool {
        let (Some(rx), Some(index)) = (&self.incoming, self.run_index) else {
            return false;
        };
        let mut any = false;
        while let Ok(sample) = rx.try_recv() {
            if let Some(run) = project.runs.get_mut(index) {
                run.samples.push(sample);
                any = true;
            }
        }
        any
    }

    fn poll(&mut self, project: &mut Project, commands: &mut Vec<Command>) {
        if self.drain(project) {
            // Every attained pose is on disk before the next one is shown:
            // a crash loses at most the current move.
            commands.push(Command::SaveQuietly);
        }
        if let Some(result) = take_finished_tracking(&mut self.job, &mut self.progress) {
            if self.drain(project) {
                commands.push(Command::SaveQuietly);
            }
            match result {
                Ok(outcome) => self.outcome = Some(outcome),
                Err(e) => self.error = Some(self.run_error(project, &e)),
            }
        }
    }

    /// What the user reads when a run ends without results: a cancelled
    /// run says how many poses it kept (they are in the project).
    fn run_error(&self, project: &Project, e: &JobError) -> String {
        let run = self.run_index.and_then(|i| project.runs.get(i));
        match (e, run) {
            (JobError::Cancelled, Some(run)) => format!(
                "Cancelled; the {} poses measured are kept in {}.",
                run.samples.len(),
                run.name
            ),
            _ => e.to_string(),
        }
    }

    /// The running job, for the status bar.
    pub fn job_status(&self) -> Option<crate::jobs::JobStatus> {
        self.job.as_ref().and_then(|j| j.status())
    }

    /// Waits for the running job and applies its result (tests only).
    pub fn finish_jobs_blocking(&mut self, project: &mut Project) {
        if let Some(job) = self.job.take() {
            let result = job.wait();
            self.drain(project);
            match result {
                Ok(outcome) => self.outcome = Some(outcome),
                Err(e) => self.error = Some(self.run_error(project, &e)),
            }
        }
    }

    /// Draws the tab.
    pub fn ui(&mut self, ui: &mut egui::Ui, project: &mut Project, commands: &mut Vec<Command>) {
        self.poll(project, commands);
        if self.plan.is_none() {
            self.make_plan();
        }
        egui::Panel::left("repeatability-controls")
            .resizable(false)
            .default_size(260.0)
            .show(ui, |ui| self.controls_ui(ui, project));
        egui::CentralPanel::default().show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.results_ui(ui, project));
        });
    }

    fn controls_ui(&mut self, ui: &mut egui::Ui, project: &mut Project) {
        ui.heading("ISO 9283 test");
        let running = self.job.is_some();
        ui.add_enabled_ui(!running, |ui| {
            let before = (self.robot, self.edge_mm, self.cycles);
            egui::ComboBox::new("repeatability-robot", "Robot")
                .selected_text(self.robot.spec().name)
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.robot, RobotChoice::Irb2600, irb2600().name);
                    ui.selectable_value(&mut self.robot, RobotChoice::Ur5e, ur5e().name);
                });
            let mut largest = self.edge_mm.is_none();
            ui.checkbox(&mut largest, "Largest cube in the working range");
            if largest {
                self.edge_mm = None;
            } else {
                let mut edge = self.edge_mm.unwrap_or(400.0);
                ui.add(egui::Slider::new(&mut edge, 50.0..=1000.0).text("cube edge (mm)"));
                self.edge_mm = Some(edge);
            }
            ui.add(egui::Slider::new(&mut self.cycles, 2..=60).text("cycles"));
            ui.add(egui::DragValue::new(&mut self.seed).prefix("seed "));
            ui.add(egui::Slider::new(&mut self.pace_ms, 0..=50).text("ms per move"));
            egui::ComboBox::new("repeatability-meter", "meter")
                .selected_text(self.meter.label())
                .show_ui(ui, |ui| {
                    for m in [MeterChoice::LaserCross, MeterChoice::PoseMeter] {
                        ui.selectable_value(&mut self.meter, m, m.label());
                    }
                });
            if before != (self.robot, self.edge_mm, self.cycles) {
                self.make_plan();
            }
        });
        ui.separator();
        match &self.plan {
            Some(Ok(plan)) => {
                ui.label(format!(
                    "Cube edge {:.1} mm, {} points x {} cycles",
                    plan.cube_edge_mm,
                    plan.points.len(),
                    plan.cycles
                ));
                ui.label(format!(
                    "Speed {:.0} mm/s, load {:.1} kg",
                    plan.speed_mm_s, plan.load_kg
                ));
                egui::Grid::new("planned-points")
                    .striped(true)
                    .show(ui, |ui| {
                        for p in &plan.points {
                            ui.monospace(&p.label);
                            ui.monospace(format!(
                                "{:8.1} {:8.1} {:8.1}",
                                p.position_mm.x, p.position_mm.y, p.position_mm.z
                            ));
                            ui.end_row();
                        }
                    });
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, format!("Cannot plan: {e}"));
            }
            None => {}
        }
        ui.separator();
        if let Some(job) = &self.job {
            ui.add(
                egui::ProgressBar::new(self.progress.fraction).text(self.progress.text.as_str()),
            );
            if ui.button("Cancel run").clicked() {
                job.cancel();
            }
        } else {
            let can_run = matches!(self.plan, Some(Ok(_)));
            if ui
                .add_enabled(can_run, egui::Button::new("Run on the virtual robot"))
                .clicked()
            {
                let c = ui.ctx().clone();
                self.start(project, move || c.request_repaint());
            }
        }
        let finished = self.job.is_none() && self.outcome.is_some();
        if let (true, Some(run)) = (finished, self.run_index.and_then(|i| project.runs.get(i))) {
            let samples = run.samples.clone();
            ui.horizontal(|ui| {
                if ui.button("Export raw CSV…").clicked() {
                    self.export(&samples, false);
                }
                if ui.button("Export results CSV…").clicked() {
                    self.export(&samples, true);
                }
            });
            if let Some(m) = &self.export_message {
                ui.label(m);
            }
        }
        ui.weak(self.meter.description());
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
    }

    /// Writes the run's raw samples (`point,cycle,x,y,z,a,b,c`) or its
    /// results (the `poselab repeatability --format csv` table) to a file
    /// chosen in a dialog.
    fn export(&mut self, samples: &[PoseSample], results: bool) {
        let raw = crate::formats::measurement_csv::samples_to_csv(samples);
        let text = if results {
            let report = crate::formats::measurement_csv::parse_measurements(&raw, "run").and_then(
                |parsed| {
                    let points: Vec<_> = parsed.iter().map(|(p, _)| p.clone()).collect();
                    crate::pipeline::iso9283::repeatability(&points)
                        .map_err(|e| crate::formats::measurement_csv::locate(&e, &parsed, "run"))
                },
            );
            match report {
                Ok(r) => crate::formats::repeatability_report::report_csv(&r),
                Err(e) => {
                    self.export_message = Some(e.to_string());
                    return;
                }
            }
        } else {
            raw
        };
        let name = if results {
            "repeatability-results.csv"
        } else {
            "repeatability-raw.csv"
        };
        let Some(path) = rfd::FileDialog::new()
            .set_file_name(name)
            .add_filter("CSV", &["csv"])
            .save_file()
        else {
            return;
        };
        self.export_message = Some(match std::fs::write(&path, text) {
            Ok(()) => format!("Exported {}", path.display()),
            Err(e) => format!("cannot write {}: {e}", path.display()),
        });
    }

    fn results_ui(&mut self, ui: &mut egui::Ui, project: &Project) {
        let Some(outcome) = &self.outcome else {
            let n = self
                .run_index
                .and_then(|i| project.runs.get(i))
                .map_or(0, |r| r.samples.len());
            if n > 0 {
                ui.label(format!("{n} poses measured so far"));
            } else {
                ui.label("Plan a test and run it; results appear here.");
            }
            return;
        };
        let report = &outcome.results.repeatability;
        ui.heading("Results (ISO 9283)");
        egui::Grid::new("repeatability-results")
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "Point",
                    "n",
                    "RP (µm)",
                    "ref RP (µm)",
                    "RPa (″)",
                    "RPb (″)",
                    "RPc (″)",
                    "ref RPa/b/c (″)",
                    "AP (mm)",
                    "drift (µm)",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (k, p) in report.points.iter().enumerate() {
                    let r = outcome.reference.get(k);
                    ui.monospace(&p.point);
                    ui.monospace(p.n.to_string());
                    ui.monospace(format!("{:.1}", p.rp_mm * 1e3));
                    ui.monospace(r.map_or("-".into(), |r| format!("{:.1}", r.rp_mm * 1e3)));
                    for axis in 0..3 {
                        ui.monospace(format!("{:.2}", p.rp_abc_deg[axis] * 3600.0));
                    }
                    ui.monospace(r.map_or("-".into(), |r| {
                        format!(
                            "{:.2} {:.2} {:.2}",
                            r.rp_abc_deg.x * 3600.0,
                            r.rp_abc_deg.y * 3600.0,
                            r.rp_abc_deg.z * 3600.0
                        )
                    }));
                    ui.monospace(
                        outcome
                            .results
                            .accuracy
                            .get(k)
                            .map_or("-".into(), |a| format!("{:.4}", a.ap_mm)),
                    );
                    ui.monospace(
                        outcome
                            .results
                            .drift
                            .get(k)
                            .map_or("-".into(), |d| format!("{:.1}", d.trend_over_run_mm * 1e3)),
                    );
                    ui.end_row();
                }
            });
        ui.label(format!("RP max {:.1} µm", report.rp_max_mm * 1e3));
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Scatter of");
            for (k, p) in report.points.iter().enumerate() {
                ui.selectable_value(&mut self.selected_point, k, &p.point);
            }
        });
        if let Some(p) = report.points.get(self.selected_point) {
            ui.horizontal(|ui| {
                scatter_plot(ui, "scatter-xy", p, (0, 1), "x (µm)", "y (µm)");
                scatter_plot(ui, "scatter-xz", p, (0, 2), "x (µm)", "z (µm)");
            });
        }
        ui.horizontal(|ui| {
            let measured: Vec<Bar> = report
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0 - 0.18, p.rp_mm * 1e3).width(0.34))
                .collect();
            let reference: Vec<Bar> = outcome
                .reference
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0 + 0.18, p.rp_mm * 1e3).width(0.34))
                .collect();
            Plot::new("rp-bars")
                .width(360.0)
                .height(220.0)
                .legend(Legend::default())
                .x_axis_label("point")
                .y_axis_label("RP (µm)")
                .allow_scroll(false)
                .show(ui, |plot| {
                    plot.bar_chart(
                        BarChart::new("measured RP", measured)
                            .color(Color32::from_rgb(90, 160, 255)),
                    );
                    plot.bar_chart(
                        BarChart::new("true RP", reference).color(Color32::from_rgb(250, 170, 60)),
                    );
                });
            let colors = [
                Color32::from_rgb(230, 90, 90),
                Color32::from_rgb(90, 200, 120),
                Color32::from_rgb(120, 140, 255),
            ];
            Plot::new("rpabc-bars")
                .width(360.0)
                .height(220.0)
                .legend(Legend::default())
                .x_axis_label("point")
                .y_axis_label("RPa, RPb, RPc (″)")
                .allow_scroll(false)
                .show(ui, |plot| {
                    for (axis, name) in ["RPa", "RPb", "RPc"].into_iter().enumerate() {
                        let bars: Vec<Bar> = report
                            .points
                            .iter()
                            .enumerate()
                            .map(|(k, p)| {
                                Bar::new(
                                    k as f64 + 1.0 + (axis as f64 - 1.0) * 0.25,
                                    p.rp_abc_deg[axis] * 3600.0,
                                )
                                .width(0.22)
                            })
                            .collect();
                        plot.bar_chart(BarChart::new(name, bars).color(colors[axis]));
                    }
                });
        });
        Plot::new("drift")
            .height(200.0)
            .legend(Legend::default())
            .x_axis_label("cycle")
            .y_axis_label("l (µm)")
            .allow_scroll(false)
            .show(ui, |plot| {
                for p in &report.points {
                    let series: PlotPoints = p
                        .deviations
                        .iter()
                        .map(|d| [d.cycle as f64, d.l_mm * 1e3])
                        .collect();
                    plot.line(Line::new(p.point.clone(), series));
                }
            });
    }
}

/// Attained positions around the barycentre in one projection (µm) with
/// the RP circle.
fn scatter_plot(
    ui: &mut egui::Ui,
    id: &str,
    p: &PointRepeatability,
    axes: (usize, usize),
    x: &str,
    y: &str,
) {
    let points: PlotPoints = p
        .deviations
        .iter()
        .map(|d| [d.position_mm[axes.0] * 1e3, d.position_mm[axes.1] * 1e3])
        .collect();
    let rp_um = p.rp_mm * 1e3;
    let circle: PlotPoints = (0..=120)
        .map(|i| {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            [rp_um * t.cos(), rp_um * t.sin()]
        })
        .collect();
    Plot::new(id)
        .width(300.0)
        .height(260.0)
        .data_aspect(1.0)
        .legend(Legend::default())
        .x_axis_label(x)
        .y_axis_label(y)
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.points(Points::new(format!("{} attained", p.point), points).radius(2.5));
            plot.line(Line::new(format!("RP = {rp_um:.1} µm"), circle));
        });
}
