//! End-to-end tests of [`super::find_cross`]: recovery on rendered crosses
//! and every bad input of issue #4.

use super::*;
use crate::pipeline::image::BitDepth;
use crate::sim::stripe_render::{render_cross, render_stripes, CrossScene, LaserStripe};

fn small_scene(seed: u64) -> CrossScene {
    let mut s = CrossScene::typical(seed);
    s.sensor.width = 400;
    s.sensor.height = 300;
    s.center_x_px = 210.4;
    s.center_y_px = 140.7;
    s.h_angle_deg = 2.0;
    s.v_angle_deg = 2.2;
    s
}

#[test]
fn small_cross_is_found_with_all_methods() {
    // ~370 + ~270 sections at noise 3: the centre's 1-sigma is about
    // 0.002 px (the full-size table has 0.001 px with 3x the sections);
    // 0.01 px is 5 sigma.
    let scene = small_scene(3);
    let img = render_cross(&scene).unwrap();
    let t = scene.truth();
    for method in CenterMethod::ALL {
        let r = find_cross(
            &img,
            &CrossParams {
                method,
                ..Default::default()
            },
        )
        .unwrap();
        let g = r.geometry;
        assert!(
            (g.center_x_px - t.center_x_px).abs() < 0.01,
            "{method:?}: {g:?}"
        );
        assert!(
            (g.center_y_px - t.center_y_px).abs() < 0.01,
            "{method:?}: {g:?}"
        );
        assert!((g.tilt_deg - t.tilt_deg).abs() < 0.005, "{method:?}: {g:?}");
        assert!(
            (g.perpendicularity_deg - 0.2).abs() < 0.01,
            "{method:?}: {g:?}"
        );
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        // The crossing region is excluded from both lines.
        for p in r.h_line.points.iter() {
            assert!(
                (p.point.x_px - t.center_x_px).abs() > 8.0,
                "{method:?}: {p:?}"
            );
        }
        for p in r.v_line.points.iter() {
            assert!(
                (p.point.y_px - t.center_y_px).abs() > 8.0,
                "{method:?}: {p:?}"
            );
        }
    }
}

#[test]
fn extreme_tilts_widths_and_peaks() {
    // The ranges: tilt ±10°, σ 1.5–5 px, peak 120–400, a centre
    // far from the image centre and 3° off perpendicular. 1280x960 at
    // noise 3: the centre's 1-sigma is <= 0.003 px in all of these (the
    // dim σ = 1.5 stripe being the worst); 0.015 px is 5 sigma.
    let cases = [
        (10.0, 1.5, 120.0),
        (-10.0, 5.0, 400.0),
        (7.0, 3.0, 250.0),
        (-4.0, 1.5, 400.0),
    ];
    for (k, &(tilt, sigma, peak)) in cases.iter().enumerate() {
        let mut scene = CrossScene::typical(20 + k as u64);
        scene.center_x_px = 300.7;
        scene.center_y_px = 650.2;
        scene.h_angle_deg = tilt;
        scene.v_angle_deg = tilt + 3.0;
        scene.h_sigma_px = sigma;
        scene.v_sigma_px = sigma;
        scene.h_peak_gray = peak;
        scene.v_peak_gray = peak;
        let t = scene.truth();
        let img = render_cross(&scene).unwrap();
        let r = find_cross(&img, &CrossParams::default()).unwrap();
        let g = r.geometry;
        let what = format!(
            "tilt {tilt} sigma {sigma} peak {peak}: {g:?} {:?}",
            r.warnings
        );
        assert!((g.center_x_px - t.center_x_px).abs() < 0.015, "{what}");
        assert!((g.center_y_px - t.center_y_px).abs() < 0.015, "{what}");
        assert!((g.tilt_deg - t.tilt_deg).abs() < 0.003, "{what}");
        assert!((g.perpendicularity_deg - 3.0).abs() < 0.006, "{what}");
        assert!(
            r.h_line.points_used > 1000 && r.v_line.points_used > 700,
            "{what}"
        );
    }
}

#[test]
fn sixteen_bit_cross_keeps_its_range() {
    // The same scene at 16 bit (all gray values x 257): same accuracy.
    let mut scene = small_scene(4);
    scene.sensor.depth = BitDepth::Sixteen;
    scene.h_peak_gray *= 257.0;
    scene.v_peak_gray *= 257.0;
    scene.sensor.background_gray *= 257.0;
    scene.sensor.noise_gray *= 257.0;
    scene.sensor.gradient_x_gray_per_px *= 257.0;
    scene.sensor.gradient_y_gray_per_px *= 257.0;
    let img = render_cross(&scene).unwrap();
    let r = find_cross(&img, &CrossParams::default()).unwrap();
    let t = scene.truth();
    assert!(
        (r.geometry.center_x_px - t.center_x_px).abs() < 0.01,
        "{:?}",
        r.geometry
    );
    assert!(
        (r.geometry.center_y_px - t.center_y_px).abs() < 0.01,
        "{:?}",
        r.geometry
    );
    assert!(r.threshold_gray > 255, "{}", r.threshold_gray);
    // The saturation rule saw the 16-bit maximum.
    assert!(r
        .h_line
        .points
        .iter()
        .all(|p| p.point.saturated_excluded >= 2));
}

