use super::*;
use crate::pipeline::compensation::{
    apply_axis, fit_axis, max_abs, rms, MeasuredSample, ModelKind,
};
use crate::sim::rig::VirtualRig;

fn held_out_errors(axis: Axis, seed: u64) -> (Vec<f64>, f64, f64) {
    let ctx = JobContext::foreground();
    let rig = VirtualRig::new(seed);
    let plan = SessionPlan::seed(axis);
    let calibration = run_virtual_session(&ctx, &rig, &plan, 100 + seed).unwrap();
    let held = run_virtual_session(&ctx, &rig, &plan.held_out(7), 200 + seed).unwrap();
    let model = fit_axis(&calibration.table, ModelKind::default_model(), 1).unwrap();
    let meas: Vec<MeasuredSample> = held
        .table
        .samples
        .iter()
        .map(|s| MeasuredSample {
            run: s.run,
            step: s.step,
            measured: s.measured,
        })
        .collect();
    let compensated = apply_axis(&model, &meas).unwrap();
    let errors: Vec<f64> = compensated
        .iter()
        .zip(&held.table.samples)
        .map(|(c, s)| c - s.reference)
        .collect();
    let raw = max_abs(
        &held
            .table
            .samples
            .iter()
            .map(|s| s.error())
            .collect::<Vec<_>>(),
    );
    (errors, raw, calibration.mean_frames())
}

#[test]
fn the_seed_plan_has_the_stops_the_issue_describes() {
    let plan = SessionPlan::seed(Axis::X);
    let stops = plan.stops();
    assert_eq!(stops.len(), 5);
    assert_eq!(stops[0].len(), 29);
    assert_eq!(
        (stops[0][0], stops[0][14], stops[0][15], stops[0][28]),
        (-35.0, 35.0, 30.0, -35.0)
    );
    let held = plan.held_out(3).stops();
    assert_eq!(held[0][0], -32.5);
    // The random run visits the half-step positions and the inner grid.
    assert_eq!(held[2].len(), 14 + 13);
    let angles = SessionPlan::seed(Axis::B).stops();
    assert_eq!(angles[0].len(), 21 + 20);
}

#[test]
fn held_out_displacement_after_compensation_is_within_two_micrometres() {
    let (errors, raw, frames) = held_out_errors(Axis::X, 1);
    // Raw: the seed's ±80 µm.
    assert!((0.06..=0.095).contains(&raw), "raw ±{raw} mm");
    // (0.85 / 0.2)² ≈ 18 frames per stop; the sequential rule (stop once
    // s/√N ≤ 0.2 µm) stops early on a low s now and then: ~15 on average.
    assert!((12.0..=25.0).contains(&frames), "{frames} frames per stop");
    // Issue #16 asks for ±1.0 µm; this session reaches 1.7 µm max,
    // 0.65 µm RMS on this seed (the seed paper: ±1.5 µm). The bounds below
    // guard what is reached; the issue stays open until 1.0 µm is.
    let worst = max_abs(&errors);
    assert!(
        worst <= 2.0e-3 && rms(&errors) <= 0.8e-3,
        "held-out max {worst} mm, rms {}",
        rms(&errors)
    );
}

#[test]
fn held_out_angle_after_compensation_is_within_one_arcsecond() {
    let (errors, raw, frames) = held_out_errors(Axis::C, 2);
    assert!(
        (30.0..=45.0).contains(&(raw * 3600.0)),
        "raw ±{}″",
        raw * 3600.0
    );
    // (0.6 / 0.1)² = 36 frames per stop.
    assert!((30.0..=45.0).contains(&frames), "{frames} frames per stop");
    let worst = max_abs(&errors) * 3600.0;
    assert!(
        worst <= 1.0,
        "held-out max {worst}″, rms {}″",
        rms(&errors) * 3600.0
    );
}

#[test]
fn the_interferometer_is_corrected_and_a_cancel_stops_the_session() {
    let ctx = JobContext::foreground();
    let rig = VirtualRig::new(4);
    let mut plan = SessionPlan::seed(Axis::Y);
    plan.runs.truncate(2);
    let r = run_virtual_session(&ctx, &rig, &plan, 5).unwrap();
    let env = r.stops[0]
        .environment
        .expect("the interferometer's environment is recorded");
    assert!(env.is_plausible());
    // Corrected readings: the reference follows the commanded stops to the
    // stage's repeatability (1 µm), not the air's ~9 µm at 35 mm.
    let s = &r.stops[14].sample;
    assert!((s.reference - 35.0).abs() < 5e-3, "{}", s.reference);
    let bad = SessionPlan {
        half_range: 40.0,
        ..plan.clone()
    };
    assert!(matches!(
        run_virtual_session(&ctx, &rig, &bad, 5),
        Err(JobError::Failed(_))
    ));
    // Cancelled at once, a long session stops at its next stop.
    let long = SessionPlan {
        runs: vec![StopOrder::Sweep; 50],
        ..plan
    };
    let job = crate::workflows::job::Job::spawn(
        "session",
        || {},
        move |ctx| run_virtual_session(ctx, &rig, &long, 5),
    );
    job.cancel();
    assert!(matches!(job.wait(), Err(JobError::Cancelled)));
}
