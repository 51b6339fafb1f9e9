//! Seed 001 §3.4: 6D accuracy. A rigid set of 4/8/18/30 targets on a
//! 160 mm circle (half on the probe's top panel, half on its bottom panel)
//! moves through poses: a 100 mm random walk in the measurement cube with
//! roll, pitch and yaw each uniform in ±15°. The vision system's 6D pose
//! is the SVD rigid transform (Arun) of the triangulated targets relative
//! to the first (reference) pose, expressed in the target frame s (at the
//! set's barycentre); it is compared with the tracker's 6D probe (σ 15 µm,
//! the seed's measure) and with the true motion. The seed finds the
//! probe-to-targets transform X by AX = XB (another module); here X is the
//! simulator's truth, so these numbers exclude that calibration step and
//! should sit below the seed's Table I. Reported: the RMS over the poses of
//! the x, y, z errors (mm) and of the ZYX Euler angles Rx, Ry, Rz of the
//! rotation error (deg).

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{
    check_methods, in_volume, method_index, observe, random_direction, report, serialize_method,
    triangulate, volume_centre, CalibratedRig, Observations, Progress, SeedExperimentError,
};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::geometry::rigid::rigid_transform;
use crate::pipeline::targets::Method;
use crate::sim::rig::stereo::{CircularTarget, LaserTracker};

/// The most targets in the set: with 30 the neighbours are 16 mm apart,
/// ~20 px in the image at ±15°, so no two 17 px images touch.
pub const MAX_TARGETS: usize = 30;

/// Step of the random walk between poses (mm).
const STEP_MM: f64 = 100.0;

/// Range of each of roll, pitch and yaw (±deg).
const TILT_DEG: f64 = 15.0;

/// Options of the §3.4 experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct SixDOptions {
    /// Poses after the reference pose (the seed: 100; at least 1).
    pub poses: usize,
    /// Seed of the walk, the tracker and the sensor noise (each target
    /// count runs its own walk from this seed).
    pub seed: u64,
    /// The target methods to evaluate.
    pub methods: Vec<Method>,
    /// Target set sizes: each even, in 4..=30.
    pub target_counts: Vec<usize>,
}

impl Default for SixDOptions {
    fn default() -> Self {
        Self {
            poses: 100,
            seed: 21,
            methods: Method::ALL.to_vec(),
            target_counts: vec![4, 8, 18, 30],
        }
    }
}

/// RMS errors of one method with one target set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseRms {
    /// The target method.
    #[serde(serialize_with = "serialize_method")]
    pub method: Method,
    /// Against the tracker's 6D probe: x, y, z (mm), Rx, Ry, Rz (deg);
    /// `None` if no pose was measured.
    pub tracker: Option<[f64; 6]>,
    /// Against the true motion (the vision system alone).
    pub truth: Option<[f64; 6]>,
    /// Poses the method could not measure (fewer than all but one target,
    /// or fewer than three).
    pub missed: usize,
}

/// One target set size.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SixDBlock {
    /// Targets in the set.
    pub targets: usize,
    /// One entry per method, in the options' order.
    pub methods: Vec<PoseRms>,
}

/// The §3.4 table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SixDReport {
    /// Poses measured (after the reference).
    pub poses: usize,
    /// One block per target count.
    pub blocks: Vec<SixDBlock>,
}

impl SixDReport {
    /// The entry of `method` with `targets` targets.
    pub fn get(&self, targets: usize, method: Method) -> Option<&PoseRms> {
        self.blocks
            .iter()
            .find(|b| b.targets == targets)?
            .methods
            .iter()
            .find(|r| r.method == method)
    }
}

/// The target layout: `n` targets on a 160 mm circle, half on the probe's
/// top panel (upper half circle, 10 mm nearer the cameras), half on its
/// bottom panel (10 mm farther), 10° clear of the panels' joints.
pub fn six_d_layout(n: usize) -> Vec<Point3<f64>> {
    let half = (n / 2).max(1);
    (0..n)
        .map(|k| {
            let (panel, i) = (k / half, k % half);
            let span = 160.0f64;
            let step = if half > 1 {
                span / (half - 1) as f64
            } else {
                0.0
            };
            let angle = (190.0 + 180.0 * panel as f64 + step * i as f64).to_radians();
            let z = if panel == 0 { -10.0 } else { 10.0 };
            Point3::new(80.0 * angle.cos(), 80.0 * angle.sin(), z)
        })
        .collect()
}

