#!/usr/bin/env python3
"""Side by side: scipy's CARE and Lyapunov solvers against advobs on the same matrices.

Run by hand, never in CI (it needs numpy and scipy, which the Rust crates never do):

    python3 -m venv VENV && VENV/bin/pip install numpy scipy
    VENV/bin/python benches/peer/peer.py [--sizes 200,500,1000] [--out benches/peer/results.md]

from the repository root. For each n it draws (numpy, seed 20250017 + n)

* the CARE of `benches/linalg.rs`: A = randn(n, n) / sqrt(n), B = randn(n, n/2), Q = R = I;
* the Lyapunov equation A_l X + X A_l' + I = 0 with A_l = randn(n, n) / sqrt(n) - 1.5 I;

and times

* scipy.linalg.solve_continuous_are(A, B, Q, R) and solve_continuous_lyapunov(A_l, -I)
  (median of --repeats runs, wall clock, numpy's BLAS on all cores);
* advobs::linalg::care and lyap on the very same matrices, through criterion
  (`ADVOBS_PEER_DIR=DIR cargo bench --bench linalg -- peer`, median of 10 samples);
* `advobs lqr FILE --json` end to end (the same A, B; the adversary sees the first n/2 states;
  Q = R = V = I): reading and validating the problem file (including the controllability
  test), the CARE, and every metric of K* (Lyapunov solves, eigenvalues), one run.

It prints a Markdown table with the ratios (scipy time / advobs time) and the date, machine and
load average, and writes it to --out when given.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.linalg as sla


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def timed(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def care_residual(a, b, q, r, x):
    g = b @ np.linalg.solve(r, b.T)
    res = a.T @ x + x @ a - x @ g @ x + q
    scale = 2 * np.linalg.norm(x @ a) + np.linalg.norm(x @ g @ x) + np.linalg.norm(q)
    return np.linalg.norm(res) / scale


def lyap_residual(a, x, q):
    res = a @ x + x @ a.T + q
    return np.linalg.norm(res) / (2 * np.linalg.norm(a) * np.linalg.norm(x) + np.linalg.norm(q))


def write_toml(path, n, a, b):
    def rows(m):
        return ",\n".join("  [" + ", ".join(repr(float(v)) for v in row) + "]" for row in m)

    with open(path, "w") as f:
        f.write(f'name = "peer_n{n}"\n\n[plant]\nA = [\n{rows(a)},\n]\nB = [\n{rows(b)},\n]\n\n')
        f.write("[adversary]\nstates = [" + ", ".join(str(i + 1) for i in range(n // 2)) + "]\n\n")
        f.write("[weights]\nQ = 1.0\nR = 1.0\nV = 1.0\n")


def criterion_median(root, group, name, n):
    path = os.path.join(root, "target", "criterion", group, name, str(n), "new", "estimates.json")
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"] * 1e-9


def fmt(t):
    return f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="200,500,1000")
    ap.add_argument("--repeats", type=int, default=3, help="scipy runs per solve (1 at n >= 1000)")
    ap.add_argument("--out", help="also write the table to this file")
    args = ap.parse_args()
    sizes = [int(v) for v in args.sizes.split(",")]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    load_before = os.getloadavg()
    tmp = tempfile.mkdtemp(prefix="advobs-peer-")

    print("building advobs (release) ...", file=sys.stderr)
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=root, check=True)
    subprocess.run(["cargo", "bench", "--bench", "linalg", "--no-run", "--quiet"], cwd=root, check=True)

    scipy_t = {}
    lqr_t = {}
    for n in sizes:
        rng = np.random.default_rng(20250017 + n)
        m = max(n // 2, 1)
        a = rng.standard_normal((n, n)) / np.sqrt(n)
        b = rng.standard_normal((n, m))
        al = rng.standard_normal((n, n)) / np.sqrt(n) - 1.5 * np.eye(n)
        q, r = np.eye(n), np.eye(m)
        for name, mat in [("A", a), ("B", b), ("Alyap", al)]:
            np.savetxt(os.path.join(tmp, f"n{n}_{name}.txt"), mat, fmt="%.17g")
        reps = 1 if n >= 1000 else args.repeats
        print(f"n = {n}: scipy ...", file=sys.stderr)
        tl, xl = timed(lambda: sla.solve_continuous_lyapunov(al, -q), reps)
        tc, xc = timed(lambda: sla.solve_continuous_are(a, b, q, r), reps)
        scipy_t[n] = (tl, lyap_residual(al, xl, q), tc, care_residual(a, b, q, r, xc))
        toml = os.path.join(tmp, f"peer_n{n}.toml")
        write_toml(toml, n, a, b)
        print(f"n = {n}: advobs lqr ...", file=sys.stderr)
        exe = os.path.join(root, "target", "release", "advobs")
        t = time.perf_counter()
        out = subprocess.run([exe, "lqr", toml, "--json"], capture_output=True, text=True)
        lqr_t[n] = (time.perf_counter() - t, json.loads(out.stdout)["status"] if out.stdout else "error")

    print("advobs criterion (lyap, care) ...", file=sys.stderr)
    env = dict(os.environ, ADVOBS_PEER_DIR=tmp, ADVOBS_PEER_SIZES=",".join(map(str, sizes)))
    subprocess.run(
        ["cargo", "bench", "--bench", "linalg", "--quiet", "--", "peer"],
        cwd=root, env=env, check=True, stdout=subprocess.DEVNULL,
    )
    load_after = os.getloadavg()

    lines = [
        f"Peer benchmark (`benches/peer/peer.py`), {datetime.date.today().isoformat()}, "
        f"{cpu_model()}, {os.cpu_count()} cores, load average {load_before[0]:.1f} before / "
        f"{load_after[0]:.1f} after; scipy {scipy.__version__}, numpy {np.__version__}.",
        "",
        "| n | scipy `solve_continuous_lyapunov` | advobs `lyap` | ratio | scipy `solve_continuous_are` "
        "| advobs `care` | ratio | `advobs lqr` end to end |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in sizes:
        tl, rl, tc, rc = scipy_t[n]
        al_t = criterion_median(root, "peer", "lyap", n)
        ac_t = criterion_median(root, "peer", "care", n)
        lt, status = lqr_t[n]
        lines.append(
            f"| {n} | {fmt(tl)} (res {rl:.0e}) | {fmt(al_t)} | {tl / al_t:.1f}x | {fmt(tc)} "
            f"(res {rc:.0e}) | {fmt(ac_t)} | {tc / ac_t:.1f}x | {fmt(lt)} ({status}) |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
