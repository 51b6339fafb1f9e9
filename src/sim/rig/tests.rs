//! The rig factory: its devices share one physical state, and its seeds are
//! the streams the workbench has always used.

use super::*;
use crate::sim::robot::virtual_robot::VirtualRobotConfig;

#[test]
fn the_meter_observes_the_robot_it_was_built_with() {
    let rig = VirtualRig::new(7);
    assert_eq!(
        robot_models(),
        vec![
            "ABB IRB 2600-12/1.65".to_string(),
            "Universal Robots UR5e".to_string()
        ]
    );
    assert_eq!(
        resolve_robot_model("ur5E").unwrap(),
        "Universal Robots UR5e"
    );
    assert_eq!(
        resolve_robot_model("ABB IRB 2600").unwrap(),
        "ABB IRB 2600-12/1.65"
    );
    for vague in ["", "R", "KUKA"] {
        assert_eq!(
            resolve_robot_model(vague),
            Err(RigError::UnknownRobot(vague.into()))
        );
    }
    let mut cell = rig
        .iso9283_devices("UR5e", PoseMeterKind::PoseMeter, &[])
        .unwrap();
    let sheet = cell.robot.data_sheet();
    assert_eq!(sheet.model, "Universal Robots UR5e");
    let target = pose_from_centre(&sheet.working_centre_mm, &sheet.test_orientation_abc_deg);
    cell.robot.move_absolute(&target, 250.0).unwrap();
    assert!(cell.robot.last_motion_time_s() > 0.0);
    assert_eq!(cell.robot.joint_positions_rad().len(), 6);
    // The reading is the actual pose (the robot's twin and scatter, within
    // about a tenth of a mm of the command) plus the meter's 0.75 µm noise,
    // not the controller's nominal pose.
    let Reading::Pose {
        meas_from_probe,
        sigma_mm,
        ..
    } = cell.meter.read().unwrap()
    else {
        panic!("a pose meter reads poses");
    };
    assert!((sigma_mm.unwrap() - 0.75e-3).abs() < 1e-12);
    let reported = cell.robot.flange_pose();
    let miss_mm = (meas_from_probe.translation.vector - reported.translation.vector).norm();
    assert!(miss_mm > 1e-3 && miss_mm < 2.0, "{miss_mm}");
    // The same robot on its own, same seed: the same actual pose.
    let mut alone = VirtualRobot::new(VirtualRobotConfig::ur5e(7)).unwrap();
    alone.move_absolute(&target, 250.0).unwrap();
    let d =
        (alone.actual_flange_pose().translation.vector - meas_from_probe.translation.vector).norm();
    assert!(d < 5.0 * 0.75e-3 * 3f64.sqrt(), "{d}");
}

fn pose_from_centre(centre: &Vector3<f64>, abc_deg: &Vector3<f64>) -> Isometry3<f64> {
    crate::pipeline::geometry::pose::pose_from_xyz_abc(*centre, *abc_deg)
}

#[test]
fn unknown_robots_are_refused_by_name() {
    let e = VirtualRig::new(1).robot("KUKA KR 16").err().unwrap();
    assert_eq!(e, RigError::UnknownRobot("KUKA KR 16".into()));
    assert!(e.to_string().contains("ABB IRB 2600"), "{e}");
}

#[test]
fn the_truth_is_the_scatter_models_repeatability() {
    use crate::pipeline::iso9283::{plan_test, TestPlanRequest};
    let spec = crate::sim::robot::models::irb2600();
    let request = TestPlanRequest::seed_layout(
        spec.working_centre_mm,
        spec.test_orientation_abc_deg,
        spec.max_speed_mm_s,
        spec.rated_payload_kg,
        800.0,
    );
    let plan = plan_test(&request, &spec).unwrap();
    let cell = VirtualRig::new(3)
        .iso9283_devices("ABB IRB 2600", PoseMeterKind::PoseMeter, &[])
        .unwrap();
    let truth = cell.truth.repeatability(&plan, 4000).unwrap();
    assert_eq!(truth.len(), 5);
    // The IRB 2600's data sheet states RP 0.04 mm; the scatter model is set
    // to it near the working centre (virtual_robot tests), so every point
    // lies within a factor 2 of it.
    for p in &truth {
        assert!((0.02..0.08).contains(&p.rp_mm), "{}: {}", p.point, p.rp_mm);
    }
}
