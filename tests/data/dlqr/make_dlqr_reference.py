"""Reference values for tests/dlqr.rs: discrete-time LQR on 20 random systems, by SciPy.

Run (any Python with numpy and scipy; the test suite never runs it):
    python3 tests/data/dlqr/make_dlqr_reference.py > tests/data/dlqr/dlqr_reference.json

For each system x_{k+1} = A x_k + B u_k with stage cost x'Qx + 2x'Su + u'Ru and initial
covariance V, P* is scipy.linalg.solve_discrete_are(A, B, Q, R, s=S) (the extended-pencil QZ
method: independent of advobs' doubling + Newton solver), the gain in the paper's convention
u = Kx is K* = -(R + B'P*B)^-1 (B'P*A + S'), and J* = tr(P* V). The weight [[Q, S], [S', R]]
is positive semidefinite with R > 0; half the systems have S = 0, and about a third have an
open-loop unstable A. Each case also records the DARE's relative residual and the spectral
radius of A + BK*, both recomputed here in numpy.
"""

import json
import sys

import numpy as np
import scipy
import scipy.linalg as sl


def case(rng, idx):
    n = int(rng.integers(2, 9))
    m = int(rng.integers(1, n + 1))
    a = rng.standard_normal((n, n))
    rho = max(abs(np.linalg.eigvals(a)))
    target = [0.5, 0.95, 1.3][idx % 3]
    a *= target / rho
    b = rng.standard_normal((n, m))
    l = rng.standard_normal((n + m, n + m))
    w = l @ l.T / (n + m) + 0.1 * np.eye(n + m)
    q, s, r = w[:n, :n], w[:n, n:], w[n:, n:]
    if idx % 2 == 0:
        s = np.zeros((n, m))
    lv = rng.standard_normal((n, n))
    v = lv @ lv.T / n + 0.5 * np.eye(n)
    p = sl.solve_discrete_are(a, b, q, r, s=s)
    p = (p + p.T) / 2
    rx = r + b.T @ p @ b
    f = b.T @ p @ a + s.T
    k = -np.linalg.solve(rx, f)
    res = a.T @ p @ a - p - f.T @ np.linalg.solve(rx, f) + q
    rel_res = np.linalg.norm(res) / np.linalg.norm(p)
    radius = max(abs(np.linalg.eigvals(a + b @ k)))
    rows = lambda x: [list(map(float, row)) for row in x]
    return {
        "n": n,
        "m": m,
        "A": rows(a),
        "B": rows(b),
        "Q": rows(q),
        "R": rows(r),
        "S": rows(s),
        "V": rows(v),
        "P": rows(p),
        "K": rows(k),
        "J": float(np.trace(p @ v)),
        "relative_residual": float(rel_res),
        "spectral_radius": float(radius),
    }


def main():
    rng = np.random.default_rng(20261217)
    cases = [case(rng, i) for i in range(20)]
    out = {
        "generator": "tests/data/dlqr/make_dlqr_reference.py",
        "scipy": scipy.__version__,
        "numpy": np.__version__,
        "seed": 20261217,
        "cases": cases,
    }
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
