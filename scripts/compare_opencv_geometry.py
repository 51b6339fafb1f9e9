#!/usr/bin/env python3
"""Compares poselab's camera calibration, undistortion and triangulation
with OpenCV's calibrateCameraExtended, undistortPoints and
triangulatePoints on the same independent synthetic data.

    python3 scripts/compare_opencv_geometry.py [--data DIR] [--trials N]

The data come from `examples/opencv_geometry_data.rs` (seeded, written as
FORMATS.md `calibrate-camera` / `triangulate` inputs); poselab runs as its
CLI (`target/release/poselab`, built here without the GUI). Optional
tooling, not run by CI: it needs OpenCV for Python (`cv2`) and numpy.

Reported, per tool:
- calibration (the seed's non-planar 5x5x5 grid, both cameras; planar
  boards, camera 0): RMS over the trials of each parameter's error against
  the truth, the mean reported standard deviation, and their ratio (1 =
  an honest uncertainty);
- undistortion: round-trip error of the ideal points over the whole image
  (px), OpenCV's default and with 100 iterations (the criterion of its own
  test);
- triangulation: 3D RMS error against the truth and the propagated noise
  floor.

OpenCV needs an intrinsic guess for non-planar objects
(CALIB_USE_INTRINSIC_GUESS): it gets the nominal lens (f = 2800 px,
principal point at the image centre, no distortion); poselab starts from
its own DLT. OpenCV gets 300 iterations instead of its default 30.
"""

import argparse
import json
import math
import os
import subprocess
import sys

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]


def run(cmd):
    return subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout


def generate(data, trials):
    run(["cargo", "build", "--release", "--no-default-features", "--bin", "poselab",
         "--example", "opencv_geometry_data"])
    run([os.path.join(ROOT, "target", "release", "examples", "opencv_geometry_data"), data,
         str(trials)])


def poselab_calibration(poselab, path):
    out = json.loads(run([poselab, "calibrate-camera", path, "--format", "json"]))
    i, d = out["intrinsics"], out["distortion"]
    values = [i["fx"], i["fy"], i["cx"], i["cy"], d["k1"], d["k2"], d["p1"], d["p2"], d["k3"]]
    return np.array(values), np.array([out["std"][n] for n in NAMES])


def opencv_calibration(path, nominal_f):
    with open(path) as f:
        obs = json.load(f)
    size = (obs["width"], obs["height"])
    objects = [np.array(v["object"], dtype=np.float64) for v in obs["views"]]
    images = [np.array(v["image"], dtype=np.float64) for v in obs["views"]]
    planar = all(np.ptp(o[:, 2]) == 0.0 for o in objects)
    k = np.array([[nominal_f, 0, (size[0] - 1) / 2], [0, nominal_f, (size[1] - 1) / 2], [0, 0, 1]])
    flags = 0 if planar else cv2.CALIB_USE_INTRINSIC_GUESS
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 300, sys.float_info.epsilon)
    result = cv2.calibrateCameraExtended(objects, images, size, k, np.zeros(5), flags=flags,
                                         criteria=criteria)
    _, k, dist, _, _, std_intrinsics = result[:6]
    dist = dist.ravel()
    values = [k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist[0], dist[1], dist[2], dist[3], dist[4]]
    return np.array(values), std_intrinsics.ravel()[:9]


def calibration_table(poselab, data, manifest, key, label):
    rows = {}
    for entry in manifest[key]:
        cam = manifest["cameras"][entry["camera"]]
        truth = np.array([cam[n] for n in NAMES])
        path = os.path.join(data, entry["file"])
        ours, theirs = poselab_calibration(poselab, path), opencv_calibration(path, 2800.0)
        for tool, (values, std) in (("poselab", ours), ("OpenCV", theirs)):
            r = rows.setdefault((entry["camera"], tool), {"err2": np.zeros(9), "std": np.zeros(9),
                                                          "n": 0})
            r["err2"] += (values - truth) ** 2
            r["std"] += std
            r["n"] += 1
        # How far apart the two estimates are, in units of the reported 1σ.
        d = rows.setdefault((entry["camera"], "|poselab − OpenCV| / σ"),
                            {"err2": np.zeros(9), "std": np.zeros(9), "n": 0})
        d["err2"] += ((ours[0] - theirs[0]) / ours[1]) ** 2
        d["n"] += 1
    print(f"\n### Calibration: {label} ({manifest['trials']} trials, σ {manifest['sigma_px']} px)\n")
    print("| camera | tool | " + " | ".join(NAMES) + " |")
    print("|---|---|" + "---|" * 9)
    for (camera, tool), r in sorted(rows.items(), key=lambda kv: (kv[0][0], len(kv[0][1]))):
        rms = np.sqrt(r["err2"] / r["n"])
        if tool.startswith("|"):
            cells = [f"{e:.1e}" for e in rms]
        else:
            std = r["std"] / r["n"]
            cells = [f"{e:.4g} / {s:.4g}" for e, s in zip(rms, std)]
        print(f"| {camera} | {tool} | " + " | ".join(cells) + " |")
    print("\n(each cell: RMS error against the truth / mean reported 1σ; the last row of a"
          " camera: RMS of the two estimates' difference in units of poselab's 1σ)")
    return rows


