//! The parameters of target detection ([`super::detection`]) and their
//! validation.
//!
//! # Threshold
//!
//! Otsu's threshold (maximal between-class variance) on a histogram of
//! about 64k samples, raised to at least `otsu_floor_sigmas` noise sigmas
//! above the background where Otsu's lands inside the background's noise
//! (dim targets on a noisy background; `threshold.rs`), or a fixed user
//! threshold. A flat image (all samples in one bin, e.g. fully saturated)
//! has no threshold and no targets.
//!
//! # Domains
//!
//! [`DetectionParams::validate`] refuses what cannot work: a scan stride
//! outside 1..=16, an empty area range, ratios outside [0, 1], negative or
//! non-finite contrasts, noise floors outside [0, 100] sigmas, and a margin
//! under the 2-pixel frame the gradient needs.

use super::threshold::AutomaticThreshold;
use super::TargetError;

/// The threshold a detection used.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ThresholdUsed {
    /// The user's fixed threshold.
    Fixed(u16),
    /// Otsu's with its noise floor (`threshold.rs`).
    Automatic(AutomaticThreshold),
}

impl ThresholdUsed {
    /// The threshold (sample units): foreground is strictly above it.
    pub fn value(&self) -> u16 {
        match self {
            ThresholdUsed::Fixed(t) => *t,
            ThresholdUsed::Automatic(a) => a.threshold,
        }
    }
}

/// How the detection threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Threshold {
    /// Otsu's threshold on a subsampled histogram, raised to the noise
    /// floor [`DetectionParams::otsu_floor_sigmas`] (`threshold.rs`).
    Otsu,
    /// A fixed sample value: pixels strictly above it are foreground.
    Fixed(u16),
}

/// Parameters of [`detect_targets`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DetectionParams {
    /// The threshold rule.
    pub threshold: Threshold,
    /// [`Threshold::Otsu`] is raised to at least the background plus this
    /// many pixel-noise sigmas (0: Otsu's alone).
    pub otsu_floor_sigmas: f64,
    /// Smallest blob (pixels above threshold) kept.
    pub min_area_px: u32,
    /// Largest blob kept.
    pub max_area_px: u32,
    /// Smallest minor/major axis ratio (from second moments) kept.
    pub min_axis_ratio: f64,
    /// Below this pixel-area / moment-ellipse-area ratio a blob is reported
    /// as merged (partial).
    pub min_fill_ratio: f64,
    /// Smallest peak above the local background (gray levels).
    pub min_contrast: f64,
    /// Smallest peak above the local background in local noise sigmas.
    pub min_contrast_sigmas: f64,
    /// Margin added around the blob's bounding box to form the ROI (px);
    /// it must hold the blurred edge (≥ 3 PSF sigmas).
    pub margin_px: u32,
    /// Rows skipped by the seed scan (1 = every row).
    pub scan_stride: u32,
}

impl Default for DetectionParams {
    fn default() -> Self {
        Self {
            threshold: Threshold::Otsu,
            otsu_floor_sigmas: 4.0,
            min_area_px: 12,
            max_area_px: 200_000,
            min_axis_ratio: 0.3,
            min_fill_ratio: 0.95,
            min_contrast: 10.0,
            min_contrast_sigmas: 5.0,
            margin_px: 5,
            scan_stride: 4,
        }
    }
}

impl DetectionParams {
    /// Checks the parameters for values that cannot work.
    pub fn validate(&self) -> Result<(), TargetError> {
        let bad = |name: &'static str, reason: &str| {
            Err(TargetError::InvalidParameter {
                name,
                reason: reason.to_string(),
            })
        };
        if self.scan_stride == 0 || self.scan_stride > 16 {
            return bad("scan_stride", "must be 1..=16");
        }
        if self.min_area_px > self.max_area_px {
            return bad("min_area_px", "exceeds max_area_px");
        }
        if !(0.0..=1.0).contains(&self.min_axis_ratio) {
            return bad("min_axis_ratio", "must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.min_fill_ratio) {
            return bad("min_fill_ratio", "must be in [0, 1]");
        }
        if !(0.0..=100.0).contains(&self.otsu_floor_sigmas) {
            return bad("otsu_floor_sigmas", "must be in [0, 100]");
        }
        if !self.min_contrast.is_finite() || self.min_contrast < 0.0 {
            return bad("min_contrast", "must be finite and >= 0");
        }
        if !(0.0..=100.0).contains(&self.min_contrast_sigmas) {
            return bad("min_contrast_sigmas", "must be in [0, 100]");
        }
        if self.margin_px < 2 || self.margin_px > 64 {
            return bad(
                "margin_px",
                "must be 2..=64 (the gradient needs a 2-pixel frame)",
            );
        }
        Ok(())
    }
}
