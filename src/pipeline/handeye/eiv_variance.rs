//! The four variance components of [`super::eiv`] — robot translation
//! v_at (mm²), robot rotation v_ar (rad²), measured translation v_mt,
//! measured rotation v_mr — by restricted maximum likelihood (REML), and
//! which of them the data can tell apart.
//!
//! # REML by Fisher scoring
//!
//! The observations of station i are Gaussian with the diagonal
//! covariance Σ = Σ_k v_k Q_k (Q_k the indicator of group k's rows). The
//! restricted likelihood (Patterson & Thompson 1971; Koch, "Parameter
//! Estimation and Hypothesis Testing in Linear Models", 1999, §3.6)
//! integrates out the 12 + 6n location unknowns, so it counts the
//! redundancy 6n − 12 and not the 12n observations (ML would bias every
//! variance low by the 6 poses' share of each station). With the
//! projector P = Σ⁻¹ − Σ⁻¹ J (JᵀΣ⁻¹J)⁻¹ JᵀΣ⁻¹ its score and Fisher
//! information are
//!
//! s_k = ½ (eᵀ Σ⁻¹ Q_k Σ⁻¹ e − tr(P Q_k)),   F_kl = ½ tr(P Q_k P Q_l).
//!
//! In the whitened residuals r̃ = Σ^{-½} e and the whitened projector
//! P̃ = Σ^{½} P Σ^{½} = I − hat, these are s_k = ½ (Σ_{j∈k} r̃_j² −
//! Σ_{j∈k} P̃_jj) / v_k and F_kl = ½ Σ_{j∈k, j'∈l} P̃_jj'² / (v_k v_l).
//! Σ_{j∈k} P̃_jj is group k's redundancy (its share of 6n − 12), so the
//! fixed point is Förstner's v_k = Ω_k / r_k; Fisher scoring reaches it
//! in a few steps even where two groups are strongly correlated, which
//! the fixed-point iteration does not. The step is taken in ln v (score
//! v_k s_k, information v_k v_l F_kl = ½ Σ P̃²): positive by
//! construction, and a component tending to zero does not dominate the
//! others through its 1/v². P̃ is
//! taken block-diagonal by station (the blocks from
//! [`super::eiv_blocks::projector_block`] are exact; the blocks between
//! stations only pass through the 12 θ unknowns and add O(1) to sums of
//! O(n)). F⁻¹ at the solution is the covariance of the estimated v
//! (standard deviation of σ_k = √v_k: σ(v_k) / (2 σ_k)).
//!
//! # What the data can separate
//!
//! The robot's translation noise enters the measured translation as
//! R_Y δt_A, isotropic like the measuring system's own translation
//! noise; the true robot translation t_T appears in nothing else, so
//! after eliminating it only v_at + v_mt is in the likelihood: the two
//! translation components are never separable under this noise model
//! (in either noise frame), and X, Y and their covariance depend on the
//! sum only. The rotation components are separable through the lever arm
//! of X (robot rotation noise moves the target by R_Y [R_T t_X]× δφ_A, a
//! translation across the lever arm correlated with the rotation
//! residual); with |t_X| → 0 they are not either.
//!
//! The check: the Fisher information of the free components, scaled to
//! unit diagonal; an eigenvalue below [`SEPARABILITY_TOLERANCE`] is a
//! combination the data do not determine (a correlation of the estimates
//! beyond 1 − 1e-4), and the components loading on it are merged into one
//! unknown with the stated fixed ratio: equal variances (1:1), so each is
//! reported as half of what their sum is estimated to be. A component
//! given by the user is never estimated and breaks a confounded pair (the
//! other is then the sum minus the given one).
use nalgebra::{DMatrix, Matrix4};
use serde::Serialize;

use super::eiv_blocks::{Matrix12, Vector12};

/// The components' names, in the order of the station rows.
pub const COMPONENT_NAMES: [&str; 4] = [
    "robot translation",
    "robot rotation",
    "measurement translation",
    "measurement rotation",
];

/// Below this eigenvalue of the unit-diagonal Fisher information the
/// free components are not separable (module documentation).
pub const SEPARABILITY_TOLERANCE: f64 = 1e-4;

/// Variances below these are floored (noise-free data): (1e-9 mm)² and
/// (1e-12 rad)², the floors of `refined`.
pub const MIN_VARIANCE: [f64; 4] = [1e-18, 1e-24, 1e-18, 1e-24];

/// No component is taken below this fraction of its pair's total
/// variance (robot + measurement, translation or rotation): a σ 1/100 of
/// the other side's adds 1e-4 to the total, exact for every purpose, and
/// a larger ratio cancels the Schur complement's digits
/// (H_θθ − H_θu H_uu⁻¹ H_uθ of two nearly equal large terms; 1e-6 made
/// S indefinite on 5 stations).
pub const RELATIVE_FLOOR: f64 = 1e-4;

