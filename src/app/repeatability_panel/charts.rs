//! The Repeatability tab's results: the ISO 9283 table beside the
//! simulator's truth, scatter, RP and RPa/b/c bars, and the drift chart.

use egui::Color32;
use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints, Points};

use super::RepeatabilityPanel;
use crate::pipeline::iso9283::PointRepeatability;
use crate::project::Project;

impl RepeatabilityPanel {
    pub(super) fn results_ui(&mut self, ui: &mut egui::Ui, project: &Project) {
        let Some(outcome) = &self.outcome else {
            let n = self.run(project).map_or(0, |r| r.samples.len());
            if n > 0 {
                ui.label(format!("{n} poses measured so far"));
            } else {
                ui.label("Plan a test and run it; results appear here.");
            }
            return;
        };
        let report = &outcome.results.repeatability;
        ui.heading("Results (ISO 9283)");
        egui::Grid::new("repeatability-results")
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "Point",
                    "n",
                    "RP (µm)",
                    "ref RP (µm)",
                    "RPa (″)",
                    "RPb (″)",
                    "RPc (″)",
                    "ref RPa/b/c (″)",
                    "AP (mm)",
                    "drift (µm)",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (k, p) in report.points.iter().enumerate() {
                    let r = outcome.reference.get(k);
                    ui.monospace(&p.point);
                    ui.monospace(p.n.to_string());
                    ui.monospace(format!("{:.1}", p.rp_mm * 1e3));
                    ui.monospace(r.map_or("-".into(), |r| format!("{:.1}", r.rp_mm * 1e3)));
                    for axis in 0..3 {
                        ui.monospace(format!("{:.2}", p.rp_abc_deg[axis] * 3600.0));
                    }
                    ui.monospace(r.map_or("-".into(), |r| {
                        format!(
                            "{:.2} {:.2} {:.2}",
                            r.rp_abc_deg.x * 3600.0,
                            r.rp_abc_deg.y * 3600.0,
                            r.rp_abc_deg.z * 3600.0
                        )
                    }));
                    ui.monospace(
                        outcome
                            .results
                            .accuracy
                            .get(k)
                            .map_or("-".into(), |a| format!("{:.4}", a.ap_mm)),
                    );
                    ui.monospace(
                        outcome
                            .results
                            .drift
                            .get(k)
                            .map_or("-".into(), |d| format!("{:.1}", d.trend_over_run_mm * 1e3)),
                    );
                    ui.end_row();
                }
            });
        ui.label(format!("RP max {:.1} µm", report.rp_max_mm * 1e3));
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Scatter of");
            for (k, p) in report.points.iter().enumerate() {
                ui.selectable_value(&mut self.selected_point, k, &p.point);
            }
        });
        if let Some(p) = report.points.get(self.selected_point) {
            ui.horizontal(|ui| {
                scatter_plot(ui, "scatter-xy", p, (0, 1), "x (µm)", "y (µm)");
                scatter_plot(ui, "scatter-xz", p, (0, 2), "x (µm)", "z (µm)");
            });
        }
        ui.horizontal(|ui| {
            let measured: Vec<Bar> = report
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0 - 0.18, p.rp_mm * 1e3).width(0.34))
                .collect();
            let reference: Vec<Bar> = outcome
                .reference
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0 + 0.18, p.rp_mm * 1e3).width(0.34))
                .collect();
            Plot::new("rp-bars")
                .width(360.0)
                .height(220.0)
                .legend(Legend::default())
                .x_axis_label("point")
                .y_axis_label("RP (µm)")
                .allow_scroll(false)
                .show(ui, |plot| {
                    plot.bar_chart(
                        BarChart::new("measured RP", measured)
                            .color(Color32::from_rgb(90, 160, 255)),
                    );
                    plot.bar_chart(
                        BarChart::new("true RP", reference).color(Color32::from_rgb(250, 170, 60)),
                    );
                });
            let colors = [
                Color32::from_rgb(230, 90, 90),
                Color32::from_rgb(90, 200, 120),
                Color32::from_rgb(120, 140, 255),
            ];
            Plot::new("rpabc-bars")
                .width(360.0)
                .height(220.0)
                .legend(Legend::default())
                .x_axis_label("point")
                .y_axis_label("RPa, RPb, RPc (″)")
                .allow_scroll(false)
                .show(ui, |plot| {
                    for (axis, name) in ["RPa", "RPb", "RPc"].into_iter().enumerate() {
                        let bars: Vec<Bar> = report
                            .points
                            .iter()
                            .enumerate()
                            .map(|(k, p)| {
                                Bar::new(
                                    k as f64 + 1.0 + (axis as f64 - 1.0) * 0.25,
                                    p.rp_abc_deg[axis] * 3600.0,
                                )
                                .width(0.22)
                            })
                            .collect();
                        plot.bar_chart(BarChart::new(name, bars).color(colors[axis]));
                    }
                });
        });
        Plot::new("drift")
            .height(200.0)
            .legend(Legend::default())
            .x_axis_label("cycle")
            .y_axis_label("l (µm)")
            .allow_scroll(false)
            .show(ui, |plot| {
                for p in &report.points {
                    let series: PlotPoints = p
                        .deviations
                        .iter()
                        .map(|d| [d.cycle as f64, d.l_mm * 1e3])
                        .collect();
                    plot.line(Line::new(p.point.clone(), series));
                }
            });
    }
}

/// Attained positions around the barycentre in one projection (µm) with
/// the RP circle.
fn scatter_plot(
    ui: &mut egui::Ui,
    id: &str,
    p: &PointRepeatability,
    axes: (usize, usize),
    x: &str,
    y: &str,
) {
    let points: PlotPoints = p
        .deviations
        .iter()
        .map(|d| [d.position_mm[axes.0] * 1e3, d.position_mm[axes.1] * 1e3])
        .collect();
    let rp_um = p.rp_mm * 1e3;
    let circle: PlotPoints = (0..=120)
        .map(|i| {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            [rp_um * t.cos(), rp_um * t.sin()]
        })
        .collect();
    Plot::new(id)
        .width(300.0)
        .height(260.0)
        .data_aspect(1.0)
        .legend(Legend::default())
        .x_axis_label(x)
        .y_axis_label(y)
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.points(Points::new(format!("{} attained", p.point), points).radius(2.5));
            plot.line(Line::new(format!("RP = {rp_um:.1} µm"), circle));
        });
}
