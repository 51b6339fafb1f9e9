//! Snapshots of the hand-eye calibration wizard, one per step, with
//! plain-state checks that what is shown is what the pipeline and the
//! virtual rig computed.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use poselab::app::handeye_panel::{HandEyePanel, Instrument, Source, Step};
use poselab::app::recent::RecentProjects;
use poselab::app::Workbench;
use poselab::pipeline::handeye::{
    calibrate, calibrate_all, HandEyeOptions, Method, Station, Warning,
};
use poselab::project::Project;

use crate::common::{snapshot, with_fonts};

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

fn quick(mut p: HandEyePanel) -> HandEyePanel {
    p.move_time_ms = 0;
    p
}

/// A panel whose capture ran to completion on the virtual rig.
fn captured(p: HandEyePanel) -> HandEyePanel {
    let mut p = quick(p);
    p.start_capture(|| {});
    p.finish_jobs_blocking();
    assert!(p.error.is_none(), "{:?}", p.error);
    p
}

/// The same capture run directly on the virtual rig: (stations, skipped rows).
fn direct_capture(p: &HandEyePanel) -> (Vec<Station>, Vec<u64>) {
    let mut stations = Vec::new();
    let mut skipped = Vec::new();
    let cell = p.cell().unwrap();
    let planned = cell.plan(&p.capture_plan()).unwrap();
    // The simulator's own loop, not the device-trait session the panel runs.
    for (o, planned) in cell
        .reference_capture(&p.capture_plan())
        .unwrap()
        .into_iter()
        .zip(&planned)
    {
        match o {
            Ok(station) => stations.push(station),
            Err(_) => skipped.push(planned.row),
        }
    }
    (stations, skipped)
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
    let cell = h.state().cell().unwrap();
    let planned = cell.plan(&h.state().capture_plan()).unwrap();
    let usable: Vec<Station> = planned
        .iter()
        .filter(|s| cell.check(s).is_ok())
        .map(|s| s.as_station())
        .collect();
    let prepared =
        poselab::pipeline::handeye::prepare(&usable, &HandEyeOptions::default()).unwrap();
    let check = h.state().plan_check.clone().unwrap().unwrap();
    assert_eq!(check.diagnostics, prepared.diagnostics);
    assert_eq!(check.warnings, prepared.warnings);
    assert_eq!(check.foreseen_skips.len(), planned.len() - usable.len());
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
fn step3_capture_shows_the_virtual_rig_and_the_refined_solution() {
    let mut p = captured(HandEyePanel::default());
    p.step = Step::Capture;
    let (stations, skipped) = direct_capture(&p);
    assert_eq!(p.stations(), stations);
    assert_eq!(p.skipped.iter().map(|s| s.row).collect::<Vec<_>>(), skipped);
    // The stereo system measured each station from its visible targets.
    assert!(p
        .captured
        .iter()
        .all(|r| r.visible_targets.is_some_and(|n| n >= 4)));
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
fn step3_skipped_stations_are_reported_not_used() {
    // The UR5e (0.85 m reach) with the tracker's 800 x 800 x 600 mm volume
    // and ±30°: some planned flange poses are out of reach.
    let mut p = HandEyePanel::default();
    p.robot = 1;
    p.measuring = Instrument::VirtualTracker;
    p.spread_deg = 30.0;
    p.count = 20;
    let mut p = captured(p);
    p.step = Step::Capture;
    let (stations, skipped) = direct_capture(&p);
    assert!(!skipped.is_empty(), "this set-up must skip stations");
    assert_eq!(p.skipped.iter().map(|s| s.row).collect::<Vec<_>>(), skipped);
    assert_eq!(p.stations(), stations);
    let solution = p.solution.clone().unwrap();
    for s in &p.skipped {
        assert!(
            solution.stations.iter().all(|r| r.row != s.row),
            "row {} used",
            s.row
        );
    }
    let mut h = harness(p);
    for s in &h.state().skipped.clone() {
        h.get_by_label(&format!("• station {}: {}", s.row, s.reason));
    }
    snapshot(&mut h, "handeye_step3_skipped");
}

#[test]
fn step2_diagnostics_follow_the_plan_live() {
    // Changing the plan re-checks it on the next frame, without a button:
    // fewer stations give fewer motions and the few-stations warning.
    let mut p = HandEyePanel::default();
    p.step = Step::Plan;
    let mut h = harness(p);
    let before = h.state().plan_check.clone().unwrap().unwrap();
    assert!(before.warnings.is_empty(), "{:?}", before.warnings);
    h.state_mut().count = 5;
    h.run();
    let after = h.state().plan_check.clone().unwrap().unwrap();
    assert!(after.diagnostics.motions < before.diagnostics.motions);
    let few = after
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::FewStations { count: 5 }))
        .expect("few-stations warning");
    h.get_by_label(&format!("• {few}"));
}

