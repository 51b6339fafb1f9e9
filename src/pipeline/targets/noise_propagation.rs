//! First-order propagation of independent pixel noise to the centre of a
//! gradient-based fit (line, point-line), through the Sobel operator.
//!
//! # Model
//!
//! A fit that uses the gradients g_i of many pixels has centre
//! sensitivities a_i^x = ∂c/∂g_x,i and a_i^y = ∂c/∂g_y,i (2-vectors,
//! supplied by the method). Sobel (`gradient.rs`) makes every g_i a linear
//! combination of the 3x3 samples around pixel i, so the sensitivity to a
//! sample I_k is
//!
//! ```text
//! d_k = Σ_i (a_i^x K_x(k − i) + a_i^y K_y(k − i)) / 8,
//! ```
//!
//! and with independent noise σ_n per sample Σc = σ_n² Σ_k d_k d_kᵀ. Unlike
//! a residual-based estimate this is not inflated by the systematic
//! (centre-neutral) misfit of the pixels beside the edge, and it counts the
//! correlation that the shared 3x3 neighbourhoods create.
//!
//! # Cost
//!
//! The two kernels together touch the 8 neighbours of i (not i itself)
//! with four distinct coefficient vectors, p = (a^x + a^y)/8,
//! q = (a^x − a^y)/8, u = a^x/4 and v = a^y/4: pixel (x, y) adds
//!
//! ```text
//! row y−1:  −p  −v  +q        (columns x−1, x, x+1)
//! row y:    −u   ·  +u
//! row y+1:  −q  +v  +p
//! ```
//!
//! The fits hand over their pixels in row-major order, mostly in runs of
//! neighbours along a row. Along a run the three contributions that land
//! on one column are summed first — column c receives, from the pixels at
//! c−1, c and c+1 of the run,
//!
//! ```text
//! row y−1:  q(c−1) − v(c) − p(c+1)
//! row y:    u(c−1) − u(c+1)
//! row y+1:  p(c−1) + v(c) − q(c+1)
//! ```
//!
//! — so each pixel costs three read-modify-writes of the (d_x, d_y) map
//! instead of eight. The map is zeroed as it is summed, and only over the
//! rectangle the pixels touched.

use nalgebra::Matrix2;

use super::lanes::{wide_fn, Lanes4, V2};
use super::strong_pixels::StrongPixels;

/// The accumulator of the d_k (see the module essay), reused from target
/// to target without allocating.
#[derive(Debug, Clone, Default)]
pub struct NoisePropagation {
    width: usize,
    height: usize,
    /// d_k = (∂c_x/∂I_k, ∂c_y/∂I_k), row-major; zero outside `touched`.
    d: Vec<V2>,
    /// The rectangle [x0, x1) x [y0, y1) the added pixels may write to.
    touched: [usize; 4],
    /// Set by `reset`, cleared by `covariance` (which zeroes what it reads).
    dirty: bool,
    /// The pixels added since `reset`, in the order given.
    groups: Vec<Group>,
}

/// Up to four pixels handed over together, as the fits compute them.
#[derive(Debug, Clone, Copy)]
struct Group {
    cols: [u32; 4],
    rows: [u32; 4],
    /// How many of the four are pixels.
    len: usize,
    /// Per pixel: a^x and a^y of the centre's x, then of its y.
    ax_of_cx: [f64; 4],
    ay_of_cx: [f64; 4],
    ax_of_cy: [f64; 4],
    ay_of_cy: [f64; 4],
}

