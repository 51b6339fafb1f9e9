//! The image of a circular dot: an ellipse whose centre is *not* the image
//! of the circle's centre.
//!
//! # Math
//!
//! Near a dot, the map from the screen to the image is replaced by its
//! tangent homography P = A H (see
//! [`ImageFromScreen::tangent_homography`]): H the screen's homography and
//! A the affine first-order expansion of the lens distortion about the
//! dot's ideal image. A circle of centre (u₀, v₀) and radius r is the conic
//!
//! C = [[1, 0, −u₀], [0, 1, −v₀], [−u₀, −v₀, u₀² + v₀² − r²]],
//!
//! and a point conic maps under x' = P x as C' = P⁻ᵀ C P⁻¹ (Hartley &
//! Zisserman, *Multiple View Geometry*, 2nd ed., §2.2.3, result 2.13). C'
//! is an ellipse; under perspective its centre differs from P (u₀, v₀) by
//! about r² times the perspective gradient (Heikkilä, "Geometric camera
//! calibration using circular control points", IEEE PAMI 22(10), 2000,
//! §3). Target localisation measures the ellipse centre, so the screen
//! calibration corrects every measured centre by the [`centre_bias_px`]
//! of its dot under the current estimate of the map.
//!
//! # What the tangent map leaves out
//!
//! The second-order term of the distortion across the dot: for a radial
//! k1 over the normalising length f it bends the outline by about
//! 3 |k1| ρ r² / f (ρ the normalised radius), 0.001 px for the virtual
//! rig's |k1| ≤ 0.008 and a 20 px dot at the field edge (measured by
//! `the_tangent_map_bounds_the_true_outline` below).

use nalgebra::{Matrix3, Vector2};

use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::targets::conic::Conic;
use crate::pipeline::targets::Ellipse;

/// The image ellipse of the circle of `radius_mm` about `center_mm` on the
/// screen, through the tangent homography at its centre. `None` if the map
/// is singular there or the image is not a real ellipse.
pub fn circle_image_ellipse(
    map: &ImageFromScreen,
    center_mm: Vector2<f64>,
    radius_mm: f64,
) -> Option<Ellipse> {
    let p = map.tangent_homography(center_mm)?;
    let p_inv = p.try_inverse()?;
    let (u0, v0) = (center_mm.x, center_mm.y);
    let circle = Matrix3::new(
        1.0,
        0.0,
        -u0,
        0.0,
        1.0,
        -v0,
        -u0,
        -v0,
        u0 * u0 + v0 * v0 - radius_mm * radius_mm,
    );
    let image = p_inv.transpose() * circle * p_inv;
    Conic::from_matrix(&image).to_ellipse().ok()
}

/// The centre of the image ellipse of a dot minus the image of the dot's
/// centre (px): what target localisation reports on top of the point the
/// calibration models.
pub fn centre_bias_px(
    map: &ImageFromScreen,
    center_mm: Vector2<f64>,
    radius_mm: f64,
) -> Option<Vector2<f64>> {
    let ellipse = circle_image_ellipse(map, center_mm, radius_mm)?;
    let point = map.image_from_screen(center_mm)?;
    Some(Vector2::new(ellipse.x, ellipse.y) - point)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::lasercross::image_from_screen::LensDistortion;
    use nalgebra::Vector3;

    /// A homography applied to a screen point (px).
    fn apply(p: &Matrix3<f64>, s: Vector2<f64>) -> Vector2<f64> {
        let x = p * Vector3::new(s.x, s.y, 1.0);
        Vector2::new(x.x / x.z, x.y / x.z)
    }

    fn oblique(k1: f64) -> ImageFromScreen {
        let mut m = ImageFromScreen::square_on(2448, 2048, 20.0);
        // A camera ~35° off the screen normal: a strong perspective
        // gradient (h20 = 1.2e-3 /mm).
        m.homography = [
            [16.0, 0.4, 1224.0],
            [-0.3, 20.0, 1024.0],
            [1.2e-3, 1e-4, 1.0],
        ];
        m.distortion = LensDistortion {
            k1,
            ..Default::default()
        };
        m
    }

    /// Boundary points of a circle mapped by the exact map, and their
    /// largest algebraic distance (px) from the ellipse.
    fn outline_error_px(map: &ImageFromScreen, c: Vector2<f64>, r: f64) -> f64 {
        let e = circle_image_ellipse(map, c, r).unwrap();
        let conic = Conic::from_ellipse(&e);
        let mut worst = 0.0f64;
        for k in 0..360 {
            let t = (k as f64).to_radians();
            let s = c + Vector2::new(t.cos(), t.sin()) * r;
            let x = map.image_from_screen(s).unwrap();
            // First-order distance to the conic: F / |∇F|.
            let [a, b, cc, d, ee, _] = conic.theta;
            let g = Vector2::new(2.0 * a * x.x + b * x.y + d, b * x.x + 2.0 * cc * x.y + ee);
            worst = worst.max((conic.eval(x.x, x.y) / g.norm()).abs());
        }
        worst
    }

    #[test]
    fn without_distortion_the_ellipse_is_the_exact_image() {
        let map = oblique(0.0);
        let c = Vector2::new(40.0, -30.0);
        let err = outline_error_px(&map, c, 1.5);
        assert!(err < 1e-9, "{err} px");
        // The tangent homography is the homography itself.
        let p = map.tangent_homography(c).unwrap();
        let x = apply(&p, Vector2::new(41.0, -29.0));
        let exact = map.image_from_screen(Vector2::new(41.0, -29.0)).unwrap();
        assert!((x - exact).norm() < 1e-9);
    }

    #[test]
    fn the_tangent_map_bounds_the_true_outline() {
        // The virtual rig's lens (k1 = -0.008), a 1 mm dot (20 px) at the
        // field corner: 3 |k1| ρ r² / f = 3 · 0.008 · 0.65 · 400 / 2448
        // = 0.0025 px bounds the outline's deviation.
        let map = oblique(-0.008);
        let c = Vector2::new(55.0, 45.0);
        let err = outline_error_px(&map, c, 1.0);
        println!("tangent-map outline error, k1 = -0.008, 20 px dot at the corner: {err:.5} px");
        assert!(err < 0.0025, "{err} px");
    }

    #[test]
    fn the_ellipse_centre_is_the_image_of_the_vanishing_lines_pole() {
        // Without distortion the image ellipse's centre is the image of the
        // pole, with respect to the circle, of the screen line that maps to
        // the image's line at infinity (H's third row, a u + b v + c = 0):
        // for a circle of radius r about the origin the pole is
        // (−a r²/c, −b r²/c).
        let map = oblique(0.0);
        let r = 1.5;
        let b = centre_bias_px(&map, Vector2::new(0.0, 0.0), r).unwrap();
        let [a, bb, c] = map.homography[2];
        let pole = Vector2::new(-a * r * r / c, -bb * r * r / c);
        let h = map.homography_matrix();
        let expected = apply(&h, pole) - apply(&h, Vector2::zeros());
        println!(
            "perspective bias of a 1.5 mm dot at h20 = 1.2e-3 /mm: ({:.4}, {:.4}) px",
            b.x, b.y
        );
        assert!((b - expected).norm() < 1e-9, "{b} vs {expected}");
        assert!(b.norm() > 0.03, "{b}");
    }

    #[test]
    fn a_singular_map_gives_none() {
        let mut map = oblique(0.0);
        map.homography = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]];
        assert!(circle_image_ellipse(&map, Vector2::new(1.0, 1.0), 1.0).is_none());
        assert!(centre_bias_px(&map, Vector2::new(1.0, 1.0), 1.0).is_none());
    }
}
