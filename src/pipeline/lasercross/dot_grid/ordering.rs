//! Ordering detected dots into grid indices (i, j).
//!
//! # The target
//!
//! A square grid of equal dots at pitch p, except three *marker* dots of a
//! larger diameter at the indices (0, 0), (1, 0) and (0, 2)
//! ([`super::MARKERS`]). The three distances between the markers are 1,
//! 2 and √5 pitches, so the markers name the origin, the +i and the +j
//! direction without ambiguity under any rotation, perspective and even a
//! mirrored view (a camera behind a translucent screen):
//!
//! - the shortest marker pair is (0, 0)–(1, 0), the longest (1, 0)–(0, 2);
//! - the origin is the marker of the shortest pair that is not in the
//!   longest, +i points to the marker both pairs share, +j to the third.
//!
//! # Markers
//!
//! A dot is a marker when its pixel area exceeds the median area of the
//! dots within 2.5 nearest-neighbour distances by more than the diameter
//! ratio m/d (the geometric mean of 1 and the markers' area ratio (m/d)²).
//! Comparing with the *local* median keeps the test independent of the
//! perspective, which changes dot areas across the image by tens of
//! percent but changes neighbouring dots alike.
//!
//! # Growing the lattice
//!
//! From the origin, (1, 0), (0, 1) (the dot nearest to the midpoint of
//! the (0, 0) and (0, 2) markers) and (0, 2), a breadth-first search
//! visits the four lattice neighbours of every indexed dot. The neighbour's
//! position is predicted by linear extrapolation from the dot behind it,
//! 2 pᵢ − pᵢ₋₁ (exact for an affine view; under perspective the error is
//! the second difference, a small fraction of a pitch), or by the dot's
//! local step vectors when nothing lies behind it. The detected dot nearest
//! to the prediction is taken if it lies within 0.3 of the step; otherwise
//! the index is missing (a dot off the image, at the border, or lost), the
//! dot after it is tried at two steps, and the search also goes around
//! gaps through other neighbours. A dot that two different indices claim
//! means the lattice is inconsistent: the grid is refused as garbled.
//! Dots that no index reaches (a speck of dust, a reflection) are counted,
//! not used; more than 2 % of them (and more than 3) means a garbled grid
//! (a shifted row, two overlapping plates, random blobs).

use std::collections::{HashMap, VecDeque};

use nalgebra::Vector2;

use super::{DotGridError, MARKERS};
use crate::pipeline::robust_stats::median;

/// A dot as detection found it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedDot {
    /// Centre (px).
    pub center_px: Vector2<f64>,
    /// Pixels of the blob above the detection threshold.
    pub area_px: f64,
}

/// The grid index of every dot the lattice reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Indexing {
    /// (dot number in the input, grid index (i, j)).
    pub indexed: Vec<(usize, [i32; 2])>,
    /// The input dots of the three markers, in [`MARKERS`] order.
    pub markers: [usize; 3],
    /// Input dots no index reached.
    pub off_lattice: usize,
}

/// A uniform bucket grid for nearest-dot queries.
struct Buckets {
    cell: f64,
    origin: Vector2<f64>,
    columns: i64,
    rows: i64,
    cells: Vec<Vec<usize>>,
}

impl Buckets {
    fn new(points: &[Vector2<f64>]) -> Self {
        let (mut lo, mut hi) = (points[0], points[0]);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let extent = hi - lo;
        // About one point per cell for a full grid.
        let cell = ((extent.x.max(1.0) * extent.y.max(1.0)) / points.len() as f64)
            .sqrt()
            .max(1.0);
        let columns = (extent.x / cell).floor() as i64 + 1;
        let rows = (extent.y / cell).floor() as i64 + 1;
        let mut cells = vec![Vec::new(); (columns * rows) as usize];
        let mut b = Self {
            cell,
            origin: lo,
            columns,
            rows,
            cells: Vec::new(),
        };
        for (k, p) in points.iter().enumerate() {
            let (c, r) = b.cell_of(p);
            cells[(r * columns + c) as usize].push(k);
        }
        b.cells = cells;
        b
    }

    fn cell_of(&self, p: &Vector2<f64>) -> (i64, i64) {
        let q = (p - self.origin) / self.cell;
        (
            (q.x.floor() as i64).clamp(0, self.columns - 1),
            (q.y.floor() as i64).clamp(0, self.rows - 1),
        )
    }

