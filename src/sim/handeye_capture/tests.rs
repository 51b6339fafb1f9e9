use nalgebra::{Matrix6, Vector3};

use super::*;
use crate::pipeline::handeye::{calibrate, HandEyeOptions, Method};
use crate::sim::robot::virtual_robot::{ThermalDrift, TwinErrors, VirtualRobotConfig};
use crate::sim::stereo_rig::StereoRigConfig;

fn spindle_tool() -> ToolTargets {
    ToolTargets::spindle()
}

fn stereo(sigma_px: f64, model: CentreModel) -> MeasuringSystem {
    MeasuringSystem::Stereo {
        config: StereoRigConfig {
            sigma_px,
            seed: 77,
            ..StereoRigConfig::default()
        },
        centre_model: model,
    }
}

/// The IRB 2600 without the actual twin's geometric errors and drift
/// (scatter `joint_sigma_rad` per joint): its only error is repeatability.
fn repeatable_robot(joint_sigma_rad: f64, seed: u64) -> VirtualRobotConfig {
    let mut c = VirtualRobotConfig::irb2600(seed);
    c.twin = TwinErrors {
        joint_offset_sigma_rad: 0.0,
        link_sigma_mm: 0.0,
        twist_sigma_rad: 0.0,
    };
    c.thermal = ThermalDrift::none();
    c.joint_scatter_covariance_rad2 = Matrix6::identity() * joint_sigma_rad.powi(2);
    c
}

fn plan(count: usize, seed: u64) -> CapturePlan {
    CapturePlan {
        count,
        orientation_spread_deg: 15.0,
        volume_half_extent_mm: Vector3::new(200.0, 200.0, 150.0),
        seed,
    }
}

fn run(cell: HandEyeCell, plan: &CapturePlan) -> (Vec<CapturedStation>, Vec<(u64, SkipReason)>) {
    let mut captured = Vec::new();
    let mut skipped = Vec::new();
    for outcome in HandEyeCapture::new(cell, plan).unwrap() {
        match outcome.result {
            Ok(c) => captured.push(c),
            Err(e) => skipped.push((outcome.row, e)),
        }
    }
    (captured, skipped)
}

fn errors(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (
        est.translation.vector - truth.translation.vector,
        (est.rotation * truth.rotation.inverse()).scaled_axis(),
    )
}

#[test]
fn the_cell_faces_the_tool_and_the_plan_is_in_the_volume() {
    let cell = HandEyeCell::facing_tool(
        repeatable_robot(0.0, 1),
        spindle_tool(),
        stereo(0.0, CentreModel::CircleCentre),
    );
    let stations = plan_stations(&cell, &plan(40, 3)).unwrap();
    assert_eq!(stations.len(), 40);
    for s in &stations {
        // The model meas = Y · robot · X holds for the plan by construction.
        let p = cell.meas_from_base * s.base_from_flange * cell.tool.flange_from_target;
        assert!((p.translation.vector - s.meas_from_target.translation.vector).norm() < 1e-9);
        let d = s.meas_from_target.translation.vector - Vector3::new(0.0, 0.0, 2000.0);
        assert!(
            d.x.abs() <= 200.0 && d.y.abs() <= 200.0 && d.z.abs() <= 150.0,
            "{d}"
        );
    }
    // At the working centre the targets face the cameras head-on.
    let n = cell.nominal_meas_from_target() * Vector3::z();
    assert!((n + Vector3::z()).norm() < 1e-12, "{n}");
    // Image "down" is gravity where the line of sight allows.
    let base_from_meas = cell.meas_from_base.inverse();
    let down = base_from_meas.rotation * Vector3::y();
    assert!(down.dot(&-Vector3::z()) > 0.99, "{down}");
}

