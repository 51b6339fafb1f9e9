//! Pose drift: how the pose characteristics change over a run.
//!
//! # Model
//!
//! ISO 9283:1998 ("drift of pose characteristics") defines drift of pose accuracy and repeatability
//! as the change of AP and RP between the start and later times of a long
//! (typically 8 h, warming-up) test: dAP = max |AP_t=1 − AP_t|,
//! dRP = max |RP_t=1 − RP_t|. A 5 × 30 repeatability run is short, but a
//! robot warming up still walks (thermal growth of the links, tens of µm
//! per kelvin on a metre of arm), and that walk inflates the scatter that
//! RP attributes to the robot's repeatability. This file makes it visible:
//!
//! - the run of one point is cut into consecutive windows of
//!   `window_cycles` cycles (a short tail of fewer than 2 cycles joins the
//!   previous window); each window gets its own barycentre, RP and, when
//!   the command is known, AP;
//! - d_barycenter = max_k ‖x̄_k − x̄_1‖ (equal to ISO's dAP vector change
//!   whether or not the command is known), dRP = max_k |RP_k − RP_1|, and
//!   dAP = max_k |AP_k − AP_1| when the command is known;
//! - a least-squares line through every attained coordinate against the
//!   cycle number: slope (mm or deg per cycle) and the change it predicts
//!   over the run, slope · (last cycle − first cycle). A slope whose
//!   change over the run is comparable to RP means the RP is drift, not
//!   scatter.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::accuracy::point_accuracy;
use super::repeatability::point_repeatability;
use super::{Attained, Iso9283Error};

/// Statistics of one window of consecutive cycles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriftWindow {
    /// First cycle in the window.
    pub first_cycle: u32,
    /// Last cycle in the window.
    pub last_cycle: u32,
    /// Barycentre of the window (mm).
    pub barycenter_mm: Vector3<f64>,
    /// RP of the window (mm).
    pub rp_mm: f64,
    /// AP of the window (mm), when the command is known.
    pub ap_mm: Option<f64>,
}

/// Drift of one point over its run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointDrift {
    /// The point's label.
    pub point: String,
    /// The windows, in cycle order.
    pub windows: Vec<DriftWindow>,
    /// max ‖x̄_k − x̄_1‖ over the windows (mm).
    pub d_barycenter_mm: f64,
    /// dRP = max |RP_k − RP_1| (mm).
    pub d_rp_mm: f64,
    /// dAP = max |AP_k − AP_1| (mm), when the command is known.
    pub d_ap_mm: Option<f64>,
    /// Least-squares slope of x, y, z against the cycle (mm per cycle).
    pub trend_mm_per_cycle: Vector3<f64>,
    /// Least-squares slope of a, b, c against the cycle (deg per cycle).
    pub trend_deg_per_cycle: Vector3<f64>,
    /// ‖trend‖ · (last − first cycle): the position change over the run (mm).
    pub trend_over_run_mm: f64,
}

/// The drift of one point. `commanded` (position mm, ZYX angles deg) adds
/// AP per window and dAP.
pub fn point_drift(
    point: &str,
    samples: &[Attained],
    window_cycles: usize,
    commanded: Option<(&Vector3<f64>, &Vector3<f64>)>,
) -> Result<PointDrift, Iso9283Error> {
    if window_cycles < 2 {
        return Err(Iso9283Error::BadParameter(format!(
            "drift window of {window_cycles} cycle(s); at least 2 are needed"
        )));
    }
    // Validates everything (count, finiteness, duplicates, angle spread).
    let whole = point_repeatability(point, samples)?;
    let mut ordered: Vec<usize> = (0..samples.len()).collect();
    ordered.sort_by_key(|&i| samples[i].cycle);

    let mut chunks: Vec<Vec<Attained>> = ordered
        .chunks(window_cycles)
        .map(|c| c.iter().map(|&i| samples[i]).collect())
        .collect();
    if chunks.len() > 1 && chunks.last().is_some_and(|c| c.len() < 2) {
        if let Some(tail) = chunks.pop() {
            if let Some(last) = chunks.last_mut() {
                last.extend(tail);
            }
        }
    }
    let mut windows = Vec::with_capacity(chunks.len());
    for chunk in &chunks {
        let r = point_repeatability(point, chunk)?;
        let ap_mm = match commanded {
            Some((p, abc)) => Some(point_accuracy(&r, p, abc)?.ap_mm),
            None => None,
        };
        windows.push(DriftWindow {
            first_cycle: chunk.first().map_or(0, |s| s.cycle),
            last_cycle: chunk.last().map_or(0, |s| s.cycle),
            barycenter_mm: r.barycenter_mm,
            rp_mm: r.rp_mm,
            ap_mm,
        });
    }
    let first = &windows[0];
    let d_barycenter_mm = windows
        .iter()
        .map(|w| (w.barycenter_mm - first.barycenter_mm).norm())
        .fold(0.0, f64::max);
    let d_rp_mm = windows
        .iter()
        .map(|w| (w.rp_mm - first.rp_mm).abs())
        .fold(0.0, f64::max);
    let d_ap_mm = first.ap_mm.map(|ap1| {
        windows
            .iter()
            .filter_map(|w| w.ap_mm)
            .map(|ap| (ap - ap1).abs())
            .fold(0.0, f64::max)
    });

    let cycles: Vec<f64> = whole
        .deviations
        .iter()
        .map(|d| f64::from(d.cycle))
        .collect();
    let slope = |values: &[f64]| least_squares_slope(&cycles, values);
    let mut trend_mm_per_cycle = Vector3::zeros();
    let mut trend_deg_per_cycle = Vector3::zeros();
    for k in 0..3 {
        let p: Vec<f64> = whole.deviations.iter().map(|d| d.position_mm[k]).collect();
        let a: Vec<f64> = whole.deviations.iter().map(|d| d.abc_deg[k]).collect();
        trend_mm_per_cycle[k] = slope(&p);
        trend_deg_per_cycle[k] = slope(&a);
    }
    let span = cycles.iter().copied().fold(f64::MIN, f64::max)
        - cycles.iter().copied().fold(f64::MAX, f64::min);
    Ok(PointDrift {
        point: point.to_string(),
        trend_over_run_mm: trend_mm_per_cycle.norm() * span,
        windows,
        d_barycenter_mm,
        d_rp_mm,
        d_ap_mm,
        trend_mm_per_cycle,
        trend_deg_per_cycle,
    })
}

