//! The "Project" tab: what the project holds and the certificate metadata
//! (customer, operator, instruments, reference instruments with their
//! calibration dates), editable in place.

use super::command::Command;
use crate::project::{Project, ReferenceInstrument, RigConnection};

/// Draws the project overview.
pub fn ui(ui: &mut egui::Ui, project: &mut Project, commands: &mut Vec<Command>) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading(&project.name);
        ui.horizontal(|ui| {
            ui.label("Project name");
            ui.text_edit_singleline(&mut project.name);
        });
        ui.label(match project.rig.connection {
            RigConnection::Virtual { seed } => format!("Rig: virtual rig (seed {seed})"),
        });
        ui.label(format!(
            "{} calibration(s), {} measurement run(s), {} pose sample(s)",
            project.calibrations.len(),
            project.runs.len(),
            project.runs.iter().map(|r| r.samples.len()).sum::<usize>()
        ));
        ui.separator();
        ui.strong("Test certificate");
        let c = &mut project.certificate;
        egui::Grid::new("certificate-grid").num_columns(2).striped(true).show(ui, |ui| {
            for (label, value) in [
                ("Customer", &mut c.customer),
                ("Operator", &mut c.operator),
                ("Robot under test", &mut c.robot_under_test),
            ] {
                ui.label(label);
                ui.text_edit_singleline(value);
                ui.end_row();
            }
            ui.label("Instrument serials");
            ui.label(c.instrument_serials.join(", "));
            ui.end_row();
            ui.label("Notes");
            ui.text_edit_multiline(&mut c.notes);
            ui.end_row();
        });
        ui.add_space(6.0);
        ui.strong("Reference instruments");
        let mut remove = None;
        egui::Grid::new("reference-grid").num_columns(6).striped(true).show(ui, |ui| {
            for h in ["Kind", "Serial", "Calibrated on", "Certificate", "Uncertainty", ""] {
                ui.strong(h);
            }
            ui.end_row();
            for (i, r) in c.reference_instruments.iter_mut().enumerate() {
                ui.add(egui::TextEdit::singleline(&mut r.kind).desired_width(160.0));
                ui.add(egui::TextEdit::singleline(&mut r.serial).desired_width(110.0));
                ui.add(egui::TextEdit::singleline(&mut r.calibrated_on).desired_width(90.0));
                ui.add(egui::TextEdit::singleline(&mut r.certificate).desired_width(130.0));
                ui.add(egui::TextEdit::singleline(&mut r.uncertainty).desired_width(80.0));
                if ui.small_button("Remove").clicked() {
                    remove = Some(i);
                }
                ui.end_row();
            }
        });
        if let Some(i) = remove {
            c.reference_instruments.remove(i);
        }
        if ui.button("Add reference instrument").clicked() {
            c.reference_instruments.push(ReferenceInstrument::default());
        }
        ui.separator();
        ui.horizontal(|ui| {
            if ui.button("Save project").clicked() {
                commands.push(Command::Save);
            }
            if ui.button("Export runs as CSV…").clicked() {
                commands.push(Command::ExportRunsDialog);
            }
        });
    });
}