#[test]
fn noise_free_capture_recovers_x_and_y_exactly() {
    // No pixel noise, no robot errors: every station satisfies the model
    // to the IK and triangulation tolerances, and refined recovers the
    // truth. This pins every convention (frames, inverses, layout).
    let cell = HandEyeCell::facing_tool(
        repeatable_robot(0.0, 1),
        spindle_tool(),
        stereo(0.0, CentreModel::CircleCentre),
    );
    let (x_true, y_true) = (cell.tool.flange_from_target, cell.meas_from_base);
    let (captured, skipped) = run(cell, &plan(30, 5));
    assert!(skipped.is_empty(), "{skipped:?}");
    let stations: Vec<Station> = captured.iter().map(|c| c.station).collect();
    for c in &captured {
        let (dt, dr) = errors(&c.station.meas_from_target, &c.true_meas_from_target);
        assert!(
            dt.norm() < 1e-7 && dr.norm() < 1e-10,
            "row {}: {dt} {dr}",
            c.station.row
        );
        assert_eq!(c.visible_targets, Some(8));
    }
    let s = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    let (xt, xr) = errors(&s.flange_from_target, &x_true);
    let (yt, yr) = errors(&s.meas_from_base, &y_true);
    println!(
        "noise-free capture: |ΔX| {:e} mm {:e} rad, |ΔY| {:e} mm {:e} rad",
        xt.norm(),
        xr.norm(),
        yt.norm(),
        yr.norm()
    );
    assert!(xt.norm() < 1e-6 && yt.norm() < 1e-6, "{xt} {yt}");
    assert!(xr.norm() < 1e-9 && yr.norm() < 1e-9, "{xr} {yr}");
}

#[test]
fn noisy_capture_recovers_x_and_y_within_the_simulated_noise() {
    // Pixel noise 0.02 px and the IRB 2600's repeatability scatter. The
    // simulated noise of a station is what the simulator knows and the fit
    // does not: the residual of the *true* X and Y. Refined's residual RMS
    // must match it (6N residuals, 12 parameters: ratio √(1 − 12/6N)), and
    // X and Y must lie within 4σ of refined's covariance — a covariance
    // built on that same residual scale, so the tolerance is the
    // simulated noise propagated through the station geometry.
    let robot = repeatable_robot(1.18e-5, 4);
    let cell = HandEyeCell::facing_tool(
        robot,
        spindle_tool(),
        stereo(0.02, CentreModel::CircleCentre),
    );
    let (x_true, y_true) = (cell.tool.flange_from_target, cell.meas_from_base);
    let (captured, skipped) = run(cell, &plan(60, 6));
    assert!(skipped.is_empty(), "{skipped:?}");
    let stations: Vec<Station> = captured.iter().map(|c| c.station).collect();
    let n = stations.len() as f64;
    let truth_rms = |f: &dyn Fn(&Station) -> f64| {
        (stations.iter().map(|s| f(s).powi(2)).sum::<f64>() / n).sqrt()
    };
    let true_rms_mm = truth_rms(&|s| {
        (s.meas_from_target.translation.vector
            - (y_true * s.base_from_flange * x_true).translation.vector)
            .norm()
    });
    let s = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    let ratio = s.residual.rms_mm / true_rms_mm / (1.0 - 12.0 / (6.0 * n)).sqrt();
    println!("noisy capture: station noise {true_rms_mm:.4} mm RMS (truth), refined residual {:.4} mm (ratio {ratio:.3})", s.residual.rms_mm);
    // The RMS of 3N = 180 squared components: its relative standard error
    // is ≈ 1/√(2·180) ≈ 5 %; 15 % is three of them.
    assert!((ratio - 1.0).abs() < 0.15, "ratio {ratio}");
    let u = s.uncertainty.expect("refined has a covariance");
    for (name, est, truth, pu) in [
        ("X", &s.flange_from_target, &x_true, &u.flange_from_target),
        ("Y", &s.meas_from_base, &y_true, &u.meas_from_base),
    ] {
        let (dt, dr) = errors(est, truth);
        for k in 0..3 {
            let (st, sr) = (pu.sigma_mm[k], pu.sigma_deg[k].to_radians());
            println!(
                "{name} axis {k}: Δt {:+.4} mm (σ {st:.4}), Δr {:+.2e} rad (σ {sr:.2e})",
                dt[k], dr[k]
            );
            assert!(dt[k].abs() < 4.0 * st, "{name} t{k}: {} vs σ {st}", dt[k]);
            assert!(dr[k].abs() < 4.0 * sr, "{name} r{k}: {} vs σ {sr}", dr[k]);
        }
        // The σ themselves are of the size the noise implies: station
        // noise / √N times a lever factor of order one to ten.
        assert!(
            pu.sigma_mm
                .iter()
                .all(|v| *v < 10.0 * true_rms_mm / n.sqrt()),
            "{name} {:?}",
            pu.sigma_mm
        );
    }
}

