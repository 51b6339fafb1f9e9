//! The "Repeatability" tab: plan an ISO 9283 pose repeatability test on a
//! virtual robot, run it in the background (every attained pose is appended
//! to the project and the project saved as it comes), and show the results
//! as the seed's Table does (measured against the simulator's true values)
//! with scatter, bar and drift charts.
//!
//! The session is `workflows::repeatability_run` (the same as `poselab
//! iso9283-run`), its devices come from the rig factory `sim::rig`; this
//! module holds the tab's state, [`controls`] and [`charts`] draw it.

mod charts;
mod controls;

use std::sync::mpsc::{self, Receiver};

use super::command::Command;
use crate::pipeline::iso9283::{PointRepeatability, TestPlan};
use crate::project::{now_iso8601, MeasurementRun, PoseSample, Project};
use crate::sim::rig::{resolve_robot_model, PoseMeterKind, VirtualRig};
use crate::workflows::job::{take_finished_tracking, Job, JobError, Progress};
use crate::workflows::repeatability_run::{
    imported_run, new_run_record, plan_for_robot, results_record, run_iso9283, stored_run_results,
    RunResults,
};

/// Arrivals per point for the simulator's true (reference) values: their
/// own standard error is about 1/sqrt(2·2000) ≈ 1.6 % of RP.
const REFERENCE_ARRIVALS: usize = 2000;

/// The robot the tab starts with: the seed's ABB IRB 2600.
const DEFAULT_ROBOT: &str = "ABB IRB 2600";

/// What the meter combo box says of a measuring system.
fn meter_label(meter: PoseMeterKind) -> &'static str {
    match meter {
        PoseMeterKind::LaserCross => "laser cross (images)",
        PoseMeterKind::PoseMeter => "pose meter (0.75 µm, 1″)",
    }
}

