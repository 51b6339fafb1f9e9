//! Tests and accuracy studies of the inverse (`cargo test -- --nocapture`
//! prints the tables).

use super::*;
use crate::pipeline::geometry::pose::pose_from_xyz_abc;
use crate::pipeline::lasercross::forward::screen_crosses;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const ARCSEC_PER_RAD: f64 = 180.0 / std::f64::consts::PI * 3600.0;

/// Image crosses of a pose on a rig (noise-free).
fn image_crosses(rig: &LaserCrossRig, pose: &Isometry3<f64>) -> [Option<ImageCross>; 3] {
    let g = rig.geometry().unwrap();
    let crosses = screen_crosses(&g, pose).unwrap();
    ScreenId::ALL.map(|id| {
        Some(
            rig.screens[id.index()]
                .image_from_screen
                .image_cross_from_screen(id, &crosses[id.index()])
                .unwrap(),
        )
    })
}

fn noisy(
    crosses: &[Option<ImageCross>; 3],
    noise: &CrossNoise,
    rng: &mut ChaCha8Rng,
) -> [Option<ImageCross>; 3] {
    let c = Normal::new(0.0, noise.center_sigma_px).unwrap();
    let t = Normal::new(0.0, noise.tilt_sigma_deg).unwrap();
    crosses.map(|x| {
        x.map(|x| ImageCross {
            center_px: [
                x.center_px[0] + c.sample(rng),
                x.center_px[1] + c.sample(rng),
            ],
            h_angle_deg: x.h_angle_deg + t.sample(rng),
            v_angle_deg: x.v_angle_deg + t.sample(rng),
        })
    })
}

/// A random pose in a box |t| ≤ t_max mm, |angles| ≤ e_max deg whose
/// three crosses are on their screens (the calibration box itself, 70 mm
/// of travel = ±35 mm about nominal and ±5°, is larger than the screens
/// when both extremes combine: 35 mm + 300 mm · tan 5° > 51 mm).
fn random_pose(
    rig: &LaserCrossRig,
    t_max: f64,
    e_max: f64,
    rng: &mut ChaCha8Rng,
) -> (Vector3<f64>, Vector3<f64>) {
    let g = rig.geometry().unwrap();
    loop {
        let t = Vector3::from_fn(|_, _| rng.random_range(-t_max..t_max));
        let e = Vector3::from_fn(|_, _| rng.random_range(-e_max..e_max));
        let pose = pose_from_xyz_abc(t, e);
        let on_images = screen_crosses(&g, &pose).is_ok_and(|c| {
            ScreenId::ALL.iter().all(|&id| {
                rig.screens[id.index()]
                    .image_from_screen
                    .image_cross_from_screen(id, &c[id.index()])
                    .is_ok()
            })
        });
        if on_images {
            return (t, e);
        }
    }
}

/// The true deviation (mm, deg) between two poses given as (t, Euler deg).
fn true_deviation(
    p0: &(Vector3<f64>, Vector3<f64>),
    p1: &(Vector3<f64>, Vector3<f64>),
) -> Vector6<f64> {
    let v = |p: &(Vector3<f64>, Vector3<f64>)| {
        Vector6::new(
            p.0.x,
            p.0.y,
            p.0.z,
            p.1.x.to_radians(),
            p.1.y.to_radians(),
            p.1.z.to_radians(),
        )
    };
    deviation_params(&v(p0), &v(p1))
}

fn errors(d: &PoseDeviation, truth: &Vector6<f64>) -> (f64, f64) {
    let t = (0..3)
        .map(|k| (d.translation_mm[k] - truth[k]).abs())
        .fold(0.0, f64::max);
    let r = (0..3)
        .map(|k| (d.rotation_deg[k].to_radians() - truth[3 + k]).abs())
        .fold(0.0, f64::max);
    (t * 1000.0, r * ARCSEC_PER_RAD)
}

