//! Step 5: X and Y with their 1σ uncertainties, and the record "Accept"
//! puts into the project.

use nalgebra::Isometry3;

use super::{warn_color, warnings_ui, HandEyePanel};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::handeye::PoseUncertainty;
use crate::project::{CalibrationRecord, CalibrationResult, HandEyeResult, PoseResult, RecordKind};
use crate::workflows::handeye_capture::pose_error;

/// Today's UTC date (ISO 8601): the date part of the project's time stamp.
fn today_iso() -> String {
    crate::project::now_iso8601()[..10].to_string()
}

/// 1σ of a pose's translation in µm and rotation in arc-seconds.
fn sigma_um_arcsec(u: &PoseUncertainty) -> ([f64; 3], [f64; 3]) {
    (
        u.sigma_mm.map(|s| s * 1000.0),
        u.sigma_deg.map(|s| s * 3600.0),
    )
}

/// A pose and its 1σ as the record's typed result.
fn pose_result(p: &Isometry3<f64>, u: Option<&PoseUncertainty>) -> PoseResult {
    let q = p.rotation.quaternion();
    PoseResult {
        translation_mm: p.translation.vector.into(),
        quaternion_wxyz: [q.w, q.i, q.j, q.k],
        sigma_mm: u.map(|u| u.sigma_mm),
        sigma_deg: u.map(|u| u.sigma_deg),
    }
}

/// The record lines of one pose and its 1σ.
fn pose_lines(
    name: &str,
    p: &Isometry3<f64>,
    u: Option<&PoseUncertainty>,
) -> Vec<(String, String)> {
    let t = p.translation.vector;
    let (a, b, c) = euler_deg_from_rotation(&p.rotation);
    let mut v = vec![(
        format!("{name} x, y, z (mm) / a, b, c (deg)"),
        format!(
            "{:.4}, {:.4}, {:.4} / {:.5}, {:.5}, {:.5}",
            t.x, t.y, t.z, a, b, c
        ),
    )];
    if let Some(u) = u {
        v.push((
            format!("{name} 1σ (mm) / (deg)"),
            format!(
                "{:.5}, {:.5}, {:.5} / {:.6}, {:.6}, {:.6}",
                u.sigma_mm[0],
                u.sigma_mm[1],
                u.sigma_mm[2],
                u.sigma_deg[0],
                u.sigma_deg[1],
                u.sigma_deg[2]
            ),
        ));
    }
    v
}

impl HandEyePanel {
    /// What "Accept" does: hands the record to the workbench, which adds
    /// it to the project on its next frame ([`Self::take_accepted`]).
    pub fn accept(&mut self) {
        self.accepted = self.record();
        self.accepted_name = self.accepted.as_ref().map(|r| r.name.clone());
    }

    /// The record "Accept" adds to the project.
    pub fn record(&self) -> Option<CalibrationRecord> {
        let s = self.solution.as_ref()?;
        let settings = vec![
            ("robot".to_string(), self.robot_name()),
            (
                "measuring system".to_string(),
                self.measuring.name().to_string(),
            ),
            ("tool".to_string(), self.tool.name().to_string()),
            ("method".to_string(), s.method.name().to_string()),
            ("stations".to_string(), s.stations.len().to_string()),
        ];
        let mut summary = settings.clone();
        if !self.skipped.is_empty() {
            let rows: Vec<String> = self.skipped.iter().map(|k| k.row.to_string()).collect();
            summary.push(("skipped stations".to_string(), rows.join(", ")));
        }
        let u = s.uncertainty.as_ref();
        summary.extend(pose_lines(
            "X flange_from_target",
            &s.flange_from_target,
            u.map(|u| &u.flange_from_target),
        ));
        summary.extend(pose_lines(
            "Y meas_from_base",
            &s.meas_from_base,
            u.map(|u| &u.meas_from_base),
        ));
        summary.push((
            "residual".to_string(),
            format!(
                "e_m {:.5}, RMS {:.4} mm, {:.5} deg",
                s.residual.e_m, s.residual.rms_mm, s.residual.rms_deg
            ),
        ));
        for w in &s.warnings {
            summary.push(("warning".to_string(), w.to_string()));
        }
        let result = HandEyeResult {
            method: s.method.name().to_string(),
            stations: s.stations.len(),
            flange_from_target: pose_result(
                &s.flange_from_target,
                u.map(|u| &u.flange_from_target),
            ),
            meas_from_base: pose_result(&s.meas_from_base, u.map(|u| &u.meas_from_base)),
            e_m: s.residual.e_m,
            rms_mm: s.residual.rms_mm,
            rms_deg: s.residual.rms_deg,
        };
        Some(CalibrationRecord {
            id: String::new(),
            name: "hand-eye".to_string(),
            kind: RecordKind::HandEyeCalibration,
            date: today_iso(),
            settings,
            result: Some(CalibrationResult::HandEye(result)),
            summary,
            notes: String::new(),
        })
    }

