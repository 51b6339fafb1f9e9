//! Detection of bright circular targets: threshold, a strided scan for blob
//! seeds, a full-resolution fill of each blob, filters, and a region of
//! interest (ROI) with a margin for the sub-pixel methods.
//!
//! # Why strided
//!
//! Retro-reflective targets cover well under 1 % of a 2048x1536 frame, so the
//! cost of detection is the cost of *looking* at the background. Only every
//! `scan_stride`-th row is scanned (in 32-sample chunks whose maximum is
//! checked first, which the compiler vectorises); above-threshold runs of
//! consecutive scanned rows that overlap are joined (union-find over runs).
//! Each group is then filled at full resolution (8-connected) inside a local
//! window, so the fill touches the blob and nothing else. A blob lower than
//! the stride can be missed; with the default stride 4 that is a blob of
//! at most 3 rows (a semi-minor axis under 2 px), below the methods' range.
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
//! # Filters and partial targets
//!
//! Blobs outside [`DetectionParams::min_area_px`]..=`max_area_px` or with a
//! peak less than `min_contrast` gray levels or `min_contrast_sigmas` (5)
//! local noise sigmas above the local background are dropped: where a
//! background ramp rises above a global threshold, its noise breaks up
//! into blobs that peak 3–4 sigmas above their surroundings (on a numpy
//! image with a 90-gray ramp at noise 8: 123 such blobs reported as
//! merged targets before, none after).
//! The local background and noise are the median and the MAD·1.4826 of the
//! ROI's one-pixel border ring. Blobs touching the image border, or whose
//! ROI would leave the image, are kept with [`PartialReason::Border`].
//!
//! A blob whose threshold contour is not the ellipse of its own second
//! moments within a noise-derived tolerance (`boundary.rs`) is kept with
//! [`PartialReason::Merged`]: two merged targets, a target touching a bar
//! or any other bright structure. The tests (`merged_tests.rs`) flag none
//! of 500 whole ellipses (semi-axes 3–25 px, eccentricity ≤ 0.9, blur
//! 0.5–1.5, noise 0–8), 343 of 345 merged pairs and all 200 targets
//! touching a bar or a clump of small blobs. Holes that noise punches into
//! a dim target (background pixels within both their row's and their
//! column's span of the blob) give no boundary points and count as the
//! blob's area. A fill ratio below
//! `min_fill_ratio` (pixel area over the moment ellipse's π·a·b) also marks
//! a blob merged. Only a blob that *is* one ellipse is dropped for too
//! small a minor/major axis ratio (`min_axis_ratio`): a target merged with
//! a long bar is elongated, and it is reported, not lost.
//!
//! # Touching groups of runs
//!
//! Runs of two scanned rows are joined when they overlap, so two blobs
//! separated by fewer rows than the stride can form one group; every run
//! that the group's first fill did not reach seeds a fill of its own.
//! Partial targets are reported, never fitted as if they were whole.

use super::boundary::{check_boundary, BoundaryPoint};
use super::threshold::{automatic_threshold, AutomaticThreshold};
use super::TargetError;
use crate::pipeline::image::GrayImage;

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

/// Why a blob is reported but not fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PartialReason {
    /// The blob or its ROI touches the image border.
    Border,
    /// The blob is not elliptic enough: probably two merged targets.
    Merged,
}

impl PartialReason {
    /// The reason as the CLI prints it: `border` or `merged`.
    pub fn name(self) -> &'static str {
        match self {
            PartialReason::Border => "border",
            PartialReason::Merged => "merged",
        }
    }
}

/// A rectangle of pixels in image coordinates: columns x0..x0+width,
/// rows y0..y0+height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Roi {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

/// A detected blob: its pixel statistics and the ROI the methods work in.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Blob {
    /// Index in detection order (row-major by first scanned pixel).
    pub id: usize,
    /// Pixels above the threshold.
    pub area_px: u32,
    /// Bounding box of the blob's pixels.
    pub bbox: Roi,
    /// The bounding box plus the margin, clipped to the image.
    pub roi: Roi,
    /// Binary centroid x of the thresholded pixels (px).
    pub x: f64,
    /// Binary centroid y (px).
    pub y: f64,
    /// Semi-major axis of the pixel set from its second moments (px).
    pub semi_major: f64,
    /// Semi-minor axis from the second moments (px).
    pub semi_minor: f64,
    /// Major axis direction in (−90, 90] degrees.
    pub angle_deg: f64,
    /// Brightest sample of the blob.
    pub peak: u16,
    /// Local background: median of the ROI's border ring.
    pub background: f64,
    /// Local noise: MAD·1.4826 of the border ring (gray levels).
    pub noise_sigma: f64,
    /// Largest distance of the blob's threshold contour from its moment
    /// ellipse relative to the point's tolerance (`boundary.rs`); above 1
    /// at two or more points the blob is not one ellipse.
    pub boundary_misfit: f64,
    /// Set if the blob is reported but must not be fitted.
    pub partial: Option<PartialReason>,
}

