//! The live 6-DoF readout: deviation, 1σ, truth and error, the seed's
//! redundancy residuals, the per-screen residuals and the timing.

use super::LaserCrossPanel;
use crate::pipeline::lasercross::ScreenId;

impl LaserCrossPanel {
    pub(super) fn readout(&self, ui: &mut egui::Ui) {
        let Some(s) = &self.latest else {
            ui.label("No measurement yet.");
            return;
        };
        let d = &s.measurement.deviation;
        ui.strong(format!(
            "6-DoF deviation of pose {} from the reference (1σ)",
            s.index
        ));
        egui::Grid::new("lasercross-readout")
            .num_columns(5)
            .striped(true)
            .show(ui, |ui| {
                for h in ["", "measured", "±1σ", "true (virtual rig)", "error"] {
                    ui.strong(h);
                }
                ui.end_row();
                for k in 0..3 {
                    let name = ["Δx", "Δy", "Δz"][k];
                    let m = d.translation_mm[k] * 1e3;
                    let t = s.true_translation_mm[k] * 1e3;
                    ui.label(name);
                    ui.monospace(format!("{m:+10.3} µm"));
                    ui.monospace(format!("±{:.3} µm", d.translation_sigma_mm[k] * 1e3));
                    ui.monospace(format!("{t:+10.3} µm"));
                    ui.monospace(format!("{:+.3} µm", m - t));
                    ui.end_row();
                }
                for k in 0..3 {
                    let name = ["Δα (about X)", "Δθ (about Y)", "Δγ (about Z)"][k];
                    let m = d.rotation_deg[k] * 3600.0;
                    let t = s.true_rotation_deg[k] * 3600.0;
                    ui.label(name);
                    ui.monospace(format!("{m:+10.3}″"));
                    ui.monospace(format!("±{:.3}″", d.rotation_sigma_deg[k] * 3600.0));
                    ui.monospace(format!("{t:+10.3}″"));
                    ui.monospace(format!("{:+.3}″", m - t));
                    ui.end_row();
                }
            });
        ui.add_space(4.0);
        ui.strong("Redundancy residuals (seed's two estimates of each translation)");
        egui::Grid::new("lasercross-redundancy")
            .num_columns(4)
            .show(ui, |ui| {
                for (k, r) in d.redundancy.iter().enumerate() {
                    ui.label(["x", "y", "z"][k]);
                    ui.monospace(format!(
                        "{} − {}",
                        screen_letter(r.screens[0]),
                        screen_letter(r.screens[1])
                    ));
                    ui.monospace(format!("{:+.3} µm", r.difference_mm * 1e3));
                    ui.monospace(format!(
                        "({:+.3} / {:+.3} µm)",
                        r.estimates_mm[0] * 1e3,
                        r.estimates_mm[1] * 1e3
                    ));
                    ui.end_row();
                }
            });
        ui.label(format!(
            "Largest residual per screen k, p, q: reference {}, current {} (σ; the virtual rig's uncompensated systematic errors); condition number {:.2e}",
            sigmas(&d.reference_residual_sigma),
            sigmas(&d.current_residual_sigma),
            d.condition_number
        ));
        if self.timing_visible {
            let t = &s.measurement.timing;
            ui.label(format!(
                "Timing per pose: crosses {:.1} + {:.1} + {:.1} ms, screen mapping {:.3} ms, inverse {:.3} ms, total {:.1} ms",
                t.find_current_ms[0],
                t.find_current_ms[1],
                t.find_current_ms[2],
                t.screen_map_ms,
                t.inverse_ms,
                t.per_pose_ms()
            ));
        }
    }
}

fn screen_letter(id: ScreenId) -> &'static str {
    match id {
        ScreenId::K => "k",
        ScreenId::P => "p",
        ScreenId::Q => "q",
    }
}

fn sigmas(v: &[f64; 3]) -> String {
    format!("{:.1}/{:.1}/{:.1}", v[0], v[1], v[2])
}
