//! The "Project" tab: what the project holds (the record browser) and the
//! certificate metadata
//! (customer, operator, instruments, reference instruments with their
//! calibration dates), editable in place.

use super::command::Command;
use super::records_panel::RecordsPanel;
use crate::project::{Project, ReferenceInstrument, RigConnection};

/// Draws the project overview.
pub fn ui(
    ui: &mut egui::Ui,
    project: &mut Project,
    records: &mut RecordsPanel,
    commands: &mut Vec<Command>,
) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading(&project.name);
        ui.horizontal(|ui| {
            let label = ui.label("Project name");
            ui.text_edit_singleline(&mut project.name)
                .labelled_by(label.id);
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
        records.ui(ui, project, commands);
        ui.separator();
        ui.strong("Test certificate");
        let c = &mut project.certificate;
        egui::Grid::new("certificate-grid")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                for (label, value) in [
                    ("Customer", &mut c.customer),
                    ("Operator", &mut c.operator),
                    ("Robot under test", &mut c.robot_under_test),
                ] {
                    let label = ui.label(label);
                    ui.text_edit_singleline(value).labelled_by(label.id);
                    ui.end_row();
                }
                ui.label("Instrument serials");
                ui.label(c.instrument_serials.join(", "));
                ui.end_row();
                let label = ui.label("Notes");
                ui.text_edit_multiline(&mut c.notes).labelled_by(label.id);
                ui.end_row();
            });
        ui.add_space(6.0);
        ui.strong("Reference instruments");
        let mut remove = None;
        for (i, r) in c.reference_instruments.iter_mut().enumerate() {
            ui.horizontal(|ui| {
                let fields = [
                    ("kind", &mut r.kind, 170.0),
                    ("serial", &mut r.serial, 110.0),
                    ("calibrated on", &mut r.calibrated_on, 90.0),
                    ("certificate", &mut r.certificate, 130.0),
                    ("uncertainty", &mut r.uncertainty, 80.0),
                ];
                for (name, value, width) in fields {
                    ui.add_sized(
                        [width, 20.0],
                        egui::TextEdit::singleline(value).hint_text(name),
                    )
                    .on_hover_text(name);
                }
                if ui.small_button("Remove").clicked() {
                    remove = Some(i);
                }
            });
        }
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
