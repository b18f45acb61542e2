"""A two-input, two-output discrete linear plant for the ILC tests: the same
repetition as a callable (repeat) and as a JSON-lines process (run as a
script). x(k+1) = A x(k) + B u(k), y(k+1) = C x(k+1), from x(0) = 0."""
import json
import sys

import numpy as np

A = np.array([[0.9, 0.1, 0.0], [-0.2, 0.8, 0.1], [0.0, 0.05, 0.7]])
B = np.array([[0.5, 0.0], [0.1, 0.3], [0.0, 0.4]])
C = np.array([[1.0, 0.0, 0.2], [0.0, 1.0, -0.1]])


def repeat(u):
    u = np.asarray(u, dtype=float)
    x = np.zeros(3)
    y = np.zeros((u.shape[0], 2))
    for k in range(u.shape[0]):
        x = A @ x + B @ u[k]
        y[k] = C @ x
    return y


def lifted(p):
    """The (2p x 2p) lifted model of repeat, rows y(1..p), columns u(0..p-1), time-major."""
    G = np.zeros((2 * p, 2 * p))
    for i in range(p):
        for j in range(i + 1):
            G[2 * i:2 * i + 2, 2 * j:2 * j + 2] = C @ np.linalg.matrix_power(A, i - j) @ B
    return G


if __name__ == "__main__":
    for line in sys.stdin:
        print(json.dumps({"y": repeat(json.loads(line)["u"]).tolist()}), flush=True)