fn meter_description(meter: PoseMeterKind) -> &'static str {
    match meter {
        PoseMeterKind::LaserCross => {
            "Each pose measured through three rendered camera images, the cross \
             finder and the exact inverse of the virtual laser-cross rig (its \
             systematic errors uncompensated)."
        }
        PoseMeterKind::PoseMeter => {
            "Measured by the virtual pose meter (σ 0.75 µm, 1″), the accuracy the laser-cross paper states for its fixture."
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
    /// The robot under test (a model of `sim::rig::robot_models`).
    pub robot: String,
    /// Cube edge (mm); `None` = the largest cube in the working range.
    pub edge_mm: Option<f64>,
    /// Cycles per point (ISO: 30).
    pub cycles: u32,
    /// Seed of the virtual robot and measuring system.
    pub seed: u64,
    /// Simulated time per move (ms) so a run looks like one; 0 = as fast as possible.
    pub pace_ms: u64,
    /// The measuring system.
    pub meter: PoseMeterKind,
    /// The current plan, or why there is none.
    pub plan: Option<Result<TestPlan, String>>,
    job: Option<Job<RunOutcome>>,
    progress: Progress,
    incoming: Option<Receiver<PoseSample>>,
    run_id: Option<String>,
    /// The last finished run's outcome.
    pub outcome: Option<RunOutcome>,
    /// The last error.
    pub error: Option<String>,
    selected_point: usize,
    /// Set while the tab shows a stored run reopened from the project
    /// (what it was: id, date, robot, meter, seed).
    pub stored: Option<String>,
    /// A second stored run shown beside this one (its id and results).
    pub compare: Option<(String, RunResults)>,
}

impl Default for RepeatabilityPanel {
    fn default() -> Self {
        Self {
            robot: resolve_robot_model(DEFAULT_ROBOT).unwrap_or_else(|_| DEFAULT_ROBOT.into()),
            edge_mm: None,
            cycles: 30,
            seed: 1,
            pace_ms: 15,
            meter: PoseMeterKind::PoseMeter,
            plan: None,
            job: None,
            progress: Progress::default(),
            incoming: None,
            run_id: None,
            outcome: None,
            error: None,
            selected_point: 0,
            stored: None,
            compare: None,
        }
    }
}

impl RepeatabilityPanel {
    /// Plans the test for the current settings.
    pub fn make_plan(&mut self) {
        let plan = VirtualRig::new(self.seed)
            .robot(&self.robot)
            .map_err(|e| e.to_string())
            .and_then(|robot| {
                plan_for_robot(&*robot, self.cycles, self.edge_mm).map_err(|e| e.to_string())
            });
        self.plan = Some(plan);
    }

    /// Starts the run of the current plan; samples go into a new run record
    /// of `project` (test conditions and commanded poses first).
    pub fn start(&mut self, project: &mut Project, repaint: impl Fn() + Send + Sync + 'static) {
        let Some(Ok(plan)) = self.plan.clone() else {
            return;
        };
        let model = self.robot.clone();
        let meter = self.meter;
        let seed = self.seed;
        let pace = std::time::Duration::from_millis(self.pace_ms);
        let (tx, rx) = mpsc::channel();
        self.stored = None;
        let id = project.new_record_id("run");
        let mut record = new_run_record(&plan, &model, meter.name(), Some(seed), &now_iso8601());
        record.id = id.clone();
        record.name = id.clone();
        project.runs.push(record);
        self.run_id = Some(id.clone());
        self.incoming = Some(rx);
        self.outcome = None;
        self.error = None;
        let job = Job::spawn(&format!("ISO 9283 {id}"), repaint, move |ctx| {
            if meter == PoseMeterKind::LaserCross {
                ctx.progress(0.0, "reference images");
            }
            let commanded: Vec<_> = plan.points.iter().map(|p| p.base_from_flange()).collect();
            let mut devices = VirtualRig::new(seed)
                .iso9283_devices(&model, meter, &commanded)
                .map_err(|e| JobError::Failed(e.to_string()))?;
            let results = run_iso9283(ctx, &plan, &mut *devices.robot, &mut *devices.meter, |s| {
                std::thread::sleep(pace);
                tx.send(*s)
                    .map_err(|_| "the workbench stopped listening".to_string())
            })?;
            let reference = devices
                .truth
                .repeatability(&plan, REFERENCE_ARRIVALS)
                .map_err(|e| JobError::Failed(e.to_string()))?;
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
        let (mut record, results) =
            imported_run(samples, file, &now_iso8601()).map_err(|e| format!("{file}: {e}"))?;
        record.id = project.new_record_id("run");
        record.name = format!("import {}", record.id);
        self.run_id = Some(record.id.clone());
        project.runs.push(record);
        self.incoming = None;
        self.error = None;
        // An imported table has no commanded poses (no AP) and no simulator
        // truth to compare with.
        self.outcome = Some(RunOutcome {
            results,
            reference: Vec::new(),
        });
        Ok(())
    }

    /// Appends arrived samples to the project's run; returns whether any came.
    fn drain(&mut self, project: &mut Project) -> bool {
        let (Some(rx), Some(id)) = (&self.incoming, &self.run_id) else {
            return false;
        };
        let mut any = false;
        while let Ok(sample) = rx.try_recv() {
            if let Some(run) = project.run_mut(id) {
                run.samples.push(sample);
                any = true;
            }
        }
        any
    }

    /// Applies a finished job: the results go into the panel and into the
    /// run's record.
    fn finished(&mut self, project: &mut Project, result: Result<RunOutcome, JobError>) {
        match result {
            Ok(outcome) => {
                if let Some(run) = self.run_id.as_deref().and_then(|id| project.run_mut(id)) {
                    run.results = Some(results_record(&outcome.results));
                }
                self.outcome = Some(outcome);
            }
            Err(e) => self.error = Some(self.run_error(project, &e)),
        }
    }

    fn poll(&mut self, project: &mut Project, commands: &mut Vec<Command>) {
        if self.drain(project) {
            // Every attained pose is on disk before the next one is shown:
            // a crash loses at most the current move.
            commands.push(Command::SaveQuietly);
        }
        if let Some(result) = take_finished_tracking(&mut self.job, &mut self.progress) {
            self.drain(project);
            self.finished(project, result);
            commands.push(Command::SaveQuietly);
        }
    }

    /// Shows the stored run `id` of `project` (read-only): its results are
    /// recomputed from its samples and commanded poses; the simulator's
    /// true values are not part of a record, so they are not shown.
    pub fn show_stored(&mut self, project: &Project, id: &str) -> Result<(), String> {
        if self.job.is_some() {
            return Err("a run is in progress; cancel it first".into());
        }
        let run = project
            .runs
            .iter()
            .find(|r| r.id == id)
            .ok_or_else(|| format!("no run {id} in the project"))?;
        let results = stored_run_results(run).map_err(|e| format!("{id}: {e}"))?;
        let conditions = run.conditions.as_ref().map_or(String::new(), |c| {
            let seed = c
                .virtual_rig_seed
                .map_or(String::new(), |s| format!(", virtual rig seed {s}"));
            format!(
                ", {}, {}, {} cycles{seed}",
                c.robot, c.measuring_system, c.cycles
            )
        });
        let name = if run.name == run.id {
            String::new()
        } else {
            format!(" \"{}\"", run.name)
        };
        self.stored = Some(format!(
            "Stored run {id}{name}, started {}{conditions}: {} poses (read-only)",
            run.started,
            run.samples.len()
        ));
        self.run_id = Some(id.to_string());
        self.outcome = Some(RunOutcome {
            results,
            reference: Vec::new(),
        });
        self.error = None;
        self.selected_point = 0;
        Ok(())
    }

    /// Shows stored run `id` beside the tab's run (`None` clears it).
    pub fn compare_with(&mut self, project: &Project, id: Option<&str>) -> Result<(), String> {
        let Some(id) = id else {
            self.compare = None;
            return Ok(());
        };
        let run = project
            .runs
            .iter()
            .find(|r| r.id == id)
            .ok_or_else(|| format!("no run {id} in the project"))?;
        let results = stored_run_results(run).map_err(|e| format!("{id}: {e}"))?;
        self.compare = Some((id.to_string(), results));
        Ok(())
    }

    /// The run record of the tab, if any.
    fn run<'a>(&self, project: &'a Project) -> Option<&'a MeasurementRun> {
        let id = self.run_id.as_deref()?;
        project.runs.iter().find(|r| r.id == id)
    }

    /// What the user reads when a run ends without results: a cancelled
    /// run says how many poses it kept (they are in the project).
    fn run_error(&self, project: &Project, e: &JobError) -> String {
        match (e, self.run(project)) {
            (JobError::Cancelled, Some(run)) => format!(
                "Cancelled; the {} poses measured are kept in {}.",
                run.samples.len(),
                run.id
            ),
            _ => e.to_string(),
        }
    }

    /// The running job, for the status bar.
    pub fn job_status(&self) -> Option<crate::workflows::job::JobStatus> {
        self.job.as_ref().and_then(|j| j.status())
    }

    /// Waits for the running job and applies its result (tests only).
    pub fn finish_jobs_blocking(&mut self, project: &mut Project) {
        if let Some(job) = self.job.take() {
            let result = job.wait();
            self.drain(project);
            self.finished(project, result);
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
            .show(ui, |ui| self.controls_ui(ui, project, commands));
        egui::CentralPanel::default().show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.results_ui(ui, project));
        });
    }
}
