//! Screen calibration from dot-grid images on the virtual laser-cross rig
//! (issue #7 item 4): each screen's true camera (scale error, residual
//! lens distortion) sees the default 5 mm dot grid; the calibrated map
//! must match the true map over the screen's active area within the
//! uncertainty propagated from the dot localisation noise.
//!
//! The tolerance is 4 propagated sigmas plus the localiser's own
//! noise-free error, 0.002 px for point-line (the σ = 0 column of the
//! accuracy table in `src/pipeline/targets/mod.rs`): that error depends on
//! the dot's sub-pixel phase, and with a pitch of almost exactly 100 px
//! the phase drifts slowly across the grid, so it does not average out
//! like noise and the residual scatter underestimates its effect on the
//! map (over four seeds the worst raster point was 2.1–4.8 propagated
//! sigmas from the truth, 0.05–0.26 µm).

use nalgebra::Vector2;
use poselab::pipeline::lasercross::dot_grid::{
    calibrate_screen_from_image, DotGridOptions, DotGridSpec,
};
use poselab::pipeline::lasercross::image_from_screen::ImageFromScreen;
use poselab::pipeline::lasercross::ScreenId;
use poselab::sim::lasercross_rig::VirtualLaserCrossRig;
use poselab::sim::screen_dot_grid::{default_look, render_screen_dot_grid};

/// The noise-free centre error of point-line localisation (px).
const LOCALISER_PX: f64 = 0.002;

/// The screen-µm difference of `a` from `truth` at `s`.
fn error_um(a: &ImageFromScreen, truth: &ImageFromScreen, s: Vector2<f64>) -> Vector2<f64> {
    let (t, jac) = truth.map_with_jacobian(s).unwrap();
    jac.try_inverse().unwrap() * (a.image_from_screen(s).unwrap() - t) * 1000.0
}

#[test]
fn every_screen_of_the_virtual_rig_calibrates_to_its_true_map() {
    let sim = VirtualLaserCrossRig::typical(3).unwrap();
    let spec = DotGridSpec::default();
    for id in ScreenId::ALL {
        let i = id.index();
        let grid = render_screen_dot_grid(&sim, id, &spec, &default_look(), 21).unwrap();
        let cal =
            calibrate_screen_from_image(&grid.image, &spec, &DotGridOptions::default()).unwrap();
        assert!(cal.warnings.is_empty(), "{id}: {:?}", cal.warnings);
        let c = &cal.calibration;
        let screen = &sim.truth.screens[i];
        let truth = &screen.image_from_screen;
        let believed = &sim.nominal.screens[i].image_from_screen;
        let [ha, hb] = screen.half_extent_mm;
        let (mut before, mut after, mut worst_ratio) = (0.0f64, 0.0f64, 0.0f64);
        let mut worst_excess_um = f64::NEG_INFINITY;
        let mut s = Vector2::new(-ha, -hb);
        while s.y <= hb {
            s.x = -ha;
            while s.x <= ha {
                before = before.max(error_um(believed, truth, s).norm());
                let e = error_um(&c.image_from_screen, truth, s);
                after = after.max(e.norm());
                // The propagated 1σ of the fitted map at s, on the screen.
                let cov = c.image_covariance_px2(s).unwrap();
                let (_, jac) = truth.map_with_jacobian(s).unwrap();
                let inv = jac.try_inverse().unwrap();
                let cov_um = inv * cov * inv.transpose() * 1e6;
                let sigma_um = ((cov_um[(0, 0)] + cov_um[(1, 1)]) / 2.0).sqrt();
                worst_ratio = worst_ratio.max(e.norm() / sigma_um);
                let localiser_um = LOCALISER_PX * (inv * Vector2::new(1.0, 0.0)).norm() * 1000.0;
                worst_excess_um = worst_excess_um.max(e.norm() - 4.0 * sigma_um - localiser_um);
                s.x += 2.0;
            }
            s.y += 2.0;
        }
        let d = c.image_from_screen.distortion;
        let k1_true = truth.distortion.k1;
        println!(
            "screen {id}: {} dots ({} partial), RMS {:.4} px = {:.3} µm, max {:.3} µm; \
             k1 {:+.5} ± {:.5} (true {k1_true:+.5}); map error over ±{ha:.0} x ±{hb:.0} mm: \
             believed {before:.2} µm, calibrated {after:.3} µm = {worst_ratio:.2} σ; \
             locate {:.1} ms, order {:.2} ms, fit {:.1} ms",
            c.dots,
            cal.partial,
            c.rms_px,
            c.rms_um,
            c.max_residual_um,
            d.k1,
            c.parameter_sigma[8],
            cal.timing.locate_ms,
            cal.timing.order_ms,
            cal.timing.fit_ms
        );
        assert!(c.dots > 450, "{id}: {} dots", c.dots);
        // Localisation noise ~0.005 px per axis on 20 px dots: 0.25 µm.
        assert!(c.rms_um < 0.6, "{id}: {} µm", c.rms_um);
        assert!(
            worst_excess_um <= 0.0,
            "{id}: {worst_excess_um} µm over the tolerance"
        );
        assert!(after < 1.0, "{id}: {after} µm");
        // The uncalibrated belief is tens of µm off (scale error 3e-4 over
        // 60 mm is 18 µm, the lens ~20 µm at the edge).
        assert!(before > 10.0 * after, "{id}: {before} vs {after}");
        assert!(
            (d.k1 - k1_true).abs() < 4.0 * c.parameter_sigma[8],
            "{id}: k1 {} vs {k1_true}",
            d.k1
        );
    }
}
