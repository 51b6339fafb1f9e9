//! The cubic B-spline basis of the CSF (seed 000, "Cubic Spline Fitting":
//! ΔS(X) = Σ P_i B_{i,3}(X)).
//!
//! # Basis
//!
//! A clamped knot vector on [lo, hi] with interior knots ξ_1 < … < ξ_m,
//!
//! t = (lo, lo, lo, lo, ξ_1, …, ξ_m, hi, hi, hi, hi),
//!
//! carries n = m + 4 cubic B-splines. They are defined by the Cox–de Boor
//! recursion (de Boor, *A Practical Guide to Splines*, 1978, ch. IX)
//!
//! B_{i,0}(x) = 1 if t_i ≤ x < t_{i+1}, else 0,
//! B_{i,p}(x) = (x − t_i)/(t_{i+p} − t_i) B_{i,p−1}(x)
//!            + (t_{i+p+1} − x)/(t_{i+p+1} − t_{i+1}) B_{i+1,p−1}(x),
//!
//! with 0/0 read as 0. Only the four B_{s−3..s,3} of the knot span s that
//! holds x are non-zero; they are computed together by the triangular
//! scheme of Piegl & Tiller, *The NURBS Book* (2nd ed., 1997), algorithms
//! A2.2 (values) and A2.3 (derivatives), which is the recursion above
//! arranged to share its divisions. The right end x = hi belongs to the
//! last non-empty span, so the basis is continuous up to hi and sums to 1
//! on all of [lo, hi] (partition of unity, tested).
//!
//! # Roughness
//!
//! The smoothing penalty is the bending energy of the spline,
//! R(c) = ∫_lo^hi s''(x)² dx = cᵀ Ω c with Ω_jk = ∫ B_j'' B_k'' dx. On each
//! knot span the B'' are linear, so B_j'' B_k'' is quadratic and Simpson's
//! rule on the span is exact: Ω is computed without quadrature error.

use nalgebra::DMatrix;

use super::CompensationError;

/// Degree of the splines (cubic).
pub const DEGREE: usize = 3;

/// A clamped cubic B-spline basis on [lo, hi].
#[derive(Debug, Clone, PartialEq)]
pub struct CubicBasis {
    knots: Vec<f64>,
}

