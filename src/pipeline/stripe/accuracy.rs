//! Accuracy studies of the cross pipeline on the synthetic renderer.

use super::*;
use crate::sim::stripe_render::{render_cross, CrossScene};

#[test]
fn explore() {
    for method in CenterMethod::ALL {
        let mut se = (0.0, 0.0, 0.0);
        let n = 5;
        for seed in 0..n {
            let mut scene = CrossScene::typical(seed);
            scene.center_x_px += seed as f64 * 0.137;
            scene.center_y_px -= seed as f64 * 0.071;
            scene.h_angle_deg = -2.0 + seed as f64 * 0.9;
            scene.v_angle_deg = scene.h_angle_deg + 0.3;
            let t = scene.truth();
            let img = render_cross(&scene).unwrap();
            let params = CrossParams {
                method,
                ..Default::default()
            };
            let r = find_cross(&img, &params).unwrap();
            let g = r.geometry;
            let (dx, dy, dt) = (
                g.center_x_px - t.center_x_px,
                g.center_y_px - t.center_y_px,
                g.tilt_deg - t.tilt_deg,
            );
            println!("{:?} seed {seed}: dx {dx:+.4} dy {dy:+.4} dt {dt:+.5} sx {:.4} sy {:.4} st {:.5} h {} v {} warn {:?}", method, g.sigma_center_x_px, g.sigma_center_y_px, g.sigma_tilt_deg, r.h_line.points_used, r.v_line.points_used, r.warnings);
            se.0 += dx * dx + dy * dy;
            se.1 += dt * dt;
        }
        println!(
            "{:?}: centre rms {:.4} tilt rms {:.5}",
            method,
            (se.0 / n as f64).sqrt(),
            (se.1 / n as f64).sqrt()
        );
    }
}
