//! Pose repeatability RP, RPa, RPb, RPc of ISO 9283:1998 §7.2.2.
//!
//! # Model
//!
//! A robot is sent n times (cycles j = 1..n) to the same commanded pose; the
//! measuring system reports the attained positions (x_j, y_j, z_j) and ZYX
//! angles (a_j, b_j, c_j). Repeatability is the closeness of agreement
//! among the attained poses, independent of where they are relative to the
//! command (that is accuracy, see [`super::accuracy`]).
//!
//! # Equations (ISO 9283:1998 §7.2.2 "pose repeatability"; FORMATS.md)
//!
//! - barycentre: x̄ = (1/n) Σ x_j, likewise ȳ, z̄;
//! - l_j = √((x_j − x̄)² + (y_j − ȳ)² + (z_j − z̄)²);
//! - l̄ = (1/n) Σ l_j,  S_l = √(Σ (l_j − l̄)² / (n − 1));
//! - **RP = l̄ + 3 S_l** (a radius, mm);
//! - S_a = √(Σ (a_j − ā)² / (n − 1)), **RPa = ±3 S_a**, likewise b, c.
//!
//! # Angle means without wrap-around trouble
//!
//! A tool pointing down has a ≈ ±180°: a naive mean of 179.99° and
//! −179.99° is 0°, and the "spread" is 180°. Here each angle is first
//! unwrapped into the 360° window centred on the *circular* mean
//! atan2(Σ sin a_j, Σ cos a_j), then averaged arithmetically. For any
//! scatter narrower than ±90° (every real robot) this is exactly the
//! arithmetic mean of the unwrapped angles, which is what ISO 9283 means;
//! wider spreads are refused ([`Iso9283Error::AngleSpread`]) because they
//! signal a gimbal lock (b = ±90°, where a and c are not separately
//! defined) or mixed-up columns, not a repeatability. The reported mean is
//! wrapped to (−180°, 180°].
//!
//! # The seed's alternative (clearly not ISO 9283)
//!
//! Seed 000 describes its RPl as "the radius of the sphere containing all
//! measured points with a 95 % confidence level". That is a different
//! quantity: under an isotropic Gaussian scatter with σ per axis, l/σ
//! follows a χ distribution with 3 degrees of freedom, so the sphere holding
//! 95 % of attained positions has radius r95 = σ √χ²₃(0.95) = 2.7955 σ,
//! while ISO's RP = l̄ + 3 S_l → (2√(2/π) + 3√(3 − 8/π)) σ = 3.6160 σ.
//! [`PointRepeatability::sphere95_mm`] estimates σ̂² = Σ l_j² / (3 (n − 1))
//! (three axes, each losing one degree of freedom to the barycentre) and
//! reports σ̂ √χ²₃(0.95); [`PointRepeatability::dispersion95_abc_deg`] is
//! the matching ±1.96 S per angle. Both are labelled "seed 000, 95 %" and
//! never substituted for RP.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{check_samples, unwrap_about_deg, wrap_deg, Attained, Iso9283Error, PointSamples};

/// χ²₃(0.95): the 95 % quantile of the chi-square distribution with three
/// degrees of freedom.
pub const CHI2_3DOF_95: f64 = 7.814_727_903_251_178;

/// The two-sided 95 % quantile of the standard normal distribution.
pub const NORMAL_95_TWO_SIDED: f64 = 1.959_963_984_540_054;

/// One attained pose relative to the point's barycentre and mean angles
/// (the data of the scatter and drift charts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Deviation {
    /// Cycle number.
    pub cycle: u32,
    /// Attained position minus barycentre (mm).
    pub position_mm: Vector3<f64>,
    /// l_j: distance from the barycentre (mm).
    pub l_mm: f64,
    /// Attained angles minus mean angles, unwrapped (deg).
    pub abc_deg: Vector3<f64>,
}

