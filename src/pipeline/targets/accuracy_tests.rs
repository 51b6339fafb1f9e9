//! Accuracy studies of all methods on the synthetic renderer (seed 001 §3's
//! comparison, with known truth). `cargo test targets::accuracy --
//! --nocapture` prints the tables.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

/// A random target of the range (semi-axes `a_range`, axis ratio
/// 0.8–1 i.e. eccentricity ≤ 0.6, blur 0.5–1.5 px) rendered alone in a
/// small image at a random sub-pixel position.
fn case(rng: &mut ChaCha8Rng, a_range: (f64, f64), noise: f64) -> (GrayImage, EllipseSpec) {
    let a = rng.random_range(a_range.0..a_range.1);
    let b = a * rng.random_range(0.8..1.0);
    let size = (2.0 * a).ceil() as u32 + 24;
    let spec = EllipseSpec {
        x: size as f64 / 2.0 + rng.random_range(-0.5..0.5),
        y: size as f64 / 2.0 + rng.random_range(-0.5..0.5),
        semi_major: a,
        semi_minor: b,
        angle_deg: rng.random_range(-90.0..90.0),
    };
    let params = RenderParams {
        blur_sigma_px: rng.random_range(0.5..1.5),
        noise_sigma: noise,
        falloff: 0.03,
        ..RenderParams::default()
    };
    let seed = rng.random::<u64>();
    let img = render_targets(size, size, &[spec], &params, seed).expect("valid render");
    (img, spec)
}

struct Stats {
    sq_err: f64,
    sq_sigma: f64,
    with_sigma: usize,
    n: usize,
    failures: usize,
}

impl Stats {
    fn rms(&self) -> f64 {
        (self.sq_err / self.n.max(1) as f64).sqrt()
    }
    fn rms_sigma(&self) -> f64 {
        (self.sq_sigma / self.with_sigma.max(1) as f64).sqrt()
    }
}

/// Per-axis RMS centre error of every method over `trials` random cases.
fn study(seed: u64, trials: usize, a_range: (f64, f64), noise: f64) -> Vec<Stats> {
    study_with(seed, trials, a_range, noise, &Params::default())
}

/// [`study`] with other parameters.
fn study_with(
    seed: u64,
    trials: usize,
    a_range: (f64, f64),
    noise: f64,
    params: &Params,
) -> Vec<Stats> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats: Vec<Stats> = Method::ALL
        .iter()
        .map(|_| Stats {
            sq_err: 0.0,
            sq_sigma: 0.0,
            with_sigma: 0,
            n: 0,
            failures: 0,
        })
        .collect();
    let mut ws = TargetWorkspace::default();
    for _ in 0..trials {
        let (img, truth) = case(&mut rng, a_range, noise);
        let blobs = detection::detect_targets(&img, &params.detection).expect("valid params");
        let Some(blob) = blobs
            .iter()
            .find(|b| (b.x - truth.x).hypot(b.y - truth.y) < 2.0)
        else {
            stats.iter_mut().for_each(|s| s.failures += 1);
            continue;
        };
        for (m, s) in Method::ALL.iter().zip(stats.iter_mut()) {
            match fit_blob(&img, blob, *m, &params.fit, &mut ws) {
                Ok(t) => {
                    // Per-axis mean square, comparable with sigma_px.
                    s.sq_err += 0.5 * ((t.x - truth.x).powi(2) + (t.y - truth.y).powi(2));
                    s.n += 1;
                    if let Some(sig) = t.sigma_px {
                        s.sq_sigma += sig * sig;
                        s.with_sigma += 1;
                    }
                }
                Err(_) => s.failures += 1,
            }
        }
    }
    stats
}

