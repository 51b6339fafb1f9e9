//! Snapshots of the hand-eye calibration wizard, one per step, with
//! plain-state checks that what is shown is what the pipeline computed.

use egui_kittest::Harness;
use poselab::app::handeye_panel::{HandEyePanel, Source, Step};
use poselab::app::recent::RecentProjects;
use poselab::app::Workbench;
use poselab::pipeline::handeye::{calibrate, calibrate_all, HandEyeOptions, Method, Station};
use poselab::project::Project;
use poselab::sim::handeye_stations::simulate_stations;

mod common;
use common::{snapshot, with_fonts};

fn harness(panel: HandEyePanel) -> Harness<'static, HandEyePanel> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(
            |ui, p: &mut HandEyePanel| {
                egui::CentralPanel::default().show(ui, |ui| p.ui(ui));
            },
            panel,
        );
    h.run();
    h
}

/// A panel whose capture ran to completion on the virtual rig.
fn captured_panel() -> HandEyePanel {
    let mut p = HandEyePanel::default();
    p.move_time_ms = 0;
    p.start_capture(|| {});
    p.finish_jobs_blocking();
    p
}

fn planned_stations(p: &HandEyePanel) -> Vec<Station> {
    simulate_stations(&p.station_plan()).unwrap().stations
}

#[test]
fn step1_setup() {
    let mut h = harness(HandEyePanel::default());
    snapshot(&mut h, "handeye_step1_setup");
}

#[test]
fn step2_plan_shows_the_pipeline_diagnostics() {
    let mut p = HandEyePanel::default();
    p.step = Step::Plan;
    let mut h = harness(p);
    let stations = planned_stations(h.state());
    let prepared =
        poselab::pipeline::handeye::prepare(&stations, &HandEyeOptions::default()).unwrap();
    let (d, w) = h.state().plan_check.clone().unwrap().unwrap();
    assert_eq!(d, prepared.diagnostics);
    assert_eq!(w, prepared.warnings);
    snapshot(&mut h, "handeye_step2_plan");
}

#[test]
fn step2_degenerate_plan_warns() {
    // No orientation spread: every station has the same orientation, so
    // the set cannot determine X and the plan says so.
    let mut p = HandEyePanel::default();
    p.step = Step::Plan;
    p.spread_deg = 0.0;
    let h = harness(p);
    assert!(matches!(h.state().plan_check, Some(Err(_))));
}

#[test]
fn step3_capture_shows_the_refined_solution() {
    let mut p = captured_panel();
    p.step = Step::Capture;
    let stations: Vec<Station> = p.captured.iter().map(|r| r.station).collect();
    assert_eq!(stations, planned_stations(&p));
    let expected = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    let shown = p.solution.clone().unwrap();
    assert_eq!(shown.flange_from_target, expected.flange_from_target);
    assert_eq!(shown.meas_from_base, expected.meas_from_base);
    for (row, r) in p.captured.iter().zip(&expected.stations) {
        assert_eq!(row.distance_mm, Some(r.distance_mm));
        assert_eq!(row.angle_deg, Some(r.angle_deg));
    }
    let mut h = harness(p);
    snapshot(&mut h, "handeye_step3_capture");
}

#[test]
fn step4_compare_methods() {
    let mut p = captured_panel();
    p.step = Step::Compare;
    p.start_compare(|| {});
    p.finish_jobs_blocking();
    let stations: Vec<Station> = p.captured.iter().map(|r| r.station).collect();
    let expected = calibrate_all(&stations, &HandEyeOptions::default()).unwrap();
    let c = p.comparison.clone().unwrap();
    assert_eq!(c.methods.len(), expected.len());
    for ((m, r), (em, er)) in c.methods.iter().zip(&expected) {
        assert_eq!(m, em);
        assert_eq!(
            r.as_ref().unwrap().flange_from_target,
            er.as_ref().unwrap().flange_from_target
        );
    }
    assert_eq!(c.convergence.len(), 8);
    let mut h = harness(p);
    snapshot(&mut h, "handeye_step4_compare");
}

#[test]
fn step5_accept_adds_a_record() {
    let mut p = captured_panel();
    p.step = Step::Accept;
    let s = p.solution.clone().unwrap();
    assert!(s.uncertainty.is_some());
    let mut h = harness(p);
    snapshot(&mut h, "handeye_step5_accept");
    let record = h.state().record().unwrap();
    assert_eq!(record.kind, "hand-eye");
    assert!(record
        .summary
        .iter()
        .any(|(k, _)| k.starts_with("X flange_from_target")));
    use egui_kittest::kittest::Queryable;
    h.get_by_label("Accept into project").click();
    h.run();
    let taken = h.state_mut().take_accepted().unwrap();
    assert_eq!(taken.summary, record.summary);
    assert!(h.state_mut().take_accepted().is_none());
}

#[test]
fn step3_degenerate_set_is_solved_with_warnings_shown() {
    // Five stations rotating by at most ±2°: solvable, but the solver
    // warns (few stations, small rotations) and the panel must show it.
    let mut p = HandEyePanel::default();
    p.move_time_ms = 0;
    p.count = 5;
    p.spread_deg = 2.0;
    p.step = Step::Capture;
    p.start_capture(|| {});
    p.finish_jobs_blocking();
    let s = p.solution.clone().unwrap();
    assert!(s.warnings.len() >= 2, "{:?}", s.warnings);
    let mut h = harness(p);
    use egui_kittest::kittest::Queryable;
    for w in &s.warnings {
        h.get_by_label(&format!("• {w}"));
    }
    snapshot(&mut h, "handeye_step3_warnings");
}

#[test]
fn csv_import_gives_the_same_stations() {
    let mut virt = HandEyePanel::default();
    virt.move_time_ms = 0;
    virt.count = 12;
    let stations = planned_stations(&virt);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stations.csv");
    std::fs::write(&path, poselab::cli::handeye::write_stations(&stations)).unwrap();
    let mut p = HandEyePanel::default();
    p.move_time_ms = 0;
    p.source = Source::Csv(path.display().to_string());
    p.start_capture(|| {});
    p.finish_jobs_blocking();
    assert_eq!(p.captured.len(), 12);
    assert!(p.error.is_none(), "{:?}", p.error);
    assert!(p.solution.is_some());
}

#[test]
fn accepted_record_goes_into_the_project() {
    let mut wb = Workbench::new(Project::default(), None, RecentProjects::in_memory());
    wb.panels.handeye = captured_panel();
    let expected = wb.panels.handeye.record().unwrap();
    wb.panels.handeye.accept();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, wb: &mut Workbench| wb.ui(ui), wb);
    // The first tab (laser cross) starts a measurement; let it end.
    h.run_steps(3);
    h.state_mut().panels.stripe.finish_jobs_blocking();
    h.run();
    let cals = &h.state().project.calibrations;
    assert_eq!(cals.len(), 1);
    assert_eq!(cals[0].summary, expected.summary);
    assert!(h.state().has_unsaved_changes());
}