#[test]
fn noise_free_round_trip_is_exact_over_the_calibration_box() {
    // 500 random reference/current pairs (1000 poses) in the 70 mm / ±5°
    // box (where on the screens) plus the single-axis sweeps, on a rig with misaligned beams, tilted screens and a distorting
    // camera that the model knows: the exact model must invert to rounding
    // (goal: 1e-6 µm and 1e-6″).
    let mut rig = LaserCrossRig::default_rig();
    rig.beams[0].axis_tilt_deg = [0.05, -0.03];
    rig.beams[1].h_fan_roll_deg = 0.2;
    rig.beams[2].v_fan_roll_deg = -0.1;
    rig.screens[1].rotation_deg = [0.5, -0.3, 1.0];
    rig.screens[2].distance_mm = 280.0;
    rig.screens[0].image_from_screen.distortion.k1 = -0.05;
    rig.screens[0].image_from_screen.homography[2][0] = 1e-5;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut worst_t, mut worst_r) = (0.0f64, 0.0f64);
    let mut iterations = 0usize;
    for _ in 0..500 {
        let p0 = random_pose(&rig, 35.0, 5.0, &mut rng);
        let p1 = random_pose(&rig, 35.0, 5.0, &mut rng);
        let c0 = image_crosses(&rig, &pose_from_xyz_abc(p0.0, p0.1));
        let c1 = image_crosses(&rig, &pose_from_xyz_abc(p1.0, p1.1));
        let d = measure_deviation(
            &rig,
            &c0,
            &c1,
            &CrossNoise::default(),
            &InverseOptions::default(),
        )
        .unwrap();
        let (et, er) = errors(&d, &true_deviation(&p0, &p1));
        worst_t = worst_t.max(et);
        worst_r = worst_r.max(er);
        iterations = iterations.max(d.iterations[0].max(d.iterations[1]));
    }
    for axis in 0..6 {
        for step in 0..=14 {
            let mut t = Vector3::zeros();
            let mut e = Vector3::zeros();
            if axis < 3 {
                t[axis] = -35.0 + 5.0 * step as f64;
            } else {
                e[axis - 3] = -5.0 + step as f64 * 10.0 / 14.0;
            }
            let p0 = if axis < 3 {
                let mut t0 = Vector3::zeros();
                t0[axis] = -35.0;
                (t0, Vector3::zeros())
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let c0 = image_crosses(&rig, &pose_from_xyz_abc(p0.0, p0.1));
            let c1 = image_crosses(&rig, &pose_from_xyz_abc(t, e));
            let d = measure_deviation(
                &rig,
                &c0,
                &c1,
                &CrossNoise::default(),
                &InverseOptions::default(),
            )
            .unwrap();
            let (et, er) = errors(&d, &true_deviation(&p0, &(t, e)));
            worst_t = worst_t.max(et);
            worst_r = worst_r.max(er);
        }
    }
    println!("noise-free round trip, 1000 poses: max error {worst_t:.2e} µm, {worst_r:.2e}″, ≤ {iterations} iterations");
    assert!(worst_t < 1e-6, "translation error {worst_t} µm");
    assert!(worst_r < 1e-6, "rotation error {worst_r}″");
}

