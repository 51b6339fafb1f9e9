//! Merged and partial targets in both directions (`boundary.rs`): no whole
//! ellipse of the range is flagged, merged pairs and targets
//! touching a bar or an irregular blob are. `cargo test targets::merged --
//! --nocapture` prints the counts.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::detection::{detect_targets, Blob, DetectionParams, PartialReason};
use crate::pipeline::image::GrayImage;
use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

fn random_render(rng: &mut ChaCha8Rng) -> RenderParams {
    RenderParams {
        amplitude: rng.random_range(120.0..220.0),
        blur_sigma_px: rng.random_range(0.5..1.5),
        noise_sigma: rng.random_range(0.0..8.0),
        falloff: rng.random_range(0.0..0.05),
        ..RenderParams::default()
    }
}

/// The blob whose pixel bounding box holds (x, y).
fn blob_at(blobs: &[Blob], x: f64, y: f64) -> Option<&Blob> {
    blobs.iter().find(|b| {
        let r = b.bbox;
        x >= r.x0 as f64 - 0.5
            && y >= r.y0 as f64 - 0.5
            && x <= (r.x0 + r.width) as f64 - 0.5
            && y <= (r.y0 + r.height) as f64 - 0.5
    })
}

#[test]
fn no_single_ellipse_is_flagged() {
    // 500 whole ellipses: both semi-axes 3–25 px, eccentricity ≤ 0.9
    // (axis ratio ≥ 0.436), any angle, blur 0.5–1.5, noise 0–8.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let params = DetectionParams::default();
    let (mut flagged, mut worst) = (0, 0.0f64);
    let trials = 500;
    for _ in 0..trials {
        let ratio = rng.random_range(0.436..1.0);
        let b: f64 = rng.random_range(3.0..25.0);
        let a = (b / ratio).min(25.0);
        let size = (2.0 * a).ceil() as u32 + 24;
        let spec = EllipseSpec {
            x: size as f64 / 2.0 + rng.random_range(-0.5..0.5),
            y: size as f64 / 2.0 + rng.random_range(-0.5..0.5),
            semi_major: a,
            semi_minor: b,
            angle_deg: rng.random_range(-90.0..90.0),
        };
        let render = random_render(&mut rng);
        let img = render_targets(size, size, &[spec], &render, rng.random()).unwrap();
        let blobs = detect_targets(&img, &params).unwrap();
        assert_eq!(blobs.len(), 1, "{spec:?} {render:?}: {blobs:#?}");
        worst = worst.max(blobs[0].boundary_misfit);
        if blobs[0].partial.is_some() {
            flagged += 1;
            println!("flagged: {spec:?} {render:?} {:?}", blobs[0]);
        }
    }
    println!("single ellipses: {flagged} of {trials} flagged, worst boundary misfit {worst:.2}");
    assert_eq!(flagged, 0);
}

/// Renders two ellipses whose centres are `gap_px(r1, r2)` further apart
/// than touching (negative: overlapping) along a random direction; returns
/// the image, both ellipses and the render parameters.
fn pair(
    rng: &mut ChaCha8Rng,
    gap_px: impl Fn(f64, f64) -> f64,
) -> (GrayImage, [EllipseSpec; 2], RenderParams, f64) {
    let r1: f64 = rng.random_range(3.0..18.0);
    let r2: f64 = rng.random_range(3.0..18.0);
    let dir: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let gap = gap_px(r1, r2);
    let d = r1 + r2 + gap;
    let size = (2.0 * (r1 + r2) + 30.0).ceil() as u32;
    let c = size as f64 / 2.0 + rng.random_range(-0.5..0.5);
    let mk = |x: f64, y: f64, r: f64, rng: &mut ChaCha8Rng| EllipseSpec {
        x,
        y,
        semi_major: r,
        semi_minor: r * rng.random_range(0.85..1.0),
        angle_deg: rng.random_range(-90.0..90.0),
    };
    let specs = [
        mk(c - 0.5 * d * dir.cos(), c - 0.5 * d * dir.sin(), r1, rng),
        mk(c + 0.5 * d * dir.cos(), c + 0.5 * d * dir.sin(), r2, rng),
    ];
    let render = random_render(rng);
    let img = render_targets(size, size, &specs, &render, rng.random()).unwrap();
    (img, specs, render, gap)
}