/// Slope of the least-squares line y = α + β t (β = Σ(t−t̄)(y−ȳ) / Σ(t−t̄)²).
/// Cycles are distinct (checked upstream) and at least two, so the
/// denominator is positive.
fn least_squares_slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let t_mean = t.iter().sum::<f64>() / n;
    let y_mean = y.iter().sum::<f64>() / n;
    let (num, den) = t.iter().zip(y).fold((0.0, 0.0), |(num, den), (ti, yi)| {
        (
            num + (ti - t_mean) * (yi - y_mean),
            den + (ti - t_mean).powi(2),
        )
    });
    num / den
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear_walk(n: u32, slope_mm: f64) -> Vec<Attained> {
        (1..=n)
            .map(|j| Attained {
                cycle: j,
                // A ±1 µm zig-zag on top of a linear walk in x.
                position_mm: Vector3::new(
                    800.0 + slope_mm * f64::from(j),
                    if j % 2 == 0 { 1e-3 } else { -1e-3 },
                    600.0,
                ),
                abc_deg: Vector3::new(180.0, 0.0, 1e-4 * f64::from(j)),
            })
            .collect()
    }

    #[test]
    fn a_linear_walk_is_found_exactly() {
        // 30 cycles, 0.5 µm per cycle in x: the zig-zag is orthogonal to t
        // in y only, so the x slope is exact; windows of 10 cycles have
        // barycentres 10 cycles (5 µm) apart → d_barycenter = 10 µm.
        let s = linear_walk(30, 5e-4);
        let d = point_drift("P1", &s, 10, None).unwrap();
        assert_eq!(d.windows.len(), 3);
        assert!((d.trend_mm_per_cycle.x - 5e-4).abs() < 1e-12, "{d:?}");
        assert!((d.trend_deg_per_cycle.z - 1e-4).abs() < 1e-12, "{d:?}");
        // The ±1 µm zig-zag (−1 µm at odd cycles) is not quite orthogonal
        // to t: Σ(t−t̄)y = 15 · 1e-3, Σ(t−t̄)² = 30·899/12 = 2247.5, so its
        // y slope is 6.67e-6 mm/cycle, which adds ≈ 1.3e-6 mm to the norm.
        assert!((d.trend_over_run_mm - 29.0 * 5e-4).abs() < 2e-6, "{d:?}");
        assert!((d.d_barycenter_mm - 1e-2).abs() < 1e-9, "{d:?}");
        assert_eq!(d.d_ap_mm, None);
        // Windows see equal internal scatter, so RP does not drift.
        assert!(d.d_rp_mm < 1e-9, "{d:?}");
    }

    #[test]
    fn ap_drift_with_a_command_and_a_short_tail_is_merged() {
        let s = linear_walk(31, 1e-3);
        let c = (
            Vector3::new(800.0, 0.0, 600.0),
            Vector3::new(180.0, 0.0, 0.0),
        );
        let d = point_drift("P2", &s, 10, Some((&c.0, &c.1))).unwrap();
        // Cycle 31 alone would be a window of one: it joins cycles 21–30.
        assert_eq!(d.windows.len(), 3);
        assert_eq!(
            (d.windows[2].first_cycle, d.windows[2].last_cycle),
            (21, 31)
        );
        // AP of window 1 ≈ 5.5 µm (mean of 1..10 µm), window 3 ≈ 26 µm.
        let dap = d.d_ap_mm.unwrap();
        assert!((dap - (26e-3 - 5.5e-3)).abs() < 1e-6, "{d:?}");
    }

    #[test]
    fn bad_windows_and_samples_are_refused() {
        let s = linear_walk(10, 0.0);
        assert!(matches!(
            point_drift("P1", &s, 1, None),
            Err(Iso9283Error::BadParameter(_))
        ));
        assert!(matches!(
            point_drift("P1", &s[..1], 5, None),
            Err(Iso9283Error::TooFewCycles { n: 1, .. })
        ));
    }
}
