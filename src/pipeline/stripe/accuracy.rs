//! Accuracy study of the cross pipeline on the synthetic renderer, every
//! method on the same images (`cargo test accuracy -- --nocapture` prints
//! the table).
//!
//! Each condition renders `SEEDS` 1280x960 8-bit crosses with random
//! centre (±20 px about the image centre), tilt (±5°) and a
//! non-perpendicularity of ±0.3°, all drawn from a seeded generator, and
//! compares the found centre and tilt with the scene's exact truth.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::sim::stripe_render::{render_cross, CrossScene};

const SEEDS: u64 = 10;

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

/// (centre rms px, tilt rms deg, mean reported centre sigma px) per method.
type Row = Vec<(f64, f64, f64)>;

fn scene_for(cond: &Condition, seed: u64) -> CrossScene {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
    let mut scene = CrossScene::typical(seed);
    scene.center_x_px = 640.0 + rng.random_range(-20.0..20.0);
    scene.center_y_px = 480.0 + rng.random_range(-20.0..20.0);
    scene.h_angle_deg = rng.random_range(-5.0..5.0);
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

fn study(cond: &Condition, methods: &[CenterMethod]) -> Row {
    let mut acc = vec![(0.0, 0.0, 0.0); methods.len()];
    for seed in 0..SEEDS {
        let scene = scene_for(cond, seed);
        let truth = scene.truth();
        let img = render_cross(&scene).unwrap();
        for (k, &method) in methods.iter().enumerate() {
            let params = CrossParams {
                method,
                ..Default::default()
            };
            let r = find_cross(&img, &params).unwrap();
            let g = r.geometry;
            let dx = g.center_x_px - truth.center_x_px;
            let dy = g.center_y_px - truth.center_y_px;
            let dt = g.tilt_deg - truth.tilt_deg;
            acc[k].0 += dx * dx + dy * dy;
            acc[k].1 += dt * dt;
            acc[k].2 += g.sigma_center_x_px.hypot(g.sigma_center_y_px);
        }
    }
    let n = SEEDS as f64;
    acc.iter()
        .map(|a| ((a.0 / n).sqrt(), (a.1 / n).sqrt(), a.2 / n))
        .collect()
}

#[test]
fn comparison_table() {
    // The goal of issue #4: centre RMS <= 0.01 px and tilt RMS <= 0.002° at
    // noise 3 with saturated cores, for the default method; and the default
    // beats every baseline on the saturated stripe. With 10 images of
    // ~2100 sections each, the RMS values themselves scatter by about
    // 1/sqrt(2·10) = 22 % relative, so the comparison asserts a margin of
    // 10 % only where the table shows a clear gap (saturated σ = 3 and 5,
    // background gradient) and "not worse than the best baseline + 25 %"
    // elsewhere.
    let methods = CenterMethod::ALL;
    let clear_gap = [
        "saturated s=3 peak 400",
        "saturated s=5 peak 400",
        "saturated + gradient 0.1/px",
    ];
    println!(
        "\n| condition (noise 3 gray, 8 bit) | {} |",
        methods
            .map(|m| format!("{} centre px / tilt deg / reported 1σ px", m.name()))
            .join(" | ")
    );
    println!("|---|{}", "---|".repeat(methods.len()));
    for cond in &CONDITIONS {
        let row = study(cond, &methods);
        let cells: Vec<String> = row
            .iter()
            .map(|(c, t, s)| format!("{c:.4} / {t:.5} / {s:.4}"))
            .collect();
        println!("| {} | {} |", cond.name, cells.join(" | "));
        let default = row[0];
        if cond.speckle == 0.0 {
            assert!(
                default.0 <= 0.01 && default.1 <= 0.002,
                "{}: {default:?}",
                cond.name
            );
        }
        let best_baseline = row[2..].iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        if clear_gap.contains(&cond.name) {
            assert!(default.0 < 0.9 * best_baseline, "{}: {row:?}", cond.name);
        } else {
            assert!(default.0 <= 1.25 * best_baseline, "{}: {row:?}", cond.name);
        }
        // The reported 1-sigma is honest: within a factor 2 of the RMS
        // error (the RMS of 10 samples is itself uncertain by ~22 %).
        assert!(
            default.2 < 2.0 * default.0 + 0.001 && default.0 < 2.0 * default.2 + 0.001,
            "{}: {default:?}",
            cond.name
        );
    }
}