#[test]
fn first_order_truncation_error_is_printed() {
    // The corrected first-order formulas alone, noise-free, ideal rig. They
    // are exact for single-axis moves from nominal (first_order tests) and
    // wrong at second order otherwise: this is what the exact model closes.
    let rig = LaserCrossRig::default_rig();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    println!("first-order truncation error (reference at nominal / at a random pose):");
    println!("{:>28} {:>14} {:>14}", "box", "max |Δt| µm", "max |Δr| ″");
    for (name, t_max, e_max, random_reference) in [
        ("±1 mm, ±0.1°, nominal ref", 1.0, 0.1, false),
        ("±35 mm, ±5°, nominal ref", 35.0, 5.0, false),
        ("±35 mm, ±5°, random ref", 35.0, 5.0, true),
    ] {
        let (mut wt, mut wr) = (0.0f64, 0.0f64);
        for _ in 0..200 {
            let p0 = if random_reference {
                random_pose(&rig, t_max, e_max, &mut rng)
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let p1 = random_pose(&rig, t_max, e_max, &mut rng);
            let c0 = image_crosses(&rig, &pose_from_xyz_abc(p0.0, p0.1));
            let c1 = image_crosses(&rig, &pose_from_xyz_abc(p1.0, p1.1));
            let d = measure_deviation(
                &rig,
                &c0,
                &c1,
                &CrossNoise::default(),
                &InverseOptions::default(),
            )
            .unwrap();
            let truth = true_deviation(&p0, &p1);
            for k in 0..3 {
                wt = wt.max((d.first_order_translation_mm[k] - truth[k]).abs() * 1000.0);
                wr = wr.max(
                    (d.first_order_rotation_deg[k].to_radians() - truth[3 + k]).abs()
                        * ARCSEC_PER_RAD,
                );
            }
            let (et, er) = errors(&d, &truth);
            assert!(et < 1e-6 && er < 1e-6, "exact inverse {et} µm {er}″");
        }
        println!("{name:>28} {wt:>14.1} {wr:>14.1}");
        if t_max > 1.0 {
            // Second order in 35 mm × 5°: hundreds of µm at least.
            assert!(wt > 100.0, "first order looks too good: {wt} µm");
        }
    }
}

/// Monte Carlo spread of the deviation (µm, ″) and the mean reported sigma.
fn noise_study(
    rig: &LaserCrossRig,
    noise: &CrossNoise,
    trials: usize,
    seed: u64,
) -> ([f64; 6], [f64; 6]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p0 = pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros());
    let p1 = pose_from_xyz_abc(Vector3::new(10.0, -5.0, 3.0), Vector3::new(1.0, -0.5, 2.0));
    let c0 = image_crosses(rig, &p0);
    let c1 = image_crosses(rig, &p1);
    let exact = measure_deviation(rig, &c0, &c1, noise, &InverseOptions::default()).unwrap();
    let mut sum2 = [0.0; 6];
    let mut reported = [0.0; 6];
    for _ in 0..trials {
        let d = measure_deviation(
            rig,
            &noisy(&c0, noise, &mut rng),
            &noisy(&c1, noise, &mut rng),
            noise,
            &InverseOptions::default(),
        )
        .unwrap();
        for k in 0..3 {
            sum2[k] += ((d.translation_mm[k] - exact.translation_mm[k]) * 1000.0).powi(2);
            sum2[3 + k] += ((d.rotation_deg[k] - exact.rotation_deg[k]) * 3600.0).powi(2);
            reported[k] += d.translation_sigma_mm[k] * 1000.0 / trials as f64;
            reported[3 + k] += d.rotation_sigma_deg[k] * 3600.0 / trials as f64;
        }
    }
    (sum2.map(|s| (s / trials as f64).sqrt()), reported)
}

#[test]
fn noise_floor_at_the_default_geometry_is_below_one_micron_and_one_arcsecond() {
    // Default rig: l = 300 mm, 20 px/mm, cross noise 0.01 px / 0.002°.
    // 400 noisy pairs: the RMS error (about the noise-free result) must
    // match the reported sigma (the sample std of 400 draws has a relative
    // standard error of 1/sqrt(800) = 3.5 %, so 15 % is > 4 sigma) and be
    // ≤ 1 µm and ≤ 1″.
    let rig = LaserCrossRig::default_rig();
    let (spread, reported) = noise_study(&rig, &CrossNoise::default(), 400, 3);
    println!("noise floor at l = 300 mm, 20 px/mm, 0.01 px, 0.002° (1 sigma):");
    println!("  component      Monte Carlo   reported");
    for (k, name) in ["Δx µm", "Δy µm", "Δz µm", "Δα ″", "Δθ ″", "Δγ ″"]
        .iter()
        .enumerate()
    {
        println!("  {name:>9} {:>14.3} {:>10.3}", spread[k], reported[k]);
        assert!(
            (spread[k] / reported[k] - 1.0).abs() < 0.15,
            "{name}: {} vs {}",
            spread[k],
            reported[k]
        );
        // The reported sigma is exact to first order; the Monte Carlo
        // spread checks it. Goal: ≤ 1 µm and ≤ 1″.
        assert!(reported[k] <= 1.0, "{name}: {}", reported[k]);
    }
}

