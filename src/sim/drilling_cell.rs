//! The virtual drilling cell of seed 001 §4 (Figs 9–10): a UR5e carrying
//! a spindle with retro-reflective targets, a fixture with targets, and the
//! IR stereo system watching both — the cell the online correction runs on
//! (`workflows::correction_run`), reached through `sim::rig`.
//!
//! # Geometry
//!
//! The robot, the spindle's target set (X = `flange_from_spindle`) and the
//! stereo system standing at Y = `meas_from_base` are those of the rig's
//! hand-eye cell for the same seed (`HandEyeCell::facing_tool`: UR5e,
//! spindle tool, stereo system), so a hand-eye capture on that cell
//! calibrates this one. The fixture is a plate of the same eight-target
//! layout, `fixture_offset_mm` beside the spindle's working-centre pose in
//! the measuring frame, facing the cameras, tilted 3° about its x axis.
//! The shipped cell puts it at (110, −110, 0) mm: both plates inside the
//! 400 mm cube the cameras are calibrated over (a single-view grid
//! calibration extrapolates its distortion poorly outside it: at 260 mm
//! beside the spindle the relative pose was 0.11 mm off in depth).
//!
//! # Start and desired pose
//!
//! The robot moves to its working centre (nominal test pose); where the
//! spindle truly lands there, S₀ = Y · flange_actual · X, is the start.
//! The desired pose in the fixture is set so that the true start error
//! desired_from_measured is P — `start_error_mm` along a seeded random
//! direction and `start_error_deg` about a seeded random axis (the seed's
//! "about 1 mm and 1°", §4.5.2): D = F⁻¹ · S₀ · P⁻¹, F = `meas_from_fixture`.
//!
//! # Timing (stated choices; the seed gives none)
//!
//! - Camera: the seed's flash-synchronised IR cameras run at
//!   `camera_fps` (30 fps in the cell file: a 3.2 MP GigE camera's
//!   rate); both expose at the same tick k/fps; a grab waits for the next
//!   tick after the robot's clock.
//! - Latency: a command starts moving the arm `robot_latency_s` after it
//!   is sent (20 ms: image processing ≤ 5 ms, transport and the UR5e's
//!   500 Hz (2 ms) controller cycles).
//! - Motion: the controller reports the move done after
//!   distance / `speed_mm_s` + `settle_s` (the [`VirtualRobot`]'s own
//!   timing); the flange follows its new target with a first-order lag of
//!   `motion_lag_s` (30 ms, the servo's following error), so a frame taken
//!   right after "done" still sees a residue of the move.
//! - Repeatability: every move draws the UR5e's joint scatter (RP ≈ 0.03
//!   mm) on its perturbed actual twin ([`VirtualRobot`]).
//!
//! A frame in `lost_spindle_frames` (counted by camera 0's grabs) shows
//! the fixture only, as when chips or coolant hide the spindle's targets.

use std::sync::{Arc, Mutex, MutexGuard};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::devices::{
    CameraError, CameraInfo, CameraSource, Frame, Robot, RobotDataSheet, RobotError,
};
use crate::pipeline::correction::relative_error::relative_error;
use crate::pipeline::correction::{CorrectionError, Tolerance};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::pose::{pose_from_xyz_abc, rotation_from_euler_deg};
use crate::sim::handeye_capture::{plate_layout, HandEyeCell};
use crate::sim::robot::virtual_robot::VirtualRobot;
use crate::sim::stereo_images::{ir_render_params, render_camera_image};
use crate::sim::stereo_rig::{true_cameras, CircularTarget, StereoRigConfig};

/// A deliberate error of the hand-eye X used by the loop (for the
/// robustness test: the seed's X always has one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandEyeOffset {
    /// Translation error (mm), along a seeded random direction.
    pub mm: f64,
    /// Rotation error (deg), about a seeded random axis.
    pub deg: f64,
}

