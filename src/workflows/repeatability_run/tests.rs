//! Runs of the ISO 9283 test on the virtual robots: recovery of the
//! simulator's true repeatability, sample delivery, cancel, jobs, drift.

use super::*;
use crate::devices::{InstrumentInfo, InstrumentKind};
use crate::pipeline::iso9283::{plan_test, point_repeatability, Attained, TestPlanRequest};
use crate::project::{MeasurementRun, Project};
use crate::sim::pose_meter::VirtualPoseMeter;
use crate::sim::rig::{VirtualArm, VirtualRig};
use crate::sim::robot::models::RobotSpec;
use crate::sim::robot::virtual_robot::{ThermalDrift, VirtualRobot, VirtualRobotConfig};
use crate::workflows::job::Job;

fn seed_plan(spec: &RobotSpec) -> TestPlan {
    let request = TestPlanRequest::seed_layout(
        spec.working_centre_mm,
        spec.test_orientation_abc_deg,
        spec.max_speed_mm_s,
        spec.rated_payload_kg,
        800.0,
    );
    plan_test(&request, spec).unwrap()
}

/// A test instrument on `arm` that reads the robot's truth through `observe`.
fn instrument<F>(arm: &VirtualArm, observe: F) -> impl ReferenceInstrument
where
    F: FnMut(&VirtualRobot) -> Result<Isometry3<f64>, String> + Send,
{
    let info = InstrumentInfo {
        kind: InstrumentKind::LaserTracker,
        name: "test meter".into(),
    };
    arm.observer(info, 0.0, 0.0, observe)
}

/// Runs `plan` on `arm` with `meter` observing its true flange pose.
fn metered_run(
    plan: &TestPlan,
    arm: &VirtualArm,
    mut meter: VirtualPoseMeter,
    observer: &mut dyn RunObserver,
) -> Result<Vec<PoseSample>, RunError> {
    let mut meter = instrument(arm, move |r| Ok(meter.measure(&r.actual_flange_pose())));
    execute_run(plan, &mut arm.clone(), &mut meter, observer)
}

/// Collects samples, optionally cancelling after `cancel_after` of them.
struct Collect {
    samples: Vec<PoseSample>,
    progress: Vec<(usize, usize)>,
    cancel_after: Option<usize>,
}

impl Collect {
    fn new(cancel_after: Option<usize>) -> Self {
        Self {
            samples: Vec::new(),
            progress: Vec::new(),
            cancel_after,
        }
    }
}

impl RunObserver for Collect {
    fn sample(&mut self, sample: &PoseSample) -> Result<(), String> {
        self.samples.push(*sample);
        Ok(())
    }
    fn progress(&mut self, done: usize, total: usize) {
        self.progress.push((done, total));
    }
    fn cancelled(&self) -> bool {
        self.cancel_after.is_some_and(|n| self.samples.len() >= n)
    }
}

fn to_attained(poses: &[Isometry3<f64>]) -> Vec<Attained> {
    poses
        .iter()
        .enumerate()
        .map(|(j, p)| {
            let s = sample_from_pose(1, j as u32 + 1, p, 0.0);
            Attained {
                cycle: s.cycle,
                position_mm: Vector3::new(s.x_mm, s.y_mm, s.z_mm),
                abc_deg: Vector3::new(s.a_deg, s.b_deg, s.c_deg),
            }
        })
        .collect()
}

