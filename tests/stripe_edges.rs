//! Crosses near the image border, with short arms, tilted up to ±10°.

use poselab::pipeline::stripe::{find_cross, CrossParams};
use poselab::sim::stripe_render::{render_cross, CrossScene};

#[test]
fn explore_edges() {
    let mut fails = Vec::new();
    let mut n = 0;
    for &(cx, cy) in &[
        (30.0, 480.0),
        (1250.0, 480.0),
        (640.0, 25.0),
        (640.0, 935.0),
        (40.0, 40.0),
        (1240.0, 920.0),
        (60.0, 900.0),
        (1200.0, 70.0),
        (15.0, 15.0),
        (100.0, 480.0),
        (640.0, 100.0),
    ] {
        for &tilt in &[-10.0, -5.0, 0.0, 3.0, 10.0] {
            for &(sigma, peak) in &[
                (1.5, 120.0),
                (3.0, 400.0),
                (5.0, 400.0),
                (1.5, 400.0),
                (5.0, 150.0),
            ] {
                n += 1;
                let mut s = CrossScene::typical(n);
                s.center_x_px = cx + 0.3;
                s.center_y_px = cy + 0.7;
                s.h_angle_deg = tilt;
                s.v_angle_deg = tilt + 0.5;
                s.h_sigma_px = sigma;
                s.v_sigma_px = sigma;
                s.h_peak_gray = peak;
                s.v_peak_gray = peak;
                s.sensor.speckle_contrast = 0.05;
                let img = render_cross(&s).unwrap();
                match find_cross(&img, &CrossParams::default()) {
                    Ok(r) => {
                        let g = r.geometry;
                        let e =
                            (g.center_x_px - s.center_x_px).hypot(g.center_y_px - s.center_y_px);
                        if e > 0.05 {
                            fails.push(format!(
                                "({cx},{cy}) tilt {tilt} σ {sigma} peak {peak}: error {e:.3} {:?}",
                                r.warnings
                            ));
                        }
                    }
                    Err(e) => fails.push(format!(
                        "({cx},{cy}) tilt {tilt} σ {sigma} peak {peak}: {e}"
                    )),
                }
            }
        }
    }
    println!("{} of {n} failed", fails.len());
    for f in &fails {
        println!("{f}");
    }
}