#[test]
fn the_robot_reports_its_nominal_pose_not_where_it_is() {
    // The default IRB 2600 twin: joint zeros, links and twists off by
    // 0.02°, 0.2 mm, 0.01° (pose accuracy AP of 0.1–3 mm). The reported
    // flange pose is the command; the true one misses it by the AP. With
    // these errors, refined's residuals are no longer the measurement
    // noise but the robot's accuracy.
    let cell = HandEyeCell::facing_tool(
        VirtualRobotConfig::irb2600(2),
        spindle_tool(),
        stereo(0.02, CentreModel::EllipseCentre),
    );
    let (x_true, y_true) = (cell.tool.flange_from_target, cell.meas_from_base);
    let planned = plan_stations(&cell, &plan(40, 8)).unwrap();
    let (captured, skipped) = run(cell, &plan(40, 8));
    assert!(skipped.is_empty(), "{skipped:?}");
    let mut worst: f64 = 0.0;
    for (c, p) in captured.iter().zip(&planned) {
        let reported_vs_command = (c.station.base_from_flange.translation.vector
            - p.base_from_flange.translation.vector)
            .norm();
        assert!(reported_vs_command < 1e-8, "{reported_vs_command}");
        let miss = (c.true_base_from_flange.translation.vector
            - p.base_from_flange.translation.vector)
            .norm();
        worst = worst.max(miss);
        assert!(
            (0.05..3.0).contains(&miss),
            "row {}: {miss} mm",
            c.station.row
        );
    }
    let stations: Vec<Station> = captured.iter().map(|c| c.station).collect();
    let s = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    let (xt, xr) = errors(&s.flange_from_target, &x_true);
    let (yt, yr) = errors(&s.meas_from_base, &y_true);
    println!(
        "kinematic errors (flange off by up to {worst:.3} mm): residual {:.3} mm / {:.4}°, |ΔX| {:.3} mm {:.4}°, |ΔY| {:.3} mm {:.4}°",
        s.residual.rms_mm,
        s.residual.rms_deg,
        xt.norm(),
        xr.norm().to_degrees(),
        yt.norm(),
        yr.norm().to_degrees()
    );
    // The residual now reflects the accuracy errors (≫ the ~0.02 mm of
    // the noise alone) and is bounded by them.
    assert!(
        s.residual.rms_mm > 0.03 && s.residual.rms_mm < worst,
        "{}",
        s.residual.rms_mm
    );
}

#[test]
fn stations_without_enough_visible_targets_are_skipped_and_named() {
    // ±50° spreads turn some target sets far enough from the cameras that
    // fewer than 4 targets stay within the 60° view limit.
    let cell = HandEyeCell::facing_tool(
        repeatable_robot(0.0, 1),
        spindle_tool(),
        stereo(0.02, CentreModel::EllipseCentre),
    );
    let wide = CapturePlan {
        orientation_spread_deg: 50.0,
        ..plan(60, 9)
    };
    let check: Vec<_> = plan_stations(&cell, &wide)
        .unwrap()
        .iter()
        .map(|p| (p.row, check_planned(&cell, p)))
        .collect();
    let (captured, skipped) = run(cell.clone(), &wide);
    assert_eq!(captured.len() + skipped.len(), 60);
    let too_few: Vec<u64> = skipped
        .iter()
        .filter_map(|(row, e)| {
            matches!(e, SkipReason::TooFewTargets { visible, needed: 4, total: 8 } if *visible < 4)
                .then_some(*row)
        })
        .collect();
    println!("±50°: {} captured, skipped {skipped:?}", captured.len());
    assert!(!too_few.is_empty(), "{skipped:?}");
    // No captured station used fewer than the required targets, and the
    // plan check foresaw every skip (no robot errors here: the true pose
    // is the planned one).
    assert!(captured
        .iter()
        .all(|c| c.visible_targets.is_some_and(|n| n >= 4)));
    for (row, e) in &skipped {
        let foreseen = &check.iter().find(|(r, _)| r == row).unwrap().1;
        assert_eq!(foreseen.as_ref().err(), Some(e), "row {row}");
    }
    // Far outside the image: a 3 m wide volume puts targets off the sensor.
    let huge = CapturePlan {
        volume_half_extent_mm: Vector3::new(1500.0, 1500.0, 100.0),
        ..plan(20, 10)
    };
    let mut cell_far = cell;
    cell_far.robot = VirtualRobotConfig::irb2600(1);
    let (_, skipped) = run(cell_far, &huge);
    assert!(
        skipped
            .iter()
            .any(|(_, e)| matches!(e, SkipReason::TooFewTargets { .. })
                || matches!(e, SkipReason::Unreachable(_))),
        "{skipped:?}"
    );
}

