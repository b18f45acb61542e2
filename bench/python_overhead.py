"""What a Python callable costs adaptune beyond the callable itself (BENCHMARKS.md).

- evaluator: per experiment of learn, the path adaptune takes from C++ (GIL taken, the params dict
  built, the callable called, its reply checked and turned into an outcome, GIL released), timed by
  adaptune._core.evaluator_calls, minus the callable's own time with a ready dict, timed in Python;
- ILC process: per repetition, u (p x m) handed to Python as a numpy array and the returned y (p x q)
  checked and copied (adaptune._core.repetition_calls), minus the callable's own time on that array.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py [--calls N] [--rounds R]

Prints the median over R rounds of each (the machine is shared: medians of rounds, both measured in the
same round).
"""
import argparse
import statistics
import time

import numpy as np

from adaptune import _core


def reply(params):
    return {"rms": 0.1, "me": 0.2, "st": 3.0}


def own_time(f, arg, n):
    start = time.perf_counter()
    for _ in range(n):
        f(arg)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    n = args.calls
    names = ["sigma1", "sigma2", "L", "Ltilde"]
    rows = {}
    for p in (100, 1000):
        ys = np.zeros((p, 1))
        rows[f"ILC process p = {p}, m = q = 1"] = (lambda u, ys=ys: ys, p)
    results = {"evaluator (4 parameters)": []}
    for label in rows:
        results[label] = []
    for _ in range(args.rounds):
        total = _core.evaluator_calls(reply, names, n) / n
        own = own_time(reply, {k: 1.0 for k in names}, n) / n
        results["evaluator (4 parameters)"].append((total, own))
        for label, (f, p) in rows.items():
            m = max(1, n // 10)
            total = _core.repetition_calls(f, p, 1, 1, m) / m
            own = own_time(f, np.ones((p, 1)), m) / m
            results[label].append((total, own))
    print(f"{'path':34s} {'per call':>10s} {'callable':>10s} {'overhead':>10s}   (median of {args.rounds} rounds, us)")
    for label, samples in results.items():
        total = statistics.median(t for t, _ in samples) * 1e6
        own = statistics.median(o for _, o in samples) * 1e6
        over = statistics.median((t - o) for t, o in samples) * 1e6
        print(f"{label:34s} {total:10.2f} {own:10.2f} {over:10.2f}")


if __name__ == "__main__":
    main()