/// The ISO 9283 repeatability of one pose point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRepeatability {
    /// The point's label ("P1").
    pub point: String,
    /// Number of attained poses (cycles).
    pub n: usize,
    /// Barycentre x̄, ȳ, z̄ of the attained positions (mm).
    pub barycenter_mm: Vector3<f64>,
    /// Mean attained angles ā, b̄, c̄ (deg, each in (−180, 180]).
    pub mean_abc_deg: Vector3<f64>,
    /// l̄: mean distance from the barycentre (mm).
    pub l_mean_mm: f64,
    /// S_l: standard deviation of the distances l_j (mm).
    pub s_l_mm: f64,
    /// RP = l̄ + 3 S_l (mm).
    pub rp_mm: f64,
    /// S_a, S_b, S_c: standard deviations of the angles (deg).
    pub s_abc_deg: Vector3<f64>,
    /// RPa, RPb, RPc = 3 S_a, 3 S_b, 3 S_c (deg; the ISO value is ±this).
    pub rp_abc_deg: Vector3<f64>,
    /// Seed 000's alternative, NOT ISO 9283: radius (mm) of the sphere that
    /// holds 95 % of attained positions, assuming isotropic Gaussian scatter.
    pub sphere95_mm: f64,
    /// Seed 000's alternative, NOT ISO 9283: ±1.96 S per angle (deg), the
    /// interval holding 95 % of attained angles under Gaussian scatter.
    pub dispersion95_abc_deg: Vector3<f64>,
    /// Every attained pose relative to the barycentre, in input order.
    pub deviations: Vec<Deviation>,
}

/// The repeatability of every point of a test, and the largest RP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepeatabilityReport {
    /// Per point, in input order.
    pub points: Vec<PointRepeatability>,
    /// The largest RP over the points (mm), the robot's stated value.
    pub rp_max_mm: f64,
}

/// The arithmetic mean of angles (deg) after unwrapping them about their
/// circular mean; returns the unwrapped angles and their mean (unwrapped).
fn unwrapped_angles(
    point: &str,
    axis: &'static str,
    angles_deg: &[f64],
) -> Result<(Vec<f64>, f64), Iso9283Error> {
    let (sin_sum, cos_sum) = angles_deg.iter().fold((0.0, 0.0), |(s, c), a| {
        let r = a.to_radians();
        (s + r.sin(), c + r.cos())
    });
    let spread = || Iso9283Error::AngleSpread {
        point: point.to_string(),
        axis,
    };
    // A resultant much shorter than n means the angles point everywhere.
    if sin_sum.hypot(cos_sum) < 0.5 * angles_deg.len() as f64 {
        return Err(spread());
    }
    let circular_deg = sin_sum.atan2(cos_sum).to_degrees();
    let unwrapped: Vec<f64> = angles_deg
        .iter()
        .map(|a| unwrap_about_deg(*a, circular_deg))
        .collect();
    if unwrapped.iter().any(|a| (a - circular_deg).abs() > 90.0) {
        return Err(spread());
    }
    let mean = unwrapped.iter().sum::<f64>() / unwrapped.len() as f64;
    Ok((unwrapped, mean))
}

/// Sample standard deviation (n − 1) of values about their mean.
fn sample_std(values: &[f64], mean: f64) -> f64 {
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    (ss / (values.len() as f64 - 1.0)).sqrt()
}

