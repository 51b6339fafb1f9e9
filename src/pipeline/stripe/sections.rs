//! The cross-sections of one stripe, and their centres.
//!
//! Seed 000: "This process is repeated for multiple cross-sections along
//! the stripe." For the horizontal stripe every column (every
//! `section_step_px`-th) between the stripe's ends is a section, for the
//! vertical one every row. A section is a window centred on the coarse
//! centreline with half-width `2 · run width + 3 px` (4x the
//! above-threshold half-width plus 3 px: wide enough for a tail-free
//! background estimate at its ends, narrow enough to stay clear of other
//! light; see [`window_half_width`]).
//!
//! # The crossing region
//!
//! Where the two stripes overlap, a section sees both, and neither profile
//! is Gaussian. A section of the horizontal stripe at column `x` is skipped
//! when the vertical stripe's light can reach its window: when
//! `|x − x_v(y_h(x))| ≤ hw_v + hw_h |tan(v)| + 2 px`, with `hw` the window
//! half-widths and `x_v(y)` the vertical coarse line; likewise for the
//! vertical stripe's rows. So the crossing region is excluded from both
//! line fits, as the issue demands.
//!
//! Near the image border the window is cut short, as long as the stripe's
//! above-threshold core plus 3 px stays inside on both sides; the
//! background then comes from the intact end alone
//! ([`super::profile::Clip`]) and the section is counted as clipped.
//! Closer to the border the section is skipped.

use super::gauss_fit::GaussFit;
use super::igcf::igcf_center_prepared;
use super::igcf_wide::igcf_wide_prepared;
use super::log_parabola::log_parabola_prepared;
pub use super::profile::SectionAxis;
use super::profile::{prepare_clipped, Clip, Profile, SectionReject};
use super::section_baselines::{gray_gravity_in, gray_gravity_prepared, plain_gaussian_prepared};
use super::segment::CoarseStripe;
use super::speckle_log::speckle_fit;
use super::steger::{steger_center, StegerKernels};
use super::CenterMethod;
use crate::pipeline::image::GrayImage;

/// The largest default scan step of the segmentation (px).
const MAX_SCAN_STEP_PX: f64 = 32.0;

/// One section centre in image coordinates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SectionPoint {
    /// x (px).
    pub x_px: f64,
    /// y (px).
    pub y_px: f64,
    /// Fitted width along the section axis (px).
    pub width_px: f64,
    /// Samples used by the section method.
    pub used: u32,
    /// Samples excluded by the saturation rule.
    pub saturated_excluded: u32,
    /// The gray-gravity centre of the same section along the section axis
    /// (px), computed for the fused method only.
    pub gray_gravity_px: Option<f64>,
    /// The speckle-limited log-parabola centre (LP-S) of the same section
    /// along the section axis (px), computed for the fused method only.
    pub speckle_px: Option<f64>,
}

/// Counts of skipped sections, for the warnings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SectionStats {
    /// Sections attempted.
    pub attempted: usize,
    /// Skipped in the crossing region.
    pub crossing: usize,
    /// Skipped because the stripe is too close to the image border for a
    /// window (less than half its width plus 3 px on one side).
    pub outside: usize,
    /// Measured in a window cut short by the image border (background from
    /// the intact end only, see [`super::profile::Clip`]).
    pub clipped: usize,
    /// Rejected by the section method (no signal, too few usable samples, bad fit).
    pub rejected: usize,
}

/// The window half-width for a stripe of the given above-threshold run
/// width: `2 run + 3` px. The run of a stripe whose peak is 1.5–10x the
/// threshold is 1.8–4.3σ wide, so the window reaches 4–9σ, and the
/// background samples at its ends (the outer sixth of the window) lie
/// beyond about 3.5σ, where the stripe adds < 0.2 % of its peak. A
/// narrower window (tried: `run + 3`) lets the stripe's tails into the
/// background estimate, which biases every centre whose window is not
/// exactly centred (0.04 px at σ = 4.3 in the IGCF property test).
pub fn window_half_width(run_width_px: f64) -> i64 {
    (2.0 * run_width_px + 3.0).ceil() as i64
}

