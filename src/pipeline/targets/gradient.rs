//! Image gradient inside a target's region of interest.
//!
//! The gradient methods (line, point-line) and the Canny edges need
//! ∇I = (∂I/∂x, ∂I/∂y) (seed 001 §2.2) at the pixels of one ROI only. The
//! operator is Sobel, divided by 8 so that the result is in gray levels per
//! pixel: [−1 0 1; −2 0 2; −1 0 1]/8 for x and its transpose for y. Its
//! smoothing across the derivative direction suppresses noise (the noise of
//! one component is σ·√(12/64) = 0.43σ); its small anisotropy is
//! point-symmetric, so it bends the fitted shape but not the centre.
//!
//! The ROI's outer ring of pixels has no full 3x3 neighbourhood; its
//! gradient is set to zero, which excludes it from every method. The buffers
//! are owned by a reusable [`GradientField`], so computing a field allocates
//! only when a larger ROI than before comes along.

use super::detection::Roi;
use super::lanes::wide_fn;
use crate::pipeline::image::GrayImage;

/// The noise of one Sobel component (gray/px) for pixel noise `noise_sigma`
/// (gray levels): σ·√(12/64), see the module essay.
pub fn sobel_component_noise(noise_sigma: f64) -> f32 {
    (noise_sigma * (12.0f64 / 64.0).sqrt()) as f32
}

/// Gradient components and magnitude of one ROI, row-major, local indices.
#[derive(Debug, Clone, Default)]
pub struct GradientField {
    /// The ROI in image coordinates.
    pub roi: Option<Roi>,
    /// ∂I/∂x (gray/px).
    pub gx: Vec<f32>,
    /// ∂I/∂y (gray/px).
    pub gy: Vec<f32>,
    /// |∇I| (gray/px).
    pub mag: Vec<f32>,
    /// The largest magnitude in the ROI.
    pub max_mag: f32,
}

impl GradientField {
    /// Computes the Sobel gradient of `roi` (which must lie inside `image`
    /// and be at least 3x3; smaller ROIs leave an all-zero field).
    pub fn compute(&mut self, image: &GrayImage, roi: Roi) {
        let (w, h) = (roi.width as usize, roi.height as usize);
        let n = w * h;
        self.roi = Some(roi);
        self.max_mag = 0.0;
        if w < 3 || h < 3 {
            for buf in [&mut self.gx, &mut self.gy, &mut self.mag] {
                buf.clear();
                buf.resize(n, 0.0);
            }
            return;
        }
        // Every interior pixel is written below; only the outer ring is
        // zeroed, so the buffers are not cleared as a whole.
        for buf in [&mut self.gx, &mut self.gy, &mut self.mag] {
            buf.resize(n, 0.0);
            buf[..w].fill(0.0);
            buf[n - w..n].fill(0.0);
            for row in buf[..n].chunks_exact_mut(w) {
                row[0] = 0.0;
                row[w - 1] = 0.0;
            }
        }
        let rows = SobelRows {
            data: image.data(),
            stride: image.width() as usize,
            base: roi.y0 as usize * image.width() as usize + roi.x0 as usize,
            width: w,
            height: h,
        };
        let max = sobel_interior(&rows, &mut self.gx, &mut self.gy, &mut self.mag);
        self.max_mag = max;
    }

    /// ROI width (0 before the first `compute`).
    pub fn width(&self) -> usize {
        self.roi.map_or(0, |r| r.width as usize)
    }

    /// ROI height.
    pub fn height(&self) -> usize {
        self.roi.map_or(0, |r| r.height as usize)
    }

    /// Bilinear interpolation of the magnitude at local (x, y); zero outside.
    #[inline]
    pub fn mag_at(&self, x: f32, y: f32) -> f32 {
        let (w, h) = (self.width(), self.height());
        if !(x >= 0.0 && y >= 0.0) {
            return 0.0;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        if x0 + 1 >= w || y0 + 1 >= h {
            return 0.0;
        }
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let k = y0 * w + x0;
        let m = &self.mag;
        (m[k] * (1.0 - fx) + m[k + 1] * fx) * (1.0 - fy)
            + (m[k + w] * (1.0 - fx) + m[k + w + 1] * fx) * fy
    }
}

/// Where a ROI's samples are: `data[base + y * stride + x]` for local
/// (x, y) in `width` x `height`.
struct SobelRows<'a> {
    data: &'a [u16],
    stride: usize,
    base: usize,
    width: usize,
    height: usize,
}

