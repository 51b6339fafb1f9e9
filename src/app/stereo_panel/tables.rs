//! The tables: the triangulated points (with the bias correction's size)
//! and the calibration view with 1σ per parameter.

use super::StereoPanel;
use crate::workflows::stereo_capture::{CorrectedPoint, StereoCapture};

impl StereoPanel {
    pub(super) fn calibration_ui(&mut self, ui: &mut egui::Ui) {
        let Some(capture) = &self.capture else {
            return;
        };
        ui.label(format!(
            "Each camera calibrated from the 5x5x5 grid (400 mm cube at 2 m, laser tracker σ 15 µm, \
             target σ {:.3} px): DLT + RQ, then Levenberg–Marquardt; ±1σ from the covariance at the optimum.",
            capture.settings.grid_sigma_px
        ));
        ui.add_space(4.0);
        ui.columns(capture.calibrations.len().max(1), |cols| {
            for (k, (ui, cal)) in cols.iter_mut().zip(&capture.calibrations).enumerate() {
                ui.strong(format!("Camera {k}"));
                ui.label(format!(
                    "RMS reprojection {:.4} px · {} points · {} iterations · condition {:.1e}",
                    cal.rms_px,
                    cal.views
                        .iter()
                        .map(|v| v.residuals_px.len())
                        .sum::<usize>(),
                    cal.iterations,
                    cal.condition_number
                ));
                let truth = capture.true_params.get(k);
                egui::Grid::new(("stereo-calibration", k))
                    .striped(true)
                    .num_columns(5)
                    .show(ui, |ui| {
                        ui.strong("parameter");
                        ui.strong("value ± 1σ");
                        ui.strong("truth (sim)");
                        ui.strong("1σ at corner");
                        ui.strong("");
                        ui.end_row();
                        for (j, p) in cal.parameters.iter().enumerate() {
                            ui.monospace(p.name);
                            let is_px = matches!(p.name, "fx" | "fy" | "cx" | "cy");
                            let text = if p.fixed {
                                format!("{:.6} (fixed)", p.value)
                            } else if is_px {
                                format!("{:.3} ± {:.3} px", p.value, p.std)
                            } else {
                                format!("{:+.6} ± {:.1e}", p.value, p.std)
                            };
                            ui.monospace(text);
                            ui.monospace(truth.map_or("–".into(), |t| {
                                if is_px {
                                    format!("{:.3} px", t[j])
                                } else {
                                    format!("{:+.6}", t[j])
                                }
                            }));
                            ui.monospace(format!("{:.3} px", p.effect_px));
                            if p.poorly_observed {
                                ui.colored_label(ui.visuals().warn_fg_color, "⚠ poorly observed");
                            } else {
                                ui.label("");
                            }
                            ui.end_row();
                        }
                    });
                for w in &cal.warnings {
                    ui.colored_label(ui.visuals().warn_fg_color, w);
                }
            }
        });
    }
}

/// The line above the points: the size of the bias correction.
pub(super) fn bias_summary(capture: &StereoCapture) -> String {
    let corrected: Vec<&CorrectedPoint> = capture
        .points
        .iter()
        .filter_map(|p| p.corrected.as_ref())
        .collect();
    let px = corrected
        .iter()
        .flat_map(|c| c.correction_px)
        .fold(0.0, f64::max);
    let um = corrected.iter().map(|c| c.shift_um).fold(0.0, f64::max);
    format!(
        "Perspective bias removed from {} of {} points (radius {} mm): ellipse centres moved up to {px:.4} px, points up to {um:.1} µm",
        corrected.len(),
        capture.points.len(),
        capture.target_radius_mm
    )
}

pub(super) fn points_table(ui: &mut egui::Ui, capture: &StereoCapture, corrected: bool) {
    let with_bias = corrected && capture.correction_error.is_none();
    // Two-line headers carry the units, so the columns stay as narrow as
    // their numbers.
    let mut headers = vec![
        "id",
        "X\n(mm)",
        "Y\n(mm)",
        "Z\n(mm)",
        "σ 3D\n(µm)",
        "|e| cam 0\n(px)",
        "|e| cam 1\n(px)",
        "RMS\n(px)",
        "Δ truth\n(µm)",
    ];
    if with_bias {
        headers.extend(["bias cam 0\n(px)", "bias cam 1\n(px)", "3D shift\n(µm)"]);
    }
    egui::Grid::new("stereo-points")
        .striped(true)
        .num_columns(headers.len())
        .show(ui, |ui| {
            for h in &headers {
                ui.strong(*h);
            }
            ui.end_row();
            for p in &capture.points {
                let fix = p.corrected.as_ref().filter(|_| with_bias);
                let t = p.shown(with_bias);
                ui.monospace(p.id.map_or("T?".to_string(), |id| format!("T{id}")));
                for v in [t.point_mm.x, t.point_mm.y, t.point_mm.z] {
                    ui.monospace(format!("{v:.3}"));
                }
                ui.monospace(p.sigma_um.map_or("–".into(), |s| format!("{s:.1}")));
                for e in &t.reprojection_errors_px {
                    ui.monospace(format!("{:.4}", e.norm()));
                }
                ui.monospace(format!("{:.4}", t.reproj_rms_px));
                let error = fix.map(|c| c.error_um).or(p.error_um);
                ui.monospace(error.map_or("–".into(), |e| format!("{e:.1}")));
                if with_bias {
                    match fix {
                        Some(c) => {
                            for b in c.correction_px {
                                ui.monospace(format!("{b:.4}"));
                            }
                            ui.monospace(format!("{:.1}", c.shift_um));
                        }
                        None => {
                            for _ in 0..3 {
                                ui.monospace("–");
                            }
                        }
                    }
                }
                ui.end_row();
            }
        });
    for (k, r) in capture.reports.iter().enumerate() {
        for w in &r.warnings {
            ui.colored_label(ui.visuals().warn_fg_color, format!("camera {k}: {w}"));
        }
    }
}
