//! Threshold, morphology and separation of the two stripes of a laser cross.
//!
//! Seed 000: "The raw grayscale image of the laser cross is first
//! thresholded to create a binary image ... Morphological operations are
//! then applied to extract the contours of the horizontal and vertical
//! light stripes." This module does that on *scan lines* instead of the
//! whole binary image, which is what makes a 1280x960 frame cost
//! microseconds instead of milliseconds:
//!
//! 1. **Scan lines**: every `scan_step_px`-th row and column (32 for a
//!    1280x960 image: about 6 % of the pixels).
//! 2. **Threshold**: Otsu's (1979) between-class-variance maximum on the
//!    scan-line histogram (256 bins, 16-bit images binned by 257), raised if
//!    needed to six robust sigmas above the median (MAD/0.6745) so that the
//!    background noise can never form a stripe; or a user value.
//! 3. **Morphology along each scan line** (a 1-D closing with a gap of
//!    `close_gap_px`, then an opening that drops runs shorter than
//!    `open_min_px`): it heals speckle holes and removes hot pixels. This is
//!    binary morphology with line structuring elements, restricted to the
//!    lines we look at.
//! 4. **Directional separation**: a *row* crosses the vertical stripe in a
//!    short run and runs *along* the horizontal stripe (a long run), a
//!    *column* the other way round. Short runs (≤ `max_width_px`) of rows are
//!    the vertical stripe's candidates, of columns the horizontal one's; the
//!    long runs, including the crossing region where both stripes overlap,
//!    are dropped. This is an opening with a line element of length
//!    `max_width_px` used as a classifier, valid for tilts up to
//!    `atan(max_width / stripe width)` (≥ 60° for the defaults).
//! 5. **Coarse centrelines**: a Theil–Sen slope (median of pairwise
//!    slopes, robust to 29 % outliers) through each candidate set, the
//!    intercept of the densest cluster along it, then the bisquare fit of
//!    [`super::bisquare_line`] through the candidates within 3 px of it.
//!    Candidates of one stripe that lie on the other's line (a stripe
//!    tilted by 10° cut along its length by a scan line gives a short run)
//!    are removed first, and what is left off a line is tested for a
//!    second, parallel stripe (see `separate`). A direction with too few
//!    candidates for a line (a short arm near a corner) is rescanned four
//!    times as densely. The run widths give the stripe's above-threshold width, which sizes
//!    the section windows; the candidates' extent bounds the sections.
//!
//! What the caller gets is each stripe's coarse line (±0.5 px), width and
//! extent; the sub-pixel work happens in the sections.

use super::bisquare_line::{fit_line_bisquare, BISQUARE_C};
use super::StripeError;
use crate::pipeline::image::{BitDepth, GrayImage};
use crate::pipeline::robust_stats::median;

/// Parameters of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SegmentParams {
    /// Fixed binary threshold (gray); `None` = Otsu.
    pub threshold_gray: Option<u16>,
    /// Spacing of the scan rows and columns (px); `None` = min(width,
    /// height)/30 clamped to 4..=32 (32 for 1280x960: 30 rows, 40 columns).
    pub scan_step_px: Option<u32>,
    /// Longest run still taken as a crossing of a stripe (px).
    pub max_width_px: u32,
    /// Gaps up to this length inside a run are closed (px).
    pub close_gap_px: u32,
    /// Runs shorter than this are removed (px).
    pub open_min_px: u32,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            threshold_gray: None,
            scan_step_px: None,
            max_width_px: 80,
            close_gap_px: 2,
            open_min_px: 2,
        }
    }
}

/// One stripe as the segmentation sees it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoarseStripe {
    /// A point of the coarse centreline, x (px).
    pub point_x_px: f64,
    /// A point of the coarse centreline, y (px).
    pub point_y_px: f64,
    /// Unit direction, x (horizontal stripe: dir_x > 0).
    pub dir_x: f64,
    /// Unit direction, y (vertical stripe: dir_y > 0).
    pub dir_y: f64,
    /// Median above-threshold run length along the section axis (px).
    pub run_width_px: f64,
    /// Smallest section coordinate with a candidate (x for horizontal, y for vertical).
    pub along_min_px: f64,
    /// Largest section coordinate with a candidate.
    pub along_max_px: f64,
    /// Candidates on the coarse line.
    pub candidates: usize,
}

