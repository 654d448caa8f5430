#!/usr/bin/env python3
"""Fits params/study-dynamics.yaml: the four parameters the study does not state, to its Table 3
and to the speed-sweep path of SPEC section 6 (issue 14).

    cargo build --release && python3 benches/calibrate_study.py            # ~10 min on 2 cores
    python3 benches/calibrate_study.py --quick                              # the grid only

Every candidate is one `gearbox-sim sweep` of the study's model (`--params-file
params/study.yaml`: perfect gears, SPEC section 5's ungated mesh damper) with the wear accrued at
the rated load (`wear_load_torque_nm=198`), over 5218-6318 r/min in 100 r/min steps (so that
5818 r/min, Table 3's speed, is a grid point) for the four wear levels, with the top Lyapunov
exponent. Standard library only; evaluations are cached in OUT/evaluations.jsonl, so a rerun
resumes.

The objective (smaller is better; each term is 0 for a perfect match):

  J = T_motion + T_growth + 0.25 T_size + T_path + T_wear

  T_motion  Table 3's motion at 5818 r/min: per wear level 0 if the class is the study's
            (period-1, period-2, period-2, period-3), 0.5 if both are periodic with a period
            of 2 or more but a different one, 1 otherwise; the mean over the four levels.
  T_growth  Table 3's growth of the x_n peak-to-peak with wear: the mean over the worn levels
            of ln(r / r_study)^2, r = p-p(N_s) / p-p(healthy), r_study = 1.4, 1.8, 2.4.
  T_size    Table 3's absolute p-p: the mean over the levels of ln(pp / pp_study)^2
            (0.05, 0.07, 0.09, 0.12 mm); weighted 1/4, the study's scale being the least
            certain of its figures (docs/study.md).
  T_path    SPEC section 6's path "chaos -> period doubling -> period-1 as speed rises": each
            point is ranked chaos 0, quasi-periodic 0.5, period-n (n >= 2) 1, period-1 2; per
            wear level the L1 distance of the ranks to the nearest non-decreasing sequence of
            ranks (an unresolved point costs 0.5) over 2 x the number of points (the order),
            plus a quarter of the rank distance of the slowest point from chaos and of the
            fastest from period-1 (that the path runs from one end to the other: a level
            that stays in one regime costs 0.5); the mean over the levels.
  T_wear    "with more wear the period-1 window shrinks and the period-doubling window
            grows": the sum over consecutive wear levels of any increase of the period-1 share
            of the speeds and any decrease of the period-n (n >= 2) share.

The search: a grid over the physically defensible ranges of issue 14 (log-spaced), then a
pattern search from the best grid point (one parameter at a time, log steps halved when no
move improves, within the ranges).
"""

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# name -> (low, high): issue 14's ranges (backlash 10-100 um is the full normal backlash; the
# parameter is its half-width).
RANGES = {
    "load_torque_nm": (0.1, 50.0),
    "static_te_amplitude_um": (1.0, 10.0),
    "mesh_damping_ratio": (0.03, 0.17),
    "backlash_half_width_um": (5.0, 50.0),
}
GRID = {
    "load_torque_nm": [0.2, 1.0, 5.0, 25.0],
    "static_te_amplitude_um": [1.0, 3.0, 10.0],
    "mesh_damping_ratio": [0.03, 0.06, 0.12],
    "backlash_half_width_um": [5.0, 15.0, 50.0],
}
WEAR = [0.0, 1e8, 2e8, 3e8]
SPEEDS = "5218:6318:100"
TABLE3_SPEED = 5818.0
STUDY_PERIOD = [1, 2, 2, 3]
STUDY_PP_M = [0.05e-3, 0.07e-3, 0.09e-3, 0.12e-3]


def period_of(cls):
    if cls.startswith("period-"):
        return int(cls.split("-")[1])
    return None


def rank(cls):
    """chaos 0, quasi-periodic 0.5, period-n (n >= 2) 1, period-1 2; None: unresolved."""
    if cls == "chaotic":
        return 0.0
    if cls == "quasi-periodic":
        return 0.5
    n = period_of(cls)
    if n is None:
        return None
    return 2.0 if n == 1 else 1.0


def monotone_distance(ranks):
    """L1 distance of `ranks` to the nearest non-decreasing sequence over {0, 0.5, 1, 2}."""
    levels = [0.0, 0.5, 1.0, 2.0]
    best = [0.0] * len(levels)
    for r in ranks:
        nxt = []
        for j, m in enumerate(levels):
            cost = 0.5 if r is None else abs(r - m)
            nxt.append(min(best[: j + 1]) + cost)
        best = nxt
    return min(best)


def motion_cost(cls, target):
    n = period_of(cls)
    if n == target:
        return 0.0
    if n is not None and n >= 2 and target >= 2:
        return 0.5
    return 1.0


