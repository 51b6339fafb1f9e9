//! The state both single-image panels (Laser cross, Targets) keep: the
//! measured image with its overlays, the last outcome or failure, and the
//! background job that produces the next one.

use std::sync::Arc;

use super::camera_view::CameraView;
use super::overlay::OverlayLayer;
use crate::pipeline::image::GrayImage;
use crate::workflows::job::{Job, JobContext, JobError, JobStatus};

/// One image measured in the background, shown in a camera view.
pub struct ImageMeasurement<T> {
    /// The image with overlays.
    pub view: CameraView,
    /// The last outcome.
    pub outcome: Option<T>,
    /// Why the last job failed.
    pub error: Option<String>,
    job: Option<Job<T>>,
}

impl<T> Default for ImageMeasurement<T> {
    fn default() -> Self {
        Self {
            view: CameraView::default(),
            outcome: None,
            error: None,
            job: None,
        }
    }
}

/// What an outcome shows in the view: the image and its overlays.
pub trait Presented {
    /// The image measured.
    fn image(&self) -> Arc<GrayImage>;
    /// The overlays drawn over it.
    fn overlays(&self) -> OverlayLayer;
}

impl<T: Presented + Send + 'static> ImageMeasurement<T> {
    /// Starts `work` in the background; a running job is cancelled and its
    /// result dropped.
    pub fn spawn<F>(&mut self, name: &str, repaint: impl Fn() + Send + Sync + 'static, work: F)
    where
        F: FnOnce(&JobContext) -> Result<T, JobError> + Send + 'static,
    {
        if let Some(job) = &self.job {
            job.cancel();
        }
        self.job = Some(Job::spawn(name, repaint, work));
    }

    /// Whether a job is running.
    pub fn is_running(&self) -> bool {
        self.job.is_some()
    }

    /// Nothing measured, running or failed yet: the panel's first frame.
    pub fn is_untouched(&self) -> bool {
        self.outcome.is_none() && self.job.is_none() && self.error.is_none()
    }

    /// The running job, for the status bar.
    pub fn job_status(&self) -> Option<JobStatus> {
        self.job.as_ref().and_then(|j| j.status())
    }

    /// Applies a finished job, if there is one (each frame).
    pub fn poll(&mut self) {
        if let Some(result) = crate::workflows::job::take_finished(&mut self.job) {
            self.apply(result);
        }
    }

    /// Waits for the running job and applies it (tests only).
    pub fn finish_blocking(&mut self) {
        if let Some(job) = self.job.take() {
            self.apply(job.wait());
        }
    }

    fn apply(&mut self, result: Result<T, JobError>) {
        match result {
            Ok(outcome) => {
                self.error = None;
                self.view.set_image(outcome.image());
                self.view.overlays = outcome.overlays();
                self.outcome = Some(outcome);
            }
            Err(e) => {
                self.outcome = None;
                self.view.overlays = OverlayLayer::default();
                self.error = Some(e.to_string());
            }
        }
    }
}