#[test]
fn accuracy_table_per_method_and_noise() {
    let noises = [0.0, 1.0, 2.0, 4.0, 8.0];
    let trials = 60;
    let mut table: Vec<Vec<Stats>> = Vec::new();
    println!("\nCentre RMS error per axis (px), semi-axes 5-25 px, axis ratio 0.8-1, blur 0.5-1.5 px, amplitude 180, {trials} targets per cell");
    print!("{:<16}", "method");
    for n in noises {
        print!("  noise {n:>4.1}");
    }
    println!();
    for (k, &noise) in noises.iter().enumerate() {
        table.push(study(100 + k as u64, trials, (5.0, 25.0), noise));
    }
    for (i, m) in Method::ALL.iter().enumerate() {
        print!("{:<16}", m.name());
        for row in &table {
            print!("  {:>10.4}", row[i].rms());
        }
        println!();
    }
    for row in &table {
        for s in row {
            assert_eq!(s.failures, 0, "a target was not located");
        }
    }
    // Small targets (semi-axes 3–5 px): printed for the record; no goal.
    println!("semi-axes 3-5 px:");
    let small: Vec<Vec<Stats>> = noises
        .iter()
        .enumerate()
        .map(|(k, &noise)| study(200 + k as u64, trials, (3.0, 5.0), noise))
        .collect();
    for (i, m) in Method::ALL.iter().enumerate() {
        print!("{:<16}", m.name());
        for row in &small {
            print!("  {:>10.4}", row[i].rms());
        }
        println!();
    }
    let col = |noise: f64| noises.iter().position(|&n| n == noise).unwrap();
    let at2 = &table[col(2.0)];
    let idx = |m: Method| Method::ALL.iter().position(|&x| x == m).unwrap();
    // The goal: line and point-line ≤ 0.01 px at noise 2.
    assert!(
        at2[idx(Method::Line)].rms() <= 0.01,
        "line {}",
        at2[idx(Method::Line)].rms()
    );
    assert!(
        at2[idx(Method::PointLine)].rms() <= 0.01,
        "point-line {}",
        at2[idx(Method::PointLine)].rms()
    );
    // Gradient methods beat the centroid at every noise level above 1.
    for &noise in &noises[2..] {
        let row = &table[col(noise)];
        let c = row[idx(Method::Centroid)].rms();
        for m in [Method::Line, Method::PointLine] {
            assert!(
                row[idx(m)].rms() < c,
                "{m} at noise {noise}: {} vs centroid {c}",
                row[idx(m)].rms()
            );
        }
    }
}

#[test]
fn the_full_centroid_margin_avoids_truncation_bias() {
    // Noise-free, the only centroid error is the edge tail the window cuts
    // (`centroid.rs`, "How wide a margin"): the full 5 px margin against
    // the 3 px one that dim targets get.
    let narrow = Params {
        fit: FitParams {
            centroid_margin_px: 3.0,
            ..FitParams::default()
        },
        ..Params::default()
    };
    let idx = Method::ALL
        .iter()
        .position(|&m| m == Method::Centroid)
        .unwrap();
    let full = study(100, 60, (5.0, 25.0), 0.0)[idx].rms();
    let cut = study_with(100, 60, (5.0, 25.0), 0.0, &narrow)[idx].rms();
    println!("\nnoise-free centroid RMS: margin 5 px {full:.4}, 3 px {cut:.4}");
    assert!(full < 0.75 * cut, "{full} vs {cut}");
}

#[test]
fn uncertainty_tracks_the_real_error() {
    println!("\nPredicted 1-sigma vs real RMS centre error (per axis, px), semi-axes 6-14 px, 80 targets");
    println!(
        "{:<16} {:>6} {:>10} {:>10} {:>7}",
        "method", "noise", "predicted", "real", "ratio"
    );
    for (k, noise) in [2.0, 4.0].into_iter().enumerate() {
        let stats = study(500 + k as u64, 80, (6.0, 14.0), noise);
        for (m, s) in Method::ALL.iter().zip(&stats) {
            if s.with_sigma == 0 {
                continue;
            }
            let ratio = s.rms_sigma() / s.rms();
            println!(
                "{:<16} {:>6.1} {:>10.4} {:>10.4} {:>7.2}",
                m.name(),
                noise,
                s.rms_sigma(),
                s.rms(),
                ratio
            );
            assert!(
                (0.5..=2.0).contains(&ratio),
                "{m} at noise {noise}: predicted {} real {}",
                s.rms_sigma(),
                s.rms()
            );
        }
    }
}

