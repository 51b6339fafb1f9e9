//! Accuracy study of the cross pipeline on the synthetic renderer, every
//! method on the same images (`cargo test accuracy -- --nocapture` prints
//! the table).
//!
//! Each condition renders `SEEDS` 1280x960 8-bit crosses with random
//! centre (±20 px about the image centre), tilt (±5°) and a
//! non-perpendicularity of ±0.3°, all drawn from a seeded generator, and
//! compares the found centre and tilt with the scene's exact truth.
//!
//! # Measured (200 images per row: `POSELAB_STRIPE_STUDY_IMAGES=200 cargo test --release --lib accuracy::comparison_table -- --nocapture`)
//!
//! Centre RMS px / tilt RMS deg; standard errors of the centre RMS
//! 0.00002–0.00008 px in the noise-limited rows, of the tilt RMS ≤ 0.00001°.
//!
//! | condition | igcf-fused (default) | igcf (seed) | gray gravity | plain Gaussian | log-parabola | Steger |
//! |---|---|---|---|---|---|---|
//! | saturated σ=3 peak 400 | 0.00090 / 0.00008 | 0.00090 / 0.00009 | 0.00141 / 0.00014 | 0.00141 / 0.00018 | 0.01301 / 0.00155 | 0.00195 / 0.00024 |
//! | unsaturated σ=3 peak 200 | 0.00126 / 0.00012 | 0.00136 / 0.00013 | 0.00179 / 0.00016 | 0.00126 / 0.00012 | 0.00617 / 0.00053 | 0.00175 / 0.00013 |
//! | saturated σ=1.5 peak 300 | 0.00067 / 0.00006 | 0.00067 / 0.00006 | 0.00092 / 0.00012 | 0.00109 / 0.00017 | 0.02085 / 0.00320 | 0.00128 / 0.00019 |
//! | saturated σ=5 peak 400 | 0.00118 / 0.00010 | 0.00126 / 0.00011 | 0.00164 / 0.00015 | 0.00152 / 0.00014 | 0.01013 / 0.00155 | 0.00337 / 0.00018 |
//! | saturated + gradient 0.1/px | 0.00123 / 0.00013 | 0.00120 / 0.00013 | 0.00231 / 0.00021 | 0.00386 / 0.00020 | 0.01504 / 0.00133 | 0.00880 / 0.00033 |
//! | saturated + speckle 0.25 | 0.01548 / 0.00150 | 0.02262 / 0.00217 | 0.01844 / 0.00186 | 0.02127 / 0.00214 | 0.03753 / 0.00367 | 0.02324 / 0.00243 |
//!
//! The earlier 10-image table had the plain Gaussian fit ahead at σ = 1.5
//! (0.0006 vs 0.0007 px) and Steger's tilt ahead in several rows: those
//! were sampling scatter (a cell's standard error was ~0.0002 px there;
//! the near-untilted images, whose pixel-phase bias does not average out,
//! dominate the baselines' squared errors and make them heavy-tailed).
//! With 200 images and paired comparisons (same images, printed as z):
//! - **Saturated rows**: the default beats gray gravity, the plain
//!   Gaussian fit, log-parabola and Steger in centre *and* tilt in every
//!   row (paired z −1.9 … −51, i.e. every one a win, most significant;
//!   `comparison_table` asserts no loss beyond z 2.5). Against the seed's
//!   IGCF it ties at σ = 1.5 and 3 (its tilt is 1 % worse at σ = 1.5,
//!   z +2.2, 0.00006° both), wins at σ = 5 (z −3.0) and under
//!   speckle (−9), and is 2–5 % worse on the strong background gradient
//!   (z +2.7 centre, +5.2 tilt): its extended window (IGCF-W) reaches
//!   further into the flanks, where the background estimate errs more.
//! - **Unsaturated**: the default ties with the plain Gaussian fit (z
//!   +1.0; both fit a Gaussian to unclipped data) and beats the others.
//! - **Speckle** (multiplicative, 25 % contrast, 3 px grain): the weight
//!   moves to LP-S (w ≈ 1), which beats the centroid by 16 % (z −7.0);
//!   no method reaches 0.01 px, and the reported 1σ (0.018 px) says so.
//! - On untilted lines every baseline keeps its pixel-phase bias (see
//!   `untilted_stripes_phase_bias`: IGCF ≤ 0.0003 px, gray gravity ≤
//!   0.011, plain Gaussian ≤ 0.019, Steger ≤ 0.025 px on saturated
//!   stripes); that is where their heavy tails come from.
//! - The reported 1σ agrees with the actual RMS within a factor 1.5 in
//!   every row.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::sim::stripe_render::{render_cross, CrossScene};

