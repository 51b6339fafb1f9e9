//! PPSO: the multi-objective (Pareto) particle swarm of seed 000 ("Pareto
//! Particle Swarm Optimization"), here over what is *not* linear in the CSF.
//!
//! # What is searched
//!
//! The seed lets its particles search the spline coefficients. Given the
//! knots and the smoothing weights those are the solution of a linear least
//! squares problem ([`super::csf`]), unique and found exactly by one
//! Cholesky solve; a swarm can only approximate it. What has local minima is
//! the rest — the number and the positions of the knots, the smoothing —
//! and that is what the particles carry (decoded in [`super::model`]). The
//! swarm itself is generic: positions in the unit box [0, 1]^D, an
//! objective returning two values to minimise (or `None` for an infeasible
//! point).
//!
//! # Algorithm (MOPSO, Coello Coello, Pulido & Lechuga, IEEE TEC 8(3), 2004)
//!
//! - velocity v ← ω v + c₁ r₁ (p_best − x) + c₂ r₂ (leader − x), ω = 0.5,
//!   c₁ = c₂ = 1.5 (Clerc's constriction region), |v| ≤ 0.25 per coordinate;
//!   positions clamped to the box, the velocity component reversed at a
//!   wall;
//! - an external archive of the non-dominated points found so far, at most
//!   `archive_size`; when full, the most crowded member (smallest NSGA-II
//!   crowding distance, Deb et al., IEEE TEC 6(2), 2002) is dropped, so the
//!   archive spreads along the front;
//! - the leader of each particle, each iteration: binary tournament between
//!   two random archive members, the larger crowding distance wins — the
//!   seed's "fitness balancing the distance to the Pareto front and the
//!   local density": archive members are on the (current) front, and the
//!   less dense part of it is preferred, which keeps the swarm exploring;
//! - personal best: replaced when dominated by the new position, kept when
//!   it dominates it, and chosen at random when neither dominates.
//!
//! All randomness from one ChaCha8 seed: the same seed gives the same front.
//! The final model is picked from the front by [`pick_simplest_within`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Swarm settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmSettings {
    /// Particles.
    pub particles: usize,
    /// Iterations after the initial evaluation.
    pub iterations: usize,
    /// Archive capacity.
    pub archive_size: usize,
    /// Seed of every random draw.
    pub seed: u64,
}

impl Default for SwarmSettings {
    fn default() -> Self {
        Self {
            particles: 20,
            iterations: 25,
            archive_size: 24,
            seed: 1,
        }
    }
}

/// A point of the Pareto archive.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchiveEntry {
    /// Position in the unit box.
    pub position: Vec<f64>,
    /// The two objective values.
    pub objectives: [f64; 2],
}

/// Whether a dominates b (no worse in both, better in one).
pub fn dominates(a: [f64; 2], b: [f64; 2]) -> bool {
    a[0] <= b[0] && a[1] <= b[1] && (a[0] < b[0] || a[1] < b[1])
}

/// NSGA-II crowding distance of each archive member (∞ at the ends).
pub fn crowding(archive: &[ArchiveEntry]) -> Vec<f64> {
    let n = archive.len();
    let mut d = vec![0.0; n];
    if n <= 2 {
        return vec![f64::INFINITY; n];
    }
    for m in 0..2 {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| archive[a].objectives[m].total_cmp(&archive[b].objectives[m]));
        let lo = archive[order[0]].objectives[m];
        let hi = archive[order[n - 1]].objectives[m];
        d[order[0]] = f64::INFINITY;
        d[order[n - 1]] = f64::INFINITY;
        let range = (hi - lo).max(f64::MIN_POSITIVE);
        for k in 1..n - 1 {
            d[order[k]] +=
                (archive[order[k + 1]].objectives[m] - archive[order[k - 1]].objectives[m]) / range;
        }
    }
    d
}

/// Adds a point to the archive if no member dominates it (dropping the
/// members it dominates, then the most crowded one beyond capacity).
fn archive_insert(archive: &mut Vec<ArchiveEntry>, entry: ArchiveEntry, capacity: usize) {
    if archive
        .iter()
        .any(|a| dominates(a.objectives, entry.objectives) || a.objectives == entry.objectives)
    {
        return;
    }
    archive.retain(|a| !dominates(entry.objectives, a.objectives));
    archive.push(entry);
    if archive.len() > capacity {
        let d = crowding(archive);
        let worst = (0..d.len())
            .min_by(|&a, &b| d[a].total_cmp(&d[b]))
            .unwrap_or(0);
        archive.swap_remove(worst);
    }
}