/// The (p, q, u, v) of a pixel (see the module essay).
type Pquv = [V2; 4];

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
        self.groups.clear();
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
    /// neighbourhood in the ROI (others are ignored). Any order is right;
    /// row-major order is fastest.
    pub fn add(&mut self, x: usize, y: usize, ax: V2, ay: V2) {
        let (x, y) = (
            x.min(u32::MAX as usize) as u32,
            y.min(u32::MAX as usize) as u32,
        );
        self.groups.push(Group {
            cols: [x, 0, 0, 0],
            rows: [y, 0, 0, 0],
            len: 1,
            ax_of_cx: [ax.0[0], 0.0, 0.0, 0.0],
            ay_of_cx: [ay.0[0], 0.0, 0.0, 0.0],
            ax_of_cy: [ax.0[1], 0.0, 0.0, 0.0],
            ay_of_cy: [ay.0[1], 0.0, 0.0, 0.0],
        });
    }

    /// [`NoisePropagation::add`] for the group of four `pixels` starting at
    /// `first`, given the lanes (a^x, a^y) of the centre's x coordinate
    /// (`of_cx`) and of its y coordinate (`of_cy`).
    #[inline(always)]
    pub fn add_group<L: Lanes4>(
        &mut self,
        pixels: &StrongPixels,
        first: usize,
        of_cx: (L, L),
        of_cy: (L, L),
    ) {
        let (cols, rows, len) = pixels.group_cells(first);
        self.groups.push(Group {
            cols,
            rows,
            len,
            ax_of_cx: of_cx.0.to_array(),
            ay_of_cx: of_cx.1.to_array(),
            ax_of_cy: of_cy.0.to_array(),
            ay_of_cy: of_cy.1.to_array(),
        });
    }

    /// Spreads the added pixels over the map, run by run (module essay).
    fn spread(&mut self) {
        let zero: Pquv = [V2::default(); 4];
        let w = self.width;
        let d = &mut self.d[..];
        // The run: its row, the column its next pixel would have, the
        // (p, q, u, v) of its last two pixels (zero before its start).
        let (mut row, mut next_col) = (usize::MAX, usize::MAX);
        let (mut before_last, mut last) = (zero, zero);
        let [tx0, tx1, ty0, ty1] = self.touched;
        for g in &self.groups {
            for i in 0..g.len {
                let (x, y) = (g.cols[i] as usize, g.rows[i] as usize);
                if x <= tx0 || x + 1 >= tx1 || y <= ty0 || y + 1 >= ty1 {
                    continue;
                }
                if !(y == row && x == next_col) {
                    if row != usize::MAX {
                        add_column(d, w, row, next_col - 1, &before_last, &last, &zero);
                        add_column(d, w, row, next_col, &last, &zero, &zero);
                    }
                    (row, before_last, last) = (y, zero, zero);
                }
                let ax = V2([g.ax_of_cx[i], g.ax_of_cy[i]]);
                let ay = V2([g.ay_of_cx[i], g.ay_of_cy[i]]);
                let pquv = [(ax + ay) * 0.125, (ax - ay) * 0.125, ax * 0.25, ay * 0.25];
                // Column x − 1 has now received everything from this run.
                add_column(d, w, y, x - 1, &before_last, &last, &pquv);
                (before_last, last, next_col) = (last, pquv, x + 1);
            }
        }
        if row != usize::MAX {
            add_column(d, w, row, next_col - 1, &before_last, &last, &zero);
            add_column(d, w, row, next_col, &last, &zero, &zero);
        }
        self.groups.clear();
    }

    /// Σc for noise `noise_sigma` per sample (gray levels); leaves the map
    /// zeroed for the next [`NoisePropagation::reset`].
    pub fn covariance(&mut self, noise_sigma: f64) -> Option<Matrix2<f64>> {
        self.spread();
        let [x0, x1, _, _] = self.touched;
        let [sxx, sxy, syy] = if self.dirty && x0 < x1 {
            sum_and_clear(&mut self.d, self.width, self.touched)
        } else {
            [0.0; 3]
        };
        self.dirty = false;
        let v = noise_sigma * noise_sigma;
        let cov = Matrix2::new(sxx, sxy, sxy, syy) * v;
        cov.iter().all(|x| x.is_finite()).then_some(cov)
    }
}

/// Adds to column `c` of rows `y − 1 ..= y + 1` of the map `d` (row length
/// `w`) what a run's pixels at columns c − 1 (`l`), c (`m`) and c + 1
/// (`r`) give it (module essay).
#[inline(always)]
fn add_column(d: &mut [V2], w: usize, y: usize, c: usize, l: &Pquv, m: &Pquv, r: &Pquv) {
    let k = (y - 1) * w + c;
    d[k] += l[1] - m[3] - r[0];
    d[k + w] += l[2] - r[2];
    d[k + 2 * w] += l[0] + m[3] - r[1];
}

