//! The local background and noise of a detected blob: robust statistics of
//! the one-pixel border ring of its ROI (`detection.rs`).
//!
//! The ring lies outside the blob's bounding box by the ROI margin, so it
//! holds background samples, perhaps with a few of a neighbouring target.
//! The background is their median and the noise sigma their median
//! absolute deviation (MAD) times 1.4826 = 1/Φ⁻¹(3/4), which makes it a
//! consistent estimate of a Gaussian's sigma (`robust_stats.rs`); both
//! ignore up to half the ring being something else.
//!
//! The samples are integers, so the median is taken by selection on them
//! rather than with `robust_stats::median`:
//! the element of rank ⌊n/2⌋ (the upper of the two middle values for an
//! even count; a ring of a w×h ROI has 2(w + h) − 4 samples, always even),
//! and the absolute deviations are kept in half-gray units so that they
//! stay integers. No allocation: the ring buffer is reused.

use super::roi::Roi;
use crate::pipeline::image::GrayImage;
use crate::pipeline::robust_stats::MAD_TO_SIGMA;

/// Median and MAD·1.4826 of the one-pixel border ring of `roi`.
pub(super) fn ring_statistics(image: &GrayImage, roi: Roi, ring: &mut Vec<u16>) -> (f64, f64) {
    ring.clear();
    let (x1, y1) = (roi.x0 + roi.width - 1, roi.y0 + roi.height - 1);
    ring.extend_from_slice(&image.row(roi.y0)[roi.x0 as usize..=x1 as usize]);
    if y1 > roi.y0 {
        ring.extend_from_slice(&image.row(y1)[roi.x0 as usize..=x1 as usize]);
    }
    for y in roi.y0 + 1..y1 {
        let row = image.row(y);
        ring.push(row[roi.x0 as usize]);
        if x1 > roi.x0 {
            ring.push(row[x1 as usize]);
        }
    }
    let mid = ring.len() / 2;
    let median = *ring.select_nth_unstable(mid).1 as f64;
    // Reuse the buffer for absolute deviations, in half-gray units so that
    // they stay integers.
    for v in ring.iter_mut() {
        *v = ((*v as f64 - median).abs() * 2.0).min(u16::MAX as f64) as u16;
    }
    let mad = *ring.select_nth_unstable(mid).1 as f64 / 2.0;
    (median, MAD_TO_SIGMA * mad)
}
