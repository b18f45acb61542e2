"""Tune a PI controller on a plant simulated with scipy.signal, adaptune's rules choosing the experiments.

The plant is a third-order lag 1 / (s + 1)^3 (Astrom and Hagglund's test plant), discretised by
scipy.signal.cont2discrete (zero-order hold, h = 0.05 s); the controller is a discrete PI,
u_k = kp e_k + ki h sum e, on a unit step command followed through a second-order reference
model (omega = 1 rad/s, zeta = 1). The evaluator returns adaptune's metrics of the run: RMS of the
tracking error, its largest magnitude (ME), and the 2 % settling time of the output (ST).

    PYTHONPATH=build/python python3 examples/python/tune_pid_scipy.py [--db FILE]

It prints the PI at the Ziegler-Nichols start and at S_opt, and the number of experiments.
"""
import argparse
import json

import numpy as np
from scipy import signal

import adaptune

H, HORIZON = 0.05, 30.0
N = int(round(HORIZON / H))
PLANT = signal.cont2discrete(signal.tf2ss([1.0], [1.0, 3.0, 3.0, 1.0]), H, method="zoh")
REFERENCE = signal.cont2discrete(signal.tf2ss([1.0], [1.0, 2.0, 1.0]), H, method="zoh")


def step_states(system, inputs):
    """The outputs y_0 .. y_{N-1} of a discrete state space driven by inputs (y_k before u_k acts)."""
    A, B, C, D, _ = system
    x = np.zeros(A.shape[0])
    y = np.empty(len(inputs))
    for k, u in enumerate(inputs):
        y[k] = (C @ x)[0] + D[0, 0] * u
        x = A @ x + B[:, 0] * u
    return y


Y_M = step_states(REFERENCE, np.ones(N))


def run(kp, ki):
    A, B, C, _, _ = PLANT
    x = np.zeros(A.shape[0])
    integral = 0.0
    y = np.empty(N)
    for k in range(N):
        y[k] = (C @ x)[0]
        e = Y_M[k] - y[k]
        integral += H * e
        u = kp * e + ki * integral
        x = A @ x + B[:, 0] * u
        if not np.isfinite(x).all() or abs(y[k]) > 1e6:
            raise ArithmeticError(f"the loop diverged at t = {k * H:.2f} s")
    return y


def evaluator(params):
    y = run(params["kp"], params["ki"])
    e = Y_M - y
    band = 0.02  # 2 % of the unit step
    outside = np.nonzero(np.abs(y - 1.0) > band)[0]
    st = HORIZON if outside.size and outside[-1] == N - 1 else (outside[-1] + 1) * H if outside.size else 0.0
    return {"rms": float(np.sqrt(np.mean(e ** 2))), "me": float(np.max(np.abs(e))), "st": float(st)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default="adaptune.sqlite")
    parser.add_argument("--json", action="store_true", help="one JSON line: start and learned PI")
    args = parser.parse_args()
    # Ziegler-Nichols for 1 / (s + 1)^3: Ku = 8, Tu = 2 pi / sqrt(3) = 3.63 s; PI: kp = 0.45 Ku, Ti = Tu / 1.2.
    kp0 = 0.45 * 8.0
    ki0 = kp0 / (2 * np.pi / np.sqrt(3) / 1.2)
    region = {
        "name": "third-order-lag-scipy",
        "description": "1/(s+1)^3 simulated by scipy.signal, PI from Ziegler-Nichols",
        "parameters": {"kp": {"initial": kp0, "lower": 0.0, "upper": 20.0},
                       "ki": {"initial": ki0, "lower": 0.0, "upper": 20.0}},
        "performance": {"weights": {"rms": 100.0, "me": 10.0, "st": 0.1}},
    }
    r = adaptune.learn(region, evaluator, db=args.db)
    if args.json:
        print(json.dumps({"initial": r["initial"], "optimal": r["optimal"], "evaluations": r["evaluations"]}))
        return
    print(f"session {r['session']}, {r['evaluations']} experiments, {r['termination']}")
    print(f"Ziegler-Nichols  kp = {kp0:.4f}, ki = {ki0:.4f}: PI {r['initial']['pi']:.4f}")
    o = r["optimal"]
    print(f"S_opt            kp = {o['params']['kp']:.4f}, ki = {o['params']['ki']:.4f}: PI {o['pi']:.4f}")


if __name__ == "__main__":
    main()
