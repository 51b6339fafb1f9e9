//! Writes independent, seeded hand-eye station sets from the virtual rig
//! for comparisons with other implementations
//! (`scripts/compare_opencv_handeye.py`).
//!
//! ```sh
//! cargo run --release --no-default-features --example handeye_station_sets -- \
//!     OUT_DIR [--sets 50] [--stations 40] [--seed 1] [--robot repeatable|actual]
//! ```
//!
//! Each set is one capture of `sim::handeye_capture` with its own seeds:
//! the virtual IRB 2600 moves to 40 planned stations (±15° in a 400 x 400 x
//! 300 mm volume 2 m in front of the stereo system), the stereo system
//! observes the spindle's eight targets (0.02 px, ellipse centres),
//! triangulates them and fits the set pose. `--robot repeatable` (the
//! default) gives the robot only its repeatability scatter (RP ≈ 0.04 mm:
//! the random part of a real robot's error, as on a kinematically
//! calibrated arm); `--robot actual` adds the actual twin's geometric
//! errors and thermal drift (pose accuracy 0.1–3 mm), which no hand-eye
//! method can remove.
//!
//! Output: `OUT_DIR/set_NNN.csv` in the FORMATS.md `handeye` layout, an
//! independent capture of 40 more stations in the same cell for checking
//! predictions, `OUT_DIR/set_NNN_check.csv`, and `OUT_DIR/truth.json`,
//! `{"robot": .., "sets": [{"file", "check_file", "stations", "skipped",
//! "x": pose, "y": pose}]}` with X = flange_from_target and Y =
//! meas_from_base as FORMATS.md poses (mm, quaternion w x y z).

use std::path::PathBuf;

use poselab::formats::station_csv::write_stations;
use poselab::pipeline::geometry::pose::PoseRecord;
use poselab::pipeline::handeye::Station;
use poselab::sim::handeye_capture::{
    capture_stations, spindle_stereo_cell, CapturePlan, HandEyeCell,
};
use serde::Serialize;

#[derive(Serialize)]
struct SetTruth {
    file: String,
    check_file: String,
    stations: usize,
    skipped: usize,
    x: PoseRecord,
    y: PoseRecord,
}

#[derive(Serialize)]
struct Truth {
    robot: String,
    sets: Vec<SetTruth>,
}

struct Args {
    out: PathBuf,
    sets: usize,
    stations: usize,
    seed: u64,
    actual_robot: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut args = Args {
        out: PathBuf::new(),
        sets: 50,
        stations: 40,
        seed: 1,
        actual_robot: false,
    };
    let mut out = None;
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--sets" => {
                args.sets = value("--sets")?
                    .parse()
                    .map_err(|e| format!("--sets: {e}"))?
            }
            "--stations" => {
                args.stations = value("--stations")?
                    .parse()
                    .map_err(|e| format!("--stations: {e}"))?
            }
            "--seed" => {
                args.seed = value("--seed")?
                    .parse()
                    .map_err(|e| format!("--seed: {e}"))?
            }
            "--robot" => {
                args.actual_robot = match value("--robot")?.as_str() {
                    "repeatable" => false,
                    "actual" => true,
                    other => return Err(format!("--robot: {other} is not repeatable or actual")),
                }
            }
            other if !other.starts_with("--") && out.is_none() => out = Some(PathBuf::from(other)),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    args.out = out.ok_or("usage: handeye_station_sets OUT_DIR [--sets N] [--stations N] [--seed S] [--robot repeatable|actual]")?;
    Ok(args)
}

/// The cell of set `k`: its own robot, stereo and plan seeds.
fn cell(args: &Args, k: usize) -> HandEyeCell {
    let seed = args.seed.wrapping_mul(1_000_003).wrapping_add(k as u64);
    // The default joint scatter (σ_q = 2.4″ per joint) stays in both cases.
    spindle_stereo_cell(seed, args.actual_robot)
}

/// The captured stations of one capture and the number skipped.
fn capture(cell: HandEyeCell, plan: &CapturePlan) -> Result<(Vec<Station>, usize), String> {
    capture_stations(cell, plan).map_err(|e| e.to_string())
}

fn main() -> Result<(), String> {
    let args = parse_args()?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut truth = Truth {
        robot: if args.actual_robot {
            "actual"
        } else {
            "repeatable"
        }
        .to_string(),
        sets: Vec::with_capacity(args.sets),
    };
    for k in 0..args.sets {
        let cell = cell(&args, k);
        let plan = |seed: u64| CapturePlan {
            count: args.stations,
            orientation_spread_deg: 15.0,
            volume_half_extent_mm: nalgebra::Vector3::new(200.0, 200.0, 150.0),
            seed,
        };
        let plan_seed = args.seed.wrapping_mul(7919).wrapping_add(k as u64);
        let (x, y) = (cell.tool.flange_from_target, cell.meas_from_base);
        let (stations, skipped) = capture(cell.clone(), &plan(plan_seed))?;
        // An independent capture in the same cell (same robot, new poses):
        // what a calibration is for, predicting the measured pose from the
        // robot's, is checked on stations it has not seen.
        let (check, _) = capture(cell, &plan(plan_seed ^ 0x00c4_ec4b))?;
        let file = format!("set_{k:03}.csv");
        let check_file = format!("set_{k:03}_check.csv");
        for (name, set) in [(&file, &stations), (&check_file, &check)] {
            let path = args.out.join(name);
            std::fs::write(&path, write_stations(set))
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        }
        truth.sets.push(SetTruth {
            file,
            check_file,
            stations: stations.len(),
            skipped,
            x: PoseRecord::from_isometry(&x),
            y: PoseRecord::from_isometry(&y),
        });
    }
    let path = args.out.join("truth.json");
    let json = serde_json::to_string_pretty(&truth).map_err(|e| e.to_string())?;
    std::fs::write(&path, json + "\n")
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("{} sets in {}", truth.sets.len(), args.out.display());
    Ok(())
}
