#!/usr/bin/env python3
"""Fits the coefficients of libimpostor's predicted error (libimpostor/src/sigma.h).

    scripts/fit_sigma.py [--check] RUN_DIR...

RUN_DIR: output directories of `pcso eval MESH -o RUN_DIR` (queries.csv and summary.json).
The model, as sigma.h computes it:

    sigma = (V (1 - V) + floor^2)^p_kind
            * exp(c_kind + c_width ln(w / D + 0.01) + c_near / (1 + 4 e / D) + c_unreliable f)

w: footprint radius at the box centre's projection on the centre line (cones only), e: the
nearer end's ball distance to the box, D: the box diagonal, f: a flag of the unreliable mask.
p_kind: one power for rays, one for cones. Culled answers (sigma 0) are left out. For each
floor of a small grid, damped Newton maximises the Gaussian likelihood of the errors (log sigma
is linear in the other coefficients, so the problem is convex); then one offset of c_kind for
rays and one for cones scale sigma so that the worst regime keeps 93.5 % of its errors within
2 sigma; then a coordinate search moves every coefficient towards the targets themselves
(per regime, 63-72 % within sigma and 93.5 % within 2 sigma; contact is reported, not fitted).
Prints the coefficients in the order of SigmaModel and the per-regime calibration. --check prints the calibration of the queries.csv
`sigma` column (what the library computed) instead of fitting.

Pure Python (no numpy) on purpose: it runs wherever `pcso eval` does.
"""
import csv
import json
import math
import sys
from pathlib import Path

CULLED, UNRELIABLE = 0x1, 0x2 | 0x4 | 0x8 | 0x10
KINDS = ("p2p", "p2c", "c2c")


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def box_distance(lo, hi, p):
    d2 = 0.0
    for i in range(3):
        out = max(lo[i] - p[i], p[i] - hi[i], 0.0)
        d2 += out * out
    return math.sqrt(d2)


def features(row, lo, hi, diag):
    """(kind index, width term, near term, flagged) of one queries.csv row, as sigma.h."""
    a = [float(row["ax"]), float(row["ay"]), float(row["az"])]
    b = [float(row["bx"]), float(row["by"]), float(row["bz"])]
    ra, rb = float(row["ra"]), float(row["rb"])
    kind = KINDS.index(row["kind"])
    D = math.sqrt(dot(sub(b, a), sub(b, a)))
    centre = [(lo[i] + hi[i]) / 2 for i in range(3)]
    tau = min(max(dot(sub(centre, a), sub(b, a)) / (D * D), 0.0), 1.0)
    width = 0.0
    if kind != 0:
        w = math.sqrt(((1 - tau) * ra) ** 2 + (tau * rb) ** 2)
        width = math.log(w / diag + 0.01)
    e = min(box_distance(lo, hi, a) - ra, box_distance(lo, hi, b) - rb)
    near = 1.0 / (1.0 + 4.0 * max(e, 0.0) / diag)
    flagged = 1.0 if int(row["flags"]) & UNRELIABLE else 0.0
    return kind, width, near, flagged


def load(run_dirs):
    rows = []
    for d in run_dirs:
        summary = json.loads((Path(d) / "summary.json").read_text())
        lo, hi = summary["impostor"]["bbox_min"], summary["impostor"]["bbox_max"]
        diag = math.sqrt(dot(sub(hi, lo), sub(hi, lo)))
        with open(Path(d) / "queries.csv", newline="") as f:
            for r in csv.DictReader(f):
                flags = int(r["flags"])
                if flags & CULLED:
                    continue
                kind, width, near, flagged = features(r, lo, hi, diag)
                v = min(max(float(r["impostor"]), 0.0), 1.0)
                x = [1.0 if kind == k else 0.0 for k in range(3)] + [width, near, flagged]
                rows.append({
                    "mesh": summary["mesh"]["name"], "ray": kind == 0,
                    "regime": r["regime"], "kind": r["kind"], "u": v * (1 - v), "x": x,
                    "e": float(r["error"]), "sigma_lib": float(r["sigma"]),
                })
    return rows


