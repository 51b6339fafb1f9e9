//! Step 2: the station plan and its diagnostics before anything moves —
//! the pipeline's motion checks on the planned poses, and which planned
//! stations the nominal robot cannot reach or the measuring system would
//! not see.

use super::{warnings_ui, HandEyePanel, SkippedStation};
use crate::pipeline::handeye::{prepare, HandEyeOptions, MotionDiagnostics, Warning};

/// What the plan step shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCheck {
    /// The motion diagnostics of the planned stations.
    pub diagnostics: MotionDiagnostics,
    /// The pipeline's warnings on them.
    pub warnings: Vec<Warning>,
    /// Planned stations foreseen to be skipped (unreachable, not seen).
    pub foreseen_skips: Vec<SkippedStation>,
    /// The fewest targets the stereo system would see at a usable
    /// station, and the tool's target count (`None` for the tracker).
    pub fewest_visible: Option<(usize, usize)>,
}

impl HandEyePanel {
    /// Re-checks the plan when a choice changed (a few milliseconds: the
    /// planned poses, one nominal IK and one visibility test per station,
    /// and the pre-solve diagnostics).
    fn refresh_plan(&mut self) {
        let key = (
            self.robot,
            self.measuring,
            self.tool,
            self.count,
            self.spread_deg.to_bits(),
            self.seed,
        );
        if self.plan_key == Some(key) {
            return;
        }
        self.plan_key = Some(key);
        let plan = self.capture_plan();
        let check = self
            .cell()
            .and_then(|cell| Ok((cell.plan(&plan)?, cell)))
            .map_err(|e| e.to_string())
            .and_then(|(planned, cell)| {
                let mut stations = Vec::with_capacity(planned.len());
                let mut foreseen_skips = Vec::new();
                let mut fewest: Option<usize> = None;
                for p in &planned {
                    match cell.check(p) {
                        Ok(visible) => {
                            if let Some(n) = visible {
                                fewest = Some(fewest.map_or(n, |f| f.min(n)));
                            }
                            stations.push(p.as_station());
                        }
                        Err(reason) => foreseen_skips.push(SkippedStation { row: p.row, reason }),
                    }
                }
                prepare(&stations, &HandEyeOptions::default())
                    .map(|p| PlanCheck {
                        diagnostics: p.diagnostics,
                        warnings: p.warnings,
                        foreseen_skips,
                        fewest_visible: fewest.zip(cell.tool_targets()),
                    })
                    .map_err(|e| e.to_string())
            });
        self.plan_check = Some(check);
    }

    pub(super) fn plan_ui(&mut self, ui: &mut egui::Ui) {
        self.refresh_plan();
        ui.heading("Station plan");
        ui.label("Each station puts the target at a random position inside the measurement volume with a, b, c uniform in ±spread about the orientation that faces the measuring system (seed 001 §4.1); the robot is commanded to the flange pose that gives it.");
        ui.add(egui::Slider::new(&mut self.count, 3..=120).text("stations"));
        ui.add(
            egui::Slider::new(&mut self.spread_deg, 0.0..=30.0).text("orientation spread ± (deg)"),
        );
        ui.add(
            egui::Slider::new(&mut self.resolve_every, 1..=10).text("re-solve every n stations"),
        );
        ui.add_space(6.0);
        ui.strong("Diagnostics of the planned set (before solving)");
        match &self.plan_check {
            Some(Ok(check)) => {
                let d = &check.diagnostics;
                egui::Grid::new("handeye-plan-diag")
                    .num_columns(2)
                    .striped(true)
                    .show(ui, |ui| {
                        for (k, v) in [
                            (
                                "stations expected usable",
                                format!(
                                    "{} of {}",
                                    self.count - check.foreseen_skips.len(),
                                    self.count
                                ),
                            ),
                            (
                                "fewest targets seen at a station",
                                check
                                    .fewest_visible
                                    .map_or("— (6-DoF probe)".into(), |(n, of)| {
                                        format!("{n} of {of}")
                                    }),
                            ),
                            ("relative motions", d.motions.to_string()),
                            (
                                "rotation axis spread",
                                format!("{:.2}° (warned below 5°)", d.axis_spread_deg),
                            ),
                            (
                                "median rotation between stations",
                                format!("{:.2}° (warned below 5°)", d.median_rotation_deg),
                            ),
                        ] {
                            ui.label(k);
                            ui.label(v);
                            ui.end_row();
                        }
                    });
                if !check.foreseen_skips.is_empty() {
                    let color = super::warn_color(ui);
                    ui.colored_label(
                        color,
                        format!(
                            "{} planned station(s) will be skipped:",
                            check.foreseen_skips.len()
                        ),
                    );
                    for s in &check.foreseen_skips {
                        ui.colored_label(color, format!("• station {}: {}", s.row, s.reason));
                    }
                }
                warnings_ui(ui, &check.warnings);
                // The planned motions are exact, so the screw-congruence
                // checks (|θA − θB|, |dA − dB|) only mean something on the
                // captured data.
                ui.label("Screw congruence of robot and measured motions is checked on the captured stations (step 3).");
                if check.warnings.is_empty() && check.foreseen_skips.is_empty() {
                    ui.label("No warnings: every station is reachable and seen, and the plan determines X and Y.");
                }
            }
            Some(Err(e)) => {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("This plan cannot determine X: {e}"),
                );
            }
            None => {}
        }
    }
}