    /// The nearest point to `p` other than `exclude`, within `radius`.
    fn nearest(
        &self,
        points: &[Vector2<f64>],
        p: &Vector2<f64>,
        radius: f64,
        exclude: Option<usize>,
    ) -> Option<(usize, f64)> {
        let reach = (radius / self.cell).ceil() as i64 + 1;
        let (c0, r0) = self.cell_of(p);
        let mut best: Option<(usize, f64)> = None;
        for r in (r0 - reach).max(0)..=(r0 + reach).min(self.rows - 1) {
            for c in (c0 - reach).max(0)..=(c0 + reach).min(self.columns - 1) {
                for &k in &self.cells[(r * self.columns + c) as usize] {
                    if Some(k) == exclude {
                        continue;
                    }
                    let d = (points[k] - p).norm();
                    if d <= radius && best.is_none_or(|(_, b)| d < b) {
                        best = Some((k, d));
                    }
                }
            }
        }
        best
    }

    /// The points within `radius` of `p` (`exclude` left out).
    fn within(
        &self,
        points: &[Vector2<f64>],
        p: &Vector2<f64>,
        radius: f64,
        exclude: usize,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let reach = (radius / self.cell).ceil() as i64;
        let (c0, r0) = self.cell_of(p);
        for r in (r0 - reach).max(0)..=(r0 + reach).min(self.rows - 1) {
            for c in (c0 - reach).max(0)..=(c0 + reach).min(self.columns - 1) {
                for &k in &self.cells[(r * self.columns + c) as usize] {
                    if k != exclude && (points[k] - p).norm() <= radius {
                        out.push(k);
                    }
                }
            }
        }
    }
}

/// The nearest-neighbour distance of every dot (the nearest dot is searched
/// in growing radii).
fn nearest_distances(points: &[Vector2<f64>], buckets: &Buckets) -> Vec<f64> {
    points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut radius = buckets.cell;
            loop {
                if let Some((_, d)) = buckets.nearest(points, p, radius, Some(k)) {
                    return d;
                }
                radius *= 2.0;
            }
        })
        .collect()
}

/// The three markers (see the module doc), in [`MARKERS`] order.
fn find_markers(
    dots: &[DetectedDot],
    points: &[Vector2<f64>],
    buckets: &Buckets,
    pitch_px: f64,
    diameter_ratio: f64,
) -> Result<[usize; 3], DotGridError> {
    let mut near = Vec::new();
    let mut areas = Vec::new();
    let mut markers = Vec::new();
    for (k, dot) in dots.iter().enumerate() {
        buckets.within(points, &points[k], 2.5 * pitch_px, k, &mut near);
        if near.len() < 3 {
            continue;
        }
        areas.clear();
        areas.extend(near.iter().map(|&q| dots[q].area_px));
        if median(&mut areas).is_ok_and(|m| dot.area_px > diameter_ratio * m) {
            markers.push(k);
        }
    }
    let [a, b, c] = markers[..] else {
        return Err(DotGridError::MarkerCount {
            found: markers.len(),
        });
    };
    let d = |x: usize, y: usize| (points[x] - points[y]).norm();
    let mut pairs = [((a, b), d(a, b)), ((a, c), d(a, c)), ((b, c), d(b, c))];
    pairs.sort_by(|x, y| x.1.total_cmp(&y.1));
    let (short, long) = (pairs[0], pairs[2]);
    let in_pair = |m: usize, p: (usize, usize)| p.0 == m || p.1 == m;
    let shared = [a, b, c]
        .into_iter()
        .find(|&m| in_pair(m, short.0) && in_pair(m, long.0));
    let origin = [a, b, c]
        .into_iter()
        .find(|&m| in_pair(m, short.0) && !in_pair(m, long.0));
    let (Some(u), Some(o)) = (shared, origin) else {
        return Err(DotGridError::MarkerLayout(
            "the three marker dots do not form the (0,0), (1,0), (0,2) pattern".into(),
        ));
    };
    let v = a + b + c - u - o;
    // 1 : 2 : √5 pitches, loosely (perspective changes the ratios).
    let (ou, ov, uv) = (d(o, u), d(o, v), d(u, v));
    let ratios_ok = (1.4..2.8).contains(&(ov / ou)) && (1.6..3.2).contains(&(uv / ou));
    if !ratios_ok {
        return Err(DotGridError::MarkerLayout(format!(
            "the marker distances {ou:.1}, {ov:.1}, {uv:.1} px are not 1 : 2 : √5 pitches"
        )));
    }
    Ok([o, u, v])
}