#[test]
fn unreachable_stations_are_skipped() {
    // A volume 2 m deep reaches beyond the IRB 2600's 1.65 m.
    let cell = HandEyeCell::facing_tool(
        repeatable_robot(0.0, 1),
        spindle_tool(),
        stereo(0.0, CentreModel::CircleCentre),
    );
    let deep = CapturePlan {
        volume_half_extent_mm: Vector3::new(100.0, 100.0, 1000.0),
        ..plan(30, 11)
    };
    let (captured, skipped) = run(cell, &deep);
    assert!(
        skipped
            .iter()
            .any(|(_, e)| matches!(e, SkipReason::Unreachable(_))),
        "{skipped:?}"
    );
    assert!(!captured.is_empty());
}

#[test]
fn the_tracker_measures_the_probe_and_skips_it_turned_away() {
    let tracker = MeasuringSystem::Tracker {
        sigma_mm: 0.0,
        sigma_deg: 0.0,
        distance_mm: 4000.0,
        seed: 3,
    };
    let cell = HandEyeCell::facing_tool(repeatable_robot(0.0, 1), spindle_tool(), tracker);
    let (x_true, y_true) = (cell.tool.flange_from_target, cell.meas_from_base);
    let (captured, skipped) = run(cell.clone(), &plan(20, 12));
    assert!(skipped.is_empty());
    let stations: Vec<Station> = captured.iter().map(|c| c.station).collect();
    let s = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    assert!(errors(&s.flange_from_target, &x_true).0.norm() < 1e-6);
    assert!(errors(&s.meas_from_base, &y_true).0.norm() < 1e-6);
    let mut narrow = cell;
    narrow.max_view_angle_deg = 10.0;
    let (_, skipped) = run(narrow, &plan(20, 12));
    assert!(
        skipped
            .iter()
            .any(|(_, e)| matches!(e, SkipReason::ProbeTurnedAway { .. })),
        "{skipped:?}"
    );
}

#[test]
fn bad_settings_are_refused() {
    let cell = HandEyeCell::facing_tool(
        repeatable_robot(0.0, 1),
        spindle_tool(),
        stereo(0.0, CentreModel::CircleCentre),
    );
    let mut few = cell.clone();
    few.tool.layout.truncate(2);
    assert!(matches!(
        HandEyeCapture::new(few, &plan(5, 1)).err(),
        Some(CaptureError::TooFewToolTargets {
            found: 2,
            needed: 4
        })
    ));
    let mut low = cell.clone();
    low.min_targets = 2;
    assert!(matches!(
        HandEyeCapture::new(low, &plan(5, 1)).err(),
        Some(CaptureError::TooFewToolTargets { .. })
    ));
    let bad_spread = CapturePlan {
        orientation_spread_deg: -1.0,
        ..plan(5, 1)
    };
    assert_eq!(
        HandEyeCapture::new(cell.clone(), &bad_spread).err(),
        Some(CaptureError::BadParameter("orientation spread"))
    );
    let mut bad_noise = cell.clone();
    bad_noise.system = stereo(f64::NAN, CentreModel::CircleCentre);
    assert!(matches!(
        HandEyeCapture::new(bad_noise, &plan(5, 1)).err(),
        Some(CaptureError::Stereo(_))
    ));
    let mut bad_speed = cell;
    bad_speed.speed_mm_s = f64::INFINITY;
    assert_eq!(
        HandEyeCapture::new(bad_speed, &plan(5, 1)).err(),
        Some(CaptureError::BadParameter("speed"))
    );
}