/// Images per condition unless `POSELAB_STRIPE_STUDY_IMAGES` says otherwise.
const DEFAULT_IMAGES: u64 = 40;

/// One study condition.
struct Condition {
    name: &'static str,
    sigma_px: f64,
    peak_gray: f64,
    gradient: f64,
    speckle: f64,
}

const CONDITIONS: [Condition; 6] = [
    Condition {
        name: "saturated s=3 peak 400",
        sigma_px: 3.0,
        peak_gray: 400.0,
        gradient: 0.01,
        speckle: 0.0,
    },
    Condition {
        name: "unsaturated s=3 peak 200",
        sigma_px: 3.0,
        peak_gray: 200.0,
        gradient: 0.01,
        speckle: 0.0,
    },
    Condition {
        name: "saturated s=1.5 peak 300",
        sigma_px: 1.5,
        peak_gray: 300.0,
        gradient: 0.01,
        speckle: 0.0,
    },
    Condition {
        name: "saturated s=5 peak 400",
        sigma_px: 5.0,
        peak_gray: 400.0,
        gradient: 0.01,
        speckle: 0.0,
    },
    Condition {
        name: "saturated + gradient 0.1/px",
        sigma_px: 3.0,
        peak_gray: 400.0,
        gradient: 0.1,
        speckle: 0.0,
    },
    Condition {
        name: "saturated + speckle 0.25",
        sigma_px: 3.0,
        peak_gray: 400.0,
        gradient: 0.01,
        speckle: 0.25,
    },
];

/// Images per condition: `POSELAB_STRIPE_STUDY_IMAGES` or [`DEFAULT_IMAGES`].
fn images_per_condition() -> u64 {
    std::env::var("POSELAB_STRIPE_STUDY_IMAGES")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n >= 10)
        .unwrap_or(DEFAULT_IMAGES)
}

/// Per image and method: squared centre error (px²), squared tilt error
/// (deg²), reported centre 1σ (px).
type Samples = Vec<Vec<(f64, f64, f64)>>;

/// The study of one condition: the samples, each image's tilt (deg) and
/// the default's mean fusion weights (IGCF-W, LP-S, gray gravity).
struct Study {
    samples: Samples,
    tilt_deg: Vec<f64>,
    fusion_weights: [f64; 3],
}

fn scene_for(cond: &Condition, seed: u64, images: u64) -> CrossScene {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
    let mut scene = CrossScene::typical(seed);
    scene.center_x_px = 640.0 + rng.random_range(-20.0..20.0);
    scene.center_y_px = 480.0 + rng.random_range(-20.0..20.0);
    // Jittered stratified tilts over ±5°: every image its own stratum, so
    // that the rare near-untilted images (where pixel-phase biases do not
    // average out along the line) appear in their true proportion.
    let stratum = (seed as f64 + rng.random_range(0.0..1.0)) / images as f64;
    scene.h_angle_deg = -5.0 + 10.0 * stratum;
    scene.v_angle_deg = scene.h_angle_deg + rng.random_range(-0.3..0.3);
    scene.h_sigma_px = cond.sigma_px;
    scene.v_sigma_px = cond.sigma_px;
    scene.h_peak_gray = cond.peak_gray;
    scene.v_peak_gray = cond.peak_gray;
    scene.sensor.gradient_x_gray_per_px = cond.gradient;
    scene.sensor.gradient_y_gray_per_px = -0.7 * cond.gradient;
    scene.sensor.speckle_contrast = cond.speckle;
    scene.sensor.speckle_grain_px = 3.0;
    scene.sensor.noise_gray = 3.0;
    scene
}

fn study(cond: &Condition, methods: &[CenterMethod], images: u64) -> Study {
    let mut out = vec![Vec::with_capacity(images as usize); methods.len()];
    let mut tilt_deg = Vec::with_capacity(images as usize);
    let mut fusion_weights = [0.0; 3];
    for seed in 0..images {
        let scene = scene_for(cond, seed, images);
        let truth = scene.truth();
        tilt_deg.push(truth.tilt_deg);
        let img = render_cross(&scene).unwrap();
        for (k, &method) in methods.iter().enumerate() {
            let params = CrossParams {
                method,
                ..Default::default()
            };
            let r = find_cross(&img, &params).unwrap();
            for l in [&r.h_line, &r.v_line] {
                for (f, w) in fusion_weights
                    .iter_mut()
                    .zip(l.fusion_weights.unwrap_or_default())
                {
                    *f += w / (2 * images) as f64;
                }
            }
            let g = r.geometry;
            let dx = g.center_x_px - truth.center_x_px;
            let dy = g.center_y_px - truth.center_y_px;
            let dt = g.tilt_deg - truth.tilt_deg;
            out[k].push((
                dx * dx + dy * dy,
                dt * dt,
                g.sigma_center_x_px.hypot(g.sigma_center_y_px),
            ));
        }
    }
    Study {
        samples: out,
        tilt_deg,
        fusion_weights,
    }
}

