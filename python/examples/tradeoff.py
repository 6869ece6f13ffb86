"""Figure 1 of the paper: the trade-off between performance and adversarial observability.

For the intuitive example (Section V-A), Problem 1's value J_1(lambda) = min tr(W V) with
Theorem 2.1's lower bound, and Problem 2's value T(lambda) = tr(W_eps^-1 V^-1) (Algorithm 2)
with Theorem 2.2's upper bound (finite below lambda*) and Proposition 1's, over lambda.

Run from the repository root (needs matplotlib):

    python python/examples/tradeoff.py [--out tradeoff.png] [--points 21]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import advobs  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLE = HERE.parent.parent / "examples" / "intuitive.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tradeoff.png")
    ap.add_argument("--points", type=int, default=21)
    ap.add_argument("--lambda-min", type=float, default=1e-5)
    ap.add_argument("--lambda-max", type=float, default=1.0)
    args = ap.parse_args()

    problem = advobs.load(EXAMPLE)
    lams = np.geomspace(args.lambda_min, args.lambda_max, args.points)
    s = advobs.sweep(problem, lambdas=lams, epsilon=1e-4, delta=1e-3, warn=False)
    print(s)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    ax1.plot(s.lam, s.J1, "o-", label=r"Problem 1: $\min\,\mathrm{tr}(WV)$ (dual search)")
    ax1.plot(s.lam, s.bound1, "--", label="Theorem 2.1 lower bound")
    ax1.set_xscale("log")
    ax1.set_xlabel(r"$\lambda$")
    ax1.set_ylabel(r"$J_1(\lambda)$")
    ax1.set_title("Problem 1")
    ax1.legend()

    ok = s.certified
    ax2.plot(s.lam[ok], s.T[ok], "o-", label=r"Problem 2: $\mathrm{tr}(W_\epsilon^{-1}V^{-1})$ (Alg. 2)")
    if (~ok).any():
        ax2.plot(s.lam[~ok], s.T[~ok], "o", mfc="none", label="not certified (iteration cap)")
    ax2.plot(s.lam, s.bound2, "--", label="Theorem 2.2 upper bound")
    ax2.plot(s.lam, s.prop1, ":", label="Proposition 1 bound")
    ax2.axvline(s.lambda_star, color="grey", lw=0.8)
    ax2.annotate(r"$\lambda^*$", (s.lambda_star, ax2.get_ylim()[0]), xytext=(3, 3),
                 textcoords="offset points")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel(r"$\lambda$")
    ax2.set_ylabel(r"$T(\lambda) = -J_2(\lambda)$")
    ax2.set_title("Problem 2")
    ax2.legend()
    fig.suptitle("Trade-off between performance and adversarial observability (intuitive example)")
    fig.savefig(args.out, dpi=150)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
