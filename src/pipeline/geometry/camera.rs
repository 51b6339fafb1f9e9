//! The camera model: pinhole with OpenCV (Brown–Conrady) lens distortion
//! (seed 001 §3.2: "a pinhole model … with 3 and 2 parameters for radial and
//! tangential lens distortions"; FORMATS.md "camera model").
//!
//! # Model
//!
//! A point P = (X, Y, Z) in the camera frame (z forward, x right, y down)
//! has ideal normalised coordinates x = X/Z, y = Y/Z, r² = x² + y², and
//! distorted normalised coordinates (OpenCV `projectPoints`)
//!
//! x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²)
//! y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2y²) + 2 p2 x y
//!
//! and pixel coordinates u = fx x_d + cx, v = fy y_d + cy (FORMATS.md pixel
//! convention: origin at the centre of the top-left pixel, as OpenCV).
//!
//! [`CameraModel::project_with_jacobians`] returns the pixel and its
//! analytic derivatives with respect to the point (2x3) and to the nine
//! parameters in the order of [`CameraModel::params`]
//! (fx, fy, cx, cy, k1, k2, p1, p2, k3) (2x9), which the calibration and
//! triangulation fits use.
//!
//! # Undistortion
//!
//! The inverse map (x_d, y_d) → (x, y) has no closed form. OpenCV's
//! `undistortPoints` runs a fixed-point iteration (x ← (x_d − Δ(x)) /
//! radial(x)), which converges linearly and stalls for strong distortion.
//! Here Newton's method on F(x) = distort(x) − x_d with the analytic 2x2
//! Jacobian converges quadratically; steps that do not lower ‖F‖ are
//! halved. It stops when the round-trip error in pixels
//! ‖diag(fx, fy) F(x)‖ ≤ [`UNDISTORT_TOLERANCE_PX`], then takes one more
//! Newton step, which lands on the floor of rounding error (~1e-13 px over
//! the rig cameras' images; `scripts/compare_opencv_geometry.py`).
//!
//! Divergence detection: a radial polynomial with strong barrel distortion
//! (k1 < 0) folds over — r (1 + k1 r² + …) reaches a maximum and then
//! decreases, so distorted points beyond the fold have no preimage and
//! points just inside it have two. The solution is accepted only if the
//! radial map d/dr [r · radial(r)] stays positive on [0, r] (the branch the
//! lens physically uses) and the Jacobian determinant is positive; otherwise
//! [`CameraError::NotInvertible`] is returned instead of a wrong point.

use nalgebra::{Isometry3, Matrix2, Matrix2x3, Point2, Point3, SMatrix, Vector2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The round-trip accuracy undistortion iterates to (pixels).
pub const UNDISTORT_TOLERANCE_PX: f64 = 1e-10;

/// Number of camera parameters (fx, fy, cx, cy, k1, k2, p1, p2, k3).
pub const PARAM_COUNT: usize = 9;

/// Names of the parameters, in the order of [`CameraModel::params`].
pub const PARAM_NAMES: [&str; PARAM_COUNT] = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"];

/// Errors of the camera model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    /// A parameter is not finite, or a focal length is not positive.
    #[error("invalid camera parameter {name} = {value}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A point is on or behind the camera's image plane (Z ≤ 0).
    #[error("point is behind the camera (depth {depth_mm} mm)")]
    BehindCamera {
        /// The point's Z in the camera frame (mm).
        depth_mm: f64,
    },
    /// A coordinate is NaN or infinite.
    #[error("a point or pixel coordinate is not finite")]
    NotFinite,
    /// The pixel lies beyond the fold of the distortion polynomial (or the
    /// iteration diverged): there is no unique undistorted point.
    #[error("pixel ({u:.3}, {v:.3}) cannot be undistorted: it lies outside the invertible region of the lens distortion")]
    NotInvertible {
        /// Pixel column.
        u: f64,
        /// Pixel row.
        v: f64,
    },
}

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point column (px).
    pub cx: f64,
    /// Principal point row (px).
    pub cy: f64,
}

/// OpenCV distortion coefficients (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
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

/// A camera: image size, intrinsics and distortion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
}

/// A camera placed in the rig (world) frame, as in a FORMATS.md rig file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosedCamera {
    /// The lens and sensor model.
    pub model: CameraModel,
    /// `T_rig<-camera`: the camera's pose in the rig frame.
    pub rig_from_camera: Isometry3<f64>,
}

impl PosedCamera {
    /// Projects a rig-frame point (mm) to a raw pixel.
    pub fn project(&self, point_rig: &Point3<f64>) -> Result<Point2<f64>, CameraError> {
        self.model
            .project(&self.rig_from_camera.inverse_transform_point(point_rig))
    }
}

