//! Dim targets on a noisy background: contrast 50 over a background of 40,
//! pixel noise σ_n 2–8, a few per cent of the frame covered. This is where
//! Otsu's threshold alone fell into the background's noise (every target
//! merged with noise) and thresholds relative to the ROI's strongest
//! gradient let noise pixels into the edge and gradient methods
//! (`threshold.rs`, `edges.rs`, `strong_pixels.rs`). `cargo test dim_targets
//! -- --nocapture` prints the table.
//!
//! # The yardstick
//!
//! The Cramér–Rao bound of a centre from a blurred disc edge of contrast C,
//! PSF σ_p and radius r under white noise σ_n: the Fisher information of
//! x_c is (C²/σ_n²)·∫φ(u)²du/σ_p·∫cos²θ·r dθ = C²πr/(2√π·σ_p·σ_n²), so
//!
//!   σ_CRB² = 2√π·σ_p·σ_n² / (π·r·C²)   per axis,
//!
//! with r = √(ab) for an ellipse. Each method's RMS error is compared with
//! the RMS of σ_CRB over the same targets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

const BACKGROUND: f64 = 40.0;
const CONTRAST: f64 = 50.0;

/// A 640x480 frame of 16 targets (semi-axes 5–20 px, axis ratio 0.8–1),
/// edges at least 10 px apart, one blur for the frame.
fn frame(rng: &mut ChaCha8Rng, noise: f64) -> (GrayImage, Vec<EllipseSpec>, f64) {
    let (w, h) = (640u32, 480u32);
    let mut specs: Vec<EllipseSpec> = Vec::new();
    while specs.len() < 16 {
        let a = rng.random_range(5.0..20.0);
        let spec = EllipseSpec {
            x: rng.random_range(a + 10.0..w as f64 - a - 10.0),
            y: rng.random_range(a + 10.0..h as f64 - a - 10.0),
            semi_major: a,
            semi_minor: a * rng.random_range(0.8..1.0),
            angle_deg: rng.random_range(-90.0..90.0),
        };
        let apart = specs
            .iter()
            .all(|s| (s.x - spec.x).hypot(s.y - spec.y) > s.semi_major + spec.semi_major + 10.0);
        if apart {
            specs.push(spec);
        }
    }
    let blur = rng.random_range(0.5..1.5);
    let params = RenderParams {
        background: BACKGROUND,
        amplitude: CONTRAST,
        blur_sigma_px: blur,
        noise_sigma: noise,
        ..RenderParams::default()
    };
    let img = render_targets(w, h, &specs, &params, rng.random()).expect("valid render");
    (img, specs, blur)
}

#[derive(Default)]
struct Tally {
    sq_err: f64,
    n: usize,
    /// Whole targets this method did not locate within 2 px.
    lost: usize,
}

