//! The drilling cell of the rig factory (seed 001 §4.2–4.5): the virtual
//! cell of `sim::drilling_cell` built on the rig's hand-eye cell for the
//! same seed, so that the hand-eye capture that calibrates X runs on the
//! same robot, spindle and stereo system.

use super::*;
use crate::devices::CameraSource;
use crate::pipeline::geometry::camera::PosedCamera;
use crate::sim::drilling_cell::{CellTruth, DrillingCell, DrillingCellSpec};
use crate::sim::stereo_rig::CircularTarget;

/// The virtual drilling cell of a rig.
pub struct VirtualDrillingCell {
    cell: DrillingCell,
    handeye: VirtualHandEyeCell,
}

/// The switched-on cell's devices and the task.
pub struct DrillingDevices {
    /// The robot controller (relative moves block until reported done).
    pub robot: Box<dyn Robot>,
    /// Camera 0 and camera 1 of the stereo system (frames of the spindle
    /// and fixture targets, timestamped on the cell's clock).
    pub cameras: Vec<Box<dyn CameraSource>>,
    /// The task: where the spindle should be in the fixture.
    pub fixture_from_spindle_desired: Isometry3<f64>,
    /// What only the simulator knows (true X, Y, the true error now).
    pub truth: CellTruth,
}

impl VirtualRig {
    /// The drilling cell of `spec` with the rig's seed (the spec's own
    /// seed is the default the caller resolved into this rig).
    pub fn drilling_cell(&self, spec: &DrillingCellSpec) -> Result<VirtualDrillingCell, RigError> {
        let handeye = self.handeye_cell(
            &spec.robot,
            HandEyeTool::SpindleTarget,
            HandEyeInstrument::VirtualStereo,
        )?;
        let cell = DrillingCell::new(spec.clone(), handeye.cell().clone(), self.seed)
            .map_err(RigError::Meter)?;
        Ok(VirtualDrillingCell { cell, handeye })
    }
}

impl VirtualDrillingCell {
    /// The cell file it was built from.
    pub fn spec(&self) -> &DrillingCellSpec {
        &self.cell.spec
    }

    /// The hand-eye cell of the same robot, spindle and stereo system.
    pub fn handeye_cell(&self) -> &VirtualHandEyeCell {
        &self.handeye
    }

    /// The hand-eye capture plan of the cell file (stations, spread, the
    /// stereo volume), seeded from the rig seed.
    pub fn handeye_plan(&self) -> HandEyePlan {
        HandEyePlan {
            count: self.cell.spec.handeye_stations,
            orientation_spread_deg: self.cell.spec.handeye_spread_deg,
            volume_half_extent_mm: HandEyeInstrument::VirtualStereo.volume_half_extent_mm(),
            seed: self.cell.seed ^ 0x4845,
        }
    }

    /// The spindle's target layout (spindle frame, known from a CMM).
    pub fn spindle_layout(&self) -> Vec<CircularTarget> {
        self.cell.handeye.tool.layout.clone()
    }

    /// The fixture's target layout (fixture frame).
    pub fn fixture_layout(&self) -> Vec<CircularTarget> {
        self.cell.fixture_layout.clone()
    }

    /// The fixture's design pose in the measuring frame (where the
    /// fixture was set up; it is only used to find its targets).
    pub fn fixture_design_pose(&self) -> Isometry3<f64> {
        self.cell.meas_from_fixture
    }

    /// The commanded start pose of the flange.
    pub fn start_flange(&self) -> Isometry3<f64> {
        self.cell.start_flange
    }

    /// The true cameras (for the truth columns and the benchmark; a
    /// session calibrates its own from the grid).
    pub fn true_cameras(&self) -> Vec<PosedCamera> {
        self.cell.cameras.clone()
    }

    /// The IR stereo system whose grid calibrates the cameras.
    pub fn stereo_system(&self) -> StereoSystem {
        VirtualRig::new(self.cell.seed).stereo_system()
    }

    /// The cell in one line: robot, cameras, timing.
    pub fn description(&self) -> String {
        let s = &self.cell.spec;
        format!(
            "{}; two 2048x1536 IR cameras at {:.0} fps; latency {:.0} ms, motion lag {:.0} ms, settle {:.0} ms, {:.0} mm/s",
            self.handeye.robot_description(),
            s.camera_fps,
            s.robot_latency_s * 1000.0,
            s.motion_lag_s * 1000.0,
            s.settle_s * 1000.0,
            s.speed_mm_s
        )
    }

    /// Switches the cell on: the robot at its start, the cameras, the task.
    pub fn devices(&self) -> Result<DrillingDevices, RigError> {
        let h = self.cell.switch_on()?;
        Ok(DrillingDevices {
            robot: h.robot,
            cameras: h.cameras,
            fixture_from_spindle_desired: h.fixture_from_spindle_desired,
            truth: h.truth,
        })
    }
}
