"""A python-control StateSpace (or any object with .A, .B, .C) gives the same results as the
matrices, wherever A, B, C are taken."""

import numpy as np
import pytest

import advobs

from conftest import EXAMPLES


class Duck:
    """A minimal duck-typed system (python-control is optional)."""

    def __init__(self, A, B, C):
        self.A, self.B, self.C = A, B, C
        self.dt = 0


@pytest.fixture(scope="module")
def admire():
    p = advobs.load(EXAMPLES / "admire.toml")
    return p


def systems(p):
    out = [Duck(p.A, p.B, p.C), p]
    try:
        import control

        out.append(control.ss(p.A, p.B, p.C, np.zeros((p.p, p.m))))
    except ImportError:
        pass
    return out


def test_design_statespace_equals_matrices(admire):
    p = admire
    ref = advobs.design(p.A, p.B, p.C, p.Q, p.R, p.V, lam=0.5)
    for sys in systems(p):
        d = advobs.design(sys, p.Q, p.R, p.V, lam=0.5)
        assert np.array_equal(d.K, ref.K), type(sys)
        assert d.trace_wv == ref.trace_wv


def test_problem2_statespace_equals_matrices():
    p = advobs.load(EXAMPLES / "intuitive.toml")
    ref = advobs.design(p.A, p.B, p.C, p.Q, p.R, lam=0.01, objective="trace-inverse")
    for sys in systems(p):
        d = advobs.design(sys, p.Q, p.R, lam=0.01, objective="trace-inverse")
        assert np.array_equal(d.K, ref.K)


def test_lqr_bounds_certify_place_simulate_take_a_system(admire):
    p = admire
    sys = Duck(p.A, p.B, p.C)
    assert all(
        np.array_equal(x, y) for x, y in zip(advobs.lqr(sys, p.Q, p.R), advobs.lqr(p.A, p.B, p.Q, p.R))
    )
    b1 = advobs.bounds(sys, p.Q, p.R, p.V, epsilon=1e-5).at(0.1)
    b2 = advobs.bounds(p.A, p.B, p.C, p.Q, p.R, p.V, epsilon=1e-5).at(0.1)
    assert b1 == b2
    K = advobs.nominal(p).K
    c1 = advobs.certify(sys, p.Q, p.R, p.V, K=K).to_dict()
    # (Not `certify(p, ...)`: the file's [design] epsilon = 1e-5 applies to a Problem.)
    c2 = advobs.certify(p.A, p.B, p.C, p.Q, p.R, p.V, K=K).to_dict()
    assert c1 == c2
    poles = [-1.0, -2.0, -3.0, -4.0, -5.0]
    assert np.array_equal(advobs.place(sys, poles).gain, advobs.place(p.A, p.B, poles).gain)
    s1 = advobs.simulate(sys, p.Q, p.R, p.V, K=K, t_end=2.0)
    s2 = advobs.simulate(p.A, p.B, p.C, p.Q, p.R, p.V, K=K, t_end=2.0)
    assert np.array_equal(s1.x_hat, s2.x_hat)


def test_discrete_time_systems_are_refused():
    sys = Duck([[0.5]], [[1.0]], [[1.0]])
    sys.dt = 0.1
    with pytest.raises(advobs.InputError, match="discrete-time"):
        advobs.lqr(sys, [[1.0]], [[1.0]])
