"""Teach the secant learner a task on a plant written in numpy: a two-mass, two-input system.

Each repetition runs the plant from rest with the input history u (p x 2) and returns the two
positions y(1) .. y(p) (p x 2). The learner never sees the equations; it starts from P0 = 0.05 I
and must reach zero error within m p + 1 repetitions on this linear plant (Beigi, Li & Longman).

    PYTHONPATH=build/python python3 examples/python/secant_ilc_numpy.py [--steps P]
"""
import argparse

import numpy as np
from scipy.linalg import expm

import adaptune

# Two unit masses joined by a spring (k = 4) and each tied to the wall (k = 1), light damping.
K_SPRING, K_WALL, DAMPING = 4.0, 1.0, 0.2
A_C = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                [-(K_WALL + K_SPRING), K_SPRING, -DAMPING, 0],
                [K_SPRING, -(K_WALL + K_SPRING), 0, -DAMPING]])
B_C = np.array([[0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
C = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], dtype=float)


def discretise(h):
    """Zero-order hold, exactly: the exponential of the augmented matrix."""
    n, m = B_C.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A_C, B_C
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


def make_plant(h):
    A, B = discretise(h)

    def repeat(u):
        x = np.zeros(4)
        y = np.empty((u.shape[0], 2))
        for k in range(u.shape[0]):
            x = A @ x + B @ u[k]
            y[k] = C @ x
        return y

    return repeat


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10, help="p, samples of the task")
    parser.add_argument("--horizon", type=float, default=4.0, help="seconds")
    args = parser.parse_args()
    p, h = args.steps, args.horizon / args.steps
    t = h * np.arange(1, p + 1)
    # Move the first mass out and back, hold the second near rest.
    yd = np.column_stack([0.5 * np.sin(np.pi * t / args.horizon) ** 2, 0.1 * np.sin(2 * np.pi * t / args.horizon)])
    r = adaptune.ilc(make_plant(h), yd, inputs=2, max_repetitions=2 * p + 4)
    print(f"secant ILC, p = {p}, m = 2 (m p + 1 = {2 * p + 1}): {r['message']}")
    for k, (sse, step) in enumerate(zip(r["sse"], r["step"])):
        print(f"  repetition {k:2d}  SSE {sse:10.3e}  {step}")
    print(f"converged at repetition {r['converged_at']}")


if __name__ == "__main__":
    main()
