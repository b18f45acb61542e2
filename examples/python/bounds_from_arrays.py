"""Uncertainty bounds from numpy arrays: a nominal model, a true plant that differs from it, one experiment.

The nominal augmented plant P (eta = P11 xi + P12 u, y = P21 xi + P22 u) is a random stable-looking
frequency response with one 2 x 2 uncertainty block; the true system closes xi = Delta_true eta with a
constant Delta_true of norm 0.3. The "measured" y is the true system's response to the input r (open
loop, u = r). adaptune computes, at each frequency, the smallest Delta that reproduces the data (Lim);
with n_xi = n_y it never exceeds the true one's norm.

    PYTHONPATH=build/python python3 examples/python/bounds_from_arrays.py
"""
import numpy as np

import adaptune


def main():
    rng = np.random.default_rng(7)
    F, n_eta, n_xi, n_y, n_u = 20, 2, 2, 2, 1
    omega = np.logspace(-1, 1, F)
    delta_true = rng.standard_normal((n_xi, n_eta))
    delta_true *= 0.3 / np.linalg.norm(delta_true, 2)

    def frf(rows, cols):
        # A first-order roll-off times a random complex gain per entry.
        g = rng.standard_normal((rows, cols)) + 1j * rng.standard_normal((rows, cols))
        return np.array([g / (1 + 1j * w) for w in omega])

    P11, P12, P21, P22 = frf(n_eta, n_xi), frf(n_eta, n_u), frf(n_y, n_xi), frf(n_y, n_u)
    r = np.ones((F, n_u), dtype=complex)
    y = np.empty((F, n_y), dtype=complex)
    for i in range(F):
        eta = np.linalg.solve(np.eye(n_eta) - P11[i] @ delta_true, P12[i] @ r[i])
        y[i] = P21[i] @ (delta_true @ eta) + P22[i] @ r[i]
    b = adaptune.mnmv(blocks=[[n_xi, n_eta]], omega=omega, P11=P11, P12=P12, P21=P21, P22=P22, r=r, y=y)
    print(f"{len(b['delta'])} frequencies bounded, {len(b['failures'])} failed; |Delta_true| = 0.3")
    for w, d in zip(b["omega"], b["delta"]):
        print(f"  omega {w:8.4f} rad/s   delta {d:.4f}")
    print(f"largest bound {b['delta'].max():.4f} (never above 0.3: the true Delta validates the data)")


if __name__ == "__main__":
    main()