/// A projected pixel with its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The pixel (u, v).
    pub pixel: Point2<f64>,
    /// ∂(u, v)/∂(X, Y, Z) of the camera-frame point.
    pub d_pixel_d_point: Matrix2x3<f64>,
    /// ∂(u, v)/∂(fx, fy, cx, cy, k1, k2, p1, p2, k3).
    pub d_pixel_d_params: SMatrix<f64, 2, PARAM_COUNT>,
}

impl CameraModel {
    /// The nine parameters (fx, fy, cx, cy, k1, k2, p1, p2, k3).
    pub fn params(&self) -> [f64; PARAM_COUNT] {
        let (i, d) = (&self.intrinsics, &self.distortion);
        [i.fx, i.fy, i.cx, i.cy, d.k1, d.k2, d.p1, d.p2, d.k3]
    }

    /// A camera of the given size from the nine parameters.
    pub fn from_params(width: u32, height: u32, p: &[f64; PARAM_COUNT]) -> Self {
        Self {
            width,
            height,
            intrinsics: Intrinsics {
                fx: p[0],
                fy: p[1],
                cx: p[2],
                cy: p[3],
            },
            distortion: Distortion {
                k1: p[4],
                k2: p[5],
                p1: p[6],
                p2: p[7],
                k3: p[8],
            },
        }
    }

    /// Checks that every parameter is finite and both focal lengths positive.
    pub fn validate(&self) -> Result<(), CameraError> {
        for (name, value) in PARAM_NAMES.iter().zip(self.params()) {
            let bad = !value.is_finite() || ((*name == "fx" || *name == "fy") && value <= 0.0);
            if bad {
                return Err(CameraError::InvalidParameter { name, value });
            }
        }
        Ok(())
    }