/// Centres of all sections of `stripe` (the other stripe's coarse line
/// defines the crossing region). Sections whose samples all stay below
/// `threshold_gray` (beyond the stripe's end) are rejected unfitted.
pub fn section_points(
    image: &GrayImage,
    stripe: &CoarseStripe,
    other: &CoarseStripe,
    axis: SectionAxis,
    method: CenterMethod,
    section_step_px: u32,
    threshold_gray: u16,
) -> (Vec<SectionPoint>, SectionStats) {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let hw = window_half_width(stripe.run_width_px);
    let min_side = (0.5 * stripe.run_width_px).ceil() as i64 + 3;
    let hw_other = window_half_width(other.run_width_px);
    let (along_len, across_len) = match axis {
        SectionAxis::Column => (w, h),
        SectionAxis::Row => (h, w),
    };
    // Along/across components: for columns along = x, across = y.
    let split = |s: &CoarseStripe| match axis {
        SectionAxis::Column => (s.point_x_px, s.point_y_px, s.dir_x, s.dir_y),
        SectionAxis::Row => (s.point_y_px, s.point_x_px, s.dir_y, s.dir_x),
    };
    let (pa, pc, da, dc) = split(stripe);
    let (opa, opc, oda, odc) = split(other);
    // Other stripe as along = f(across): it runs mostly across.
    let other_slope = oda / odc;
    let exclusion = hw_other as f64 + hw as f64 * other_slope.abs() + 2.0;
    let slope = dc / da;
    // The stripe may reach up to one scan step beyond its outermost candidate.
    let a0 = (stripe.along_min_px - MAX_SCAN_STEP_PX).floor().max(0.0) as i64;
    let a1 = (stripe.along_max_px + MAX_SCAN_STEP_PX)
        .ceil()
        .min(along_len as f64 - 1.0) as i64;
    let step = section_step_px.max(1) as usize;
    let mut points = Vec::with_capacity(((a1 - a0).max(0) as usize) / step + 1);
    let mut stats = SectionStats::default();
    let mut buf: Vec<u16> = Vec::with_capacity(2 * hw as usize + 1);
    let mut z = vec![0.0f64; 2 * hw as usize + 1];
    // The previous section's IGCF-W fit (along, centre px, width, amplitude):
    // the start of the next one's (see `fused_start`).
    let mut previous: Option<(i64, f64, f64, f64)> = None;
    let kernels = (method == CenterMethod::Steger)
        .then(|| StegerKernels::new(steger_sigma(stripe.run_width_px)));
    for a in (a0..=a1).step_by(step) {
        stats.attempted += 1;
        let c_pred = pc + slope * (a as f64 - pa);
        let other_a = opa + other_slope * (c_pred - opc);
        if (a as f64 - other_a).abs() <= exclusion {
            stats.crossing += 1;
            continue;
        }
        let c_mid = (c_pred + 0.5).floor() as i64;
        // Near the border the window is cut, as long as the stripe's
        // above-threshold core and 3 px stay inside on both sides.
        let (lo, hi) = ((c_mid - hw).max(0), (c_mid + hw).min(across_len - 1));
        if c_mid - lo < min_side || hi - c_mid < min_side {
            stats.outside += 1;
            continue;
        }
        let clip = match (c_mid - hw < 0, c_mid + hw >= across_len) {
            (true, false) => Clip::Start,
            (false, true) => Clip::End,
            _ => Clip::None,
        };
        stats.clipped += (clip != Clip::None) as usize;
        let result = if let Some(k) = &kernels {
            steger_center(image, axis, a as u32, lo, hi, k).map(|(al, s)| (al, s, None, None))
        } else {
            let values: &[u16] = match axis {
                SectionAxis::Row => &image.row(a as u32)[lo as usize..=hi as usize],
                SectionAxis::Column => {
                    buf.clear();
                    let stride = w as usize;
                    let data = image.data();
                    buf.extend((lo..=hi).map(|y| data[y as usize * stride + a as usize]));
                    &buf
                }
            };
            if values.iter().all(|&v| v < threshold_gray) {
                // Beyond the stripe's end: nothing above the threshold.
                stats.rejected += 1;
                continue;
            }
            let profile = Profile {
                values,
                start_px: lo,
                saturation: image.saturation(),
            };
            if method == CenterMethod::IgcfFused {
                // All three estimators on one preparation of the profile;
                // the section counts if IGCF-W succeeds, the other two are
                // optional inputs of the fusion.
                let z = &mut z[..values.len()];
                let fused = prepare_clipped(&profile, z, clip).and_then(|prep| {
                    let lp = speckle_fit(&profile, &prep, z);
                    let shift = slope * step as f64;
                    let start =
                        fused_start(previous, a - step as i64, shift, &profile, &prep, lp.fit);
                    let s = igcf_wide_prepared(&profile, &prep, z, start)?;
                    let lps = lp.speckle.ok();
                    let gg = lp.centroid.and_then(|(region, sums, peak)| {
                        gray_gravity_in(&profile, z, region, sums, peak).ok()
                    });
                    Ok((
                        a as f64,
                        s,
                        gg.map(|g| g.center_px),
                        lps.map(|l| l.center_px),
                    ))
                });
                previous = fused
                    .as_ref()
                    .ok()
                    .map(|r| (a, r.1.center_px, r.1.width_px, r.1.amplitude_gray));
                fused
            } else {
                let z = &mut z[..values.len()];
                prepare_clipped(&profile, z, clip)
                    .and_then(|prep| profile_center(&profile, &prep, z, method))
                    .map(|s| (a as f64, s, None, None))
            }
        };
        match result {
            Ok((along, s, gray_gravity_px, speckle_px))
                if (s.center_px - c_pred).abs() <= hw as f64 * 0.75 =>
            {
                let (x_px, y_px) = match axis {
                    SectionAxis::Column => (along, s.center_px),
                    SectionAxis::Row => (s.center_px, along),
                };
                points.push(SectionPoint {
                    x_px,
                    y_px,
                    width_px: s.width_px,
                    used: s.used,
                    saturated_excluded: s.saturated_excluded,
                    gray_gravity_px,
                    speckle_px,
                });
            }
            _ => stats.rejected += 1,
        }
    }
    (points, stats)
}

