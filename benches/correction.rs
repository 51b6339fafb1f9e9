//! One step of the online correction loop after rendering (issue goal
//! ≤ 5 ms on one core): two 2048x1536 frames → targets (point-line) →
//! identification → triangulation → rigid fits of the spindle and the
//! fixture → relative error → eq. 15 flange command → safety limits
//! (release build: `cargo bench --no-default-features --bench correction`).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use poselab::pipeline::correction::{flange_command, SafetyLimits};
use poselab::sim::rig::DrillingCellSpec;
use poselab::workflows::correction_run::measure::error_of;
use poselab::workflows::correction_run::{prepare, virtual_cell};
use poselab::workflows::job::JobContext;
use std::hint::black_box;

fn bench_loop_step(c: &mut Criterion) {
    let cell = virtual_cell(&DrillingCellSpec::ur5e_default(), Some(1)).expect("cell");
    let prepared = prepare(&JobContext::foreground(), &cell).expect("prepared");
    let mut devices = cell.devices().expect("devices");
    let frames: Vec<_> = devices
        .cameras
        .iter_mut()
        .map(|camera| camera.grab().expect("frame"))
        .collect();
    let images = [&frames[0].image, &frames[1].image];
    let mut meter = prepared.meter.clone();
    let x = prepared.flange_from_spindle;
    let flange = devices.robot.flange_pose();
    // The tracked poses of the previous step.
    let first = meter
        .measure(
            images,
            &(prepared.meas_from_base * flange * x),
            &cell.fixture_design_pose(),
        )
        .expect("both sets seen");
    let limits = SafetyLimits::around(
        flange.translation.vector,
        Vector3::from_element(100.0),
        5.0,
        2.0,
    );
    let desired = devices.fixture_from_spindle_desired;
    c.bench_function("correction loop step (2 frames after rendering)", |b| {
        b.iter(|| {
            let m = meter
                .measure(
                    black_box(images),
                    &first.meas_from_spindle,
                    &first.meas_from_fixture,
                )
                .expect("measured");
            let e = error_of(&m, &desired).expect("error");
            let command = flange_command(&x, &e.measured_from_desired()).expect("command");
            black_box(limits.limit(&flange, &command).expect("within limits"))
        })
    });
}

criterion_group!(benches, bench_loop_step);
criterion_main!(benches);