def solve(h, g):
    """h beta = g by Gaussian elimination with partial pivoting (h symmetric, small)."""
    n = len(g)
    m = [h[i][:] + [g[i]] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        if abs(m[c][c]) < 1e-12:
            m[c][c] = 1e-12
        for r in range(n):
            if r != c:
                f = m[r][c] / m[c][c]
                for k in range(c, n + 1):
                    m[r][k] -= f * m[c][k]
    return [m[i][n] / m[i][i] for i in range(n)]


def nll_of(rows, base, beta):
    total = 0.0
    for r, b0 in zip(rows, base):
        z = b0 + sum(xi * bi for xi, bi in zip(r["x"], beta))
        total += z + 0.5 * r["e"] * r["e"] * math.exp(-2 * z)
    return total


def fit(rows, floor, iterations=40):
    """Damped Newton on the Gaussian negative log-likelihood (convex in beta)."""
    n = len(rows[0]["x"])
    rows = [dict(r, x=r["x"] + power_terms(r, floor)) for r in rows]
    n += 2
    base = [0.0] * len(rows)
    beta = [-1.0] * 3 + [0.0] * (n - 5) + [0.5, 0.5]
    nll = nll_of(rows, base, beta)
    for _ in range(iterations):
        g = [0.0] * n
        h = [[1e-6 * (i == j) for j in range(n)] for i in range(n)]
        for r, b0 in zip(rows, base):
            z = b0 + sum(xi * bi for xi, bi in zip(r["x"], beta))
            q = r["e"] * r["e"] * math.exp(-2 * z)
            for i, xi in enumerate(r["x"]):
                if xi == 0.0:
                    continue
                g[i] += xi * (1 - q)
                for j, xj in enumerate(r["x"]):
                    h[i][j] += 2 * q * xi * xj
        step = solve(h, g)
        t = 1.0
        while t > 1e-4:
            trial = [bi - t * si for bi, si in zip(beta, step)]
            trial_nll = nll_of(rows, base, trial)
            if trial_nll <= nll:
                break
            t /= 2
        if t <= 1e-4:
            break
        beta, nll = trial, trial_nll
        if max(abs(t * s) for s in step) < 1e-5:
            break
    return beta, nll


def power_terms(r, floor):
    """ln(V (1 - V) + floor^2), for rays and for cones: its powers are coefficients too."""
    lu = math.log(r["u"] + floor * floor)
    return [lu, 0.0] if r["ray"] else [0.0, lu]


def sigma_of(r, floor, beta):
    x = r["x"] + power_terms(r, floor)
    return min(1.0, math.exp(min(50.0, sum(xi * b for xi, b in zip(x, beta)))))


def calibration(rows, sig):
    groups = {}
    for r, s in zip(rows, sig):
        key = r["regime"] + (" p2p" if r["kind"] == "p2p" else " cones")
        groups.setdefault(key, []).append((abs(r["e"]), s))
    out = {}
    for key, v in sorted(groups.items()):
        n = len(v)
        out[key] = (n, sum(e <= s for e, s in v) / n, sum(e <= 2 * s for e, s in v) / n,
                    math.sqrt(sum(e * e for e, _ in v) / n), sum(s for _, s in v) / n)
    return out


def print_calibration(cal):
    print(f"{'selection':16s} {'n':>5s} {'<=1s':>6s} {'<=2s':>6s} {'RMSE':>7s} {'mean s':>7s}")
    for key, (n, w1, w2, rmse, ms) in cal.items():
        print(f"{key:16s} {n:5d} {100 * w1:5.1f}% {100 * w2:5.1f}% {rmse:7.4f} {ms:7.4f}")


def loss(cal):
    """How far a calibration is from the targets, over the regimes the targets cover (contact,
    an end on the surface, is reported but not fitted: its errors are the self-shadowing the
    cross-sections cannot model)."""
    total = 0.0
    for key, (_, w1, w2, _, _) in cal.items():
        if key.startswith("contact"):
            continue
        total += 20 * max(0.0, 0.935 - w2) + 2 * max(0.0, w1 - 0.72) + 2 * max(0.0, 0.63 - w1)
    return total


def refine(rows, floor, beta, rounds=12):
    """Coordinate search from the likelihood fit on the calibration targets themselves."""
    params = [floor] + beta

    def score(p):
        return loss(calibration(rows, [sigma_of(r, p[0], p[1:]) for r in rows]))

    best = score(params)
    step = [0.01] + [0.1] * len(beta)
    for _ in range(rounds):
        improved = False
        for i in range(len(params)):
            for sign in (1, -1):
                trial = params[:]
                trial[i] += sign * step[i]
                if trial[0] <= 0:
                    continue
                s = score(trial)
                if s < best:
                    best, params, improved = s, trial, True
        if not improved:
            step = [x / 2 for x in step]
        print(f"refine: loss {best:.4f}", flush=True)
    return params[0], params[1:]


def main(argv):
    check = "--check" in argv
    dirs = [a for a in argv if a != "--check"]
    if not dirs:
        print(__doc__)
        return 2
    rows = load(dirs)
    if check:
        print_calibration(calibration(rows, [r["sigma_lib"] for r in rows]))
        return 0
    best = None
    for floor in (0.02, 0.04, 0.06, 0.08, 0.1, 0.14):
        beta, nll = fit(rows, floor)
        print(f"floor {floor:.2f}: NLL {nll:.1f}")
        if best is None or nll < best[2]:
            best = (floor, beta, nll)
    floor, beta, _ = best
    # Then one offset for rays (p2p) and one for cones (p2c and c2c): the smallest with which
    # every regime keeps at least 93.5 % of its errors within 2 sigma.
    for kinds, suffix in (((0,), " p2p"), ((1, 2), " cones")):
        lo, hi = -4.0, 4.0
        for _ in range(50):
            mid = (lo + hi) / 2
            b = [c + (mid if i in kinds else 0.0) for i, c in enumerate(beta)]
            cal = calibration(rows, [sigma_of(r, floor, b) for r in rows])
            if min(v[2] for k, v in cal.items() if k.endswith(suffix)) >= 0.935:
                hi = mid
            else:
                lo = mid
        beta = [c + (hi if i in kinds else 0.0) for i, c in enumerate(beta)]
    floor, beta = refine(rows, floor, beta)
    print(f"\nSigmaModel {{floor, kind_ray, kind_point, kind_clusters, width, near, unreliable, power_ray, power_cones}}:")
    print("{" + ", ".join(f"{c:.3f}f" for c in [floor] + beta) + "}\n")
    print_calibration(calibration(rows, [sigma_of(r, floor, beta) for r in rows]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
