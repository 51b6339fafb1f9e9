//! A measurement record streamed into a project file as it is measured.
//!
//! [`RunStore`] opens the project, appends a new run record and saves;
//! every sample is then appended and the file saved again before the next
//! move (atomically: temporary file, flush, rename; the previous file kept
//! as `.bak`), so that a crash or a killed process loses at most the move
//! in flight and the file on disk is always a whole project. This is what
//! `poselab iso9283-run --save` uses; the workbench does the same through
//! its own save command, as the project it holds is the one on screen.

use std::path::{Path, PathBuf};

use crate::project::{Iso9283Results, MeasurementRun, PoseSample, Project, ProjectError};

/// A run record of a project file, appended and saved sample by sample.
pub struct RunStore {
    path: PathBuf,
    project: Project,
    run_id: String,
    run_index: usize,
}

impl RunStore {
    /// Adds `run` (its id replaced by a new one) to the project at `path`
    /// and saves it; the run's id is [`Self::run_id`].
    pub fn create(
        path: &Path,
        mut project: Project,
        mut run: MeasurementRun,
    ) -> Result<Self, ProjectError> {
        run.id = project.new_record_id("run");
        let run_id = run.id.clone();
        project.runs.push(run);
        project.save(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            run_index: project.runs.len() - 1,
            project,
            run_id,
        })
    }

    /// The id of the run being written.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The project as last saved.
    pub fn project(&self) -> &Project {
        &self.project
    }

    /// Appends one sample and saves.
    pub fn append(&mut self, sample: &PoseSample) -> Result<(), ProjectError> {
        self.run_mut().samples.push(*sample);
        self.project.save(&self.path)
    }

    /// Stores the results of the completed run and saves.
    pub fn finish(&mut self, results: Iso9283Results) -> Result<(), ProjectError> {
        self.run_mut().results = Some(results);
        self.project.save(&self.path)
    }

    fn run_mut(&mut self) -> &mut MeasurementRun {
        // `create` pushed the run at `run_index` and nothing removes it.
        &mut self.project.runs[self.run_index]
    }
}
