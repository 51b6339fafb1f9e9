#!/usr/bin/env python3
"""Hand-eye calibration: poselab against OpenCV on independent station sets.

Reproduce (from the repository root; OpenCV >= 4.5 with Python and numpy):

    cargo build --release --no-default-features --bin poselab --example handeye_station_sets
    for n in 8 15 40; do
        target/release/examples/handeye_station_sets /tmp/he_s$n --sets 50 --stations $n
        python3 scripts/compare_opencv_handeye.py /tmp/he_s$n
    done
    # the robot's geometric errors and drift too (what no method removes):
    target/release/examples/handeye_station_sets /tmp/he_a15 --sets 50 --stations 15 --robot actual
    python3 scripts/compare_opencv_handeye.py /tmp/he_a15

The station sets come from poselab's virtual rig (sim::handeye_capture, see
examples/handeye_station_sets.rs): the DH robot moves, the stereo system
triangulates the tool's targets and fits their pose. Each set is a FORMATS.md
`handeye` CSV; truth.json holds the true X and Y of every set. The script runs

  - cv2.calibrateHandEye with TSAI, PARK, HORAUD, ANDREFF, DANIILIDIS,
  - cv2.calibrateRobotWorldHandEye with SHAH, LI,
  - `poselab handeye FILE --all-methods --format json`,

and prints, per method, the mean over the sets of the X and Y rotation error
(deg, the angle of R_est R_true^T) and translation error (mm, |t_est - t_true|),
and how well the calibration predicts the measured pose from the robot's on
the set's independent check stations (RMS of |t_meas - t(Y robot X)| in mm).
It is optional tooling, not part of CI.

Conventions (FORMATS.md): robot_i = T_base<-flange (what the controller
reports), meas_i = T_meas<-target (the measured target frame), unknowns
X = T_flange<-target and Y = T_meas<-base with meas_i = Y robot_i X.

OpenCV names a transform a2b for T_b<-a ("gripper2base" maps gripper
coordinates into the base frame). Its eye-in-hand set-up has a camera on the
gripper looking at a fixed calibration target; here the *target* rides on
the flange and the measuring system stands still, so OpenCV's camera is our
target and OpenCV's calibration target is our measuring frame:

  calibrateHandEye: gripper2base_i = robot_i, target2cam_i = meas_i^-1
    (T_ourtarget<-meas); it returns cam2gripper = X. The loop closes as
    gripper2base_i cam2gripper target2cam_i = robot_i X meas_i^-1 = Y^-1,
    the constant target2base of OpenCV's documentation. calibrateHandEye does
    not return Y; it is computed here as poselab's AX=XB methods do
    (separable.rs): the mean of meas_i X^-1 robot_i^-1 (rotations by the
    chordal quaternion mean, translations arithmetically).
  calibrateRobotWorldHandEye (A X = Z B with A = cTw, X = wTb, Z = cTg,
    B = gTb): world2cam_i = meas_i^-1 (T_ourtarget<-meas), base2gripper_i =
    robot_i^-1 (T_flange<-base); it returns base2world = Y and
    gripper2cam = X^-1. Check: meas_i^-1 Y = X^-1 robot_i^-1.

Units: OpenCV's linear solvers that put rotation and translation into one
system (ANDREFF, SHAH, LI) weight them by the length unit: given millimetres
(the unit of the CSV) ANDREFF and DANIILIDIS do better here than given
metres (the scale of OpenCV's own tests), LI worse. By default
(`--opencv-unit both`) every OpenCV method runs in both units and is listed
twice, "[mm]" and "[m]", so that each is compared at its best; `mm` or `m`
runs one. calibrateHandEye builds
its motions from all pairs of stations, and so do poselab's AX=XB methods
here (`--pairs all`; `--pairs consecutive` is poselab's CLI default); li, shah
and refined use the absolute stations, so pairs do not matter to them.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

HAND_EYE = [
    ("TSAI", cv2.CALIB_HAND_EYE_TSAI),
    ("PARK", cv2.CALIB_HAND_EYE_PARK),
    ("HORAUD", cv2.CALIB_HAND_EYE_HORAUD),
    ("ANDREFF", cv2.CALIB_HAND_EYE_ANDREFF),
    ("DANIILIDIS", cv2.CALIB_HAND_EYE_DANIILIDIS),
]
ROBOT_WORLD = [
    ("SHAH", cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH),
    ("LI", cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI),
]


def quat_to_matrix(w, x, y, z):
    """Rotation matrix of a Hamilton quaternion (w first)."""
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(r):
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (r[j, i] + r[i, j]) / s
        v[k] = (r[k, i] + r[i, k]) / s
        q = [(r[k, j] - r[j, k]) / s] + v
    q = np.array(q)
    return q / np.linalg.norm(q)


def pose(r, t):
    """4x4 homogeneous transform."""
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = np.ravel(t)
    return m


def inv(m):
    r, t = m[:3, :3], m[:3, 3]
    return pose(r.T, -r.T @ t)


def record_pose(p):
    """A FORMATS.md pose object {x, y, z, qw, qx, qy, qz} as a 4x4 matrix."""
    return pose(quat_to_matrix(p["qw"], p["qx"], p["qy"], p["qz"]), [p["x"], p["y"], p["z"]])


def read_stations(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    robot = [pose(quat_to_matrix(*row[3:7]), row[0:3]) for row in data]
    meas = [pose(quat_to_matrix(*row[10:14]), row[7:10]) for row in data]
    return robot, meas


def mean_pose(poses):
    """Arithmetic mean of translations, chordal mean of rotations."""
    m = np.zeros((4, 4))
    for p in poses:
        q = matrix_to_quat(p[:3, :3])
        m += np.outer(q, q)
    w, v = np.linalg.eigh(m)
    q = v[:, np.argmax(w)]
    t = np.mean([p[:3, 3] for p in poses], axis=0)
    return pose(quat_to_matrix(*q), t)


def errors(est, truth):
    """(rotation error deg, translation error mm) of a 4x4 estimate."""
    d = est[:3, :3] @ truth[:3, :3].T
    angle = np.degrees(np.arccos(np.clip((np.trace(d) - 1.0) / 2.0, -1.0, 1.0)))
    return angle, float(np.linalg.norm(est[:3, 3] - truth[:3, 3]))


def prediction_rms(x, y, robot, meas):
    """RMS (mm) of the measured minus the predicted target position."""
    d = [np.linalg.norm(m[:3, 3] - (y @ a @ x)[:3, 3]) for a, m in zip(robot, meas)]
    return float(np.sqrt(np.mean(np.square(d))))


def opencv_methods(robot, meas, scale, unit):
    """X and Y of every OpenCV method; `scale` converts mm to OpenCV's
    `unit`, which names the rows."""
    out = {}
    r_g2b = [a[:3, :3] for a in robot]
    t_g2b = [a[:3, 3:4] * scale for a in robot]
    t2c = [inv(m) for m in meas]
    r_t2c = [p[:3, :3] for p in t2c]
    t_t2c = [p[:3, 3:4] * scale for p in t2c]
    for name, flag in HAND_EYE:
        r, t = cv2.calibrateHandEye(r_g2b, t_g2b, r_t2c, t_t2c, method=flag)
        x = pose(r, np.ravel(t) / scale)
        y = mean_pose([m @ inv(x) @ inv(a) for a, m in zip(robot, meas)])
        out[f"opencv {name.lower()} [{unit}]"] = (x, y)
    b2g = [inv(a) for a in robot]
    r_b2g = [p[:3, :3] for p in b2g]
    t_b2g = [p[:3, 3:4] * scale for p in b2g]
    for name, flag in ROBOT_WORLD:
        r_b2w, t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            r_t2c, t_t2c, r_b2g, t_b2g, method=flag)
        y = pose(r_b2w, np.ravel(t_b2w) / scale)
        x = inv(pose(r_g2c, np.ravel(t_g2c) / scale))
        out[f"opencv {name.lower()} [{unit}]"] = (x, y)
    return out


def poselab_methods(binary, csv_path, pairs):
    run = subprocess.run([binary, "handeye", str(csv_path), "--all-methods", "--format", "json",
                          "--pairs", pairs], capture_output=True, text=True, check=True)
    out = {}
    for m in json.loads(run.stdout)["methods"]:
        if "x" in m:
            out["poselab " + m["method"]] = (record_pose(m["x"]), record_pose(m["y"]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sets", type=Path, help="directory written by examples/handeye_station_sets")
    ap.add_argument("--poselab", default="target/release/poselab", help="the poselab binary")
    ap.add_argument("--opencv-unit", choices=["m", "mm", "both"], default="both")
    ap.add_argument("--pairs", choices=["all", "consecutive"], default="all",
                    help="poselab's motions for its AX=XB methods (OpenCV uses all pairs)")
    args = ap.parse_args()
    truth = json.loads((args.sets / "truth.json").read_text())
    units = {"m": [("m", 1e-3)], "mm": [("mm", 1.0)], "both": [("mm", 1.0), ("m", 1e-3)]}
    per_set = {}
    n_sets = 0
    for s in truth["sets"]:
        x_true, y_true = record_pose(s["x"]), record_pose(s["y"])
        robot, meas = read_stations(args.sets / s["file"])
        results = {}
        for unit, scale in units[args.opencv_unit]:
            results.update(opencv_methods(robot, meas, scale, unit))
        results.update(poselab_methods(args.poselab, args.sets / s["file"], args.pairs))
        check_robot, check_meas = read_stations(args.sets / s["check_file"])
        for name, (x, y) in results.items():
            per_set.setdefault(name, []).append(
                [*errors(x, x_true), *errors(y, y_true), prediction_rms(x, y, check_robot, check_meas)])
        n_sets += 1
    incomplete = {k: len(v) for k, v in per_set.items() if len(v) != n_sets}
    if incomplete:
        # A poselab method that refuses a set reports it instead of a
        # result; a mean over fewer sets would not compare.
        print(f"methods without a result on every set: {incomplete}", file=sys.stderr)
        return 2
    stations = np.mean([s["stations"] for s in truth["sets"]])
    print(f"{n_sets} sets, robot {truth['robot']}, {stations:.1f} stations per set; OpenCV units "
          f"{args.opencv_unit}, poselab AX=XB on {args.pairs} pairs; mean error against the truth "
          f"(± standard error of the mean)")
    columns = ["X rotation (deg)", "X translation (mm)", "Y rotation (deg)", "Y translation (mm)",
               "check RMS (mm)"]
    print("| method | " + " | ".join(columns) + " |")
    print("|---|---|---|---|---|---|")
    mean = {k: np.mean(v, axis=0) for k, v in per_set.items()}
    sem = {k: np.std(v, axis=0, ddof=1) / np.sqrt(len(v)) for k, v in per_set.items()}
    for name in sorted(mean, key=lambda k: mean[k][1] + mean[k][3]):
        cells = [f"{mean[name][i]:.4f} ± {sem[name][i]:.4f}" for i in range(len(columns))]
        print(f"| {name} | " + " | ".join(cells) + " |")
    best = [min(mean, key=lambda n: mean[n][i]) for i in range(len(columns))]
    print("smallest: " + ", ".join(f"{c} {b}" for c, b in zip(columns, best)))
    # The paired difference of refined against the runner-up, per column:
    # the errors of two methods on the same set are correlated, so this is
    # the test of "smaller", not the two standard errors above.
    for i, c in enumerate(columns):
        others = [n for n in mean if n != "poselab refined"]
        runner = min(others, key=lambda n: mean[n][i])
        d = np.array(per_set["poselab refined"])[:, i] - np.array(per_set[runner])[:, i]
        print(f"{c}: refined − {runner} = {d.mean():+.5f} ± {d.std(ddof=1) / np.sqrt(len(d)):.5f}")
    return 0 if all(b == "poselab refined" for b in best) else 1


if __name__ == "__main__":
    sys.exit(main())
