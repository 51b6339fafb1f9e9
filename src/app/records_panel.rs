//! The record browser in the Project tab: every run and calibration with
//! its date and settings; open, rename, annotate and delete (into a trash
//! that is emptied when the project is saved, so a deletion can be undone
//! until then).

use super::command::Command;
use crate::project::{Project, RecordRef, RemovedRecord};

/// The browser's state.
#[derive(Debug, Default)]
pub struct RecordsPanel {
    /// The record shown in detail (its id).
    pub selected: Option<String>,
    /// The name being edited for the selected record.
    name_edit: Option<(String, String)>,
    /// A deletion waiting for confirmation (record id).
    confirm_delete: Option<String>,
    /// Records deleted since the project was last saved.
    pub trash: Vec<RemovedRecord>,
    /// Why the last edit was refused.
    pub problem: Option<String>,
}

impl RecordsPanel {
    /// Deletes record `id` into the trash.
    pub fn delete(&mut self, project: &mut Project, id: &str) {
        match project.remove_record(id) {
            Ok(removed) => {
                self.trash.push(removed);
                if self.selected.as_deref() == Some(id) {
                    self.selected = None;
                }
            }
            Err(e) => self.problem = Some(e.to_string()),
        }
    }

    /// Puts the last deleted record back.
    pub fn restore_last(&mut self, project: &mut Project) {
        if let Some(removed) = self.trash.pop() {
            self.selected = Some(removed.id().to_string());
            project.restore_record(removed);
        }
    }

    /// Draws the list and the selected record.
    pub fn ui(&mut self, ui: &mut egui::Ui, project: &mut Project, commands: &mut Vec<Command>) {
        ui.strong("Records");
        let ids: Vec<(String, String)> = project
            .runs
            .iter()
            .map(|r| {
                (
                    r.id.clone(),
                    format!("{}  {} — {}", r.id, r.name, r.started),
                )
            })
            .chain(
                project
                    .calibrations
                    .iter()
                    .map(|c| (c.id.clone(), format!("{}  {} — {}", c.id, c.name, c.date))),
            )
            .collect();
        if ids.is_empty() {
            ui.weak("No runs or calibrations yet.");
        }
        for (id, line) in &ids {
            let selected = self.selected.as_deref() == Some(id.as_str());
            if ui.selectable_label(selected, line).clicked() {
                self.selected = Some(id.clone());
                self.name_edit = None;
                self.problem = None;
            }
        }
        if !self.trash.is_empty() {
            ui.horizontal(|ui| {
                ui.weak(format!(
                    "{} deleted record(s) until the project is saved",
                    self.trash.len()
                ));
                if let Some(last) = self.trash.last() {
                    if ui
                        .button(format!("Restore {}", last.id()))
                        .on_hover_text("Put the last deleted record back where it was")
                        .clicked()
                    {
                        self.restore_last(project);
                    }
                }
            });
        }
        if let Some(id) = self.selected.clone() {
            ui.separator();
            self.detail_ui(ui, project, &id, commands);
        }
        if let Some(p) = &self.problem {
            ui.colored_label(ui.visuals().error_fg_color, p);
        }
    }

    fn detail_ui(
        &mut self,
        ui: &mut egui::Ui,
        project: &mut Project,
        id: &str,
        commands: &mut Vec<Command>,
    ) {
        let Some(record) = project.record(id) else {
            self.selected = None;
            return;
        };
        let (name, kind, date, annotation, lines) = match record {
            RecordRef::Run(r) => {
                let mut lines = vec![
                    ("samples".to_string(), r.samples.len().to_string()),
                    ("commanded poses".to_string(), r.commanded.len().to_string()),
                ];
                if let Some(c) = &r.conditions {
                    lines.push(("robot".into(), c.robot.clone()));
                    lines.push(("measuring system".into(), c.measuring_system.clone()));
                    lines.push(("cycles".into(), c.cycles.to_string()));
                    lines.push(("cube edge".into(), format!("{:.1} mm", c.cube_edge_mm)));
                    if let Some(seed) = c.virtual_rig_seed {
                        lines.push(("virtual rig seed".into(), seed.to_string()));
                    }
                }
                if let Some(res) = &r.results {
                    lines.push(("RP max".into(), format!("{:.1} µm", res.rp_max_mm * 1e3)));
                }
                (
                    r.name.clone(),
                    r.kind,
                    r.started.clone(),
                    r.description.clone(),
                    lines,
                )
            }
            RecordRef::Calibration(c) => {
                let lines = c.settings.iter().chain(&c.summary).cloned().collect();
                (
                    c.name.clone(),
                    c.kind,
                    c.date.clone(),
                    c.notes.clone(),
                    lines,
                )
            }
        };
        ui.label(format!("{id} · {} · {date}", kind.label()));
        let (edit_id, mut edit) = self
            .name_edit
            .take()
            .filter(|(i, _)| i == id)
            .unwrap_or_else(|| (id.to_string(), name.clone()));
        ui.horizontal(|ui| {
            let label = ui.label("Name");
            let response = ui.text_edit_singleline(&mut edit).labelled_by(label.id);
            if response.lost_focus() && edit != name {
                match project.rename_record(id, &edit) {
                    Ok(()) => self.problem = None,
                    Err(e) => self.problem = Some(e.to_string()),
                }
            }
        });
        self.name_edit = Some((edit_id, edit));
        let mut note = annotation;
        let label = ui.label("Notes");
        if ui
            .add(egui::TextEdit::multiline(&mut note).desired_rows(2))
            .labelled_by(label.id)
            .changed()
        {
            // The id was just found, so annotating cannot fail.
            let _ = project.annotate_record(id, &note);
        }
        egui::Grid::new("record-detail")
            .striped(true)
            .show(ui, |ui| {
                for (k, v) in &lines {
                    ui.label(k);
                    ui.monospace(v);
                    ui.end_row();
                }
            });
        ui.horizontal(|ui| {
            if ui
                .button("Open in its tab")
                .on_hover_text("Show the record's results where they were measured")
                .clicked()
            {
                commands.push(Command::OpenRecord(id.to_string()));
            }
            if self.confirm_delete.as_deref() == Some(id) {
                ui.colored_label(ui.visuals().warn_fg_color, format!("Delete {id}?"));
                if ui.button("Delete").clicked() {
                    self.confirm_delete = None;
                    self.delete(project, id);
                }
                if ui.button("Keep").clicked() {
                    self.confirm_delete = None;
                }
            } else if ui
                .button("Delete…")
                .on_hover_text("Into the trash; undone with Restore until the project is saved")
                .clicked()
            {
                self.confirm_delete = Some(id.to_string());
            }
        });
    }
}
