//! The strided scan for blob seeds and the labelling of its runs
//! (union-find), the first two steps of target detection (`detection.rs`).
//!
//! # Why strided
//!
//! Retro-reflective targets cover well under 1 % of a 2048x1536 frame, so the
//! cost of detection is the cost of *looking* at the background. Only every
//! `scan_stride`-th row is scanned (in 32-sample chunks whose maximum is
//! checked first, which the compiler vectorises); above-threshold runs of
//! consecutive scanned rows that overlap are joined (union-find over runs,
//! with path halving). Each group is then filled at full resolution
//! (`blob_fill.rs`). A blob lower than the stride can be missed; with the
//! default stride 4 that is a blob of at most 3 rows (a semi-minor axis
//! under 2 px), below the methods' range.
//!
//! # Touching groups of runs
//!
//! Runs of two scanned rows are joined when they overlap (8-connected
//! through the skipped rows), so two blobs separated by fewer rows than the
//! stride can form one group; `detection.rs` seeds a fill from every run
//! that the group's earlier fills did not reach.

use crate::pipeline::image::GrayImage;

/// One run of above-threshold samples of a scanned row.
#[derive(Debug, Clone, Copy)]
pub(super) struct Run {
    /// The scanned row.
    pub(super) y: u32,
    /// First column above the threshold.
    pub(super) x0: u32,
    /// Last column above the threshold (`u32::MAX` once a fill reached it,
    /// see `detection.rs`).
    pub(super) x1: u32,
}

/// Scratch buffers of the scan and the labelling (reused across calls).
#[derive(Debug, Default, Clone)]
pub(super) struct RunLabels {
    /// The runs of the last scan.
    pub(super) runs: Vec<Run>,
    /// Union-find parent of each run.
    parent: Vec<u32>,
    /// Group index of each run.
    pub(super) group_of: Vec<u32>,
    /// The run indices ordered by group (filled by `detection.rs`).
    pub(super) members: Vec<u32>,
}

/// The above-threshold runs of every `stride`-th row, in row-major order.
pub(super) fn scan_runs(image: &GrayImage, threshold: u16, stride: u32, scratch: &mut RunLabels) {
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

/// The root of `i` in the union-find forest, halving the path on the way.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Joins overlapping runs of consecutive scanned rows; returns a seed pixel
/// and the run bounding box (x0, y0, x1, y1) of each group.
pub(super) fn group_runs(stride: u32, scratch: &mut RunLabels) -> Vec<((u32, u32), [u32; 4])> {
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
