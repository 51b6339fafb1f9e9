//! Speed of the whole laser-cross chain (issue #7): three camera images of
//! a pose → three crosses → screen crosses → 6-DoF deviation against an
//! already measured reference. Goal: ≤ 10 ms on one core for 1280x960
//! images. Measured at that size (a 64 x 48 mm field at 20 px/mm) and at
//! the default rig's 2448x2048 camera. Rendering is outside the timing.
//!
//! Measured 2026-12-12 (wall clock, shared 2-core machine, medians):
//! 1280x960: three images 4.0 ms, six images 7.7 ms; 2448x2048: three
//! images 10.2 ms, six images 20.3 ms. The cross search dominates; the
//! mapping and the inverse take ~0.1 ms.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::lasercross::chain::{
    deviation_from_found, deviation_from_images, find_crosses, ChainOptions,
};
use poselab::pipeline::lasercross::image_from_screen::ImageFromScreen;
use poselab::pipeline::lasercross::inverse::CrossNoise;
use poselab::pipeline::lasercross::rig::{LaserCrossRig, DEFAULT_PX_PER_MM};
use poselab::sim::lasercross_images::{render_rig_images, CrossLook};
use poselab::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};

fn rig_with_camera(width: u32, height: u32) -> LaserCrossRig {
    let mut rig = LaserCrossRig::default_rig();
    for s in rig.screens.iter_mut() {
        s.image_from_screen = ImageFromScreen::square_on(width, height, DEFAULT_PX_PER_MM);
        s.half_extent_mm = [
            width as f64 / 2.0 / DEFAULT_PX_PER_MM,
            height as f64 / 2.0 / DEFAULT_PX_PER_MM,
        ];
    }
    rig
}

fn chain(c: &mut Criterion) {
    let options = ChainOptions::default();
    let look = CrossLook::default();
    for (w, h) in [(1280u32, 960u32), (2448, 2048)] {
        let sim = VirtualLaserCrossRig::new(
            rig_with_camera(w, h),
            &RigErrors::typical(),
            CrossNoise::default(),
            1,
        )
        .expect("virtual rig");
        let reference = render_rig_images(
            &sim,
            &pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()),
            &look,
            1,
        )
        .expect("reference images");
        let current = render_rig_images(
            &sim,
            &pose_from_xyz_abc(Vector3::new(5.0, -3.0, 2.0), Vector3::new(0.5, -0.3, 0.8)),
            &look,
            2,
        )
        .expect("current images");
        let found_reference =
            find_crosses(reference.images.each_ref(), &options.cross).expect("reference crosses");
        let mut group = c.benchmark_group(format!("lasercross_chain_{w}x{h}"));
        group.sample_size(20);
        group.bench_function("three images to deviation (reference known)", |b| {
            b.iter(|| {
                let found = find_crosses(black_box(current.images.each_ref()), &options.cross)
                    .expect("crosses");
                deviation_from_found(&sim.nominal, &found_reference, &found, &options)
                    .expect("deviation")
            })
        });
        group.bench_function("six images to deviation", |b| {
            b.iter(|| {
                deviation_from_images(
                    &sim.nominal,
                    black_box(reference.images.each_ref()),
                    black_box(current.images.each_ref()),
                    &options,
                )
                .expect("deviation")
            })
        });
        group.finish();
    }
}

criterion_group!(benches, chain);
criterion_main!(benches);