#[test]
fn merged_pairs_are_flagged() {
    // Pairs of targets (radii 3–18 px, any direction and size ratio) from
    // overlapping by 40 % of the smaller radius to 1 px apart. A pair that
    // the threshold keeps apart is two whole targets and must not be
    // flagged; a pair that forms one blob must be.
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let params = DetectionParams::default();
    println!(
        "\nmerged pairs: overlap bucket, one-blob pairs flagged / one-blob pairs (separate pairs)"
    );
    let (mut merged_total, mut flagged_total) = (0, 0);
    for (lo, hi) in [(-0.4, -0.2), (-0.2, -0.05), (-0.05, 0.0), (0.0, 1.0)] {
        let (mut merged, mut flagged, mut apart) = (0, 0, 0);
        for _ in 0..100 {
            let f: f64 = rng.random_range(lo..hi);
            // Overlap as a fraction of the smaller radius; the last bucket
            // is a gap of 0–1 px.
            let (img, specs, render, gap) =
                pair(
                    &mut rng,
                    |r1, r2| if lo >= 0.0 { f } else { f * r1.min(r2) },
                );
            let blobs = detect_targets(&img, &params).unwrap();
            let a = blob_at(&blobs, specs[0].x, specs[0].y);
            let b = blob_at(&blobs, specs[1].x, specs[1].y);
            match (a, b) {
                (Some(a), Some(b)) if a.id == b.id => {
                    merged += 1;
                    if a.partial == Some(PartialReason::Merged) {
                        flagged += 1;
                    } else {
                        println!("missed: gap {gap:.2} {specs:?} {render:?} {a:?}");
                    }
                }
                (Some(a), Some(b)) => {
                    apart += 1;
                    assert!(
                        a.partial.is_none() && b.partial.is_none(),
                        "separate targets flagged: {specs:?} {render:?} {a:?} {b:?}"
                    );
                }
                _ => panic!("pair not detected: {specs:?} {render:?} {blobs:#?}"),
            }
        }
        println!("  {lo:>5.2}..{hi:<5.2}  {flagged:>3} / {merged:<3} ({apart} apart)");
        merged_total += merged;
        flagged_total += flagged;
    }
    let rate = flagged_total as f64 / merged_total as f64;
    println!("  all: {flagged_total} / {merged_total} = {rate:.3}");
    assert!(merged_total >= 250, "too few merged pairs to judge");
    assert!(rate >= MERGED_DETECTION_RATE, "rate {rate}");
}

/// Detection rate asserted on merged pairs. Measured 343 of 345 (0.994):
/// the two misses are pairs of 3.5 px discs overlapping by 0.5–0.7 px at
/// noise 6–8, whose union is a 7.5 x 3.7 px blob that is an ellipse within
/// the noise.
const MERGED_DETECTION_RATE: f64 = 0.97;

/// Adds a bright rectangle (area-sampled 4x4, no blur) of `amplitude`
/// centred at (cx, cy) with the given size and direction, clipped at the
/// image's saturation.
fn add_bar(
    img: &mut GrayImage,
    cx: f64,
    cy: f64,
    length: f64,
    width: f64,
    angle: f64,
    amplitude: f64,
) {
    let (w, h, sat) = (
        img.width() as usize,
        img.height() as usize,
        img.saturation() as f64,
    );
    let (s, c) = angle.sin_cos();
    let data = img.data_mut();
    for y in 0..h {
        for x in 0..w {
            let mut cover = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let px = x as f64 - 0.375 + 0.25 * sx as f64 - cx;
                    let py = y as f64 - 0.375 + 0.25 * sy as f64 - cy;
                    let (u, v) = (px * c + py * s, -px * s + py * c);
                    if u.abs() <= 0.5 * length && v.abs() <= 0.5 * width {
                        cover += 1.0 / 16.0;
                    }
                }
            }
            if cover > 0.0 {
                let k = y * w + x;
                data[k] = (data[k] as f64 + cover * amplitude).round().min(sat) as u16;
            }
        }
    }
}