/// Runs the swarm on `objective` over [0, 1]^dim, starting with the given
/// positions (e.g. a known good configuration) and random ones. Returns the
/// Pareto archive (empty only if every point was infeasible).
pub fn optimise(
    dim: usize,
    settings: SwarmSettings,
    initial: &[Vec<f64>],
    mut objective: impl FnMut(&[f64]) -> Option<[f64; 2]>,
) -> Vec<ArchiveEntry> {
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let n = settings.particles.max(initial.len()).max(2);
    let mut x: Vec<Vec<f64>> = (0..n)
        .map(|k| match initial.get(k) {
            Some(p) => p.iter().map(|v| v.clamp(0.0, 1.0)).collect(),
            None => (0..dim).map(|_| rng.random::<f64>()).collect(),
        })
        .collect();
    let mut v: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            (0..dim)
                .map(|_| 0.1 * (rng.random::<f64>() - 0.5))
                .collect()
        })
        .collect();
    let mut archive: Vec<ArchiveEntry> = Vec::new();
    let mut best: Vec<Option<ArchiveEntry>> = vec![None; n];
    for it in 0..=settings.iterations {
        if it > 0 && !archive.is_empty() {
            let d = crowding(&archive);
            for k in 0..n {
                let (a, b) = (
                    rng.random_range(0..archive.len()),
                    rng.random_range(0..archive.len()),
                );
                let leader = if d[a] >= d[b] { a } else { b };
                let leader = archive[leader].position.clone();
                let own = best[k]
                    .as_ref()
                    .map(|e| e.position.clone())
                    .unwrap_or_else(|| x[k].clone());
                for j in 0..dim {
                    let (r1, r2) = (rng.random::<f64>(), rng.random::<f64>());
                    let vel = 0.5 * v[k][j]
                        + 1.5 * r1 * (own[j] - x[k][j])
                        + 1.5 * r2 * (leader[j] - x[k][j]);
                    v[k][j] = vel.clamp(-0.25, 0.25);
                    x[k][j] += v[k][j];
                    if !(0.0..=1.0).contains(&x[k][j]) {
                        x[k][j] = x[k][j].clamp(0.0, 1.0);
                        v[k][j] = -v[k][j];
                    }
                }
            }
        }
        for k in 0..n {
            let Some(f) = objective(&x[k]) else { continue };
            if !(f[0].is_finite() && f[1].is_finite()) {
                continue;
            }
            let entry = ArchiveEntry {
                position: x[k].clone(),
                objectives: f,
            };
            let replace = match &best[k] {
                None => true,
                Some(b) if dominates(f, b.objectives) => true,
                Some(b) if dominates(b.objectives, f) => false,
                Some(_) => rng.random::<bool>(),
            };
            if replace {
                best[k] = Some(entry.clone());
            }
            archive_insert(&mut archive, entry, settings.archive_size);
        }
    }
    archive.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
    archive
}

/// The final-pick rule: among the front, the member with the smallest
/// second objective (complexity) whose first objective (validated error)
/// is within `tolerance` (relative) of the front's best — the
/// "one-standard-error" spirit of Hastie, Tibshirani & Friedman (*The
/// Elements of Statistical Learning*, §7.10): of models that validate
/// equally well, the simplest.
pub fn pick_simplest_within(front: &[ArchiveEntry], tolerance: f64) -> Option<&ArchiveEntry> {
    let best = front
        .iter()
        .map(|e| e.objectives[0])
        .fold(f64::INFINITY, f64::min);
    front
        .iter()
        .filter(|e| e.objectives[0] <= best * (1.0 + tolerance))
        .min_by(|a, b| a.objectives[1].total_cmp(&b.objectives[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Schaffer's problem on x ∈ [−1, 3] (decoded from the box): f₁ = x²,
    /// f₂ = (x − 2)²; the Pareto set is x ∈ [0, 2].
    fn schaffer(p: &[f64]) -> Option<[f64; 2]> {
        let x = -1.0 + 4.0 * p[0];
        Some([x * x, (x - 2.0) * (x - 2.0)])
    }

    #[test]
    fn finds_a_spread_out_front_of_a_known_problem() {
        let front = optimise(
            1,
            SwarmSettings {
                seed: 7,
                ..Default::default()
            },
            &[],
            schaffer,
        );
        assert!(front.len() >= 15, "{} members", front.len());
        for e in &front {
            let x = -1.0 + 4.0 * e.position[0];
            // On the Pareto set, up to the swarm's resolution.
            assert!((-0.02..=2.02).contains(&x), "x = {x} is off the Pareto set");
            // And on the front: √f₁ + √f₂ = 2 there.
            let s = e.objectives[0].sqrt() + e.objectives[1].sqrt();
            assert!((s - 2.0).abs() < 0.05, "{s}");
        }
        // Spread: both ends reached.
        let xs: Vec<f64> = front.iter().map(|e| -1.0 + 4.0 * e.position[0]).collect();
        let (lo, hi) = xs
            .iter()
            .fold((9.0f64, -9.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(lo < 0.2 && hi > 1.8, "front spans [{lo}, {hi}]");
        // No member dominates another.
        for a in &front {
            assert!(front.iter().all(|b| !dominates(a.objectives, b.objectives)));
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_front_and_infeasible_points_are_skipped() {
        let s = SwarmSettings {
            seed: 3,
            ..Default::default()
        };
        let a = optimise(1, s, &[], schaffer);
        let b = optimise(1, s, &[], schaffer);
        assert_eq!(a, b);
        let none = optimise(2, s, &[], |_| None);
        assert!(none.is_empty());
        let nan = optimise(2, s, &[], |_| Some([f64::NAN, 0.0]));
        assert!(nan.is_empty());
    }

    #[test]
    fn the_pick_rule_takes_the_simplest_of_the_near_best() {
        let e = |a, b| ArchiveEntry {
            position: vec![],
            objectives: [a, b],
        };
        let front = vec![e(1.0, 10.0), e(1.015, 6.0), e(1.05, 3.0)];
        assert_eq!(
            pick_simplest_within(&front, 0.02).unwrap().objectives,
            [1.015, 6.0]
        );
        assert_eq!(
            pick_simplest_within(&front, 0.0).unwrap().objectives,
            [1.0, 10.0]
        );
        assert!(pick_simplest_within(&[], 0.02).is_none());
    }
}
