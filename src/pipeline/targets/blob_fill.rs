//! The full-resolution fill of one blob: its pixel statistics, its
//! threshold contour (for `boundary.rs`), its holes and its fill ratio
//! (the third step of target detection, `detection.rs`).
//!
//! # Fill
//!
//! An 8-connected flood fill from a seed run inside a local window around
//! the run group, so the fill touches the blob and nothing else; it sums
//! the pixel count and the first and second moments, and records for every
//! window row and column the first and last filled pixel. Every foreground
//! pixel with a background 4-neighbour gives one interpolated point of the
//! threshold contour (`boundary.rs`). A fill that reaches the window's edge
//! says so (`detection.rs` grows the window and tries again).
//!
//! # Holes
//!
//! Holes that noise punches into a dim target when the threshold is near
//! its level are background pixels within both their row's and their
//! column's span of filled pixels. A convex blob has no other such pixels,
//! while the notch between two merged discs opens to the outside along at
//! least one of the two directions. The holes give no boundary points
//! (they would make a whole target look merged) and count as the blob's
//! area.
//!
//! # Fill ratio
//!
//! ```text
//! fill ratio = (pixels + holes) / (π·a·b)
//! ```
//!
//! with a, b the semi-axes of the blob's moment ellipse
//! (`conic::moment_axes`): about 1 for one ellipse, lower for two merged
//! targets; below `min_fill_ratio` a blob is reported merged.

use super::boundary::BoundaryPoint;
use crate::pipeline::image::GrayImage;

/// Scratch buffers of one flood, reused across blobs and calls.
#[derive(Debug, Default, Clone)]
pub(super) struct FloodScratch {
    /// Per window pixel: filled by the last flood (1) or not (0).
    visited: Vec<u8>,
    stack: Vec<(u32, u32)>,
    /// The threshold contour of the last flood, holes dropped.
    pub(super) boundary: Vec<BoundaryPoint>,
    /// The background pixel beyond each boundary point.
    beyond: Vec<(u32, u32)>,
    /// Per window row and column, the first and last filled pixel.
    row_spans: Vec<(u32, u32)>,
    column_spans: Vec<(u32, u32)>,
    /// The window [x0, y0, x1, y1] of the last flood.
    window: [i64; 4],
}

impl FloodScratch {
    /// Was image pixel (x, y) filled by the last flood?
    pub(super) fn visited_in_last_flood(&self, x: u32, y: u32) -> bool {
        let [wx0, wy0, wx1, wy1] = self.window;
        let (x, y) = (x as i64, y as i64);
        if x < wx0 || x > wx1 || y < wy0 || y > wy1 {
            return false;
        }
        let ww = (wx1 - wx0 + 1) as usize;
        self.visited[(y - wy0) as usize * ww + (x - wx0) as usize] != 0
    }
}

/// Pixel statistics of a filled blob.
#[derive(Default)]
pub(super) struct Fill {
    /// Filled pixels.
    pub(super) area: u64,
    /// Sums of x, y, x², xy and y² over the filled pixels.
    pub(super) sx: f64,
    pub(super) sy: f64,
    pub(super) sxx: f64,
    pub(super) sxy: f64,
    pub(super) syy: f64,
    /// Bounding box [x0, y0, x1, y1] (inclusive) of the filled pixels.
    pub(super) bbox: [u32; 4],
    /// Brightest filled sample.
    pub(super) peak: u16,
    /// The fill reached the window's edge.
    pub(super) hit_window: bool,
    /// Background pixels enclosed by the blob (`drop_hole_boundaries`).
    pub(super) holes: u64,
}

impl Fill {
    /// Pixel area, holes included, over the area π·a·b of the moment
    /// ellipse with semi-axes `semi_major`, `semi_minor` (px).
    pub(super) fn fill_ratio(&self, semi_major: f64, semi_minor: f64) -> f64 {
        (self.area as f64 + self.holes as f64) / (std::f64::consts::PI * semi_major * semi_minor)
    }
}

/// 8-connected fill from `seed` inside the window [x0, y0, x1, y1]
/// (inclusive).
pub(super) fn flood(
    image: &GrayImage,
    threshold: u16,
    seed: (u32, u32),
    win: [i64; 4],
    scratch: &mut FloodScratch,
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
fn count_holes(scratch: &FloodScratch, bbox: [u32; 4]) -> u64 {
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
fn drop_hole_boundaries(scratch: &mut FloodScratch) {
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