/// [RP, RPa, RPb, RPc] of a set of poses.
fn rp4(poses: &[Isometry3<f64>]) -> [f64; 4] {
    let r = point_repeatability("P", &to_attained(poses)).unwrap();
    [r.rp_mm, r.rp_abc_deg.x, r.rp_abc_deg.y, r.rp_abc_deg.z]
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    let v = values.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

#[test]
fn a_5x30_run_on_the_irb2600_recovers_the_true_repeatability() {
    // Thermal drift off: here RP must be the scatter model's alone (the
    // drift test below turns it on).
    let mut config = VirtualRobotConfig::irb2600(2026);
    config.thermal = ThermalDrift::none();
    let reference_robot = VirtualRobot::new(config).unwrap();
    let arm = VirtualArm::new(reference_robot.clone());
    let plan = seed_plan(&reference_robot.config().spec);
    let meter = VirtualPoseMeter::seed_000(77);
    let mut observer = Collect::new(None);
    let samples = metered_run(&plan, &arm, meter, &mut observer).unwrap();
    assert_eq!(samples.len(), 150);
    let results = evaluate_run(&plan, &samples, 10).unwrap();

    // Reference ("true") values: the population statistics of the scatter
    // model at each commanded pose, from 20 000 simulated arrivals (their
    // own standard error, ≈ 0.4 % of RP, is negligible here).
    //
    // Expected spread at n = 30: the measured RP is one draw of the
    // estimator RP̂₃₀ = l̄ + 3 S_l over 30 arrivals. For isotropic Gaussian
    // scatter (l/σ ~ χ₃: E l = 1.596 σ, sd l = 0.673 σ) the delta method
    // gives sd(l̄) = 0.673 σ/√30 = 0.123 σ and sd(S_l) ≈ 0.673 σ/√(2·29)
    // · √(1 + γ₂/2) ≈ 0.09 σ (γ₂ ≈ 0.11, the excess kurtosis of χ₃), so
    // sd(RP̂₃₀) ≈ √(0.123² + (3·0.09)²) σ ≈ 0.30 σ ≈ 8 % of RP = 3.616 σ;
    // likewise sd(RPa₃₀)/RPa ≈ 1/√(2·29) ≈ 13 %. The real scatter is
    // anisotropic (J Σ_q Jᵀ), so the test measures the spread by
    // Monte-Carlo instead: 400 replicate 5×30-style sets of 30 arrivals,
    // each through the same meter model. Acceptance: every measured value
    // within 3 sd of the estimator's mean (which is below the population
    // value by the small-n bias, also printed).
    let mut mc_meter = VirtualPoseMeter::seed_000(78);
    println!("\nISO 9283 repeatability, virtual {} (5 × 30, seed 000 layout, cube edge {:.0} mm, {:.0} mm/s, {:.0} kg)",
        reference_robot.model_name(), plan.cube_edge_mm, plan.speed_mm_s, plan.load_kg);
    println!("| Point | RPl meas (mm) | RPl ref (mm) | n=30: mean ± sd (mm) | RPa meas | RPa ref | RPb meas | RPb ref | RPc meas | RPc ref | AP meas (mm) | AP ref (mm) | seed's 95 % sphere (mm, not ISO) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut ratios = Vec::new();
    for (k, (point, measured)) in plan
        .points
        .iter()
        .zip(&results.repeatability.points)
        .enumerate()
    {
        let target = point.base_from_flange();
        let population = reference_robot
            .scatter_samples(&target, 20_000, 1000 + k as u64)
            .unwrap();
        let truth = rp4(&population);
        // The same population seen through the meter: what an infinitely
        // long run would measure (the meter's 1″ adds ≈ 3–9 % to RPa/b/c).
        let seen: Vec<_> = population.iter().map(|p| mc_meter.measure(p)).collect();
        let truth_seen = rp4(&seen);
        let replicates = reference_robot
            .scatter_samples(&target, 400 * 30, 2000 + k as u64)
            .unwrap();
        let mut estimates: [Vec<f64>; 4] = Default::default();
        for set in replicates.chunks(30) {
            let measured_set: Vec<_> = set.iter().map(|p| mc_meter.measure(p)).collect();
            for (q, v) in rp4(&measured_set).into_iter().enumerate() {
                estimates[q].push(v);
            }
        }
        let got = [
            measured.rp_mm,
            measured.rp_abc_deg.x,
            measured.rp_abc_deg.y,
            measured.rp_abc_deg.z,
        ];
        for q in 0..4 {
            let (mean30, sd30) = mean_sd(&estimates[q]);
            assert!(
                (got[q] - mean30).abs() <= 3.0 * sd30,
                "{} quantity {q}: measured {} vs n=30 estimator {mean30} ± {sd30} (population {})",
                point.label,
                got[q],
                truth[q]
            );
            // The small-n bias of RP̂₃₀ is a few percent, far inside its spread.
            assert!(
                (mean30 / truth_seen[q] - 1.0).abs() < 0.06,
                "{} quantity {q}: n=30 mean {mean30}, population through the meter {}",
                point.label,
                truth_seen[q]
            );
        }
        ratios.push(got[0] / truth[0]);
        // True AP: the twin's systematic miss, from the population mean.
        let mean_position = population
            .iter()
            .fold(Vector3::zeros(), |a, p| a + p.translation.vector)
            / population.len() as f64;
        let ap_true = (mean_position - point.position_mm).norm();
        let ap = results.accuracy[k].ap_mm;
        // AP̂ differs from the truth by the barycentre's standard error,
        // ≈ σ/√30 ≈ 2 µm per axis; 10 µm is > 4 sd of its norm.
        assert!(
            (ap - ap_true).abs() < 0.01,
            "{}: AP {ap} vs {ap_true}",
            point.label
        );
        let (m30, sd30) = mean_sd(&estimates[0]);
        println!(
            "| {} | {:.4} | {:.4} | {:.4} ± {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            point.label, got[0], truth[0], m30, sd30, got[1], truth[1], got[2], truth[2], got[3], truth[3], ap, ap_true, measured.sphere95_mm
        );
    }
    // Pooled over the 5 points the relative error shrinks by √5: the mean
    // ratio measured/true is within 3 · 8 %/√5 ≈ 11 % of 1 (plus the bias).
    let (mean_ratio, _) = mean_sd(&ratios);
    println!(
        "mean RP measured/reference over the points: {mean_ratio:.3}; rp_max {:.4} mm",
        results.repeatability.rp_max_mm
    );
    assert!((mean_ratio - 1.0).abs() < 0.14, "{mean_ratio}");
}

#[test]
fn samples_arrive_one_by_one_and_go_into_the_project() {
    let robot = VirtualRobot::new(VirtualRobotConfig::ur5e(3)).unwrap();
    let plan = seed_plan(&robot.config().spec);
    let arm = VirtualArm::new(robot);
    let meter = VirtualPoseMeter::seed_000(1);
    let mut project = Project::default();
    project.runs.push(MeasurementRun::new(
        "run-1",
        "run 1",
        "2026-12-12T19:00:00Z",
    ));
    struct IntoProject<'a> {
        project: &'a mut Project,
        saves: usize,
    }
    impl RunObserver for IntoProject<'_> {
        fn sample(&mut self, sample: &PoseSample) -> Result<(), String> {
            self.project.runs[0].samples.push(*sample);
            // The app saves here; serialising proves the record is whole.
            self.project.to_ron().map_err(|e| e.to_string())?;
            self.saves += 1;
            Ok(())
        }
        fn progress(&mut self, _: usize, _: usize) {}
        fn cancelled(&self) -> bool {
            false
        }
    }
    let mut observer = IntoProject {
        project: &mut project,
        saves: 0,
    };
    let samples = metered_run(&plan, &arm, meter, &mut observer).unwrap();
    assert_eq!(observer.saves, 150);
    assert_eq!(project.runs[0].samples, samples);
    let ron = project.to_ron().unwrap();
    let back = Project::from_ron(&ron, "p.ron").unwrap();
    assert_eq!(back.runs[0].samples.len(), 150);
    assert_eq!((samples[0].point, samples[0].cycle), (1, 1));
    assert_eq!((samples[149].point, samples[149].cycle), (5, 30));
    // The UR5e scatter is pose dependent (J Σ_q Jᵀ): RP is ≈ 0.03 mm at the
    // working centre and grows towards the stretched corners of an 800 mm
    // class cube; with the n = 30 spread (3 sd ≈ 25 %) every point lies
    // within 0.5–2 × the data-sheet 0.03 mm.
    let r = evaluate_run(&plan, &samples, 10).unwrap();
    for p in &r.repeatability.points {
        assert!((0.015..0.06).contains(&p.rp_mm), "{}: {}", p.point, p.rp_mm);
    }
}

