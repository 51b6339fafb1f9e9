//! A virtual 6R robot: nominal controller kinematics driving a perturbed
//! "actual" arm, with per-move repeatability scatter and thermal drift.
//!
//! # Model
//!
//! - **Controller**: solves the command by inverse kinematics on the
//!   *nominal* DH model (from the current joints, so the branch is
//!   continuous) and reports the nominal forward kinematics of the
//!   commanded joints as its flange pose — like a real controller, it does
//!   not know its own errors.
//! - **Actual twin**: the same arm with small geometric errors drawn once
//!   from the seed: joint zero offsets δθ0 ~ N(0, σ_θ²), link lengths
//!   δa, δd ~ N(0, σ_l²), twists δα ~ N(0, σ_α²). These make pose
//!   *accuracy* AP (typically 0.5–2 mm on an uncalibrated arm), not
//!   repeatability.
//! - **Repeatability scatter**: every arrival attains q_cmd + δq with
//!   δq ~ N(0, Σ_q), a fresh draw per move (backlash, servo settling,
//!   encoder quantisation). Σ_q is configurable (6 × 6, rad²); mapped
//!   through the arm's Jacobian it gives a pose-dependent Cartesian
//!   scatter J Σ_q Jᵀ, so RP differs from point to point as in seed 000's
//!   table. The defaults make RP at the working centre close to the data
//!   sheets (IRB 2600 ≈ 0.04 mm, UR5e ≈ 0.03 mm) and RPa/RPb/RPc ≈ 0.003°,
//!   the size seed 000 measured.
//! - **Thermal drift**: the links grow as the arm warms up,
//!   a_i, d_i → (1 + κ ΔT(t)) a_i, d_i with ΔT(t) = ΔT_max (1 − e^(−t/τ)),
//!   t the virtual clock. Each move advances the clock by
//!   distance / speed + settle time. With κ = 12e-6 /K, ΔT_max = 3 K and a
//!   1.5 m arm, the warm-up walk is ≈ 50 µm, ≈ 6 µm within a 4-minute
//!   5 × 30 run from cold: enough to show in the drift statistics.
//!
//! The population ("true") repeatability at a pose is observable in the
//! simulator by drawing many arrivals without disturbing the robot's
//! state: [`VirtualRobot::scatter_samples`].

use nalgebra::{Isometry3, Matrix6, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::dh::{DhModel, Joints};
use super::models::{irb2600, ur5e, RobotSpec};
use crate::devices::{Robot, RobotDataSheet, RobotError};
use crate::pipeline::iso9283::ReachCheck;

/// Standard deviations of the actual twin's geometric errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwinErrors {
    /// Joint zero offsets σ_θ (rad).
    pub joint_offset_sigma_rad: f64,
    /// Link lengths a, d: σ_l (mm).
    pub link_sigma_mm: f64,
    /// Twists α: σ_α (rad).
    pub twist_sigma_rad: f64,
}

impl Default for TwinErrors {
    fn default() -> Self {
        Self {
            joint_offset_sigma_rad: 0.02f64.to_radians(),
            link_sigma_mm: 0.2,
            twist_sigma_rad: 0.01f64.to_radians(),
        }
    }
}

/// Thermal growth of the links.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThermalDrift {
    /// Final temperature rise ΔT_max (K); 0 disables drift.
    pub delta_t_max_k: f64,
    /// Warm-up time constant τ (s).
    pub time_constant_s: f64,
    /// Linear expansion coefficient κ (1/K).
    pub expansion_per_k: f64,
}

impl Default for ThermalDrift {
    fn default() -> Self {
        Self {
            delta_t_max_k: 3.0,
            time_constant_s: 1800.0,
            expansion_per_k: 12e-6,
        }
    }
}

impl ThermalDrift {
    /// No drift at all.
    pub fn none() -> Self {
        Self {
            delta_t_max_k: 0.0,
            ..Self::default()
        }
    }

    /// The relative link growth κ ΔT(t) at virtual time `t_s`.
    pub fn growth(&self, t_s: f64) -> f64 {
        self.expansion_per_k * self.delta_t_max_k * (1.0 - (-t_s / self.time_constant_s).exp())
    }
}

