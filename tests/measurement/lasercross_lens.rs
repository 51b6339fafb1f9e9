//! The laser-cross chain through real lenses (issue 15): rigs whose oblique
//! cameras have lens distortion (k1 up to ±0.01), rendered with curved
//! stripes (the exact image of each straight screen line), measured with
//! the lines fitted in the distorted image (before) and in the ideal image
//! (after), against the true deviation; and the reported σ against the
//! real scatter.

use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::lasercross::chain::{
    deviation_from_found, find_crosses, ideal_cross_of, ChainOptions,
};
use poselab::pipeline::lasercross::image_from_screen::ImageCross;
use poselab::pipeline::lasercross::image_from_screen::{ImageFromScreen, LensDistortion};
use poselab::pipeline::lasercross::inverse::{measure_deviation, CrossNoise, InverseOptions};
use poselab::pipeline::lasercross::rig::LaserCrossRig;
use poselab::pipeline::lasercross::ScreenId;
use poselab::pipeline::stripe::undistorted_cross::UndistortedCross;
use poselab::sim::lasercross_images::{render_rig_images, true_deviation, CrossLook};
use poselab::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The default 2448x2048, 20 px/mm rig with oblique cameras (perspective
/// gradients 0.6–1.0e-3 /mm, ~20–30° off the screen normal, and a little
/// shear) and lenses with k1 = −0.01, +0.008, −0.006 (plus tangential
/// terms): a camera model the rig file describes, truth = belief.
pub fn distorted_rig() -> VirtualLaserCrossRig {
    let mut config = LaserCrossRig::default_rig();
    let lenses = [
        LensDistortion {
            k1: -0.01,
            k2: 0.002,
            p1: 2e-4,
            p2: -1e-4,
            k3: 0.0,
        },
        LensDistortion {
            k1: 0.008,
            k2: 0.0,
            p1: -1.5e-4,
            p2: 1e-4,
            k3: 0.0,
        },
        LensDistortion {
            k1: -0.006,
            k2: -0.001,
            p1: 1e-4,
            p2: 2e-4,
            k3: 0.0,
        },
    ];
    let homographies = [
        [[18.0, 0.4, 1224.0], [-0.3, 20.0, 1024.0], [8e-4, 2e-4, 1.0]],
        [
            [20.0, -0.5, 1224.0],
            [0.2, 17.5, 1024.0],
            [-1e-4, 1e-3, 1.0],
        ],
        [
            [19.0, 0.3, 1224.0],
            [0.4, 18.5, 1024.0],
            [-6e-4, -6e-4, 1.0],
        ],
    ];
    let mut errors = RigErrors::none();
    for i in 0..3 {
        let camera: &mut ImageFromScreen = &mut config.screens[i].image_from_screen;
        camera.homography = homographies[i];
        camera.distortion = lenses[i];
        errors.distortion[i] = lenses[i];
    }
    VirtualLaserCrossRig::new(config, &errors, CrossNoise::default(), 1).unwrap()
}

/// Errors of one measured deviation: (translation µm, rotation ″,
/// error/σ), three components each.
struct PoseErrors {
    t_um: [f64; 3],
    r_as: [f64; 3],
    z: [f64; 6],
    fits: bool,
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// A varied pose set: translations up to ±20 mm, rotations up to ±3°.
fn poses(n: usize, seed: u64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let t = Vector3::from_fn(|_, _| rng.random_range(-20.0..20.0));
            let r = Vector3::from_fn(|_, _| rng.random_range(-3.0..3.0));
            (t, r)
        })
        .collect()
}