    /// Distorted normalised coordinates of ideal ones, with ∂x_d/∂x (2x2).
    pub fn distort_normalized(&self, ideal: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let d = &self.distortion;
        let (x, y) = (ideal.x, ideal.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
        let d_radial_d_r2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
        let xd = x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * d_radial_d_r2 + 2.0 * d.p1 * y + 6.0 * d.p2 * x,
            2.0 * x * y * d_radial_d_r2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y,
            2.0 * x * y * d_radial_d_r2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y,
            radial + 2.0 * y * y * d_radial_d_r2 + 6.0 * d.p1 * y + 2.0 * d.p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// The pixel of distorted normalised coordinates.
    pub fn pixel_of_distorted(&self, distorted: Vector2<f64>) -> Point2<f64> {
        let i = &self.intrinsics;
        Point2::new(i.fx * distorted.x + i.cx, i.fy * distorted.y + i.cy)
    }

    /// The pixel of ideal normalised coordinates (distortion applied).
    pub fn pixel_of_normalized(&self, ideal: Vector2<f64>) -> Point2<f64> {
        self.pixel_of_distorted(self.distort_normalized(ideal).0)
    }

    /// Projects a camera-frame point (mm) to a raw (distorted) pixel.
    pub fn project(&self, point_camera: &Point3<f64>) -> Result<Point2<f64>, CameraError> {
        Ok(self.project_with_jacobians(point_camera)?.pixel)
    }

    /// Projects a camera-frame point with the analytic Jacobians.
    pub fn project_with_jacobians(
        &self,
        point_camera: &Point3<f64>,
    ) -> Result<Projection, CameraError> {
        if !point_camera.coords.iter().all(|v| v.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        let z = point_camera.z;
        if z <= 0.0 {
            return Err(CameraError::BehindCamera { depth_mm: z });
        }
        let ideal = Vector2::new(point_camera.x / z, point_camera.y / z);
        let (distorted, j_dist) = self.distort_normalized(ideal);
        let i = &self.intrinsics;
        let scale = Matrix2::new(i.fx, 0.0, 0.0, i.fy);
        let d_ideal_d_point =
            Matrix2x3::new(1.0 / z, 0.0, -ideal.x / z, 0.0, 1.0 / z, -ideal.y / z);
        let d_pixel_d_point = scale * j_dist * d_ideal_d_point;
        let (x, y) = (ideal.x, ideal.y);
        let r2 = x * x + y * y;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        #[rustfmt::skip]
        let d_pixel_d_params = SMatrix::<f64, 2, PARAM_COUNT>::from_row_slice(&[
            distorted.x, 0.0, 1.0, 0.0,
            i.fx * x * r2, i.fx * x * r4, i.fx * 2.0 * x * y, i.fx * (r2 + 2.0 * x * x), i.fx * x * r6,
            0.0, distorted.y, 0.0, 1.0,
            i.fy * y * r2, i.fy * y * r4, i.fy * (r2 + 2.0 * y * y), i.fy * 2.0 * x * y, i.fy * y * r6,
        ]);
        Ok(Projection {
            pixel: self.pixel_of_distorted(distorted),
            d_pixel_d_point,
            d_pixel_d_params,
        })
    }

    /// Ideal normalised coordinates (x, y) = (X/Z, Y/Z) of a raw pixel, by
    /// Newton iteration (see the module documentation).
    pub fn undistort_to_normalized(
        &self,
        pixel: &Point2<f64>,
    ) -> Result<Vector2<f64>, CameraError> {
        if !pixel.coords.iter().all(|v| v.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        let i = &self.intrinsics;
        let not_invertible = CameraError::NotInvertible {
            u: pixel.x,
            v: pixel.y,
        };
        let target = Vector2::new((pixel.x - i.cx) / i.fx, (pixel.y - i.cy) / i.fy);
        let residual_px = |x: &Vector2<f64>| -> (Vector2<f64>, Matrix2<f64>, f64) {
            let (d, j) = self.distort_normalized(*x);
            let f = d - target;
            (f, j, (f.x * i.fx).hypot(f.y * i.fy))
        };
        let mut x = target;
        let (mut f, mut j, mut err) = residual_px(&x);
        let mut iterations = 0;
        while err > UNDISTORT_TOLERANCE_PX {
            iterations += 1;
            if iterations > 100 {
                return Err(not_invertible);
            }
            let det = j.determinant();
            if det.is_nan() || det <= 0.0 {
                return Err(not_invertible);
            }
            let Some(j_inv) = j.try_inverse() else {
                return Err(not_invertible);
            };
            let step = j_inv * f;
            // Backtracking: halve the Newton step until the residual drops.
            let mut t = 1.0;
            loop {
                let trial = x - t * step;
                let (tf, tj, terr) = residual_px(&trial);
                if terr.is_finite() && terr < err {
                    x = trial;
                    f = tf;
                    j = tj;
                    err = terr;
                    break;
                }
                t *= 0.5;
                if t < 1e-6 {
                    // No descent at all: the floor of rounding error, or a
                    // fold. Accept only if already at rounding level.
                    if err <= 1e3 * UNDISTORT_TOLERANCE_PX {
                        return self.check_branch(x, not_invertible);
                    }
                    return Err(not_invertible);
                }
            }
        }
        // One more Newton step from within the tolerance: convergence is
        // quadratic, so it lands on the floor of rounding error (~1e-13 px),
        // where OpenCV's 100-iteration fixed point ends too.
        if err > 0.0 {
            if let Some(j_inv) = j.try_inverse() {
                let trial = x - j_inv * f;
                if residual_px(&trial).2 < err {
                    x = trial;
                }
            }
        }
        self.check_branch(x, not_invertible)
    }

    /// Accepts a preimage only on the lens's own branch of the radial map:
    /// d/dr [r radial(r)] > 0 on [0, r] and a positive Jacobian there.
    fn check_branch(
        &self,
        x: Vector2<f64>,
        error: CameraError,
    ) -> Result<Vector2<f64>, CameraError> {
        let d = &self.distortion;
        let r_max = x.norm();
        for s in 0..=64 {
            let r = r_max * s as f64 / 64.0;
            let r2 = r * r;
            let slope = 1.0 + r2 * (3.0 * d.k1 + r2 * (5.0 * d.k2 + 7.0 * r2 * d.k3));
            if slope.is_nan() || slope <= 0.0 {
                return Err(error);
            }
        }
        let det = self.distort_normalized(x).1.determinant();
        if det.is_nan() || det <= 0.0 {
            return Err(error);
        }
        Ok(x)
    }

    /// The ideal (undistorted) pixel of a raw pixel: K applied to
    /// [`CameraModel::undistort_to_normalized`].
    pub fn undistort_pixel(&self, pixel: &Point2<f64>) -> Result<Point2<f64>, CameraError> {
        let x = self.undistort_to_normalized(pixel)?;
        let i = &self.intrinsics;
        Ok(Point2::new(i.fx * x.x + i.cx, i.fy * x.y + i.cy))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The virtual rig's camera: 2048x1536, f ≈ 2800 px, moderate barrel.
    pub(crate) fn rig_camera() -> CameraModel {
        CameraModel {
            width: 2048,
            height: 1536,
            intrinsics: Intrinsics {
                fx: 2800.0,
                fy: 2801.5,
                cx: 1030.2,
                cy: 770.8,
            },
            distortion: Distortion {
                k1: -0.12,
                k2: 0.18,
                p1: 3e-4,
                p2: -2e-4,
                k3: -0.05,
            },
        }
    }

    #[test]
    fn analytic_jacobians_match_central_differences() {
        let cam = rig_camera();
        let p = Point3::new(180.0, -120.0, 950.0);
        let proj = cam.project_with_jacobians(&p).unwrap();
        for k in 0..3 {
            let h = 1e-4;
            let (mut a, mut b) = (p, p);
            a[k] += h;
            b[k] -= h;
            let d = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
            assert_relative_eq!(
                d,
                proj.d_pixel_d_point.column(k).into_owned(),
                epsilon = 1e-6
            );
        }
        for k in 0..PARAM_COUNT {
            let h = 1e-6 * (cam.params()[k].abs() + 1.0);
            let (mut a, mut b) = (cam.params(), cam.params());
            a[k] += h;
            b[k] -= h;
            let pa = CameraModel::from_params(2048, 1536, &a)
                .project(&p)
                .unwrap();
            let pb = CameraModel::from_params(2048, 1536, &b)
                .project(&p)
                .unwrap();
            let d = (pa - pb) / (2.0 * h);
            assert_relative_eq!(
                d,
                proj.d_pixel_d_params.column(k).into_owned(),
                epsilon = 1e-4
            );
        }
    }

    #[test]
    fn undistortion_round_trips_to_1e_9_px_over_the_whole_sensor() {
        let cam = rig_camera();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            let pixel = Point2::new(
                rng.random_range(-0.5..2047.5),
                rng.random_range(-0.5..1535.5),
            );
            let x = cam.undistort_to_normalized(&pixel).unwrap();
            let back = cam.pixel_of_normalized(x);
            worst = worst.max((back - pixel).norm());
        }
        println!("undistort round trip, worst of 20000 pixels: {worst:.2e} px");
        assert!(worst <= 1e-9, "worst round trip {worst:e} px");
    }

    proptest::proptest! {
        /// For any moderate-to-strong lens and any pixel of a sensor twice
        /// the image size, undistortion either round-trips to 1e-9 px or
        /// refuses; it never returns a wrong point.
        #[test]
        fn undistortion_round_trips_or_refuses(
            k1 in -0.6f64..0.4, k2 in -0.5f64..0.5, k3 in -0.3f64..0.3,
            p1 in -2e-3f64..2e-3, p2 in -2e-3f64..2e-3,
            u in -1024.0f64..3072.0, v in -768.0f64..2304.0,
        ) {
            let mut cam = rig_camera();
            cam.distortion = Distortion { k1, k2, p1, p2, k3 };
            let pixel = Point2::new(u, v);
            if let Ok(x) = cam.undistort_to_normalized(&pixel) {
                let err = (cam.pixel_of_normalized(x) - pixel).norm();
                proptest::prop_assert!(err <= 1e-9, "round trip {err:e} px");
            }
        }
    }

    #[test]
    fn strong_barrel_distortion_beyond_the_fold_is_detected() {
        let mut cam = rig_camera();
        cam.distortion = Distortion {
            k1: -0.6,
            ..Distortion::default()
        };
        // r (1 − 0.6 r²) peaks at r = 1/√1.8 = 0.745 with value 0.497: a
        // distorted radius 0.6 (1680 px from the centre) has no preimage.
        let far = Point2::new(
            cam.intrinsics.cx + 0.6 * cam.intrinsics.fx,
            cam.intrinsics.cy,
        );
        assert!(matches!(
            cam.undistort_to_normalized(&far),
            Err(CameraError::NotInvertible { .. })
        ));
        // Inside the fold it still round-trips.
        let near = Point2::new(
            cam.intrinsics.cx + 0.4 * cam.intrinsics.fx,
            cam.intrinsics.cy,
        );
        let x = cam.undistort_to_normalized(&near).unwrap();
        assert!((cam.pixel_of_normalized(x) - near).norm() < 1e-9);
        assert!(x.norm() < 0.745);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let cam = rig_camera();
        assert_eq!(
            cam.project(&Point3::new(0.0, 0.0, -5.0)),
            Err(CameraError::BehindCamera { depth_mm: -5.0 })
        );
        assert_eq!(
            cam.project(&Point3::new(f64::NAN, 0.0, 5.0)),
            Err(CameraError::NotFinite)
        );
        assert_eq!(
            cam.undistort_pixel(&Point2::new(f64::INFINITY, 1.0)),
            Err(CameraError::NotFinite)
        );
        let mut bad = cam;
        bad.intrinsics.fy = 0.0;
        assert_eq!(
            bad.validate(),
            Err(CameraError::InvalidParameter {
                name: "fy",
                value: 0.0
            })
        );
        assert_eq!(cam.validate(), Ok(()));
    }
}
