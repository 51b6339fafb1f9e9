//! Centre uncertainty of an algebraic conic fit, from its own residuals.
//!
//! # Model
//!
//! An algebraic fit minimises ‖Mθ‖² = θᵀSθ over the direction of θ (its
//! scale is fixed by a constraint and does not matter). To first order a
//! perturbation of the data moves θ only orthogonally to θ; with
//! U (6x5) an orthonormal basis of θ⊥ and residual rows of equal variance
//! σ², the covariance of θ is
//!
//! ```text
//! Σθ = σ² U (UᵀSU)⁻¹ Uᵀ,     σ² = ‖Mθ‖² / (rows − 5)
//! ```
//!
//! (the classical linear least-squares covariance on the 5-dimensional
//! manifold of conics; Kanatani's first-order analysis). The centre
//! c = (x0, y0) solves [2A B; B 2C] c = −(D, E)ᵀ; with Δ = 4AC − B² its
//! Jacobian J = ∂c/∂θ is
//!
//! ```text
//! ∂x0/∂(A,B,C,D,E,F) = (−4C x0, E + 2B x0, −2D − 4A x0, −2C, B, 0)/Δ
//! ∂y0/∂(A,B,C,D,E,F) = (−2E − 4C y0, D + 2B y0, −4A y0, B, −2A, 0)/Δ
//! ```
//!
//! and Σc = J Σθ Jᵀ. J is homogeneous of degree −1 in θ and Σθ of
//! degree 2, so Σc does not depend on the scale of θ. U is the Householder
//! reflection mapping θ/‖θ‖ to a unit vector e_k, without θ's column.
//!
//! The *reported* 1-sigma is σ_c = sqrt(trace Σc / 2), the RMS of the two
//! axis sigmas, so that it compares with the RMS of (dx, dy) over trials.
//!
//! # Correlated residuals
//!
//! Neighbouring pixels share noise through the 3x3 gradient operator and
//! the sub-pixel interpolation, so the residuals are not independent and
//! the formula above is optimistic by √(number of rows per independent
//! observation). Each method passes its own correlation factor (calibrated
//! against Monte-Carlo runs in `mod.rs`'s tests and explained there).

use nalgebra::{Matrix2, Matrix6, SMatrix};

/// The Jacobian of the conic centre with respect to θ, or `None` for a
/// conic without a centre.
pub fn centre_jacobian(theta: &[f64; 6]) -> Option<[[f64; 6]; 2]> {
    let [a, b, c, d, e, _] = *theta;
    let det = 4.0 * a * c - b * b;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let x0 = (b * e - 2.0 * c * d) / det;
    let y0 = (b * d - 2.0 * a * e) / det;
    Some([
        [
            -4.0 * c * x0 / det,
            (e + 2.0 * b * x0) / det,
            (-2.0 * d - 4.0 * a * x0) / det,
            -2.0 * c / det,
            b / det,
            0.0,
        ],
        [
            (-2.0 * e - 4.0 * c * y0) / det,
            (d + 2.0 * b * y0) / det,
            -4.0 * a * y0 / det,
            b / det,
            -2.0 * a / det,
            0.0,
        ],
    ])
}

/// Σc (see the module essay) of a fit with scatter matrix `s`, solution
/// `theta`, residual sum of squares `rss` over `rows` rows. Coordinates are
/// those of the fit (normalised); scale with [`scale_covariance`].
pub fn conic_centre_covariance(
    s: &Matrix6<f64>,
    theta: &[f64; 6],
    rss: f64,
    rows: usize,
) -> Option<Matrix2<f64>> {
    if rows <= 5 || !rss.is_finite() {
        return None;
    }
    let norm = theta.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 0.0 {
        return None;
    }
    let t: Vec<f64> = theta.iter().map(|v| v / norm).collect();
    // Householder v = t − sign(t_k) e_k with k the largest |t_k|.
    let k = (0..6)
        .max_by(|&i, &j| t[i].abs().total_cmp(&t[j].abs()))
        .unwrap_or(0);
    let mut v = [0.0; 6];
    v.copy_from_slice(&t);
    v[k] += t[k].signum();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let mut u = SMatrix::<f64, 6, 5>::zeros();
    let mut col = 0;
    for j in 0..6 {
        if j == k {
            continue;
        }
        for i in 0..6 {
            let id = if i == j { 1.0 } else { 0.0 };
            u[(i, col)] = id - 2.0 * v[i] * v[j] / vv;
        }
        col += 1;
    }
    let reduced = u.transpose() * s * u;
    let inv = reduced.cholesky()?.inverse();
    let jac = centre_jacobian(theta)?;
    let mut j = SMatrix::<f64, 2, 6>::zeros();
    for r in 0..2 {
        for c in 0..6 {
            // Jacobian at unit norm: J(θ/‖θ‖) = ‖θ‖ J(θ).
            j[(r, c)] = jac[r][c] * norm;
        }
    }
    let ju = j * u;
    let sigma2 = rss / (rows - 5) as f64;
    let cov = ju * inv * ju.transpose() * sigma2;
    cov.iter().all(|x| x.is_finite()).then_some(cov)
}

