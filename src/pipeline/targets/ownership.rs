//! Which pixels of a target's ROI belong to it, when neighbours are close.
//!
//! A ROI is the blob's bounding box plus a margin for the blurred edge, so
//! with targets a few pixels apart it also holds part of a neighbour's
//! edge — which would pull a centroid towards the neighbour and add a
//! second contour to an ellipse fit. Each blob is approximated by a disc
//! (its binary centroid and the mean of its moment semi-axes); a pixel p
//! belongs to the target whose disc boundary is nearest,
//! d_k(p) = ‖p − c_k‖ − r_k. The split runs along the middle of the gap,
//! where both targets' blurred edges have decayed the most, and the
//! target's own edge band (d ≈ 0) is never cut. Without neighbours every
//! pixel belongs to the target, and the methods take their fast paths.
//!
//! The edge methods also keep only pixels whose gradient points towards
//! the blob's centre within 60° ([`Ownership::faces_inwards`]) — the
//! "aligned gradient" condition of Pătrăucean's region growing. It removes
//! noise edges (at noise σ = 8 the point ellipse's centre RMS fell from
//! 0.11 to 0.074 px, the point-line's from 0.030 to 0.021 px) and is
//! point-symmetric, so it cannot bias the centre.

use super::detection::{Blob, Roi};

/// A blob reduced to a disc (image pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre column.
    pub x: f64,
    /// Centre row.
    pub y: f64,
    /// Mean semi-axis.
    pub radius: f64,
}

impl Disc {
    /// The disc of a blob.
    pub fn of(blob: &Blob) -> Self {
        Self {
            x: blob.x,
            y: blob.y,
            radius: 0.5 * (blob.semi_major + blob.semi_minor),
        }
    }

    #[inline]
    fn boundary_distance(&self, x: f64, y: f64) -> f64 {
        ((x - self.x).powi(2) + (y - self.y).powi(2)).sqrt() - self.radius
    }
}

/// The target's disc and its neighbours' (those whose ROI meets its ROI).
#[derive(Debug, Clone, Copy)]
pub struct Ownership<'a> {
    /// The target.
    pub own: Disc,
    /// Neighbours whose ROI intersects the target's.
    pub others: &'a [Disc],
}

impl Ownership<'static> {
    /// A target without neighbours (every pixel is its own).
    pub fn alone_at(x: f64, y: f64) -> Self {
        Ownership {
            own: Disc { x, y, radius: 0.0 },
            others: &[],
        }
    }
}

impl Ownership<'_> {
    /// True if no neighbour competes for the ROI's pixels.
    pub fn is_alone(&self) -> bool {
        self.others.is_empty()
    }

    /// Does the unit gradient (nx, ny) at (x, y) point towards the target's
    /// centre
    /// (within 60°)? A bright target's gradient does everywhere on its
    /// contour (up to 42° off the radius for an axis ratio of 0.44), noise
    /// edges and stray structure mostly do not. Always true for a disc of
    /// radius 0 (no known centre).
    #[inline]
    pub fn faces_inwards(&self, x: f64, y: f64, nx: f64, ny: f64) -> bool {
        if self.own.radius <= 0.0 {
            return true;
        }
        let (dx, dy) = (self.own.x - x, self.own.y - y);
        // n·d ≥ ½‖d‖ without a square root (‖n‖ = 1).
        let dot = nx * dx + ny * dy;
        dot >= 0.0 && 4.0 * dot * dot >= dx * dx + dy * dy
    }

    /// Does the pixel at image coordinates (x, y) belong to the target?
    #[inline]
    pub fn owns(&self, x: f64, y: f64) -> bool {
        let d = self.own.boundary_distance(x, y);
        self.others.iter().all(|o| o.boundary_distance(x, y) >= d)
    }
}

/// Fills `out` with the discs of the blobs other than `index` whose ROI
/// intersects blob `index`'s ROI.
pub fn neighbours_of(blobs: &[Blob], index: usize, out: &mut Vec<Disc>) {
    out.clear();
    let a = blobs[index].roi;
    for (k, b) in blobs.iter().enumerate() {
        if k != index && intersects(a, b.roi) {
            out.push(Disc::of(b));
        }
    }
}

fn intersects(a: Roi, b: Roi) -> bool {
    a.x0 < b.x0 + b.width
        && b.x0 < a.x0 + a.width
        && a.y0 < b.y0 + b.height
        && b.y0 < a.y0 + a.height
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gap_is_split_in_the_middle() {
        let own = Disc {
            x: 0.0,
            y: 0.0,
            radius: 8.0,
        };
        let others = [Disc {
            x: 20.0,
            y: 0.0,
            radius: 8.0,
        }];
        let o = Ownership {
            own,
            others: &others,
        };
        assert!(o.owns(9.9, 0.0) && !o.owns(10.1, 0.0));
        assert!(o.owns(-30.0, 0.0));
        let alone = Ownership { own, others: &[] };
        assert!(alone.is_alone() && alone.owns(100.0, 0.0));
    }
}