/// The cell file (`projects/drilling_cell.ron`, FORMATS.md "Online pose
/// correction"): everything but the seed's random draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrillingCellSpec {
    /// File format version (1).
    pub format: u32,
    /// Robot model ("UR5e").
    pub robot: String,
    /// Seed of every random process (the CLI's `--seed` overrides it).
    pub seed: u64,
    /// Camera frame rate (1/s).
    pub camera_fps: f64,
    /// From sending a command to the start of the motion (s).
    pub robot_latency_s: f64,
    /// First-order lag of the flange behind its target (s).
    pub motion_lag_s: f64,
    /// Settling time the controller adds to every move (s).
    pub settle_s: f64,
    /// Path speed of the correction moves (mm/s).
    pub speed_mm_s: f64,
    /// Iterative mode: wait this long after a move before measuring (s).
    pub iterative_dwell_s: f64,
    /// Start error: translation (mm, random direction).
    pub start_error_mm: f64,
    /// Start error: rotation (deg, random axis).
    pub start_error_deg: f64,
    /// The stopping rule (every component below it).
    pub tolerance: Tolerance,
    /// Largest flange translation per move (mm).
    pub max_step_mm: f64,
    /// Largest flange rotation per move (deg).
    pub max_step_deg: f64,
    /// Half extents of the workspace box about the start (mm, base frame).
    pub workspace_half_extent_mm: [f64; 3],
    /// Stations of the hand-eye capture that gives X.
    pub handeye_stations: usize,
    /// Orientation spread of those stations (deg).
    pub handeye_spread_deg: f64,
    /// A deliberate error added to the calibrated X, if any.
    pub handeye_offset: Option<HandEyeOffset>,
    /// Iterative mode: largest number of moves.
    pub iterative_max_moves: usize,
    /// PID mode: number of samples.
    pub pid_steps: usize,
    /// The fixture's place beside the spindle (mm, measuring frame).
    pub fixture_offset_mm: [f64; 3],
    /// Frames (camera 0's grab count, from 0) in which the spindle is hidden.
    pub lost_spindle_frames: Vec<u64>,
}

impl DrillingCellSpec {
    /// The shipped cell (`projects/drilling_cell.ron`).
    pub fn ur5e_default() -> Self {
        Self {
            format: 1,
            robot: "UR5e".into(),
            seed: 1,
            camera_fps: 30.0,
            robot_latency_s: 0.02,
            motion_lag_s: 0.03,
            settle_s: 0.05,
            speed_mm_s: 250.0,
            iterative_dwell_s: 0.2,
            start_error_mm: 1.0,
            start_error_deg: 1.0,
            tolerance: Tolerance::default(),
            max_step_mm: 5.0,
            max_step_deg: 2.0,
            workspace_half_extent_mm: [100.0, 100.0, 100.0],
            handeye_stations: 15,
            handeye_spread_deg: 15.0,
            handeye_offset: None,
            iterative_max_moves: 8,
            pid_steps: 25,
            fixture_offset_mm: [110.0, -110.0, 0.0],
            lost_spindle_frames: Vec::new(),
        }
    }

    /// Refuses settings no cell can have (negative times, a zero rate).
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("camera_fps", self.camera_fps),
            ("speed_mm_s", self.speed_mm_s),
            ("max_step_mm", self.max_step_mm),
            ("max_step_deg", self.max_step_deg),
            ("tolerance.mm", self.tolerance.mm),
            ("tolerance.deg", self.tolerance.deg),
        ];
        let non_negative = [
            ("robot_latency_s", self.robot_latency_s),
            ("motion_lag_s", self.motion_lag_s),
            ("settle_s", self.settle_s),
            ("iterative_dwell_s", self.iterative_dwell_s),
            ("start_error_mm", self.start_error_mm),
            ("start_error_deg", self.start_error_deg),
            ("handeye_spread_deg", self.handeye_spread_deg),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be a positive number"));
            }
        }
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v} must be a non-negative number"));
            }
        }
        if self.format != 1 {
            return Err(format!("format {} is not supported (1 is)", self.format));
        }
        if self
            .workspace_half_extent_mm
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
            || self.fixture_offset_mm.iter().any(|v| !v.is_finite())
        {
            return Err(
                "workspace_half_extent_mm must be positive, fixture_offset_mm finite".into(),
            );
        }
        if self.handeye_stations < 3 {
            return Err(format!(
                "handeye_stations = {} (at least 3)",
                self.handeye_stations
            ));
        }
        Ok(())
    }
}

