//! The mapping from a screen's plane (u, v in mm) to its camera image
//! (pixels), and the conversion of a laser cross between the two.
//!
//! # Model
//!
//! A flat screen seen by a pinhole camera is a plane-to-plane projective
//! map, a homography H (3x3, defined up to scale): the ideal pixel is
//! x' = (H [u v 1]ᵀ)₀,₁ / (H [u v 1]ᵀ)₂. The lens then distorts it with the
//! Brown–Conrady/OpenCV model in normalised coordinates
//! n = (x' − c) / f (c the distortion centre, f a fixed normalising length
//! in pixels, about the focal length):
//!
//! r² = n_x² + n_y², ρ = 1 + k1 r² + k2 r⁴ + k3 r⁶,
//! n_d = (n_x ρ + 2 p1 n_x n_y + p2 (r² + 2 n_x²),
//!        n_y ρ + p1 (r² + 2 n_y²) + 2 p2 n_x n_y),
//!
//! and the pixel is x = c + f n_d (FORMATS.md camera conventions). c and f
//! are fixed, not fitted: with a free homography the distortion centre is
//! nearly degenerate with H, and f only scales the coefficients.
//!
//! # Crosses
//!
//! A cross is its centre and the directions of its two lines. The centre
//! maps through the map itself; a direction maps through the map's
//! Jacobian J = ∂x/∂(u, v) at the centre. Under lens distortion a straight
//! screen line images as a curve, and the best straight line through it is
//! not its tangent at the centre (0.4 px and 280″ off on an oblique camera
//! with k1 ≈ −0.007). So the measurement does not fit lines in the
//! distorted image: the stripe centres are undistorted first
//! ([`ImageFromScreen::ideal_from_image`], the stripe module's
//! `undistorted_cross`), the lines are fitted in the *ideal* image, where
//! they are straight, and [`ImageFromScreen::screen_cross_from_ideal`]
//! maps the ideal cross through H⁻¹, exact for the whole lines.
//! [`ImageFromScreen::screen_cross_from_image`] (centre and tangents of a
//! distorted-image cross) remains for crosses given as numbers.
//!
//! A lens model that cannot be inverted over its image (the Newton
//! undistortion diverges or lands on a fold) is refused by
//! [`ImageFromScreen::validate`].
//!
//! Angles follow FORMATS.md: the horizontal line's angle from +x, the
//! vertical line's angle from +y, both positive from +x towards +y; on the
//! screen the same with (u, v) in place of (x, y). For a rigidly rotated
//! cross the two angles are equal.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::{LaserCrossError, ScreenId};

/// OpenCV/Brown–Conrady lens distortion coefficients (dimensionless, in
/// normalised coordinates).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LensDistortion {
    /// Radial r² coefficient.
    pub k1: f64,
    /// Radial r⁴ coefficient.
    pub k2: f64,
    /// Tangential coefficient p1.
    pub p1: f64,
    /// Tangential coefficient p2.
    pub p2: f64,
    /// Radial r⁶ coefficient.
    pub k3: f64,
}

impl LensDistortion {
    /// Distorts a normalised point; returns it and the 2x2 Jacobian.
    pub fn distort(&self, n: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let rho = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let drho = self.k1 + 2.0 * self.k2 * r2 + 3.0 * self.k3 * r2 * r2;
        let xd = x * rho + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * rho + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        let cross = 2.0 * x * y * drho + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let jac = Matrix2::new(
            rho + 2.0 * x * x * drho + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            cross,
            cross,
            rho + 2.0 * y * y * drho + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (Vector2::new(xd, yd), jac)
    }

    fn as_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }
}

/// The map from a screen's plane (mm) to its camera's pixels: a homography
/// followed by lens distortion (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageFromScreen {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// H, row-major: screen (u, v, 1) in mm to ideal (undistorted) pixels.
    pub homography: [[f64; 3]; 3],
    /// Distortion centre c (px).
    pub distortion_center_px: [f64; 2],
    /// Normalising length f (px).
    pub distortion_scale_px: f64,
    /// Lens distortion.
    pub distortion: LensDistortion,
}

