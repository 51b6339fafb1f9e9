//! The state of every panel of the workbench, one field per panel, and
//! the jobs they run (for the status bar).

use super::camera_view::CameraView;

/// The state of every panel (one field per panel).
#[derive(Default)]
pub struct Panels {
    /// The camera view.
    pub camera: CameraView,
    /// ISO 9283 repeatability test.
    pub repeatability: super::repeatability_panel::RepeatabilityPanel,
    /// Laser-cross centre and tilt in one image.
    pub stripe: super::stripe_panel::StripePanel,
    /// Circular target localisation.
    pub targets: super::targets_panel::TargetsPanel,
    /// The hand-eye calibration wizard.
    pub handeye: super::handeye_panel::HandEyePanel,
    /// The Stereo panel.
    pub stereo: super::stereo_panel::StereoPanel,
    /// The "Laser cross rig" tab.
    pub lasercross: super::lasercross_panel::LaserCrossPanel,
    /// The record browser (Project tab).
    pub records: super::records_panel::RecordsPanel,
}

impl Panels {
    /// Every job a panel is running, for the status bar.
    pub fn job_statuses(&self) -> Vec<crate::workflows::job::JobStatus> {
        let mut jobs: Vec<_> = [
            self.repeatability.job_status(),
            self.stripe.job_status(),
            self.targets.job_status(),
            self.handeye.job_status(),
        ]
        .into_iter()
        .flatten()
        .collect();
        jobs.extend(self.stereo.job_statuses());
        jobs.extend(self.lasercross.job_statuses());
        jobs
    }
}
