#!/usr/bin/python3
"""The antenna's closed loop written independently in numpy, timed side by side
with adaptune's exact path in the same run.

    /usr/bin/python3 bench/numpy_loop.py [--adaptune build/adaptune]
        [--bench build/bench/simulate_bench] [--repetitions 5]

The numpy loops read the built-in region (`adaptune simulate --print-region`),
discretises the plant and the reference model by the zero-order hold (the
matrix exponential of [[A, B], [0, 0]] h, by scaling and squaring of a Taylor
series), and runs the SISO law of Gao et al. eqs. 1-4 in its backward-
difference form, one sample at a time: once with every signal a numpy array,
once with numpy for the plant and Python floats for the rest. Their RMS and ME
must equal `adaptune simulate --json`'s to 1e-9 (relative), or the
script exits 1: the two loops do the same work. Timings: the median of
--repetitions runs of each, alternated (each numpy run includes its ZOH); adaptune's is simulate_bench's
BM_ClosedLoopExactZoh in the same run.
"""

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
import tomllib

import numpy as np


def expm(m):
    """exp(m) by scaling and squaring of an 18-term Taylor series."""
    norm = np.linalg.norm(m, 1)
    s = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    a = m / (2.0 ** s)
    result = np.eye(m.shape[0])
    term = np.eye(m.shape[0])
    for k in range(1, 19):
        term = term @ a / k
        result = result + term
    for _ in range(s):
        result = result @ result
    return result


def zoh(a, b, h):
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a * h
    aug[:n, n:] = b * h
    e = expm(aug)
    return e[:n, :n], e[:n, n:]


def antenna_matrices(region):
    modes = region["plant"]["modes"]
    n = 2 * len(modes)
    a = np.zeros((n, n))
    b = np.zeros((n, 1))
    c = np.zeros((1, n))
    x0 = np.zeros(n)
    blend = region["plant"]["rate_blend"]
    for i, mode in enumerate(modes):
        w, z, g = mode["frequency"], mode["damping"], mode["gain"]
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i] = -w * w
        a[2 * i + 1, 2 * i + 1] = -2.0 * z * w
        b[2 * i + 1, 0] = g
        c[0, 2 * i] = g
        c[0, 2 * i + 1] = g * blend
        x0[2 * i] = mode["q0"]
        x0[2 * i + 1] = mode["qdot0"]
    ref = region["reference"]
    w, z = ref["omega"], ref["zeta"]
    ar = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    br = np.array([[0.0], [w * w]])
    xm0 = np.array([ref["y0"], ref["ydot0"]])
    return a, b, c, x0, ar, br, xm0


def setup(region):
    h = region["controller"]["sample_period"]
    a, b, c, x0, ar, br, xm0 = antenna_matrices(region)
    ad, bd = zoh(a, b, h)
    ard, brd = zoh(ar, br, h)
    p = {k: (v["initial"] if isinstance(v, dict) else v)
         for k, v in region["parameters"].items()}
    T = np.array(region["controller"]["T"])
    Tbar = np.array(region["controller"]["Tbar"])
    return dict(h=h, ad=ad, bd=bd[:, 0], c=c[0], x0=x0, ard=ard, brd=brd[:, 0],
                xm0=xm0, ci=1.0 / (1.0 + h * p["sigma1"]),
                cp=1.0 / (1.0 + h * p["sigma2"]), gl=h * p["L"] * T,
                gt=h * p["Ltilde"] * Tbar, um=region["reference"]["command"],
                intervals=round(region["simulation"]["horizon"] / h))


def metrics(errors, h):
    """RMS by the trapezoidal rule over the horizon, ME the largest |e|."""
    sq = errors * errors
    span = (len(errors) - 1) * h
    rms = math.sqrt(np.sum(0.5 * (sq[1:] + sq[:-1]) * h) / span)
    return rms, float(np.max(np.abs(errors)))


