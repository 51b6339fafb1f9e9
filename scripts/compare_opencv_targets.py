#!/usr/bin/env python3
"""Centre accuracy and speed of poselab's target methods against OpenCV.

Reproduce (from the repository root; needs numpy and cv2, not run by CI):

    python3 scripts/compare_opencv_targets.py [--seed 2024] [--images 40]

1. Renders an independent image set with the Rust renderer
   (`examples/render_target_set.rs`: 640x480 8-bit images, 24 targets each on
   average, semi-axes 3-25 px, eccentricity <= 0.6, blur sigma 0.5-1.5 px,
   noise sigma 0-8, seeded) plus the 2048x1536 demo frame with 30 targets.
2. Runs `poselab targets IMG --all-methods --format json` on every image.
3. Runs OpenCV as a user would: Otsu threshold, findContours (RETR_EXTERNAL,
   CHAIN_APPROX_NONE), then per contour of >= 5 points: moments of the
   filled blob (binary), moments of the gray values inside it (gray, with
   and without the background level subtracted), fitEllipse, fitEllipseAMS
   and fitEllipseDirect.
4. Prints the centre RMS per axis against the truth for every method, on
   the targets that every method found (whole, not partial, within 2 px of a
   true centre), overall and per noise band; then the single-thread time of
   OpenCV's threshold + findContours + fitEllipseDirect (and + moments) on
   the 2048x1536 frame next to poselab's own `elapsed_ms`.

Everything is seeded: the same command prints the same accuracy table.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OPENCV_METHODS = [
    "cv-moments-binary",
    "cv-moments-gray",
    "cv-moments-gray-bg",
    "cv-fitEllipse",
    "cv-fitEllipseAMS",
    "cv-fitEllipseDirect",
]


def cargo(*args):
    subprocess.run(["cargo", *args], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL)


def poselab_bin():
    return os.path.join(ROOT, "target", "release", "poselab")


def run_poselab(path, *extra):
    out = subprocess.run([poselab_bin(), "targets", path, *extra, "--format", "json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def opencv_centres(gray):
    """{method: [(x, y)]} for every external contour of the Otsu mask."""
    _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    # The background level a user would subtract: the median of the
    # below-threshold pixels.
    background = float(np.median(gray[mask == 0])) if np.any(mask == 0) else 0.0
    out = {m: [] for m in OPENCV_METHODS}
    h, w = gray.shape
    for c in contours:
        if len(c) < 5:
            continue
        x, y, bw, bh = cv2.boundingRect(c)
        x0, y0 = max(x - 3, 0), max(y - 3, 0)
        x1, y1 = min(x + bw + 3, w), min(y + bh + 3, h)
        blob = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.drawContours(blob, [c - [x0, y0]], -1, 1, thickness=cv2.FILLED)
        roi = gray[y0:y1, x0:x1].astype(np.float64)
        for name, img, binary in (
            ("cv-moments-binary", blob, True),
            ("cv-moments-gray", roi * blob, False),
            ("cv-moments-gray-bg", (roi - background) * blob, False),
        ):
            m = cv2.moments(img, binaryImage=binary)
            if m["m00"] > 0:
                out[name].append((x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]))
        for name, fit in (
            ("cv-fitEllipse", cv2.fitEllipse),
            ("cv-fitEllipseAMS", cv2.fitEllipseAMS),
            ("cv-fitEllipseDirect", cv2.fitEllipseDirect),
        ):
            (cx, cy), _, _ = fit(c)
            out[name].append((cx, cy))
    return out


def nearest(points, tx, ty, tol=2.0):
    best = None
    for (x, y) in points:
        d = (x - tx) ** 2 + (y - ty) ** 2
        if d < tol * tol and (best is None or d < best[0]):
            best = (d, x, y)
    return None if best is None else (best[1], best[2])


def accuracy(directory, truth):
    """Per target: noise sigma and {method: (dx, dy)}."""
    rows = []
    methods = None
    for image in truth:
        path = os.path.join(directory, image["file"])
        report = run_poselab(path, "--all-methods")
        methods = report["methods"]
        poselab = {m: [] for m in methods}
        for t in report["targets"]:
            if t["partial"]:
                continue
            for c in t["centres"]:
                if c["x"] is not None:
                    poselab[c["method"]].append((c["x"], c["y"]))
        gray = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        cv = opencv_centres(gray)
        for spec in image["targets"]:
            errors = {}
            for name, points in list(poselab.items()) + list(cv.items()):
                hit = nearest(points, spec["x"], spec["y"])
                if hit is None:
                    break
                errors[name] = (hit[0] - spec["x"], hit[1] - spec["y"])
            else:
                rows.append((image["render"]["noise_sigma"], errors))
    return methods, rows


def rms(values):
    return (sum(dx * dx + dy * dy for dx, dy in values) / (2 * len(values))) ** 0.5


def timing(directory, repeats):
    path = os.path.join(directory, "frame_2048x1536.png")
    gray = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    cv2.setNumThreads(1)

    def direct():
        _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        return [cv2.fitEllipseDirect(c) for c in contours if len(c) >= 5]

    def moments():
        _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        return [cv2.moments(c) for c in contours]

    def best_ms(f):
        samples = []
        for _ in range(repeats):
            t = time.perf_counter()
            f()
            samples.append((time.perf_counter() - t) * 1e3)
        return statistics.median(samples), min(samples)

    def poselab_ms(method):
        samples = [run_poselab(path, "--method", method)["elapsed_ms"] for _ in range(repeats)]
        return statistics.median(samples), min(samples)

    return {
        "OpenCV threshold+findContours+fitEllipseDirect": best_ms(direct),
        "OpenCV threshold+findContours+moments": best_ms(moments),
        "poselab point-line (elapsed_ms)": poselab_ms("point-line"),
        "poselab centroid (elapsed_ms)": poselab_ms("centroid"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--images", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--dir", help="keep the images here (default: a temporary directory)")
    args = ap.parse_args()
    cargo("build", "--release", "--no-default-features", "--bin", "poselab",
          "--example", "render_target_set")
    with tempfile.TemporaryDirectory() as tmp:
        directory = args.dir or tmp
        subprocess.run([os.path.join(ROOT, "target", "release", "examples", "render_target_set"),
                        directory, str(args.seed), str(args.images)], check=True)
        with open(os.path.join(directory, "truth.json")) as f:
            truth = json.load(f)
        methods, rows = accuracy(directory, truth)
        total = sum(len(t["targets"]) for t in truth)
        bands = [(0, 2), (2, 5), (5, 8.01)]
        names = methods + OPENCV_METHODS
        print(f"\nCentre RMS per axis (px), {len(rows)} of {total} targets found by every method "
              f"(seed {args.seed}, {args.images} images)")
        print("| method | all | " + " | ".join(f"noise {a}-{int(b)}" for a, b in bands) + " |")
        print("|---|---|" + "---|" * len(bands))
        best = {}
        for name in names:
            cells = [rms([e[name] for _, e in rows])]
            for a, b in bands:
                band = [e[name] for n, e in rows if a <= n < b]
                cells.append(rms(band) if band else float("nan"))
            best[name] = cells[0]
            print(f"| {name} | " + " | ".join(f"{v:.4f}" for v in cells) + " |")
        ours = min(methods, key=lambda m: best[m])
        theirs = min(OPENCV_METHODS, key=lambda m: best[m])
        print(f"\nbest poselab: {ours} {best[ours]:.4f} px; best OpenCV: {theirs} {best[theirs]:.4f} px; "
              f"ratio {best[theirs] / best[ours]:.1f}x")
        print(f"\n2048x1536 frame, 30 targets, one thread (median / best of {args.repeats}, ms):")
        for name, (median, low) in timing(directory, args.repeats).items():
            print(f"  {name}: {median:.3f} / {low:.3f}")
        if best[ours] >= best[theirs]:
            sys.exit("poselab's best method does not beat OpenCV's best")


if __name__ == "__main__":
    main()
