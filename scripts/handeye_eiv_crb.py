#!/usr/bin/env python3
"""Hand-eye `eiv` against the Cramér–Rao bound, on station sets made here.

Reproduce (from the repository root; numpy):

    cargo build --release --no-default-features --bin poselab
    python3 scripts/handeye_eiv_crb.py /tmp/he_eiv --poselab target/release/poselab

An independent generator (nothing of poselab's simulator or solver is used):
per set a random true X = T_flange<-target (lever arm 100-250 mm) and
Y = T_meas<-base (2-4 m away), n true flange poses in a 400 x 400 x 300 mm
volume with +-20 deg orientation spread, meas_true = Y robot_true X, and
Gaussian noise on both sides: the reported robot pose t + N(0, s_at^2 I),
R <- exp(N(0, s_ar^2 I)) R (translation in the base frame), the measured
pose likewise in the measurement frame. Each set is written as a FORMATS.md
`handeye` CSV (robot_x..robot_qz, meas_x..meas_qz; quaternions w first).

The Cramér–Rao bound of the errors-in-variables model: the unknowns are
theta = (X, Y) and the n true robot poses; the Fisher information is
J^T S^-1 J at the truth with J the Jacobian of the 12 station residuals
(robot: t_A - t_T, log(R_A R_T^T); measured: t_M - t_P, log(R_M R_P^T),
P = Y T X) with respect to the steps t <- t + dt, R <- exp(dphi) R of every
unknown, taken here by central differences. The bound of theta is the
inverse of the Schur complement after eliminating the poses. Unknown noise
variances do not change it (their information is orthogonal to the means').

Then poselab runs on every CSV: `--method eiv` (variances estimated),
`--method eiv` with the true sigmas given (`--robot-sigma-mm` ...), and
`--method refined`. Printed per noise mix and overall: RMS error / bound
(the mean over sets of |error|^2 / trace(bound), square-rooted) for X and
Y translation and rotation, with its standard error; eiv-estimated over
eiv-known; and eiv - refined paired differences of the RMS errors with
their standard error. Corrupted-station sets (two stations off by 3-6 mm)
check the robust mode (bound of the clean stations). Optional tooling, not
part of CI.
"""
import argparse
import json
import math
import os
import subprocess
import sys

import numpy as np

MIXES = {
    # name: (robot mm, robot deg, meas mm, meas deg)
    "low": (0.02, 0.005, 0.02, 0.01),
    "meas-dominated": (0.01, 0.002, 0.1, 0.03),
    "balanced": (0.1, 0.02, 0.1, 0.02),
    "ur5e-like": (0.3, 0.05, 0.05, 0.02),
}
COUNTS = [10, 20, 40, 100]


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def exp_so3(w):
    th = np.linalg.norm(w)
    k = skew(w)
    if th < 1e-12:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + math.sin(th) / th * k + (1 - math.cos(th)) / th**2 * k @ k


def log_so3(r):
    c = max(-1.0, min(1.0, (np.trace(r) - 1) / 2))
    th = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if th < 1e-9:
        return 0.5 * v
    if th > math.pi - 1e-6:
        # Near pi: the axis from the symmetric part.
        a = np.sqrt(np.maximum((np.diag(r) + 1) / 2, 0))
        i = int(np.argmax(a))
        axis = r[:, i] + np.eye(3)[:, i]
        axis /= np.linalg.norm(axis)
        return th * axis
    return th / (2 * math.sin(th)) * v


