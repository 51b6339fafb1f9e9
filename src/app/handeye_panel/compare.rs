//! Step 4: every method on the captured stations, in a table, and the
//! seed's e_m against the number of stations (Fig. 13), computed in a job
//! by `workflows::handeye_capture::compare_methods`.

use std::sync::mpsc;

use super::{HandEyePanel, JobOutput};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::handeye::Method;
use crate::workflows::handeye_capture::compare_methods;
use crate::workflows::job::{Job, Progress};

pub use crate::workflows::handeye_capture::Comparison;

impl HandEyePanel {
    /// Starts the comparison job on the captured stations.
    pub fn start_compare(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let stations = self.stations();
        self.error = None;
        // The comparison streams nothing; the channel only completes the
        // job slot's type.
        let (_tx, rx) = mpsc::channel();
        let job = Job::spawn("Hand-eye method comparison", notify, move |ctx| {
            compare_methods(ctx, &stations).map(JobOutput::Compared)
        });
        self.progress = Progress::default();
        self.job = Some((job, rx));
    }

    pub(super) fn compare_ui(
        &mut self,
        ui: &mut egui::Ui,
        notify: impl Fn() + Send + Sync + 'static,
    ) {
        ui.heading("Compare methods");
        ui.horizontal(|ui| {
            let ready = self.captured.len() >= 3 && !self.is_busy();
            if ui
                .add_enabled(ready, egui::Button::new("Compare all methods"))
                .clicked()
            {
                self.start_compare(notify);
            }
            ui.label(format!(
                "{} captured stations; the convergence study scores the first k stations' X on all motions (seed Fig. 13)",
                self.captured.len()
            ));
        });
        let Some(c) = &self.comparison else {
            return;
        };
        methods_table_ui(ui, c);
        ui.add_space(6.0);
        ui.strong("e_m against the number of stations");
        convergence_plot_ui(ui, c);
    }
}

fn methods_table_ui(ui: &mut egui::Ui, c: &Comparison) {
    egui::Grid::new("handeye-compare")
        .num_columns(8)
        .striped(true)
        .show(ui, |ui| {
            for h in [
                "method",
                "X x, y, z (mm)",
                "X a, b, c (deg)",
                "Y x, y, z (mm)",
                "Y a, b, c (deg)",
                "e_m (eq. 19)",
                "RMS (µm)",
                "RMS (″)",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (m, r) in &c.methods {
                ui.label(m.name());
                match r {
                    Ok(s) => {
                        for (p, wt, wr) in
                            [(&s.flange_from_target, 8, 7), (&s.meas_from_base, 9, 8)]
                        {
                            let t = p.translation.vector;
                            let (a, b, cc) = euler_deg_from_rotation(&p.rotation);
                            // Fixed widths per column so that rows align.
                            ui.monospace(format!("{:wt$.4} {:wt$.4} {:wt$.4}", t.x, t.y, t.z));
                            ui.monospace(format!("{a:wr$.4} {b:wr$.4} {cc:wr$.4}"));
                        }
                        ui.monospace(format!("{:.5}", s.residual.e_m));
                        ui.monospace(format!("{:.1}", s.residual.rms_mm * 1000.0));
                        ui.monospace(format!("{:.2}", s.residual.rms_deg * 3600.0));
                    }
                    Err(e) => {
                        ui.colored_label(ui.visuals().error_fg_color, e.to_string());
                    }
                }
                ui.end_row();
            }
        });
}

fn convergence_plot_ui(ui: &mut egui::Ui, c: &Comparison) {
    let lines: Vec<(Method, Vec<[f64; 2]>)> = Method::ALL
        .iter()
        .map(|&m| {
            let pts = c
                .convergence
                .iter()
                .filter_map(|p| {
                    p.e_m
                        .iter()
                        .find(|(mm, _)| *mm == m)
                        .and_then(|(_, e)| *e)
                        .filter(|e| *e > 0.0)
                        .map(|e| [p.stations as f64, e.log10()])
                })
                .collect();
            (m, pts)
        })
        .collect();
    egui_plot::Plot::new("handeye-convergence")
        .height(300.0)
        .legend(egui_plot::Legend::default())
        .x_axis_label("stations used")
        .y_axis_label("e_m (log scale)")
        .y_axis_formatter(|mark, _| format!("{:.3}", 10f64.powf(mark.value)))
        .show(ui, |plot| {
            for (m, pts) in lines {
                plot.line(egui_plot::Line::new(m.name(), pts));
            }
        });
}