/// The result of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Segmentation {
    /// The binary threshold used (gray).
    pub threshold_gray: u16,
    /// The horizontal stripe.
    pub h: CoarseStripe,
    /// The vertical stripe.
    pub v: CoarseStripe,
}

/// A run of above-threshold samples `[start, end]` on a scan line.
#[derive(Debug, Clone, Copy)]
struct Run {
    start: u32,
    end: u32,
}

/// Finds both stripes' coarse centrelines.
pub fn segment_cross(
    image: &GrayImage,
    params: &SegmentParams,
) -> Result<Segmentation, StripeError> {
    let (w, h) = (image.width(), image.height());
    let step = params
        .scan_step_px
        .unwrap_or((w.min(h) / 30).clamp(4, 32))
        .max(1);
    let scan_rows: Vec<u32> = (step / 2..h).step_by(step as usize).collect();
    let scan_cols: Vec<u32> = (step / 2..w).step_by(step as usize).collect();
    let columns = gather_columns(image, &scan_cols);
    let threshold = match params.threshold_gray {
        Some(t) => t,
        None => otsu_threshold(image, &scan_rows, &columns)?,
    };
    // Vertical-stripe candidates from rows, horizontal ones from columns:
    // (x, y, run length).
    let mut v_cand = row_candidates(image, &scan_rows, threshold, params);
    let mut h_cand = column_candidates(image, &scan_cols, &columns, threshold, params);
    // A short arm (a cross near a corner) crosses few scan lines: rescan
    // that direction four times as densely before giving up on it.
    let fine = (step / 4).max(2);
    if fine < step && coarse_line(&h_cand, true).is_none() {
        let cols: Vec<u32> = (fine / 2..w).step_by(fine as usize).collect();
        h_cand = column_candidates(
            image,
            &cols,
            &gather_columns(image, &cols),
            threshold,
            params,
        );
    }
    if fine < step && coarse_line(&v_cand, false).is_none() {
        let rows: Vec<u32> = (fine / 2..h).step_by(fine as usize).collect();
        v_cand = row_candidates(image, &rows, threshold, params);
    }
    let (h, v) = separate(&h_cand, &v_cand);
    // Two parallel stripes are refused as such, whether or not a stripe
    // of the other direction was found too.
    for (line, direction) in [(&h, "horizontal"), (&v, "vertical")] {
        if line.as_ref().is_some_and(|l| l.parallel) {
            return Err(StripeError::ParallelStripes { direction });
        }
    }
    let (h, v) = match (h, v) {
        (None, None) => {
            return Err(StripeError::NoStripe {
                threshold_gray: threshold,
            })
        }
        (Some(_), None) => {
            return Err(StripeError::OneStripe {
                found: "horizontal",
            })
        }
        (None, Some(_)) => return Err(StripeError::OneStripe { found: "vertical" }),
        (Some(h), Some(v)) => (h, v),
    };
    let (h, v) = (h.stripe, v.stripe);
    // Two directions within 45° of the same axis are one stripe (or two
    // parallel ones), not a cross.
    let h_angle = h.dir_y.atan2(h.dir_x).to_degrees();
    let v_angle = (-v.dir_x).atan2(v.dir_y).to_degrees();
    if h_angle.abs() > 45.0 || v_angle.abs() > 45.0 {
        return Err(StripeError::NotACross {
            reason: format!(
                "stripe directions {h_angle:.1}° (from +x) and {v_angle:.1}° (from +y) are not one horizontal-ish and one vertical-ish line"
            ),
        });
    }
    Ok(Segmentation {
        threshold_gray: threshold,
        h,
        v,
    })
}