/// The ISO 9283 repeatability of one point from its attained poses.
pub fn point_repeatability(
    point: &str,
    samples: &[Attained],
) -> Result<PointRepeatability, Iso9283Error> {
    let n = samples.len();
    if n < 2 {
        return Err(Iso9283Error::TooFewCycles {
            point: point.to_string(),
            n,
        });
    }
    check_samples(point, samples)?;
    let nf = n as f64;
    let barycenter_mm = samples
        .iter()
        .fold(Vector3::zeros(), |acc, s| acc + s.position_mm)
        / nf;
    let l: Vec<f64> = samples
        .iter()
        .map(|s| (s.position_mm - barycenter_mm).norm())
        .collect();
    let l_mean_mm = l.iter().sum::<f64>() / nf;
    let s_l_mm = sample_std(&l, l_mean_mm);

    let mut unwrapped = [Vec::new(), Vec::new(), Vec::new()];
    let mut mean_unwrapped = Vector3::zeros();
    let mut s_abc_deg = Vector3::zeros();
    for (k, axis) in ["a", "b", "c"].into_iter().enumerate() {
        let angles: Vec<f64> = samples.iter().map(|s| s.abc_deg[k]).collect();
        let (u, mean) = unwrapped_angles(point, axis, &angles)?;
        s_abc_deg[k] = sample_std(&u, mean);
        mean_unwrapped[k] = mean;
        unwrapped[k] = u;
    }

    let deviations = samples
        .iter()
        .enumerate()
        .map(|(j, s)| Deviation {
            cycle: s.cycle,
            position_mm: s.position_mm - barycenter_mm,
            l_mm: l[j],
            abc_deg: Vector3::new(
                unwrapped[0][j] - mean_unwrapped.x,
                unwrapped[1][j] - mean_unwrapped.y,
                unwrapped[2][j] - mean_unwrapped.z,
            ),
        })
        .collect();

    let sum_l2: f64 = l.iter().map(|v| v * v).sum();
    let sigma_hat_mm = (sum_l2 / (3.0 * (nf - 1.0))).sqrt();
    Ok(PointRepeatability {
        point: point.to_string(),
        n,
        barycenter_mm,
        mean_abc_deg: mean_unwrapped.map(wrap_deg),
        l_mean_mm,
        s_l_mm,
        rp_mm: l_mean_mm + 3.0 * s_l_mm,
        s_abc_deg,
        rp_abc_deg: 3.0 * s_abc_deg,
        sphere95_mm: sigma_hat_mm * CHI2_3DOF_95.sqrt(),
        dispersion95_abc_deg: NORMAL_95_TWO_SIDED * s_abc_deg,
        deviations,
    })
}

