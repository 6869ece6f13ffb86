"""The rest of the API: Problem files, bounds, sweep arrays, certify, place (repeated poles),
simulate, warnings for non-converged runs, the progress callback and Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings

import numpy as np
import pytest

import advobs

from conftest import EXAMPLES, REPO


def test_load_and_to_toml_round_trip(tmp_path):
    p = advobs.load(EXAMPLES / "admire.toml")
    text = p.to_toml()
    q = advobs.Problem.from_toml(text)
    for k in "ABCQRV":
        assert np.array_equal(getattr(p, k), getattr(q, k))
    assert q.design_defaults == p.design_defaults
    # A problem built from matrices writes a file the CLI and load() read back.
    r = advobs.Problem(p.A, p.B, p.C, p.Q, p.R, p.V, name="copy", lam=0.5)
    f = tmp_path / "copy.toml"
    f.write_text(r.to_toml())
    s = advobs.load(f)
    assert s.name == "copy" and s.design_defaults["lambda"] == 0.5
    assert np.array_equal(s.A, p.A)
    assert "n = 5, m = 7, p = 3" in repr(p)


def test_default_v_is_identity():
    p = advobs.Problem([[0.0, 1.0], [0.0, 0.0]], [[1.0], [1.0]], [[1.0, 0.0]], 0.2 * np.eye(2), 1.0)
    assert np.array_equal(p.V, np.eye(2))


def test_design_repr_and_attributes():
    d = advobs.design(EXAMPLES / "intuitive.toml", lam=0.01)
    r = repr(d)
    assert "Problem 1 (dual)" in r and "tr(WV) = 0.805505716" in r and "certified" in r
    assert d.K.shape == (1, 2) and d.P.shape == (2, 2) and d.W.shape == (2, 2)
    assert d.gramian_eigenvalues.shape == (2,) and d.closed_loop_eigenvalues.dtype == complex
    assert d.evidence["riccati_residual"] < 1e-8 and d.verdict.certified and bool(d.verdict)
    assert d.solver["riccati_solves"] >= 1 and d.dual_multiplier > 0
    # Lemma 1's identity: the excess equals tr((P - P*) V).
    n = advobs.nominal(EXAMPLES / "intuitive.toml")
    assert abs(np.trace(d.P - n.P) - d.lq_excess) < 1e-12


def test_not_converged_warns_and_returns():
    with pytest.warns(advobs.NotCertifiedWarning, match="max_iterations"):
        d = advobs.design(EXAMPLES / "intuitive.toml", lam=0.1, objective="trace-inverse",
                          split="paper", max_iterations=3)
    assert d.status == "max_iterations" and not d.certified
    assert any("iteration limit" in n for n in d.notes)
    assert d.constraint_slack >= 0  # still the best feasible iterate


def test_progress_callback_sees_every_iteration():
    seen = []
    d = advobs.design(EXAMPLES / "intuitive.toml", lam=0.01, objective="trace-inverse",
                      progress=seen.append)
    assert [r["iteration"] for r in seen] == [r["iteration"] for r in d.history]
    assert seen[-1]["T"] == d.history[-1]["T"]
    h = d.history_arrays
    assert h["T"].shape == (len(d.history),) and h["gramian_eigenvalues"].shape[1] == 2


def test_progress_callback_exception_stops_the_run():
    class Stop(Exception):
        pass

    def cb(rec):
        if rec["iteration"] >= 2:
            raise Stop("enough")

    with pytest.raises(Stop, match="enough"):
        advobs.design(EXAMPLES / "intuitive.toml", lam=0.1, objective="trace-inverse", progress=cb)


def test_bounds_hold_on_designs():
    p = advobs.load(EXAMPLES / "intuitive.toml")
    b = advobs.bounds(p, epsilon=1e-4)
    assert b.certified and b.lambda_star > 0
    lams = np.array([1e-3, 1e-2, 1e-1])
    at = b.at(lams)
    assert at["f"].shape == (3,) and np.all(np.diff(at["f"]) > 0)
    one = b.at(0.01)
    assert one["f"] == at["f"][1]
    d = advobs.design(p, lam=0.01)
    assert d.trace_wv >= one["trace_lower_bound"]
    K_star = advobs.nominal(p).K
    assert np.linalg.norm(d.K - K_star, 2) <= one["f"] * (1 + 1e-7)


def test_sweep_arrays_for_matplotlib():
    lams = np.geomspace(1e-3, 1e-1, 4)
    calls = []
    s = advobs.sweep(EXAMPLES / "intuitive.toml", lambdas=lams,
                     progress=lambda done, total: calls.append((done, total)))
    assert s.lam.shape == s.J1.shape == s.T.shape == s.bound1.shape == (4,)
    assert np.all(s.J1 >= s.bound1 * (1 - 1e-7))
    assert np.all(s.T <= s.prop1 * (1 + 1e-7))
    assert sorted(calls)[-1] == (8, 8) and len(calls) == 8
    assert s.certified.all()
    assert np.all(np.diff(s.J1) < 0)  # more budget, less observable


def test_certify_proposition3():
    p = advobs.load(EXAMPLES / "admire.toml")
    d = advobs.design(p, lam=1.0)
    c = advobs.certify(p, K=d.K)
    assert c.holds and c.certified and len(c.subsets) == 6  # proper subsets of 3 rows
    c2 = advobs.certify(p, K=d.K, subsets=[[1], [2, 3]])
    assert [s["rows"] for s in c2.subsets] == [[1], [2, 3]]


def test_place_with_repeated_poles_and_observer():
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -3.0]])
    B = np.array([[0.0], [0.0], [1.0]])
    poles = [-2.0, -2.0, -2.0]  # a triple pole with one input: a Jordan block
    pl = advobs.place(A, B, poles)
    # u = K x: the closed loop is A + B K; its characteristic polynomial is (s + 2)^3.
    assert np.allclose(np.poly(A + B @ pl.gain), np.poly(poles), atol=1e-8)
    B2 = np.eye(3)[:, :2]
    pl2 = advobs.place(A, B2, [-1.0, -1.0, -3.0])  # repeated up to rank B = 2
    assert np.allclose(np.sort(np.linalg.eigvals(A + B2 @ pl2.gain).real), [-3, -1, -1], atol=1e-8)
    assert pl2.max_pole_error < 1e-8
    C = np.array([[1.0, 0.0, 0.0]])
    ob = advobs.place_observer(A, C, [-4.0, -5.0 + 1j, -5.0 - 1j])
    ev = np.sort_complex(np.linalg.eigvals(A - ob.gain @ C))
    assert np.allclose(ev, np.sort_complex([-4.0, -5.0 + 1j, -5.0 - 1j]), atol=1e-8)
    with pytest.raises(advobs.InputError, match="repeated 3 times, more than rank"):
        advobs.place(A, B2, [-1.0, -1.0, -1.0])


def test_place_matches_scipy_up_to_the_sign():
    from scipy.signal import place_poles

    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    poles = [-1.0, -2.0, -3.0, -4.0]
    pl = advobs.place(A, B, poles)
    F = place_poles(A, B, poles).gain_matrix  # u = -F x
    assert np.allclose(np.sort(np.linalg.eigvals(A - B @ F).real), np.sort(np.linalg.eigvals(A + B @ pl.gain).real), atol=1e-8)


def test_simulate_the_adversary():
    p = advobs.load(EXAMPLES / "admire.toml")
    K = advobs.nominal(p).K
    s = advobs.simulate(p, K=K, t_end=5.0, seed=1)
    n = p.n
    assert s.x.shape == s.x_hat.shape == s.error.shape == (len(s.t), n)
    assert np.allclose(s.error, s.x - s.x_hat, atol=1e-12)
    # The file's observer poles (the paper's -15, -5, -2, -2, -1) are placed.
    assert np.allclose(np.sort(s.observer_poles.real), [-15, -5, -2, -2, -1])
    assert s.max_pole_error < 1e-6
    # The library's checks of the run (adversary::experiment::simulate_gain).
    assert s.certified and s.record["status"] == "certified" and s.notes == []
    assert s.record["evidence"]["observer_pole_error"] == s.max_pole_error
    assert s.poles_source == "the problem file's [simulation] observer_poles"
    assert np.all(np.diff(s.cost) >= -1e-12) and s.final_cost == s.cost[-1]
    s2 = advobs.simulate(p, K=K, t_end=5.0, seed=1)
    assert np.array_equal(s.x_hat, s2.x_hat)  # seeded


def test_simulate_default_poles_are_three_times_the_nominal():
    p = advobs.load(EXAMPLES / "intuitive.toml")
    n = advobs.nominal(p)
    s = advobs.simulate(p, K=n.K, t_end=1.0)
    assert np.allclose(np.sort_complex(s.observer_poles), np.sort_complex(3 * n.closed_loop_eigenvalues))


INTERRUPT_SCRIPT = textwrap.dedent(
    """
    import sys, time
    import advobs
    print("start", flush=True)
    t0 = time.perf_counter()
    extra = dict(delta=1e-12) if sys.argv[2] == "ccp" else {}
    try:
        advobs.design(sys.argv[1], lam=0.1, relative=True, objective="trace-inverse",
                      method=sys.argv[2], max_iterations=int(sys.argv[3]), **extra)
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    """
)


@pytest.mark.parametrize(
    "method, example, iterations",
    [("ccp", "rand_n10.toml", 10_000), ("gradient", "rand_n40.toml", 1_000_000)],
)
def test_ctrl_c_stops_a_long_run_promptly(method, example, iterations):
    proc = subprocess.Popen(
        [sys.executable, "-c", INTERRUPT_SCRIPT, str(EXAMPLES / "random" / example), method,
         str(iterations)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "start"
    time.sleep(0.5)  # into the run (CCP: minutes uninterrupted; gradient at n = 40: many seconds)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    took = time.perf_counter() - sent
    assert out.strip() == "interrupted", (out, err)
    assert took < 5.0, took  # the poll is 50 ms; the solver stops within one iteration
