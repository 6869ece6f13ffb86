"""Benchmarks of the Python package (run by hand, never in CI).

1. Per-call overhead of the binding over the Rust call, on ``advobs.lqr`` at n = 5: the time of
   ``advobs.lqr(A, B, Q, R)`` from Python minus the time of the same Rust function
   (validation + CARE + eigenvalues) timed in a Rust loop (``_advobs._lqr_rust_seconds``).
   Target: under 50 us.
2. ``advobs.design`` at n = 40 (examples/random/rand_n40.toml, Problem 1 at lambda = 0.1 J*)
   side by side with the peer a Python user has today: python-control for K*, J* and CVXPY +
   Clarabel for the SDP of Theorem 3 (eq. 20, Algorithm 1), in the same process. Each result's
   tr(W V) is recomputed with SciPy's Lyapunov solver.

Setup (a venv of its own; CVXPY is a bench-only dependency):

    python3 -m venv .venv-bench
    MATURIN_PEP517_ARGS="--profile release" .venv-bench/bin/pip install ./python
    .venv-bench/bin/pip install scipy control cvxpy clarabel
    .venv-bench/bin/python python/bench/bench.py [--quick]
"""

import argparse
import os
import pathlib
import platform
import statistics
import time
import timeit

import numpy as np

import advobs
from advobs import _advobs

REPO = pathlib.Path(__file__).resolve().parents[2]


def per_call(fn, number, repeat=7):
    """Median seconds per call over `repeat` runs of `number` calls."""
    return statistics.median(t / number for t in timeit.repeat(fn, number=number, repeat=repeat))


def bench_lqr_overhead(quick):
    rng = np.random.default_rng(0)
    n, m = 5, 2
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    Q, R = np.eye(n), np.eye(m)
    number = 500 if quick else 5000
    t_py = per_call(lambda: advobs.lqr(A, B, Q, R), number)
    t_ext = per_call(lambda: _advobs.lqr(A, B, Q, R, "advobs.lqr()"), number)
    t_rust = statistics.median(_advobs._lqr_rust_seconds(A, B, Q, R, number) for _ in range(7))
    print(f"lqr, n = {n}, m = {m} ({number} calls x 7, median):")
    print(f"  Rust call (validation + CARE + eig), timed in Rust  {t_rust * 1e6:8.1f} us")
    print(f"  extension call advobs._advobs.lqr                  {t_ext * 1e6:8.1f} us")
    print(f"  advobs.lqr (Python layer + extension)              {t_py * 1e6:8.1f} us")
    print(f"  overhead over the Rust call                        {(t_py - t_rust) * 1e6:8.1f} us"
          f"  (extension alone {(t_ext - t_rust) * 1e6:.1f} us)")
    try:
        import control

        t_c = per_call(lambda: control.lqr(A, B, Q, R), max(number // 10, 50))
        print(f"  control.lqr (for reference)                        {t_c * 1e6:8.1f} us")
    except ImportError:
        pass
    return t_py - t_rust


def trace_wv(A, B, C, V, K):
    import scipy.linalg

    M = A + B @ K
    W = scipy.linalg.solve_continuous_lyapunov(M.T, -C.T @ C)
    return float(np.trace(W @ V))


def peer_problem1(A, B, C, Q, R, V, lam):
    """python-control + CVXPY/Clarabel: Theorem 3's SDP (eq. 20), K = X S^-1."""
    import control
    import cvxpy as cp
    import scipy.linalg

    n, m = B.shape
    t0 = time.perf_counter()
    _, P, _ = control.lqr(A, B, Q, R)
    J = float(np.trace(P @ V))
    X = cp.Variable((m, n))
    S = cp.Variable((n, n), symmetric=True)
    Z = cp.Variable((m, m), symmetric=True)
    Rh = scipy.linalg.sqrtm(R).real
    cons = [
        A @ S + B @ X + S @ A.T + X.T @ B.T + V == 0,
        cp.trace(S @ Q) + cp.trace(Z) <= J + lam,
        cp.bmat([[Z, Rh @ X], [(Rh @ X).T, S]]) >> 0,
        Z >> 0,
        S >> 0,
    ]
    prob = cp.Problem(cp.Minimize(cp.trace(C @ S @ C.T)), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as e:
        # Reported as the peer's outcome (the row shows the time until it gave up).
        return time.perf_counter() - t0, None, f"failed: {e}"
    K = X.value @ np.linalg.inv(S.value)
    return time.perf_counter() - t0, K, prob.status


def bench_design_n40(quick):
    path = REPO / "examples" / "random" / "rand_n40.toml"
    p = advobs.load(path)
    J = advobs.nominal(p).lq_cost
    lam = 0.1 * J
    A, B, C, Q, R, V = p.A, p.B, p.C, p.Q, p.R, p.V
    print(f"\nProblem 1 on {path.relative_to(REPO)} (n = {p.n}, m = {p.m}, p = {p.p}), "
          f"lambda = 0.1 J* = {lam:.6g}:")
    rows = []
    t = per_call(lambda: advobs.design(p, lam=lam), 3 if quick else 10, repeat=3)
    d = advobs.design(p, lam=lam)
    rows.append(("advobs.design (dual search)", t, trace_wv(A, B, C, V, d.K), d.status))
    t0 = time.perf_counter()
    d = advobs.design(p, lam=lam, method="sdp")
    t = time.perf_counter() - t0
    rows.append(("advobs.design method='sdp' (Algorithm 1, Clarabel in Rust)", t,
                 trace_wv(A, B, C, V, d.K), d.status))
    try:
        t, K, status = peer_problem1(A, B, C, Q, R, V, lam)
        rows.append(("python-control + CVXPY + Clarabel (Theorem 3 SDP)", t,
                     float("nan") if K is None else trace_wv(A, B, C, V, K), status))
    except ImportError as e:
        print(f"  (peer skipped: {e})")
    for name, t, v, status in rows:
        print(f"  {name:60s} {t:9.3f} s  tr(WV) = {v:.9g}  ({status})")
    if len(rows) == 3 and np.isfinite(rows[2][2]):
        print(f"  speed-up of the dual search over the peer: {rows[2][1] / rows[0][1]:.0f}x; "
              f"of Algorithm 1 in Rust over the peer: {rows[2][1] / rows[1][1]:.1f}x")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    print(f"advobs {advobs.__version__}, Python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    bench_lqr_overhead(args.quick)
    bench_design_n40(args.quick)


if __name__ == "__main__":
    main()