/// A unit vector uniform on the sphere.
fn random_direction(rng: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return Unit::new_normalize(v);
        }
    }
}

/// A pose of `mm` along and `deg` about seeded random directions.
pub fn random_offset(mm: f64, deg: f64, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let t = random_direction(rng).into_inner() * mm;
    let axis = random_direction(rng);
    Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_axis_angle(&axis, deg.to_radians()),
    )
}

/// The cell's truth and fixed parts.
#[derive(Debug, Clone)]
pub struct DrillingCell {
    /// The cell file.
    pub spec: DrillingCellSpec,
    /// The seed used.
    pub seed: u64,
    /// The robot, the spindle (true X) and where the stereo system stands (true Y).
    pub handeye: HandEyeCell,
    /// The true cameras (measuring frame).
    pub cameras: Vec<PosedCamera>,
    /// The fixture's layout (fixture frame).
    pub fixture_layout: Vec<CircularTarget>,
    /// The fixture's true pose.
    pub meas_from_fixture: Isometry3<f64>,
    /// The commanded start flange pose (nominal working centre).
    pub start_flange: Isometry3<f64>,
    /// The true start error desired_from_measured.
    pub start_error: Isometry3<f64>,
}

impl DrillingCell {
    /// The cell of `spec` on the hand-eye cell `handeye`, with `seed`.
    pub fn new(spec: DrillingCellSpec, handeye: HandEyeCell, seed: u64) -> Result<Self, String> {
        spec.check()?;
        let cameras = match handeye.system {
            crate::sim::handeye_capture::MeasuringSystem::Stereo { config, .. } => {
                true_cameras(&config)
            }
            crate::sim::handeye_capture::MeasuringSystem::Tracker { .. } => {
                true_cameras(&StereoRigConfig::default())
            }
        };
        let robot = &handeye.robot.spec;
        let start_flange =
            pose_from_xyz_abc(robot.working_centre_mm, robot.test_orientation_abc_deg);
        let nominal_spindle =
            handeye.meas_from_base * start_flange * handeye.tool.flange_from_target;
        let offset = Vector3::from(spec.fixture_offset_mm);
        let meas_from_fixture = Isometry3::from_parts(
            Translation3::from(nominal_spindle.translation.vector + offset),
            nominal_spindle.rotation * rotation_from_euler_deg(3.0, 0.0, 0.0),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0d71_11ed);
        let start_error = random_offset(spec.start_error_mm, spec.start_error_deg, &mut rng);
        Ok(Self {
            spec,
            seed,
            handeye,
            cameras,
            fixture_layout: plate_layout(),
            meas_from_fixture,
            start_flange,
            start_error,
        })
    }

    /// Switches the cell on: the robot at its start, the cameras, the truth.
    pub fn switch_on(&self) -> Result<CellHandles, RobotError> {
        let mut config = self.handeye.robot.clone();
        config.settle_s = self.spec.settle_s;
        let mut robot = VirtualRobot::new(config)?;
        robot.move_absolute(&self.start_flange, self.spec.speed_mm_s)?;
        let settled = robot.actual_flange_pose();
        let x = self.handeye.tool.flange_from_target;
        let y = self.handeye.meas_from_base;
        let start_spindle = y * settled * x;
        let fixture_from_spindle_desired =
            self.meas_from_fixture.inverse() * start_spindle * self.start_error.inverse();
        let state = Arc::new(Mutex::new(CellState {
            robot,
            motion: Motion {
                from: settled,
                to: settled,
                start_s: 0.0,
            },
            last_tick: vec![None; self.cameras.len()],
            pair: None,
            pairs_grabbed: 0,
        }));
        let shared = Shared {
            state,
            cell: Arc::new(self.clone()),
        };
        let cameras = (0..self.cameras.len())
            .map(|k| {
                Box::new(CellCamera {
                    shared: shared.clone(),
                    index: k,
                }) as Box<dyn CameraSource>
            })
            .collect();
        Ok(CellHandles {
            robot: Box::new(CellRobot {
                shared: shared.clone(),
                name: self.handeye.robot.spec.name.clone(),
            }),
            cameras,
            truth: CellTruth {
                shared,
                fixture_from_spindle_desired,
            },
            fixture_from_spindle_desired,
        })
    }
}

