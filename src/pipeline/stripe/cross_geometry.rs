//! The cross: centre, tilt and perpendicularity from two fitted centrelines.
//!
//! Seed 000, "Cross Center Location and Angle Calculation": "The center of
//! the cross pattern is defined as the intersection point of the fitted
//! horizontal and vertical centerlines ... the final reported angle is the
//! average of the angles derived from the horizontal and vertical lines."
//!
//! # Angles (FORMATS.md `cross`)
//!
//! The horizontal line's direction `(cos h, sin h)` gives
//! `h = atan2(d_y, d_x)` (oriented `d_x > 0`); the vertical line's
//! direction `(−sin v, cos v)` gives `v = atan2(−d_x, d_y)` (oriented
//! `d_y > 0`). Both are positive from +x towards +y, so a rigid rotation θ
//! of a perpendicular cross gives `h = v = θ`, and the tilt is
//! `(h + v)/2`. The angle between the lines is `90° + v − h`; the
//! *perpendicularity* diagnostic is `v − h` (0 for a perpendicular cross;
//! the laser fans' non-orthogonality and the camera's shear show up here,
//! and averaging h and v cancels them to first order in the tilt).
//!
//! # Centre
//!
//! Each line is `n_k · (p − c_k) = 0`. The intersection solves the 2x2
//! system `[n_1; n_2] p = [n_1·c_1; n_2·c_2]`, which is singular exactly for
//! parallel lines (refused before). The determinant is `sin` of the angle
//! between the lines, ≈ 1 for a cross.
//!
//! # Uncertainty
//!
//! Each line fit gives independent 1-sigma errors of its normal offset at
//! its centroid `c_k` and of its angle (see [`super::bisquare_line`]). The
//! centre's 2x2 covariance is `J diag(σ_o1², σ_θ1², σ_o2², σ_θ2²) Jᵀ` with
//! `J` the Jacobian of the intersection with respect to the four line
//! parameters (evaluated by central differences of the exact
//! intersection: the map is smooth and the steps tiny). The tilt's 1-sigma
//! is `½ sqrt(σ_θ1² + σ_θ2²)`, the perpendicularity's `sqrt(σ_θ1² + σ_θ2²)`.

use super::bisquare_line::LineFit;

/// Centre, angles and their 1-sigma uncertainties.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CrossGeometry {
    /// Centre x (px).
    pub center_x_px: f64,
    /// Centre y (px).
    pub center_y_px: f64,
    /// 1-sigma of the centre's x (px).
    pub sigma_center_x_px: f64,
    /// 1-sigma of the centre's y (px).
    pub sigma_center_y_px: f64,
    /// Correlation coefficient of the centre's x and y errors.
    pub center_correlation: f64,
    /// Horizontal line direction from +x (deg).
    pub h_angle_deg: f64,
    /// Vertical line direction from +y (deg).
    pub v_angle_deg: f64,
    /// 1-sigma of `h_angle_deg` (deg).
    pub sigma_h_angle_deg: f64,
    /// 1-sigma of `v_angle_deg` (deg).
    pub sigma_v_angle_deg: f64,
    /// Tilt: mean of the two angles (deg).
    pub tilt_deg: f64,
    /// 1-sigma of the tilt (deg).
    pub sigma_tilt_deg: f64,
    /// `v_angle_deg − h_angle_deg` (deg): 0 for perpendicular lines.
    pub perpendicularity_deg: f64,
    /// 1-sigma of the perpendicularity (deg).
    pub sigma_perpendicularity_deg: f64,
}

/// A line as (point, angle of the direction from +x in rad).
#[derive(Debug, Clone, Copy)]
struct PointAngle {
    x: f64,
    y: f64,
    phi: f64,
}

fn intersect(a: PointAngle, b: PointAngle) -> Option<(f64, f64)> {
    let (n1x, n1y) = (-a.phi.sin(), a.phi.cos());
    let (n2x, n2y) = (-b.phi.sin(), b.phi.cos());
    let det = n1x * n2y - n1y * n2x;
    if det.abs() < 1e-9 {
        return None;
    }
    let (r1, r2) = (n1x * a.x + n1y * a.y, n2x * b.x + n2y * b.y);
    Some(((r1 * n2y - n1y * r2) / det, (n1x * r2 - r1 * n2x) / det))
}