/// Everything that defines a virtual robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VirtualRobotConfig {
    /// The nominal robot.
    pub spec: RobotSpec,
    /// Geometric errors of the actual twin.
    pub twin: TwinErrors,
    /// Per-move joint scatter covariance Σ_q (rad²).
    pub joint_scatter_covariance_rad2: Matrix6<f64>,
    /// Thermal drift.
    pub thermal: ThermalDrift,
    /// Settling time added to every move (s).
    pub settle_s: f64,
    /// Seed of the twin's errors and of the scatter.
    pub seed: u64,
}

impl VirtualRobotConfig {
    /// A robot with joint scatter σ_q on every joint (rad) and default
    /// twin errors and drift.
    pub fn new(spec: RobotSpec, joint_sigma_rad: f64, seed: u64) -> Self {
        Self {
            spec,
            twin: TwinErrors::default(),
            joint_scatter_covariance_rad2: Matrix6::identity() * joint_sigma_rad.powi(2),
            thermal: ThermalDrift::default(),
            settle_s: 0.5,
            seed,
        }
    }

    /// ABB IRB 2600; σ_q = 2.4″ per joint gives RP ≈ 0.04 mm at the
    /// working centre (see the test below).
    pub fn irb2600(seed: u64) -> Self {
        Self::new(irb2600(), 1.18e-5, seed)
    }

    /// UR5e; σ_q = 3.3″ per joint gives RP ≈ 0.03 mm at the working centre.
    pub fn ur5e(seed: u64) -> Self {
        Self::new(ur5e(), 1.6e-5, seed)
    }
}

/// A virtual robot (see the module documentation).
#[derive(Debug, Clone)]
pub struct VirtualRobot {
    config: VirtualRobotConfig,
    actual_cold: DhModel,
    scatter_factor: Matrix6<f64>,
    joints_commanded: Joints,
    joints_attained: Joints,
    clock_s: f64,
    last_motion_s: f64,
    rng: ChaCha8Rng,
}

fn normal6(rng: &mut ChaCha8Rng) -> Vector6<f64> {
    Vector6::from_fn(|_, _| StandardNormal.sample(rng))
}

