use super::*;

fn distorted() -> ImageFromScreen {
    let mut m = ImageFromScreen::square_on(1280, 960, 8.0);
    m.homography = [[8.1, 0.05, 641.0], [-0.03, 7.95, 478.0], [2e-5, -1e-5, 1.0]];
    m.distortion = LensDistortion {
        k1: -0.08,
        k2: 0.02,
        p1: 3e-4,
        p2: -2e-4,
        k3: 0.0,
    };
    m
}

#[test]
fn screen_and_image_points_round_trip() {
    let m = distorted();
    for &(u, v) in &[(0.0, 0.0), (60.0, -45.0), (-70.0, 50.0), (12.3, 4.5)] {
        let s = Vector2::new(u, v);
        let x = m.image_from_screen(s).unwrap();
        let back = m.screen_from_image(x).unwrap();
        assert!((back - s).norm() < 1e-10, "{s:?} -> {x:?} -> {back:?}");
    }
}

#[test]
fn analytic_jacobian_matches_differences() {
    let m = distorted();
    let s = Vector2::new(40.0, -30.0);
    let (_, jac) = m.map_with_jacobian(s).unwrap();
    let h = 1e-5;
    for k in 0..2 {
        let mut d = Vector2::zeros();
        d[k] = h;
        let num =
            (m.image_from_screen(s + d).unwrap() - m.image_from_screen(s - d).unwrap()) / (2.0 * h);
        // Central differences of a smooth map with h = 1e-5 mm are good
        // to ~1e-8 relative; the pixel scale is ~8 px/mm.
        assert!(
            (num - jac.column(k)).norm() < 1e-6,
            "{num} vs {}",
            jac.column(k)
        );
    }
}

#[test]
fn crosses_round_trip_through_the_camera() {
    let m = distorted();
    let cross = ScreenCross {
        center_mm: [33.0, -21.0],
        h_tilt_rad: 0.07,
        v_tilt_rad: 0.071,
    };
    let image = m.image_cross_from_screen(ScreenId::P, &cross).unwrap();
    let back = m.screen_cross_from_image(ScreenId::P, &image).unwrap();
    assert!((back.center_mm[0] - 33.0).abs() < 1e-10);
    assert!((back.center_mm[1] + 21.0).abs() < 1e-10);
    assert!((back.h_tilt_rad - 0.07).abs() < 1e-12);
    assert!((back.v_tilt_rad - 0.071).abs() < 1e-12);
}

#[test]
fn a_rotated_cross_has_equal_angles() {
    let m = ImageFromScreen::square_on(1280, 960, 8.0);
    let cross = ScreenCross {
        center_mm: [0.0, 0.0],
        h_tilt_rad: 0.1,
        v_tilt_rad: 0.1,
    };
    let image = m.image_cross_from_screen(ScreenId::K, &cross).unwrap();
    assert!((image.h_angle_deg - 0.1f64.to_degrees()).abs() < 1e-12);
    assert!((image.v_angle_deg - 0.1f64.to_degrees()).abs() < 1e-12);
}

#[test]
fn a_cross_off_the_image_names_the_screen() {
    let m = ImageFromScreen::square_on(1280, 960, 8.0);
    let cross = ScreenCross {
        center_mm: [100.0, 0.0],
        h_tilt_rad: 0.0,
        v_tilt_rad: 0.0,
    };
    let err = m.image_cross_from_screen(ScreenId::Q, &cross).unwrap_err();
    assert!(matches!(
        err,
        LaserCrossError::CrossOffScreen {
            screen: ScreenId::Q,
            ..
        }
    ));
    assert!(err.to_string().contains("q (Z beam)"), "{err}");
    let image = ImageCross {
        center_px: [1400.0, 10.0],
        h_angle_deg: 0.0,
        v_angle_deg: 0.0,
    };
    assert!(matches!(
        m.screen_cross_from_image(ScreenId::K, &image),
        Err(LaserCrossError::CrossOffScreen {
            screen: ScreenId::K,
            ..
        })
    ));
    let nan = ImageCross {
        center_px: [f64::NAN, 10.0],
        h_angle_deg: 0.0,
        v_angle_deg: 0.0,
    };
    assert!(matches!(
        m.screen_cross_from_image(ScreenId::K, &nan),
        Err(LaserCrossError::NotFinite {
            screen: ScreenId::K,
            ..
        })
    ));
}

#[test]
fn singular_homographies_are_refused() {
    let mut m = ImageFromScreen::square_on(1280, 960, 8.0);
    m.homography = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]];
    assert!(m.validate().unwrap_err().contains("singular"));
    m.homography[0][0] = f64::NAN;
    assert!(m.validate().unwrap_err().contains("finite"));
}
