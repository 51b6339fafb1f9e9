#!/usr/bin/env python3
"""poselab's target methods against OpenCV on images poselab did not render.

Reproduce (from the repository root; needs numpy and cv2, not run by CI):

    cargo build --release && python3 scripts/compare_opencv_targets_numpy.py [SEED] [SCENARIO ...]

The images are rendered here, independently of `sim/ellipse_render.rs`:
each pixel is the mean of a 12x12 grid of point samples of the ellipse
indicator (not the exact area), blurred with cv2.GaussianBlur, then
Gaussian noise is added and the result rounded and clipped. Scenarios
(800x600, 20 targets, 4 images per noise level 0, 2, 5, 8, blur 0.5-1.5):
plain (contrast 190), gradient-bg (a 90-gray background ramp across the
image), low-contrast (contrast 50), 16-bit, close (edges 3 px apart),
dark-ring (a dark annulus around each target), big (semi-axes 25-60 px),
mid-contrast (contrast 100), black-bg (background 0, its noise clipped),
saturated (clipped at 255).

Prints, per scenario and noise level, the per-axis centre RMS (px) of every
method on the targets it located within 2 px (and "(-k)" for the k true
targets it missed or reported partial), best first, and how many targets
poselab reported partial (merged or at the border) in the 4 images. OpenCV as a user would
run it: Otsu threshold, findContours (RETR_EXTERNAL, CHAIN_APPROX_NONE),
then per contour the gray moments of its interior and fitEllipse,
fitEllipseAMS, fitEllipseDirect. Seeded: the same command prints the same
table.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "poselab")
rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 11)


def render(w, h, targets, bg, fg, blur, noise, grad=0.0, ring=None, bits=8, ss=12):
    img = np.zeros((h, w), np.float64)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img[:] = bg + grad * (xx / w - 0.5) + 0.5 * grad * (yy / h - 0.5)
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    for (cx, cy, a, b, th) in targets:
        r = int(math.ceil(a + (ring or 0) + 3))
        x0, x1 = max(0, int(cx) - r), min(w, int(cx) + r + 2)
        y0, y1 = max(0, int(cy) - r), min(h, int(cy) + r + 2)
        px = np.arange(x0, x1)[None, :, None, None] + offs[None, None, None, :]
        py = np.arange(y0, y1)[:, None, None, None] + offs[None, None, :, None]
        dx, dy = px - cx, py - cy
        c, s = math.cos(th), math.sin(th)
        u = (c * dx + s * dy) / a
        v = (-s * dx + c * dy) / b
        q = u * u + v * v
        inside = (q <= 1.0).mean(axis=(2, 3))
        patch = img[y0:y1, x0:x1]
        if ring:
            ua = (c * dx + s * dy) / (a + ring)
            va = (-s * dx + c * dy) / (b + ring)
            ring_in = ((ua * ua + va * va) <= 1.0).mean(axis=(2, 3))
            patch[:] = patch * (1 - ring_in) + bg * 0.3 * ring_in
        patch[:] = patch * (1 - inside) + fg * inside
    img = cv2.GaussianBlur(img, (0, 0), blur)
    img += rng.normal(0, noise, img.shape)
    top = 255 if bits == 8 else 65535
    scale = 1 if bits == 8 else 257
    img = np.clip(np.round(img * scale), 0, top)
    return img.astype(np.uint8 if bits == 8 else np.uint16)


def place(w, h, n, amin, amax, gap):
    out = []
    tries = 0
    while len(out) < n and tries < 5000:
        tries += 1
        a = rng.uniform(amin, amax)
        e = rng.uniform(0, 0.6)
        b = a * math.sqrt(1 - e * e)
        cx = rng.uniform(a + 8, w - a - 8)
        cy = rng.uniform(a + 8, h - a - 8)
        if all(math.hypot(cx - t[0], cy - t[1]) > a + t[2] + gap for t in out):
            out.append((cx, cy, a, b, rng.uniform(-math.pi, math.pi)))
    return out


def poselab(path):
    r = subprocess.run([BIN, "targets", path, "--all-methods", "--format", "json"],
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        print("poselab failed", r.stderr)
        return {}
    d = json.loads(r.stdout)
    return d


def opencv(img):
    g8 = img if img.dtype == np.uint8 else (img // 257).astype(np.uint8)
    _, bw = cv2.threshold(g8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    cs, _ = cv2.findContours(bw, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    res = {k: [] for k in ["cv-moments-gray", "cv-fitEllipse", "cv-fitEllipseAMS", "cv-fitEllipseDirect"]}
    for c in cs:
        if len(c) < 6:
            continue
        x, y, ww, hh = cv2.boundingRect(c)
        m = np.zeros_like(bw)
        cv2.drawContours(m, [c], -1, 255, -1)
        roi = img[y:y + hh, x:x + ww].astype(np.float64) * (m[y:y + hh, x:x + ww] > 0)
        mo = cv2.moments(roi.astype(np.float32))
        if mo["m00"] > 0:
            res["cv-moments-gray"].append((x + mo["m10"] / mo["m00"], y + mo["m01"] / mo["m00"]))
        for k, f in [("cv-fitEllipse", cv2.fitEllipse), ("cv-fitEllipseAMS", cv2.fitEllipseAMS),
                     ("cv-fitEllipseDirect", cv2.fitEllipseDirect)]:
            (ex, ey), _, _ = f(c)
            res[k].append((ex, ey))
    return res


def errors(found, truth):
    errs = []
    for (tx, ty, *_r) in truth:
        best = None
        for (x, y) in found:
            d = math.hypot(x - tx, y - ty)
            if d < 2 and (best is None or d < best[0]):
                best = (d, x - tx, y - ty)
        errs.append(best)
    return errs


SCEN = {
    "plain": dict(bg=30, fg=220, grad=0, ring=None, bits=8, amin=3, amax=25, gap=10),
    "gradient-bg": dict(bg=60, fg=220, grad=60, ring=None, bits=8, amin=5, amax=25, gap=10),
    "low-contrast": dict(bg=40, fg=90, grad=0, ring=None, bits=8, amin=5, amax=25, gap=10),
    "16-bit": dict(bg=30, fg=220, grad=0, ring=None, bits=16, amin=3, amax=25, gap=10),
    "close": dict(bg=30, fg=220, grad=0, ring=None, bits=8, amin=5, amax=15, gap=3),
    "dark-ring": dict(bg=90, fg=230, grad=0, ring=4, bits=8, amin=5, amax=20, gap=12),
    "big": dict(bg=30, fg=220, grad=0, ring=None, bits=8, amin=25, amax=60, gap=10),
    "mid-contrast": dict(bg=30, fg=130, grad=0, ring=None, bits=8, amin=3, amax=25, gap=10),
    "black-bg": dict(bg=0, fg=200, grad=0, ring=None, bits=8, amin=3, amax=25, gap=10),
    "saturated": dict(bg=30, fg=300, grad=0, ring=None, bits=8, amin=5, amax=25, gap=10),
}


NOISES = [0.0, 2.0, 5.0, 8.0]


def main():
    only = sys.argv[2:] or list(SCEN)
    tmp = tempfile.mkdtemp(prefix="poselab_numpy_set_")
    for name in SCEN:
        p = SCEN[name]
        for noise in NOISES:
            # Rendered for every scenario so that the seed's stream, and so
            # each scenario's images, do not depend on the selection.
            images = []
            for k in range(4):
                truth = place(800, 600, 20, p["amin"], p["amax"], p["gap"])
                blur = rng.uniform(0.5, 1.5)
                img = render(800, 600, truth, p["bg"], p["fg"], blur, noise,
                             p["grad"], p["ring"], p["bits"])
                images.append((img, truth))
            if name not in only:
                continue
            acc, missing, partial = {}, {}, 0
            for k, (img, truth) in enumerate(images):
                path = os.path.join(tmp, f"{name}_{noise:.0f}_{k}.png")
                cv2.imwrite(path, img)
                found = {}
                for t in poselab(path).get("targets", []):
                    if t.get("partial"):
                        partial += 1
                        continue
                    for c in t["centres"]:
                        if c.get("x") is not None:
                            found.setdefault(c["method"], []).append((c["x"], c["y"]))
                found.update(opencv(img))
                for mname, pts in found.items():
                    es = errors(pts, truth)
                    acc.setdefault(mname, []).extend(e for e in es if e)
                    missing[mname] = missing.get(mname, 0) + sum(1 for e in es if e is None)
            rows = []
            for mname, es in acc.items():
                if es:
                    rms = math.sqrt(sum(e[1] ** 2 + e[2] ** 2 for e in es) / (2 * len(es)))
                    rows.append((rms, mname, missing[mname]))
            rows.sort()
            cells = [f"{m}={r:.4f}" + (f"(-{mi})" if mi else "") for r, m, mi in rows]
            print(f"{name:13s} noise {noise:.0f}: " + "  ".join(cells)
                  + f"  [poselab: {partial} reported partial]")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