#[test]
fn every_method_on_a_clean_target() {
    // Noise-free, 16-bit: every ellipse method within 0.02 px, the axes
    // within 0.15 px (the blur moves the gradient maximum inwards by
    // ~σ²/2R) and the angle within 1°.
    let spec = EllipseSpec {
        x: 40.37,
        y: 38.81,
        semi_major: 14.0,
        semi_minor: 10.0,
        angle_deg: 25.0,
    };
    let params = RenderParams {
        depth: crate::pipeline::image::BitDepth::Sixteen,
        background: 2000.0,
        amplitude: 40000.0,
        ..RenderParams::default()
    };
    let img = render_targets(80, 80, &[spec], &params, 0).unwrap();
    for m in Method::ALL {
        let r = locate_targets(&img, m, &Params::default()).unwrap();
        assert_eq!(r.targets.len(), 1, "{m}");
        let t = &r.targets[0];
        // Binary centroid: digitisation error ~0.3/√perimeter ≈ 0.04 px.
        let tol = if m == Method::BinaryCentroid {
            0.1
        } else {
            0.02
        };
        assert!(
            (t.x - spec.x).abs() < tol && (t.y - spec.y).abs() < tol,
            "{m}: {t:?}"
        );
        if !matches!(m, Method::Centroid | Method::BinaryCentroid) {
            assert!((t.semi_major - 14.0).abs() < 0.15, "{m}: {t:?}");
            assert!((t.semi_minor - 10.0).abs() < 0.15, "{m}: {t:?}");
            assert!((t.angle_deg - 25.0).abs() < 1.0, "{m}: {t:?}");
        }
    }
}

#[test]
fn bad_input_gives_clear_results() {
    use crate::pipeline::image::BitDepth;
    // Flat, saturated, tiny images: no targets, no error.
    for img in [
        GrayImage::filled(1, 1, BitDepth::Eight, 0).unwrap(),
        GrayImage::filled(64, 64, BitDepth::Eight, 255).unwrap(),
        GrayImage::filled(64, 64, BitDepth::Sixteen, 65535).unwrap(),
    ] {
        for m in Method::ALL {
            let r = locate_targets(&img, m, &Params::default()).unwrap();
            assert!(r.targets.is_empty() && r.warnings.is_empty());
        }
    }
    let bad = Params {
        fit: FitParams {
            line_min_fraction: f32::NAN,
            ..FitParams::default()
        },
        ..Params::default()
    };
    let img = GrayImage::filled(8, 8, BitDepth::Eight, 0).unwrap();
    assert!(matches!(
        locate_targets(&img, Method::Line, &bad),
        Err(TargetError::InvalidParameter { .. })
    ));
    // The noise floors and the centroid's window margins.
    let fit = FitParams::default();
    for bad_fit in [
        FitParams {
            line_noise_sigmas: f32::NAN,
            ..fit.clone()
        },
        FitParams {
            edges: edges::EdgeParams {
                low_noise_sigmas: -1.0,
                ..fit.edges
            },
            ..fit.clone()
        },
        FitParams {
            centroid_low_snr_margin_px: 6.0,
            ..fit.clone()
        },
        FitParams {
            centroid_margin_px: f64::INFINITY,
            ..fit.clone()
        },
    ] {
        let p = Params {
            fit: bad_fit,
            ..Params::default()
        };
        assert!(matches!(
            locate_targets(&img, Method::Centroid, &p),
            Err(TargetError::InvalidParameter { .. })
        ));
    }
    assert!(matches!(
        "nope".parse::<Method>(),
        Err(TargetError::UnknownMethod(_))
    ));
    for m in Method::ALL {
        assert_eq!(m.name().parse::<Method>(), Ok(m));
        assert_eq!(m.to_string(), m.name());
    }
}

#[test]
fn demo_frame_every_target_found_and_located() {
    // The workbench's 2048x1536 frame (noise 2, semi-axes 6–18 px): all 30
    // targets detected, none partial, and the gradient methods' centre RMS
    // within the 0.01 px (the study above gives ~0.005).
    let (img, truth) = crate::sim::ellipse_render::demo_target_frame(1).unwrap();
    let reports = locate_all_methods(&img, &Params::default()).unwrap();
    println!("\nDemo frame, 30 targets: centre RMS per axis (px)");
    for r in &reports {
        assert_eq!(r.targets.len(), 30, "{}: {:?}", r.method, r.warnings);
        let mut sq = 0.0;
        for t in &r.targets {
            assert!(t.partial.is_none());
            let nearest = truth
                .iter()
                .map(|s| 0.5 * ((t.x - s.x).powi(2) + (t.y - s.y).powi(2)))
                .fold(f64::INFINITY, f64::min);
            sq += nearest;
        }
        let rms = (sq / 30.0).sqrt();
        println!("{:<16} {rms:.4}", r.method.name());
        if matches!(r.method, Method::Line | Method::PointLine) {
            assert!(rms < 0.01, "{}: {rms}", r.method);
        }
    }
}