#[test]
fn dim_targets_are_found_whole_and_located_near_the_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let params = Params::default();
    println!(
        "\nDim targets (contrast {CONTRAST}, background {BACKGROUND}, 48 targets per noise): \
         centre RMS per axis (px), and its ratio to the Cramér-Rao bound"
    );
    print!("{:<16}", "method");
    for noise in [2.0, 5.0, 8.0] {
        print!("  noise {noise:.0}: rms  / CRB");
    }
    println!();
    let mut rows: Vec<Vec<(f64, f64, usize)>> = vec![Vec::new(); Method::ALL.len()];
    let mut whole_at = Vec::new();
    for noise in [2.0, 5.0, 8.0] {
        let mut tallies: Vec<Tally> = Method::ALL.iter().map(|_| Tally::default()).collect();
        let (mut crb_sq, mut truths, mut whole) = (0.0, 0usize, 0usize);
        for _ in 0..3 {
            let (img, specs, blur) = frame(&mut rng, noise);
            let reports = locate_all_methods(&img, &params).expect("valid params");
            // The reported threshold is at least the noise floor (Otsu's
            // may be higher, never lower).
            let Some(ThresholdUsed::Automatic(t)) = reports[0].threshold else {
                panic!("an automatic threshold: {:?}", reports[0].threshold);
            };
            assert!(
                t.threshold as f64 >= (BACKGROUND + 4.0 * noise) * 0.97 && t.threshold >= t.otsu,
                "{t:?}"
            );
            truths += specs.len();
            for s in &specs {
                let r = (s.semi_major * s.semi_minor).sqrt();
                // The PSF convolved with the pixel's box: σ² + 1/12.
                let sp = (blur * blur + 1.0 / 12.0).sqrt();
                let crb2 = 2.0 * std::f64::consts::PI.sqrt() * sp * noise * noise
                    / (std::f64::consts::PI * r * CONTRAST * CONTRAST);
                let found = |rep: &TargetReport| {
                    rep.targets
                        .iter()
                        .find(|t| (t.x - s.x).hypot(t.y - s.y) < 2.0 && t.partial.is_none())
                        .cloned()
                };
                if found(&reports[0]).is_none() {
                    continue;
                }
                whole += 1;
                crb_sq += crb2;
                for (rep, tally) in reports.iter().zip(tallies.iter_mut()) {
                    let Some(t) = found(rep) else {
                        tally.lost += 1;
                        continue;
                    };
                    tally.sq_err += 0.5 * ((t.x - s.x).powi(2) + (t.y - s.y).powi(2));
                    tally.n += 1;
                }
            }
        }
        let crb = (crb_sq / whole as f64).sqrt();
        for (row, t) in rows.iter_mut().zip(&tallies) {
            let rms = (t.sq_err / t.n as f64).sqrt();
            row.push((rms, rms / crb, t.lost));
        }
        whole_at.push((noise, whole, truths));
    }
    for (m, row) in Method::ALL.iter().zip(&rows) {
        print!("{:<16}", m.name());
        for (rms, ratio, lost) in row {
            print!("  {rms:>13.4} {ratio:>5.1}");
            if *lost > 0 {
                print!(" ({lost} lost)");
            }
        }
        println!();
    }
    for (noise, whole, truths) in &whole_at {
        println!("noise {noise}: {whole} of {truths} found whole");
    }
    // Every target whole at σ_n 2 and 5 (SNR 25 and 10); at SNR 6 a small
    // target's noisy contour may be flagged merged now and then (47 of 48
    // here). Before the noise floor of the threshold, Otsu's fell into the
    // background's noise on most of these frames and every target merged.
    assert_eq!(whole_at[0].1, whole_at[0].2);
    assert_eq!(whole_at[1].1, whole_at[1].2);
    assert!(whole_at[2].1 * 10 >= whole_at[2].2 * 9, "{:?}", whole_at[2]);
    let idx = |m: Method| Method::ALL.iter().position(|&x| x == m).unwrap();
    for (k, noise) in [2.0, 5.0, 8.0].into_iter().enumerate() {
        // The gradient methods and the windowed centroid stay within 3x of
        // the bound at every noise; the edge-point methods within 4x up to
        // SNR 10 (relative Canny thresholds alone let noise edges in: point
        // was at 0.49 px, 17x, at σ_n 5). At SNR 6 the point methods lose
        // targets (printed, not a goal: the seed's point methods are the
        // noise-sensitive ones).
        let edge_point_methods: &[(Method, f64)] = if noise < 8.0 {
            &[(Method::Point, 4.0), (Method::CorrectedPoint, 4.0)]
        } else {
            &[]
        };
        for &(m, bound) in [
            (Method::Centroid, 3.0),
            (Method::Line, 3.0),
            (Method::PointLine, 3.0),
        ]
        .iter()
        .chain(edge_point_methods)
        {
            let (rms, ratio, lost) = rows[idx(m)][k];
            assert!(
                ratio < bound,
                "{m} at noise {noise}: {rms} px, {ratio:.1}x the bound"
            );
            assert_eq!(lost, 0, "{m} at noise {noise}");
        }
    }
}
