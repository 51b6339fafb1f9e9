//! Seed 001 §3.3: 3D distance accuracy. Pairs of points 100 mm apart in a
//! random direction, both in the 400 mm measurement cube, each carrying an
//! end effector of 1–4 targets (12 mm circles facing the rig, on a 25 mm
//! circle whose barycentre is the tracker's SMR; one target sits on it).
//! Every target is rendered, located by each method and triangulated by
//! the calibrated rig; the distance between the two barycentres is
//! compared with the laser tracker's distance (σ 15 µm per reading, the
//! seed's measure) and with the true 100 mm (the vision system alone).
//! Per method and target count: the mean |error| and the standard
//! deviation of the error (mm).

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{
    barycentre, check_methods, in_volume, method_index, observe, random_direction, report,
    serialize_method, triangulate, volume_centre, CalibratedRig, Progress, SeedExperimentError,
    VOLUME_HALF_EDGE_MM,
};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::targets::Method;
use crate::sim::rig::stereo::{CircularTarget, LaserTracker};

/// The distance between the two points of a pair (mm, seed §3.3).
pub const PAIR_DISTANCE_MM: f64 = 100.0;

/// Radius of the circle the targets sit on around the SMR (mm).
const TARGET_CIRCLE_MM: f64 = 25.0;

/// The most targets per end effector (the seed's 4).
pub const MAX_TARGETS: usize = 4;

/// Options of the §3.3 experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceOptions {
    /// Number of point pairs (the seed: 100; at least 2).
    pub pairs: usize,
    /// Seed of the pair positions, the tracker and the sensor noise.
    pub seed: u64,
    /// The target methods to evaluate.
    pub methods: Vec<Method>,
    /// Targets per end effector, each in 1..=4, increasing.
    pub target_counts: Vec<usize>,
    /// Also measure point-line with the single-pass (unrefined) rig.
    pub single_pass_point_line: bool,
}

impl Default for DistanceOptions {
    fn default() -> Self {
        Self {
            pairs: 100,
            seed: 11,
            methods: Method::ALL.to_vec(),
            target_counts: vec![1, 2, 3, 4],
            single_pass_point_line: true,
        }
    }
}

/// Mean |e| and standard deviation of e over the measured pairs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean absolute error (mm).
    pub mean_abs_mm: f64,
    /// Sample standard deviation of the error (mm).
    pub std_mm: f64,
}

impl ErrorStats {
    /// The statistics of `errors`; `None` below two samples.
    pub fn of(errors: &[f64]) -> Option<Self> {
        if errors.len() < 2 {
            return None;
        }
        let n = errors.len() as f64;
        let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / n;
        let mean = errors.iter().sum::<f64>() / n;
        let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (mean_abs.is_finite() && std.is_finite()).then_some(Self {
            mean_abs_mm: mean_abs,
            std_mm: std,
        })
    }
}

/// One method and target count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DistanceCell {
    /// Targets per end effector.
    pub targets: usize,
    /// Against the tracker's distance (the seed's measure).
    pub tracker: Option<ErrorStats>,
    /// Against the true distance.
    pub truth: Option<ErrorStats>,
    /// Pairs the method could not measure (a target not found in a camera).
    pub missed: usize,
}

/// Which calibration a row's rig comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RigCalibration {
    /// With the iterative refinement.
    Refined,
    /// The single pass on raw ellipse centres.
    SinglePass,
}

/// One method's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistanceRow {
    /// The target method.
    #[serde(serialize_with = "serialize_method")]
    pub method: Method,
    /// The rig's calibration.
    pub rig: RigCalibration,
    /// One cell per target count, in the options' order.
    pub cells: Vec<DistanceCell>,
}

impl DistanceRow {
    /// The row's label in tables.
    pub fn label(&self) -> String {
        match self.rig {
            RigCalibration::Refined => self.method.name().to_string(),
            RigCalibration::SinglePass => format!("{}, single pass", self.method),
        }
    }
}

/// The §3.3 table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistanceReport {
    /// Pairs measured.
    pub pairs: usize,
    /// One row per method (refined rig), then the single-pass row if asked.
    pub rows: Vec<DistanceRow>,
}

impl DistanceReport {
    /// The refined rig's row of `method`.
    pub fn row(&self, method: Method) -> Option<&DistanceRow> {
        self.rows
            .iter()
            .find(|r| r.method == method && r.rig == RigCalibration::Refined)
    }
}

pub(crate) fn check(options: &DistanceOptions) -> Result<(), SeedExperimentError> {
    let bad = |name, reason: &str| {
        Err(SeedExperimentError::BadOption {
            name,
            reason: reason.into(),
        })
    };
    if options.pairs < 2 {
        return bad(
            "pairs",
            "at least 2 pairs are needed for a standard deviation",
        );
    }
    check_methods(&options.methods)?;
    let counts = &options.target_counts;
    if counts.is_empty()
        || counts.iter().any(|&n| !(1..=MAX_TARGETS).contains(&n))
        || counts.windows(2).any(|w| w[0] >= w[1])
    {
        return bad("target_counts", "must be increasing, each in 1..=4");
    }
    Ok(())
}