#[test]
fn outliers_are_flagged() {
    // A bright blob on the horizontal stripe, away from the crossing:
    // its sections are shifted and must come out as outliers.
    let scene = small_scene(5);
    let mut img = render_cross(&scene).unwrap();
    let w = img.width() as usize;
    for x in 60..66 {
        let y =
            (scene.center_y_px + (x as f64 - scene.center_x_px) * 2f64.to_radians().tan()) as usize;
        for yy in y + 3..y + 7 {
            img.data_mut()[yy * w + x] = 255;
        }
    }
    let r = find_cross(
        &img,
        &CrossParams {
            method: CenterMethod::Igcf,
            ..Default::default()
        },
    )
    .unwrap();
    let flagged: Vec<f64> = r
        .h_line
        .points
        .iter()
        .filter(|p| !p.inlier)
        .map(|p| p.point.x_px)
        .collect();
    assert!(
        flagged.iter().any(|&x| (60.0..66.0).contains(&x)),
        "{flagged:?}"
    );
    assert!((r.geometry.center_y_px - scene.center_y_px).abs() < 0.01);
}

/// The error of `img` with the default method; every other method must
/// give the same one (bad input is refused by the segmentation, before any
/// section method runs, so no method can panic or return NaN on it).
fn err_of(img: &GrayImage) -> StripeError {
    let err = |method| match find_cross(
        img,
        &CrossParams {
            method,
            ..Default::default()
        },
    ) {
        Err(e) => e,
        Ok(r) => panic!("{method:?}: expected an error, got {:?}", r.geometry),
    };
    let e = err(CenterMethod::default());
    for method in CenterMethod::ALL {
        assert_eq!(err(method), e, "{method:?}");
    }
    e
}

#[test]
fn blank_white_and_black_images_have_no_contrast() {
    for v in [0, 255] {
        let img = GrayImage::filled(320, 240, BitDepth::Eight, v).unwrap();
        assert!(
            matches!(err_of(&img), StripeError::NoContrast { .. }),
            "{v}"
        );
    }
    let img = GrayImage::filled(320, 240, BitDepth::Sixteen, 65535).unwrap();
    assert!(matches!(err_of(&img), StripeError::NoContrast { .. }));
}

#[test]
fn noise_only_image_has_no_stripe() {
    let mut scene = small_scene(6);
    scene.h_peak_gray = 0.0;
    scene.v_peak_gray = 0.0;
    scene.sensor.gradient_x_gray_per_px = 0.05;
    let img = render_cross(&scene).unwrap();
    assert!(
        matches!(err_of(&img), StripeError::NoStripe { .. }),
        "{:?}",
        err_of(&img)
    );
    // The same at 16 bit.
    scene.sensor.depth = BitDepth::Sixteen;
    scene.sensor.background_gray *= 257.0;
    scene.sensor.noise_gray *= 257.0;
    scene.sensor.gradient_x_gray_per_px *= 257.0;
    scene.sensor.gradient_y_gray_per_px *= 257.0;
    let img = render_cross(&scene).unwrap();
    assert!(
        matches!(err_of(&img), StripeError::NoStripe { .. }),
        "{:?}",
        err_of(&img)
    );
}

#[test]
fn one_stripe_is_refused() {
    for tilt in [0.0, 4.0] {
        let mut scene = small_scene(7);
        scene.v_peak_gray = 0.0;
        scene.h_angle_deg = tilt;
        let img = render_cross(&scene).unwrap();
        assert_eq!(
            err_of(&img),
            StripeError::OneStripe {
                found: "horizontal"
            },
            "tilt {tilt}"
        );
        let mut scene = small_scene(7);
        scene.h_peak_gray = 0.0;
        scene.v_angle_deg = tilt;
        let img = render_cross(&scene).unwrap();
        assert_eq!(
            err_of(&img),
            StripeError::OneStripe { found: "vertical" },
            "tilt {tilt}"
        );
    }
}

#[test]
fn parallel_stripes_are_refused() {
    let scene = small_scene(8);
    let line = |y: f64, dir: f64| LaserStripe {
        point_x_px: 200.0,
        point_y_px: y,
        direction_deg: dir,
        sigma_px: 3.0,
        peak_gray: 400.0,
    };
    let img = render_stripes(&[line(100.0, 1.0), line(180.0, 1.0)], &scene.sensor).unwrap();
    assert_eq!(
        err_of(&img),
        StripeError::ParallelStripes {
            direction: "horizontal"
        }
    );
    // With a vertical stripe as well: still not one cross.
    let img = render_stripes(
        &[line(100.0, 1.0), line(180.0, 1.0), line(150.0, 91.0)],
        &scene.sensor,
    )
    .unwrap();
    assert_eq!(
        err_of(&img),
        StripeError::ParallelStripes {
            direction: "horizontal"
        }
    );
    let img = render_stripes(
        &[
            line(150.0, 90.0),
            LaserStripe {
                point_x_px: 300.0,
                ..line(150.0, 90.0)
            },
        ],
        &scene.sensor,
    )
    .unwrap();
    assert_eq!(
        err_of(&img),
        StripeError::ParallelStripes {
            direction: "vertical"
        }
    );
}

#[test]
fn tiny_images_and_bad_parameters_are_errors() {
    for (w, h) in [(1, 1), (3, 200), (200, 3), (12, 12)] {
        let data: Vec<u16> = (0..w * h).map(|i| ((i * 37) % 256) as u16).collect();
        let img = GrayImage::from_vec(w, h, BitDepth::Eight, data).unwrap();
        // No contrast at all, or a threshold no run of a stripe clears.
        assert!(
            matches!(
                find_cross(&img, &CrossParams::default()),
                Err(StripeError::NoContrast { .. } | StripeError::NoStripe { .. })
            ),
            "{w}x{h}"
        );
    }
    let img = render_cross(&small_scene(9)).unwrap();
    let bad = CrossParams {
        bisquare_c: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        find_cross(&img, &bad),
        Err(StripeError::InvalidParameter { .. })
    ));
}