def quat_from_r(r):
    tr = np.trace(r)
    if tr > 0:
        s = math.sqrt(tr + 1) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0] * 4
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def r_from_quat(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def compose(a, b):
    return (a[0] @ b[0], a[0] @ b[1] + a[1])


def inverse(a):
    return (a[0].T, -a[0].T @ a[1])


def perturb(p, s_mm, s_rad, rng):
    return (exp_so3(rng.normal(0, s_rad, 3)) @ p[0], p[1] + rng.normal(0, s_mm, 3))


def step(p, d):
    return (exp_so3(d[3:6]) @ p[0], p[1] + d[0:3])


def random_rotation(rng, max_rad):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return exp_so3(axis * rng.uniform(-max_rad, max_rad))


def make_set(rng, n, mix):
    s_at, s_ar, s_mt, s_mr = mix[0], math.radians(mix[1]), mix[2], math.radians(mix[3])
    lever = rng.uniform(100, 250)
    tx = rng.normal(size=3)
    tx = tx / np.linalg.norm(tx) * lever
    x = (random_rotation(rng, math.pi), tx)
    y_dir = rng.normal(size=3)
    y = (random_rotation(rng, math.pi), y_dir / np.linalg.norm(y_dir) * rng.uniform(2000, 4000))
    centre = np.array([600.0, 0.0, 500.0])
    nominal = exp_so3(np.array([math.pi, 0, 0]))
    truth_poses = []
    for _ in range(n):
        t = centre + rng.uniform([-200, -200, -150], [200, 200, 150])
        r = nominal @ random_rotation(rng, math.radians(20))
        truth_poses.append((r, t))
    robot, meas = [], []
    for p in truth_poses:
        robot.append(perturb(p, s_at, s_ar, rng))
        meas.append(perturb(compose(compose(y, p), x), s_mt, s_mr, rng))
    return x, y, truth_poses, robot, meas, (s_at, s_ar, s_mt, s_mr)


def write_csv(path, robot, meas):
    cols = ["robot_x", "robot_y", "robot_z", "robot_qw", "robot_qx", "robot_qy", "robot_qz",
            "meas_x", "meas_y", "meas_z", "meas_qw", "meas_qx", "meas_qy", "meas_qz"]
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for a, m in zip(robot, meas):
            vals = list(a[1]) + list(quat_from_r(a[0])) + list(m[1]) + list(quat_from_r(m[0]))
            f.write(",".join(repr(float(v)) for v in vals) + "\n")


def station_residual(a, m, pose, x, y, sig):
    """The 12 whitened residuals of one station (docstring)."""
    p = compose(compose(y, pose), x)
    r = np.concatenate([
        (a[1] - pose[1]) / sig[0],
        log_so3(a[0] @ pose[0].T) / sig[1],
        (m[1] - p[1]) / sig[2],
        log_so3(m[0] @ p[0].T) / sig[3],
    ])
    return r


def crb(x, y, poses, robot, meas, sig):
    """Bound of theta = (dt_X, dphi_X, dt_Y, dphi_Y) by Schur elimination."""
    info = np.zeros((12, 12))
    for a, m, pose in zip(robot, meas, poses):
        j = np.zeros((12, 18))
        for c in range(18):
            h = 1e-5 if c % 6 < 3 else 1e-8
            d = np.zeros(6)
            d[c % 6] = h
            def moved(sign):
                xx, yy, pp = x, y, pose
                if c < 6:
                    xx = step(x, sign * d)
                elif c < 12:
                    yy = step(y, sign * d)
                else:
                    pp = step(pose, sign * d)
                return station_residual(a, m, pp, xx, yy, sig)
            j[:, c] = (moved(1) - moved(-1)) / (2 * h)
        jt, ju = j[:, :12], j[:, 12:]
        huu = ju.T @ ju
        hut = ju.T @ jt
        info += jt.T @ jt - hut.T @ np.linalg.solve(huu, hut)
    return np.linalg.inv(info)


def run_poselab(binary, csv, method, extra=()):
    out = subprocess.run([binary, "handeye", csv, "--method", method, "--format", "json", *extra],
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{csv} {method}: {out.stderr.strip()}")
    v = json.loads(out.stdout)
    pose = lambda p: (r_from_quat(np.array([p["qw"], p["qx"], p["qy"], p["qz"]])),
                      np.array([p["x"], p["y"], p["z"]]))
    return pose(v["x"]), pose(v["y"]), v.get("noise")


def errors(est, truth):
    """Squared errors (X t mm², X r rad², Y t, Y r) in the bound's convention."""
    (ex, ey), (tx, ty) = est, truth
    return np.array([
        np.sum((ex[1] - tx[1]) ** 2), np.sum(log_so3(ex[0] @ tx[0].T) ** 2),
        np.sum((ey[1] - ty[1]) ** 2), np.sum(log_so3(ey[0] @ ty[0].T) ** 2),
    ])


def traces(bound):
    return np.array([np.trace(bound[3 * b:3 * b + 3, 3 * b:3 * b + 3]) for b in range(4)])


def ratio_and_se(z):
    z = np.asarray(z)
    m = z.mean(axis=0)
    se = z.std(axis=0, ddof=1) / math.sqrt(len(z))
    r = np.sqrt(m)
    return r, se / (2 * r)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--poselab", default="target/release/poselab")
    ap.add_argument("--sets", type=int, default=15, help="sets per noise mix and station count")
    ap.add_argument("--seed", type=int, default=22)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    names = ["X t", "X r", "Y t", "Y r"]
    rows = {}
    for mix_name, mix in MIXES.items():
        for n in COUNTS:
            for k in range(args.sets):
                x, y, poses, robot, meas, sig = make_set(rng, n, mix)
                csv = os.path.join(args.out, f"{mix_name}_n{n}_{k}.csv")
                write_csv(csv, robot, meas)
                tr = traces(crb(x, y, poses, robot, meas, sig))
                est = run_poselab(args.poselab, csv, "eiv")
                known = run_poselab(args.poselab, csv, "eiv", [
                    "--robot-sigma-mm", repr(mix[0]), "--robot-sigma-deg", repr(mix[1]),
                    "--meas-sigma-mm", repr(mix[2]), "--meas-sigma-deg", repr(mix[3])])
                ref = run_poselab(args.poselab, csv, "refined")
                truth = (x, y)
                rows.setdefault(mix_name, []).append({
                    "n": n, "trace": tr,
                    "eiv": errors(est[:2], truth), "known": errors(known[:2], truth),
                    "refined": errors(ref[:2], truth)})
            print(f"{mix_name} n={n}: {args.sets} sets", file=sys.stderr)
    def report(label, rs):
        z = {m: [r[m] / r["trace"] for r in rs] for m in ("eiv", "known", "refined")}
        print(f"\n{label} ({len(rs)} sets): RMS error / CRB  (± standard error)")
        print(f"{'':8} {'eiv':>16} {'eiv known σ':>16} {'refined':>16} {'eiv/known':>10}")
        ratio = {m: ratio_and_se(z[m]) for m in z}
        for b in range(4):
            cells = [f"{ratio[m][0][b]:.3f} ± {ratio[m][1][b]:.3f}" for m in ("eiv", "known", "refined")]
            print(f"{names[b]:8} {cells[0]:>16} {cells[1]:>16} {cells[2]:>16} "
                  f"{ratio['eiv'][0][b] / ratio['known'][0][b]:>10.3f}")
        # Paired: RMS error (mm, deg) of eiv minus refined, per set.
        print(f"{'':8} {'RMS eiv':>12} {'RMS refined':>12} {'eiv−refined':>22} {'RMS CRB':>10}")
        for b in range(4):
            unit = (lambda v: v) if b % 2 == 0 else math.degrees
            e = np.array([math.sqrt(r["eiv"][b]) for r in rs])
            f = np.array([math.sqrt(r["refined"][b]) for r in rs])
            c = np.array([math.sqrt(r["trace"][b]) for r in rs])
            d = e - f
            print(f"{names[b]:8} {unit(e.mean()):>12.5f} {unit(f.mean()):>12.5f} "
                  f"{unit(d.mean()):>+12.5f} ± {unit(d.std(ddof=1) / math.sqrt(len(d))):.5f} "
                  f"{unit(c.mean()):>10.5f}")
    everything = []
    for mix_name, rs in rows.items():
        report(mix_name, rs)
        everything += rs
    report("all mixes, 10-100 stations", everything)
    # Robust mode: two corrupted stations per set.
    print("\ncorrupted stations (2 per set, 3-6 mm off), balanced mix, 20 and 40 stations")
    rs = []
    for n in (20, 40):
        for k in range(args.sets):
            x, y, poses, robot, meas, sig = make_set(rng, n, MIXES["balanced"])
            bad = rng.choice(n, 2, replace=False)
            for i in bad:
                off = rng.normal(size=3)
                meas[i] = (meas[i][0], meas[i][1] + off / np.linalg.norm(off) * rng.uniform(3, 6))
            csv = os.path.join(args.out, f"corrupted_n{n}_{k}.csv")
            write_csv(csv, robot, meas)
            keep = [i for i in range(n) if i not in bad]
            tr = traces(crb(x, y, [poses[i] for i in keep], [robot[i] for i in keep],
                            [meas[i] for i in keep], sig))
            est = run_poselab(args.poselab, csv, "eiv")
            ref = run_poselab(args.poselab, csv, "refined")
            rs.append({"n": n, "trace": tr, "eiv": errors(est[:2], (x, y)),
                       "known": errors(est[:2], (x, y)), "refined": errors(ref[:2], (x, y))})
    report("corrupted (eiv known σ column = eiv)", rs)


if __name__ == "__main__":
    main()
