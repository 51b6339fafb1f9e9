//! The hand-eye session on the virtual cell through the device traits.

use super::*;
use crate::sim::rig::{HandEyeInstrument, HandEyePlan, HandEyeTool, VirtualRig};
use crate::workflows::job::Job;

fn plan(count: usize, seed: u64) -> HandEyePlan {
    HandEyePlan {
        count,
        orientation_spread_deg: 20.0,
        volume_half_extent_mm: HandEyeInstrument::VirtualStereo.volume_half_extent_mm(),
        seed,
    }
}

#[test]
fn the_device_session_measures_what_the_virtual_cell_measures_and_recovers_x() {
    let rig = VirtualRig::new(4);
    let cell = rig
        .handeye_cell(
            "ABB IRB 2600",
            HandEyeTool::SpindleTarget,
            HandEyeInstrument::VirtualStereo,
        )
        .unwrap();
    let plan = plan(20, 4);
    let mut streamed = Vec::new();
    let captured = run_virtual_capture(
        &JobContext::foreground(),
        &cell,
        &plan,
        CaptureSettings {
            resolve_every: 5,
            pause_ms: 0,
        },
        |u| streamed.push(u),
    )
    .unwrap();
    assert_eq!(streamed.len(), 20);
    assert_eq!(captured.rows.len() + captured.skipped.len(), 20);
    // Re-solves after the 5th, 10th, … measured station.
    let solves = streamed.iter().filter(|u| u.solution.is_some()).count();
    assert_eq!(solves, captured.rows.len() / 5);

    // The simulator's own capture loop on the same cell: the same
    // stations and skips (same seeds, same order of draws), so the device
    // path changes nothing.
    let reference = cell.reference_capture(&plan).unwrap();
    let ours: Vec<Result<Station, String>> = streamed
        .iter()
        .map(|u| match &u.outcome {
            Outcome::Captured(r) => Ok(r.station),
            Outcome::Skipped(s) => Err(s.reason.clone()),
        })
        .collect();
    assert_eq!(ours, reference);

    // X from `refined` on ~20 stereo stations: the IRB 2600's kinematic
    // errors (≈0.2 mm) are absorbed in part; X within 1 mm and 0.2°.
    let s = captured.solution.unwrap().unwrap();
    let (dt, da) = pose_error(&s.flange_from_target, &cell.flange_from_target());
    assert!(dt < 1.0 && da < 0.2, "X off by {dt} mm, {da} deg");
}

#[test]
fn a_table_streams_every_station_and_cancel_stops_the_session() {
    let rig = VirtualRig::new(2);
    let cell = rig
        .handeye_cell(
            "UR5e",
            HandEyeTool::TargetPlate,
            HandEyeInstrument::VirtualTracker,
        )
        .unwrap();
    let planned = cell.plan(&plan(12, 2)).unwrap();
    let stations: Vec<Station> = planned.iter().map(|p| p.as_station()).collect();
    let captured = run_capture(
        &JobContext::foreground(),
        StationSource::Table(stations.clone()),
        CaptureSettings {
            resolve_every: 100,
            pause_ms: 0,
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(captured.rows.len(), 12);
    // Noise-free planned stations: X exactly (to rounding).
    let s = captured.solution.unwrap().unwrap();
    let (dt, da) = pose_error(&s.flange_from_target, &cell.flange_from_target());
    assert!(dt < 1e-6 && da < 1e-6, "{dt} {da}");

    // Cancel while the (slowed) session runs: it stops at the next station.
    let job = Job::spawn(
        "capture",
        || {},
        move |ctx| {
            run_capture(
                ctx,
                StationSource::Table(stations),
                CaptureSettings {
                    resolve_every: 1,
                    pause_ms: 50,
                },
                |_| {},
            )
        },
    );
    job.cancel();
    assert_eq!(job.wait(), Err(JobError::Cancelled));
}

#[test]
fn unreachable_and_unseen_stations_are_skipped_with_the_reason() {
    let rig = VirtualRig::new(1);
    let cell = rig
        .handeye_cell(
            "UR5e",
            HandEyeTool::SpindleTarget,
            HandEyeInstrument::VirtualStereo,
        )
        .unwrap();
    let mut devices = cell.devices().unwrap();
    let planned = [
        PlannedMove {
            row: 1,
            base_from_flange: Isometry3::translation(9000.0, 0.0, 0.0),
        },
        PlannedMove {
            row: 2,
            // Reachable, but the targets face away from the cameras.
            base_from_flange: devices.robot.flange_pose(),
        },
    ];
    let captured = run_capture(
        &JobContext::foreground(),
        StationSource::Devices {
            robot: &mut *devices.robot,
            meter: &mut *devices.meter,
            planned: &planned,
            speed_mm_s: cell.speed_mm_s(),
        },
        CaptureSettings {
            resolve_every: 1,
            pause_ms: 0,
        },
        |_| {},
    )
    .unwrap();
    assert!(captured.rows.is_empty());
    assert_eq!(captured.skipped.len(), 2);
    assert!(
        captured.skipped[0].reason.starts_with("unreachable"),
        "{:?}",
        captured.skipped
    );
    assert!(
        captured.skipped[1].reason.contains("visible"),
        "{:?}",
        captured.skipped
    );
    // Nothing to solve on: the error says so instead of a made-up X.
    assert!(matches!(captured.solution, Some(Err(_))));
}
