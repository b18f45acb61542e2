#!/usr/bin/python3
"""The uncertainty bound of `adaptune mnmv` (uncertainty/mnmv.h, phi = 0) written
batched in numpy, against adaptune's own bench, alternated in one run:

    /usr/bin/python3 bench/mnmv_numpy.py [BUILD_DIR [OLD_MNMV_BENCH]]

Both bound 10^5 frequencies, the closed-loop example's 30 points repeated
(examples/mnmv-closed-loop.json, the data of build/bench/mnmv_bench), with the
same algebra per frequency: the closed loop R of Lemma 1, e_o and M12, the
right-hand side of eq. 31, w = P21^+ rhs (an SVD), x and y, the per-block
ratios, the rank-one Delta, the check of I - R11 Delta (its singular values)
and the residual of eq. 31. The script first checks that its delta equals
`adaptune mnmv --json`'s at the 30 points to 1e-12 (relative), so both do the
same work; then it times numpy and the C++ bench alternately, three times each,
and prints the medians per bound. OLD_MNMV_BENCH, another build's
bench/mnmv_bench, is timed in the same alternation (a before-and-after figure).
"""
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
BUILD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build"))
OLD_BENCH = sys.argv[2] if len(sys.argv) > 2 else None
DATA = os.path.join(ROOT, "examples", "mnmv-closed-loop.json")
N = 100000


def complex_matrix(j):
    return np.array(j["re"], dtype=float) + 1j * np.array(j["im"], dtype=float)


def complex_vector(j):
    return np.array(j["re"], dtype=float) + 1j * np.array(j["im"], dtype=float)


def load(n):
    doc = json.load(open(DATA))
    pts = doc["frequencies"]
    idx = np.arange(n) % len(pts)
    stack = lambda key, f: np.stack([f(p[key]) for p in pts])[idx]
    arrays = {k: stack(k, complex_matrix) for k in ("P11", "P12", "P21", "P22", "K")}
    for k in ("r", "y", "u"):
        arrays[k] = stack(k, complex_vector)
    return doc["blocks"], arrays


def bounds(blocks, a):
    P11, P12, P21, P22, K = a["P11"], a["P12"], a["P21"], a["P22"], a["K"]
    r, y_meas, u_meas = a["r"], a["y"], a["u"]
    n_f, n_y, n_u = P22.shape
    I_y, I_u = np.eye(n_y), np.eye(n_u)
    So = np.linalg.inv(I_y - P22 @ K)
    Si = np.linalg.inv(I_u - K @ P22)
    R11 = P11 + P12 @ K @ So @ P21
    R12 = P12 @ Si @ np.concatenate([np.broadcast_to(I_u, (n_f, n_u, n_u)), K], axis=2)
    # T(0): [y; u] = R22 [r; n]
    R22 = np.zeros((n_f, n_y + n_u, n_u + n_y), dtype=complex)
    R22[:, :n_y, :n_u] = So @ P22
    R22[:, :n_y, n_u:] = So
    R22[:, n_y:, :n_u] = Si
    R22[:, n_y:, n_u:] = Si @ K
    rn = np.concatenate([r, np.zeros((n_f, n_y))], axis=1)[..., None]
    yu = np.concatenate([y_meas, u_meas], axis=1)[..., None]
    e_o = yu - R22 @ rn
    M12 = R12 @ rn
    rhs = (I_y - P22 @ K) @ e_o[:, :n_y]
    U, s, Vh = np.linalg.svd(P21, full_matrices=False)
    w = np.conj(np.swapaxes(Vh, 1, 2)) @ ((np.conj(np.swapaxes(U, 1, 2)) @ rhs) / s[..., None])
    y = w
    x = M12 + R11 @ y
    n_eta, n_xi = P11.shape[1], P11.shape[2]
    Delta = np.zeros((n_f, n_xi, n_eta), dtype=complex)
    delta = np.zeros(n_f)
    at_eta = at_xi = 0
    for m, n in blocks:
        xj, yj = x[:, at_eta:at_eta + n], y[:, at_xi:at_xi + m]
        xn = np.linalg.norm(xj, axis=(1, 2))
        delta = np.maximum(delta, np.linalg.norm(yj, axis=(1, 2)) / xn)
        Delta[:, at_xi:at_xi + m, at_eta:at_eta + n] = yj @ np.conj(np.swapaxes(xj, 1, 2)) / (xn**2)[:, None, None]
        at_eta, at_xi = at_eta + n, at_xi + m
    loop = np.eye(n_eta) - R11 @ Delta
    sv = np.linalg.svd(loop, compute_uv=False)
    if not np.all(sv[:, -1] > 1e-12 * sv[:, 0]):
        raise RuntimeError("assumption 4 fails somewhere")
    xi = Delta @ np.linalg.solve(loop, M12)
    residual = np.linalg.norm(P21 @ xi - rhs, axis=(1, 2)) / np.linalg.norm(rhs, axis=(1, 2))
    return delta, residual


def check():
    out = subprocess.run([os.path.join(BUILD, "adaptune"), "mnmv", "--frequency-data", DATA, "--json"],
                         capture_output=True, text=True, check=True).stdout
    ref = np.array([b["phi_zero"]["delta"] for b in json.loads(out)["bounds"]])
    blocks, a = load(len(ref))
    delta, residual = bounds(blocks, a)
    worst = float(np.max(np.abs(delta - ref) / np.abs(ref)))
    assert worst < 1e-12, f"numpy's delta differs from adaptune's by {worst:.3g}"
    assert float(np.max(residual)) < 1e-12
    return worst


def time_numpy(blocks, a):
    t0 = time.perf_counter()
    bounds(blocks, a)
    return (time.perf_counter() - t0) / N


def time_cpp(bench=None):
    out = subprocess.run([bench or os.path.join(BUILD, "bench", "mnmv_bench"), "--benchmark_filter=PhiZero",
                          "--benchmark_format=json"], capture_output=True, text=True, check=True).stdout
    run = json.loads(out)["benchmarks"][0]
    return run["real_time"] * {"ms": 1e-3, "us": 1e-6, "ns": 1e-9, "s": 1.0}[run["time_unit"]] / N


def main():
    worst = check()
    blocks, a = load(N)
    numpy_s, cpp_s, old_s = [], [], []
    for _ in range(3):
        numpy_s.append(time_numpy(blocks, a))
        cpp_s.append(time_cpp())
        if OLD_BENCH:
            old_s.append(time_cpp(OLD_BENCH))
    n, c = statistics.median(numpy_s), statistics.median(cpp_s)
    print(f"delta equal to adaptune mnmv's at the 30 points (largest relative difference {worst:.1e})")
    print(f"numpy {np.__version__}, batched over 10^5: {n * 1e6:.2f} us per bound "
          f"(runs: {', '.join(f'{x * 1e6:.2f}' for x in numpy_s)})")
    print(f"adaptune (mnmv_bench, phi = 0):   {c * 1e6:.2f} us per bound "
          f"(runs: {', '.join(f'{x * 1e6:.2f}' for x in cpp_s)})")
    print(f"numpy / adaptune: {n / c:.2f}")
    if old_s:
        o = statistics.median(old_s)
        print(f"{OLD_BENCH}: {o * 1e6:.2f} us per bound "
              f"(runs: {', '.join(f'{x * 1e6:.2f}' for x in old_s)}); old / new: {o / c:.2f}")


if __name__ == "__main__":
    main()
