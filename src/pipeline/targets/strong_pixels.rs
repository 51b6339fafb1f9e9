//! The pixels of a ROI whose gradient is strong: the input of the line and
//! point-line fits (seed 001 §2.2–2.3), stored column-wise.
//!
//! Both fits run the same arithmetic over every strong pixel twice (scatter
//! matrix, noise propagation) four pixels at a time (`lanes.rs`). Stored as
//! one array per quantity, four pixels' x (or y, n_x, …) are one contiguous
//! load; stored as a list of structs they would be four scattered loads and
//! shuffles. (They are collected as structs and then copied, one plain loop
//! per array: cheaper than pushing onto seven vectors per pixel.) The
//! arrays are always a whole number of groups of four: the
//! last group is filled with pixels of zero magnitude at the ROI origin,
//! which add nothing to any of the fits' sums (every contribution is
//! weighted by a power of the magnitude).

use super::gradient::GradientField;
use super::lanes::Lanes4;
use super::ownership::Ownership;

/// A pixel with a significant gradient, in ROI-local coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradPixel {
    /// Local column.
    pub x: f64,
    /// Local row.
    pub y: f64,
    /// Local column as an index.
    pub col: u32,
    /// Local row as an index.
    pub row: u32,
    /// Unit gradient x.
    pub nx: f64,
    /// Unit gradient y.
    pub ny: f64,
    /// |∇I| (gray/px).
    pub mag: f64,
}

impl GradPixel {
    /// The filling pixel of an incomplete last group.
    const FILL: GradPixel = GradPixel {
        x: 0.0,
        y: 0.0,
        col: 0,
        row: 0,
        nx: 1.0,
        ny: 0.0,
        mag: 0.0,
    };
}

/// Strong pixels, one array per quantity (see the module essay).
#[derive(Debug, Clone, Default)]
pub struct StrongPixels {
    x: Vec<f64>,
    y: Vec<f64>,
    nx: Vec<f64>,
    ny: Vec<f64>,
    mag: Vec<f64>,
    col: Vec<u32>,
    row: Vec<u32>,
    /// The number of real pixels (the arrays hold it rounded up to 4).
    len: usize,
    /// The pixels as collected, before they are stored column-wise.
    collected: Vec<GradPixel>,
}

/// Four strong pixels side by side: `first` is the index of the first.
#[derive(Debug, Clone, Copy)]
pub struct GradLanes<L> {
    /// Index of the group's first pixel.
    pub first: usize,
    /// Local columns.
    pub x: L,
    /// Local rows.
    pub y: L,
    /// Unit gradient x.
    pub nx: L,
    /// Unit gradient y.
    pub ny: L,
    /// |∇I| (gray/px); 0 in the filling lanes.
    pub mag: L,
}

impl StrongPixels {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No pixels at all.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores `self.collected` column-wise (replacing what was there),
    /// with the last group filled up with [`GradPixel::FILL`].
    fn store_collected(&mut self) {
        let pixels = &self.collected;
        self.len = pixels.len();
        let padded = self.len.div_ceil(4) * 4;
        let f = GradPixel::FILL;
        // One plain copy loop per array, then the filling.
        fill(&mut self.x, pixels.iter().map(|p| p.x), padded, f.x);
        fill(&mut self.y, pixels.iter().map(|p| p.y), padded, f.y);
        fill(&mut self.nx, pixels.iter().map(|p| p.nx), padded, f.nx);
        fill(&mut self.ny, pixels.iter().map(|p| p.ny), padded, f.ny);
        fill(&mut self.mag, pixels.iter().map(|p| p.mag), padded, f.mag);
        fill(&mut self.col, pixels.iter().map(|p| p.col), padded, f.col);
        fill(&mut self.row, pixels.iter().map(|p| p.row), padded, f.row);
    }

    /// Pixel `i` (`i < len`).
    #[inline]
    pub fn get(&self, i: usize) -> GradPixel {
        GradPixel {
            x: self.x[i],
            y: self.y[i],
            col: self.col[i],
            row: self.row[i],
            nx: self.nx[i],
            ny: self.ny[i],
            mag: self.mag[i],
        }
    }

    /// Local columns (as coordinates).
    pub fn xs(&self) -> &[f64] {
        &self.x[..self.len]
    }

    /// Local rows (as coordinates).
    pub fn ys(&self) -> &[f64] {
        &self.y[..self.len]
    }

    /// Gradient magnitudes.
    pub fn mags(&self) -> &[f64] {
        &self.mag[..self.len]
    }

    /// (column, row) indices.
    pub fn cells(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.col[..self.len]
            .iter()
            .copied()
            .zip(self.row[..self.len].iter().copied())
    }