def undistortion_table(data, manifest):
    with open(os.path.join(data, manifest["undistort"])) as f:
        und = json.load(f)
    print("\n### Undistortion over the whole image (round-trip error, px)\n")
    print("| camera | poselab max / RMS | OpenCV default max / RMS | OpenCV 100 it. max / RMS |")
    print("|---|---|---|---|")
    for k, cam in enumerate(und["cameras"]):
        c = cam["camera"]
        kmat = np.array([[c["fx"], 0, c["cx"]], [0, c["fy"], c["cy"]], [0, 0, 1]])
        dist = np.array([c["k1"], c["k2"], c["p1"], c["p2"], c["k3"]])
        raw = np.array(cam["raw_px"], dtype=np.float64).reshape(-1, 1, 2)
        ideal = np.array(cam["ideal"])
        f = np.array([c["fx"], c["fy"]])

        def err(est):
            e = np.linalg.norm((np.asarray(est).reshape(-1, 2) - ideal) * f, axis=1)
            return f"{e.max():.1e} / {math.sqrt((e ** 2).mean()):.1e}"

        default = cv2.undistortPoints(raw, kmat, dist)
        strict = cv2.undistortPoints(raw, kmat, dist, criteria=(
            cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14))
        print(f"| {k} | {err(cam['poselab'])} | {err(default)} | {err(strict)} |")


def read_rig(path):
    with open(path) as f:
        rig = json.load(f)
    out = []
    for c in rig["cameras"]:
        i, d, p = c["intrinsics"], c["distortion"], c["pose"]
        kmat = np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1]])
        dist = np.array([d["k1"], d["k2"], d["p1"], d["p2"], d["k3"]])
        w, x, y, z = p["qw"], p["qx"], p["qy"], p["qz"]
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        t = np.array([p["x"], p["y"], p["z"]])
        # The file holds T_rig<-camera; projection needs T_camera<-rig.
        out.append((kmat, dist, np.hstack([r.T, (-r.T @ t).reshape(3, 1)])))
    return out


def triangulation_table(poselab, data, manifest):
    tri = manifest["triangulation"]
    rig_path = os.path.join(data, tri["rig"])
    rig = read_rig(rig_path)
    sums = {"poselab": 0.0, "OpenCV": 0.0, "difference": 0.0}
    n = 0
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    for entry in tri["trials"]:
        obs_path = os.path.join(data, entry["obs"])
        with open(os.path.join(data, entry["truth"])) as f:
            truth = np.array(json.load(f)["points"])
        ours = json.loads(run([poselab, "triangulate", rig_path, obs_path, "--format", "json"]))
        ours = np.array([[p["x"], p["y"], p["z"]] for p in ours["points"]])
        with open(obs_path) as f:
            obs = json.load(f)["points"]
        normalized = []
        for k, (kmat, dist, _) in enumerate(rig):
            uv = np.array([p["uv"][k] for p in obs], dtype=np.float64).reshape(-1, 1, 2)
            normalized.append(cv2.undistortPoints(uv, kmat, dist, criteria=criteria)
                              .reshape(-1, 2).T)
        h = cv2.triangulatePoints(rig[0][2], rig[1][2], normalized[0], normalized[1])
        theirs = (h[:3] / h[3]).T
        sums["poselab"] += float(((ours - truth) ** 2).sum())
        sums["OpenCV"] += float(((theirs - truth) ** 2).sum())
        sums["difference"] += float(((ours - theirs) ** 2).sum())
        n += len(truth)
    print(f"\n### Triangulation ({len(tri['trials'])} trials x 200 points, σ {manifest['sigma_px']} px,"
          " true rig)\n")
    print("| tool | 3D RMS (mm) | propagated floor (mm) |")
    print("|---|---|---|")
    for tool in ("poselab", "OpenCV"):
        print(f"| {tool} | {math.sqrt(sums[tool] / n):.6f} | {tri['noise_floor_mm']:.6f} |")
    print(f"\nRMS distance between the two tools' points: {math.sqrt(sums['difference'] / n):.2e} mm")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default="/tmp/poselab-opencv-geometry")
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--skip-generate", action="store_true",
                        help="reuse the data and binaries already in place")
    args = parser.parse_args()
    if not args.skip_generate:
        generate(args.data, args.trials)
    poselab = os.path.join(ROOT, "target", "release", "poselab")
    with open(os.path.join(args.data, "manifest.json")) as f:
        manifest = json.load(f)
    print(f"OpenCV {cv2.__version__}, numpy {np.__version__}")
    calibration_table(poselab, args.data, manifest, "grid", "non-planar 5x5x5 grid, one view")
    calibration_table(poselab, args.data, manifest, "board", "eight planar 12x9 boards")
    undistortion_table(args.data, manifest)
    triangulation_table(poselab, args.data, manifest)


if __name__ == "__main__":
    main()