    pub(super) fn accept_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Accept X and Y");
        let Some(s) = &self.solution else {
            ui.label("Capture stations first (step 3).");
            return;
        };
        ui.label(format!(
            "{} on {} stations, {} → {}, tool {}",
            s.method.name(),
            s.stations.len(),
            self.robot_name(),
            self.measuring.name(),
            self.tool.name()
        ));
        warnings_ui(ui, &s.warnings);
        let u = s.uncertainty.as_ref();
        for (title, p, pu) in [
            (
                "X = flange_from_target (in the flange frame)",
                &s.flange_from_target,
                u.map(|u| &u.flange_from_target),
            ),
            (
                "Y = meas_from_base (in the measuring frame)",
                &s.meas_from_base,
                u.map(|u| &u.meas_from_base),
            ),
        ] {
            ui.add_space(6.0);
            ui.strong(title);
            pose_grid_ui(ui, title, p, pu);
        }
        if u.is_none() {
            ui.colored_label(
                warn_color(ui),
                "No uncertainty: the refined covariance is unavailable.",
            );
        }
        ui.label("1σ from the scatter of the station residuals; the robot's systematic (kinematic) errors are not in it.");
        if let Some((x, y)) = &self.truth {
            let (xt, xr) = pose_error(&s.flange_from_target, x);
            let (yt, yr) = pose_error(&s.meas_from_base, y);
            ui.label(format!(
                "Virtual rig check (the truth is known here): X off by {:.1} µm, {:.1}″; Y off by {:.1} µm, {:.1}″",
                xt * 1000.0,
                xr * 3600.0,
                yt * 1000.0,
                yr * 3600.0
            ));
        }
        ui.add_space(8.0);
        ui.horizontal(|ui| {
            if ui.button("Accept into project").clicked() {
                self.accept();
            }
            if self.accepted_name.is_some() {
                ui.label("accepted: added to the project's calibrations (Project tab)");
            }
        });
    }
}

fn pose_grid_ui(ui: &mut egui::Ui, id: &str, p: &Isometry3<f64>, pu: Option<&PoseUncertainty>) {
    let t = p.translation.vector;
    let (a, b, c) = euler_deg_from_rotation(&p.rotation);
    let sig = pu.map(sigma_um_arcsec);
    egui::Grid::new(id)
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            for h in ["", "value", "1σ", ""] {
                ui.strong(h);
            }
            ui.end_row();
            for (k, name) in ["x", "y", "z"].iter().enumerate() {
                ui.label(format!("{name} (mm)"));
                ui.monospace(format!("{:.4}", t[k]));
                ui.monospace(sig.map_or("—".into(), |s| format!("± {:.1} µm", s.0[k])));
                ui.label("");
                ui.end_row();
            }
            for (k, (name, v)) in [("a", a), ("b", b), ("c", c)].iter().enumerate() {
                ui.label(format!("{name} (deg)"));
                ui.monospace(format!("{v:.5}"));
                ui.monospace(sig.map_or("—".into(), |s| format!("± {:.2}″", s.1[k])));
                ui.label(format!("σ of the rotation about {}", ["x", "y", "z"][k]));
                ui.end_row();
            }
        });
}