#[test]
fn cancel_keeps_the_samples_already_delivered() {
    let robot = VirtualRobot::new(VirtualRobotConfig::irb2600(5)).unwrap();
    let plan = seed_plan(&robot.config().spec);
    let arm = VirtualArm::new(robot);
    let mut observer = Collect::new(Some(7));
    let e = metered_run(&plan, &arm, VirtualPoseMeter::perfect(), &mut observer).unwrap_err();
    assert_eq!(
        e,
        RunError::Cancelled {
            completed: 7,
            total: 150
        }
    );
    assert_eq!(observer.samples.len(), 7);
    assert_eq!(observer.progress.last(), Some(&(7, 150)));
}

#[test]
fn failures_stop_the_run_with_the_move_named() {
    let spec = VirtualRobotConfig::irb2600(5).spec;
    let mut plan = seed_plan(&spec);
    let arm = VirtualArm::new(VirtualRobot::new(VirtualRobotConfig::irb2600(5)).unwrap());
    let mut blind = instrument(&arm, |_| Err("no cross on screen 2".to_string()));
    let e = execute_run(&plan, &mut arm.clone(), &mut blind, &mut Collect::new(None)).unwrap_err();
    assert_eq!(
        e,
        RunError::Measure {
            move_number: 1,
            source: InstrumentError::NoReading {
                instrument: "test meter".into(),
                message: "no cross on screen 2".into()
            }
        }
    );
    let mut truth = instrument(&arm, |r| Ok(r.actual_flange_pose()));
    plan.points[2].position_mm = Vector3::new(9000.0, 0.0, 0.0);
    let e = execute_run(&plan, &mut arm.clone(), &mut truth, &mut Collect::new(None)).unwrap_err();
    assert!(
        matches!(
            e,
            RunError::Robot {
                move_number: 3,
                point: 3,
                cycle: 1,
                ..
            }
        ),
        "{e}"
    );
    plan.moves[0].point_index = 9;
    let e = execute_run(&plan, &mut arm.clone(), &mut truth, &mut Collect::new(None));
    assert!(matches!(e, Err(RunError::BadPlan(_))));
}