wide_fn! {
    /// [Σ d_x², Σ d_x d_y, Σ d_y²] over the rectangle `[x0, x1, y0, y1]` of
    /// the map `d` (row length `width`), which it zeroes; two cells at a
    /// time (`lanes.rs`), the products d_x d_y from the lanes swapped in
    /// pairs.
    fn sum_and_clear<L>(d: &mut [V2], width: usize, rect: [usize; 4]) -> [f64; 3] {
        let [x0, x1, y0, y1] = rect;
        let (mut sq, mut cross) = (L::default(), L::default());
        let mut rest = [0.0; 3];
        for row in d.chunks_exact_mut(width).take(y1).skip(y0) {
            let mut pairs = row[x0..x1].chunks_exact_mut(2);
            for pair in &mut pairs {
                let v = L::from_array([pair[0].0[0], pair[0].0[1], pair[1].0[0], pair[1].0[1]]);
                sq += v * v;
                cross += v * v.swap_pairs();
                pair.fill(V2::default());
            }
            for cell in pairs.into_remainder() {
                let V2([a, b]) = std::mem::take(cell);
                rest = [rest[0] + a * a, rest[1] + a * b, rest[2] + b * b];
            }
        }
        let ([sq0, sq1, sq2, sq3], [c0, _, c2, _]) = (sq.to_array(), cross.to_array());
        [(sq0 + sq2) + rest[0], (c0 + c2) + rest[1], (sq1 + sq3) + rest[2]]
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ_k d_k d_kᵀ (σ = 1) with the Sobel/8 kernels written out:
    /// d_k = Σ_i (a_i^x K_x(k − i) + a_i^y K_y(k − i)).
    // The Sobel kernel is indexed both as KX[dy][dx] and transposed (the
    // y derivative): index loops say that more plainly than iterators.
    #[allow(clippy::needless_range_loop)]
    fn explicit_sobel_sum(w: usize, h: usize, inputs: &[(usize, usize, V2, V2)]) -> [f64; 3] {
        const KX: [[f64; 3]; 3] = [[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]];
        let mut d = vec![[0.0f64; 2]; w * h];
        for &(x, y, ax, ay) in inputs {
            for (dy, kx_row) in KX.iter().enumerate() {
                for (dx, &kx) in kx_row.iter().enumerate() {
                    // K_y is the transpose of K_x.
                    let ky = KX[dx][dy];
                    let k = (y + dy - 1) * w + x + dx - 1;
                    for c in 0..2 {
                        d[k][c] += (ax.0[c] * kx + ay.0[c] * ky) / 8.0;
                    }
                }
            }
        }
        d.iter().fold([0.0; 3], |[sxx, sxy, syy], [a, b]| {
            [sxx + a * a, sxy + a * b, syy + b * b]
        })
    }

    fn sensitivity(i: usize) -> (V2, V2) {
        let t = i as f64;
        (
            V2([(t * 0.7).sin(), (t * 1.3).cos()]),
            V2([(t * 0.4).cos(), -(t * 0.9).sin()]),
        )
    }

    fn assert_matches(cov: Matrix2<f64>, want: [f64; 3], noise: f64) {
        let v = noise * noise;
        for (got, want) in [
            (cov[(0, 0)], want[0]),
            (cov[(0, 1)], want[1]),
            (cov[(1, 1)], want[2]),
        ] {
            assert!((got - v * want).abs() < 1e-12, "{got} vs {}", v * want);
        }
    }

    #[test]
    fn scattered_pixels_equal_the_explicit_sobel_sum() {
        let (w, h) = (7usize, 6usize);
        let inputs: Vec<(usize, usize, V2, V2)> = (0..9)
            .map(|i| {
                let (ax, ay) = sensitivity(i);
                (1 + i % 5, 1 + (i * 3) % 4, ax, ay)
            })
            .collect();
        let mut prop = NoisePropagation::default();
        prop.reset(w, h, (0, w - 1), (0, h - 1));
        for &(x, y, ax, ay) in &inputs {
            prop.add(x, y, ax, ay);
        }
        // A pixel on the ROI's outer ring has no full neighbourhood.
        prop.add(0, 3, V2([1.0, 1.0]), V2([1.0, 1.0]));
        let cov = prop.covariance(2.0).unwrap();
        assert!(prop.d.iter().all(|v| *v == V2::default()));
        assert_matches(cov, explicit_sobel_sum(w, h, &inputs), 2.0);
    }

    #[test]
    fn runs_along_rows_equal_the_explicit_sobel_sum() {
        // A band of row-major pixels with runs of 1 to 9, gaps of one and
        // two columns, runs that end where the next row's begins and a
        // pixel repeated (two fits' worth of the same pixel).
        let (w, h) = (13usize, 8usize);
        let mut inputs = Vec::new();
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                if (x * 7 + y * 3) % 5 != 0 || (y == 3 && x > 8) {
                    let (ax, ay) = sensitivity(inputs.len());
                    inputs.push((x, y, ax, ay));
                }
            }
        }
        let (ax, ay) = sensitivity(99);
        inputs.insert(20, (inputs[19].0, inputs[19].1, ax, ay));
        let mut prop = NoisePropagation::default();
        prop.reset(w, h, (1, w - 2), (1, h - 2));
        for &(x, y, ax, ay) in &inputs {
            prop.add(x, y, ax, ay);
        }
        let cov = prop.covariance(1.5).unwrap();
        assert_matches(cov, explicit_sobel_sum(w, h, &inputs), 1.5);
        // The same pixels in reverse order (no runs at all).
        prop.reset(w, h, (1, w - 2), (1, h - 2));
        for &(x, y, ax, ay) in inputs.iter().rev() {
            prop.add(x, y, ax, ay);
        }
        assert_matches(
            prop.covariance(1.5).unwrap(),
            explicit_sobel_sum(w, h, &inputs),
            1.5,
        );
    }

    #[test]
    fn a_reset_leaves_nothing_behind() {
        let mut prop = NoisePropagation::default();
        prop.reset(7, 6, (0, 6), (0, 5));
        prop.add(2, 2, V2([1.0, 1.0]), V2([1.0, 1.0]));
        prop.add(3, 2, V2([1.0, 1.0]), V2([1.0, 1.0]));
        // A reset to another size without a covariance in between.
        prop.reset(5, 9, (1, 3), (1, 7));
        assert_eq!(prop.covariance(2.0).unwrap(), Matrix2::zeros());
        assert!(prop.d.iter().all(|v| *v == V2::default()));
    }
}
