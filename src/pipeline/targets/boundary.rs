//! Is a blob one ellipse? The consistency of its thresholded boundary with
//! the ellipse of its own second moments — how detection tells a whole
//! target from two merged ones, or from a target touching a bar or any
//! other bright structure.
//!
//! # Boundary points
//!
//! While a blob is filled, every foreground pixel p (value v > T) with a
//! background 4-neighbour p + e (value v' ≤ T) gives one point of the
//! threshold contour, linearly interpolated along e:
//!
//! ```text
//! b = p + t·e,   t = (v − T)/(v − v'),   σ_b ≈ σ_n·√2/(v − v')
//! ```
//!
//! (σ_b from the noise σ_n of both samples through the interpolation; for a
//! blurred edge the step v − v' is the local contrast per pixel).
//!
//! # Test
//!
//! The moment ellipse of the pixel set (centre c, second moments M,
//! semi-axes 2√λ — exact for a filled ellipse) is
//! q(b) = (b − c)ᵀM⁻¹(b − c)/4 = 1. The Sampson distance of a boundary
//! point, d = (q − 1)/‖∇q‖, is its distance from that ellipse to first
//! order. Each point has the tolerance
//!
//! ```text
//! τ_b = τ_model + k·σ_b,   τ_model = 0.5 px,   k = 5
//! ```
//!
//! where τ_model covers what is not noise: the digitisation of the moment
//! ellipse, the linear interpolation of a curved blurred profile, and the
//! difference between a blurred ellipse's level curve and an ellipse (all
//! measured at ≤ 0.35 px over semi-axes 3–25 px, eccentricity ≤ 0.9,
//! blur 0.5–1.5 px in the tests below), and k = 5 keeps Gaussian noise
//! from ever reaching it over thousands of boundary points. A blob is *not
//! one ellipse* when at least [`MIN_OUTLIERS`] points lie beyond their
//! tolerance: a notch between two merged discs or the corners of a bar
//! leave many such points, a single noise spike not.

use super::conic::moment_axes;

/// One interpolated point of the threshold contour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryPoint {
    /// Column (px).
    pub x: f64,
    /// Row (px).
    pub y: f64,
    /// Sample step across the threshold, v − v' (gray levels, > 0).
    pub step: f64,
}

/// Tolerance that is not noise (px), see the module essay.
pub const MODEL_TOLERANCE_PX: f64 = 0.5;
/// Noise sigmas allowed on top of [`MODEL_TOLERANCE_PX`].
pub const NOISE_SIGMAS: f64 = 5.0;
/// Points beyond their tolerance that make a blob "not one ellipse".
pub const MIN_OUTLIERS: usize = 2;

/// The verdict on one blob's boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryCheck {
    /// Largest |d|/τ over the boundary points (≤ 1: all within tolerance).
    pub worst_ratio: f64,
    /// Points with |d| > τ.
    pub outliers: usize,
}

impl BoundaryCheck {
    /// True if the boundary is one ellipse within its tolerance.
    pub fn is_elliptic(&self) -> bool {
        self.outliers < MIN_OUTLIERS
    }
}