/// The repeatability of every point; `rp_max_mm` is the largest RP.
pub fn repeatability(points: &[PointSamples]) -> Result<RepeatabilityReport, Iso9283Error> {
    if points.is_empty() {
        return Err(Iso9283Error::NoPoints);
    }
    let points = points
        .iter()
        .map(|p| point_repeatability(&p.point, &p.samples))
        .collect::<Result<Vec<_>, _>>()?;
    let rp_max_mm = points.iter().map(|p| p.rp_mm).fold(0.0, f64::max);
    Ok(RepeatabilityReport { points, rp_max_mm })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn attained(cycle: u32, p: [f64; 3], abc: [f64; 3]) -> Attained {
        Attained {
            cycle,
            position_mm: Vector3::from(p),
            abc_deg: Vector3::from(abc),
        }
    }

    /// An independent, deliberately plain transcription of ISO 9283 eq.
    /// 8–13: index loops, angles unwrapped about the *first* sample rather
    /// than the circular mean, no shared helpers.
    #[allow(clippy::needless_range_loop)]
    fn naive(samples: &[Attained]) -> (f64, f64, f64, [f64; 3], [f64; 3], [f64; 3]) {
        let n = samples.len();
        let mut bary = [0.0; 3];
        for k in 0..3 {
            let mut s = 0.0;
            for j in 0..n {
                s += samples[j].position_mm[k];
            }
            bary[k] = s / n as f64;
        }
        let mut l = vec![0.0; n];
        for j in 0..n {
            let mut s = 0.0;
            for k in 0..3 {
                let d = samples[j].position_mm[k] - bary[k];
                s += d * d;
            }
            l[j] = s.sqrt();
        }
        let l_mean = l.iter().sum::<f64>() / n as f64;
        let mut ss = 0.0;
        for j in 0..n {
            ss += (l[j] - l_mean).powi(2);
        }
        let s_l = (ss / (n as f64 - 1.0)).sqrt();
        let mut mean = [0.0; 3];
        let mut rp_angle = [0.0; 3];
        for k in 0..3 {
            let first = samples[0].abc_deg[k];
            let mut u = vec![0.0; n];
            for j in 0..n {
                let mut d = samples[j].abc_deg[k] - first;
                while d > 180.0 {
                    d -= 360.0;
                }
                while d <= -180.0 {
                    d += 360.0;
                }
                u[j] = first + d;
            }
            let m = u.iter().sum::<f64>() / n as f64;
            let mut ss = 0.0;
            for j in 0..n {
                ss += (u[j] - m).powi(2);
            }
            rp_angle[k] = 3.0 * (ss / (n as f64 - 1.0)).sqrt();
            let mut w = m;
            while w > 180.0 {
                w -= 360.0;
            }
            while w <= -180.0 {
                w += 360.0;
            }
            mean[k] = w;
        }
        (l_mean, s_l, l_mean + 3.0 * s_l, bary, mean, rp_angle)
    }

    fn close(a: f64, b: f64) -> bool {
        // 1e-12 relative for large values (barycentres of ~2000 mm carry
        // rounding of a few ulp ≈ 1e-13 mm), 1e-12 absolute for small ones.
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn statistics_equal_a_naive_implementation(
            seed in any::<u64>(),
            n in 2usize..60,
            centre in prop::array::uniform3(-2000.0f64..2000.0),
            abc in prop::array::uniform3(-180.0f64..180.0),
            sigma_mm in 1e-4f64..1.0,
            sigma_deg in 1e-5f64..1.0,
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let samples: Vec<Attained> = (0..n)
                .map(|j| {
                    let p = [0, 1, 2].map(|k| centre[k] + sigma_mm * rng.random_range(-3.0..3.0));
                    let a = [0, 1, 2].map(|k| wrap_deg(abc[k] + sigma_deg * rng.random_range(-3.0..3.0)));
                    attained(j as u32 + 1, p, a)
                })
                .collect();
            let got = point_repeatability("P1", &samples).unwrap();
            let (l_mean, s_l, rp, bary, mean, rp_angle) = naive(&samples);
            prop_assert!(close(got.l_mean_mm, l_mean), "l_mean {} vs {}", got.l_mean_mm, l_mean);
            prop_assert!(close(got.s_l_mm, s_l), "S_l {} vs {}", got.s_l_mm, s_l);
            prop_assert!(close(got.rp_mm, rp), "RP {} vs {}", got.rp_mm, rp);
            for k in 0..3 {
                prop_assert!(close(got.barycenter_mm[k], bary[k]));
                prop_assert!(close(got.rp_abc_deg[k], rp_angle[k]), "RP angle {k}: {} vs {}", got.rp_abc_deg[k], rp_angle[k]);
                // Means near ±180° may land on either side of the cut.
                prop_assert!(close(wrap_deg(got.mean_abc_deg[k] - mean[k]) + 1.0, 1.0),
                    "mean angle {k}: {} vs {}", got.mean_abc_deg[k], mean[k]);
            }
        }
    }

    #[test]
    fn hand_computed_example() {
        // Four positions at the corners of a 2x2 square around (10, 20, 30):
        // every l_j = √2, so l̄ = √2, S_l = 0, RP = √2.
        let s = [
            attained(1, [9.0, 19.0, 30.0], [0.0, 0.0, 0.0]),
            attained(2, [11.0, 19.0, 30.0], [0.0, 0.0, 2.0]),
            attained(3, [11.0, 21.0, 30.0], [0.0, 0.0, 0.0]),
            attained(4, [9.0, 21.0, 30.0], [0.0, 0.0, 2.0]),
        ];
        let r = point_repeatability("P1", &s).unwrap();
        assert_eq!(r.barycenter_mm, Vector3::new(10.0, 20.0, 30.0));
        assert!((r.rp_mm - 2f64.sqrt()).abs() < 1e-15, "{r:?}");
        // c = 0, 2, 0, 2: mean 1, S = √(4/3), RPc = 3 √(4/3).
        assert!((r.rp_abc_deg.z - 3.0 * (4.0f64 / 3.0).sqrt()).abs() < 1e-12);
        // Unwrapping about the circular mean costs an ulp or two.
        assert!((r.mean_abc_deg.z - 1.0).abs() < 1e-12, "{r:?}");
        assert_eq!(r.deviations[1].position_mm, Vector3::new(1.0, -1.0, 0.0));
    }

    #[test]
    fn angles_across_the_cut_at_180_degrees_do_not_wrap() {
        let s = [
            attained(1, [0.0; 3], [179.999, 0.0, -179.998]),
            attained(2, [1e-3, 0.0, 0.0], [-179.999, 0.0, 179.998]),
            attained(3, [0.0, 1e-3, 0.0], [180.0, 0.0, 180.0]),
        ];
        let r = point_repeatability("P1", &s).unwrap();
        assert!((r.mean_abc_deg.x - 180.0).abs() < 1e-9, "{r:?}");
        // a deviations −0.001, +0.001, 0 (unwrapped): S = 0.001.
        assert!((r.s_abc_deg.x - 1e-3).abs() < 1e-9, "{r:?}");
        assert!((r.s_abc_deg.z - 2e-3).abs() < 1e-9, "{r:?}");
        assert!(r.rp_abc_deg.x < 0.01);
    }

    #[test]
    fn gaussian_scatter_gives_the_chi_distribution_constants() {
        // Isotropic Gaussian, σ = 0.01 mm, n = 20 000: RP → 3.6160 σ and the
        // seed's sphere95 → 2.7955 σ. Standard error of RP at this n is
        // ≈ 0.015 σ (delta method, see the run test), so 5 % is generous.
        let sigma = 0.01;
        let normal = Normal::new(0.0, sigma).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let s: Vec<Attained> = (0..20_000)
            .map(|j| {
                let p = [0; 3].map(|_| 500.0 + normal.sample(&mut rng));
                attained(j + 1, p, [0.0; 3])
            })
            .collect();
        let r = point_repeatability("P1", &s).unwrap();
        assert!(
            (r.rp_mm / sigma - 3.6160).abs() < 0.05,
            "{}",
            r.rp_mm / sigma
        );
        assert!(
            (r.sphere95_mm / sigma - 2.7955).abs() < 0.03,
            "{}",
            r.sphere95_mm / sigma
        );
        let inside = r
            .deviations
            .iter()
            .filter(|d| d.l_mm <= r.sphere95_mm)
            .count();
        assert!((inside as f64 / 20_000.0 - 0.95).abs() < 0.006, "{inside}");
    }

    #[test]
    fn bad_input_is_refused_with_the_reason() {
        let one = [attained(1, [0.0; 3], [0.0; 3])];
        assert_eq!(
            point_repeatability("P2", &one),
            Err(Iso9283Error::TooFewCycles {
                point: "P2".into(),
                n: 1
            })
        );
        let nan = [
            attained(1, [0.0; 3], [0.0; 3]),
            attained(2, [0.0, f64::NAN, 0.0], [0.0; 3]),
        ];
        assert_eq!(
            point_repeatability("P1", &nan),
            Err(Iso9283Error::NotFinite {
                point: "P1".into(),
                cycle: 2,
                quantity: "y"
            })
        );
        let dup = [
            attained(3, [0.0; 3], [0.0; 3]),
            attained(3, [1.0; 3], [0.0; 3]),
        ];
        assert_eq!(
            point_repeatability("P1", &dup),
            Err(Iso9283Error::DuplicateCycle {
                point: "P1".into(),
                cycle: 3
            })
        );
        let spread = [
            attained(1, [0.0; 3], [0.0, 0.0, 0.0]),
            attained(2, [0.0; 3], [0.0, 0.0, 120.0]),
            attained(3, [0.0; 3], [0.0, 0.0, -120.0]),
        ];
        assert_eq!(
            point_repeatability("P1", &spread),
            Err(Iso9283Error::AngleSpread {
                point: "P1".into(),
                axis: "c"
            })
        );
        assert_eq!(repeatability(&[]), Err(Iso9283Error::NoPoints));
    }

    #[test]
    fn report_takes_the_largest_rp() {
        let pts: Vec<PointSamples> = [0.5, 2.0, 1.0]
            .iter()
            .enumerate()
            .map(|(i, d)| PointSamples {
                point: format!("P{}", i + 1),
                samples: vec![
                    attained(1, [0.0; 3], [0.0; 3]),
                    attained(2, [*d, 0.0, 0.0], [0.0; 3]),
                ],
            })
            .collect();
        let r = repeatability(&pts).unwrap();
        // Two points a distance d apart: l = d/2 each, S_l = 0, RP = d/2.
        assert_eq!(r.rp_max_mm, 1.0);
        assert_eq!(r.points[2].rp_mm, 0.5);
    }
}
