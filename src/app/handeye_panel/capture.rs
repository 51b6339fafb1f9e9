//! Step 3: the capture. A job runs the hand-eye session
//! (`workflows::handeye_capture`: the robot moves through the device
//! traits, the stereo system or tracker measures) on the virtual cell's
//! devices or on a CSV's stations, streams every station — or why it was
//! skipped — and re-solves `refined` as the stations come in.

use std::sync::mpsc;

use super::{warn_color, warnings_ui, HandEyePanel, JobOutput, Source};
use crate::pipeline::handeye::HandEyeSolution;
use crate::workflows::handeye_capture::{
    run_capture, run_virtual_capture, CaptureRow, CaptureSettings, CaptureUpdate, Captured,
    Outcome, StationSource,
};
use crate::workflows::job::{Job, JobError, Progress};

impl HandEyePanel {
    /// Starts the capture job (virtual rig or CSV import).
    pub fn start_capture(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        self.captured.clear();
        self.skipped.clear();
        self.solution = None;
        self.solve_error = None;
        self.comparison = None;
        self.error = None;
        let cell = self.cell();
        self.truth = match (&self.source, &cell) {
            (Source::Virtual, Ok(c)) => Some((c.flange_from_target(), c.meas_from_base())),
            _ => None,
        };
        let plan = self.capture_plan();
        let source = self.source.clone();
        let settings = CaptureSettings {
            resolve_every: self.resolve_every.max(1),
            pause_ms: self.move_time_ms,
        };
        let (tx, rx) = mpsc::channel();
        let job = Job::spawn("Hand-eye capture", notify, move |ctx| {
            let send = |u: CaptureUpdate| {
                // The owner may be gone (panel dropped); then nobody needs updates.
                let _ = tx.send(u);
            };
            let captured = match source {
                Source::Virtual => {
                    let cell = cell.map_err(|e| JobError::Failed(e.to_string()))?;
                    run_virtual_capture(ctx, &cell, &plan, settings, send)?
                }
                Source::Csv(path) => {
                    let text = crate::formats::text::read_text(std::path::Path::new(&path))
                        .map_err(|e| JobError::Failed(e.to_string()))?;
                    let stations = crate::formats::station_csv::read_stations(&text, &path)
                        .map_err(|e| JobError::Failed(e.to_string()))?;
                    run_capture(ctx, StationSource::Table(stations), settings, send)?
                }
            };
            Ok(JobOutput::Captured(Box::new(captured)))
        });
        self.progress = Progress::default();
        self.job = Some((job, rx));
    }

    pub(super) fn apply_update(&mut self, u: CaptureUpdate) {
        match u.outcome {
            Outcome::Captured(row) => self.captured.push(row),
            Outcome::Skipped(s) => self.skipped.push(s),
        }
        let done = self.captured.len() + self.skipped.len();
        self.progress.fraction = done as f32 / u.total.max(1) as f32;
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

    pub(super) fn capture_finished(&mut self, captured: Captured) {
        let Captured {
            rows,
            skipped,
            solution: solved,
        } = captured;
        // The streamed rows may lag behind; the final lists are whole.
        if rows.len() != self.captured.len() || skipped.len() != self.skipped.len() {
            self.captured = rows;
            self.skipped = skipped;
        }
        if let Some(s) = solved {
            self.apply_solution(s);
        }
    }

    pub(super) fn capture_ui(
        &mut self,
        ui: &mut egui::Ui,
        notify: impl Fn() + Send + Sync + 'static,
    ) {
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
                    "virtual {} → {}; refined re-solved every {} stations",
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
        if !self.skipped.is_empty() {
            let color = warn_color(ui);
            ui.colored_label(
                color,
                format!("{} station(s) skipped, not used:", self.skipped.len()),
            );
            for s in &self.skipped {
                ui.colored_label(color, format!("• station {}: {}", s.row, s.reason));
            }
        }
        ui.add_space(4.0);
        self.capture_table_ui(ui);
    }

    /// The capture log: every planned station in row order, measured (with
    /// its residual) or skipped (with the reason).
    fn capture_table_ui(&self, ui: &mut egui::Ui) {
        let mut captured = self.captured.iter().peekable();
        let mut skipped = self.skipped.iter().peekable();
        egui::Grid::new("handeye-capture")
            .num_columns(7)
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "row",
                    "robot x, y, z (mm)",
                    "measured x, y, z (mm)",
                    "targets",
                    "residual (µm)",
                    "residual (″)",
                    "",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                loop {
                    let next_captured = captured.peek().map(|r| r.station.row);
                    let next_skipped = skipped.peek().map(|s| s.row);
                    let skip_first = match (next_captured, next_skipped) {
                        (None, None) => break,
                        (Some(c), Some(s)) => s < c,
                        (Some(_), None) => false,
                        (None, Some(_)) => true,
                    };
                    if skip_first {
                        if let Some(s) = skipped.next() {
                            // The reason is listed above the table, where
                            // its length does not push the columns apart.
                            ui.label(s.row.to_string());
                            for _ in 0..5 {
                                ui.monospace("—");
                            }
                            ui.colored_label(warn_color(ui), "skipped");
                        }
                    } else if let Some(r) = captured.next() {
                        captured_row_ui(ui, r);
                    }
                    ui.end_row();
                }
            });
    }
}

fn captured_row_ui(ui: &mut egui::Ui, r: &CaptureRow) {
    let t = r.station.base_from_flange.translation.vector;
    let m = r.station.meas_from_target.translation.vector;
    ui.label(r.station.row.to_string());
    ui.monospace(format!("{:9.3} {:9.3} {:9.3}", t.x, t.y, t.z));
    ui.monospace(format!("{:9.3} {:9.3} {:9.3}", m.x, m.y, m.z));
    ui.monospace(format!(
        "{:>4}",
        r.visible_targets.map_or("—".into(), |n| n.to_string())
    ));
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
}
