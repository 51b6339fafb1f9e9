//! The Stereo panel's "Seed experiments" view: seed 001 §3.2–3.4 run on
//! the virtual rig at the image level (`workflows::seed_experiments`, the same
//! code as `poselab seed-experiments`) in a job with progress and cancel,
//! and their tables: the calibration summary, §3.3 distance accuracy per
//! method and target count, §3.4 6D accuracy per target set.

use crate::pipeline::targets::Method;
use crate::workflows::job::{take_finished_tracking, Job, JobError, JobStatus, Progress};
use crate::workflows::seed_experiments::{
    run_seed_experiments, DistanceReport, SeedExperimentError, SeedExperimentOptions,
    SeedExperimentReport, SixDReport,
};

/// The experiments' state: options of the next run, the running job and
/// the last report.
pub struct SeedExperiments {
    /// Options of the next run.
    pub options: SeedExperimentOptions,
    /// The last report.
    pub report: Option<SeedExperimentReport>,
    /// Why the last run failed.
    pub error: Option<String>,
    job: Option<Job<SeedExperimentReport>>,
    progress: Progress,
}

impl Default for SeedExperiments {
    /// A quick run (30 pairs, 25 poses, the CI counts) with point-line and
    /// the gray-weighted centroid; the seed's own counts are one click away.
    fn default() -> Self {
        Self {
            options: SeedExperimentOptions {
                pairs: 30,
                poses: 25,
                methods: vec![Method::PointLine, Method::Centroid],
                ..SeedExperimentOptions::default()
            },
            report: None,
            error: None,
            job: None,
            progress: Progress::default(),
        }
    }
}

impl SeedExperiments {
    /// Starts a run with the current options (cancels a running one).
    pub fn start(&mut self, repaint: impl Fn() + Send + Sync + 'static) {
        if let Some(job) = &self.job {
            job.cancel();
        }
        self.error = None;
        self.progress = Progress::default();
        let options = self.options.clone();
        self.job = Some(Job::spawn("Seed experiments", repaint, move |ctx| {
            let mut progress = |fraction: f32, text: &str| {
                ctx.progress(fraction, text);
                !ctx.is_cancelled()
            };
            run_seed_experiments(&options, &mut progress).map_err(|e| match e {
                SeedExperimentError::Cancelled => JobError::Cancelled,
                e => JobError::Failed(e.to_string()),
            })
        }));
    }

    /// The running job, for the status bar.
    pub fn job_status(&self) -> Option<JobStatus> {
        self.job.as_ref().and_then(|j| j.status())
    }

    /// Waits for the running job and applies it (tests only).
    pub fn finish_blocking(&mut self) {
        if let Some(job) = self.job.take() {
            self.apply(job.wait());
        }
    }

    /// Applies a finished run (each frame, whichever view is shown).
    pub fn poll(&mut self) {
        if let Some(result) = take_finished_tracking(&mut self.job, &mut self.progress) {
            self.apply(result);
        }
    }