/// A covariance in pixel units from one in normalised units p' = s·(p − m).
pub fn scale_covariance(cov: &Matrix2<f64>, scale: f64) -> Matrix2<f64> {
    cov / (scale * scale)
}

/// The reported 1-sigma centre uncertainty: sqrt(trace/2).
pub fn sigma_of(cov: &Matrix2<f64>) -> f64 {
    (0.5 * (cov[(0, 0)] + cov[(1, 1)])).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::conic::{Conic, Ellipse};

    #[test]
    fn jacobian_matches_finite_differences() {
        let theta = Conic::from_ellipse(&Ellipse {
            x: 1.3,
            y: -0.7,
            semi_major: 2.0,
            semi_minor: 1.2,
            angle_deg: 25.0,
        })
        .theta;
        let jac = centre_jacobian(&theta).unwrap();
        let c0 = Conic { theta }.centre().unwrap();
        for i in 0..6 {
            let mut t = theta;
            t[i] += 1e-7;
            let c1 = Conic { theta: t }.centre().unwrap();
            assert!(((c1.0 - c0.0) / 1e-7 - jac[0][i]).abs() < 1e-4, "x {i}");
            assert!(((c1.1 - c0.1) / 1e-7 - jac[1][i]).abs() < 1e-4, "y {i}");
        }
        assert!(centre_jacobian(&[0.0; 6]).is_none());
    }

    #[test]
    // The Sobel kernel is indexed both as KX[dy][dx] and transposed (the
    // y derivative): index loops say that more plainly than iterators.
    #[allow(clippy::needless_range_loop)]
    fn noise_propagation_equals_the_explicit_sobel_sum() {
        // Reference: d_k = Σ_i (a_i^x K_x(k − i) + a_i^y K_y(k − i)) with
        // the Sobel/8 kernels written out, Σc = σ² Σ_k d_k d_kᵀ.
        const KX: [[f64; 3]; 3] = [[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]];
        let (w, h) = (7usize, 6usize);
        let inputs: Vec<(usize, usize, [f64; 2], [f64; 2])> = (0..9)
            .map(|i| {
                let t = i as f64;
                (
                    1 + i % 5,
                    1 + (i * 3) % 4,
                    [(t * 0.7).sin(), (t * 1.3).cos()],
                    [(t * 0.4).cos(), -(t * 0.9).sin()],
                )
            })
            .collect();
        let mut reference = vec![[0.0f64; 2]; w * h];
        let mut prop = NoisePropagation::default();
        prop.reset(w, h, (0, w - 1), (0, h - 1));
        for &(x, y, ax, ay) in &inputs {
            prop.add(x, y, V2(ax), V2(ay));
            for (dy, kx_row) in KX.iter().enumerate() {
                for (dx, &kx) in kx_row.iter().enumerate() {
                    // K_y is the transpose of K_x.
                    let ky = KX[dx][dy];
                    let k = (y + dy - 1) * w + x + dx - 1;
                    for c in 0..2 {
                        reference[k][c] += (ax[c] * kx + ay[c] * ky) / 8.0;
                    }
                }
            }
        }
        // A pixel on the ROI's outer ring has no full neighbourhood.
        prop.add(0, 3, V2([1.0, 1.0]), V2([1.0, 1.0]));
        let cov = prop.covariance(2.0).unwrap();
        assert!(prop.d.iter().all(|v| *v == V2::default()));
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for [a, b] in &reference {
            sxx += a * a;
            sxy += a * b;
            syy += b * b;
        }
        for (got, want) in [(cov[(0, 0)], sxx), (cov[(0, 1)], sxy), (cov[(1, 1)], syy)] {
            assert!((got - 4.0 * want).abs() < 1e-12, "{got} vs {}", 4.0 * want);
        }
        // A reset to another size without a covariance in between leaves
        // nothing behind either.
        prop.reset(w, h, (0, w - 1), (0, h - 1));
        prop.add(2, 2, V2([1.0, 1.0]), V2([1.0, 1.0]));
        prop.reset(5, 9, (1, 3), (1, 7));
        assert_eq!(prop.covariance(2.0).unwrap(), Matrix2::zeros());
        assert!(prop.d.iter().all(|v| *v == V2::default()));
    }

    #[test]
    fn too_few_rows_give_no_covariance() {
        assert!(conic_centre_covariance(
            &Matrix6::identity(),
            &[1.0, 0.0, 1.0, 0.0, 0.0, -1.0],
            1.0,
            5
        )
        .is_none());
        let cov = conic_centre_covariance(
            &Matrix6::identity(),
            &[1.0, 0.0, 1.0, 0.0, 0.0, -1.0],
            1.0,
            10,
        )
        .unwrap();
        assert!(sigma_of(&cov) > 0.0);
    }
}