impl ImageFromScreen {
    /// A distortion-free camera looking square-on at the screen: `scale`
    /// px/mm, the screen origin at the image centre, u along +x, v along +y.
    pub fn square_on(width_px: u32, height_px: u32, px_per_mm: f64) -> Self {
        let cx = (width_px as f64 - 1.0) / 2.0;
        let cy = (height_px as f64 - 1.0) / 2.0;
        Self {
            width_px,
            height_px,
            homography: [[px_per_mm, 0.0, cx], [0.0, px_per_mm, cy], [0.0, 0.0, 1.0]],
            distortion_center_px: [cx, cy],
            distortion_scale_px: width_px as f64,
            distortion: LensDistortion::default(),
        }
    }

    /// H as a matrix.
    pub fn homography_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.homography[i][j])
    }

    /// Checks that every number is finite, H is invertible and the sizes
    /// are positive.
    pub fn validate(&self) -> Result<(), String> {
        let h = self.homography_matrix();
        if !h.iter().all(|v| v.is_finite()) {
            return Err("homography is not finite".into());
        }
        let det = h.determinant();
        if det.abs() <= 1e-12 * h.norm().powi(3) {
            return Err("homography is singular".into());
        }
        if self.width_px == 0 || self.height_px == 0 {
            return Err("image size is zero".into());
        }
        let c = self.distortion_center_px;
        if !(c[0].is_finite() && c[1].is_finite()) {
            return Err("distortion centre is not finite".into());
        }
        if !(self.distortion_scale_px.is_finite() && self.distortion_scale_px > 0.0) {
            return Err("distortion scale must be positive".into());
        }
        if !self.distortion.as_array().iter().all(|v| v.is_finite()) {
            return Err("distortion coefficients are not finite".into());
        }
        self.check_invertible()
    }

    /// The ideal pixel of a screen point and ∂(ideal px)/∂(u, v).
    fn ideal(&self, screen_mm: Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let h = self.homography_matrix();
        let p = h * Vector3::new(screen_mm.x, screen_mm.y, 1.0);
        if p.z.abs() < 1e-12 * p.norm() || !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        let x = Vector2::new(p.x / p.z, p.y / p.z);
        let w2 = p.z * p.z;
        let jac = Matrix2::new(
            (h[(0, 0)] * p.z - p.x * h[(2, 0)]) / w2,
            (h[(0, 1)] * p.z - p.x * h[(2, 1)]) / w2,
            (h[(1, 0)] * p.z - p.y * h[(2, 0)]) / w2,
            (h[(1, 1)] * p.z - p.y * h[(2, 1)]) / w2,
        );
        Some((x, jac))
    }

    /// The pixel of a screen point and the Jacobian ∂px/∂(u, v) (px/mm).
    /// `None` if the point maps to infinity.
    pub fn map_with_jacobian(
        &self,
        screen_mm: Vector2<f64>,
    ) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let (ideal, jh) = self.ideal(screen_mm)?;
        let c = Vector2::from(self.distortion_center_px);
        let f = self.distortion_scale_px;
        let (nd, jd) = self.distortion.distort((ideal - c) / f);
        Some((c + nd * f, jd * jh))
    }

    /// The tangent homography at a screen point: H followed by the
    /// first-order (affine) expansion of the distortion about the point's
    /// ideal image, x ≈ x_d + J_d (x_ideal − x_ideal(s)). It equals the map
    /// at the point and agrees with it to first order around it; without
    /// distortion it is H itself. `None` if the point maps to infinity.
    pub fn tangent_homography(&self, screen_mm: Vector2<f64>) -> Option<Matrix3<f64>> {
        let (ideal, _) = self.ideal(screen_mm)?;
        let c = Vector2::from(self.distortion_center_px);
        let f = self.distortion_scale_px;
        let (nd, jd) = self.distortion.distort((ideal - c) / f);
        let distorted = c + nd * f;
        let shift = distorted - jd * ideal;
        let affine = Matrix3::new(
            jd[(0, 0)],
            jd[(0, 1)],
            shift.x,
            jd[(1, 0)],
            jd[(1, 1)],
            shift.y,
            0.0,
            0.0,
            1.0,
        );
        Some(affine * self.homography_matrix())
    }

    /// The pixel of a screen point (`None` if it maps to infinity).
    pub fn image_from_screen(&self, screen_mm: Vector2<f64>) -> Option<Vector2<f64>> {
        self.map_with_jacobian(screen_mm).map(|(x, _)| x)
    }

    /// The ideal (undistorted, pinhole) pixel of a distorted pixel and the
    /// Jacobian ∂ideal/∂px: Newton iteration on the distortion. `None` if
    /// it does not converge (a pixel far outside the lens model's valid
    /// field) or converges onto a fold of the model (Jacobian determinant
    /// not positive).
    pub fn ideal_from_image(&self, image_px: Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let c = Vector2::from(self.distortion_center_px);
        let f = self.distortion_scale_px;
        let target = (image_px - c) / f;
        if !target.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut n = target;
        let mut converged = false;
        for _ in 0..30 {
            let (nd, jd) = self.distortion.distort(n);
            let step = jd.try_inverse()? * (target - nd);
            n += step;
            if !n.iter().all(|v| v.is_finite()) {
                return None;
            }
            if step.norm() < 1e-15 * (1.0 + n.norm()) {
                converged = true;
                break;
            }
        }
        let (nd, jd) = self.distortion.distort(n);
        if !converged && (nd - target).norm() > 1e-12 {
            return None;
        }
        if jd.determinant() <= 0.0 {
            return None;
        }
        Some((c + n * f, jd.try_inverse()?))
    }

    /// Checks that the lens model can be inverted over the whole image: the
    /// Newton undistortion converges, onto an unfolded part of the model,
    /// at every node of a 33 x 33 grid spanning the image to its corners,
    /// and each node's ideal point distorts back onto it. A distortion that
    /// folds over inside the image (large |k1| with the wrong k2, say)
    /// cannot be undistorted and is refused here, not at the first cross
    /// that lands there.
    pub fn check_invertible(&self) -> Result<(), String> {
        const NODES: u32 = 33;
        let (w, h) = (self.width_px as f64, self.height_px as f64);
        for j in 0..NODES {
            for i in 0..NODES {
                let px = Vector2::new(
                    -0.5 + w * i as f64 / (NODES - 1) as f64,
                    -0.5 + h * j as f64 / (NODES - 1) as f64,
                );
                let back = self.ideal_from_image(px).map(|(ideal, _)| {
                    let c = Vector2::from(self.distortion_center_px);
                    let f = self.distortion_scale_px;
                    c + self.distortion.distort((ideal - c) / f).0 * f
                });
                if !back.is_some_and(|b| (b - px).norm() < 1e-6) {
                    return Err(format!(
                        "the lens distortion cannot be inverted at pixel ({:.1}, {:.1}) of the {}x{} image (the iterative undistortion does not converge there)",
                        px.x, px.y, self.width_px, self.height_px
                    ));
                }
            }
        }
        Ok(())
    }

    /// The screen point of a (distorted) pixel: [`Self::ideal_from_image`],
    /// then H⁻¹. `None` if the undistortion does not converge.
    pub fn screen_from_image(&self, image_px: Vector2<f64>) -> Option<Vector2<f64>> {
        let (ideal, _) = self.ideal_from_image(image_px)?;
        self.screen_from_ideal(ideal)
    }

    /// The screen point of an ideal pixel (H⁻¹).
    pub fn screen_from_ideal(&self, ideal_px: Vector2<f64>) -> Option<Vector2<f64>> {
        let p = self.homography_matrix().try_inverse()? * Vector3::new(ideal_px.x, ideal_px.y, 1.0);
        if p.z.abs() < 1e-300 {
            return None;
        }
        let s = Vector2::new(p.x / p.z, p.y / p.z);
        s.iter().all(|v| v.is_finite()).then_some(s)
    }

    /// The ideal pixel of a screen point and ∂(ideal px)/∂(u, v) (px/mm):
    /// the homography alone. `None` if the point maps to infinity.
    pub fn ideal_with_jacobian(
        &self,
        screen_mm: Vector2<f64>,
    ) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.ideal(screen_mm)
    }

    /// Whether a pixel lies on the image (FORMATS.md pixel convention).
    pub fn contains(&self, image_px: Vector2<f64>) -> bool {
        image_px.x >= -0.5
            && image_px.y >= -0.5
            && image_px.x <= self.width_px as f64 - 0.5
            && image_px.y <= self.height_px as f64 - 0.5
    }

    /// The cross as the camera sees it, from the cross on the screen.
    pub fn image_cross_from_screen(
        &self,
        screen: ScreenId,
        cross: &ScreenCross,
    ) -> Result<ImageCross, LaserCrossError> {
        let c = Vector2::from(cross.center_mm);
        let (x, jac) = self
            .map_with_jacobian(c)
            .ok_or(LaserCrossError::CrossOffScreen {
                screen,
                u: c.x,
                v: c.y,
                unit: "mm",
            })?;
        if !self.contains(x) {
            return Err(LaserCrossError::CrossOffScreen {
                screen,
                u: x.x,
                v: x.y,
                unit: "px",
            });
        }
        let h = jac * h_direction(cross.h_tilt_rad);
        let v = jac * v_direction(cross.v_tilt_rad);
        Ok(ImageCross {
            center_px: [x.x, x.y],
            h_angle_deg: h_tilt_rad(h).to_degrees(),
            v_angle_deg: v_tilt_rad(v).to_degrees(),
        })
    }

    /// The cross on the screen, from the cross the camera sees.
    pub fn screen_cross_from_image(
        &self,
        screen: ScreenId,
        cross: &ImageCross,
    ) -> Result<ScreenCross, LaserCrossError> {
        let x = Vector2::from(cross.center_px);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LaserCrossError::NotFinite {
                screen,
                what: "centre",
            });
        }
        if !(cross.h_angle_deg.is_finite() && cross.v_angle_deg.is_finite()) {
            return Err(LaserCrossError::NotFinite {
                screen,
                what: "angle",
            });
        }
        let off = LaserCrossError::CrossOffScreen {
            screen,
            u: x.x,
            v: x.y,
            unit: "px",
        };
        if !self.contains(x) {
            return Err(off);
        }
        let c = self.screen_from_image(x).ok_or(off.clone())?;
        let (_, jac) = self.map_with_jacobian(c).ok_or(off.clone())?;
        let inv = jac.try_inverse().ok_or(off)?;
        let h = inv * h_direction(cross.h_angle_deg.to_radians());
        let v = inv * v_direction(cross.v_angle_deg.to_radians());
        Ok(ScreenCross {
            center_mm: [c.x, c.y],
            h_tilt_rad: h_tilt_rad(h),
            v_tilt_rad: v_tilt_rad(v),
        })
    }
}

