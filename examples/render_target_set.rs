//! Renders an independent set of target images with ground truth, for the
//! OpenCV comparison (`scripts/compare_opencv_targets.py`).
//!
//! `cargo run --release --no-default-features --example render_target_set -- OUT_DIR [SEED] [IMAGES]`
//!
//! Writes `OUT_DIR/set_NNN.png` (640x480, 8-bit, 24 targets on a jittered
//! grid: semi-axes 3–25 px, eccentricity ≤ 0.6, one blur σ in 0.5–1.5 px and
//! one noise σ in 0–8 gray levels per image), `OUT_DIR/truth.json` (every
//! image's ellipses and render parameters), and the 2048x1536 demo frame
//! with 30 targets as `OUT_DIR/frame_2048x1536.png` for the timing. The seeds
//! differ from every test's, so the set is independent of the accuracy
//! study the methods were tuned on.

use std::path::PathBuf;

use poselab::sim::ellipse_render::{demo_target_frame, render_targets, EllipseSpec, RenderParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(serde::Serialize)]
struct ImageTruth {
    file: String,
    render: RenderParams,
    targets: Vec<EllipseSpec>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: render_target_set OUT_DIR [SEED] [IMAGES]")?,
    );
    let seed: u64 = args.next().map_or(Ok(2024), |s| s.parse())?;
    let images: usize = args.next().map_or(Ok(40), |s| s.parse())?;
    std::fs::create_dir_all(&out)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (width, height, cell) = (640u32, 480u32, 80.0);
    let mut truth = Vec::new();
    for i in 0..images {
        let render = RenderParams {
            blur_sigma_px: rng.random_range(0.5..1.5),
            noise_sigma: rng.random_range(0.0..8.0),
            falloff: rng.random_range(0.0..0.05),
            amplitude: rng.random_range(150.0..220.0),
            ..RenderParams::default()
        };
        let mut targets = Vec::new();
        for gy in 0..(height as usize / cell as usize) {
            for gx in 0..(width as usize / cell as usize) {
                if rng.random_bool(0.5) {
                    continue;
                }
                // Semi-major 3–25 px but at most what fits the 80 px cell
                // with a margin; axis ratio 0.8–1 (eccentricity ≤ 0.6).
                let a: f64 = rng.random_range(3.0..25.0);
                let b = a * rng.random_range(0.8..1.0);
                let jitter = 0.5 * cell - a - 8.0;
                targets.push(EllipseSpec {
                    x: (gx as f64 + 0.5) * cell + rng.random_range(-jitter..jitter),
                    y: (gy as f64 + 0.5) * cell + rng.random_range(-jitter..jitter),
                    semi_major: a,
                    semi_minor: b.max(3.0).min(a),
                    angle_deg: rng.random_range(-90.0..90.0),
                });
            }
        }
        let img = render_targets(width, height, &targets, &render, rng.random())?;
        let file = format!("set_{i:03}.png");
        img.save_png(&out.join(&file))?;
        truth.push(ImageTruth {
            file,
            render,
            targets,
        });
    }
    std::fs::write(
        out.join("truth.json"),
        serde_json::to_string_pretty(&truth)?,
    )?;
    let (frame, frame_truth) = demo_target_frame(1)?;
    frame.save_png(&out.join("frame_2048x1536.png"))?;
    std::fs::write(
        out.join("frame_truth.json"),
        serde_json::to_string_pretty(&frame_truth)?,
    )?;
    println!(
        "{} images with {} targets, and the 2048x1536 frame, in {}",
        images,
        truth.iter().map(|t| t.targets.len()).sum::<usize>(),
        out.display()
    );
    Ok(())
}