/// Orders `dots` into grid indices; `diameter_ratio` is the markers'
/// diameter over the dots' (see the module doc).
pub fn index_dots(dots: &[DetectedDot], diameter_ratio: f64) -> Result<Indexing, DotGridError> {
    let points: Vec<Vector2<f64>> = dots.iter().map(|d| d.center_px).collect();
    if points.len() < 4 {
        return Err(DotGridError::TooFewDots {
            found: points.len(),
            needed: super::MIN_GRID_DOTS,
        });
    }
    let buckets = Buckets::new(&points);
    let pitch_px = median(&mut nearest_distances(&points, &buckets))
        .map_err(|e| DotGridError::GarbledGrid(format!("dot spacing: {e}")))?;
    let markers = find_markers(dots, &points, &buckets, pitch_px, diameter_ratio)?;
    let [o, u, v] = markers;
    let mid = (points[o] + points[v]) / 2.0;
    let half = (points[v] - points[o]).norm() / 2.0;
    let (o1, _) = buckets
        .nearest(&points, &mid, 0.3 * half, None)
        .filter(|(k, _)| ![o, u, v].contains(k))
        .ok_or_else(|| {
            DotGridError::MarkerLayout("no dot between the (0,0) and (0,2) markers".into())
        })?;
    let step_i = points[u] - points[o];
    let step_j = points[o1] - points[o];

    let mut index_of: Vec<Option<[i32; 2]>> = vec![None; points.len()];
    let mut dot_at: HashMap<[i32; 2], usize> = HashMap::new();
    // The local steps along +i and +j at every indexed dot.
    let mut steps: Vec<[Vector2<f64>; 2]> = vec![[step_i, step_j]; points.len()];
    let mut queue = VecDeque::new();
    let seeds = [
        (o, MARKERS[0]),
        (u, MARKERS[1]),
        (o1, [0, 1]),
        (v, MARKERS[2]),
    ];
    for (k, index) in seeds {
        index_of[k] = Some(index);
        dot_at.insert(index, k);
        queue.push_back(k);
    }
    steps[v][1] = points[v] - points[o1];
    while let Some(k) = queue.pop_front() {
        let Some([i, j]) = index_of[k] else {
            continue;
        };
        for (axis, sign) in [(0usize, 1i32), (0, -1), (1, 1), (1, -1)] {
            let (di, dj) = if axis == 0 { (sign, 0) } else { (0, sign) };
            let step = match dot_at.get(&[i - di, j - dj]) {
                Some(&back) => points[k] - points[back],
                None => steps[k][axis] * sign as f64,
            };
            // The next dot, or (if it is missing) the one after it.
            for reach in 1..=2 {
                let target = [i + reach * di, j + reach * dj];
                if dot_at.contains_key(&target) {
                    break;
                }
                let predicted = points[k] + step * reach as f64;
                let Some((q, _)) = buckets.nearest(&points, &predicted, 0.3 * step.norm(), None)
                else {
                    continue;
                };
                if let Some(other) = index_of[q] {
                    return Err(DotGridError::GarbledGrid(format!(
                        "the dot at ({:.1}, {:.1}) px is reached as both ({}, {}) and ({}, {})",
                        points[q].x, points[q].y, other[0], other[1], target[0], target[1]
                    )));
                }
                index_of[q] = Some(target);
                dot_at.insert(target, q);
                steps[q] = steps[k];
                steps[q][axis] = (points[q] - points[k]) * (sign as f64 / reach as f64);
                queue.push_back(q);
                break;
            }
        }
    }
    let mut indexed: Vec<(usize, [i32; 2])> = index_of
        .iter()
        .enumerate()
        .filter_map(|(k, i)| i.map(|i| (k, i)))
        .collect();
    indexed.sort_by_key(|&(_, [i, j])| (j, i));
    let off_lattice = points.len() - indexed.len();
    if off_lattice > 3 && off_lattice * 50 > points.len() {
        return Err(DotGridError::GarbledGrid(format!(
            "{off_lattice} of {} dots are not on the lattice grown from the markers",
            points.len()
        )));
    }
    Ok(Indexing {
        indexed,
        markers,
        off_lattice,
    })
}
