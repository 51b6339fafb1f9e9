//! Step 1: the robot, the measuring system, the tool and where the
//! measured poses come from — and the virtual cell these choices build.

use super::{HandEyePanel, Source};
use crate::sim::rig::{robot_models, HandEyePlan, RigError, VirtualHandEyeCell, VirtualRig};

pub use crate::sim::rig::{HandEyeInstrument as Instrument, HandEyeTool as Tool};

impl HandEyePanel {
    /// The virtual cell of the current choices (with its truth).
    pub fn cell(&self) -> Result<VirtualHandEyeCell, RigError> {
        VirtualRig::new(self.seed).handeye_cell(&self.robot_name(), self.tool, self.measuring)
    }

    /// The station plan of the current choices.
    pub fn capture_plan(&self) -> HandEyePlan {
        HandEyePlan {
            count: self.count,
            orientation_spread_deg: self.spread_deg,
            volume_half_extent_mm: self.measuring.volume_half_extent_mm(),
            seed: self.seed,
        }
    }

    pub(super) fn robot_name(&self) -> String {
        robot_models()
            .get(self.robot)
            .cloned()
            .unwrap_or_else(|| "robot".into())
    }

    pub(super) fn setup_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Robot, measuring system and tool");
        ui.label("The unknowns: X = flange_from_target (the tool's target on the flange) and Y = meas_from_base (the robot base in the measuring frame), meas_i = Y · robot_i · X.");
        ui.add_space(6.0);
        let models = robot_models();
        let current = models.get(self.robot).map_or("?", |s| s.as_str());
        egui::ComboBox::new("handeye-robot", "Robot")
            .selected_text(format!("virtual {current}"))
            .width(300.0)
            .show_ui(ui, |ui| {
                for (i, s) in models.iter().enumerate() {
                    ui.selectable_value(&mut self.robot, i, format!("virtual {s}"));
                }
            });
        let cell = self.cell();
        if let Ok(cell) = &cell {
            ui.label(format!("    {}", cell.robot_description()));
        }
        ui.add_space(4.0);
        egui::ComboBox::new("handeye-meas", "Measuring system")
            .selected_text(self.measuring.name())
            .width(300.0)
            .show_ui(ui, |ui| {
                for m in [Instrument::VirtualStereo, Instrument::VirtualTracker] {
                    ui.selectable_value(&mut self.measuring, m, m.name());
                }
            });
        match &cell {
            Ok(cell) => {
                ui.label(format!("    {}", cell.sensor_description()));
            }
            Err(e) => {
                ui.colored_label(ui.visuals().error_fg_color, e.to_string());
            }
        }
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
}
