//! One cross-section of a stripe and its background.
//!
//! A section is a short run of pixels across the stripe: a column window
//! for the horizontal stripe, a row window for the vertical one (seed 000:
//! "the row/column-wise scan of the stripe image"). Its samples `v_i` sit at
//! integer positions `start + i` along the section axis (image y for a
//! column, image x for a row), pixel centres as in FORMATS.md.
//!
//! # Background
//!
//! A constant offset under a Gaussian only scales the fit; a *sloped*
//! background (ambient light falling across the screen) skews it and moves
//! every centre the same way, i.e. shifts the fitted line. So the background
//! is modelled as linear along the section, `b(i) = b_0 + b_1 i`, through
//! the means of the `k = max(2, n/6)` outermost samples at each end (the
//! window is wide enough, ≥ 2x the above-threshold half-width plus 3 px, for
//! those to be stripe-free). Every section method sees the background-free
//! signal `z_i = v_i − b(i)`.

/// A cross-section: samples, their first position and the sensor maximum.
#[derive(Debug, Clone, Copy)]
pub struct Profile<'a> {
    /// Samples along the section axis.
    pub values: &'a [u16],
    /// Image coordinate (px) of `values[0]` along the section axis.
    pub start_px: i64,
    /// Saturation value (255 or 65535).
    pub saturation: u16,
}

/// A linear background `b(i) = offset + slope · i` along a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Background {
    /// Level at sample 0 (gray).
    pub offset_gray: f64,
    /// Change per sample (gray/px).
    pub slope_gray_per_px: f64,
}

impl Background {
    /// The background at sample index `i`.
    #[inline]
    pub fn at(&self, i: usize) -> f64 {
        self.offset_gray + self.slope_gray_per_px * i as f64
    }
}

/// Estimates the linear background from both ends of the profile; `None`
/// for profiles shorter than 6 samples.
pub fn estimate_background(values: &[u16]) -> Option<Background> {
    let n = values.len();
    if n < 6 {
        return None;
    }
    let k = (n / 6).max(2);
    let left: f64 = values[..k].iter().map(|&v| v as f64).sum::<f64>() / k as f64;
    let right: f64 = values[n - k..].iter().map(|&v| v as f64).sum::<f64>() / k as f64;
    let (il, ir) = (
        0.5 * (k as f64 - 1.0),
        n as f64 - 1.0 - 0.5 * (k as f64 - 1.0),
    );
    let slope = (right - left) / (ir - il);
    Some(Background {
        offset_gray: left - slope * il,
        slope_gray_per_px: slope,
    })
}

/// The sub-pixel centre of one cross-section, from any section method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionCenter {
    /// Centre along the section axis, image coordinate (px).
    pub center_px: f64,
    /// Fitted Gaussian width along the section axis (px); the second-moment
    /// width for gray gravity.
    pub width_px: f64,
    /// Fitted amplitude above the background (gray).
    pub amplitude_gray: f64,
    /// Number of samples that entered the estimate.
    pub used: u32,
    /// Samples excluded by the saturation rule (IGCF only).
    pub saturated_excluded: u32,
}

/// Why a section gave no centre (the section is skipped, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionReject {
    /// The profile is too short for the method.
    TooShort,
    /// No sample rises above the background.
    NoSignal,
    /// Fewer than 5 usable samples remain after the saturation rule.
    TooFewUsable,
    /// The fit failed or converged outside the window / to an absurd width.
    BadFit,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn background_of_a_ramp_is_exact() {
        let v: Vec<u16> = (0..24).map(|i| 10 + 2 * i).collect();
        let b = estimate_background(&v).unwrap();
        assert!((b.offset_gray - 10.0).abs() < 1e-12);
        assert!((b.slope_gray_per_px - 2.0).abs() < 1e-12);
        assert!((b.at(5) - 20.0).abs() < 1e-12);
    }

    #[test]
    fn short_profile_has_no_background() {
        assert_eq!(estimate_background(&[1, 2, 3, 4, 5]), None);
    }
}