/// Scratch buffers reused across blobs and calls (no allocation per target).
#[derive(Debug, Default, Clone)]
pub struct DetectionScratch {
    runs: Vec<Run>,
    parent: Vec<u32>,
    visited: Vec<u8>,
    stack: Vec<(u32, u32)>,
    ring: Vec<u16>,
    boundary: Vec<BoundaryPoint>,
    /// The background pixel beyond each boundary point.
    beyond: Vec<(u32, u32)>,
    /// Per window row and column, the first and last filled pixel.
    row_spans: Vec<(u32, u32)>,
    column_spans: Vec<(u32, u32)>,
    /// Group index of each run, and the run indices ordered by group.
    group_of: Vec<u32>,
    members: Vec<u32>,
    /// The window [x0, y0, x1, y1] of the last flood.
    window: [i64; 4],
    /// The threshold of the last detection (`None` for a flat image).
    threshold: Option<ThresholdUsed>,
}

impl DetectionScratch {
    /// The threshold the last detection with this scratch used; `None`
    /// before any or after a flat image (no threshold, no targets).
    pub fn last_threshold(&self) -> Option<ThresholdUsed> {
        self.threshold
    }
}

#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
}

/// Finds every bright blob of the image (see the module essay).
pub fn detect_targets(
    image: &GrayImage,
    params: &DetectionParams,
) -> Result<Vec<Blob>, TargetError> {
    let mut scratch = DetectionScratch::default();
    detect_targets_with(image, params, &mut scratch)
}

/// [`detect_targets`] with caller-owned scratch buffers (for repeated calls).
pub fn detect_targets_with(
    image: &GrayImage,
    params: &DetectionParams,
    scratch: &mut DetectionScratch,
) -> Result<Vec<Blob>, TargetError> {
    params.validate()?;
    scratch.threshold = None;
    let used = match params.threshold {
        Threshold::Fixed(t) => ThresholdUsed::Fixed(t),
        Threshold::Otsu => match automatic_threshold(image, params.otsu_floor_sigmas) {
            Some(t) => ThresholdUsed::Automatic(t),
            None => return Ok(Vec::new()),
        },
    };
    scratch.threshold = Some(used);
    let threshold = used.value();
    if threshold >= image.saturation() {
        return Ok(Vec::new());
    }
    scan_runs(image, threshold, params.scan_stride, scratch);
    let groups = group_runs(params.scan_stride, scratch);
    let mut members = std::mem::take(&mut scratch.members);
    members.clear();
    members.extend(0..scratch.runs.len() as u32);
    members.sort_by_key(|&i| scratch.group_of[i as usize]);
    let mut blobs: Vec<Blob> = Vec::new();
    let mut start = 0;
    for (g, (_, bbox)) in groups.iter().enumerate() {
        let end = start
            + members[start..]
                .iter()
                .take_while(|&&i| scratch.group_of[i as usize] == g as u32)
                .count();
        // Runs of consecutive scanned rows overlap although the blobs are
        // apart when the gap between them is shorter than the stride: fill
        // from every run that no earlier fill of the group reached.
        // A run that a fill reached is marked by x1 = u32::MAX (runs are
        // not used after grouping otherwise).
        for k in start..end {
            let run = scratch.runs[members[k] as usize];
            if run.x1 == u32::MAX {
                continue;
            }
            let seed = (run.x0, run.y);
            let blob = fill_blob(image, threshold, seed, *bbox, params, scratch);
            for &j in &members[k..end] {
                let r = scratch.runs[j as usize];
                if r.x1 != u32::MAX && visited_in_last_flood(scratch, r.x0, r.y) {
                    scratch.runs[j as usize].x1 = u32::MAX;
                }
            }
            if let Some(mut blob) = blob {
                let duplicate = blobs
                    .iter()
                    .any(|b| b.bbox == blob.bbox && b.area_px == blob.area_px);
                if !duplicate {
                    blob.id = blobs.len();
                    blobs.push(blob);
                }
            }
        }
        start = end;
    }
    scratch.members = members;
    Ok(blobs)
}