#[test]
fn noise_floor_scales_with_distance_and_pixel_noise() {
    // The reported (first-order) sigma, checked against Monte Carlo above;
    // here only printed and checked for the expected trends: translation
    // noise ∝ σ_px and nearly independent of l; angle noise ∝ σ_px / l
    // while the hit points dominate over the line tilts.
    println!("1-sigma noise floor vs geometry (worst component):");
    println!(
        "{:>8} {:>8} {:>9} {:>9} {:>9}",
        "l mm", "px/mm", "σ px", "Δt µm", "Δr ″"
    );
    let mut table = Vec::new();
    for &(l, scale) in &[
        (150.0, 20.0),
        (300.0, 20.0),
        (600.0, 20.0),
        (300.0, 10.0),
        (300.0, 5.0),
    ] {
        for &px in &[0.005, 0.01, 0.02, 0.05] {
            let rig = LaserCrossRig::ideal(l, scale);
            let noise = CrossNoise {
                center_sigma_px: px,
                tilt_sigma_deg: 0.002,
            };
            let c0 = image_crosses(&rig, &Isometry3::identity());
            let c1 = image_crosses(
                &rig,
                &pose_from_xyz_abc(Vector3::new(5.0, 5.0, 5.0), Vector3::new(1.0, 1.0, 1.0)),
            );
            let d = measure_deviation(&rig, &c0, &c1, &noise, &InverseOptions::default()).unwrap();
            let t = d.translation_sigma_mm.iter().cloned().fold(0.0, f64::max) * 1000.0;
            let r = d.rotation_sigma_deg.iter().cloned().fold(0.0, f64::max) * 3600.0;
            println!("{l:>8.0} {scale:>8.0} {px:>9.3} {t:>9.3} {r:>9.3}");
            if scale == 20.0 {
                table.push((l, px, t, r));
            }
        }
    }
    let at = |l: f64, px: f64| *table.iter().find(|e| e.0 == l && e.1 == px).unwrap();
    // Doubling σ_px doubles the translation noise (to within the small
    // share of the line tilts).
    let (a, b) = (at(300.0, 0.01), at(300.0, 0.02));
    assert!((b.2 / a.2 - 2.0).abs() < 0.1, "{a:?} {b:?}");
    // Doubling l nearly halves the angle noise.
    let (a, b) = (at(300.0, 0.01), at(600.0, 0.01));
    assert!(b.3 / a.3 < 0.6, "{a:?} {b:?}");
}