#[test]
fn border_targets_are_reported_partial_and_not_fitted() {
    let specs = [
        EllipseSpec {
            x: 1.5,
            y: 30.0,
            semi_major: 8.0,
            semi_minor: 7.0,
            angle_deg: 0.0,
        },
        EllipseSpec {
            x: 40.0,
            y: 30.0,
            semi_major: 8.0,
            semi_minor: 7.0,
            angle_deg: 0.0,
        },
    ];
    let img = render_targets(70, 60, &specs, &RenderParams::default(), 0).unwrap();
    for m in Method::ALL {
        let r = locate_targets(&img, m, &Params::default()).unwrap();
        assert_eq!(r.targets.len(), 2, "{m}");
        let border: Vec<&Target> = r.targets.iter().filter(|t| t.partial.is_some()).collect();
        assert_eq!(border.len(), 1, "{m}");
        assert_eq!(border[0].partial, Some(PartialReason::Border));
        assert!(border[0].sigma_px.is_none() && border[0].x < 8.0);
    }
}

#[test]
fn saturated_targets_keep_their_centre() {
    // Radiance 2.5x the 8-bit range: a flat clipped plateau. Clipping is
    // point-symmetric, so every ellipse method stays within the noise-free
    // accuracy (0.02 px; the centroid loses weight in the plateau but not
    // symmetry).
    let spec = EllipseSpec {
        x: 30.4,
        y: 29.3,
        semi_major: 11.0,
        semi_minor: 9.0,
        angle_deg: -35.0,
    };
    let params = RenderParams {
        amplitude: 600.0,
        noise_sigma: 1.0,
        ..RenderParams::default()
    };
    let img = render_targets(60, 60, &[spec], &params, 9).unwrap();
    assert_eq!(img.get(30, 29), Some(255));
    for m in [
        Method::Centroid,
        Method::Point,
        Method::Line,
        Method::PointLine,
    ] {
        let r = locate_targets(&img, m, &Params::default()).unwrap();
        let t = &r.targets[0];
        let err = (t.x - spec.x).hypot(t.y - spec.y);
        println!("saturated {m}: {err:.4}");
        assert!(err < 0.02, "{m}: {t:?}");
    }
}

#[test]
fn close_neighbours_do_not_pull_each_other() {
    // Two discs of radius 8 whose edges are 4 px apart: each ROI (margin
    // 5 px) holds part of the other's edge, which must not enter the fit
    // (without `ownership.rs` the centroid was 0.35 px off). The blurred
    // tails still overlap a little in the gap; 0.03 px allows for that.
    let specs = [
        EllipseSpec {
            x: 20.3,
            y: 25.2,
            semi_major: 8.0,
            semi_minor: 7.5,
            angle_deg: 10.0,
        },
        EllipseSpec {
            x: 40.6,
            y: 25.7,
            semi_major: 8.0,
            semi_minor: 7.5,
            angle_deg: -30.0,
        },
    ];
    let params = RenderParams {
        noise_sigma: 1.0,
        ..RenderParams::default()
    };
    let img = render_targets(62, 50, &specs, &params, 2).unwrap();
    for m in Method::ALL {
        let r = locate_targets(&img, m, &Params::default()).unwrap();
        assert_eq!(r.targets.len(), 2, "{m}: {:?}", r.warnings);
        for (t, s) in r.targets.iter().zip(&specs) {
            let err = (t.x - s.x).hypot(t.y - s.y);
            println!("neighbour {m}: {err:.4}");
            let tol = if m == Method::BinaryCentroid {
                0.15
            } else {
                0.03
            };
            assert!(err < tol, "{m}: {t:?}");
        }
    }
}
