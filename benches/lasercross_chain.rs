//! Speed of the whole laser-cross chain (issue #7): three camera images of
//! a pose → three crosses → screen crosses → 6-DoF deviation against an
//! already measured reference. Goal: ≤ 10 ms on one core. Measured at the
//! default rig's 2448x2048 camera (what a new user gets) with the chain's
//! default options, at 2448x2048 with every section and the stripe
//! module's scan step (the settings before the chain chose its own, see
//! `src/pipeline/lasercross/chain.rs`), and at 1280x960 (a 64 x 48 mm
//! field at 20 px/mm). Rendering is outside the timing.
//!
//! Measured in *thread CPU time* (`iter_custom` with
//! CLOCK_THREAD_CPUTIME_ID): the goal is a single-core processing time, and
//! on the shared 2-core machine wall time mostly measures the other
//! processes.
//!
//! Measured 2026-12-13 (thread CPU time, medians, the shared 2-core machine
//! under a load average of ~10 from other builds): three images to a
//! deviation 9.2 ms at 2448x2048 with the chain's defaults (six images
//! 19.7 ms), 16.5 ms with every section and the stripe module's scan step
//! (27.6 ms), 2.95 ms at 1280x960 (6.1 ms). The same "every section" case
//! measured 10.2 ms (wall clock) on the quieter machine of 2026-12-12, so
//! the default rig's chain takes about 5.7 ms on an unshared core. The
//! cross search dominates; the mapping and the inverse take ~0.3 ms.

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
use poselab::pipeline::stripe::CrossParams;
use poselab::sim::lasercross_images::{render_rig_images, CrossLook};
use poselab::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};

#[path = "lasercross_common/cpu_time.rs"]
mod cpu_time;
use cpu_time::cpu_time_of;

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
    let look = CrossLook::default();
    let every_section = ChainOptions {
        cross: CrossParams::default(),
        // The stripe module's own scan step (capped at 32 px).
        scan_lines: 0,
        ..ChainOptions::default()
    };
    let cases = [
        (
            "2448x2048 (default rig)",
            2448u32,
            2048u32,
            ChainOptions::default(),
        ),
        ("2448x2048 every section", 2448, 2048, every_section),
        ("1280x960", 1280, 960, ChainOptions::default()),
    ];
    for (name, w, h, options) in cases {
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
            find_crosses(reference.images.each_ref(), &options).expect("reference crosses");
        let mut group = c.benchmark_group(format!("lasercross_chain {name}"));
        group.sample_size(20);
        group.bench_function("three images to deviation (reference known)", |b| {
            b.iter_custom(|iters| {
                cpu_time_of(iters, || {
                    let found = find_crosses(black_box(current.images.each_ref()), &options)
                        .expect("crosses");
                    black_box(
                        deviation_from_found(&sim.nominal, &found_reference, &found, &options)
                            .expect("deviation"),
                    );
                })
            })
        });
        group.bench_function("six images to deviation", |b| {
            b.iter_custom(|iters| {
                cpu_time_of(iters, || {
                    black_box(
                        deviation_from_images(
                            &sim.nominal,
                            black_box(reference.images.each_ref()),
                            black_box(current.images.each_ref()),
                            &options,
                        )
                        .expect("deviation"),
                    );
                })
            })
        });
        group.finish();
    }
}

criterion_group!(benches, chain);
criterion_main!(benches);