pub(crate) fn check(options: &SixDOptions) -> Result<(), SeedExperimentError> {
    if options.poses == 0 {
        return Err(SeedExperimentError::BadOption {
            name: "poses",
            reason: "at least one pose after the reference is needed".into(),
        });
    }
    check_methods(&options.methods)?;
    let counts = &options.target_counts;
    if counts.is_empty()
        || counts
            .iter()
            .any(|&n| n % 2 == 1 || !(4..=MAX_TARGETS).contains(&n))
    {
        return Err(SeedExperimentError::BadOption {
            name: "target_counts",
            reason: "each must be even, in 4..=30".into(),
        });
    }
    Ok(())
}

/// Runs §3.4 with the calibrated `rig` (its refined cameras). Progress
/// runs over [0, 1].
pub fn six_d_accuracy(
    rig: &CalibratedRig,
    options: &SixDOptions,
    progress: &mut Progress<'_>,
) -> Result<SixDReport, SeedExperimentError> {
    check(options)?;
    let total = options.target_counts.len();
    let mut blocks = Vec::with_capacity(total);
    for (c, &n) in options.target_counts.iter().enumerate() {
        let mut sub = |f: f32, text: &str| progress((c as f32 + f) / total as f32, text);
        blocks.push(SixDBlock {
            targets: n,
            methods: pose_accuracy(rig, n, options, &mut sub)?,
        });
    }
    report(progress, 1.0, "§3.4 done")?;
    Ok(SixDReport {
        poses: options.poses,
        blocks,
    })
}

/// Squared-error sums of (x, y, z, Rx, Ry, Rz) against tracker and truth.
#[derive(Clone, Copy, Default)]
struct Sums {
    tracker: [f64; 6],
    truth: [f64; 6],
    count: usize,
}