#[test]
fn targets_touching_a_bar_or_a_blob_are_flagged() {
    // A target (radius 4–15 px) touched by a bar (3–8 px wide, 20–60 px
    // long, radial or tangential, any direction) or by an irregular blob
    // (a clump of three small discs) must be reported partial, never
    // fitted as a whole target.
    let mut rng = ChaCha8Rng::seed_from_u64(53);
    let params = DetectionParams::default();
    let (mut bars, mut clumps) = ((0, 0), (0, 0));
    for trial in 0..200 {
        let r: f64 = rng.random_range(4.0..15.0);
        let size = 160u32;
        let c = 80.0 + rng.random_range(-0.5..0.5);
        let target = EllipseSpec {
            x: c,
            y: c,
            semi_major: r,
            semi_minor: r * rng.random_range(0.85..1.0),
            angle_deg: rng.random_range(-90.0..90.0),
        };
        let render = random_render(&mut rng);
        let dir: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let (ux, uy) = (dir.cos(), dir.sin());
        // The target's radius towards `dir`.
        let rel = dir - target.angle_deg.to_radians();
        let r = 1.0
            / ((rel.cos() / target.semi_major).powi(2) + (rel.sin() / target.semi_minor).powi(2))
                .sqrt();
        let counter = if trial % 2 == 0 {
            let length = rng.random_range(20.0..60.0);
            let width = rng.random_range(3.0..8.0);
            let mut img = render_targets(size, size, &[target], &render, rng.random()).unwrap();
            // Overlapping the rim by 0–1 px.
            let reach = r - rng.random_range(0.0..1.0);
            if rng.random_bool(0.5) {
                // Radial: the bar's end touches the target.
                let d = reach + 0.5 * length;
                add_bar(
                    &mut img,
                    c + d * ux,
                    c + d * uy,
                    length,
                    width,
                    dir,
                    render.amplitude,
                );
            } else {
                // Tangential: the bar's side touches the target.
                let d = reach + 0.5 * width;
                add_bar(
                    &mut img,
                    c + d * ux,
                    c + d * uy,
                    length,
                    width,
                    dir + std::f64::consts::FRAC_PI_2,
                    render.amplitude,
                );
            }
            (img, &mut bars)
        } else {
            // Three small discs (radius 2–4 px) clumped at the rim.
            let mut specs = vec![target];
            let mut at = r + rng.random_range(0.5..1.5);
            for _ in 0..3 {
                let rr = rng.random_range(2.0..4.0);
                let side: f64 = rng.random_range(-0.4..0.4);
                let (px, py) = (-uy * side * r, ux * side * r);
                specs.push(EllipseSpec {
                    x: c + at * ux + px,
                    y: c + at * uy + py,
                    semi_major: rr,
                    semi_minor: rr * rng.random_range(0.6..1.0),
                    angle_deg: rng.random_range(-90.0..90.0),
                });
                at += rr * 1.2;
            }
            let img = render_targets(size, size, &specs, &render, rng.random()).unwrap();
            (img, &mut clumps)
        };
        let (img, count) = counter;
        let blobs = detect_targets(&img, &params).unwrap();
        let b =
            blob_at(&blobs, c, c).unwrap_or_else(|| panic!("no blob at the target: {blobs:#?}"));
        count.1 += 1;
        if b.partial == Some(PartialReason::Merged) {
            count.0 += 1;
        } else {
            println!("missed: {target:?} {render:?} dir {dir:.2} {b:?}");
        }
    }
    println!(
        "\ntarget + bar: {} / {} flagged; target + clump: {} / {} flagged",
        bars.0, bars.1, clumps.0, clumps.1
    );
    assert_eq!(bars.0, bars.1);
    assert_eq!(clumps.0, clumps.1);
}