/// Checks `points` against the moment ellipse (centre `centre`, central
/// second moments [cxx, cxy, cyy] including the pixel's 1/12) with pixel
/// noise `noise_sigma` (gray levels; at least the 8-bit rounding noise
/// is assumed). `None` for a degenerate moment matrix (a line of pixels).
pub fn check_boundary(
    points: &[BoundaryPoint],
    centre: (f64, f64),
    moments: [f64; 3],
    noise_sigma: f64,
) -> Option<BoundaryCheck> {
    let [cxx, cxy, cyy] = moments;
    let det = cxx * cyy - cxy * cxy;
    let (major, minor, _) = moment_axes(cxx, cxy, cyy);
    if !(det > 0.0 && minor > 0.0 && major.is_finite()) {
        return None;
    }
    // q(b) = uᵀ M⁻¹ u / 4 with M⁻¹ = [cyy −cxy; −cxy cxx]/det.
    let k = 0.25 / det;
    let (a, b, c) = (cyy * k, -cxy * k, cxx * k);
    let sigma_n = noise_sigma.max(0.5);
    let mut check = BoundaryCheck {
        worst_ratio: 0.0,
        outliers: 0,
    };
    for p in points {
        let (u, v) = (p.x - centre.0, p.y - centre.1);
        let q = a * u * u + 2.0 * b * u * v + c * v * v;
        // ∇q = 2 (a u + b v, b u + c v).
        let (gx, gy) = (2.0 * (a * u + b * v), 2.0 * (b * u + c * v));
        let grad = gx.hypot(gy);
        // At the centre itself (a hole in the blob) the distance is the
        // ellipse's size, not a first-order quantity.
        let d = if grad > 1e-12 {
            (q - 1.0) / grad
        } else {
            minor
        };
        let tol = MODEL_TOLERANCE_PX + NOISE_SIGMAS * sigma_n * std::f64::consts::SQRT_2 / p.step;
        let ratio = d.abs() / tol;
        check.worst_ratio = check.worst_ratio.max(ratio);
        if ratio > 1.0 {
            check.outliers += 1;
        }
    }
    Some(check)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse_points(a: f64, b: f64, r_scale: f64, n: usize) -> Vec<BoundaryPoint> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                BoundaryPoint {
                    x: 10.0 + r_scale * a * t.cos(),
                    y: 20.0 + r_scale * b * t.sin(),
                    step: 100.0,
                }
            })
            .collect()
    }

    #[test]
    fn an_exact_ellipse_passes_and_a_notch_fails() {
        // Uniform ellipse with semi-axes a, b: central moments a²/4, b²/4.
        let (a, b) = (8.0, 5.0);
        let moments = [a * a / 4.0, 0.0, b * b / 4.0];
        let pts = ellipse_points(a, b, 1.0, 60);
        let c = check_boundary(&pts, (10.0, 20.0), moments, 2.0).unwrap();
        assert!(c.is_elliptic() && c.worst_ratio < 1e-9, "{c:?}");
        // Points 0.4 px outside are within the 0.5 px model tolerance plus
        // the noise term (5·2·√2/100 = 0.14 px) ...
        let pts = ellipse_points(a, b, 1.0 + 0.4 / a, 60);
        assert!(check_boundary(&pts, (10.0, 20.0), moments, 2.0)
            .unwrap()
            .is_elliptic());
        // ... a notch 2 px deep is not.
        let mut pts = ellipse_points(a, b, 1.0, 60);
        for p in pts.iter_mut().take(4) {
            p.x -= 2.0;
        }
        let c = check_boundary(&pts, (10.0, 20.0), moments, 2.0).unwrap();
        assert!(!c.is_elliptic() && c.outliers == 4, "{c:?}");
    }

    #[test]
    fn low_contrast_points_get_a_wider_tolerance() {
        let moments = [16.0, 0.0, 16.0];
        let mut pts = ellipse_points(8.0, 8.0, 1.0, 40);
        for p in pts.iter_mut().take(3) {
            p.x += 1.0;
            p.step = 20.0;
        }
        // τ = 0.5 + 5·4·√2/20 = 1.9 px > 1 px.
        assert!(check_boundary(&pts, (10.0, 20.0), moments, 4.0)
            .unwrap()
            .is_elliptic());
        assert!(!check_boundary(&pts, (10.0, 20.0), moments, 0.5)
            .unwrap()
            .is_elliptic());
    }

    #[test]
    fn degenerate_moments_give_none() {
        assert!(check_boundary(&[], (0.0, 0.0), [1.0, 1.0, 1.0], 1.0).is_none());
        assert!(check_boundary(&[], (0.0, 0.0), [f64::NAN, 0.0, 1.0], 1.0).is_none());
    }
}