#[test]
fn a_run_in_a_background_job_reports_progress_and_results() {
    let rig = VirtualRig::new(8);
    let robot = rig.robot("ABB IRB 2600").unwrap();
    let plan = plan_for_robot(&*robot, 30, None).unwrap();
    let commanded: Vec<_> = plan.points.iter().map(|p| p.base_from_flange()).collect();
    let mut devices = rig
        .iso9283_devices(
            "ABB IRB 2600",
            crate::sim::rig::PoseMeterKind::PoseMeter,
            &commanded,
        )
        .unwrap();
    let job = Job::spawn(
        "repeatability",
        || {},
        move |ctx| {
            let mut stored = Vec::new();
            let results = run_iso9283(ctx, &plan, &mut *devices.robot, &mut *devices.meter, |s| {
                stored.push(*s);
                Ok(())
            })?;
            Ok((results, stored))
        },
    );
    let (results, stored) = job.wait().unwrap();
    assert_eq!(stored.len(), 150);
    assert_eq!(results.repeatability.points.len(), 5);
    // The controller's clock stamps every sample, strictly increasing.
    assert!(stored.windows(2).all(|w| w[1].t_s > w[0].t_s));
    // Same as evaluating the stored samples afterwards.
    let plan = plan_for_robot(&*rig.robot("ABB IRB 2600").unwrap(), 30, None).unwrap();
    assert_eq!(
        evaluate_run(&plan, &stored, DRIFT_WINDOW_CYCLES).unwrap(),
        results
    );
    // And the same as reopening the saved record: its commanded poses stand
    // in for the plan.
    let mut record = new_run_record(&plan, "ABB IRB 2600", "pose meter", Some(8), "2026-12-21");
    record.samples = stored.clone();
    let text = ron::to_string(&record).unwrap();
    let reopened: MeasurementRun = ron::from_str(&text).unwrap();
    assert_eq!(stored_run_results(&reopened).unwrap(), results);
    // An imported table (no commanded poses) reopens with repeatability only.
    record.commanded.clear();
    let imported = stored_run_results(&record).unwrap();
    assert_eq!(imported.repeatability, results.repeatability);
    assert!(imported.accuracy.is_empty() && imported.drift.is_empty());
    // A run with too few samples is an error, not a panic.
    record.samples.truncate(1);
    assert!(stored_run_results(&record).is_err());
}

#[test]
fn thermal_drift_shows_in_the_drift_statistics() {
    // A fast, strong warm-up (10 K, τ = 300 s) so that the walk during the
    // run (≈ 100 s of virtual time) dwarfs the scatter.
    let mut config = VirtualRobotConfig::irb2600(12);
    config.thermal = ThermalDrift {
        delta_t_max_k: 10.0,
        time_constant_s: 300.0,
        expansion_per_k: 12e-6,
    };
    let robot = VirtualRobot::new(config).unwrap();
    let plan = seed_plan(&robot.config().spec);
    let arm = VirtualArm::new(robot);
    let mut observer = Collect::new(None);
    let samples = metered_run(&plan, &arm, VirtualPoseMeter::seed_000(12), &mut observer).unwrap();
    let times: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    let robot = arm.with(|r| r.clone());
    let results = evaluate_run(&plan, &samples, 10).unwrap();
    // Truth: P1's noiseless attained position moves with the link growth
    // between its first and last visit (same commanded joints).
    let q = robot
        .config()
        .spec
        .model
        .inverse(&plan.points[0].base_from_flange(), &robot.joints())
        .unwrap();
    let (t_first, t_last) = (times[0], times[145]);
    let walk_mm = (robot.actual_model_at(t_last).forward(&q).translation.vector
        - robot
            .actual_model_at(t_first)
            .forward(&q)
            .translation
            .vector)
        .norm();
    let d = &results.drift[0];
    println!(
        "P1 drift: true walk {:.4} mm over {:.0} s; fitted trend over run {:.4} mm; d_barycenter {:.4} mm; dRP {:.4} mm; dAP {:.4} mm",
        walk_mm, t_last - t_first, d.trend_over_run_mm, d.d_barycenter_mm, d.d_rp_mm, d.d_ap_mm.unwrap()
    );
    // The slope's own noise over 30 cycles is σ·√(12/(n(n²−1)))·29 ≈ 7 µm
    // per axis; the walk is an exponential, not a line, so allow ±40 %.
    assert!(walk_mm > 0.04, "{walk_mm}");
    assert!((d.trend_over_run_mm / walk_mm - 1.0).abs() < 0.4, "{d:?}");
    assert!(d.d_barycenter_mm > 0.5 * walk_mm, "{d:?}");
}

