//! ISO 9283 speed goals: statistics of a 5 × 30 table, the repeatability
//! CLI on a 150-row CSV, one inverse kinematics solve, and a whole 5 × 30
//! run on the virtual IRB 2600 (acceptance: well under 10 s in release).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use poselab::cli::repeatability::repeatability_output;
use poselab::cli::OutputFormat;
use poselab::devices::{InstrumentInfo, InstrumentKind};
use poselab::formats::measurement_csv::samples_to_csv;
use poselab::pipeline::iso9283::{plan_test, TestPlan, TestPlanRequest};
use poselab::project::PoseSample;
use poselab::sim::pose_meter::VirtualPoseMeter;
use poselab::sim::rig::VirtualArm;
use poselab::sim::robot::virtual_robot::{VirtualRobot, VirtualRobotConfig};
use poselab::workflows::repeatability_run::{
    evaluate_run, execute_run, samples_by_point, RunObserver,
};

struct Keep(Vec<PoseSample>);

impl RunObserver for Keep {
    fn sample(&mut self, sample: &PoseSample) -> Result<(), String> {
        self.0.push(*sample);
        Ok(())
    }
    fn progress(&mut self, _: usize, _: usize) {}
    fn cancelled(&self) -> bool {
        false
    }
}

fn plan(robot: &VirtualRobot) -> TestPlan {
    let spec = &robot.config().spec;
    let request = TestPlanRequest::seed_layout(
        spec.working_centre_mm,
        spec.test_orientation_abc_deg,
        spec.max_speed_mm_s,
        spec.rated_payload_kg,
        800.0,
    );
    plan_test(&request, spec).expect("plan")
}

/// The session on a fresh copy of `robot`, measured by the seed-000 pose
/// meter through the device traits.
fn run(robot: &VirtualRobot, plan: &TestPlan) -> Vec<PoseSample> {
    let arm = VirtualArm::new(robot.clone());
    let mut tracker = VirtualPoseMeter::seed_000(1);
    let info = InstrumentInfo {
        kind: InstrumentKind::LaserTracker,
        name: "bench meter".into(),
    };
    let mut meter = arm.observer(info, 0.75e-3, 1.0 / 3600.0, move |r| {
        Ok(tracker.measure(&r.actual_flange_pose()))
    });
    let mut keep = Keep(Vec::with_capacity(150));
    execute_run(plan, &mut arm.clone(), &mut meter, &mut keep).expect("run")
}

fn benches(c: &mut Criterion) {
    let robot = VirtualRobot::new(VirtualRobotConfig::irb2600(1)).expect("robot");
    let the_plan = plan(&robot);
    let samples = run(&robot, &the_plan);

    c.bench_function("iso9283/statistics_5x30", |b| {
        let points = samples_by_point(&samples);
        b.iter(|| poselab::pipeline::iso9283::repeatability(black_box(&points)).expect("stats"))
    });

    let csv = samples_to_csv(&samples);
    c.bench_function("iso9283/cli_json_150_rows", |b| {
        b.iter(|| repeatability_output(black_box(&csv), "m.csv", OutputFormat::Json).expect("cli"))
    });

    let spec = robot.config().spec.clone();
    let target: Isometry3<f64> = the_plan.points[3].base_from_flange();
    c.bench_function("iso9283/inverse_kinematics_from_home", |b| {
        b.iter(|| {
            spec.model
                .inverse(black_box(&target), &spec.home_joints_rad)
                .expect("ik")
        })
    });

    c.bench_function("iso9283/plan_largest_cube", |b| {
        b.iter(|| plan(black_box(&robot)))
    });

    c.bench_function("iso9283/virtual_run_5x30_with_evaluation", |b| {
        b.iter(|| {
            let s = run(&robot, &the_plan);
            evaluate_run(&the_plan, &s, 10).expect("evaluate")
        })
    });
}

criterion_group!(iso9283, benches);
criterion_main!(iso9283);
