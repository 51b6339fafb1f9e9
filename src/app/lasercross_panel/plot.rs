//! The rolling plot of the six deviation components.

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, VLine};

use super::{LaserCrossPanel, Sample};
use crate::app::plot_style::{readable, title};

impl LaserCrossPanel {
    pub(super) fn plots(&self, ui: &mut egui::Ui) {
        let height = ((ui.available_height() - 40.0) / 2.0).max(100.0);
        let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<[f64; 2]> {
            self.history
                .iter()
                .map(|s| [s.index as f64, f(s)])
                .collect()
        };
        let colors = [
            Color32::from_rgb(230, 90, 80),
            Color32::from_rgb(90, 200, 110),
            Color32::from_rgb(90, 150, 240),
        ];
        title(ui, "Translation deviation from the reference pose");
        readable(
            Plot::new("lasercross-translation")
                .height(height)
                .legend(Legend::default()),
            "pose",
            "Δx, Δy, Δz (µm)",
        )
        .show(ui, |p| {
            for k in 0..3 {
                let name = ["Δx", "Δy", "Δz"][k];
                let pts = series(&|s| s.measurement.deviation.translation_mm[k] * 1e3);
                // Markers too: a single sample draws no line.
                p.points(
                    Points::new(name, PlotPoints::from(pts.clone()))
                        .radius(2.5)
                        .color(colors[k]),
                );
                p.line(Line::new(name, PlotPoints::from(pts)).color(colors[k]));
            }
            for &x in &self.calibration_marks {
                p.vline(VLine::new("screens calibrated", x).color(Color32::GRAY));
            }
        });
        title(ui, "Rotation deviation from the reference pose");
        readable(
            Plot::new("lasercross-rotation")
                .height(height)
                .legend(Legend::default()),
            "pose",
            "Δα, Δθ, Δγ (″)",
        )
        .show(ui, |p| {
            for k in 0..3 {
                let name = ["Δα", "Δθ", "Δγ"][k];
                let pts = series(&|s| s.measurement.deviation.rotation_deg[k] * 3600.0);
                p.points(
                    Points::new(name, PlotPoints::from(pts.clone()))
                        .radius(2.5)
                        .color(colors[k]),
                );
                p.line(Line::new(name, PlotPoints::from(pts)).color(colors[k]));
            }
            for &x in &self.calibration_marks {
                p.vline(VLine::new("screens calibrated", x).color(Color32::GRAY));
            }
        });
    }
}
