//! The binary centroid: the mean position of the target's pixels above a
//! local threshold half-way between the background and the peak.
//!
//! This is the simplest centroid of photogrammetry and the baseline of the
//! seed's comparison (§1.2). Every pixel above the threshold weighs 1, so
//! the estimate moves in steps as pixels cross the threshold: its error is
//! dominated by the digitisation of the contour (about 0.3 px / √(perimeter
//! px) for a sharp edge) and hardly by the noise, and no residual measures
//! it. It therefore reports no uncertainty. Semi-axes are 2√λ of the pixel
//! set's second moments (each pixel a unit square, +1/12 px² per axis).

use super::conic::{moment_axes, Ellipse};
use super::detection::Roi;
use super::ownership::Ownership;
use super::{EllipseFit, FitError};
use crate::pipeline::image::GrayImage;

/// The binary centroid of `roi` at the level (background + peak)/2, over
/// the pixels that `owner` assigns to the target.
pub fn binary_centroid(
    image: &GrayImage,
    roi: Roi,
    background: f64,
    peak: f64,
    owner: &Ownership,
) -> Result<EllipseFit, FitError> {
    let level = 0.5 * (background + peak);
    let (mut n, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0u64, 0.0f64, 0.0, 0.0, 0.0, 0.0);
    for r in 0..roi.height {
        let y = (roi.y0 + r) as f64;
        let row = &image.row(roi.y0 + r)[roi.x0 as usize..(roi.x0 + roi.width) as usize];
        for (c, &v) in row.iter().enumerate() {
            let x = (roi.x0 as usize + c) as f64;
            if v as f64 > level && (owner.is_alone() || owner.owns(x, y)) {
                n += 1;
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
                syy += y * y;
            }
        }
    }
    if n == 0 {
        return Err(FitError::TooFewPoints {
            found: 0,
            needed: 1,
        });
    }
    let k = n as f64;
    let (x, y) = (sx / k, sy / k);
    let (semi_major, semi_minor, angle_deg) = moment_axes(
        sxx / k - x * x + 1.0 / 12.0,
        sxy / k - x * y,
        syy / k - y * y + 1.0 / 12.0,
    );
    Ok(EllipseFit {
        ellipse: Ellipse {
            x,
            y,
            semi_major,
            semi_minor,
            angle_deg,
        },
        centre_cov_px2: None,
        points_used: n as usize,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::ownership::Disc;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    #[test]
    fn binary_centroid_is_within_digitisation_error() {
        // Perimeter ~63 px: digitisation error ~0.3/√63 ≈ 0.04 px; allow 0.1.
        let t = EllipseSpec {
            x: 20.3,
            y: 19.6,
            semi_major: 10.0,
            semi_minor: 10.0,
            angle_deg: 0.0,
        };
        let img = render_targets(40, 40, &[t], &RenderParams::default(), 0).unwrap();
        let roi = Roi {
            x0: 3,
            y0: 3,
            width: 34,
            height: 34,
        };
        let alone = Ownership {
            own: Disc {
                x: 20.0,
                y: 20.0,
                radius: 10.0,
            },
            others: &[],
        };
        let fit = binary_centroid(&img, roi, 20.0, 200.0, &alone).unwrap();
        assert!((fit.ellipse.x - 20.3).abs() < 0.1 && (fit.ellipse.y - 19.6).abs() < 0.1);
        assert!(
            (fit.ellipse.semi_major - 10.0).abs() < 0.3,
            "{:?}",
            fit.ellipse
        );
        assert!(fit.centre_cov_px2.is_none());
        assert!(matches!(
            binary_centroid(&img, roi, 20.0, 1000.0, &alone),
            Err(FitError::TooFewPoints { found: 0, .. })
        ));
    }
}
