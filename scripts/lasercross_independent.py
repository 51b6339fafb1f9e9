#!/usr/bin/env python3
"""Independent check of the laser-cross chain through distorted lenses.

Renders the three camera images of a laser-cross rig with numpy only, by a
model written from scratch here (not from poselab's renderer):

- ray/plane geometry: the fixture at pose (R, t) emits beam i along R e_i
  from t; its two fans are the planes through t containing the beam with
  normals R v_i and R u_i; screen i is the plane x_i = l (normal e_i, in-plane
  axes u_i, v_i cyclic: (Y, Z), (Z, X), (X, Y));
- each camera pixel is traced back: the distorted pixel is undistorted by
  Newton iteration on the forward Brown-Conrady model, mapped by H^-1 to the
  screen (mm), and lit by a Gaussian stripe profile *on the screen*
  (sigma in mm) around each fan's line; 3 x 3 supersampling integrates the
  pixel; 8-bit, clipped at 255 (saturated core), additive Gaussian noise.

It writes the rig as poselab's RON, the images as PGM, runs
`poselab lasercross RIG --reference ... --current ...` on each pose pair and
compares the 6-DoF deviation with the truth and with the reported sigma.

Usage: scripts/lasercross_independent.py [--poselab PATH] [--pairs N] [--out DIR]
CI does not run this script (numpy only, a few minutes).
"""

import argparse
import json
import math
import os
import subprocess
import sys

import numpy as np

W, H = 1280, 960
PX_PER_MM = 10.0
L_MM = 300.0
SIGMA_MM = 0.3          # stripe profile sigma on the screen (3 px)
PEAK = 420.0            # before clipping at 255
BACKGROUND = 20.0
NOISE = 2.0

# Oblique cameras (perspective 0.8-1.5e-3 /mm, a little shear) and lenses
# with |k1| <= 0.01 over a normalising length of W px.
HOMOGRAPHIES = [
    [[9.0, 0.2, 639.5], [-0.15, 10.0, 479.5], [1.5e-3, 3e-4, 1.0]],
    [[10.0, -0.25, 639.5], [0.1, 8.8, 479.5], [-2e-4, 1.5e-3, 1.0]],
    [[9.5, 0.15, 639.5], [0.2, 9.2, 479.5], [-1e-3, -8e-4, 1.0]],
]
LENSES = [
    dict(k1=-0.01, k2=0.002, p1=2e-4, p2=-1e-4, k3=0.0),
    dict(k1=0.009, k2=0.0, p1=-1.5e-4, p2=1e-4, k3=0.0),
    dict(k1=-0.007, k2=-0.001, p1=1e-4, p2=2e-4, k3=0.0),
]
CENTER = (639.5, 479.5)
SCALE = float(W)


def axes(i):
    e = np.eye(3)
    return e[i], e[(i + 1) % 3], e[(i + 2) % 3]


def rot_zyx(a, b, c):
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cc, sc = math.cos(c), math.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


def euler_zyx(r):
    b = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    a = math.atan2(r[2, 1], r[2, 2])
    c = math.atan2(r[1, 0], r[0, 0])
    return a, b, c


def screen_lines(i, r, t):
    """Hit point (u, v) mm and unit in-plane directions of the two fan lines."""
    e, u, v = axes(i)
    d = r @ e
    s = (L_MM - e @ t) / (e @ d)
    p = t + s * d
    hit = np.array([u @ p, v @ p])
    lines = []
    for m in (r @ v, r @ u):  # h fan (spreads along u), v fan (along v)
        direction = np.cross(e, m)
        dd = np.array([u @ direction, v @ direction])
        lines.append(dd / np.linalg.norm(dd))
    return hit, lines


def distort(nx, ny, k):
    r2 = nx * nx + ny * ny
    rad = 1 + r2 * (k["k1"] + r2 * (k["k2"] + r2 * k["k3"]))
    xd = nx * rad + 2 * k["p1"] * nx * ny + k["p2"] * (r2 + 2 * nx * nx)
    yd = ny * rad + k["p1"] * (r2 + 2 * ny * ny) + 2 * k["p2"] * nx * ny
    return xd, yd


def undistort(xd, yd, k):
    """Newton on the forward model, with a numerical Jacobian."""
    nx, ny = xd.copy(), yd.copy()
    h = 1e-7
    for _ in range(12):
        fx, fy = distort(nx, ny, k)
        ax, ay = distort(nx + h, ny, k)
        bx, by = distort(nx, ny + h, k)
        j11, j21 = (ax - fx) / h, (ay - fy) / h
        j12, j22 = (bx - fx) / h, (by - fy) / h
        rx, ry = xd - fx, yd - fy
        det = j11 * j22 - j12 * j21
        nx = nx + (j22 * rx - j12 * ry) / det
        ny = ny + (-j21 * rx + j11 * ry) / det
    return nx, ny