/// The end effector's targets with their barycentre at `smr`.
fn end_effector(smr: &Point3<f64>, n: usize) -> Vec<CircularTarget> {
    (0..n)
        .map(|k| {
            let angle = std::f64::consts::TAU * k as f64 / n as f64;
            let r = if n == 1 { 0.0 } else { TARGET_CIRCLE_MM };
            CircularTarget {
                centre_mm: smr + Vector3::new(r * angle.cos(), r * angle.sin(), 0.0),
                normal: -Vector3::z_axis(),
                radius_mm: 6.0,
            }
        })
        .collect()
}

/// Runs §3.3 with the calibrated `rig`. Progress runs over [0, 1].
pub fn distance_accuracy(
    rig: &CalibratedRig,
    options: &DistanceOptions,
    progress: &mut Progress<'_>,
) -> Result<DistanceReport, SeedExperimentError> {
    check(options)?;
    let seed = options.seed;
    let mut tracker = LaserTracker::at960(seed.wrapping_add(1000));
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(3000));
    // The rows: (method, rig); errors[row][count] against tracker, truth.
    let mut rows: Vec<(Method, RigCalibration, &[PosedCamera])> = options
        .methods
        .iter()
        .map(|&m| (m, RigCalibration::Refined, rig.refined.as_slice()))
        .collect();
    if options.single_pass_point_line {
        rows.push((
            Method::PointLine,
            RigCalibration::SinglePass,
            rig.single_pass.as_slice(),
        ));
    }
    let counts = &options.target_counts;
    let mut errors = vec![vec![(Vec::new(), Vec::new()); counts.len()]; rows.len()];
    let mut done = 0;
    while done < options.pairs {
        let h = VOLUME_HALF_EDGE_MM;
        let a = volume_centre()
            + Vector3::new(
                rng.random_range(-h..h),
                rng.random_range(-h..h),
                rng.random_range(-h..h),
            );
        let b = a + PAIR_DISTANCE_MM * random_direction(&mut rng);
        if !in_volume(&b) {
            continue;
        }
        report(
            progress,
            done as f32 / options.pairs as f32,
            &format!("§3.3 pair {} of {}", done + 1, options.pairs),
        )?;
        for (c, &n) in counts.iter().enumerate() {
            // Two render seeds per pair and count, fixed by their place so
            // that a subset of counts sees the same images.
            let render_seed = (seed << 32).wrapping_add(2 * (MAX_TARGETS * done + n) as u64);
            let seen_a = observe(&rig.truth, &end_effector(&a, n), render_seed)?;
            let seen_b = observe(&rig.truth, &end_effector(&b, n), render_seed + 1)?;
            let reference = (tracker.measure_point(&b) - tracker.measure_point(&a)).norm();
            for (row, &(method, _, cameras)) in rows.iter().enumerate() {
                let m = method_index(method);
                let pa = barycentre(&triangulate(cameras, &seen_a[m]));
                let pb = barycentre(&triangulate(cameras, &seen_b[m]));
                if let (Some(pa), Some(pb)) = (pa, pb) {
                    let d = (pb - pa).norm();
                    errors[row][c].0.push(d - reference);
                    errors[row][c].1.push(d - (b - a).norm());
                }
            }
        }
        done += 1;
    }
    report(progress, 1.0, "§3.3 done")?;
    Ok(DistanceReport {
        pairs: options.pairs,
        rows: rows
            .iter()
            .zip(&errors)
            .map(|(&(method, rig, _), per_count)| DistanceRow {
                method,
                rig,
                cells: counts
                    .iter()
                    .zip(per_count)
                    .map(|(&targets, (tracker, truth))| DistanceCell {
                        targets,
                        tracker: ErrorStats::of(tracker),
                        truth: ErrorStats::of(truth),
                        missed: options.pairs - tracker.len(),
                    })
                    .collect(),
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_errors() {
        let s = ErrorStats::of(&[-1.0, 1.0, 3.0]).unwrap();
        assert!((s.mean_abs_mm - 5.0 / 3.0).abs() < 1e-12);
        assert!((s.std_mm - 2.0).abs() < 1e-12);
        assert_eq!(ErrorStats::of(&[1.0]), None);
        assert_eq!(ErrorStats::of(&[f64::NAN, 1.0]), None);
    }

    #[test]
    fn end_effector_barycentre_is_the_smr() {
        let smr = Point3::new(1.0, 2.0, 3.0);
        for n in 1..=MAX_TARGETS {
            let t = end_effector(&smr, n);
            let c = t
                .iter()
                .fold(Vector3::zeros(), |a, t| a + t.centre_mm.coords)
                / n as f64;
            assert!((c - smr.coords).norm() < 1e-12, "{n}");
        }
    }

    #[test]
    fn bad_options_are_refused() {
        let ok = DistanceOptions::default();
        assert!(check(&ok).is_ok());
        for bad in [
            DistanceOptions {
                pairs: 1,
                ..ok.clone()
            },
            DistanceOptions {
                methods: vec![],
                ..ok.clone()
            },
            DistanceOptions {
                target_counts: vec![],
                ..ok.clone()
            },
            DistanceOptions {
                target_counts: vec![0, 1],
                ..ok.clone()
            },
            DistanceOptions {
                target_counts: vec![5],
                ..ok.clone()
            },
            DistanceOptions {
                target_counts: vec![2, 1],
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
