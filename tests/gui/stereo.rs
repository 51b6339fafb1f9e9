//! Snapshots of the Stereo panel (feature `snapshots`): the virtual IR
//! stereo system's two frames with located targets and ids, the
//! triangulated points in top/side views with reprojection errors and the
//! perspective-bias correction per point, and the calibration result with
//! 1σ per parameter. `UPDATE_SNAPSHOTS=1` rewrites
//! the references; `POSELAB_SCREENSHOTS=1` also writes `screenshots/`.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use poselab::app::stereo_panel::{StereoPanel, StereoView};
use poselab::app::tabs::Tab;
use poselab::workflows::job::JobContext;
use poselab::workflows::stereo_capture::run_capture;

use crate::common::{snapshot, with_fonts};

/// The panel after its first frame started the capture and the capture
/// finished.
fn captured_panel() -> Harness<'static, StereoPanel> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, p: &mut StereoPanel| p.ui(ui), StereoPanel::default());
    h.step();
    assert!(h.state().is_running(), "the first open starts a capture");
    h.state_mut().finish_jobs_blocking();
    h.run();
    h
}

#[test]
fn images_and_triangulated_points() {
    assert!(Tab::ALL.contains(&Tab::Stereo));
    assert_eq!(Tab::Stereo.title(), "Stereo");
    let mut h = captured_panel();
    let capture = h.state().capture.clone().expect("capture finished");
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    assert_eq!(capture.reports.len(), 2);
    for r in &capture.reports {
        assert_eq!(r.targets.len(), 12, "{:?}", r.warnings);
        assert!(r.warnings.is_empty());
    }
    assert_eq!(capture.points.len(), 12, "every target matched");
    for (n, p) in capture.points.iter().enumerate() {
        assert_eq!(p.id, Some(n + 1), "ids follow the layout");
        let t = &p.triangulated;
        assert!(t.reproj_rms_px < 0.1, "T{}: {} px", n + 1, t.reproj_rms_px);
        // ~0.03 px localisation at 2 m with an 800 mm baseline: tens of µm,
        // plus the calibration's error and the ~0.01 px perspective bias.
        let e = p.error_um.unwrap();
        assert!(e < 150.0, "T{}: {e} µm from truth", n + 1);
        // The bias correction: a few thousandths of a pixel for 12 mm
        // targets tilted ≤ 35° at 2 m (`ellipse_bias` tests), a few µm in
        // 3D; far below the ~30 µm localisation noise.
        let c = p
            .corrected
            .as_ref()
            .expect("every identified point is corrected");
        for b in c.correction_px {
            assert!(b > 1e-4 && b < 0.05, "T{}: correction {b} px", n + 1);
        }
        assert!(c.shift_um > 0.01 && c.shift_um < 30.0, "T{}: {c:?}", n + 1);
        assert!(c.error_um < 150.0, "T{}: {c:?}", n + 1);
        // What the table shows is the pipeline's number: the corrected
        // triangulation and its correction, by default.
        let shown = &c.triangulated;
        for text in [
            format!("{:.3}", shown.point_mm.z),
            format!("{:.4}", shown.reproj_rms_px),
            format!("{:.4}", c.correction_px[1]),
            format!("{:.1}", c.shift_um),
        ] {
            assert!(h.query_all_by_label(&text).next().is_some(), "{text}");
        }
    }
    h.get_by_label("12 of 12 targets triangulated · located 12/12 (cameras 0/1) · point-line");
    let largest = capture
        .points
        .iter()
        .filter_map(|p| p.corrected.as_ref())
        .flat_map(|c| c.correction_px)
        .fold(0.0, f64::max);
    let moved = capture
        .points
        .iter()
        .filter_map(|p| p.corrected.as_ref())
        .map(|c| c.shift_um)
        .fold(0.0, f64::max);
    h.get_by_label(&format!(
        "Perspective bias removed from 12 of 12 points (radius 6 mm): ellipse centres moved up to {largest:.4} px, points up to {moved:.1} µm"
    ));
    h.get_by_label("bias cam 0\n(px)");
    // The panel's numbers are the workflow's (`poselab stereo-capture`
    // prints the same, tests/cli/stereo_capture.rs): the first target's
    // coordinates as the table shows them.
    let direct = run_capture(h.state().settings, &JobContext::foreground()).unwrap();
    let first = direct.points[0].shown(true);
    assert_eq!(first, capture.points[0].shown(true));
    for v in [first.point_mm.x, first.point_mm.y, first.point_mm.z] {
        let text = format!("{v:.3}");
        assert!(h.query_all_by_label(&text).next().is_some(), "{text}");
    }
    snapshot(&mut h, "stereo_points");

    // Off: the plain triangulation of the ellipse centres, no bias columns.
    h.get_by_label("Correct perspective bias").click();
    h.run();
    assert!(!h.state().correct_bias);
    assert!(h.query_by_label("bias cam 0\n(px)").is_none());
    for p in &capture.points {
        let plain = format!("{:.3}", p.triangulated.point_mm.z);
        assert!(h.query_all_by_label(&plain).next().is_some(), "{plain}");
    }
}