fn errors_of(
    d: &poselab::pipeline::lasercross::inverse::PoseDeviation,
    truth: ([f64; 3], [f64; 3]),
) -> PoseErrors {
    let t_um = [0, 1, 2].map(|k| (d.translation_mm[k] - truth.0[k]) * 1e3);
    let r_as = [0, 1, 2].map(|k| (d.rotation_deg[k] - truth.1[k]) * 3600.0);
    let mut z = [0.0; 6];
    for k in 0..3 {
        z[k] = t_um[k] / (d.translation_sigma_mm[k] * 1e3);
        z[k + 3] = r_as[k] / (d.rotation_sigma_deg[k] * 3600.0);
    }
    PoseErrors {
        t_um,
        r_as,
        z,
        fits: d.model_fit.ok,
    }
}

struct Summary {
    /// Poses whose χ² test says the model fits.
    fits: usize,
    t_rms_um: f64,
    r_rms_as: f64,
    t_max_um: f64,
    r_max_as: f64,
    z_rms: f64,
}

fn summary(e: &[PoseErrors]) -> Summary {
    let t: Vec<f64> = e.iter().flat_map(|p| p.t_um).collect();
    let r: Vec<f64> = e.iter().flat_map(|p| p.r_as).collect();
    let z: Vec<f64> = e.iter().flat_map(|p| p.z).collect();
    Summary {
        fits: e.iter().filter(|p| p.fits).count(),
        t_rms_um: rms(&t),
        r_rms_as: rms(&r),
        t_max_um: t.iter().fold(0.0f64, |m, x| m.max(x.abs())),
        r_max_as: r.iter().fold(0.0f64, |m, x| m.max(x.abs())),
        z_rms: rms(&z),
    }
}

/// Before (straight lines fitted in the distorted image, centre and
/// tangents through the lens model at fixed σ, the old chain) and after
/// (lines fitted in the ideal image, σ from the fits) on `n` pose pairs.
fn before_and_after(
    look: &CrossLook,
    n: usize,
    seed: u64,
) -> (Summary, Summary, Summary, CrossScatter) {
    let sim = distorted_rig();
    let options = ChainOptions::default();
    let reference_pose = pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros());
    let reference = render_rig_images(&sim, &reference_pose, look, seed).unwrap();
    let found0 = find_crosses(reference.images.each_ref(), &options).unwrap();
    let (mut before, mut after, mut blind) = (Vec::new(), Vec::new(), Vec::new());
    // A rig file that forgot the lenses: the chain's χ² must flag it.
    let mut lens_free = sim.nominal.clone();
    for screen in &mut lens_free.screens {
        screen.image_from_screen.distortion = LensDistortion::default();
    }
    let mut scatter = CrossScatter::default();
    for (k, (t, r)) in poses(n, seed).into_iter().enumerate() {
        let pose = pose_from_xyz_abc(t, r);
        let current = render_rig_images(&sim, &pose, look, seed + 1 + k as u64).unwrap();
        let found1 = find_crosses(current.images.each_ref(), &options).unwrap();
        for id in ScreenId::ALL {
            let i = id.index();
            let ideal = ideal_cross_of(&sim.nominal, id, &found1.results[i], &options).unwrap();
            scatter.add(&ideal, &current.ideal_truth[i]);
        }
        let truth = true_deviation(&reference_pose, &pose);
        let old = measure_deviation(
            &sim.nominal,
            &found0.image_crosses().map(Some),
            &found1.image_crosses().map(Some),
            &CrossNoise::default(),
            &InverseOptions::default(),
        )
        .unwrap();
        before.push(errors_of(&old, truth));
        let new = deviation_from_found(&sim.nominal, &found0, &found1, &options).unwrap();
        after.push(errors_of(&new.deviation, truth));
        let wrong = deviation_from_found(&lens_free, &found0, &found1, &options).unwrap();
        blind.push(errors_of(&wrong.deviation, truth));
    }
    (summary(&before), summary(&after), summary(&blind), scatter)
}

/// Cross-level errors against the ideal truth and the reported sigmas
/// (centre x, y in px, tilt in deg).
#[derive(Default)]
struct CrossScatter {
    center_err: Vec<f64>,
    center_sigma: Vec<f64>,
    tilt_err: Vec<f64>,
    tilt_sigma: Vec<f64>,
}