impl crate::pipeline::stripe::undistorted_cross::Undistortion for ImageFromScreen {
    fn ideal_from_image(&self, image_px: Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        ImageFromScreen::ideal_from_image(self, image_px)
    }
}

impl ImageFromScreen {
    /// The cross in the ideal (undistorted) image of a screen cross: H maps
    /// the screen lines to straight lines, so centre and directions are
    /// exact for the whole lines (the ideal pixels of the stripe module's
    /// [`crate::pipeline::stripe::undistorted_cross`]).
    pub fn ideal_cross_from_screen(
        &self,
        screen: ScreenId,
        cross: &ScreenCross,
    ) -> Result<ImageCross, LaserCrossError> {
        let c = Vector2::from(cross.center_mm);
        let (x, jac) = self.ideal(c).ok_or(LaserCrossError::CrossOffScreen {
            screen,
            u: c.x,
            v: c.y,
            unit: "mm",
        })?;
        let h = jac * h_direction(cross.h_tilt_rad);
        let v = jac * v_direction(cross.v_tilt_rad);
        Ok(ImageCross {
            center_px: [x.x, x.y],
            h_angle_deg: h_tilt_rad(h).to_degrees(),
            v_angle_deg: v_tilt_rad(v).to_degrees(),
        })
    }

    /// The cross on the screen from a cross measured in the ideal image
    /// (H⁻¹ of the centre, the inverse homography Jacobian for the
    /// directions: exact, since H maps lines to lines).
    pub fn screen_cross_from_ideal(
        &self,
        screen: ScreenId,
        cross: &ImageCross,
    ) -> Result<ScreenCross, LaserCrossError> {
        let x = Vector2::from(cross.center_px);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LaserCrossError::NotFinite {
                screen,
                what: "centre",
            });
        }
        if !(cross.h_angle_deg.is_finite() && cross.v_angle_deg.is_finite()) {
            return Err(LaserCrossError::NotFinite {
                screen,
                what: "angle",
            });
        }
        let off = LaserCrossError::CrossOffScreen {
            screen,
            u: x.x,
            v: x.y,
            unit: "px",
        };
        let c = self.screen_from_ideal(x).ok_or(off.clone())?;
        let (_, jac) = self.ideal(c).ok_or(off.clone())?;
        let inv = jac.try_inverse().ok_or(off)?;
        let h = inv * h_direction(cross.h_angle_deg.to_radians());
        let v = inv * v_direction(cross.v_angle_deg.to_radians());
        Ok(ScreenCross {
            center_mm: [c.x, c.y],
            h_tilt_rad: h_tilt_rad(h),
            v_tilt_rad: v_tilt_rad(v),
        })
    }
}

