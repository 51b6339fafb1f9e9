//! Editing a project's records as the record browser does: rename,
//! annotate, delete into a trash and restore from it.
//!
//! A record's id never changes (certificates and exports name it); its
//! display name may, but a calibration's name stays unique within the
//! project, as [`super::Project`] promises. A deleted record comes back at
//! the position it had, so that restoring undoes the deletion exactly.

use thiserror::Error;

use super::{CalibrationRecord, MeasurementRun, Project};

/// Why an edit was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RecordEditError {
    /// No record has this id.
    #[error("no record {0} in the project")]
    NoSuchRecord(String),
    /// The new name is empty (or only spaces).
    #[error("a record needs a name")]
    EmptyName,
    /// Another calibration has this name.
    #[error("another calibration is already named \"{0}\"")]
    DuplicateName(String),
}

/// A record taken out of the project, with where it was.
#[derive(Debug, Clone, PartialEq)]
pub enum RemovedRecord {
    /// A measurement run and its index in `runs`.
    Run(usize, MeasurementRun),
    /// A calibration and its index in `calibrations`.
    Calibration(usize, CalibrationRecord),
}

impl RemovedRecord {
    /// The record's id.
    pub fn id(&self) -> &str {
        match self {
            RemovedRecord::Run(_, r) => &r.id,
            RemovedRecord::Calibration(_, c) => &c.id,
        }
    }

    /// The record's display name.
    pub fn name(&self) -> &str {
        match self {
            RemovedRecord::Run(_, r) => &r.name,
            RemovedRecord::Calibration(_, c) => &c.name,
        }
    }
}

impl Project {
    /// Renames record `id` (trimmed); a calibration's name must stay unique.
    pub fn rename_record(&mut self, id: &str, name: &str) -> Result<(), RecordEditError> {
        let name = name.trim();
        if name.is_empty() {
            return Err(RecordEditError::EmptyName);
        }
        if let Some(run) = self.runs.iter_mut().find(|r| r.id == id) {
            run.name = name.to_string();
            return Ok(());
        }
        if self
            .calibrations
            .iter()
            .any(|c| c.id != id && c.name == name)
        {
            return Err(RecordEditError::DuplicateName(name.to_string()));
        }
        let calibration = self
            .calibrations
            .iter_mut()
            .find(|c| c.id == id)
            .ok_or_else(|| RecordEditError::NoSuchRecord(id.to_string()))?;
        calibration.name = name.to_string();
        Ok(())
    }

    /// Sets record `id`'s annotation: a run's description, a
    /// calibration's notes.
    pub fn annotate_record(&mut self, id: &str, text: &str) -> Result<(), RecordEditError> {
        if let Some(run) = self.runs.iter_mut().find(|r| r.id == id) {
            run.description = text.to_string();
        } else if let Some(c) = self.calibrations.iter_mut().find(|c| c.id == id) {
            c.notes = text.to_string();
        } else {
            return Err(RecordEditError::NoSuchRecord(id.to_string()));
        }
        Ok(())
    }

    /// Takes record `id` out of the project.
    pub fn remove_record(&mut self, id: &str) -> Result<RemovedRecord, RecordEditError> {
        if let Some(i) = self.runs.iter().position(|r| r.id == id) {
            return Ok(RemovedRecord::Run(i, self.runs.remove(i)));
        }
        if let Some(i) = self.calibrations.iter().position(|c| c.id == id) {
            return Ok(RemovedRecord::Calibration(i, self.calibrations.remove(i)));
        }
        Err(RecordEditError::NoSuchRecord(id.to_string()))
    }

    /// Puts a removed record back where it was (at the end if the list has
    /// shrunk since).
    pub fn restore_record(&mut self, removed: RemovedRecord) {
        match removed {
            RemovedRecord::Run(i, r) => {
                let i = i.min(self.runs.len());
                self.runs.insert(i, r);
            }
            RemovedRecord::Calibration(i, c) => {
                let i = i.min(self.calibrations.len());
                self.calibrations.insert(i, c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::RecordKind;

    fn project() -> Project {
        let mut p = Project::default();
        for (id, name) in [("run-1", "first"), ("run-2", "second")] {
            p.runs
                .push(MeasurementRun::new(id, name, "2026-12-21T10:00:00Z"));
        }
        for (id, name) in [("cal-1", "hand-eye"), ("cal-2", "hand-eye 2")] {
            p.calibrations.push(CalibrationRecord {
                id: id.into(),
                name: name.into(),
                kind: RecordKind::HandEyeCalibration,
                date: "2026-12-21".into(),
                settings: Vec::new(),
                result: None,
                summary: Vec::new(),
                notes: String::new(),
            });
        }
        p
    }

    #[test]
    fn rename_keeps_ids_and_unique_calibration_names() {
        let mut p = project();
        p.rename_record("run-2", "  warm robot  ").unwrap();
        assert_eq!(p.runs[1].name, "warm robot");
        assert_eq!(p.runs[1].id, "run-2");
        assert_eq!(
            p.rename_record("cal-2", "hand-eye"),
            Err(RecordEditError::DuplicateName("hand-eye".into()))
        );
        p.rename_record("cal-1", "hand-eye").unwrap();
        assert_eq!(
            p.rename_record("run-1", " "),
            Err(RecordEditError::EmptyName)
        );
        assert_eq!(
            p.rename_record("run-9", "x"),
            Err(RecordEditError::NoSuchRecord("run-9".into()))
        );
    }

    #[test]
    fn annotate_sets_description_or_notes() {
        let mut p = project();
        p.annotate_record("run-1", "after warm-up").unwrap();
        p.annotate_record("cal-2", "re-done: loose fixture")
            .unwrap();
        assert_eq!(p.runs[0].description, "after warm-up");
        assert_eq!(p.calibrations[1].notes, "re-done: loose fixture");
        assert!(p.annotate_record("cal-9", "x").is_err());
    }

    #[test]
    fn remove_then_restore_is_the_identity() {
        let original = project();
        let mut p = original.clone();
        let run = p.remove_record("run-1").unwrap();
        let cal = p.remove_record("cal-2").unwrap();
        assert_eq!((run.id(), cal.name()), ("run-1", "hand-eye 2"));
        assert!(p.record("run-1").is_none() && p.record("cal-2").is_none());
        assert_eq!(p.runs.len() + p.calibrations.len(), 2);
        p.restore_record(cal);
        p.restore_record(run);
        assert_eq!(p, original);
        assert!(p.remove_record("nope").is_err());
    }

    #[test]
    fn restore_into_a_shorter_list_appends() {
        let mut p = project();
        let second = p.remove_record("run-2").unwrap();
        p.remove_record("run-1").unwrap();
        p.restore_record(second);
        assert_eq!(p.runs.len(), 1);
        assert_eq!(p.runs[0].id, "run-2");
    }
}
