//! The project tree on the left: rig, calibrations, measurement runs;
//! clicking a record opens it.

use super::command::Command;
use super::tab::Tab;
use crate::project::{Project, RigConnection};

/// Draws the tree; clicking an entry opens the tab that shows it.
pub fn ui(ui: &mut egui::Ui, project: &Project, commands: &mut Vec<Command>) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.strong(&project.name);
        egui::CollapsingHeader::new("Rig")
            .default_open(true)
            .show(ui, |ui| {
                match project.rig.connection {
                    RigConnection::Virtual { seed } => {
                        ui.label(format!("virtual rig, seed {seed}"))
                    }
                };
                for robot in &project.rig.robots {
                    ui.label(format!("robot: {robot}"));
                }
                for system in &project.rig.measuring_systems {
                    if ui
                        .selectable_label(false, format!("measuring: {system}"))
                        .clicked()
                    {
                        commands.push(Command::ShowTab(Tab::Camera));
                    }
                }
            });
        egui::CollapsingHeader::new(format!("Calibrations ({})", project.calibrations.len()))
            .default_open(true)
            .show(ui, |ui| {
                if project.calibrations.is_empty() {
                    ui.weak("none yet");
                }
                for c in &project.calibrations {
                    let line = format!("{}  {} — {} ({})", c.id, c.name, c.kind.label(), c.date);
                    if ui
                        .selectable_label(false, line)
                        .on_hover_text("Open the record")
                        .clicked()
                    {
                        commands.push(Command::OpenRecord(c.id.clone()));
                    }
                }
            });
        egui::CollapsingHeader::new(format!("Measurement runs ({})", project.runs.len()))
            .default_open(true)
            .show(ui, |ui| {
                if project.runs.is_empty() {
                    ui.weak("none yet");
                }
                for r in &project.runs {
                    // A record named by its id is shown once.
                    let title = if r.name == r.id {
                        r.id.clone()
                    } else {
                        format!("{}  {}", r.id, r.name)
                    };
                    let line = format!("{title} — {} samples", r.samples.len());
                    if ui
                        .selectable_label(false, line)
                        .on_hover_text(format!("{}\nClick to open its results", r.description))
                        .clicked()
                    {
                        commands.push(Command::OpenRecord(r.id.clone()));
                    }
                }
            });
        ui.separator();
        if ui.selectable_label(false, "Certificate metadata").clicked() {
            commands.push(Command::ShowTab(Tab::Project));
        }
    });
}