/// The floor of component k given the current variances.
pub fn floor_of(k: usize, v: &[f64; 4]) -> f64 {
    let pair = v[k] + v[(k + 2) % 4];
    MIN_VARIANCE[k].max(RELATIVE_FLOOR * pair)
}

/// Station sums of the REML score and information (before the 1/v
/// factors).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RemlSums {
    /// Σ r̃_j² per group.
    pub squares: [f64; 4],
    /// Σ P̃_jj per group (its redundancy).
    pub redundancy: [f64; 4],
    /// Σ P̃_jj'² per pair of groups.
    pub cross: Matrix4<f64>,
}

impl RemlSums {
    /// Adds one station's whitened residual and projector block.
    pub fn add(&mut self, residual: &Vector12, projector: &Matrix12) {
        for j in 0..12 {
            let k = j / 3;
            self.squares[k] += residual[j].powi(2);
            self.redundancy[k] += projector[(j, j)];
            for l in 0..12 {
                self.cross[(k, l / 3)] += projector[(j, l)].powi(2);
            }
        }
    }
}

/// Which components are estimated, and how: each unknown is a set of
/// components sharing one variance.
#[derive(Debug, Clone, PartialEq)]
pub struct Grouping {
    /// The unknowns (each a set of component indices).
    pub unknowns: Vec<Vec<usize>>,
    /// The sets that were merged because the data cannot separate them.
    pub inseparable: Vec<Vec<usize>>,
}

/// Decides the unknowns from the information in `sums`; `given[k]` marks
/// a component fixed by the user.
pub fn grouping(sums: &RemlSums, given: [bool; 4]) -> Grouping {
    let free: Vec<usize> = (0..4).filter(|&k| !given[k]).collect();
    let m = free.len();
    let mut parent: Vec<usize> = (0..4).collect();
    let mut inseparable_any = false;
    if m > 0 {
        let d: Vec<f64> = free.iter().map(|&k| sums.cross[(k, k)].max(0.0)).collect();
        let unit = DMatrix::from_fn(m, m, |a, b| {
            let s = (d[a] * d[b]).sqrt();
            if s > 0.0 {
                sums.cross[(free[a], free[b])] / s
            } else {
                0.0
            }
        });
        let eig = unit.symmetric_eigen();
        for (e, value) in eig.eigenvalues.iter().enumerate() {
            if *value >= SEPARABILITY_TOLERANCE {
                continue;
            }
            let v = eig.eigenvectors.column(e);
            let loaded: Vec<usize> = (0..m)
                .filter(|&a| v[a].abs() > 0.1)
                .map(|a| free[a])
                .collect();
            if loaded.len() > 1 {
                inseparable_any = true;
                let root = find(&mut parent, loaded[0]);
                for &k in &loaded[1..] {
                    let r = find(&mut parent, k);
                    parent[r] = root;
                }
            }
        }
    }
    let mut unknowns: Vec<Vec<usize>> = Vec::new();
    for &k in &free {
        let root = find(&mut parent, k);
        match unknowns
            .iter_mut()
            .find(|u| find_const(&parent, u[0]) == root)
        {
            Some(u) => u.push(k),
            None => unknowns.push(vec![k]),
        }
    }
    let inseparable = if inseparable_any {
        unknowns.iter().filter(|u| u.len() > 1).cloned().collect()
    } else {
        Vec::new()
    };
    Grouping {
        unknowns,
        inseparable,
    }
}

fn find(parent: &mut [usize], k: usize) -> usize {
    let mut r = k;
    while parent[r] != r {
        r = parent[r];
    }
    parent[k] = r;
    r
}

fn find_const(parent: &[usize], k: usize) -> usize {
    let mut r = k;
    while parent[r] != r {
        r = parent[r];
    }
    r
}

/// The Fisher information and score of the unknowns' logarithms
/// q_a = ln p_a (v_k = p_a for every k of unknown a): s_q = Σ_k v_k s_k
/// = ½ Σ_k (Σ r̃² − redundancy)_k, F_q = Σ_kl v_k v_l F_kl = ½ Σ_kl
/// Σ P̃²_kl — free of the 1/v factors, so a component near zero does not
/// swamp the others, and exp keeps every step positive.
fn information(sums: &RemlSums, g: &Grouping) -> (DMatrix<f64>, Vec<f64>) {
    let m = g.unknowns.len();
    let info = DMatrix::from_fn(m, m, |a, b| {
        let mut f = 0.0;
        for &k in &g.unknowns[a] {
            for &l in &g.unknowns[b] {
                f += 0.5 * sums.cross[(k, l)];
            }
        }
        f
    });
    let score = g
        .unknowns
        .iter()
        .map(|u| {
            u.iter()
                .map(|&k| 0.5 * (sums.squares[k] - sums.redundancy[k]))
                .sum()
        })
        .collect();
    (info, score)
}