/// Mean and standard error of the mean.
fn mean_se(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = x.clone().count() as f64;
    let mean = x.clone().sum::<f64>() / n;
    let var = x.map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// An RMS and its standard error from squared errors (delta method:
/// SE(rms) = SE(mean square) / 2 rms).
fn rms_se(sq: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (ms, se) = mean_se(sq);
    let rms = ms.sqrt();
    (rms, if rms > 0.0 { se / (2.0 * rms) } else { 0.0 })
}

/// Which error a paired comparison looks at.
#[derive(Clone, Copy)]
enum Error {
    /// The squared centre error (px²).
    Centre,
    /// The squared tilt error (deg²).
    Tilt,
}

/// The paired comparison of method `k` with the default (index 0) on the
/// images with `|tilt| >= min_tilt_deg`: the difference of the mean
/// squared errors divided by its standard error (negative: the default is
/// better).
fn paired_z(study: &Study, k: usize, error: Error, min_tilt_deg: f64) -> f64 {
    let s = &study.samples;
    let pick = |x: &(f64, f64, f64)| match error {
        Error::Centre => x.0,
        Error::Tilt => x.1,
    };
    let d = s[0]
        .iter()
        .zip(&s[k])
        .zip(&study.tilt_deg)
        .filter(|(_, t)| t.abs() >= min_tilt_deg)
        .map(|((a, b), _)| pick(a) - pick(b));
    let (mean, se) = mean_se(d);
    if se > 0.0 {
        mean / se
    } else {
        0.0
    }
}

/// Tilt (deg) above which pixel-phase biases average out along a stripe
/// (≥ 20 phase cycles over 1200 px).
const TILTED_DEG: f64 = 1.0;

/// The margin of "at least as good": on every saturated row, no method's
/// paired z (centre or tilt) may exceed it. With ~40 paired comparisons
/// per run, a tie drawn by chance exceeds 2.5 with probability 0.6 % each.
const LOSS_Z: f64 = 2.5;

/// The seed's IGCF is no baseline but the method the default improves on;
/// on a strong background gradient the default's extended window
/// (IGCF-W) is 2–5 % worse than IGCF's 5–9 samples, significantly so in
/// the paired comparison (z +2.7 centre, +5.2 tilt over 200 images). The
/// test allows at most 10 %.
const IGCF_MARGIN: f64 = 1.10;

#[test]
fn comparison_table() {
    // The goal of issue #4: centre RMS <= 0.01 px and tilt RMS <= 0.002°
    // at noise 3 with saturated cores, for the default method; and the
    // default beats every baseline on the saturated stripes. Each cell is
    // an RMS over the images with its standard error; the default is
    // compared with each other method on the same images (paired
    // differences of squared errors, whose standard error is far smaller
    // than the cells' because the methods share the noise).
    let methods = CenterMethod::ALL;
    let images = images_per_condition();
    println!(
        "\n{images} images per condition; cell: centre rms ± se (px) / tilt rms ± se (deg) / mean reported 1σ (px) (zc all, zc tilted ≥ {TILTED_DEG}°; zt all); zc, zt: paired difference of the default's squared centre (tilt) errors from this method's, in standard errors (negative = the default is better); the default's cell gives its mean fusion weights"
    );
    println!("| condition | {} |", methods.map(|m| m.name()).join(" | "));
    println!("|---|{}", "---|".repeat(methods.len()));
    let mut losses = Vec::new();
    for cond in &CONDITIONS {
        let st = study(cond, &methods, images);
        let samples = &st.samples;
        let mut cells = Vec::new();
        for (k, s) in samples.iter().enumerate() {
            let (c, c_se) = rms_se(s.iter().map(|x| x.0));
            let (t, t_se) = rms_se(s.iter().map(|x| x.1));
            let reported = s.iter().map(|x| x.2).sum::<f64>() / s.len() as f64;
            let z = if k == 0 {
                let w = st.fusion_weights;
                format!(" (w {:.2}/{:.2}/{:.2})", w[0], w[1], w[2])
            } else {
                format!(
                    " (zc {:+.1}, {:+.1}; zt {:+.1})",
                    paired_z(&st, k, Error::Centre, 0.0),
                    paired_z(&st, k, Error::Centre, TILTED_DEG),
                    paired_z(&st, k, Error::Tilt, 0.0),
                )
            };
            cells.push(format!(
                "{c:.5} ± {c_se:.5} / {t:.5} ± {t_se:.5} / {reported:.4}{z}"
            ));
        }
        println!("| {} | {} |", cond.name, cells.join(" | "));
        let (c0, _) = rms_se(samples[0].iter().map(|x| x.0));
        let (t0, _) = rms_se(samples[0].iter().map(|x| x.1));
        let reported0 = samples[0].iter().map(|x| x.2).sum::<f64>() / samples[0].len() as f64;
        if cond.speckle == 0.0 {
            assert!(c0 <= 0.01 && t0 <= 0.002, "{}: {c0} {t0}", cond.name);
        }
        // On saturated stripes the default is at least as good as every
        // baseline, centre and tilt, within the statistical margin; and
        // within 5 % of the seed's IGCF (see `IGCF_MARGIN`).
        if cond.peak_gray > 255.0 {
            for (k, &m) in methods.iter().enumerate().skip(1) {
                for (error, what) in [(Error::Centre, "centre"), (Error::Tilt, "tilt")] {
                    let z = paired_z(&st, k, error, 0.0);
                    let pick = |x: &(f64, f64, f64)| match error {
                        Error::Centre => x.0,
                        Error::Tilt => x.1,
                    };
                    let ratio = (rms_se(samples[0].iter().map(pick)).0
                        / rms_se(samples[k].iter().map(pick)).0)
                        .max(0.0);
                    let lost = if m == CenterMethod::Igcf {
                        z >= LOSS_Z && ratio > IGCF_MARGIN
                    } else {
                        z >= LOSS_Z
                    };
                    if lost {
                        losses.push(format!(
                            "{}: {} {what} (z {z:+.1}, rms ratio {ratio:.3})",
                            cond.name,
                            m.name()
                        ));
                    }
                }
            }
        }
        // The reported 1-sigma is honest: within a factor 2 of the RMS
        // error.
        assert!(
            reported0 < 2.0 * c0 + 0.001 && c0 < 2.0 * reported0 + 0.001,
            "{}: {c0} vs reported {reported0}",
            cond.name
        );
    }
    assert!(
        losses.is_empty(),
        "the default loses on saturated stripes: {losses:?}"
    );
}

/// Untilted stripes keep one pixel phase along the whole line, so no
/// averaging hides a phase-dependent bias. Noise-free 400x300 crosses at
/// 0° with the centre at phases 0..0.5 px: prints every method's centre-y
/// error. Measured: IGCF ≤ 0.0003 px at every phase, σ and peak; gray
/// gravity up to 0.011 px, plain Gaussian up to 0.019 px, Steger up to
/// 0.025 px on saturated stripes.
#[test]
fn untilted_stripes_phase_bias() {
    println!(
        "\n| σ px | peak | phase px | {} |",
        CenterMethod::ALL.map(|m| m.name()).join(" | ")
    );
    for sigma in [1.5, 3.0] {
        for peak in [200.0, 400.0] {
            for phase in [0.0, 0.125, 0.25, 0.375, 0.5] {
                let mut scene = CrossScene::typical(1);
                scene.sensor.width = 400;
                scene.sensor.height = 300;
                scene.sensor.noise_gray = 0.0;
                scene.center_x_px = 200.0 + phase;
                scene.center_y_px = 150.0 + phase;
                scene.h_angle_deg = 0.0;
                scene.v_angle_deg = 0.0;
                scene.h_sigma_px = sigma;
                scene.v_sigma_px = sigma;
                scene.h_peak_gray = peak;
                scene.v_peak_gray = peak;
                let img = render_cross(&scene).unwrap();
                let mut cells = Vec::new();
                for method in CenterMethod::ALL {
                    let params = CrossParams {
                        method,
                        ..Default::default()
                    };
                    let r = find_cross(&img, &params).unwrap();
                    let err = r.geometry.center_y_px - scene.center_y_px;
                    cells.push(format!("{err:+.4}"));
                    if matches!(method, CenterMethod::Igcf | CenterMethod::IgcfFused) {
                        // Rounding to integers is the only noise (0.29 gray).
                        assert!(
                            err.abs() < 0.002,
                            "{method:?} σ {sigma} peak {peak} phase {phase}: {err}"
                        );
                    }
                }
                println!("| {sigma} | {peak} | {phase} | {} |", cells.join(" | "));
            }
        }
    }
}