/// First-order propagation of independent pixel noise to the centre of a
/// gradient-based fit (line, point-line), through the Sobel operator.
///
/// A fit that uses the gradients g_i of many pixels has centre sensitivities
/// a_i^x = ∂c/∂g_x,i and a_i^y = ∂c/∂g_y,i (2-vectors, supplied by the
/// method). Sobel makes every g_i a linear combination of the 3x3 samples
/// around pixel i, so the sensitivity to a sample I_k is
/// d_k = Σ_i (a_i^x K_x(k − i) + a_i^y K_y(k − i))/8, and with independent
/// noise σ_n per sample Σc = σ_n² Σ_k d_k d_kᵀ. Unlike a residual-based
/// estimate this is not inflated by the systematic (centre-neutral) misfit
/// of the pixels beside the edge, and it counts the correlation that the
/// shared 3x3 neighbourhoods create.
///
/// # Cost
///
/// The two kernels together touch the 8 neighbours of i (not i itself)
/// with only four distinct coefficient vectors, ±(a^x + a^y)/8,
/// ±(a^x − a^y)/8, ±a^x/4 and ±a^y/4, so [`NoisePropagation::add`] is
/// eight 2-vector additions into an interleaved (d_x, d_y) map; the map is
/// cleared and summed only over the rows the fit touched.
#[derive(Debug, Clone, Default)]
pub struct NoisePropagation {
    width: usize,
    height: usize,
    /// d_k = (∂c_x/∂I_k, ∂c_y/∂I_k), row-major; zero outside `touched`.
    d: Vec<V2>,
    /// The rectangle [x0, x1) x [y0, y1) that `add` may write to.
    touched: [usize; 4],
    /// Set by `reset`, cleared by `covariance` (which zeroes what it reads).
    dirty: bool,
}

/// A pair of values — one per centre coordinate (x, y), or the same
/// quantity for two pixels processed together — with lane-wise arithmetic;
/// written as plain arrays so that the compiler keeps both lanes in one
/// SIMD register.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct V2(pub [f64; 2]);

impl std::ops::Add for V2 {
    type Output = V2;
    #[inline(always)]
    fn add(self, o: V2) -> V2 {
        V2([self.0[0] + o.0[0], self.0[1] + o.0[1]])
    }
}

impl std::ops::Sub for V2 {
    type Output = V2;
    #[inline(always)]
    fn sub(self, o: V2) -> V2 {
        V2([self.0[0] - o.0[0], self.0[1] - o.0[1]])
    }
}

impl std::ops::Mul<f64> for V2 {
    type Output = V2;
    #[inline(always)]
    fn mul(self, k: f64) -> V2 {
        V2([self.0[0] * k, self.0[1] * k])
    }
}

impl std::ops::Mul for V2 {
    type Output = V2;
    #[inline(always)]
    fn mul(self, o: V2) -> V2 {
        V2([self.0[0] * o.0[0], self.0[1] * o.0[1]])
    }
}

impl V2 {
    /// Both lanes `v`.
    #[inline(always)]
    pub fn splat(v: f64) -> V2 {
        V2([v, v])
    }
}

impl std::ops::AddAssign for V2 {
    #[inline(always)]
    fn add_assign(&mut self, o: V2) {
        *self = *self + o;
    }
}

impl std::ops::SubAssign for V2 {
    #[inline(always)]
    fn sub_assign(&mut self, o: V2) {
        *self = *self - o;
    }
}

impl NoisePropagation {
    /// Clears the accumulator for a `width` x `height` ROI whose
    /// contributing pixels (the arguments of [`NoisePropagation::add`]) lie
    /// in columns `xs` and rows `ys` (inclusive ranges). The map is zero
    /// after [`NoisePropagation::covariance`]; otherwise only the part the
    /// previous ROI touched is zeroed.
    pub fn reset(&mut self, width: usize, height: usize, xs: (usize, usize), ys: (usize, usize)) {
        let [x0, x1, y0, y1] = self.touched;
        if self.dirty && x0 < x1 {
            for row in self.d.chunks_exact_mut(self.width).take(y1).skip(y0) {
                row[x0..x1].fill(V2::default());
            }
        }
        if self.d.len() < width * height {
            self.d.resize(width * height, V2::default());
        }
        self.width = width;
        self.height = height;
        self.dirty = true;
        // The 3x3 neighbourhoods of the pixels, clipped to the ROI.
        self.touched = [
            xs.0.saturating_sub(1),
            (xs.1 + 2).min(width),
            ys.0.saturating_sub(1),
            (ys.1 + 2).min(height),
        ];
    }

