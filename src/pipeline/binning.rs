//! Block-mean binning of an image, for showing a camera frame larger than
//! the GPU's largest texture.
//!
//! Output pixel (X, Y) of a factor-f binning is the mean of the f×f block
//! of input pixels x ∈ [fX, fX + f), y ∈ [fY, fY + f), rounded half up:
//!
//! ```text
//! B(X, Y) = ⌊(Σ I(x, y) + f²/2) / f²⌋,
//! ```
//!
//! which keeps the bit depth and maps gray values within one count of the
//! block mean. Rows and columns beyond the last whole block are dropped
//! (at most f − 1 of each). A camera pixel x (pixel centres at integers,
//! FORMATS.md) lands at X = (x − (f − 1)/2) / f in the binned image.

use thiserror::Error;

use super::image::GrayImage;

/// Why an image cannot be binned.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BinningError {
    /// A factor of 0.
    #[error("binning factor must be at least 1")]
    ZeroFactor,
    /// The factor leaves no whole block.
    #[error("binning factor {factor} is larger than the {width}x{height} image")]
    FactorTooLarge {
        /// The factor asked for.
        factor: u32,
        /// Image width (px).
        width: u32,
        /// Image height (px).
        height: u32,
    },
}

/// The smallest factor that brings an image's longer side (px) within
/// `max_side_px` (at least 1).
pub fn factor_to_fit(longest_side_px: u32, max_side_px: usize) -> u32 {
    (longest_side_px as usize)
        .div_ceil(max_side_px.max(1))
        .max(1) as u32
}

/// `image` binned by `factor` (a copy for factor 1).
pub fn bin_mean(image: &GrayImage, factor: u32) -> Result<GrayImage, BinningError> {
    if factor == 0 {
        return Err(BinningError::ZeroFactor);
    }
    let (w, h) = (image.width() / factor, image.height() / factor);
    if w == 0 || h == 0 {
        return Err(BinningError::FactorTooLarge {
            factor,
            width: image.width(),
            height: image.height(),
        });
    }
    let n = factor * factor;
    let mut data = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in 0..factor {
                let row = image.row(y * factor + dy);
                let start = (x * factor) as usize;
                sum += row[start..start + factor as usize]
                    .iter()
                    .map(|&v| v as u32)
                    .sum::<u32>();
            }
            data.push(((sum + n / 2) / n) as u16);
        }
    }
    // Every value is a mean of in-range values, so the image is valid.
    Ok(GrayImage::from_vec(w, h, image.depth(), data).expect("binned image is valid"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;

    fn ramp(w: u32, h: u32, depth: BitDepth) -> GrayImage {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x * 7 + y * 13) as u16))
            .collect();
        GrayImage::from_vec(w, h, depth, data).unwrap()
    }

    #[test]
    fn blocks_average_with_rounding_and_keep_the_depth() {
        let img = ramp(5, 4, BitDepth::Sixteen);
        let b = bin_mean(&img, 2).unwrap();
        assert_eq!(
            (b.width(), b.height(), b.depth()),
            (2, 2, BitDepth::Sixteen)
        );
        // Block (0,0): 0, 7, 13, 20 -> 40/4 = 10.
        assert_eq!(b.get(0, 0), Some(10));
        // Block (1,1): x 2..4, y 2..4: 40, 47, 53, 60 -> 50.
        assert_eq!(b.get(1, 1), Some(50));
        // The fifth column is dropped (not a whole block).
        assert_eq!(bin_mean(&img, 1).unwrap(), img);
    }

    #[test]
    fn a_bright_pixel_keeps_its_mean_and_position() {
        let mut data = vec![0u16; 64];
        data[3 * 8 + 5] = 200; // x = 5, y = 3
        let img = GrayImage::from_vec(8, 8, BitDepth::Eight, data).unwrap();
        let b = bin_mean(&img, 4).unwrap();
        // 200 / 16 = 12.5 -> 13 in the block holding x = 5 (X = 1), y = 3 (Y = 0).
        assert_eq!(b.get(1, 0), Some(13));
        assert_eq!(b.get(0, 0), Some(0));
    }

    #[test]
    fn factors_that_fit_and_bad_factors() {
        assert_eq!(factor_to_fit(2448, 2048), 2);
        assert_eq!(factor_to_fit(2048, 2048), 1);
        assert_eq!(factor_to_fit(100, 0), 100);
        let img = ramp(3, 3, BitDepth::Eight);
        assert_eq!(bin_mean(&img, 0), Err(BinningError::ZeroFactor));
        assert!(matches!(
            bin_mean(&img, 4),
            Err(BinningError::FactorTooLarge { factor: 4, .. })
        ));
    }
}
