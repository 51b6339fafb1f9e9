//! Snapshots of the "Laser cross rig" panel (feature `snapshots`): after
//! the first capture (reference + one pose) and after five streamed poses
//! of the virtual robot. `UPDATE_SNAPSHOTS=1` rewrites the references;
//! `POSELAB_SCREENSHOTS=1` also writes `screenshots/`.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use poselab::app::lasercross_panel::LaserCrossPanel;

use crate::common::{snapshot, with_fonts};

#[test]
fn lasercross_panel_measures_and_streams() {
    let mut panel = LaserCrossPanel::default();
    // The timing varies from run to run; the snapshot must not.
    panel.timing_visible = false;
    panel.start_capture(|| {});
    panel.finish_jobs_blocking();
    assert!(panel.error.is_none(), "{:?}", panel.error);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, p: &mut LaserCrossPanel| p.ui(ui), panel);
    h.run();
    {
        let s = h.state().latest.clone().expect("a sample");
        let d = &s.measurement.deviation;
        // The readout shows the pipeline's numbers.
        h.get_by_label(&format!("{:+10.3} µm", d.translation_mm[0] * 1e3));
        h.get_by_label(&format!("±{:.3}″", d.rotation_sigma_deg[2] * 3600.0));
        for k in 0..3 {
            let e_um = (d.translation_mm[k] - s.true_translation_mm[k]) * 1e3;
            let e_as = (d.rotation_deg[k] - s.true_rotation_deg[k]) * 3600.0;
            assert!(e_um.abs() < 1.0 && e_as.abs() < 1.0, "{e_um} µm, {e_as}″");
        }
    }
    snapshot(&mut h, "lasercross_initial");

    h.state_mut().stream_blocking(5);
    h.run();
    assert_eq!(h.state().history.len(), 6);
    assert!(!h.state().is_busy());
    let s = h.state().latest.clone().expect("a sample");
    h.get_by_label(&format!(
        "{:+.3} µm",
        s.measurement.deviation.redundancy[0].difference_mm * 1e3
    ));
    snapshot(&mut h, "lasercross_streamed");
}

#[test]
fn lasercross_panel_calibrates_the_screens_from_dot_grids() {
    let mut panel = LaserCrossPanel::default();
    panel.timing_visible = false;
    panel.start_capture(|| {});
    panel.finish_jobs_blocking();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 960.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, p: &mut LaserCrossPanel| p.ui(ui), panel);
    h.run();
    let before = h.state().latest.clone().expect("a sample");
    let history_before = h.state().history.len();
    h.get_by_label("Calibrate screens").click();
    // A running job repaints on every progress report, so the frames
    // do not settle while it runs: step a fixed number instead.
    h.run_steps(2);
    h.state_mut().finish_calibration_blocking();
    h.run();
    let p = h.state();
    assert!(p.error.is_none(), "{:?}", p.error);
    let screens = p.screens_calibrated.clone().expect("calibrated screens");
    for s in &screens {
        let c = &s.result.calibration;
        // Point-line on 20 px dots at noise 2: ~0.25 µm per axis.
        assert!(c.rms_um < 0.6, "RMS {} µm", c.rms_um);
        assert!(c.dots > 450, "{} dots", c.dots);
        // The believed map was the uncalibrated one; the fitted map is
        // within a few tenths of a µm of the truth.
        assert!(
            s.before_um > 10.0 && s.after_um < 1.0,
            "{} -> {} µm",
            s.before_um,
            s.after_um
        );
    }
    // The calibrated rig measures the same pose again; the history keeps
    // the samples before the calibration, marked where it changed.
    let after = p.latest.clone().expect("a sample");
    assert_eq!(after.index, before.index);
    assert_eq!(p.history.len(), history_before + 1);
    assert_eq!(p.calibration_marks, [before.index as f64]);
    let d = &after.measurement.deviation;
    for k in 0..3 {
        let e_um = (d.translation_mm[k] - after.true_translation_mm[k]) * 1e3;
        let e_as = (d.rotation_deg[k] - after.true_rotation_deg[k]) * 3600.0;
        assert!(e_um.abs() < 1.0 && e_as.abs() < 1.0, "{e_um} µm, {e_as}″");
    }
    let r = &screens[1].result;
    h.get_by_label(&format!(
        "dot grid: {} dots used ({} partial, {} off the lattice), RMS {:.3} µm; residuals ×{}",
        r.calibration.dots,
        r.partial,
        r.off_lattice,
        r.calibration.rms_um,
        screens[1].residual_scale
    ));
    snapshot(&mut h, "lasercross_calibrated");
}