#[test]
fn calibration_with_uncertainties() {
    let mut h = captured_panel();
    h.get_by_label("Calibration").click();
    h.run();
    assert_eq!(h.state().view, StereoView::Calibration);
    let capture = h.state().capture.clone().unwrap();
    assert_eq!(capture.calibrations.len(), 2);
    for cal in &capture.calibrations {
        assert_eq!(cal.parameters.len(), 9);
        assert!(cal.rms_px > 0.005 && cal.rms_px < 0.1, "{}", cal.rms_px);
        let fx = &cal.parameters[0];
        assert_eq!(fx.name, "fx");
        assert!(fx.std > 0.0 && fx.std.is_finite());
        h.get_by_label(&format!("{:.3} ± {:.3} px", fx.value, fx.std));
        h.get_by_label(&format!(
            "RMS reprojection {:.4} px · 125 points · {} iterations · condition {:.1e}",
            cal.rms_px, cal.iterations, cal.condition_number
        ));
    }
    snapshot(&mut h, "stereo_calibration");
}

#[test]
fn seed_experiments_run_in_a_job_and_show_their_tables() {
    let mut h = captured_panel();
    h.get_by_label("Seed experiments").click();
    h.run();
    assert_eq!(h.state().view, StereoView::Experiments);
    h.get_by_label("Not run yet.");
    // Small counts keep the test short; the numbers themselves are the
    // library's and the CLI's tests.
    {
        let e = &mut h.state_mut().experiments.options;
        e.pairs = 8;
        e.poses = 6;
    }
    h.get_by_label("Run experiments").click();
    // A running job repaints on every progress report, so the frames
    // do not settle while it runs: step a fixed number instead.
    h.run_steps(2);
    assert_eq!(
        h.state().job_statuses().len(),
        1,
        "the run is in the status bar"
    );
    h.state_mut().experiments.finish_blocking();
    h.run();
    let report = h.state().experiments.report.clone().expect("finished");
    assert!(h.state().experiments.error.is_none());
    assert!(h.state().job_statuses().is_empty());
    assert_eq!(report.distance.pairs, 8);
    assert_eq!(report.six_d.poses, 6);
    // The vision system alone with four point-line targets: a few µm, far
    // below the tracker's ±30 µm (`workflows::seed_experiments` tests).
    let cell = report.distance.rows[0].cells[3];
    let truth = cell.truth.expect("measured");
    assert!(truth.std_mm < 0.02, "{truth:?}");
    h.get_by_label(&format!("{:.4} / {:.4}", truth.mean_abs_mm, truth.std_mm));
    h.get_by_label("§3.4 6D accuracy, RMS over 6 poses: x y z (mm) | Rx Ry Rz (deg)");
    snapshot(&mut h, "stereo_experiments");
}
