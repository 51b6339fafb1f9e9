//! The Repeatability tab's left panel: the test settings, the plan, run and
//! cancel, and the exports.

use super::{meter_description, meter_label, RepeatabilityPanel};
use std::path::Path;

use crate::app::command::Command;
use crate::project::Project;
use crate::sim::rig::{robot_models, PoseMeterKind};

impl RepeatabilityPanel {
    pub(super) fn controls_ui(
        &mut self,
        ui: &mut egui::Ui,
        project: &mut Project,
        commands: &mut Vec<Command>,
    ) {
        ui.heading("ISO 9283 test");
        let running = self.job.is_some();
        ui.add_enabled_ui(!running, |ui| {
            let before = (self.robot.clone(), self.edge_mm, self.cycles);
            egui::ComboBox::new("repeatability-robot", "Robot")
                .selected_text(self.robot.as_str())
                .show_ui(ui, |ui| {
                    for model in robot_models() {
                        ui.selectable_value(&mut self.robot, model.clone(), model);
                    }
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
                .selected_text(meter_label(self.meter))
                .show_ui(ui, |ui| {
                    for m in [PoseMeterKind::LaserCross, PoseMeterKind::PoseMeter] {
                        ui.selectable_value(&mut self.meter, m, meter_label(m));
                    }
                });
            if before != (self.robot.clone(), self.edge_mm, self.cycles) {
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
        if finished && self.run(project).is_some() {
            ui.horizontal(|ui| {
                if ui.button("Export raw CSV…").clicked() {
                    commands.push(Command::ExportRepeatabilityDialog { results: false });
                }
                if ui.button("Export results CSV…").clicked() {
                    commands.push(Command::ExportRepeatabilityDialog { results: true });
                }
            });
        }
        ui.weak(meter_description(self.meter));
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
    }

    /// Writes the run's raw samples (`point,cycle,x,y,z,a,b,c`) or its
    /// results (the `poselab repeatability --format csv` table) to `path`.
    pub fn export(&self, project: &Project, path: &Path, results: bool) -> Result<(), String> {
        let Some(run) = self.run(project) else {
            return Err("no run to export".into());
        };
        let text = match (&self.outcome, results) {
            (Some(outcome), true) => {
                crate::formats::repeatability_report::report_csv(&outcome.results.repeatability)
            }
            (None, true) => return Err("the run has no results yet".into()),
            _ => crate::formats::measurement_csv::samples_to_csv(&run.samples),
        };
        std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
    }
}