/// One target set: per method, the RMS errors over the poses.
fn pose_accuracy(
    rig: &CalibratedRig,
    targets: usize,
    options: &SixDOptions,
    progress: &mut Progress<'_>,
) -> Result<Vec<PoseRms>, SeedExperimentError> {
    let seed = options.seed;
    let cameras = &rig.refined;
    let mut tracker = LaserTracker::at960(seed.wrapping_add(1000));
    let body = six_d_layout(targets);
    let tmac_from_body = Isometry3::from_parts(
        Translation3::new(12.0, -7.0, 95.0),
        UnitQuaternion::from_euler_angles(0.02, -0.01, 0.5),
    );
    let render = |rig_from_body: &Isometry3<f64>, seed: u64| -> Result<Observations, _> {
        let normal: Unit<Vector3<f64>> = rig_from_body.rotation * -Vector3::z_axis();
        let t: Vec<CircularTarget> = body
            .iter()
            .map(|p| CircularTarget {
                centre_mm: rig_from_body * p,
                normal,
                radius_mm: 6.0,
            })
            .collect();
        observe(&rig.truth, &t, seed)
    };
    let c = volume_centre();
    let reference = Isometry3::translation(c.x, c.y, c.z);
    let seen0 = render(&reference, seed << 32)?;
    let q0: Vec<Vec<Option<Point3<f64>>>> = seen0.iter().map(|s| triangulate(cameras, s)).collect();
    // The target frame s: at the body's barycentre, parallel to the rig
    // at the reference pose; X = tmac_from_s.
    let body_centre = body.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / body.len() as f64;
    let body_from_s = Isometry3::translation(body_centre.x, body_centre.y, body_centre.z);
    let tmac_from_s = tmac_from_body * body_from_s;
    let tmac0 = tracker.measure_pose(&(reference * tmac_from_body.inverse()));
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(3000));
    let mut position = c;
    let mut sums = vec![Sums::default(); options.methods.len()];
    for i in 0..options.poses {
        report(
            progress,
            i as f32 / options.poses as f32,
            &format!(
                "§3.4 {targets} targets, pose {} of {}",
                i + 1,
                options.poses
            ),
        )?;
        position = loop {
            let p = position + STEP_MM * random_direction(&mut rng);
            if in_volume(&p) {
                break p;
            }
        };
        let (a, b, g) = (
            rng.random_range(-TILT_DEG..TILT_DEG),
            rng.random_range(-TILT_DEG..TILT_DEG),
            rng.random_range(-TILT_DEG..TILT_DEG),
        );
        let rig_from_body = Isometry3::from_parts(
            Translation3::from(position.coords),
            UnitQuaternion::from_euler_angles(a.to_radians(), b.to_radians(), g.to_radians()),
        );
        let seen = render(&rig_from_body, (seed << 32) + 1 + i as u64)?;
        let tmac_i = tracker.measure_pose(&(rig_from_body * tmac_from_body.inverse()));
        let tracker_motion = tmac_from_s.inverse() * tmac0.inverse() * tmac_i * tmac_from_s;
        let true_motion = (reference * body_from_s).inverse() * rig_from_body * body_from_s;
        for (method, sums) in options.methods.iter().zip(sums.iter_mut()) {
            let m = method_index(*method);
            let qi = triangulate(cameras, &seen[m]);
            let (from, to): (Vec<Point3<f64>>, Vec<Point3<f64>>) = q0[m]
                .iter()
                .zip(&qi)
                .filter_map(|(p, q)| Some((*p.as_ref()?, *q.as_ref()?)))
                .unzip();
            if from.len() < 3 || from.len() + 1 < body.len() {
                continue;
            }
            // A degenerate fit counts as a missed pose.
            let Ok(fit) = rigid_transform(&from, &to, None) else {
                continue;
            };
            // Relative motion of s from the reference, in the s0 frame
            // (s0 at the reference's triangulated barycentre).
            let s0 =
                from.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords) / from.len() as f64;
            let rig_from_s0 = Isometry3::translation(s0.x, s0.y, s0.z);
            let vision = rig_from_s0.inverse() * fit.a_from_b * rig_from_s0;
            for (reference, sums) in [
                (&tracker_motion, &mut sums.tracker),
                (&true_motion, &mut sums.truth),
            ] {
                let dt = vision.translation.vector - reference.translation.vector;
                let (rx, ry, rz) =
                    euler_deg_from_rotation(&(reference.rotation.inverse() * vision.rotation));
                for (s, e) in sums.iter_mut().zip([dt.x, dt.y, dt.z, rx, ry, rz]) {
                    *s += e * e;
                }
            }
            sums.count += 1;
        }
    }
    let rms = |s: &[f64; 6], n: usize| -> Option<[f64; 6]> {
        let r = s.map(|v| (v / n as f64).sqrt());
        (n > 0 && r.iter().all(|v| v.is_finite())).then_some(r)
    };
    Ok(options
        .methods
        .iter()
        .zip(&sums)
        .map(|(&method, s)| PoseRms {
            method,
            tracker: rms(&s.tracker, s.count),
            truth: rms(&s.truth, s.count),
            missed: options.poses - s.count,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_centred_with_distinct_targets() {
        for n in [4, 8, 18, 30] {
            let body = six_d_layout(n);
            assert_eq!(body.len(), n);
            let c = body.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
            // Symmetric panels: the barycentre is on the axis, mid-depth.
            assert!(c.z.abs() < 1e-12 && c.x.abs() < 1e-9, "{n}: {c}");
            for (i, p) in body.iter().enumerate() {
                assert!((p.coords.xy().norm() - 80.0).abs() < 1e-9);
                for q in &body[..i] {
                    assert!((p - q).norm() > 15.0, "{n}: {p} {q}");
                }
            }
        }
    }

    #[test]
    fn bad_options_are_refused() {
        let ok = SixDOptions::default();
        assert!(check(&ok).is_ok());
        for bad in [
            SixDOptions {
                poses: 0,
                ..ok.clone()
            },
            SixDOptions {
                methods: vec![],
                ..ok.clone()
            },
            SixDOptions {
                target_counts: vec![],
                ..ok.clone()
            },
            SixDOptions {
                target_counts: vec![5],
                ..ok.clone()
            },
            SixDOptions {
                target_counts: vec![2],
                ..ok.clone()
            },
            SixDOptions {
                target_counts: vec![32],
                ..ok.clone()
            },
        ] {
            assert!(
                matches!(check(&bad), Err(SeedExperimentError::BadOption { .. })),
                "{bad:?}"
            );
        }
    }
}