/// The switched-on cell.
pub struct CellHandles {
    /// The robot controller.
    pub robot: Box<dyn Robot>,
    /// Camera 0 and camera 1.
    pub cameras: Vec<Box<dyn CameraSource>>,
    /// What only the simulator knows.
    pub truth: CellTruth,
    /// The task: the desired spindle pose in the fixture.
    pub fixture_from_spindle_desired: Isometry3<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Motion {
    from: Isometry3<f64>,
    to: Isometry3<f64>,
    start_s: f64,
}

struct CellState {
    robot: VirtualRobot,
    motion: Motion,
    last_tick: Vec<Option<u64>>,
    /// Camera 0's last tick and its grab number.
    pair: Option<(u64, u64)>,
    pairs_grabbed: u64,
}

impl CellState {
    /// The true flange pose at `t_s`: the lag's blend from where the last
    /// motion started to where the arm attains.
    fn actual_at(&self, lag_s: f64, t_s: f64) -> Isometry3<f64> {
        let m = &self.motion;
        let elapsed = t_s - m.start_s;
        if elapsed <= 0.0 {
            return m.from;
        }
        let w = if lag_s > 0.0 {
            1.0 - (-elapsed / lag_s).exp()
        } else {
            1.0
        };
        let t = m.from.translation.vector.lerp(&m.to.translation.vector, w);
        let r = m
            .from
            .rotation
            .try_slerp(&m.to.rotation, w, 1e-12)
            .unwrap_or(m.to.rotation);
        Isometry3::from_parts(Translation3::from(t), r)
    }
}

#[derive(Clone)]
struct Shared {
    state: Arc<Mutex<CellState>>,
    cell: Arc<DrillingCell>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, CellState> {
        // A panic elsewhere leaves the state as after a completed call.
        self.state
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

struct CellRobot {
    shared: Shared,
    name: String,
}

impl Robot for CellRobot {
    fn model_name(&self) -> &str {
        &self.name
    }

    fn data_sheet(&self) -> RobotDataSheet {
        self.shared.lock().robot.data_sheet()
    }

    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool {
        Robot::reachable(&self.shared.lock().robot, base_from_flange)
    }

    fn move_absolute(
        &mut self,
        base_from_flange: &Isometry3<f64>,
        speed_mm_s: f64,
    ) -> Result<(), RobotError> {
        let lag = self.shared.cell.spec.motion_lag_s;
        let latency = self.shared.cell.spec.robot_latency_s;
        let mut s = self.shared.lock();
        let t0 = s.robot.clock_s();
        let from = s.actual_at(lag, t0);
        s.robot.wait(latency);
        s.robot.move_absolute(base_from_flange, speed_mm_s)?;
        let to = s.robot.actual_flange_pose();
        s.motion = Motion {
            from,
            to,
            start_s: t0 + latency,
        };
        Ok(())
    }

    fn flange_pose(&self) -> Isometry3<f64> {
        self.shared.lock().robot.flange_pose()
    }

    fn joint_positions_rad(&self) -> Vec<f64> {
        self.shared.lock().robot.joint_positions_rad()
    }

    fn last_motion_time_s(&self) -> f64 {
        self.shared.cell.spec.robot_latency_s + self.shared.lock().robot.last_motion_time_s()
    }

    fn clock_s(&self) -> f64 {
        Robot::clock_s(&self.shared.lock().robot)
    }
}

struct CellCamera {
    shared: Shared,
    index: usize,
}

impl CellCamera {
    fn name(&self) -> String {
        format!("virtual drilling-cell camera {}", self.index)
    }
}

impl CameraSource for CellCamera {
    fn info(&self) -> CameraInfo {
        let model = &self.shared.cell.cameras[self.index].model;
        CameraInfo {
            name: self.name(),
            width: model.width,
            height: model.height,
            bit_depth: ir_render_params().depth,
        }
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let cell = &*self.shared.cell;
        let fps = cell.spec.camera_fps;
        let (t_frame, tick, targets) = {
            let mut s = self.shared.lock();
            let now = s.robot.clock_s();
            let mut tick = (now * fps - 1e-9).ceil().max(0.0) as u64;
            if let Some(last) = s.last_tick[self.index] {
                tick = tick.max(last + 1);
            }
            let t_frame = tick as f64 / fps;
            s.robot.wait(t_frame - now);
            s.last_tick[self.index] = Some(tick);
            let grab = if self.index == 0 {
                let n = s.pairs_grabbed;
                s.pairs_grabbed += 1;
                s.pair = Some((tick, n));
                Some(n)
            } else {
                s.pair.filter(|(t, _)| *t == tick).map(|(_, n)| n)
            };
            let hidden = grab.is_some_and(|n| cell.spec.lost_spindle_frames.contains(&n));
            let flange = s.actual_at(cell.spec.motion_lag_s, t_frame);
            let spindle =
                cell.handeye.meas_from_base * flange * cell.handeye.tool.flange_from_target;
            let mut targets = Vec::new();
            if !hidden {
                targets.extend(placed(&cell.handeye.tool.layout, &spindle));
            }
            targets.extend(placed(&cell.fixture_layout, &cell.meas_from_fixture));
            (t_frame, tick, targets)
        };
        let seed = cell
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(tick.wrapping_mul(31).wrapping_add(self.index as u64));
        let rendered = render_camera_image(
            &cell.cameras[self.index],
            &targets,
            &ir_render_params(),
            seed,
        )
        .map_err(|e| CameraError::Acquisition {
            camera: self.name(),
            message: format!("rendering failed: {e}"),
        })?;
        Ok(Frame {
            image: rendered.image,
            timestamp_s: t_frame,
            exposure_us: None,
            gain_db: None,
        })
    }
}

fn placed(layout: &[CircularTarget], pose: &Isometry3<f64>) -> Vec<CircularTarget> {
    layout
        .iter()
        .map(|t| CircularTarget {
            centre_mm: pose * t.centre_mm,
            normal: Unit::new_unchecked(pose.rotation * t.normal.into_inner()),
            radius_mm: t.radius_mm,
        })
        .collect()
}

/// What the simulator knows of the switched-on cell.
pub struct CellTruth {
    shared: Shared,
    fixture_from_spindle_desired: Isometry3<f64>,
}

impl CellTruth {
    /// True X = `flange_from_spindle`.
    pub fn flange_from_spindle(&self) -> Isometry3<f64> {
        self.shared.cell.handeye.tool.flange_from_target
    }

    /// True Y = `meas_from_base`.
    pub fn meas_from_base(&self) -> Isometry3<f64> {
        self.shared.cell.handeye.meas_from_base
    }

    /// The fixture's true pose.
    pub fn meas_from_fixture(&self) -> Isometry3<f64> {
        self.shared.cell.meas_from_fixture
    }

    /// The true flange pose now (on the robot's clock).
    pub fn actual_flange_pose(&self) -> Isometry3<f64> {
        let s = self.shared.lock();
        s.actual_at(self.shared.cell.spec.motion_lag_s, s.robot.clock_s())
    }

    /// The true error vector (x, y, z mm; a, b, c deg) now.
    pub fn spindle_error(&self) -> Result<Vector6<f64>, CorrectionError> {
        let spindle =
            self.meas_from_base() * self.actual_flange_pose() * self.flange_from_spindle();
        relative_error(
            &spindle,
            &self.meas_from_fixture(),
            &self.fixture_from_spindle_desired,
        )
        .map(|e| e.vector)
    }
}