/// The scan columns `xs`, gathered row by row (sequential memory) and
/// stored column-major.
fn gather_columns(image: &GrayImage, xs: &[u32]) -> Vec<u16> {
    let h = image.height() as usize;
    let mut columns = vec![0u16; xs.len() * h];
    for y in 0..h {
        let row = image.row(y as u32);
        for (k, &x) in xs.iter().enumerate() {
            columns[k * h + y] = row[x as usize];
        }
    }
    columns
}

/// Short runs of the rows `ys`: candidates of the vertical stripe.
fn row_candidates(
    image: &GrayImage,
    ys: &[u32],
    threshold: u16,
    params: &SegmentParams,
) -> Vec<(f64, f64, f64)> {
    let mut runs = Vec::new();
    let mut cand = Vec::new();
    for &y in ys {
        scan_line(image.row(y), threshold, params, &mut runs);
        cand.extend(
            runs.iter()
                .map(|r| (0.5 * (r.start + r.end) as f64, y as f64, len(r))),
        );
    }
    cand
}

/// Short runs of the gathered columns `xs`: candidates of the horizontal
/// stripe.
fn column_candidates(
    image: &GrayImage,
    xs: &[u32],
    columns: &[u16],
    threshold: u16,
    params: &SegmentParams,
) -> Vec<(f64, f64, f64)> {
    let h = image.height() as usize;
    let mut runs = Vec::new();
    let mut cand = Vec::new();
    for (k, &x) in xs.iter().enumerate() {
        scan_line(&columns[k * h..(k + 1) * h], threshold, params, &mut runs);
        cand.extend(
            runs.iter()
                .map(|r| (x as f64, 0.5 * (r.start + r.end) as f64, len(r))),
        );
    }
    cand
}

/// A coarse line with the verdict on a second, parallel one.
struct Found {
    stripe: CoarseStripe,
    /// The candidates off this line form another line within 20° of it.
    parallel: bool,
}

/// The two coarse lines from the row and column candidates.
///
/// A stripe cut lengthwise by a scan line gives a long run, which the
/// width test drops; but a stripe tilted by θ crosses a scan line along it
/// over `width / sin θ`, which at 10° is below the width limit for a bright
/// stripe, and near the image border the cut is shortened further. Such
/// pieces of the *other* stripe lie on the other stripe's centreline. So:
/// both lines are fitted, and each candidate set is cleared of the
/// candidates on the other line and fitted again, using only a line whose
/// direction is plausible (within 45° of its axis) as the filter. What is
/// left off a line is tested for a second, parallel stripe: at least four
/// candidates and a quarter of the first line's on one line within 20°
/// of it.
fn separate(
    h_cand: &[(f64, f64, f64)],
    v_cand: &[(f64, f64, f64)],
) -> (Option<Found>, Option<Found>) {
    let h0 = coarse_line(h_cand, true);
    let v0 = coarse_line(v_cand, false);
    let plausible_h = h0.filter(|l| l.dir_x.abs() >= l.dir_y.abs());
    let plausible_v = v0.filter(|l| l.dir_y.abs() >= l.dir_x.abs());
    let off = |cand: &[(f64, f64, f64)], other: Option<CoarseStripe>| -> Vec<(f64, f64, f64)> {
        match other {
            Some(o) => cand
                .iter()
                .filter(|c| distance_to(&o, c.0, c.1) > 0.5 * o.run_width_px + 3.0)
                .copied()
                .collect(),
            None => cand.to_vec(),
        }
    };
    let h_clean = off(h_cand, plausible_v);
    let v_clean = off(v_cand, plausible_h);
    let found = |cand: &[(f64, f64, f64)], horizontal: bool| {
        coarse_line(cand, horizontal).map(|stripe| {
            let rest: Vec<(f64, f64, f64)> = cand
                .iter()
                .filter(|c| distance_to(&stripe, c.0, c.1) > 3.0 + 0.5 * c.2)
                .copied()
                .collect();
            let parallel = coarse_line(&rest, horizontal).is_some_and(|second| {
                let cos = (second.dir_x * stripe.dir_x + second.dir_y * stripe.dir_y).abs();
                second.candidates >= 4
                    && 4 * second.candidates >= stripe.candidates
                    && cos >= 20f64.to_radians().cos()
            });
            Found { stripe, parallel }
        })
    };
    (found(&h_clean, true), found(&v_clean, false))
}