/// The start of a section's IGCF-W fit in the fused default: the previous
/// section's fit moved along the coarse line by `shift` px, if that section
/// is the adjacent one (`along == expected`) and agrees with this section's
/// LP-S parabola to half a width; else that parabola. Neighbouring sections
/// differ by their noise only, so the start is as close as a fresh
/// log-parabola would be, for nothing; the fit converges to the same
/// minimum from either.
fn fused_start(
    previous: Option<(i64, f64, f64, f64)>,
    expected: i64,
    shift: f64,
    profile: &Profile,
    prep: &super::profile::Prepared,
    lps: Option<GaussFit>,
) -> Option<GaussFit> {
    let from_previous =
        previous
            .filter(|p| p.0 == expected)
            .map(|(_, center_px, width, amplitude)| GaussFit {
                amplitude,
                center: center_px + shift - profile.start_px as f64 - prep.center,
                sigma: width,
                sigma_center: f64::INFINITY,
                rms: f64::INFINITY,
                converged: false,
            });
    match (from_previous, lps) {
        (Some(p), Some(l)) if (p.center - l.center).abs() <= 0.5 * l.sigma => Some(p),
        (Some(p), None) => Some(p),
        (_, l) => l,
    }
}

/// Steger's smoothing scale for a stripe of the given above-threshold
/// width: σ ≥ w/√3 for a bar of half-width w (Steger 1998, eq. 13), at
/// least 1 px.
pub fn steger_sigma(run_width_px: f64) -> f64 {
    (0.5 * run_width_px / 3f64.sqrt()).max(1.0)
}

/// The centre of a prepared section by a single-estimator method.
fn profile_center(
    profile: &Profile,
    prep: &super::profile::Prepared,
    z: &[f64],
    method: CenterMethod,
) -> Result<super::profile::SectionCenter, SectionReject> {
    match method {
        CenterMethod::Igcf => igcf_center_prepared(profile, prep, z),
        CenterMethod::IgcfFused => igcf_wide_prepared(profile, prep, z, None),
        CenterMethod::GrayGravity => gray_gravity_prepared(profile, prep, z),
        CenterMethod::LogParabola => log_parabola_prepared(profile, prep, z),
        CenterMethod::Gaussian => plain_gaussian_prepared(profile, prep, z),
        CenterMethod::Steger => Err(SectionReject::BadFit),
    }
}