/// A laser cross as seen in a camera image: what the stripe module returns
/// per screen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImageCross {
    /// The intersection of the two stripe centre lines (px).
    pub center_px: [f64; 2],
    /// The horizontal stripe's direction from +x (deg, positive towards +y).
    pub h_angle_deg: f64,
    /// The vertical stripe's direction from +y (deg, positive from +x
    /// towards +y).
    pub v_angle_deg: f64,
}

/// A laser cross on a screen's plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScreenCross {
    /// The beam's hit point (u, v) in mm.
    pub center_mm: [f64; 2],
    /// The first fan's line direction from +u (rad, positive towards +v).
    pub h_tilt_rad: f64,
    /// The second fan's line direction from +v (rad, positive from +u
    /// towards +v).
    pub v_tilt_rad: f64,
}

impl ScreenCross {
    /// The cross of the nominal pose on an ideal screen: at the origin,
    /// untilted.
    pub const ZERO: ScreenCross = ScreenCross {
        center_mm: [0.0; 2],
        h_tilt_rad: 0.0,
        v_tilt_rad: 0.0,
    };
}

/// The unit direction of a horizontal line at `tilt` from +x (or +u).
pub fn h_direction(tilt_rad: f64) -> Vector2<f64> {
    Vector2::new(tilt_rad.cos(), tilt_rad.sin())
}

/// The unit direction of a vertical line at `tilt` from +y (or +v).
pub fn v_direction(tilt_rad: f64) -> Vector2<f64> {
    Vector2::new(-tilt_rad.sin(), tilt_rad.cos())
}

/// The tilt from +x of a (horizontal-ish) line direction, sign-normalised
/// so the direction points along +x: in (−90°, 90°].
pub fn h_tilt_rad(direction: Vector2<f64>) -> f64 {
    let d = if direction.x < 0.0 {
        -direction
    } else {
        direction
    };
    d.y.atan2(d.x)
}

/// The tilt from +y of a (vertical-ish) line direction, sign-normalised so
/// the direction points along +y.
pub fn v_tilt_rad(direction: Vector2<f64>) -> f64 {
    let d = if direction.y < 0.0 {
        -direction
    } else {
        direction
    };
    (-d.x).atan2(d.y)
}

#[cfg(test)]
mod tests;