wide_fn! {
    /// Sobel/8 gradient and magnitude of the ROI's interior pixels into the
    /// row-major buffers; returns the largest magnitude.
    fn sobel_interior(rows: &SobelRows, gx: &mut [f32], gy: &mut [f32], mag: &mut [f32]) -> f32 {
        let SobelRows {
            data,
            stride,
            base,
            width: w,
            height: h,
        } = *rows;
        // The interior of each row as equal-length slices, so that the
        // compiler drops the bounds checks and vectorises the row.
        let m = w - 2;
        // Magnitudes are never negative, and the bits of non-negative
        // floats order as the floats do: an integer maximum, which
        // vectorises (a float maximum does not, because of NaN rules).
        let mut max_bits = 0u32;
        for y in 1..h - 1 {
            let row = |dy: usize| &data[base + (y + dy - 1) * stride..][..w];
            let (r0, r1, r2) = (row(0), row(1), row(2));
            let (a, b, c) = (&r0[..m], &r0[1..m + 1], &r0[2..m + 2]);
            let (d, f) = (&r1[..m], &r1[2..m + 2]);
            let (g, hh, i) = (&r2[..m], &r2[1..m + 1], &r2[2..m + 2]);
            let k = y * w + 1;
            let gx = &mut gx[k..k + m];
            let gy = &mut gy[k..k + m];
            let mag = &mut mag[k..k + m];
            for j in 0..m {
                let (a, b, c) = (a[j] as i32, b[j] as i32, c[j] as i32);
                let (d, f) = (d[j] as i32, f[j] as i32);
                let (g, hh, i) = (g[j] as i32, hh[j] as i32, i[j] as i32);
                let sx = (c + 2 * f + i) - (a + 2 * d + g);
                let sy = (g + 2 * hh + i) - (a + 2 * b + c);
                let (fx, fy) = (sx as f32 * 0.125, sy as f32 * 0.125);
                gx[j] = fx;
                gy[j] = fy;
                mag[j] = (fx * fx + fy * fy).sqrt();
            }
            max_bits = mag.iter().fold(max_bits, |acc, v| acc.max(v.to_bits()));
        }
        f32::from_bits(max_bits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;

    #[test]
    fn a_ramp_has_its_slope_as_gradient() {
        // I = 3x + 2y: Sobel/8 returns exactly (3, 2) inside.
        let data: Vec<u16> = (0..10u16)
            .flat_map(|y| (0..12u16).map(move |x| 3 * x + 2 * y))
            .collect();
        let img = GrayImage::from_vec(12, 10, BitDepth::Eight, data).unwrap();
        let mut g = GradientField::default();
        g.compute(
            &img,
            Roi {
                x0: 2,
                y0: 1,
                width: 6,
                height: 5,
            },
        );
        assert_eq!(g.gx[6 + 1], 3.0);
        assert_eq!(g.gy[2 * 6 + 3], 2.0);
        // The border ring is zero.
        assert_eq!(g.gx[0], 0.0);
        assert!((g.max_mag - 13f32.sqrt()).abs() < 1e-5);
        assert!((g.mag_at(2.5, 2.5) - 13f32.sqrt()).abs() < 1e-5);
        assert_eq!(g.mag_at(-1.0, 2.0), 0.0);
        assert_eq!(g.mag_at(f32::NAN, 2.0), 0.0);
    }

    #[test]
    fn tiny_roi_gives_an_empty_field() {
        let img = GrayImage::filled(4, 4, BitDepth::Eight, 9).unwrap();
        let mut g = GradientField::default();
        g.compute(
            &img,
            Roi {
                x0: 0,
                y0: 0,
                width: 2,
                height: 4,
            },
        );
        assert_eq!(g.max_mag, 0.0);
        assert_eq!(g.mag.len(), 8);
    }
}