def render(i, r, t, rng):
    hom = np.array(HOMOGRAPHIES[i])
    hinv = np.linalg.inv(hom)
    lens = LENSES[i]
    hit, lines = screen_lines(i, r, t)
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    light = np.zeros((H, W))
    offsets = [-1.0 / 3.0, 0.0, 1.0 / 3.0]
    for oy in offsets:
        for ox in offsets:
            xd = (xs + ox - CENTER[0]) / SCALE
            yd = (ys + oy - CENTER[1]) / SCALE
            nx, ny = undistort(xd, yd, lens)
            qx, qy = CENTER[0] + SCALE * nx, CENTER[1] + SCALE * ny
            w = hinv[2, 0] * qx + hinv[2, 1] * qy + hinv[2, 2]
            su = (hinv[0, 0] * qx + hinv[0, 1] * qy + hinv[0, 2]) / w
            sv = (hinv[1, 0] * qx + hinv[1, 1] * qy + hinv[1, 2]) / w
            for direction in lines:
                dist = -direction[1] * (su - hit[0]) + direction[0] * (sv - hit[1])
                light += PEAK * np.exp(-0.5 * (dist / SIGMA_MM) ** 2)
    light /= len(offsets) ** 2
    img = BACKGROUND + light + rng.normal(0.0, NOISE, size=light.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def write_pgm(path, img):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (img.shape[1], img.shape[0]))
        f.write(img.tobytes())


def tup(v):
    return "(" + ", ".join(repr(float(x)) for x in v) + ")"


def rig_ron():
    beam = "(axis_tilt_deg: (0.0, 0.0), h_fan_roll_deg: 0.0, v_fan_roll_deg: 0.0)"
    screens = []
    for i in range(3):
        k = LENSES[i]
        hom = "(" + ", ".join(tup(row) for row in HOMOGRAPHIES[i]) + ")"
        screens.append(
            "(distance_mm: %r, rotation_deg: (0.0, 0.0, 0.0), offset_mm: (0.0, 0.0), "
            "half_extent_mm: (%r, %r), image_from_screen: (width_px: %d, height_px: %d, "
            "homography: %s, distortion_center_px: %s, distortion_scale_px: %r, "
            "distortion: (k1: %r, k2: %r, p1: %r, p2: %r, k3: %r)))"
            % (L_MM, 70.0, 60.0, W, H, hom, tup(CENTER), SCALE,
               k["k1"], k["k2"], k["p1"], k["p2"], k["k3"])
        )
    return ("(format: 1, beams: (%s, %s, %s), screens: (%s), "
            "range: (max_translation_mm: 60.0, max_rotation_deg: 8.0))\n"
            % (beam, beam, beam, ", ".join(screens)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poselab", default="target/debug/poselab")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--out", default="/tmp/lasercross_independent")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rig = os.path.join(args.out, "rig.ron")
    with open(rig, "w") as f:
        f.write(rig_ron())
    rng = np.random.default_rng(15)
    names = "kpq"

    def render_pose(tag, r, t):
        paths = []
        for i in range(3):
            p = os.path.join(args.out, "%s_%s.pgm" % (names[i], tag))
            write_pgm(p, render(i, r, t, rng))
            paths.append(p)
        return paths

    ref = render_pose("ref", np.eye(3), np.zeros(3))
    t_err, r_err, z = [], [], []
    pose_rng = np.random.default_rng(7)
    for n in range(args.pairs):
        t = pose_rng.uniform(-10.0, 10.0, 3)
        abc = pose_rng.uniform(-2.0, 2.0, 3)
        r = rot_zyx(*np.radians(abc))
        cur = render_pose("cur%d" % n, r, t)
        out = subprocess.run(
            [args.poselab, "lasercross", rig, "--reference", *ref, "--current", *cur],
            capture_output=True, text=True)
        if out.returncode != 0:
            print("poselab failed:", out.stderr.strip())
            sys.exit(1)
        d = json.loads(out.stdout)
        truth_abc = np.degrees(euler_zyx(r))
        for k, key in enumerate("xyz"):
            e = (d["translation_mm"][key] - t[k]) * 1e3
            t_err.append(e)
            z.append(e / (d["translation_sigma_mm"][key] * 1e3))
        for k, key in enumerate("abc"):
            e = (d["rotation_deg"][key] - truth_abc[k]) * 3600.0
            r_err.append(e)
            z.append(e / (d["rotation_sigma_deg"][key] * 3600.0))
        print("pair %d: t error %s um, r error %s arcsec, model_fit %s"
              % (n, np.round(t_err[-3:], 3), np.round(r_err[-3:], 3), d["model_fit"]))
    rms = lambda v: float(np.sqrt(np.mean(np.square(v))))
    print("translation %.3f um RMS (max %.3f), rotation %.3f arcsec RMS (max %.3f), RMS(error/sigma) %.2f"
          % (rms(t_err), np.max(np.abs(t_err)), rms(r_err), np.max(np.abs(r_err)), rms(z)))


if __name__ == "__main__":
    main()
