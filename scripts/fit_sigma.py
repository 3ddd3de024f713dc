#!/usr/bin/env python3
"""Fits the coefficients of libimpostor's predicted error (libimpostor/src/sigma.h).

    scripts/fit_sigma.py [--check | --partial-only] RUN_DIR...

RUN_DIR: output directories of `pcso eval MESH -o RUN_DIR` (queries.csv and summary.json).
queries.csv carries, per query, what the library computes sigma from (imp_asset_sigma_terms:
the shaft's kind, the candidates' count, spread and best similarity, the threshold, the
footprint w / D and the nearer end's distance e / D); this script only combines them. The
model, as sigma.h computes it:

    sigma = (V (1 - V) + floor^2)^p_kind * (spread + spread_floor)^p_spread
            * exp(c_kind + c_width ln(w / D + 0.01) + c_near / (1 + 4 e / D)
                  + c_angle (1 - s_best) / (1 - T) + c_contact [contact] + c_partial [partial]
                  + c_unreliable [flagged])

contact: an end in the box of a one-node asset (queries.csv's `contact`) or
IMP_FLAG_ENDPOINT_INSIDE; partial: the box centre projects outside the shaft (queries.csv's
`partial`); flagged: another bit of the unreliable mask. Culled
answers (sigma 0) are left out. For each (floor, spread_floor) of a small grid, least squares
of log(|error| + 0.003) on the terms (log sigma is linear in the other coefficients; a
Gaussian likelihood, tried first, let the heavy tails drown the candidates' spread); then one
common offset so that 94 % of the pooled errors lie within 2 sigma, then a coordinate search
moves every coefficient towards the targets themselves (per regime and kind, 63-72 % within
sigma and 94 % within 2 sigma, the 2-sigma share weighted most). Prints the coefficients in the order of SigmaModel and the per-regime calibration.
--check prints the calibration of the queries.csv `sigma` column (what the library computed)
instead of fitting. --partial-only holds sigma.h's coefficients and tries c_partial = 0, 0.5,
..., 2.5: it prints each one's calibration and picks the smallest that brings every regime
and kind to 93 % within 2 sigma (else the last).

Pure Python (no numpy) on purpose: it runs wherever `pcso eval` does.
"""
import csv
import json
import math
import sys
from pathlib import Path

CULLED, CONTACT, OTHER_UNRELIABLE = 0x1, 0x8, 0x2 | 0x4 | 0x10
KINDS = ("p2p", "p2c", "c2c")
# The coefficients of SigmaModel in its order, and which of them are the nonlinear floors.
NAMES = ("floor", "kind_ray", "kind_point", "kind_clusters", "width", "near", "unreliable",
         "power_ray", "power_cones", "spread_floor", "power_spread", "angle", "contact",
         "partial")
SIGMA_H = Path(__file__).resolve().parent.parent / "libimpostor" / "src" / "sigma.h"


def features(row):
    """The terms of one queries.csv row that enter log sigma linearly, in SigmaModel's order
    (c_kind one-hot, width, near, unreliable; the angle, contact and partial terms after the
    powers)."""
    kind = int(row["sigma_kind"])
    width = math.log(float(row["footprint"]) + 0.01) if kind != 0 else 0.0
    near = 1.0 / (1.0 + 4.0 * float(row["end_distance"]))
    flags = int(row["flags"])
    threshold, best = float(row["threshold"]), float(row["best_similarity"])
    angle = (1.0 - best) / (1.0 - threshold) if int(row["candidates"]) > 0 and threshold < 1 else 0.0
    x = [1.0 if kind == k else 0.0 for k in range(3)]
    x += [width, near, 1.0 if flags & OTHER_UNRELIABLE else 0.0]
    # The library's contact term: an end in the box of a one-node asset (the `contact` column,
    # absent in older runs) or IMP_FLAG_ENDPOINT_INSIDE.
    contact = flags & CONTACT or int(row.get("contact") or 0)
    partial = int(row.get("partial") or 0)
    return x, [angle, 1.0 if contact else 0.0, 1.0 if partial else 0.0]