#[test]
fn samples_group_by_point_in_point_order() {
    let s = |point, cycle| PoseSample {
        point,
        cycle,
        x_mm: 0.0,
        y_mm: 0.0,
        z_mm: 0.0,
        a_deg: 0.0,
        b_deg: 0.0,
        c_deg: 0.0,
        t_s: 0.0,
    };
    let g = samples_by_point(&[s(2, 1), s(1, 1), s(2, 2), s(1, 2)]);
    assert_eq!(g.len(), 2);
    assert_eq!(g[0].point, "P1");
    assert_eq!(
        g[1].samples.iter().map(|a| a.cycle).collect::<Vec<_>>(),
        vec![1, 2]
    );
}

#[test]
fn the_laser_cross_fixture_measures_a_run_as_the_truth_within_its_noise() {
    use crate::sim::lasercross_meter::LaserCrossPoseMeter;
    let spec = crate::sim::robot::models::irb2600();
    let mut plan = seed_plan(&spec);
    // Four cycles keep the rendered-image chain's test short; the meter's
    // effect on RP does not depend on the cycle count.
    plan.moves.retain(|m| m.cycle <= 4);
    plan.cycles = 4;
    let commanded: Vec<_> = plan.points.iter().map(|p| p.base_from_flange()).collect();
    let mut meter = LaserCrossPoseMeter::typical(&commanded, 11).unwrap();
    let arm = VirtualArm::new(VirtualRobot::new(VirtualRobotConfig::irb2600(5)).unwrap());
    let truth = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = truth.clone();
    let mut fixture = instrument(&arm, move |r| {
        seen.lock().unwrap().push(r.actual_flange_pose());
        meter
            .measure(&r.actual_flange_pose())
            .map_err(|e| e.to_string())
    });
    let mut collect = Collect::new(None);
    execute_run(&plan, &mut arm.clone(), &mut fixture, &mut collect).unwrap();
    let truth = truth.lock().unwrap().clone();
    let measured = collect.samples;
    assert_eq!(measured.len(), 20);
    let true_samples: Vec<PoseSample> = measured
        .iter()
        .zip(&truth)
        .map(|(s, pose)| sample_from_pose(s.point, s.cycle, pose, s.t_s))
        .collect();
    let rp = |samples: &[PoseSample]| -> Vec<_> {
        samples_by_point(samples)
            .iter()
            .map(|p| point_repeatability(&p.point, &p.samples).unwrap())
            .collect()
    };
    for (m, t) in rp(&measured).iter().zip(rp(&true_samples)) {
        let d_rp_um = (m.rp_mm - t.rp_mm) * 1e3;
        let d_rpa_arcsec = (m.rp_abc_deg - t.rp_abc_deg).amax() * 3600.0;
        eprintln!(
            "{}: RP true {:.2} µm, laser cross {:.2} µm; max |ΔRPa,b,c| {:.2}″",
            m.point,
            t.rp_mm * 1e3,
            m.rp_mm * 1e3,
            d_rpa_arcsec
        );
        // The chain's noise (≈ 0.5 µm, 0.4″ per component) moves RP by well
        // under a micron; 2 µm and 2″ are beyond 3σ of that effect.
        assert!(d_rp_um.abs() < 2.0, "{}: ΔRP {d_rp_um} µm", m.point);
        assert!(d_rpa_arcsec < 2.0, "{}: ΔRPabc {d_rpa_arcsec}″", m.point);
        assert!(
            t.rp_mm > 0.01,
            "the robot scatter must dominate the meter's"
        );
    }
}
