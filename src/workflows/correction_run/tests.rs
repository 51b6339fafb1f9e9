use super::*;
use crate::sim::rig::HandEyeOffset;

fn run(spec: &DrillingCellSpec, seed: u64, mode: Mode, gains: PidGains) -> CorrectionRun {
    let ctx = JobContext::foreground();
    let cell = virtual_cell(spec, Some(seed)).unwrap();
    let prepared = prepare(&ctx, &cell).unwrap();
    run_correction(
        &ctx,
        &cell,
        &prepared,
        &CorrectionSettings { mode, gains },
        |_| {},
        |_| true,
    )
    .unwrap()
}

fn true_norms(s: &StepRecord) -> (f64, f64) {
    let t = s.true_error.unwrap();
    (
        Vector3::new(t[0], t[1], t[2]).norm(),
        Vector3::new(t[3], t[4], t[5]).norm(),
    )
}

#[test]
fn the_iterative_loop_reaches_the_tolerance_in_two_moves_and_the_truth_agrees() {
    let spec = DrillingCellSpec::ur5e_default();
    for seed in [2, 5, 9] {
        let r = run(&spec, seed, Mode::Iterative, PidGains::table_ii());
        assert!(r.converged, "seed {seed}: {r:?}");
        assert!(
            r.steps_to_tolerance.unwrap() <= 2,
            "seed {seed}: {:?}",
            r.steps_to_tolerance
        );
        // The start is the cell's 1 mm / 1° (measured within the noise).
        assert!(
            (r.steps[0].norm_mm - 1.0).abs() < 0.05 && (r.steps[0].norm_deg - 1.0).abs() < 0.03
        );
        for s in &r.steps {
            // The stereo system's relative pose against the truth: the
            // calibration and the noise of two 8-target fits, 1σ up to
            // 0.025 mm (depth) and 0.015° per component; 4σ bounds.
            let t = s.true_error.unwrap();
            for i in 0..6 {
                let bound = if i < 3 { 0.1 } else { 0.06 };
                assert!(
                    (s.error[i] - t[i]).abs() < bound,
                    "seed {seed} step {} axis {i}: {:?} vs {t:?}",
                    s.step,
                    s.error
                );
            }
        }
        // Truly within the tolerance at the end: the floor of the scatter.
        let (mm, deg) = true_norms(r.steps.last().unwrap());
        assert!(mm < 0.08 && deg < 0.03, "seed {seed}: {mm} mm {deg}°");
    }
}

#[test]
fn a_wrong_hand_eye_x_still_converges_or_stops_and_never_runs_away() {
    let mut spec = DrillingCellSpec::ur5e_default();
    spec.handeye_offset = Some(HandEyeOffset { mm: 2.0, deg: 1.0 });
    for seed in [2, 3] {
        let r = run(&spec, seed, Mode::Iterative, PidGains::table_ii());
        assert!(
            r.x_error.unwrap().1 > 0.9,
            "X is off by 1°: {:?}",
            r.x_error
        );
        let start = true_norms(&r.steps[0]);
        for s in &r.steps {
            let (mm, deg) = true_norms(s);
            assert!(
                mm <= 1.5 * start.0 && deg <= 1.5 * start.1,
                "ran away: {s:?}"
            );
        }
        assert!(
            r.converged
                || r.stopped
                    .as_deref()
                    .is_some_and(|m| m.starts_with("not converging")),
            "{r:?}"
        );
    }
}

#[test]
fn a_frame_without_the_spindle_is_skipped_with_a_warning() {
    let mut spec = DrillingCellSpec::ur5e_default();
    // Frame 0 is step 0's; frame 1 the first one after the dwell of move 1.
    spec.lost_spindle_frames = vec![0];
    let r = run(&spec, 4, Mode::Iterative, PidGains::table_ii());
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("skipped") && w.contains("spindle")),
        "{:?}",
        r.warnings
    );
    assert!(r.converged);
}

#[test]
fn the_pid_with_table_ii_enters_the_band_and_stays() {
    let mut spec = DrillingCellSpec::ur5e_default();
    spec.pid_steps = 15;
    let r = run(&spec, 6, Mode::Pid, PidGains::table_ii());
    assert!(r.stopped.is_none(), "{r:?}");
    let k = r.steps_to_tolerance.expect("enters the band");
    assert!(k <= 10, "{k}");
    // dt is the time of a PID step on this cell: latency + motion + the next frame.
    let dt = r.steps[1].t_s - r.steps[0].t_s;
    assert!((0.066..0.134).contains(&dt), "{dt}");
}

#[test]
fn gains_that_run_away_are_stopped_on_the_cell() {
    let mut spec = DrillingCellSpec::ur5e_default();
    spec.pid_steps = 12;
    // With the cell's step limits (5 mm, 2°) K_p = 2.4 is cut to a
    // bounded oscillation; with generous ones it grows and must be stopped.
    spec.max_step_mm = 50.0;
    spec.max_step_deg = 20.0;
    let mut gains = PidGains::table_ii();
    for g in gains.axes.iter_mut() {
        g.kp = 2.4;
    }
    let r = run(&spec, 7, Mode::Pid, gains);
    let why = r.stopped.as_deref().expect("stopped");
    assert!(why.starts_with("not converging"), "{why}");
    assert!(!r.converged);
    // Stopped before the error reached twice its start.
    let norms: Vec<(f64, f64)> = r.steps.iter().map(true_norms).collect();
    let start = norms[0];
    assert!(
        norms
            .iter()
            .all(|n| n.0 < 3.0 * start.0 && n.1 < 3.0 * start.1)
            && r.steps.len() < 12,
        "{norms:?}"
    );
}

#[test]
fn an_unconfirmed_first_move_is_not_made() {
    let ctx = JobContext::foreground();
    let cell = virtual_cell(&DrillingCellSpec::ur5e_default(), Some(2)).unwrap();
    let prepared = prepare(&ctx, &cell).unwrap();
    let settings = CorrectionSettings {
        mode: Mode::Iterative,
        gains: PidGains::table_ii(),
    };
    let r = run_correction(&ctx, &cell, &prepared, &settings, |_| {}, |_| false).unwrap();
    assert_eq!(r.steps.len(), 1);
    assert_eq!(
        r.stopped.as_deref(),
        Some("the first move was not confirmed")
    );
}
