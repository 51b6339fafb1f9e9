//! Detection of bright circular targets: threshold, a strided scan for blob
//! seeds, a full-resolution fill of each blob, filters, and a region of
//! interest (ROI) with a margin for the sub-pixel methods.
//!
//! # Steps
//!
//! 1. The threshold, Otsu's with a noise floor or a fixed one
//!    (`detection_params.rs`, `threshold.rs`).
//! 2. Every `scan_stride`-th row scanned for above-threshold runs, runs of
//!    consecutive scanned rows joined by union-find (`run_labelling.rs`).
//! 3. Each group of runs filled at full resolution inside a local window:
//!    moments, threshold contour, holes, fill ratio (`blob_fill.rs`).
//! 4. The blob's ROI (`roi.rs`) and the local background and noise from its
//!    border ring (`ring_statistics.rs`), then the filters below.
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

use super::blob_fill::{flood, Fill, FloodScratch};
use super::boundary::check_boundary;
use super::conic::moment_axes;
use super::ring_statistics::ring_statistics;
use super::run_labelling::{group_runs, scan_runs, RunLabels};
use super::threshold::automatic_threshold;
use super::TargetError;
use crate::pipeline::image::GrayImage;

pub use super::detection_params::{DetectionParams, Threshold, ThresholdUsed};
pub use super::roi::Roi;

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
    /// The scanned runs and their labels.
    labels: RunLabels,
    /// The last flood's buffers.
    flood: FloodScratch,
    /// The ROI border ring of the last blob.
    ring: Vec<u16>,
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
    scan_runs(image, threshold, params.scan_stride, &mut scratch.labels);
    let groups = group_runs(params.scan_stride, &mut scratch.labels);
    let mut members = std::mem::take(&mut scratch.labels.members);
    members.clear();
    members.extend(0..scratch.labels.runs.len() as u32);
    members.sort_by_key(|&i| scratch.labels.group_of[i as usize]);
    let mut blobs: Vec<Blob> = Vec::new();
    let mut start = 0;
    for (g, (_, bbox)) in groups.iter().enumerate() {
        let end = start
            + members[start..]
                .iter()
                .take_while(|&&i| scratch.labels.group_of[i as usize] == g as u32)
                .count();
        // Runs of consecutive scanned rows overlap although the blobs are
        // apart when the gap between them is shorter than the stride: fill
        // from every run that no earlier fill of the group reached.
        // A run that a fill reached is marked by x1 = u32::MAX (runs are
        // not used after grouping otherwise).
        for k in start..end {
            let run = scratch.labels.runs[members[k] as usize];
            if run.x1 == u32::MAX {
                continue;
            }
            let seed = (run.x0, run.y);
            let blob = fill_blob(image, threshold, seed, *bbox, params, scratch);
            for &j in &members[k..end] {
                let r = scratch.labels.runs[j as usize];
                if r.x1 != u32::MAX && scratch.flood.visited_in_last_flood(r.x0, r.y) {
                    scratch.labels.runs[j as usize].x1 = u32::MAX;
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
    scratch.labels.members = members;
    Ok(blobs)
}

/// Fills the blob seeded at `seed` (its run group's bounding box
/// `run_bbox`), measures it and applies the filters; `None` for a dropped
/// blob.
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
        fill = flood(
            image,
            threshold,
            seed,
            [wx0, wy0, wx1, wy1],
            &mut scratch.flood,
        );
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
    let boundary = check_boundary(
        &scratch.flood.boundary,
        (mx, my),
        [cxx, cxy, cyy],
        noise_sigma,
    );
    let elliptic = boundary.is_some_and(|c| c.is_elliptic());
    // A whole ellipse too elongated for a target is dropped; a blob that is
    // not one ellipse is reported (it may hide a target) whatever its shape.
    if elliptic && semi_minor / semi_major < params.min_axis_ratio {
        return None;
    }
    // Noise holes inside a dim target are part of it (`drop_hole_boundaries`).
    let fill_ratio = fill.fill_ratio(semi_major, semi_minor);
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