def objective(regimes):
    """The terms of J (module docstring) from a sweep's regimes.json."""
    levels = sorted(regimes, key=lambda lv: lv["wear_cycles"])
    at = []
    path = []
    share1 = []
    share2 = []
    for lv in levels:
        pts = sorted(lv["points"], key=lambda p: p["speed_rpm"])
        p5818 = min(pts, key=lambda p: abs(p["speed_rpm"] - TABLE3_SPEED))
        at.append(p5818)
        ranks = [rank(p["class"]) for p in pts]
        n = len(ranks)
        d = monotone_distance(ranks)
        first = 1.0 if ranks[0] is None else ranks[0]
        last = 1.0 if ranks[-1] is None else ranks[-1]
        path.append(d / (2.0 * n) + 0.25 * (first + (2.0 - last)))
        share1.append(sum(r == 2.0 for r in ranks) / n)
        share2.append(sum(r == 1.0 for r in ranks) / n)
    t_motion = sum(motion_cost(p["class"], t) for p, t in zip(at, STUDY_PERIOD)) / 4
    pp = [max(p["peak_to_peak_displacement_m"], 1e-12) for p in at]
    t_growth = (
        sum(math.log(pp[i] / pp[0] / (STUDY_PP_M[i] / STUDY_PP_M[0])) ** 2 for i in (1, 2, 3))
        / 3
    )
    t_size = sum(math.log(pp[i] / STUDY_PP_M[i]) ** 2 for i in range(4)) / 4
    t_path = sum(path) / len(path)
    t_wear = sum(max(0.0, share1[i + 1] - share1[i]) for i in range(3)) + sum(
        max(0.0, share2[i] - share2[i + 1]) for i in range(3)
    )
    j = t_motion + t_growth + 0.25 * t_size + t_path + t_wear
    return {
        "J": j,
        "T_motion": t_motion,
        "T_growth": t_growth,
        "T_size": t_size,
        "T_path": t_path,
        "T_wear": t_wear,
        "table3": [
            {"wear_cycles": lv["wear_cycles"], "class": p["class"], "pp_um": q * 1e6}
            for lv, p, q in zip(levels, at, pp)
        ],
        "period1_share": share1,
        "doubling_share": share2,
    }


def key_of(params):
    return json.dumps({k: round(params[k], 6) for k in sorted(params)})


class Evaluator:
    def __init__(self, binary, out):
        self.binary = binary
        self.out = out
        self.cache_path = os.path.join(out, "evaluations.jsonl")
        self.cache = {}
        if os.path.exists(self.cache_path):
            with open(self.cache_path) as f:
                for line in f:
                    rec = json.loads(line)
                    rec.update(objective(rec["regimes"]))
                    self.cache[key_of(rec["params"])] = rec

    def __call__(self, params):
        k = key_of(params)
        if k in self.cache:
            return self.cache[k]
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [
                self.binary,
                "sweep",
                "--params-file",
                os.path.join(ROOT, "params", "study.yaml"),
                "--set",
                "wear_load_torque_nm=198",
            ]
            for name, value in params.items():
                cmd += ["--set", f"{name}={value:.6g}"]
            cmd += [
                "--speed-rpm",
                SPEEDS,
                "--wear-cycles",
                ",".join(f"{w:g}" for w in WEAR),
                "--lyapunov",
                "--out",
                tmp,
            ]
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode != 0:
                sys.exit(f"sweep failed ({run.returncode}): {' '.join(cmd)}\n{run.stderr}")
            with open(os.path.join(tmp, "regimes.json")) as f:
                regimes = json.load(f)
        regimes = [
            {
                "wear_cycles": lv["wear_cycles"],
                "points": [
                    {
                        key: p[key]
                        for key in (
                            "speed_rpm",
                            "class",
                            "lyapunov_exponent_per_s",
                            "peak_to_peak_displacement_m",
                            "contact_loss_share",
                        )
                    }
                    for p in lv["points"]
                ],
            }
            for lv in regimes
        ]
        with open(self.cache_path, "a") as f:
            f.write(json.dumps({"params": params, "regimes": regimes}) + "\n")
        rec = {"params": params, "regimes": regimes, **objective(regimes)}
        self.cache[k] = rec
        print(
            f"J = {rec['J']:.3f}  "
            + "  ".join(f"{n}={v:g}" for n, v in params.items())
            + "  | "
            + ", ".join(f"{t['class']} {t['pp_um']:.1f} um" for t in rec["table3"]),
            flush=True,
        )
        return rec


def pattern_search(evaluate, start, step=0.5, min_step=0.06):
    """Coordinate search in log-parameter space from `start`; the log step halves when no
    single move improves J."""
    best = evaluate(start)
    x = dict(start)
    while step >= min_step:
        improved = False
        for name, (lo, hi) in RANGES.items():
            for sign in (1, -1):
                y = dict(x)
                y[name] = min(hi, max(lo, x[name] * math.exp(sign * step)))
                if y[name] == x[name]:
                    continue
                rec = evaluate(y)
                if rec["J"] < best["J"] - 1e-9:
                    best, x, improved = rec, y, True
                    break
        if not improved:
            step *= 0.5
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "gearbox-sim"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "calibrate"))
    ap.add_argument("--quick", action="store_true", help="the grid only, no pattern search")
    args = ap.parse_args()
    if not os.path.exists(args.binary):
        sys.exit(f"{args.binary}: no such binary (cargo build --release first)")
    os.makedirs(args.out, exist_ok=True)
    evaluate = Evaluator(args.binary, args.out)
    names = list(GRID)
    grid = [evaluate(dict(zip(names, vals))) for vals in itertools.product(*GRID.values())]
    best = min(grid, key=lambda r: r["J"])
    if not args.quick:
        best = pattern_search(evaluate, best["params"])
    with open(os.path.join(args.out, "best.json"), "w") as f:
        json.dump(best, f, indent=2)
    for lv in best["regimes"]:
        print(
            f"  N_s = {lv['wear_cycles']:.0e} path: "
            + " ".join(p["class"].replace("period-", "P") for p in lv["points"])
        )
    print(f"\nbest of {len(evaluate.cache)} evaluations: J = {best['J']:.4f}")
    for t in ("T_motion", "T_growth", "T_size", "T_path", "T_wear"):
        print(f"  {t} = {best[t]:.4f}")
    for name, value in best["params"].items():
        lo, hi = RANGES[name]
        print(f"  {name}: {value:.4g}   # range {lo:g}-{hi:g}")
    for t in best["table3"]:
        print(f"  N_s = {t['wear_cycles']:.0e}: {t['class']}, x_n p-p {t['pp_um']:.2f} um")


if __name__ == "__main__":
    main()