    /// Adds the sensitivities a^x = ∂c/∂g_x and a^y = ∂c/∂g_y of the centre
    /// to the gradient of local pixel (x, y), which must lie inside the
    /// ranges given to [`NoisePropagation::reset`] and have its full 3x3
    /// neighbourhood in the ROI (others are ignored).
    #[inline(always)]
    pub fn add(&mut self, x: usize, y: usize, ax: V2, ay: V2) {
        let [tx0, tx1, ty0, ty1] = self.touched;
        if x <= tx0 || x + 1 >= tx1 || y <= ty0 || y + 1 >= ty1 {
            return;
        }
        // Sobel/8: x-derivative [−1 0 1; −2 0 2; −1 0 1]/8, y-derivative
        // its transpose; summed per neighbour (see the type's doc).
        let p = (ax + ay) * 0.125;
        let q = (ax - ay) * 0.125;
        let u = ax * 0.25;
        let v = ay * 0.25;
        let w = self.width;
        let k = (y - 1) * w + x - 1;
        let Some(block) = self.d.get_mut(k..k + 2 * w + 3) else {
            return;
        };
        let (top, rest) = block.split_at_mut(w);
        let (mid, bottom) = rest.split_at_mut(w);
        if let [t0, t1, t2, ..] = top {
            *t0 -= p;
            *t1 -= v;
            *t2 += q;
        }
        if let [m0, _, m2, ..] = mid {
            *m0 -= u;
            *m2 += u;
        }
        if let [b0, b1, b2, ..] = bottom {
            *b0 -= q;
            *b1 += v;
            *b2 += p;
        }
    }

    /// Σc for noise `noise_sigma` per sample (gray levels); leaves the map
    /// zeroed for the next [`NoisePropagation::reset`].
    pub fn covariance(&mut self, noise_sigma: f64) -> Option<Matrix2<f64>> {
        let (mut sq, mut sxy) = (V2::default(), 0.0);
        let [x0, x1, y0, y1] = self.touched;
        if self.dirty && x0 < x1 {
            for row in self.d.chunks_exact_mut(self.width).take(y1).skip(y0) {
                for cell in &mut row[x0..x1] {
                    let V2([a, b]) = std::mem::take(cell);
                    sq += V2([a * a, b * b]);
                    sxy += a * b;
                }
            }
        }
        self.dirty = false;
        let v = noise_sigma * noise_sigma;
        let cov = Matrix2::new(sq.0[0], sxy, sxy, sq.0[1]) * v;
        cov.iter().all(|x| x.is_finite()).then_some(cov)
    }
}

/// The inclusive column and row ranges of ROI-local pixel indices.
pub fn pixel_ranges(
    positions: impl Iterator<Item = (u32, u32)>,
) -> ((usize, usize), (usize, usize)) {
    let (mut xs, mut ys) = ((u32::MAX, 0), (u32::MAX, 0));
    for (x, y) in positions {
        xs = (xs.0.min(x), xs.1.max(x));
        ys = (ys.0.min(y), ys.1.max(y));
    }
    (
        (xs.0 as usize, xs.1 as usize),
        (ys.0 as usize, ys.1 as usize),
    )
}

/// The centre's first-order response G (2x6) to a perturbation δ(Sθ) of
/// a constrained fit min θᵀSθ, θᵀNθ = const (Fitzgibbon's N): from the
/// bordered system [S − λN, −Nθ; −(Nθ)ᵀ, 0][δθ; δλ] = [−δSθ; 0],
/// δc = J δθ = −J P δSθ with P the top-left block of its inverse.
pub fn constrained_centre_response(
    s: &Matrix6<f64>,
    theta: &[f64; 6],
) -> Option<SMatrix<f64, 2, 6>> {
    let t = nalgebra::Vector6::from_column_slice(theta);
    let mut n = Matrix6::zeros();
    n[(0, 2)] = 2.0;
    n[(2, 0)] = 2.0;
    n[(1, 1)] = -1.0;
    let nt = n * t;
    let lambda = (t.transpose() * s * t)[(0, 0)] / (t.dot(&nt));
    let mut k = SMatrix::<f64, 7, 7>::zeros();
    k.fixed_view_mut::<6, 6>(0, 0).copy_from(&(s - n * lambda));
    for i in 0..6 {
        k[(i, 6)] = -nt[i];
        k[(6, i)] = -nt[i];
    }
    let inv = k.try_inverse()?;
    let p: Matrix6<f64> = inv.fixed_view::<6, 6>(0, 0).into();
    let jac = centre_jacobian(theta)?;
    let j = SMatrix::<f64, 2, 6>::from_fn(|r, c| jac[r][c]);
    Some(-(j * p))
}
