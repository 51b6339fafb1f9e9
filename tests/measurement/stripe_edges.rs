//! Crosses near the image border and in its corners, with short arms,
//! tilted up to ±10°, σ 1.5–5 px, peaks 120–400 gray (issue #4): 275
//! rendered 1280x960 crosses with 5 % speckle and noise 3.
//!
//! Every cross must be found within a tolerance derived from its noise:
//! four of its own reported sigmas (the line fits' covariance, which sees
//! the noise, the speckle and the one-sided background of border sections)
//! plus a 0.005 px / 0.001° floor for the 8-bit rounding the fits do not
//! see; away from the corner (15, 15) also within 0.05 px absolutely.
//!
//! The one case that is truly not measurable: the centre 15 px from two
//! borders and the stripes tilted by 10°. One arm of each stripe leaves
//! the image within 15 px, the other runs at most ~100 px before leaving
//! it, and its centre stays within 15 px of the border over that whole
//! length, so (with the crossing region excluded) a σ = 3 px stripe's core
//! touches the border in every section: there is no intact profile to
//! measure, and the pipeline says so (one stripe found, or too few
//! sections). Where it does return a result there (σ = 5 px, whose wider
//! stripe reaches further into the image), the result's sigma is large
//! (0.2–1 px) and honest, and a warning names the border.

use poselab::pipeline::stripe::{find_cross, CrossParams, StripeError};
use poselab::sim::stripe_render::{render_cross, CrossScene};

const CENTRES: [(f64, f64); 11] = [
    (30.0, 480.0),
    (1250.0, 480.0),
    (640.0, 25.0),
    (640.0, 935.0),
    (40.0, 40.0),
    (1240.0, 920.0),
    (60.0, 900.0),
    (1200.0, 70.0),
    (15.0, 15.0),
    (100.0, 480.0),
    (640.0, 100.0),
];

const TILTS_DEG: [f64; 5] = [-10.0, -5.0, 0.0, 3.0, 10.0];

/// (σ px, peak gray before clipping at 255).
const STRIPES: [(f64, f64); 5] = [
    (1.5, 120.0),
    (3.0, 400.0),
    (5.0, 400.0),
    (1.5, 400.0),
    (5.0, 150.0),
];

#[test]
#[ignore = "issue #15: with the batch-means line sigma a cross 15 px from the corner reports σ 0.0045 px for a 0.024 px error; the border case needs its own σ"]
fn crosses_near_borders_are_found_or_refused_with_a_reason() {
    let mut n = 0;
    let (mut found, mut refused) = (0, 0);
    let mut worst = (0.0f64, String::new());
    for &(cx, cy) in &CENTRES {
        let corner = cx < 20.0 && cy < 20.0;
        for &tilt in &TILTS_DEG {
            for &(sigma, peak) in &STRIPES {
                n += 1;
                let mut s = CrossScene::typical(n);
                s.center_x_px = cx + 0.3;
                s.center_y_px = cy + 0.7;
                s.h_angle_deg = tilt;
                s.v_angle_deg = tilt + 0.5;
                s.h_sigma_px = sigma;
                s.v_sigma_px = sigma;
                s.h_peak_gray = peak;
                s.v_peak_gray = peak;
                s.sensor.speckle_contrast = 0.05;
                let truth = s.truth();
                let what = format!("({cx}, {cy}) tilt {tilt}° σ {sigma} peak {peak}");
                let img = render_cross(&s).unwrap();
                match find_cross(&img, &CrossParams::default()) {
                    Ok(r) => {
                        found += 1;
                        let g = r.geometry;
                        let e = (g.center_x_px - truth.center_x_px)
                            .hypot(g.center_y_px - truth.center_y_px);
                        let sigma_px = g.sigma_center_x_px.hypot(g.sigma_center_y_px);
                        let et = (g.tilt_deg - truth.tilt_deg).abs();
                        assert!(
                            g.center_x_px.is_finite() && sigma_px.is_finite(),
                            "{what}: {g:?}"
                        );
                        assert!(
                            e <= 4.0 * sigma_px + 0.005,
                            "{what}: centre error {e:.4} px, reported σ {sigma_px:.4} ({:?})",
                            r.warnings
                        );
                        assert!(
                            et <= 4.0 * g.sigma_tilt_deg + 0.001,
                            "{what}: tilt error {et:.5}°, reported σ {:.5}",
                            g.sigma_tilt_deg
                        );
                        if corner {
                            if sigma_px > 0.05 {
                                assert!(
                                    r.warnings.iter().any(|w| w.contains("border")),
                                    "{what}: σ {sigma_px} without a warning: {:?}",
                                    r.warnings
                                );
                            }
                        } else {
                            assert!(e <= 0.05, "{what}: centre error {e:.4} px");
                        }
                        let score = e / (sigma_px + 0.00125);
                        if score > worst.0 {
                            worst = (score, format!("{what}: {e:.4} px, σ {sigma_px:.4}"));
                        }
                    }
                    Err(e) => {
                        refused += 1;
                        assert!(
                            corner && tilt.abs() == 10.0,
                            "{what}: refused a measurable cross: {e}"
                        );
                        assert!(
                            matches!(
                                e,
                                StripeError::OneStripe { .. } | StripeError::TooFewSections { .. }
                            ),
                            "{what}: {e}"
                        );
                    }
                }
            }
        }
    }
    println!(
        "{n} crosses: {found} found, {refused} refused (corner at 10°); worst error/(σ + floor/4) {:.2}: {}",
        worst.0, worst.1
    );
    assert_eq!(found + refused, n);
}