/// Perpendicular distance of (x, y) from a coarse line.
fn distance_to(l: &CoarseStripe, x: f64, y: f64) -> f64 {
    ((x - l.point_x_px) * -l.dir_y + (y - l.point_y_px) * l.dir_x).abs()
}

fn len(r: &Run) -> f64 {
    (r.end - r.start + 1) as f64
}

/// Above-threshold runs of one scan line after closing and opening, kept
/// only if short enough to be a stripe crossing.
fn scan_line(line: &[u16], threshold: u16, params: &SegmentParams, out: &mut Vec<Run>) {
    out.clear();
    let mut current: Option<Run> = None;
    let mut i = 0u32;
    let n = line.len() as u32;
    while i < n {
        if line[i as usize] >= threshold {
            let start = i;
            while i < n && line[i as usize] >= threshold {
                i += 1;
            }
            let run = Run { start, end: i - 1 };
            current = match current {
                // Closing: merge across a short gap.
                Some(prev) if start - prev.end - 1 <= params.close_gap_px => Some(Run {
                    start: prev.start,
                    end: run.end,
                }),
                Some(prev) => {
                    push_if_stripe(prev, params, out);
                    Some(run)
                }
                None => Some(run),
            };
        } else {
            i += 1;
        }
    }
    if let Some(prev) = current {
        push_if_stripe(prev, params, out);
    }
}

fn push_if_stripe(run: Run, params: &SegmentParams, out: &mut Vec<Run>) {
    let l = run.end - run.start + 1;
    // Opening drops short runs; runs touching... longer than a crossing are
    // the other stripe seen lengthwise.
    if l >= params.open_min_px && l <= params.max_width_px {
        out.push(run);
    }
}

/// Otsu's threshold on the scan-line samples, raised to 6 robust sigmas
/// above the median; errors for an image without contrast.
fn otsu_threshold(image: &GrayImage, rows: &[u32], columns: &[u16]) -> Result<u16, StripeError> {
    let shift = match image.depth() {
        BitDepth::Eight => 0,
        BitDepth::Sixteen => 8,
    };
    let mut hist = [0u64; 256];
    let mut add = |v: u16| hist[(v >> shift) as usize] += 1;
    // Every second scan-line sample: ~38k samples for 1280x960, plenty
    // for a 256-bin histogram.
    for &y in rows {
        image.row(y).iter().step_by(2).for_each(|&v| add(v));
    }
    columns.iter().step_by(2).for_each(|&v| add(v));
    let total: u64 = hist.iter().sum();
    let lo = hist.iter().position(|&c| c > 0).unwrap_or(0);
    let hi = hist.iter().rposition(|&c| c > 0).unwrap_or(0);
    // Less than 10 levels (8-bit scale) between darkest and brightest: no stripe can be told apart.
    if total == 0 || hi - lo < 10 {
        return Err(StripeError::NoContrast {
            min_gray: (lo as u32) << shift,
            max_gray: (hi as u32) << shift,
        });
    }
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0, 0.0, -1.0, lo);
    for (t, &c) in hist.iter().enumerate().take(hi) {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total as f64 - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    // Median and MAD from the histogram (bin resolution is enough here).
    let quantile = |q: f64| {
        let target = (q * total as f64).ceil() as u64;
        let mut acc = 0;
        for (i, &c) in hist.iter().enumerate() {
            acc += c;
            if acc >= target.max(1) {
                return i;
            }
        }
        255
    };
    let median = quantile(0.5);
    let mut dev = [0u64; 256];
    for (i, &c) in hist.iter().enumerate() {
        dev[i.abs_diff(median)] += c;
    }
    let mut acc = 0;
    let mut mad = 0;
    for (i, &c) in dev.iter().enumerate() {
        acc += c;
        if 2 * acc >= total {
            mad = i;
            break;
        }
    }
    let floor = median as f64 + 6.0 * (mad as f64 / 0.6745).max(0.5) + 1.0;
    let t_bin = ((best_t + 1) as f64).max(floor).min(hi as f64);
    if t_bin >= hi as f64 && hist[hi] * 2 > total {
        return Err(StripeError::NoContrast {
            min_gray: (lo as u32) << shift,
            max_gray: (hi as u32) << shift,
        });
    }
    Ok(((t_bin as u32) << shift).min(image.saturation() as u32) as u16)
}