/// The cross from the horizontal and the vertical line fit; `None` if the
/// lines are parallel (no intersection).
pub fn cross_from_lines(h: &LineFit, v: &LineFit) -> Option<CrossGeometry> {
    let (hdx, hdy) = if h.dir_x >= 0.0 {
        (h.dir_x, h.dir_y)
    } else {
        (-h.dir_x, -h.dir_y)
    };
    let (vdx, vdy) = if v.dir_y >= 0.0 {
        (v.dir_x, v.dir_y)
    } else {
        (-v.dir_x, -v.dir_y)
    };
    let lh = PointAngle {
        x: h.point_x_px,
        y: h.point_y_px,
        phi: hdy.atan2(hdx),
    };
    let lv = PointAngle {
        x: v.point_x_px,
        y: v.point_y_px,
        phi: vdy.atan2(vdx),
    };
    let (cx, cy) = intersect(lh, lv)?;
    // Jacobian columns: offset of h, angle of h, offset of v, angle of v.
    let shift = |l: PointAngle, d_offset: f64, d_phi: f64| PointAngle {
        x: l.x - d_offset * l.phi.sin(),
        y: l.y + d_offset * l.phi.cos(),
        phi: l.phi + d_phi,
    };
    let eps = 1e-6;
    let mut jac = [[0.0f64; 2]; 4];
    for (k, column) in jac.iter_mut().enumerate() {
        let (mut hp, mut hm, mut vp, mut vm) = (lh, lh, lv, lv);
        match k {
            0 => {
                hp = shift(lh, eps, 0.0);
                hm = shift(lh, -eps, 0.0);
            }
            1 => {
                hp = shift(lh, 0.0, eps);
                hm = shift(lh, 0.0, -eps);
            }
            2 => {
                vp = shift(lv, eps, 0.0);
                vm = shift(lv, -eps, 0.0);
            }
            _ => {
                vp = shift(lv, 0.0, eps);
                vm = shift(lv, 0.0, -eps);
            }
        }
        let p = intersect(hp, vp)?;
        let m = intersect(hm, vm)?;
        *column = [(p.0 - m.0) / (2.0 * eps), (p.1 - m.1) / (2.0 * eps)];
    }
    let (h_offset, h_angle) = h.sigmas();
    let (v_offset, v_angle) = v.sigmas();
    let var = [
        h_offset.powi(2),
        h_angle.powi(2),
        v_offset.powi(2),
        v_angle.powi(2),
    ];
    let mut cov = [[0.0f64; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            cov[r][c] = (0..4).map(|k| jac[k][r] * var[k] * jac[k][c]).sum();
        }
    }
    let h_angle_deg = hdy.atan2(hdx).to_degrees();
    let v_angle_deg = (-vdx).atan2(vdy).to_degrees();
    let (sh, sv) = (h_angle.to_degrees(), v_angle.to_degrees());
    let (sx, sy) = (cov[0][0].sqrt(), cov[1][1].sqrt());
    Some(CrossGeometry {
        center_x_px: cx,
        center_y_px: cy,
        sigma_center_x_px: sx,
        sigma_center_y_px: sy,
        center_correlation: if sx > 0.0 && sy > 0.0 {
            cov[0][1] / (sx * sy)
        } else {
            0.0
        },
        h_angle_deg,
        v_angle_deg,
        sigma_h_angle_deg: sh,
        sigma_v_angle_deg: sv,
        tilt_deg: 0.5 * (h_angle_deg + v_angle_deg),
        sigma_tilt_deg: 0.5 * (sh * sh + sv * sv).sqrt(),
        perpendicularity_deg: v_angle_deg - h_angle_deg,
        sigma_perpendicularity_deg: (sh * sh + sv * sv).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(px: f64, py: f64, angle_deg: f64, so: f64, sa: f64) -> LineFit {
        let a = angle_deg.to_radians();
        LineFit {
            point_x_px: px,
            point_y_px: py,
            dir_x: a.cos(),
            dir_y: a.sin(),
            residuals_px: vec![],
            weights: vec![],
            inliers: 100,
            scale_px: 0.1,
            rms_px: 0.1,
            sigma_offset_px: so,
            sigma_angle_rad: sa,
            residual_autocorrelation: 0.0,
            batch_sigma_offset_px: None,
            batch_sigma_angle_rad: None,
            iterations: 1,
            converged: true,
        }
    }

    #[test]
    fn intersection_and_angles_follow_formats_md() {
        // h through (10, 20) at 2°, v through (50, 0) at 90° + 3°.
        let h = line(10.0, 20.0, 2.0, 0.0, 0.0);
        let v = line(50.0, 0.0, 93.0, 0.0, 0.0);
        let c = cross_from_lines(&h, &v).unwrap();
        assert!((c.h_angle_deg - 2.0).abs() < 1e-12);
        assert!((c.v_angle_deg - 3.0).abs() < 1e-12);
        assert!((c.tilt_deg - 2.5).abs() < 1e-12);
        assert!((c.perpendicularity_deg - 1.0).abs() < 1e-12);
        // The centre is on both lines.
        let on = |l: &LineFit| {
            (-l.dir_y) * (c.center_x_px - l.point_x_px) + l.dir_x * (c.center_y_px - l.point_y_px)
        };
        assert!(on(&h).abs() < 1e-9 && on(&v).abs() < 1e-9);
        // Flipped directions give the same answer.
        let v_flipped = line(50.0, 0.0, -87.0, 0.0, 0.0);
        let c2 = cross_from_lines(&h, &v_flipped).unwrap();
        assert!((c2.v_angle_deg - 3.0).abs() < 1e-12);
    }

    #[test]
    fn centre_uncertainty_of_a_perpendicular_cross() {
        // Lines through the centre: the centre's y error is the h line's
        // offset error, its x error the v line's (angle errors have no lever
        // arm when the centroids are at the centre).
        let h = line(0.0, 0.0, 0.0, 0.003, 1e-5);
        let v = line(0.0, 0.0, 90.0, 0.004, 2e-5);
        let c = cross_from_lines(&h, &v).unwrap();
        assert!((c.sigma_center_y_px - 0.003).abs() < 1e-7, "{c:?}");
        assert!((c.sigma_center_x_px - 0.004).abs() < 1e-7, "{c:?}");
        // Centroid 100 px away along the h line: the angle error moves the
        // centre by 100 px · 1e-5 rad in y.
        let h = line(100.0, 0.0, 0.0, 0.0, 1e-5);
        let v = line(0.0, 0.0, 90.0, 0.0, 0.0);
        let c = cross_from_lines(&h, &v).unwrap();
        assert!((c.sigma_center_y_px - 1e-3).abs() < 1e-7, "{c:?}");
        assert!((c.sigma_tilt_deg - 0.5 * 1e-5f64.to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn parallel_lines_have_no_cross() {
        let a = line(0.0, 0.0, 1.0, 0.0, 0.0);
        let b = line(0.0, 30.0, 1.0, 0.0, 0.0);
        assert!(cross_from_lines(&a, &b).is_none());
    }
}