/// Was image pixel (x, y) filled by the last flood?
fn visited_in_last_flood(scratch: &DetectionScratch, x: u32, y: u32) -> bool {
    let [wx0, wy0, wx1, wy1] = scratch.window;
    let (x, y) = (x as i64, y as i64);
    if x < wx0 || x > wx1 || y < wy0 || y > wy1 {
        return false;
    }
    let ww = (wx1 - wx0 + 1) as usize;
    scratch.visited[(y - wy0) as usize * ww + (x - wx0) as usize] != 0
}

fn scan_runs(image: &GrayImage, threshold: u16, stride: u32, scratch: &mut DetectionScratch) {
    scratch.runs.clear();
    const CHUNK: usize = 32;
    for y in (0..image.height()).step_by(stride as usize) {
        let row = image.row(y);
        let mut open: Option<u32> = None;
        for (c, chunk) in row.chunks(CHUNK).enumerate() {
            let max = chunk.iter().copied().fold(0u16, u16::max);
            if max <= threshold && open.is_none() {
                continue;
            }
            for (i, &v) in chunk.iter().enumerate() {
                let x = (c * CHUNK + i) as u32;
                match (v > threshold, open) {
                    (true, None) => open = Some(x),
                    (false, Some(x0)) => {
                        scratch.runs.push(Run { y, x0, x1: x - 1 });
                        open = None;
                    }
                    _ => {}
                }
            }
        }
        if let Some(x0) = open {
            scratch.runs.push(Run {
                y,
                x0,
                x1: image.width() - 1,
            });
        }
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Joins overlapping runs of consecutive scanned rows; returns a seed pixel
/// and the run bounding box (x0, y0, x1, y1) of each group.
fn group_runs(stride: u32, scratch: &mut DetectionScratch) -> Vec<((u32, u32), [u32; 4])> {
    let runs = &scratch.runs;
    let parent = &mut scratch.parent;
    parent.clear();
    parent.extend(0..runs.len() as u32);
    let mut prev_start = 0usize;
    let mut cur_start = 0usize;
    for i in 0..runs.len() {
        if i > 0 && runs[i].y != runs[i - 1].y {
            prev_start = cur_start;
            cur_start = i;
        }
        let r = runs[i];
        // Runs of the previous scanned row (8-connected through the gap).
        for (j, &p) in runs.iter().enumerate().take(cur_start).skip(prev_start) {
            if p.y + stride != r.y {
                continue;
            }
            if p.x0 <= r.x1 + 1 && r.x0 <= p.x1 + 1 {
                let (a, b) = (find(parent, i as u32), find(parent, j as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
    }
    let mut groups: Vec<((u32, u32), [u32; 4])> = Vec::new();
    let mut index_of_root: Vec<u32> = vec![u32::MAX; runs.len()];
    let group_of = &mut scratch.group_of;
    group_of.clear();
    for (i, &r) in runs.iter().enumerate() {
        let root = find(parent, i as u32) as usize;
        if index_of_root[root] == u32::MAX {
            index_of_root[root] = groups.len() as u32;
            group_of.push(groups.len() as u32);
            groups.push(((r.x0, r.y), [r.x0, r.y, r.x1, r.y]));
        } else {
            group_of.push(index_of_root[root]);
            let g = &mut groups[index_of_root[root] as usize].1;
            g[0] = g[0].min(r.x0);
            g[2] = g[2].max(r.x1);
            g[3] = g[3].max(r.y);
        }
    }
    groups
}

/// Pixel statistics of a filled blob.
#[derive(Default)]
struct Fill {
    area: u64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    bbox: [u32; 4],
    peak: u16,
    hit_window: bool,
    /// Background pixels enclosed by the blob (`drop_hole_boundaries`).
    holes: u64,
}

fn fill_blob(
    image: &GrayImage,
    threshold: u16,
    seed: (u32, u32),
    run_bbox: [u32; 4],
    params: &DetectionParams,
    scratch: &mut DetectionScratch,
) -> Option<Blob> {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let s = params.scan_stride as i64;
    let mut pad_x = s + (run_bbox[3] - run_bbox[1]) as i64 / 2 + 2;
    let mut pad_y = s + 1;
    let mut fill = Fill::default();
    for _attempt in 0..4 {
        let wx0 = (run_bbox[0] as i64 - pad_x).max(0);
        let wy0 = (run_bbox[1] as i64 - pad_y).max(0);
        let wx1 = (run_bbox[2] as i64 + pad_x).min(w - 1);
        let wy1 = (run_bbox[3] as i64 + pad_y).min(h - 1);
        fill = flood(image, threshold, seed, [wx0, wy0, wx1, wy1], scratch);
        if !fill.hit_window || fill.area > params.max_area_px as u64 {
            break;
        }
        pad_x *= 3;
        pad_y = pad_y * 3 + (run_bbox[3] - run_bbox[1]) as i64;
    }
    if fill.area < params.min_area_px as u64 || fill.area > params.max_area_px as u64 {
        return None;
    }
    let n = fill.area as f64;
    let (mx, my) = (fill.sx / n, fill.sy / n);
    // Central second moments of the pixel set; each pixel is a unit square,
    // which adds 1/12 to the variance along x and y.
    let cxx = fill.sxx / n - mx * mx + 1.0 / 12.0;
    let cyy = fill.syy / n - my * my + 1.0 / 12.0;
    let cxy = fill.sxy / n - mx * my;
    let (semi_major, semi_minor, angle_deg) = moment_axes(cxx, cxy, cyy);
    if semi_major <= 0.0 {
        return None;
    }
    let m = params.margin_px as i64;
    let [bx0, by0, bx1, by1] = fill.bbox;
    let rx0 = bx0 as i64 - m;
    let ry0 = by0 as i64 - m;
    let rx1 = bx1 as i64 + m;
    let ry1 = by1 as i64 + m;
    let clipped = rx0 < 0 || ry0 < 0 || rx1 >= w || ry1 >= h;
    let roi = Roi {
        x0: rx0.max(0) as u32,
        y0: ry0.max(0) as u32,
        width: (rx1.min(w - 1) - rx0.max(0) + 1) as u32,
        height: (ry1.min(h - 1) - ry0.max(0) + 1) as u32,
    };
    let (background, noise_sigma) = ring_statistics(image, roi, &mut scratch.ring);
    // A blob of background noise (where a background ramp crosses the
    // threshold) peaks a few local noise sigmas above its surroundings.
    let min_contrast = params
        .min_contrast
        .max(params.min_contrast_sigmas * noise_sigma);
    if (fill.peak as f64) - background < min_contrast {
        return None;
    }
    let boundary = check_boundary(&scratch.boundary, (mx, my), [cxx, cxy, cyy], noise_sigma);
    let elliptic = boundary.is_some_and(|c| c.is_elliptic());
    // A whole ellipse too elongated for a target is dropped; a blob that is
    // not one ellipse is reported (it may hide a target) whatever its shape.
    if elliptic && semi_minor / semi_major < params.min_axis_ratio {
        return None;
    }
    // Noise holes inside a dim target are part of it (`drop_hole_boundaries`).
    let fill_ratio = (n + fill.holes as f64) / (std::f64::consts::PI * semi_major * semi_minor);
    let partial = if clipped || fill.hit_window {
        Some(PartialReason::Border)
    } else if !elliptic || fill_ratio < params.min_fill_ratio {
        Some(PartialReason::Merged)
    } else {
        None
    };
    Some(Blob {
        id: 0,
        area_px: fill.area as u32,
        bbox: Roi {
            x0: bx0,
            y0: by0,
            width: bx1 - bx0 + 1,
            height: by1 - by0 + 1,
        },
        roi,
        x: mx,
        y: my,
        semi_major,
        semi_minor,
        angle_deg,
        peak: fill.peak,
        background,
        noise_sigma,
        boundary_misfit: boundary.map_or(f64::MAX, |c| c.worst_ratio),
        partial,
    })
}

/// Semi-axes (2√λ, exact for a uniform ellipse) and the major-axis angle of
/// a second-moment matrix [cxx cxy; cxy cyy].
pub fn moment_axes(cxx: f64, cxy: f64, cyy: f64) -> (f64, f64, f64) {
    let half_tr = 0.5 * (cxx + cyy);
    let d = (0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy).sqrt();
    let l1 = (half_tr + d).max(0.0);
    let l2 = (half_tr - d).max(0.0);
    let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    (
        2.0 * l1.sqrt(),
        2.0 * l2.sqrt(),
        super::conic::normalise_angle_deg(angle.to_degrees()),
    )
}

/// 8-connected fill from `seed` inside the window [x0, y0, x1, y1]
/// (inclusive).
fn flood(
    image: &GrayImage,
    threshold: u16,
    seed: (u32, u32),
    win: [i64; 4],
    scratch: &mut DetectionScratch,
) -> Fill {
    let [wx0, wy0, wx1, wy1] = win;
    let ww = (wx1 - wx0 + 1) as usize;
    let wh = (wy1 - wy0 + 1) as usize;
    scratch.visited.clear();
    scratch.visited.resize(ww * wh, 0);
    scratch.stack.clear();
    scratch.boundary.clear();
    scratch.beyond.clear();
    scratch.row_spans.clear();
    scratch.row_spans.resize(wh, (u32::MAX, 0));
    scratch.column_spans.clear();
    scratch.column_spans.resize(ww, (u32::MAX, 0));
    scratch.window = win;
    let mut fill = Fill {
        bbox: [u32::MAX, u32::MAX, 0, 0],
        ..Fill::default()
    };
    let (iw, ih) = (image.width() as i64, image.height() as i64);
    let data = image.data();
    let stride = image.width() as usize;
    let local = |x: u32, y: u32| (y as i64 - wy0) as usize * ww + (x as i64 - wx0) as usize;
    scratch.visited[local(seed.0, seed.1)] = 1;
    scratch.stack.push(seed);
    while let Some((x, y)) = scratch.stack.pop() {
        let v = data[y as usize * stride + x as usize];
        let (fx, fy) = (x as f64, y as f64);
        fill.area += 1;
        fill.sx += fx;
        fill.sy += fy;
        fill.sxx += fx * fx;
        fill.sxy += fx * fy;
        fill.syy += fy * fy;
        fill.peak = fill.peak.max(v);
        fill.bbox = [
            fill.bbox[0].min(x),
            fill.bbox[1].min(y),
            fill.bbox[2].max(x),
            fill.bbox[3].max(y),
        ];
        let row = &mut scratch.row_spans[(y as i64 - wy0) as usize];
        *row = (row.0.min(x), row.1.max(x));
        let column = &mut scratch.column_spans[(x as i64 - wx0) as usize];
        *column = (column.0.min(y), column.1.max(y));
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if (dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= iw || ny >= ih {
                    continue;
                }
                let nv = data[ny as usize * stride + nx as usize];
                if (dx == 0 || dy == 0) && nv <= threshold {
                    // A crack of the 4-connected boundary: the threshold
                    // crossing interpolated between the two samples
                    // (`boundary.rs`).
                    let step = (v - nv) as f64;
                    let t = (v - threshold) as f64 / step;
                    scratch.boundary.push(BoundaryPoint {
                        x: fx + dx as f64 * t,
                        y: fy + dy as f64 * t,
                        step,
                    });
                    scratch.beyond.push((nx as u32, ny as u32));
                }
                if nx < wx0 || nx > wx1 || ny < wy0 || ny > wy1 {
                    if nv > threshold {
                        fill.hit_window = true;
                    }
                    continue;
                }
                let li = local(nx as u32, ny as u32);
                if scratch.visited[li] == 0 && nv > threshold {
                    scratch.visited[li] = 1;
                    scratch.stack.push((nx as u32, ny as u32));
                }
            }
        }
    }
    drop_hole_boundaries(scratch);
    fill.holes = count_holes(scratch, fill.bbox);
    fill
}

/// The unfilled pixels of the bounding box that lie within both their
/// row's and their column's span of filled pixels.
fn count_holes(scratch: &DetectionScratch, bbox: [u32; 4]) -> u64 {
    let [wx0, wy0, _, _] = scratch.window;
    let ww = scratch.column_spans.len();
    let mut holes = 0;
    for y in bbox[1]..=bbox[3] {
        let ly = (y as i64 - wy0) as usize;
        let (r0, r1) = scratch.row_spans[ly];
        if r1 <= r0 {
            continue;
        }
        for x in r0 + 1..r1 {
            let lx = (x as i64 - wx0) as usize;
            let (c0, c1) = scratch.column_spans[lx];
            if scratch.visited[ly * ww + lx] == 0 && c0 < y && y < c1 {
                holes += 1;
            }
        }
    }
    holes
}

/// Drops the boundary points of holes: background pixels enclosed by the
/// blob, which noise punches into a dim target when the threshold is near
/// its level (`threshold.rs` raises it there). Their crossings are far
/// from the outer contour and would make a whole target look merged
/// (`boundary.rs`). A background pixel counts as enclosed when it lies
/// within both its row's and its column's span of filled pixels; a convex
/// blob has no other such pixels, while the notch between two merged discs
/// opens to the outside along at least one of the two directions, so its
/// crossings stay.
fn drop_hole_boundaries(scratch: &mut DetectionScratch) {
    let [wx0, wy0, wx1, wy1] = scratch.window;
    let (rows, columns) = (&scratch.row_spans, &scratch.column_spans);
    let enclosed = |(x, y): (u32, u32)| {
        let (xi, yi) = (x as i64, y as i64);
        if xi < wx0 || xi > wx1 || yi < wy0 || yi > wy1 {
            return false;
        }
        let row = rows[(yi - wy0) as usize];
        let column = columns[(xi - wx0) as usize];
        row.0 < x && x < row.1 && column.0 < y && y < column.1
    };
    let mut kept = 0;
    for k in 0..scratch.boundary.len() {
        if !enclosed(scratch.beyond[k]) {
            scratch.boundary[kept] = scratch.boundary[k];
            scratch.beyond[kept] = scratch.beyond[k];
            kept += 1;
        }
    }
    scratch.boundary.truncate(kept);
    scratch.beyond.truncate(kept);
}

/// Median and MAD·1.4826 of the one-pixel border ring of `roi`.
fn ring_statistics(image: &GrayImage, roi: Roi, ring: &mut Vec<u16>) -> (f64, f64) {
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
    (median, 1.4826 * mad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    fn spec(x: f64, y: f64, a: f64, b: f64) -> EllipseSpec {
        EllipseSpec {
            x,
            y,
            semi_major: a,
            semi_minor: b,
            angle_deg: 20.0,
        }
    }

    #[test]
    fn finds_every_target_and_flags_border_and_merged_ones() {
        let targets = vec![
            spec(40.3, 30.7, 8.0, 6.0),
            spec(120.5, 80.2, 12.0, 11.0),
            spec(60.0, 110.0, 4.0, 3.5),
            // Touching the left border.
            spec(2.0, 70.0, 6.0, 6.0),
            // Two merged discs.
            spec(160.0, 30.0, 6.0, 6.0),
            spec(171.0, 30.0, 6.0, 6.0),
        ];
        let params = RenderParams {
            noise_sigma: 2.0,
            ..RenderParams::default()
        };
        let img = render_targets(200, 140, &targets, &params, 3).unwrap();
        let blobs = detect_targets(&img, &DetectionParams::default()).unwrap();
        assert_eq!(blobs.len(), 5, "{blobs:#?}");
        let near = |x: f64, y: f64| {
            blobs
                .iter()
                .find(|b| (b.x - x).abs() < 1.0 && (b.y - y).abs() < 1.0)
        };
        for t in &targets[..3] {
            let b = near(t.x, t.y).unwrap_or_else(|| panic!("no blob at {t:?}"));
            assert_eq!(b.partial, None);
            // Thresholded at about half the contrast, the blob's moment axes
            // are the ellipse's within a pixel.
            assert!((b.semi_major - t.semi_major).abs() < 1.0, "{b:?}");
            assert!((b.background - params.background).abs() < 2.0);
            assert!(
                b.noise_sigma > 1.0 && b.noise_sigma < 3.5,
                "{}",
                b.noise_sigma
            );
        }
        assert!(blobs
            .iter()
            .any(|b| b.partial == Some(PartialReason::Border)));
        assert!(blobs
            .iter()
            .any(|b| b.partial == Some(PartialReason::Merged) && (b.x - 165.5).abs() < 1.0));
    }

    #[test]
    fn flat_saturated_and_empty_images_have_no_targets() {
        for (depth, v) in [
            (BitDepth::Eight, 255),
            (BitDepth::Sixteen, 65535),
            (BitDepth::Eight, 0),
        ] {
            let img = GrayImage::filled(64, 48, depth, v).unwrap();
            assert!(detect_targets(&img, &DetectionParams::default())
                .unwrap()
                .is_empty());
        }
        let img = GrayImage::filled(1, 1, BitDepth::Eight, 9).unwrap();
        assert!(detect_targets(&img, &DetectionParams::default())
            .unwrap()
            .is_empty());
    }

    #[test]
    fn one_pixel_blob_is_dropped_by_the_area_filter() {
        let mut img = GrayImage::filled(32, 32, BitDepth::Eight, 10).unwrap();
        img.data_mut()[16 * 32 + 16] = 250;
        let blobs = detect_targets(&img, &DetectionParams::default()).unwrap();
        assert!(blobs.is_empty());
        let params = DetectionParams {
            min_area_px: 1,
            scan_stride: 1,
            ..DetectionParams::default()
        };
        let blobs = detect_targets(&img, &params).unwrap();
        assert_eq!(blobs.len(), 1);
        assert_eq!(blobs[0].area_px, 1);
    }

    #[test]
    fn sixteen_bit_images_work() {
        let params = RenderParams {
            depth: BitDepth::Sixteen,
            background: 5000.0,
            amplitude: 50000.0,
            noise_sigma: 300.0,
            ..RenderParams::default()
        };
        let img = render_targets(80, 80, &[spec(40.2, 39.6, 9.0, 7.0)], &params, 1).unwrap();
        let blobs = detect_targets(&img, &DetectionParams::default()).unwrap();
        assert_eq!(blobs.len(), 1);
        assert!((blobs[0].x - 40.2).abs() < 0.3 && (blobs[0].y - 39.6).abs() < 0.3);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let img = GrayImage::filled(8, 8, BitDepth::Eight, 0).unwrap();
        for p in [
            DetectionParams {
                scan_stride: 0,
                ..DetectionParams::default()
            },
            DetectionParams {
                min_area_px: 10,
                max_area_px: 5,
                ..DetectionParams::default()
            },
            DetectionParams {
                min_contrast: f64::NAN,
                ..DetectionParams::default()
            },
            DetectionParams {
                min_contrast_sigmas: f64::NAN,
                ..DetectionParams::default()
            },
            DetectionParams {
                otsu_floor_sigmas: -1.0,
                ..DetectionParams::default()
            },
            DetectionParams {
                margin_px: 1,
                ..DetectionParams::default()
            },
        ] {
            assert!(matches!(
                detect_targets(&img, &p),
                Err(TargetError::InvalidParameter { .. })
            ));
        }
    }

    #[test]
    fn background_noise_above_the_threshold_is_not_a_target() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // A quiet background of 40 with one target (contrast 60), and a
        // band of background at 88 — half a sigma under the fixed
        // threshold 92, where an illumination ramp crosses it — both with
        // noise 8.
        let (w, h) = (240usize, 160usize);
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let noise = Normal::new(0.0, 8.0).unwrap();
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (x as f64 - 60.3, y as f64 - 80.6);
                let level: f64 = if x >= 150 {
                    88.0
                } else if dx * dx + dy * dy <= 100.0 {
                    100.0
                } else {
                    40.0
                };
                let v: f64 = noise.sample(&mut rng);
                data.push((level + v).round().clamp(0.0, 255.0) as u16);
            }
        }
        let img = GrayImage::from_vec(w as u32, h as u32, BitDepth::Eight, data).unwrap();
        let fixed = DetectionParams {
            threshold: Threshold::Fixed(92),
            ..DetectionParams::default()
        };
        let blobs = detect_targets(&img, &fixed).unwrap();
        let noise_blobs = |blobs: &[Blob]| blobs.iter().filter(|b| b.x > 140.0).count();
        assert_eq!(noise_blobs(&blobs), 0, "{blobs:?}");
        let target: Vec<&Blob> = blobs.iter().filter(|b| b.x < 140.0).collect();
        assert_eq!(target.len(), 1);
        assert!((target[0].x - 60.3).hypot(target[0].y - 80.6) < 0.5);
        // Without the noise-relative contrast the band breaks up into blobs.
        let loose = DetectionParams {
            min_contrast_sigmas: 0.0,
            ..fixed
        };
        let blobs = detect_targets(&img, &loose).unwrap();
        println!("noise blobs without the floor: {}", noise_blobs(&blobs));
        assert!(noise_blobs(&blobs) >= 20, "{}", noise_blobs(&blobs));
    }
}