/// Makes the variances of each merged unknown equal (their mean), the
/// stated 1:1 ratio.
pub fn equalize(v: &mut [f64; 4], g: &Grouping) {
    for u in &g.unknowns {
        let mean = u.iter().map(|&k| v[k]).sum::<f64>() / u.len() as f64;
        for &k in u {
            v[k] = mean;
        }
    }
}

/// One Fisher-scoring step from `v` in the logarithms (given components
/// unchanged). Returns the new variances and the largest relative change.
///
/// An unknown the step would take below its floor is held at the floor
/// and the step re-solved without it (an active set): stepping it jointly
/// with the others would move them by its coupling in F⁻¹ every round
/// without it ever moving itself.
pub fn scoring_step(v: &[f64; 4], sums: &RemlSums, g: &Grouping) -> ([f64; 4], f64) {
    let (info, score) = information(sums, g);
    let m = score.len();
    let floor: Vec<f64> = g
        .unknowns
        .iter()
        .map(|u| u.iter().map(|&k| floor_of(k, v)).fold(0.0, f64::max))
        .collect();
    let value: Vec<f64> = g.unknowns.iter().map(|u| v[u[0]]).collect();
    // Would the step take unknown a to (or below) its floor?
    let floored = |a: usize, d: f64| value[a] * d.exp() <= floor[a] * (1.0 + 1e-6);
    let mut active: Vec<usize> = (0..m).collect();
    let mut delta = vec![0.0; m];
    for _ in 0..=m {
        let sub = DMatrix::from_fn(active.len(), active.len(), |i, j| {
            info[(active[i], active[j])]
        });
        let Some(inv) = sub.try_inverse() else {
            return (*v, 0.0);
        };
        delta = vec![0.0; m];
        for (i, &a) in active.iter().enumerate() {
            delta[a] = active
                .iter()
                .enumerate()
                .map(|(j, &b)| inv[(i, j)] * score[b])
                .sum();
        }
        let before = active.len();
        active.retain(|&a| !floored(a, delta[a]));
        if active.len() == before {
            break;
        }
    }
    let mut out = *v;
    let mut change: f64 = 0.0;
    for (a, u) in g.unknowns.iter().enumerate() {
        let p = value[a];
        // A factor of 10 per step at most: far from the solution the
        // quadratic model of the likelihood is poor.
        let q = if delta[a].is_finite() {
            delta[a].clamp(-std::f64::consts::LN_10, std::f64::consts::LN_10)
        } else {
            0.0
        };
        let next = if active.contains(&a) {
            (p * q.exp()).max(floor[a])
        } else {
            floor[a]
        };
        change = change.max((next - p).abs() / p);
        for &k in u {
            out[k] = next;
        }
    }
    (out, change)
}

/// One estimated or given noise component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseComponent {
    /// "robot translation", …
    pub name: &'static str,
    /// "mm" or "deg".
    pub unit: &'static str,
    /// The standard deviation per axis, in `unit`.
    pub sigma: f64,
    /// Its standard deviation (in `unit`); `None` when given, or when the
    /// information matrix is singular.
    pub sigma_of_sigma: Option<f64>,
    /// Given by the user (not estimated).
    pub given: bool,
}

/// The four noise components of an `eiv` fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseEstimate {
    /// Robot translation, robot rotation, measured translation, measured
    /// rotation.
    pub components: [NoiseComponent; 4],
    /// Sets of components the data could not separate; each shares its
    /// estimated total equally (variance ratio 1:1).
    pub inseparable: Vec<Vec<&'static str>>,
    /// The redundancy 6n − 12 (inlier stations).
    pub redundancy: f64,
}

/// The report of variances `v` with their σ from the information at `v`.
pub fn report(v: &[f64; 4], sums: &RemlSums, g: &Grouping) -> NoiseEstimate {
    let (info, _) = information(sums, g);
    let inv = info.try_inverse();
    let components = std::array::from_fn(|k| {
        let rotation = k % 2 == 1;
        let to_unit = |x: f64| if rotation { x.to_degrees() } else { x };
        let sigma = v[k].sqrt();
        let position = g.unknowns.iter().position(|u| u.contains(&k));
        let sigma_of_sigma = match (position, &inv) {
            (Some(a), Some(inv)) => {
                // A merged unknown p gives each member the variance p;
                // var(p) = p² var(ln p).
                let var_v = inv[(a, a)] * v[k] * v[k];
                (var_v.is_finite() && var_v >= 0.0).then(|| to_unit(var_v.sqrt() / (2.0 * sigma)))
            }
            _ => None,
        };
        NoiseComponent {
            name: COMPONENT_NAMES[k],
            unit: if rotation { "deg" } else { "mm" },
            sigma: to_unit(sigma),
            sigma_of_sigma,
            given: position.is_none(),
        }
    });
    NoiseEstimate {
        components,
        inseparable: g
            .inseparable
            .iter()
            .map(|u| u.iter().map(|&k| COMPONENT_NAMES[k]).collect())
            .collect(),
        redundancy: sums.redundancy.iter().sum(),
    }
}