#[test]
fn redundant_pairs_agree_on_a_true_rig_and_disagree_on_a_wrong_one() {
    let truth = LaserCrossRig::default_rig();
    let p1 = pose_from_xyz_abc(Vector3::new(20.0, -10.0, 5.0), Vector3::new(2.0, 1.0, -3.0));
    let c0 = image_crosses(&truth, &Isometry3::identity());
    let c1 = image_crosses(&truth, &p1);
    let d = measure_deviation(
        &truth,
        &c0,
        &c1,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap();
    for r in &d.redundancy {
        assert!(r.difference_mm.abs() < 1e-9, "{r:?}");
    }
    // Believing l_x 1 mm short: the pairs no longer agree (the rotations
    // swing the hits by l·angle, mis-scaled by 1/300).
    let mut wrong = truth.clone();
    wrong.screens[0].distance_mm = 299.0;
    let d = measure_deviation(
        &wrong,
        &c0,
        &c1,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap();
    let worst = d
        .redundancy
        .iter()
        .map(|r| r.difference_mm.abs())
        .fold(0.0, f64::max);
    println!(
        "redundancy residual with l_x 1 mm wrong: {:.1} µm",
        worst * 1000.0
    );
    assert!(worst > 0.02, "{worst}");
}

#[test]
fn a_missing_cross_names_its_screen() {
    let rig = LaserCrossRig::default_rig();
    let c = image_crosses(&rig, &Isometry3::identity());
    let mut missing = c;
    missing[1] = None;
    let err = measure_deviation(
        &rig,
        &c,
        &missing,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        LaserCrossError::NoCross {
            screen: ScreenId::P
        }
    );
    assert!(err.to_string().contains("p (Y beam)"));
}

#[test]
fn a_cross_off_the_image_or_the_screen_names_its_screen() {
    let rig = LaserCrossRig::default_rig();
    let c = image_crosses(&rig, &Isometry3::identity());
    let mut off = c;
    off[2] = Some(ImageCross {
        center_px: [-3.0, 400.0],
        h_angle_deg: 0.0,
        v_angle_deg: 0.0,
    });
    let err = measure_deviation(
        &rig,
        &c,
        &off,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            LaserCrossError::CrossOffScreen {
                screen: ScreenId::Q,
                unit: "px",
                ..
            }
        ),
        "{err}"
    );
    // On the image but outside the screen's active area.
    let mut small = rig.clone();
    small.screens[0].half_extent_mm = [20.0, 20.0];
    let mut far = c;
    far[0] = Some(ImageCross {
        center_px: [639.5 + 300.0, 479.5],
        h_angle_deg: 0.0,
        v_angle_deg: 0.0,
    });
    let err = measure_deviation(
        &small,
        &c,
        &far,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            LaserCrossError::CrossOffScreen {
                screen: ScreenId::K,
                unit: "mm",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_pose_outside_the_range_is_refused() {
    let mut rig = LaserCrossRig::default_rig();
    let c0 = image_crosses(&rig, &Isometry3::identity());
    let c1 = image_crosses(
        &rig,
        &pose_from_xyz_abc(Vector3::zeros(), Vector3::new(0.0, 6.0, 0.0)),
    );
    rig.range.max_rotation_deg = 5.0;
    let err = measure_deviation(
        &rig,
        &c0,
        &c1,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, LaserCrossError::PoseOutOfRange(ref m) if m.contains("θ")),
        "{err}"
    );
}

#[test]
fn swapped_crosses_are_inconsistent_not_a_pose() {
    // Screen k's cross reported as screen p's (a wiring mistake) at a pose
    // where they differ: no pose explains it.
    let rig = LaserCrossRig::default_rig();
    let c0 = image_crosses(&rig, &Isometry3::identity());
    let c1 = image_crosses(
        &rig,
        &pose_from_xyz_abc(Vector3::new(0.0, 30.0, 0.0), Vector3::new(0.0, 0.0, 4.0)),
    );
    let swapped = [c1[1], c1[0], c1[2]];
    let err = measure_deviation(
        &rig,
        &c0,
        &swapped,
        &CrossNoise::default(),
        &InverseOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            LaserCrossError::Inconsistent { .. } | LaserCrossError::PoseOutOfRange(_)
        ),
        "{err}"
    );
}

#[test]
fn a_grazing_screen_is_a_singular_geometry_naming_the_screen() {
    // Screen q turned 40° and the Z beam tipped 9° the same way: 49° is
    // fine; the same beam on a screen turned until grazing is refused.
    let mut rig = LaserCrossRig::default_rig();
    rig.screens[2].rotation_deg = [0.0, 40.0, 0.0];
    let g = rig.geometry().unwrap();
    assert!(screen_crosses(&g, &Isometry3::identity()).is_ok());
    let mut g = g;
    g.screens[2].normal = Vector3::new(1.0, 0.0, 0.1).normalize();
    let w = [0, 1, 2].map(|_| WeightedCross::isotropic(ScreenCross::ZERO, 1e-3, 1e-4));
    let err = solve_pose_from_crosses(&g, &w, &InverseOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            LaserCrossError::GrazingBeam {
                screen: ScreenId::Q,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn the_condition_number_flags_rank_deficiency() {
    let full = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1e3, 1.0, 1.0]);
    assert!(
        equilibrated_condition(&full) < 10.0,
        "column scaling removes units"
    );
    let deficient = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
    assert!(equilibrated_condition(&deficient) > 1e12);
}