impl CrossScatter {
    fn add(&mut self, c: &UndistortedCross, truth: &ImageCross) {
        let g = &c.geometry;
        self.center_err.push(g.center_x_px - truth.center_px[0]);
        self.center_err.push(g.center_y_px - truth.center_px[1]);
        self.center_sigma.push(g.sigma_center_x_px);
        self.center_sigma.push(g.sigma_center_y_px);
        self.tilt_err
            .push(g.tilt_deg - 0.5 * (truth.h_angle_deg + truth.v_angle_deg));
        self.tilt_sigma.push(g.sigma_tilt_deg);
    }

    /// RMS error / RMS sigma of the centre and of the tilt.
    fn ratios(&self) -> (f64, f64) {
        (
            rms(&self.center_err) / rms(&self.center_sigma),
            rms(&self.tilt_err) / rms(&self.tilt_sigma),
        )
    }
}

fn print(name: &str, s: &Summary) {
    println!(
        "{name}: translation {:.3} µm RMS (max {:.3}), rotation {:.3}″ RMS (max {:.3}), RMS(error/σ) {:.2}",
        s.t_rms_um, s.t_max_um, s.r_rms_as, s.r_max_as, s.z_rms
    );
}

/// The looks of the issue: speckled (the default: 8-bit, saturated, 5 %
/// speckle, noise 2), saturated without speckle (peak 600 on 8 bits, noise
/// 2) and noise-free (8-bit, saturated: quantisation only).
fn looks() -> [(&'static str, CrossLook); 3] {
    [
        ("speckled", CrossLook::default()),
        (
            "saturated",
            CrossLook {
                peak_gray: 600.0,
                speckle_contrast: 0.0,
                ..CrossLook::default()
            },
        ),
        (
            "noise-free",
            CrossLook {
                speckle_contrast: 0.0,
                noise_gray: 0.0,
                ..CrossLook::default()
            },
        ),
    ]
}

#[test]
fn a_distorted_rig_measures_within_a_micrometre_and_an_arc_second() {
    for (name, look) in looks() {
        let n = 8;
        let (before, after, blind, scatter) = before_and_after(&look, n, 40);
        print(&format!("{name}, before"), &before);
        print(&format!("{name}, after"), &after);
        print(&format!("{name}, rig without its lenses"), &blind);
        println!(
            "{name}: model fits (χ² test) on {} of {n} poses, {} of {n} without the lenses",
            after.fits, blind.fits
        );
        // With honest sigmas the 99.9 % test passes nearly always; a rig
        // file without its lenses is flagged on most poses (the pose fit
        // absorbs much of a smooth model error into the six parameters, so
        // not on every one: 5–6 of 8 here).
        assert!(after.fits + 1 >= n, "{name}: {} of {n}", after.fits);
        assert!(
            2 * blind.fits < n,
            "{name}: a lens-free rig fits {} poses",
            blind.fits
        );
        let (rc, rt) = scatter.ratios();
        println!(
            "{name}: cross RMS error / RMS sigma: centre {rc:.2}, tilt {rt:.2} ({} crosses)",
            scatter.tilt_err.len()
        );
        // The sigma tracks the real scatter of the crosses (24 crosses, 48
        // centre coordinates: the ratios themselves scatter by ~10–15 %).
        assert!(
            (0.6..=1.45).contains(&rc) && (0.6..=1.45).contains(&rt),
            "{name}: centre {rc:.2}, tilt {rt:.2}"
        );
        assert!(
            after.t_rms_um <= 1.0 && after.r_rms_as <= 1.0,
            "{name}: {:.3} µm, {:.3}″",
            after.t_rms_um,
            after.r_rms_as
        );
        assert!(
            (0.5..=2.0).contains(&after.z_rms),
            "{name}: RMS(error/σ) {:.2}",
            after.z_rms
        );
    }
}