    /// The pixels one by one.
    pub fn iter(&self) -> impl Iterator<Item = GradPixel> + '_ {
        (0..self.len).map(|i| self.get(i))
    }

    /// The index of the first pixel of every group of four (the last
    /// group filled up), for [`StrongPixels::group`].
    pub fn group_starts(&self) -> std::iter::StepBy<std::ops::Range<usize>> {
        (0..self.x.len()).step_by(4)
    }

    /// The group of four pixels starting at `first` (from
    /// [`StrongPixels::group_starts`]).
    #[inline(always)]
    pub fn group<L: Lanes4>(&self, first: usize) -> GradLanes<L> {
        #[inline(always)]
        fn load<L: Lanes4>(v: &[f64], i: usize) -> L {
            let four: &[f64; 4] = v[i..i + 4].try_into().expect("groups are whole");
            L::from_array(*four)
        }
        GradLanes {
            first,
            x: load(&self.x, first),
            y: load(&self.y, first),
            nx: load(&self.nx, first),
            ny: load(&self.ny, first),
            mag: load(&self.mag, first),
        }
    }

    /// The columns and rows of the group of four starting at `first`, and
    /// how many of the four are real pixels.
    #[inline(always)]
    pub fn group_cells(&self, first: usize) -> ([u32; 4], [u32; 4], usize) {
        let four =
            |v: &[u32]| -> [u32; 4] { v[first..first + 4].try_into().expect("groups are whole") };
        (
            four(&self.col),
            four(&self.row),
            self.len.saturating_sub(first).min(4),
        )
    }
}

/// Replaces the contents of `v` by `values` followed by copies of
/// `filling` up to length `len` (keeps the memory).
fn fill<T: Copy>(v: &mut Vec<T>, values: impl ExactSizeIterator<Item = T>, len: usize, filling: T) {
    v.clear();
    v.extend(values);
    v.resize(len, filling);
}

impl FromIterator<GradPixel> for StrongPixels {
    fn from_iter<I: IntoIterator<Item = GradPixel>>(iter: I) -> Self {
        let mut out = StrongPixels {
            collected: iter.into_iter().collect(),
            ..StrongPixels::default()
        };
        out.store_collected();
        out
    }
}

impl GradientField {
    /// Collects the pixels whose magnitude is at least `min_fraction` of the
    /// ROI's maximum, at least `min_magnitude` (the noise floor, gray/px)
    /// and non-zero into `out` (cleared first), with their
    /// unit gradients, in row-major order. Pixels that `owner` gives to a
    /// neighbour are left out.
    pub fn strong_pixels(
        &self,
        min_fraction: f32,
        min_magnitude: f32,
        owner: &Ownership,
        out: &mut StrongPixels,
    ) {
        let mut collected = std::mem::take(&mut out.collected);
        collected.clear();
        let w = self.width();
        let (x0, y0) = self.roi.map_or((0.0, 0.0), |r| (r.x0 as f64, r.y0 as f64));
        let cut = (min_fraction * self.max_mag)
            .max(min_magnitude)
            .max(f32::MIN_POSITIVE);
        if w == 0 {
            out.collected = collected;
            out.store_collected();
            return;
        }
        let alone = owner.is_alone();
        let rows = self
            .mag
            .chunks_exact(w)
            .zip(self.gx.chunks_exact(w))
            .zip(self.gy.chunks_exact(w));
        for (row, ((mags, gxs), gys)) in rows.enumerate() {
            let y = row as f64;
            for (col, ((&m, &gx), &gy)) in mags.iter().zip(gxs).zip(gys).enumerate() {
                if m < cut {
                    continue;
                }
                let x = col as f64;
                if !(alone || owner.owns(x + x0, y + y0)) {
                    continue;
                }
                let inv = 1.0 / m as f64;
                let (nx, ny) = (gx as f64 * inv, gy as f64 * inv);
                if !owner.faces_inwards(x + x0, y + y0, nx, ny) {
                    continue;
                }
                collected.push(GradPixel {
                    x,
                    y,
                    col: col as u32,
                    row: row as u32,
                    nx,
                    ny,
                    mag: m as f64,
                });
            }
        }
        out.collected = collected;
        out.store_collected();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::lanes::F4;

    fn pixel(i: usize) -> GradPixel {
        let t = i as f64;
        GradPixel {
            x: t,
            y: 2.0 * t,
            col: i as u32,
            row: 2 * i as u32,
            nx: t.cos(),
            ny: t.sin(),
            mag: 1.0 + t,
        }
    }

    #[test]
    fn groups_hold_every_pixel_once_and_fill_with_zero_magnitude() {
        for n in [0usize, 1, 3, 4, 5, 8, 9] {
            let strong: StrongPixels = (0..n).map(pixel).collect();
            assert_eq!(strong.len(), n);
            assert_eq!(strong.is_empty(), n == 0);
            let back: Vec<GradPixel> = strong.iter().collect();
            assert_eq!(back, (0..n).map(pixel).collect::<Vec<_>>());
            let groups: Vec<GradLanes<F4>> =
                strong.group_starts().map(|i| strong.group(i)).collect();
            assert_eq!(groups.len(), n.div_ceil(4), "n {n}");
            for g in &groups {
                for lane in 0..4 {
                    let i = g.first + lane;
                    let want = if i < n { pixel(i) } else { GradPixel::FILL };
                    assert_eq!(g.x.0[lane], want.x);
                    assert_eq!(g.y.0[lane], want.y);
                    assert_eq!(g.nx.0[lane], want.nx);
                    assert_eq!(g.ny.0[lane], want.ny);
                    assert_eq!(g.mag.0[lane], want.mag);
                }
                let (cols, rows, real) = strong.group_cells(g.first);
                assert_eq!(real, (n - g.first).min(4));
                for lane in 0..real {
                    let i = g.first + lane;
                    assert_eq!((cols[lane], rows[lane]), (i as u32, 2 * i as u32));
                }
            }
        }
        let empty: StrongPixels = std::iter::empty().collect();
        assert!(empty.is_empty() && empty.group_starts().next().is_none());
    }
}