#[test]
fn step3_residuals_appear_as_the_solution_updates() {
    // Watched frame by frame while the job runs: after every re-solve the
    // stations it used show their residuals and the newer ones do not yet.
    let mut p = HandEyePanel::default();
    p.step = Step::Capture;
    p.count = 12;
    p.resolve_every = 4;
    p.move_time_ms = 25;
    let mut h = harness(p);
    h.get_by_label("Capture 12 stations").click();
    h.step();
    assert!(h.state().is_busy());
    let mut solves = std::collections::BTreeSet::new();
    let start = std::time::Instant::now();
    while h.state().is_busy() && start.elapsed() < std::time::Duration::from_secs(60) {
        h.step();
        let p = h.state();
        assert!(p.job_status().is_some() || !p.is_busy());
        if let Some(s) = &p.solution {
            let used: Vec<u64> = s.stations.iter().map(|r| r.row).collect();
            for row in &p.captured {
                assert_eq!(
                    row.distance_mm.is_some(),
                    used.contains(&row.station.row),
                    "row {} with a solution on {:?}",
                    row.station.row,
                    used
                );
            }
            solves.insert(used.len());
            h.get_by_label_contains(&format!("Solution (refined, {} stations)", used.len()));
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(!h.state().is_busy(), "the capture did not end");
    // No station of this plan is skipped; the solves on 4 and 8 stations
    // were on screen before the one on all 12.
    assert!(h.state().skipped.is_empty());
    assert_eq!(solves.into_iter().collect::<Vec<_>>(), vec![4, 8, 12]);
    assert!(h.state().job_status().is_none());
    assert!(h.state().captured.iter().all(|r| r.distance_mm.is_some()));
}

#[test]
fn the_status_bar_handle_cancels_the_capture() {
    let mut p = HandEyePanel::default();
    p.step = Step::Capture;
    p.move_time_ms = 500;
    let mut h = harness(p);
    assert!(h.state().job_status().is_none());
    h.get_by_label("Capture 40 stations").click();
    h.run_steps(2);
    let status = h.state().job_status().expect("a running job");
    assert_eq!(status.name, "Hand-eye capture");
    status.cancel.cancel();
    h.state_mut().finish_jobs_blocking();
    assert_eq!(h.state().error.as_deref(), Some("cancelled"));
    assert!(h.state().job_status().is_none());
}

#[test]
fn step3_capture_can_be_cancelled() {
    let mut p = HandEyePanel::default();
    p.step = Step::Capture;
    p.move_time_ms = 500;
    let mut h = harness(p);
    h.get_by_label("Capture 40 stations").click();
    h.run_steps(2);
    assert!(h.state().is_busy());
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    h.state_mut().finish_jobs_blocking();
    assert_eq!(h.state().error.as_deref(), Some("cancelled"));
    assert!(h.state().captured.len() < 40);
}

#[test]
fn step4_compare_methods() {
    let mut p = captured(HandEyePanel::default());
    p.step = Step::Compare;
    p.start_compare(|| {});
    p.finish_jobs_blocking();
    let stations = p.stations();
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
    assert_eq!(c.convergence.len(), stations.len() / 5);
    let mut h = harness(p);
    snapshot(&mut h, "handeye_step4_compare");
}

#[test]
fn step5_accept_adds_a_record() {
    let mut p = captured(HandEyePanel::default());
    p.step = Step::Accept;
    let s = p.solution.clone().unwrap();
    assert!(s.uncertainty.is_some());
    assert!(p.truth.is_some());
    let mut h = harness(p);
    snapshot(&mut h, "handeye_step5_accept");
    let record = h.state().record().unwrap();
    assert_eq!(
        record.kind,
        poselab::project::RecordKind::HandEyeCalibration
    );
    // The typed result holds X and Y with their 1σ, as the summary does.
    let Some(poselab::project::CalibrationResult::HandEye(typed)) = &record.result else {
        panic!("a hand-eye record has a typed result: {:?}", record.result);
    };
    assert_eq!(typed.stations, s.stations.len());
    assert_eq!(
        typed.flange_from_target.translation_mm,
        <[f64; 3]>::from(s.flange_from_target.translation.vector)
    );
    // X and Y go into the record with their 1σ, as the panel shows them.
    let u = s.uncertainty.unwrap();
    for (name, sigma_mm) in [
        ("X flange_from_target", u.flange_from_target.sigma_mm),
        ("Y meas_from_base", u.meas_from_base.sigma_mm),
    ] {
        let line = |suffix: &str| {
            record
                .summary
                .iter()
                .find(|(k, _)| *k == format!("{name} {suffix}"))
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| panic!("{name} {suffix} missing: {:?}", record.summary))
        };
        line("x, y, z (mm) / a, b, c (deg)");
        let sigma = line("1σ (mm) / (deg)");
        assert!(
            sigma.starts_with(&format!("{:.5}, ", sigma_mm[0])),
            "{sigma}"
        );
    }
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
    p.count = 5;
    p.spread_deg = 2.0;
    let mut p = captured(p);
    p.step = Step::Capture;
    let s = p.solution.clone().unwrap();
    assert!(s.warnings.len() >= 2, "{:?}", s.warnings);
    let mut h = harness(p);
    for w in &s.warnings {
        h.get_by_label(&format!("• {w}"));
    }
    snapshot(&mut h, "handeye_step3_warnings");
}

#[test]
fn csv_import_gives_the_same_stations() {
    let mut virt = HandEyePanel::default();
    virt.count = 12;
    let virt = captured(virt);
    let stations = virt.stations();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stations.csv");
    std::fs::write(
        &path,
        poselab::formats::station_csv::write_stations(&stations),
    )
    .unwrap();
    let mut p = HandEyePanel::default();
    p.source = Source::Csv(path.display().to_string());
    let p = captured(p);
    assert_eq!(p.captured.len(), stations.len());
    assert!(p.truth.is_none());
    // The CSV round trip keeps every pose to the printed precision.
    for (a, b) in p.stations().iter().zip(&stations) {
        let d =
            (a.meas_from_target.translation.vector - b.meas_from_target.translation.vector).norm();
        assert!(d < 1e-9, "{d}");
    }
    let expected = calibrate(&p.stations(), Method::Refined, &HandEyeOptions::default()).unwrap();
    assert_eq!(
        p.solution.unwrap().flange_from_target,
        expected.flange_from_target
    );
}

#[test]
fn accepted_record_goes_into_the_project() {
    let mut wb = Workbench::new(Project::default(), None, RecentProjects::in_memory());
    wb.panels.handeye = captured(HandEyePanel::default());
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
    assert_eq!(cals[0].id, "cal-1", "the workbench gives the record its id");
    assert!(h.state().has_unsaved_changes());
}
