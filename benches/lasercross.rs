//! Speed of the laser-cross inverse: crosses of the three screens to the
//! 6-DoF deviation (two pose solves, covariance, redundancy check). The
//! whole image chain has 10 ms; this part should take well under 1 ms.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::lasercross::inverse::{
    measure_deviation, solve_pose_from_crosses, weighted_crosses, CrossNoise, InverseOptions,
};
use poselab::sim::lasercross_rig::VirtualLaserCrossRig;

fn inverse(c: &mut Criterion) {
    let mut sim = VirtualLaserCrossRig::typical(1).expect("virtual rig");
    let rig = sim.nominal.clone();
    let reference = sim
        .observe(&pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()))
        .expect("reference crosses");
    let current = sim
        .observe(&pose_from_xyz_abc(
            Vector3::new(20.0, -10.0, 5.0),
            Vector3::new(2.0, -1.0, 3.0),
        ))
        .expect("current crosses");
    let noise = CrossNoise::default();
    let options = InverseOptions::default();
    c.bench_function(
        "lasercross deviation (2 poses, covariance, redundancy)",
        |b| {
            b.iter(|| {
                measure_deviation(
                    black_box(&rig),
                    black_box(&reference),
                    black_box(&current),
                    &noise,
                    &options,
                )
                .expect("deviation")
            })
        },
    );
    let geometry = rig.geometry().expect("geometry");
    let observed = weighted_crosses(&rig, &current, &noise).expect("crosses");
    c.bench_function("lasercross single pose solve", |b| {
        b.iter(|| {
            solve_pose_from_crosses(black_box(&geometry), black_box(&observed), &options)
                .expect("pose")
        })
    });
}

criterion_group!(benches, inverse);
criterion_main!(benches);
