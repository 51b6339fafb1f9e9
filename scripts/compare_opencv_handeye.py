#!/usr/bin/env python3
"""Hand-eye calibration: poselab against OpenCV on independent station sets.

Reproduce (from the repository root; OpenCV >= 4.5 with Python and numpy):

    cargo build --release --no-default-features --bin poselab --example handeye_station_sets
    target/release/examples/handeye_station_sets /tmp/he_sets --sets 50 --robot repeatable
    python3 scripts/compare_opencv_handeye.py /tmp/he_sets

The station sets come from poselab's virtual rig (sim::handeye_capture, see
examples/handeye_station_sets.rs): the DH robot moves, the stereo system
triangulates the tool's targets and fits their pose. Each set is a FORMATS.md
`handeye` CSV; truth.json holds the true X and Y of every set. The script runs

  - cv2.calibrateHandEye with TSAI, PARK, HORAUD, ANDREFF, DANIILIDIS,
  - cv2.calibrateRobotWorldHandEye with SHAH, LI,
  - `poselab handeye FILE --all-methods --format json`,

and prints, per method, the mean over the sets of the X and Y rotation error
(deg, the angle of R_est R_true^T) and translation error (mm, |t_est - t_true|).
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
system (ANDREFF, SHAH, LI) weight them by the length unit. OpenCV's own tests
use metres, so OpenCV gets metres and its translations are converted back to
mm; `--opencv-unit mm` feeds it millimetres instead. calibrateHandEye builds
its motions from all pairs of stations; poselab runs with its CLI defaults
(consecutive pairs for its AX=XB methods; li, shah and refined use the
absolute stations, so pairs do not matter to them).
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


def opencv_methods(robot, meas, scale):
    """X and Y of every OpenCV method; `scale` converts mm to OpenCV's unit."""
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
        out["opencv " + name.lower()] = (x, y)
    b2g = [inv(a) for a in robot]
    r_b2g = [p[:3, :3] for p in b2g]
    t_b2g = [p[:3, 3:4] * scale for p in b2g]
    for name, flag in ROBOT_WORLD:
        r_b2w, t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            r_t2c, t_t2c, r_b2g, t_b2g, method=flag)
        y = pose(r_b2w, np.ravel(t_b2w) / scale)
        x = inv(pose(r_g2c, np.ravel(t_g2c) / scale))
        out["opencv " + name.lower()] = (x, y)
    return out


def poselab_methods(binary, csv_path):
    run = subprocess.run([binary, "handeye", str(csv_path), "--all-methods", "--format", "json"],
                         capture_output=True, text=True, check=True)
    out = {}
    for m in json.loads(run.stdout)["methods"]:
        if "x" in m:
            out["poselab " + m["method"]] = (record_pose(m["x"]), record_pose(m["y"]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sets", type=Path, help="directory written by examples/handeye_station_sets")
    ap.add_argument("--poselab", default="target/release/poselab", help="the poselab binary")
    ap.add_argument("--opencv-unit", choices=["m", "mm"], default="m")
    args = ap.parse_args()
    truth = json.loads((args.sets / "truth.json").read_text())
    scale = 1e-3 if args.opencv_unit == "m" else 1.0
    sums = {}
    counts = {}
    n_sets = 0
    for s in truth["sets"]:
        x_true, y_true = record_pose(s["x"]), record_pose(s["y"])
        robot, meas = read_stations(args.sets / s["file"])
        results = opencv_methods(robot, meas, scale)
        results.update(poselab_methods(args.poselab, args.sets / s["file"]))
        for name, (x, y) in results.items():
            acc = sums.setdefault(name, np.zeros(4))
            acc += [*errors(x, x_true), *errors(y, y_true)]
            counts[name] = counts.get(name, 0) + 1
        n_sets += 1
    incomplete = {k: n for k, n in counts.items() if n != n_sets}
    if incomplete:
        # A poselab method that refuses a set reports it instead of a
        # result; a mean over fewer sets would not compare.
        print(f"methods without a result on every set: {incomplete}", file=sys.stderr)
        return 2
    stations = np.mean([s["stations"] for s in truth["sets"]])
    print(f"{n_sets} sets, robot {truth['robot']}, {stations:.1f} stations per set; "
          f"OpenCV in {args.opencv_unit}; mean error against the truth")
    print(f"| method | X rotation (deg) | X translation (mm) | Y rotation (deg) | Y translation (mm) |")
    print("|---|---|---|---|---|")
    order = sorted(sums, key=lambda k: sums[k][1] + sums[k][3])
    for name in order:
        e = sums[name] / n_sets
        print(f"| {name} | {e[0]:.5f} | {e[1]:.4f} | {e[2]:.5f} | {e[3]:.4f} |")
    best = {k: min(sums, key=lambda n: sums[n][i]) for i, k in enumerate(
        ["X rotation", "X translation", "Y rotation", "Y translation"])}
    print("smallest: " + ", ".join(f"{k} {v}" for k, v in best.items()))
    return 0 if all(v == "poselab refined" for v in best.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
