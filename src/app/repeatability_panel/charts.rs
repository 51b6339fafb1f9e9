//! The Repeatability tab's results: the ISO 9283 table beside the
//! simulator's truth, scatter, RP and RPa/b/c bars, and the drift chart.

use egui::Color32;
use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints, Points};

use super::RepeatabilityPanel;
use crate::app::plot_style::{point_color, readable, title};
use crate::pipeline::iso9283::PointRepeatability;
use crate::project::Project;

impl RepeatabilityPanel {
    /// "Compare with": the project's other ISO 9283 runs, any one shown
    /// beside this one in the table and the RP bars.
    fn compare_ui(&mut self, ui: &mut egui::Ui, project: &Project) {
        let own = self.run(project).map(|r| r.id.clone());
        let others: Vec<(String, String)> = project
            .runs
            .iter()
            .filter(|r| Some(&r.id) != own.as_ref() && !r.samples.is_empty())
            .map(|r| {
                (
                    r.id.clone(),
                    format!("{}  {} ({})", r.id, r.name, r.started),
                )
            })
            .collect();
        if others.is_empty() {
            return;
        }
        let current = self.compare.as_ref().map(|(id, _)| id.clone());
        let mut chosen = current.clone();
        egui::ComboBox::new("repeatability-compare", "compare with")
            .selected_text(current.as_deref().unwrap_or("none"))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut chosen, None, "none");
                for (id, line) in &others {
                    ui.selectable_value(&mut chosen, Some(id.clone()), line);
                }
            });
        if chosen != current {
            if let Err(e) = self.compare_with(project, chosen.as_deref()) {
                self.error = Some(e);
            }
        }
    }

    pub(super) fn results_ui(&mut self, ui: &mut egui::Ui, project: &Project) {
        if self.outcome.is_none() {
            let n = self.run(project).map_or(0, |r| r.samples.len());
            if n > 0 {
                ui.label(format!("{n} poses measured so far"));
            } else {
                ui.label("Plan a test and run it; results appear here.");
            }
            return;
        }
        ui.heading("Results (ISO 9283)");
        if let Some(stored) = &self.stored {
            ui.label(egui::RichText::new(stored).strong());
        }
        self.compare_ui(ui, project);
        let Some(outcome) = &self.outcome else {
            return;
        };
        let report = &outcome.results.repeatability;
        let compared = self.compare.as_ref();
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
                if let Some((id, _)) = compared {
                    ui.strong(format!("RP {id} (µm)"));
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
                    if let Some((_, other)) = compared {
                        let rp = other
                            .repeatability
                            .points
                            .iter()
                            .find(|q| q.point == p.point);
                        ui.monospace(rp.map_or("-".into(), |q| format!("{:.1}", q.rp_mm * 1e3)));
                    }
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
                let color = point_color(self.selected_point);
                scatter_plot(ui, "scatter-xy", p, (0, 1), "x (µm)", "y (µm)", color);
                scatter_plot(ui, "scatter-xz", p, (0, 2), "x (µm)", "z (µm)", color);
            });
        }
        ui.horizontal(|ui| {
            let measured: Vec<Bar> = report
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0 - 0.2, p.rp_mm * 1e3).width(0.2))
                .collect();
            let reference: Vec<Bar> = outcome
                .reference
                .iter()
                .enumerate()
                .map(|(k, p)| Bar::new(k as f64 + 1.0, p.rp_mm * 1e3).width(0.2))
                .collect();
            let other: Vec<Bar> = compared.map_or(Vec::new(), |(_, o)| {
                o.repeatability
                    .points
                    .iter()
                    .enumerate()
                    .map(|(k, p)| Bar::new(k as f64 + 1.0 + 0.2, p.rp_mm * 1e3).width(0.2))
                    .collect()
            });
            // Headroom above the tallest bar keeps the legend off the bars.
            let tallest_um = report
                .points
                .iter()
                .map(|p| p.rp_mm * 1e3)
                .chain(outcome.reference.iter().map(|p| p.rp_mm * 1e3))
                .fold(0.0, f64::max);
            ui.vertical(|ui| {
                title(ui, "Position repeatability RP per point");
                readable(
                    Plot::new("rp-bars")
                        .width(360.0)
                        .height(220.0)
                        .legend(Legend::default())
                        .include_y(0.0)
                        .include_y(tallest_um * 1.45)
                        .allow_scroll(false),
                    "pose point",
                    "RP (µm)",
                )
                .show(ui, |plot| {
                    plot.bar_chart(
                        BarChart::new("measured RP", measured)
                            .color(Color32::from_rgb(90, 160, 255)),
                    );
                    plot.bar_chart(
                        BarChart::new("true RP", reference).color(Color32::from_rgb(250, 170, 60)),
                    );
                    if let Some((id, _)) = compared {
                        plot.bar_chart(
                            BarChart::new(format!("RP {id}"), other)
                                .color(Color32::from_rgb(170, 120, 230)),
                        );
                    }
                });
            });
            let colors = [
                Color32::from_rgb(230, 90, 90),
                Color32::from_rgb(90, 200, 120),
                Color32::from_rgb(120, 140, 255),
            ];
            let tallest_arcsec = report
                .points
                .iter()
                .flat_map(|p| (0..3).map(move |a| p.rp_abc_deg[a] * 3600.0))
                .fold(0.0, f64::max);
            ui.vertical(|ui| {
                title(ui, "Orientation repeatability RPa, RPb, RPc per point");
                readable(
                    Plot::new("rpabc-bars")
                        .width(360.0)
                        .height(220.0)
                        .legend(Legend::default())
                        .include_y(0.0)
                        .include_y(tallest_arcsec * 1.45)
                        .allow_scroll(false),
                    "pose point",
                    "RPa, RPb, RPc (″)",
                )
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
        });
        let farthest_um = report
            .points
            .iter()
            .flat_map(|p| p.deviations.iter().map(|d| d.l_mm * 1e3))
            .fold(0.0, f64::max);
        title(
            ui,
            "Distance of each attained position from its barycentre, in cycle order",
        );
        readable(
            Plot::new("drift")
                .height(220.0)
                .legend(Legend::default())
                .include_y(0.0)
                .include_y(farthest_um * 1.3)
                .allow_scroll(false),
            "cycle",
            "l (µm)",
        )
        .show(ui, |plot| {
            for (k, p) in report.points.iter().enumerate() {
                let series: PlotPoints = p
                    .deviations
                    .iter()
                    .map(|d| [d.cycle as f64, d.l_mm * 1e3])
                    .collect();
                plot.line(Line::new(p.point.clone(), series).color(point_color(k)));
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
    color: Color32,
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
    ui.vertical(|ui| {
        title(
            ui,
            format!(
                "{} attained positions about the barycentre, {}{} plane",
                p.point,
                &x[..1],
                &y[..1]
            ),
        );
        readable(
            Plot::new(id)
                .width(300.0)
                .height(260.0)
                .data_aspect(1.0)
                .legend(Legend::default())
                .allow_scroll(false),
            x,
            y,
        )
        .show(ui, |plot| {
            plot.points(
                Points::new(format!("{} attained", p.point), points)
                    .radius(2.5)
                    .color(color),
            );
            plot.line(
                Line::new(format!("RP = {rp_um:.1} µm"), circle).color(Color32::from_gray(160)),
            );
        });
    });
}