def run_arrays(region):
    """Every signal a numpy array: the loop as most numpy code is written."""
    s = setup(region)
    ad, bd, c, ard, brd = s["ad"], s["bd"], s["c"], s["ard"], s["brd"]
    ci, cp, gl, gt, um = s["ci"], s["cp"], s["gl"], s["gt"], s["um"]
    n = s["intervals"]
    x, xm = s["x0"].copy(), s["xm0"].copy()
    ki = np.zeros(4)
    kp = np.zeros(4)
    errors = np.empty(n + 1)
    for k in range(n + 1):
        e = xm[0] - c @ x
        r = np.array([e, xm[0], xm[1], um])
        ki = (ki + e * gl * r) * ci
        kp = (kp + e * gt * r) * cp
        u = (ki + kp) @ r
        errors[k] = e
        if k == n:
            break
        x = ad @ x + bd * u
        xm = ard @ xm + brd * um
    return metrics(errors, s["h"])


def run_tuned(region):
    """numpy for the 12-state plant only, Python floats for the reference
    model and the four gains of each kind: the fastest loop found in plain
    numpy."""
    s = setup(region)
    adb = np.hstack([s["ad"], s["bd"][:, None]])  # x <- [Ad Bd] [x; u]
    c = s["c"]
    (a11, a12), (a21, a22) = s["ard"]
    b1, b2 = s["brd"]
    ci, cp, um = s["ci"], s["cp"], s["um"]
    gl, gt = [float(v) for v in s["gl"]], [float(v) for v in s["gt"]]
    n = s["intervals"]
    z = np.append(s["x0"], 0.0)
    m1, m2 = (float(v) for v in s["xm0"])
    ki = [0.0] * 4
    kp = [0.0] * 4
    errors = np.empty(n + 1)
    for k in range(n + 1):
        e = m1 - float(c @ z[:-1])
        r = (e, m1, m2, um)
        u = 0.0
        for j in range(4):
            ki[j] = (ki[j] + e * gl[j] * r[j]) * ci
            kp[j] = (kp[j] + e * gt[j] * r[j]) * cp
            u += (ki[j] + kp[j]) * r[j]
        errors[k] = e
        if k == n:
            break
        z[-1] = u
        z[:-1] = adb @ z
        m1, m2 = a11 * m1 + a12 * m2 + b1 * um, a21 * m1 + a22 * m2 + b2 * um
    return metrics(errors, s["h"])


def adaptune_run_us(bench):
    out = subprocess.run(
        [bench, "--benchmark_filter=BM_ClosedLoopExactZoh$",
         "--benchmark_repetitions=1", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    rows = json.loads(out)["benchmarks"]
    return rows[0]["real_time"]  # microseconds


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--adaptune", default="build/adaptune")
    ap.add_argument("--bench", default="build/bench/simulate_bench")
    ap.add_argument("--repetitions", type=int, default=5)
    args = ap.parse_args()

    text = subprocess.run([args.adaptune, "simulate", "--print-region"],
                          check=True, capture_output=True, text=True).stdout
    region = tomllib.loads(text)
    own = json.loads(subprocess.run([args.adaptune, "simulate", "--json"],
                                    check=True, capture_output=True,
                                    text=True).stdout)
    loops = (("numpy, arrays throughout", run_arrays),
             ("numpy plant, Python-float controller", run_tuned))
    for label, run in loops:
        rms, me = run(region)
        for name, mine, theirs in (("rms", rms, own["rms"]),
                                   ("me", me, own["me"])):
            if abs(mine - theirs) > 1e-9 * abs(theirs):
                print(f"{label}: {name} = {mine!r}, adaptune {theirs!r}: "
                      "the loops differ", file=sys.stderr)
                return 1

    times = {label: [] for label, _ in loops}
    adaptune_ms = []
    for _ in range(args.repetitions):
        for label, run in loops:
            t0 = time.perf_counter()
            run(region)
            times[label].append((time.perf_counter() - t0) * 1e3)
        adaptune_ms.append(adaptune_run_us(args.bench) * 1e-3)
    a = statistics.median(adaptune_ms)
    samples = own["simulation"]["sample_hits"]
    print(f"antenna closed loop, {samples} samples; every loop's RMS and ME "
          "equal adaptune's to 1e-9")
    print("| loop | median per run | per sample | ratio to adaptune |")
    print("|---|---|---|---|")
    for label, _ in loops:
        t = statistics.median(times[label])
        print(f"| {label} (numpy {np.__version__}) | {t:.2f} ms "
              f"| {t * 1e6 / samples:.0f} ns | {t / a:.0f}x |")
    print(f"| adaptune exact path (simulate_bench) | {a:.3f} ms "
          f"| {a * 1e6 / samples:.0f} ns | 1 |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