def load(run_dirs):
    rows = []
    for d in run_dirs:
        summary = json.loads((Path(d) / "summary.json").read_text())
        with open(Path(d) / "queries.csv", newline="") as f:
            for r in csv.DictReader(f):
                if int(r["flags"]) & CULLED:
                    continue
                x, tail = features(r)
                v = min(max(float(r["impostor"]), 0.0), 1.0)
                rows.append({
                    "mesh": summary["mesh"]["name"], "ray": r["kind"] == "p2p",
                    "regime": r["regime"], "kind": r["kind"], "u": v * (1 - v), "x": x,
                    "tail": tail, "spread": float(r["spread"]), "e": float(r["error"]),
                    "sigma_lib": float(r["sigma"]),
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


def linear_terms(r, floor, spread_floor):
    """Every term of log sigma that multiplies a coefficient, for the given floors, in the order
    of SigmaModel less the two floors."""
    lu = math.log(r["u"] + floor * floor)
    return r["x"] + ([lu, 0.0] if r["ray"] else [0.0, lu]) + \
        [math.log(r["spread"] + spread_floor)] + r["tail"]


def to_params(floor, spread_floor, beta):
    """SigmaModel's order: floor, the 8 first coefficients, spread_floor, the last 4."""
    return [floor] + beta[:8] + [spread_floor] + beta[8:]


def from_params(p):
    return p[0], p[9], p[1:9] + p[10:]


def fit(rows, floor, spread_floor, eps=0.003):
    """Least squares of log(|e| + eps) on the terms: a model of the typical error, which the
    heavy tails do not pull around as they pull a Gaussian likelihood (the tails are the
    calibration step's business). Returns the coefficients and the residual sum of squares."""
    xs = [linear_terms(r, floor, spread_floor) for r in rows]
    ys = [math.log(abs(r["e"]) + eps) for r in rows]
    n = len(xs[0])
    h = [[1e-6 * (i == j) for j in range(n)] for i in range(n)]
    g = [0.0] * n
    for x, y in zip(xs, ys):
        for i, xi in enumerate(x):
            if xi == 0.0:
                continue
            g[i] += xi * y
            for j, xj in enumerate(x):
                h[i][j] += xi * xj
    beta = solve(h, g)
    rss = sum((y - sum(xi * bi for xi, bi in zip(x, beta))) ** 2 for x, y in zip(xs, ys))
    return beta, rss


def shift_to_targets(rows, params):
    """One offset on every c_kind (a common scale of sigma) so that the pooled share within
    2 sigma is 94 %: the calibration step's starting point."""
    lo, hi = -6.0, 6.0
    for _ in range(40):
        mid = (lo + hi) / 2
        p = params[:]
        for i in (1, 2, 3):
            p[i] += mid
        sig = sigmas(rows, p)
        share = sum(abs(r["e"]) <= 2 * s for r, s in zip(rows, sig)) / len(rows)
        if share >= 0.94:
            hi = mid
        else:
            lo = mid
    for i in (1, 2, 3):
        params[i] += hi
    return params


def sigmas(rows, params):
    floor, spread_floor, beta = from_params(params)
    out = []
    for r in rows:
        z = sum(xi * b for xi, b in zip(linear_terms(r, floor, spread_floor), beta))
        out.append(min(1.0, math.exp(min(50.0, z))))
    return out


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
    """How far a calibration is from the targets (every regime and kind: 63-72 % within sigma,
    94 % within 2 sigma), the 2-sigma share weighted most."""
    total = 0.0
    for _, w1, w2, _, _ in cal.values():
        total += 20 * max(0.0, 0.94 - w2) + 2 * max(0.0, w1 - 0.72) + 2 * max(0.0, 0.63 - w1)
    return total


def refine(rows, params, rounds=30):
    """Coordinate search from the likelihood fit on the calibration targets themselves."""
    def score(p):
        return loss(calibration(rows, sigmas(rows, p)))

    best = score(params)
    step = [0.2 * max(abs(p), 0.1) if i in (0, 9) else 0.3 for i, p in enumerate(params)]
    for _ in range(rounds):
        improved = False
        for i in range(len(params)):
            for sign in (1, -1):
                trial = params[:]
                trial[i] += sign * step[i]
                if trial[0] <= 0 or trial[9] <= 0:
                    continue
                s = score(trial)
                if s < best:
                    best, params, improved = s, trial, True
        if not improved:
            step = [x / 2 for x in step]
        print(f"refine: loss {best:.4f}", flush=True)
    return params


def library_params():
    """The coefficients of kSigmaModel in sigma.h, in SigmaModel's order."""
    text = SIGMA_H.read_text()
    body = text[text.index("kSigmaModel = {") + len("kSigmaModel = {"):]
    body = body[:body.index("}")]
    params = [float(c.strip().rstrip("f")) for c in body.split(",")]
    if len(params) != len(NAMES):
        raise SystemExit(f"{SIGMA_H}: {len(params)} coefficients, expected {len(NAMES)}")
    return params


def fit_partial(rows):
    """c_partial with the other coefficients of sigma.h held (see the module's docstring)."""
    params = library_params()
    for step in range(6):
        params[-1] = 0.5 * step
        cal = calibration(rows, sigmas(rows, params))
        print(f"\nc_partial {params[-1]:.1f}:")
        print_calibration(cal)
        if all(w2 >= 0.93 for _, _, w2, _, _ in cal.values()):
            break
    print(f"\nc_partial = {params[-1]:.1f}")
    return 0


def main(argv):
    check = "--check" in argv
    partial_only = "--partial-only" in argv
    dirs = [a for a in argv if a not in ("--check", "--partial-only")]
    if not dirs:
        print(__doc__)
        return 2
    rows = load(dirs)
    if check:
        print_calibration(calibration(rows, [r["sigma_lib"] for r in rows]))
        return 0
    if partial_only:
        return fit_partial(rows)
    best = None
    for floor in (0.02, 0.05, 0.1):
        for spread_floor in (0.003, 0.01, 0.03):
            beta, rss = fit(rows, floor, spread_floor)
            print(f"floor {floor:.3f} spread_floor {spread_floor:.3f}: RSS {rss:.1f}", flush=True)
            if best is None or rss < best[1]:
                best = (to_params(floor, spread_floor, beta), rss)
    params = shift_to_targets(rows, best[0])
    print_calibration(calibration(rows, sigmas(rows, params)))
    params = refine(rows, params)
    print(f"\nSigmaModel {{{', '.join(NAMES)}}}:")
    print("{" + ", ".join(f"{c:.3f}f" for c in params) + "}\n")
    print_calibration(calibration(rows, sigmas(rows, params)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