impl CubicBasis {
    /// The basis on [lo, hi] with the given interior knots (sorted, strictly
    /// inside, strictly increasing).
    pub fn new(lo: f64, hi: f64, interior: &[f64]) -> Result<Self, CompensationError> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(CompensationError::BadModel(format!(
                "spline range [{lo}, {hi}] is empty or not finite"
            )));
        }
        let mut previous = lo;
        for &k in interior {
            if !(k.is_finite() && k > previous && k < hi) {
                return Err(CompensationError::BadModel(format!(
                    "interior knot {k} is not strictly increasing inside ({lo}, {hi})"
                )));
            }
            previous = k;
        }
        let mut knots = vec![lo; DEGREE + 1];
        knots.extend_from_slice(interior);
        knots.extend(std::iter::repeat_n(hi, DEGREE + 1));
        Ok(Self { knots })
    }

    /// The basis of a full clamped knot vector (as stored in a model file).
    pub fn from_knot_vector(knots: &[f64]) -> Result<Self, CompensationError> {
        let n = knots.len();
        if n < 2 * (DEGREE + 1) {
            return Err(CompensationError::BadModel(format!(
                "a cubic knot vector needs at least 8 knots, this one has {n}"
            )));
        }
        let (lo, hi) = (knots[0], knots[n - 1]);
        let clamped = knots[..=DEGREE].iter().all(|&k| k == lo)
            && knots[n - DEGREE - 1..].iter().all(|&k| k == hi);
        if !clamped {
            return Err(CompensationError::BadModel(
                "the knot vector is not clamped (4 equal knots at each end)".into(),
            ));
        }
        Self::new(lo, hi, &knots[DEGREE + 1..n - DEGREE - 1])
    }

    /// The full knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The interior knots.
    pub fn interior(&self) -> &[f64] {
        &self.knots[DEGREE + 1..self.knots.len() - DEGREE - 1]
    }

    /// Lower end of the range.
    pub fn lo(&self) -> f64 {
        self.knots[0]
    }

    /// Upper end of the range.
    pub fn hi(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// Number of basis functions (coefficients).
    pub fn len(&self) -> usize {
        self.knots.len() - DEGREE - 1
    }

    /// Always false: a cubic basis has at least four functions.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The knot span s with t_s ≤ x < t_{s+1} (x clamped to the range; hi
    /// in the last span).
    pub fn span(&self, x: f64) -> usize {
        let n = self.len();
        if x >= self.knots[n] {
            return n - 1;
        }
        if x <= self.knots[DEGREE] {
            return DEGREE;
        }
        // Binary search over t_3 … t_n.
        let (mut low, mut high) = (DEGREE, n);
        while high - low > 1 {
            let mid = (low + high) / 2;
            if x < self.knots[mid] {
                high = mid;
            } else {
                low = mid;
            }
        }
        low
    }

    /// The four non-zero basis values at x: B_{first..first+4}(x), with
    /// `first` returned (Piegl & Tiller A2.2).
    pub fn values(&self, x: f64) -> (usize, [f64; 4]) {
        let s = self.span(x);
        let t = &self.knots;
        let mut n = [0.0; 4];
        let mut left = [0.0; 4];
        let mut right = [0.0; 4];
        n[0] = 1.0;
        for j in 1..=DEGREE {
            left[j] = x - t[s + 1 - j];
            right[j] = t[s + j] - x;
            let mut saved = 0.0;
            for r in 0..j {
                let temp = n[r] / (right[r + 1] + left[j - r]);
                n[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            n[j] = saved;
        }
        (s - DEGREE, n)
    }

    /// Values, first and second derivatives of the four non-zero basis
    /// functions at x, evaluated on span `s` (so that a span's end can be
    /// evaluated from its own side) — Piegl & Tiller A2.3.
    pub fn derivatives_on_span(&self, s: usize, x: f64) -> [[f64; 4]; 3] {
        let t = &self.knots;
        let p = DEGREE;
        let mut ndu = [[0.0; 4]; 4];
        let mut left = [0.0; 4];
        let mut right = [0.0; 4];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = x - t[s + 1 - j];
            right[j] = t[s + j] - x;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = [[0.0; 4]; 3];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = [[0.0; 4]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=2usize {
                let mut d = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    d += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut factor = p as f64;
        for row in ders.iter_mut().skip(1) {
            for v in row.iter_mut() {
                *v *= factor;
            }
            factor *= (p - 1) as f64;
        }
        ders
    }

    /// Values and derivatives at x (its own span), with the first index.
    pub fn derivatives(&self, x: f64) -> (usize, [[f64; 4]; 3]) {
        let s = self.span(x);
        (s - DEGREE, self.derivatives_on_span(s, x))
    }

    /// s(x) = Σ c_i B_i(x).
    pub fn value(&self, coeffs: &[f64], x: f64) -> f64 {
        let (first, b) = self.values(x);
        (0..4).map(|k| coeffs[first + k] * b[k]).sum()
    }

    /// s'(x).
    pub fn slope(&self, coeffs: &[f64], x: f64) -> f64 {
        let (first, d) = self.derivatives(x);
        (0..4).map(|k| coeffs[first + k] * d[1][k]).sum()
    }

    /// The roughness Gram matrix Ω_jk = ∫ B_j'' B_k'' dx (exact, Simpson
    /// per span).
    pub fn roughness_gram(&self) -> DMatrix<f64> {
        let n = self.len();
        let mut omega = DMatrix::zeros(n, n);
        for s in DEGREE..n {
            let (a, b) = (self.knots[s], self.knots[s + 1]);
            let h = b - a;
            if h <= 0.0 {
                continue;
            }
            let points = [(a, h / 6.0), (0.5 * (a + b), 4.0 * h / 6.0), (b, h / 6.0)];
            for (x, w) in points {
                let d2 = self.derivatives_on_span(s, x)[2];
                for j in 0..4 {
                    for k in 0..4 {
                        omega[(s - DEGREE + j, s - DEGREE + k)] += w * d2[j] * d2[k];
                    }
                }
            }
        }
        omega
    }
}

/// `count` interior knots at equal spacing in (lo, hi).
pub fn uniform_interior(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    (1..=count)
        .map(|k| lo + (hi - lo) * k as f64 / (count + 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain Cox–de Boor recursion, as the reference.
    fn cox_de_boor(t: &[f64], i: usize, p: usize, x: f64) -> f64 {
        if p == 0 {
            let last = t[t.len() - 1];
            let inside = t[i] <= x && x < t[i + 1];
            // The right end belongs to the last non-empty span.
            let at_end = x == last && t[i + 1] == last && t[i] < last;
            return if inside || at_end { 1.0 } else { 0.0 };
        }
        let mut v = 0.0;
        if t[i + p] > t[i] {
            v += (x - t[i]) / (t[i + p] - t[i]) * cox_de_boor(t, i, p - 1, x);
        }
        if t[i + p + 1] > t[i + 1] {
            v += (t[i + p + 1] - x) / (t[i + p + 1] - t[i + 1]) * cox_de_boor(t, i + 1, p - 1, x);
        }
        v
    }

    fn basis() -> CubicBasis {
        CubicBasis::new(-35.0, 35.0, &[-20.0, -12.5, 0.0, 3.0, 21.0]).unwrap()
    }

    #[test]
    fn values_match_the_cox_de_boor_recursion_and_sum_to_one() {
        let b = basis();
        for k in 0..=700 {
            let x = -35.0 + 0.1 * k as f64;
            let (first, v) = b.values(x);
            let mut sum = 0.0;
            for i in 0..b.len() {
                let expected = cox_de_boor(b.knots(), i, 3, x);
                let got = if (first..first + 4).contains(&i) {
                    v[i - first]
                } else {
                    0.0
                };
                assert!(
                    (got - expected).abs() < 1e-12,
                    "B_{i}({x}) = {got}, expected {expected}"
                );
                sum += got;
            }
            assert!(
                (sum - 1.0).abs() < 1e-12,
                "partition of unity at {x}: {sum}"
            );
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let b = basis();
        let coeffs: Vec<f64> = (0..b.len()).map(|i| ((i * 7) % 5) as f64 - 2.0).collect();
        let h = 1e-5;
        for x in [-34.0, -19.0, -5.5, 2.9, 10.0, 30.0] {
            let fd = (b.value(&coeffs, x + h) - b.value(&coeffs, x - h)) / (2.0 * h);
            assert!((b.slope(&coeffs, x) - fd).abs() < 1e-6, "slope at {x}");
            let (first, d) = b.derivatives(x);
            let second: f64 = (0..4).map(|k| coeffs[first + k] * d[2][k]).sum();
            let fd2 = (b.value(&coeffs, x + 1e-3) - 2.0 * b.value(&coeffs, x)
                + b.value(&coeffs, x - 1e-3))
                / 1e-6;
            assert!(
                (second - fd2).abs() < 1e-4,
                "second derivative at {x}: {second} vs {fd2}"
            );
        }
    }

    #[test]
    fn a_cubic_is_reproduced_and_has_the_exact_bending_energy() {
        // Cubics lie in the spline space: fit s = x³/1000 by interpolation
        // at n points and compare ∫ s''² with the closed form.
        let b = basis();
        let n = b.len();
        let xs: Vec<f64> = (0..n)
            .map(|k| -35.0 + 70.0 * k as f64 / (n - 1) as f64)
            .collect();
        let mut a = DMatrix::zeros(n, n);
        for (r, &x) in xs.iter().enumerate() {
            let (first, v) = b.values(x);
            for k in 0..4 {
                a[(r, first + k)] = v[k];
            }
        }
        let y = nalgebra::DVector::from_iterator(n, xs.iter().map(|x| x.powi(3) / 1000.0));
        let c = a.lu().solve(&y).unwrap();
        let c: Vec<f64> = c.iter().copied().collect();
        assert!((b.value(&c, 12.3) - 12.3f64.powi(3) / 1000.0).abs() < 1e-9);
        // s'' = 6x/1000, ∫_{-35}^{35} (6x/1000)² dx = 36e-6 · 2·35³/3.
        let omega = b.roughness_gram();
        let cv = nalgebra::DVector::from_vec(c);
        let energy = (cv.transpose() * &omega * &cv)[(0, 0)];
        let expected = 36e-6 * 2.0 * 35f64.powi(3) / 3.0;
        assert!(
            (energy / expected - 1.0).abs() < 1e-9,
            "{energy} vs {expected}"
        );
    }

    #[test]
    fn bad_knots_are_refused() {
        assert!(CubicBasis::new(0.0, 1.0, &[0.5, 0.5]).is_err());
        assert!(CubicBasis::new(0.0, 1.0, &[1.0]).is_err());
        assert!(CubicBasis::new(1.0, 1.0, &[]).is_err());
        assert!(CubicBasis::new(0.0, f64::NAN, &[]).is_err());
        assert!(CubicBasis::from_knot_vector(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]).is_err());
        let b = basis();
        assert_eq!(CubicBasis::from_knot_vector(b.knots()).unwrap(), b);
    }
}