    fn apply(&mut self, result: Result<SeedExperimentReport, JobError>) {
        match result {
            Ok(report) => self.report = Some(report),
            Err(JobError::Cancelled) => {}
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Draws the options, the run controls and the tables.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        ui.label(
            "Seed 001 §3.2–3.4 on the virtual rig, at the image level: every target rendered in \
             both cameras as the exact image of a 12 mm circle, located, triangulated; the laser \
             tracker (±0.03 mm) is the reference, as in the seed.",
        );
        ui.horizontal(|ui| {
            let running = self.job.is_some();
            ui.add_enabled_ui(!running, |ui| {
                ui.add(
                    egui::DragValue::new(&mut self.options.pairs)
                        .range(2..=1000)
                        .prefix("§3.3 pairs "),
                );
                ui.add(
                    egui::DragValue::new(&mut self.options.poses)
                        .range(2..=1000)
                        .prefix("§3.4 poses "),
                );
                ui.add(egui::DragValue::new(&mut self.options.seed).prefix("seed "));
                for m in Method::ALL {
                    let mut on = self.options.methods.contains(&m);
                    if ui.checkbox(&mut on, m.name()).changed() {
                        if on {
                            self.options.methods.push(m);
                        } else {
                            self.options.methods.retain(|&x| x != m);
                        }
                    }
                }
            });
            let can_run = !running && !self.options.methods.is_empty();
            if ui
                .add_enabled(can_run, egui::Button::new("Run experiments"))
                .clicked()
            {
                let c = ui.ctx().clone();
                self.start(move || c.request_repaint());
            }
            if running {
                ui.add(
                    egui::ProgressBar::new(self.progress.fraction)
                        .desired_width(220.0)
                        .text(self.progress.text.as_str()),
                );
                if ui.button("Cancel experiments").clicked() {
                    if let Some(job) = &self.job {
                        job.cancel();
                    }
                }
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let Some(report) = &self.report else {
            ui.label("Not run yet.");
            return;
        };
        egui::ScrollArea::vertical().show(ui, |ui| {
            let c = &report.calibration;
            ui.strong("§3.2 calibration (5x5x5 grid, point-line, iterative refinement)");
            for (k, cam) in c.cameras.iter().enumerate() {
                let poor: Vec<&str> = cam
                    .parameters
                    .iter()
                    .filter(|p| p.poorly_observed)
                    .map(|p| p.name)
                    .collect();
                ui.label(format!(
                    "camera {k}: RMS {:.4} px (single pass {:.4}), {} refinements, condition {:.1e}; \
                     poorly observed: {}",
                    cam.rms_px,
                    cam.single_pass_rms_px,
                    cam.refinement_iterations,
                    cam.condition_number,
                    if poor.is_empty() { "none".to_string() } else { poor.join(", ") }
                ));
            }
            ui.label(format!(
                "3D error over the volume (RMS, mean removed): single pass {:.4} mm, refined {:.4} mm",
                c.volume_rms_single_pass_mm, c.volume_rms_refined_mm
            ));
            ui.add_space(6.0);
            distance_table(ui, &report.distance);
            ui.add_space(6.0);
            six_d_table(ui, &report.six_d);
        });
    }
}

fn stats(s: Option<crate::workflows::seed_experiments::distance::ErrorStats>) -> String {
    s.map_or("—".into(), |s| {
        format!("{:.4} / {:.4}", s.mean_abs_mm, s.std_mm)
    })
}

fn distance_table(ui: &mut egui::Ui, report: &DistanceReport) {
    ui.strong(format!(
        "§3.3 distance accuracy, {} pairs 100 mm apart: mean |e| / std e (mm), against the \
         tracker (the seed's measure) and the truth (the vision system alone)",
        report.pairs
    ));
    let counts: Vec<usize> = report
        .rows
        .first()
        .map(|r| r.cells.iter().map(|c| c.targets).collect())
        .unwrap_or_default();
    egui::Grid::new("seed-distance")
        .striped(true)
        .show(ui, |ui| {
            ui.strong("method");
            for n in &counts {
                ui.strong(format!("{n} target(s): tracker"));
                ui.strong("truth");
            }
            ui.end_row();
            for row in &report.rows {
                ui.label(row.label());
                for cell in &row.cells {
                    ui.monospace(stats(cell.tracker));
                    ui.monospace(stats(cell.truth));
                }
                ui.end_row();
            }
        });
}

fn six(v: Option<[f64; 6]>) -> String {
    v.map_or("—".into(), |v| {
        format!(
            "{:.4} {:.4} {:.4} | {:.4} {:.4} {:.4}",
            v[0], v[1], v[2], v[3], v[4], v[5]
        )
    })
}

fn six_d_table(ui: &mut egui::Ui, report: &SixDReport) {
    ui.strong(format!(
        "§3.4 6D accuracy, RMS over {} poses: x y z (mm) | Rx Ry Rz (deg)",
        report.poses
    ));
    egui::Grid::new("seed-six-d").striped(true).show(ui, |ui| {
        ui.strong("targets");
        ui.strong("method");
        ui.strong("against the tracker");
        ui.strong("against the truth");
        ui.strong("missed");
        ui.end_row();
        for block in &report.blocks {
            for r in &block.methods {
                ui.label(block.targets.to_string());
                ui.label(r.method.name());
                ui.monospace(six(r.tracker));
                ui.monospace(six(r.truth));
                ui.label(r.missed.to_string());
                ui.end_row();
            }
        }
    });
}