impl VirtualRobot {
    /// Builds the robot at its home joints, clock 0 (cold). Refuses a
    /// scatter covariance that is not symmetric positive semi-definite, and
    /// non-finite or negative settings.
    pub fn new(config: VirtualRobotConfig) -> Result<Self, RobotError> {
        let cov = config.joint_scatter_covariance_rad2;
        let scale = cov.abs().max().max(f64::MIN_POSITIVE);
        let symmetric = (cov - cov.transpose()).abs().max() <= 1e-12 * scale;
        if !cov.iter().all(|v| v.is_finite()) || !symmetric {
            return Err(RobotError::BadCommand(
                "joint scatter covariance must be finite and symmetric".into(),
            ));
        }
        let eig = cov.symmetric_eigen();
        if eig.eigenvalues.iter().any(|l| *l < -1e-12 * scale) {
            return Err(RobotError::BadCommand(
                "joint scatter covariance must be positive semi-definite".into(),
            ));
        }
        // Σ = V Λ Vᵀ = (V √Λ)(V √Λ)ᵀ; works for singular Σ too.
        let sqrt_l = Matrix6::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
        let scatter_factor = eig.eigenvectors * sqrt_l;
        let t = &config.twin;
        let th = &config.thermal;
        let settings = [
            t.joint_offset_sigma_rad,
            t.link_sigma_mm,
            t.twist_sigma_rad,
            th.delta_t_max_k,
            th.expansion_per_k,
            config.settle_s,
        ];
        if settings.iter().any(|v| !v.is_finite() || *v < 0.0)
            || !(th.time_constant_s.is_finite() && th.time_constant_s > 0.0)
        {
            return Err(RobotError::BadCommand(
                "twin errors, drift and settle time must be finite and non-negative".into(),
            ));
        }
        // The twin and the scatter draw from separate streams, so changing
        // the scatter covariance does not change the arm's geometry.
        let mut twin_rng = ChaCha8Rng::seed_from_u64(config.seed);
        twin_rng.set_stream(1);
        let mut actual_cold = config.spec.model.clone();
        for j in actual_cold.joints.iter_mut() {
            let z = normal6(&mut twin_rng);
            j.theta_offset_rad += t.joint_offset_sigma_rad * z[0];
            j.a_mm += t.link_sigma_mm * z[1];
            j.d_mm += t.link_sigma_mm * z[2];
            j.alpha_rad += t.twist_sigma_rad * z[3];
        }
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(2);
        let home = config.spec.home_joints_rad;
        Ok(Self {
            config,
            actual_cold,
            scatter_factor,
            joints_commanded: home,
            joints_attained: home,
            clock_s: 0.0,
            last_motion_s: 0.0,
            rng,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VirtualRobotConfig {
        &self.config
    }

    /// The virtual clock (s since the robot was switched on).
    pub fn clock_s(&self) -> f64 {
        self.clock_s
    }

    /// Advances the virtual clock (a pause, a measurement dwell).
    pub fn wait(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds > 0.0 {
            self.clock_s += seconds;
        }
    }

    /// The commanded joints (rad).
    pub fn joints(&self) -> Joints {
        self.joints_commanded
    }

    /// The actual arm's kinematics at virtual time `t_s` (twin errors and
    /// thermal growth).
    pub fn actual_model_at(&self, t_s: f64) -> DhModel {
        let g = 1.0 + self.config.thermal.growth(t_s);
        let mut m = self.actual_cold.clone();
        for j in m.joints.iter_mut() {
            j.a_mm *= g;
            j.d_mm *= g;
        }
        m
    }

    /// Where the flange really is (the truth a measuring system observes).
    pub fn actual_flange_pose(&self) -> Isometry3<f64> {
        self.actual_model_at(self.clock_s)
            .forward(&self.joints_attained)
    }

    /// `n` independent arrivals at `base_from_flange` (actual flange poses)
    /// at the current time, drawn from the scatter model with their own
    /// `seed`, leaving the robot untouched: the population the ISO
    /// statistics estimate.
    pub fn scatter_samples(
        &self,
        base_from_flange: &Isometry3<f64>,
        n: usize,
        seed: u64,
    ) -> Result<Vec<Isometry3<f64>>, RobotError> {
        let q = self.solve(base_from_flange)?;
        let model = self.actual_model_at(self.clock_s);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Ok((0..n)
            .map(|_| {
                let dq = self.scatter_factor * normal6(&mut rng);
                model.forward(&std::array::from_fn(|i| q[i] + dq[i]))
            })
            .collect())
    }

    fn solve(&self, base_from_flange: &Isometry3<f64>) -> Result<Joints, RobotError> {
        let model = &self.config.spec.model;
        model
            .inverse(base_from_flange, &self.joints_commanded)
            .or_else(|_| model.inverse(base_from_flange, &self.config.spec.home_joints_rad))
    }
}

impl Robot for VirtualRobot {
    fn model_name(&self) -> &str {
        &self.config.spec.name
    }

    fn move_absolute(
        &mut self,
        base_from_flange: &Isometry3<f64>,
        speed_mm_s: f64,
    ) -> Result<(), RobotError> {
        if !(speed_mm_s.is_finite() && speed_mm_s > 0.0) {
            return Err(RobotError::BadCommand(format!(
                "speed {speed_mm_s} mm/s must be positive"
            )));
        }
        let q = self.solve(base_from_flange)?;
        let from = self.flange_pose().translation.vector;
        let distance_mm = (base_from_flange.translation.vector - from).norm();
        self.last_motion_s = distance_mm / speed_mm_s + self.config.settle_s;
        self.clock_s += self.last_motion_s;
        let dq = self.scatter_factor * normal6(&mut self.rng);
        self.joints_commanded = q;
        self.joints_attained = std::array::from_fn(|i| q[i] + dq[i]);
        Ok(())
    }

    fn flange_pose(&self) -> Isometry3<f64> {
        self.config.spec.model.forward(&self.joints_commanded)
    }

    fn data_sheet(&self) -> RobotDataSheet {
        let s = &self.config.spec;
        RobotDataSheet {
            model: s.name.clone(),
            working_centre_mm: s.working_centre_mm,
            test_orientation_abc_deg: s.test_orientation_abc_deg,
            rated_payload_kg: s.rated_payload_kg,
            max_speed_mm_s: s.max_speed_mm_s,
            datasheet_rp_mm: s.datasheet_rp_mm,
        }
    }

    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool {
        self.config.spec.reachable(base_from_flange)
    }

    fn joint_positions_rad(&self) -> Vec<f64> {
        self.joints_commanded.to_vec()
    }

    fn last_motion_time_s(&self) -> f64 {
        self.last_motion_s
    }

    fn clock_s(&self) -> f64 {
        self.clock_s
    }
}

/// Reachability on the nominal model: inverse kinematics from the home
/// joints converges within the joint limits. (A pose reachable only on a
/// far branch, e.g. elbow down, counts as unreachable: a test plan must be
/// reachable without a branch flip between points.)
impl ReachCheck for RobotSpec {
    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool {
        self.model
            .inverse(base_from_flange, &self.home_joints_rad)
            .is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::euler_deg_from_rotation;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::pipeline::iso9283::{point_repeatability, Attained};

    fn centre_pose(spec: &RobotSpec) -> Isometry3<f64> {
        pose_from_xyz_abc(spec.working_centre_mm, spec.test_orientation_abc_deg)
    }

    fn rp_of(poses: &[Isometry3<f64>]) -> (f64, [f64; 3]) {
        let s: Vec<Attained> = poses
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let (a, b, c) = euler_deg_from_rotation(&p.rotation);
                Attained {
                    cycle: j as u32 + 1,
                    position_mm: p.translation.vector,
                    abc_deg: nalgebra::Vector3::new(a, b, c),
                }
            })
            .collect();
        let r = point_repeatability("P", &s).unwrap();
        (r.rp_mm, [r.rp_abc_deg.x, r.rp_abc_deg.y, r.rp_abc_deg.z])
    }

    #[test]
    fn default_scatter_is_near_the_data_sheets() {
        // 20 000 arrivals: the standard error of RP is ≈ 0.4 % (delta
        // method, see the run test), far below the 15 % band around the
        // data-sheet value that "near" means here.
        for config in [VirtualRobotConfig::irb2600(1), VirtualRobotConfig::ur5e(1)] {
            let robot = VirtualRobot::new(config).unwrap();
            let spec = &robot.config().spec;
            let poses = robot
                .scatter_samples(&centre_pose(spec), 20_000, 9)
                .unwrap();
            let (rp, rp_abc) = rp_of(&poses);
            eprintln!(
                "{}: RP {rp:.4} mm (data sheet {}), RPa/b/c {rp_abc:.4?} deg",
                spec.name, spec.datasheet_rp_mm
            );
            let ratio = rp / spec.datasheet_rp_mm;
            assert!((0.85..1.15).contains(&ratio), "{}: RP {rp} mm", spec.name);
            for v in rp_abc {
                assert!((0.001..0.008).contains(&v), "{}: {rp_abc:?} deg", spec.name);
            }
        }
    }

    #[test]
    fn the_largest_iso_cube_fits_both_robots() {
        use crate::pipeline::iso9283::{plan_test, TestPlanRequest};
        for spec in [irb2600(), ur5e()] {
            let request = TestPlanRequest::seed_layout(
                spec.working_centre_mm,
                spec.test_orientation_abc_deg,
                spec.max_speed_mm_s,
                spec.rated_payload_kg,
                2000.0,
            );
            let plan = plan_test(&request, &spec).unwrap();
            println!(
                "{}: largest ISO cube edge {:.0} mm around {:?} mm",
                spec.name,
                plan.cube_edge_mm,
                spec.working_centre_mm.as_slice()
            );
            // A useful test cube spans a good part of the reach (IRB 2600:
            // 1.65 m, UR5e: 0.85 m) without leaving the workspace.
            assert!(
                plan.cube_edge_mm > 250.0 && plan.cube_edge_mm < 1500.0,
                "{}",
                plan.cube_edge_mm
            );
            for p in &plan.points {
                let q = spec
                    .model
                    .inverse(&p.base_from_flange(), &spec.home_joints_rad)
                    .unwrap();
                assert!(spec.model.within_limits(&q), "{}", p.label);
            }
        }
    }

    #[test]
    fn the_controller_reports_nominal_while_the_twin_misses() {
        let mut robot = VirtualRobot::new(VirtualRobotConfig::irb2600(4)).unwrap();
        let target = centre_pose(&robot.config().spec.clone());
        robot.move_absolute(&target, 500.0).unwrap();
        let reported = robot.flange_pose();
        assert!((reported.translation.vector - target.translation.vector).norm() < 1e-8);
        // Twin errors of 0.02°, 0.2 mm over a 1.5 m arm: AP of 0.1–3 mm.
        let miss =
            (robot.actual_flange_pose().translation.vector - target.translation.vector).norm();
        assert!((0.1..3.0).contains(&miss), "{miss} mm");
        assert!(robot.clock_s() > 0.5);
    }

    #[test]
    fn thermal_growth_follows_the_warm_up_curve() {
        let th = ThermalDrift::default();
        assert_eq!(th.growth(0.0), 0.0);
        let tau = th.time_constant_s;
        let expected = 12e-6 * 3.0 * (1.0 - (-1.0f64).exp());
        assert!((th.growth(tau) - expected).abs() < 1e-18);
        assert_eq!(ThermalDrift::none().growth(1e6), 0.0);
    }

    #[test]
    fn same_seed_same_run_and_relative_moves_compose() {
        let run = || {
            let mut r = VirtualRobot::new(VirtualRobotConfig::ur5e(11)).unwrap();
            let target = centre_pose(&r.config().spec.clone());
            r.move_absolute(&target, 250.0).unwrap();
            r.move_relative(&Isometry3::translation(0.0, 0.0, 10.0), 250.0)
                .unwrap();
            (r.flange_pose(), r.actual_flange_pose(), target)
        };
        let (a, b) = (run(), run());
        assert_eq!(a.1, b.1);
        // 10 mm along the tool z (pointing down) is 10 mm down in the base.
        let dz = a.0.translation.vector - a.2.translation.vector;
        assert!(
            (dz - nalgebra::Vector3::new(0.0, 0.0, -10.0)).norm() < 1e-8,
            "{dz}"
        );
    }

    #[test]
    fn bad_configuration_and_commands_are_refused() {
        let mut c = VirtualRobotConfig::irb2600(1);
        c.joint_scatter_covariance_rad2[(0, 1)] = 1e-9;
        assert!(matches!(
            VirtualRobot::new(c),
            Err(RobotError::BadCommand(_))
        ));
        let mut c = VirtualRobotConfig::irb2600(1);
        c.joint_scatter_covariance_rad2[(2, 2)] = -1e-9;
        assert!(matches!(
            VirtualRobot::new(c),
            Err(RobotError::BadCommand(_))
        ));
        let mut c = VirtualRobotConfig::irb2600(1);
        c.thermal.time_constant_s = 0.0;
        assert!(matches!(
            VirtualRobot::new(c),
            Err(RobotError::BadCommand(_))
        ));
        let mut r = VirtualRobot::new(VirtualRobotConfig::irb2600(1)).unwrap();
        let far = Isometry3::translation(9000.0, 0.0, 0.0);
        assert!(matches!(
            r.move_absolute(&far, 100.0),
            Err(RobotError::Unreachable { .. })
        ));
        let here = r.flange_pose();
        assert!(matches!(
            r.move_absolute(&here, 0.0),
            Err(RobotError::BadCommand(_))
        ));
        assert!(matches!(
            r.move_absolute(&here, f64::NAN),
            Err(RobotError::BadCommand(_))
        ));
    }
}