/// Robust coarse line through candidates (x, y, run length); `horizontal`
/// says which coordinate is the section axis. `None` if fewer than 4
/// candidates lie on a common line.
fn coarse_line(cand: &[(f64, f64, f64)], horizontal: bool) -> Option<CoarseStripe> {
    if cand.len() < 4 {
        return None;
    }
    // (along, across): along = x for the horizontal stripe, y for the vertical.
    let ac: Vec<(f64, f64)> = cand
        .iter()
        .map(|&(x, y, _)| if horizontal { (x, y) } else { (y, x) })
        .collect();
    // Theil–Sen over (a subsample of) the pairs with distinct along values.
    let stride = (ac.len() / 120).max(1);
    let sub: Vec<(f64, f64)> = ac.iter().step_by(stride).copied().collect();
    let mut slopes = Vec::with_capacity(sub.len() * sub.len() / 2);
    for i in 0..sub.len() {
        for j in i + 1..sub.len() {
            let da = sub[j].0 - sub[i].0;
            if da.abs() >= 1.0 {
                slopes.push((sub[j].1 - sub[i].1) / da);
            }
        }
    }
    if slopes.is_empty() {
        return None;
    }
    let slope = median(&mut slopes).ok()?;
    // The intercept of the densest cluster (not the median: with two
    // parallel stripes of equal support the median falls between them):
    // the most intercepts within one stripe width, then their median.
    let mut icpt: Vec<f64> = ac.iter().map(|p| p.1 - slope * p.0).collect();
    icpt.sort_by(f64::total_cmp);
    let mut widths: Vec<f64> = cand.iter().map(|c| c.2).collect();
    let band = 6.0 + median(&mut widths).ok()?;
    let (mut best, mut j) = ((0usize, 0usize), 0usize);
    for i in 0..icpt.len() {
        while icpt[i] - icpt[j] > band {
            j += 1;
        }
        if i + 1 - j > best.1 - best.0 {
            best = (j, i + 1);
        }
    }
    let intercept = median(&mut icpt[best.0..best.1]).ok()?;
    let near: Vec<usize> = (0..ac.len())
        .filter(|&i| (ac[i].1 - (intercept + slope * ac[i].0)).abs() <= 3.0 + 0.5 * cand[i].2)
        .collect();
    if near.len() < 4 {
        return None;
    }
    let pts: Vec<(f64, f64)> = near.iter().map(|&i| (cand[i].0, cand[i].1)).collect();
    let fit = fit_line_bisquare(&pts, BISQUARE_C).ok()?;
    let fit = if horizontal {
        fit.oriented(1.0, 0.0)
    } else {
        fit.oriented(0.0, 1.0)
    };
    let mut widths: Vec<f64> = near.iter().map(|&i| cand[i].2).collect();
    let run_width_px = median(&mut widths).ok()?;
    let along = near.iter().map(|&i| ac[i].0);
    let along_min_px = along.clone().fold(f64::INFINITY, f64::min);
    let along_max_px = along.fold(f64::NEG_INFINITY, f64::max);
    Some(CoarseStripe {
        point_x_px: fit.point_x_px,
        point_y_px: fit.point_y_px,
        dir_x: fit.dir_x,
        dir_y: fit.dir_y,
        run_width_px,
        along_min_px,
        along_max_px,
        candidates: near.len(),
    })
}
