"""The paper's intuitive example (Section V-A), from Python: A + BK*, Problem 1's optimum at
lambda = 0.01, and Algorithm 2's gain at lambda = 0.01 (the paper's printed values)."""

import numpy as np
import pytest

import advobs

A = [[0.0, 1.0], [0.0, 0.0]]
B = [[1.0], [1.0]]
C = [[1.0, 0.0]]
Q = 0.2 * np.eye(2)
R = [[1.0]]

# Section V-A, printed to 4 decimals.
PAPER_CL_STAR = np.array([[-0.4472, 0.3095], [-0.4472, -0.6905]])
PAPER_CL_ALG2_001 = np.array([[-0.4873, 0.1905], [-0.4873, -0.8095]])


def test_nominal_closed_loop_is_the_papers():
    K, P, E = advobs.lqr(A, B, Q, R)
    cl = np.array(A) + np.array(B) @ K
    assert np.abs(cl - PAPER_CL_STAR).max() < 5e-5
    # E are the eigenvalues of A + BK (the paper's convention u = Kx).
    assert np.allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(cl)))


def test_problem1_at_lambda_001():
    d = advobs.design(A, B, C, Q, R, lam=0.01)
    assert d.certified and d.status == "converged"
    # A tightly solved SDP of Theorem 3 gives tr(WV) = 0.805505716 (tests/dual.rs).
    assert abs(d.trace_wv - 0.805505716) < 1e-8
    assert abs(d.lq_excess - 0.01) < 1e-10
    assert d.constraint_slack > -1e-12


def test_problem1_by_algorithm1_agrees():
    d = advobs.design(A, B, C, Q, R, lam=0.01, method="sdp")
    assert d.certified and d.method == "sdp"
    assert abs(d.trace_wv - 0.805505716) < 1e-6


@pytest.mark.parametrize("split", ["paper", "whitened"])
def test_algorithm2_gain_at_lambda_001(split):
    d = advobs.design(A, B, C, Q, R, lam=0.01, objective="trace-inverse", epsilon=1e-4,
                      delta=1e-3, split=split)
    assert d.certified and d.method == "ccp"
    assert np.abs(d.closed_loop - PAPER_CL_ALG2_001).max() < 5e-4
    assert d.constraint_slack >= 0
    # Problem 2's objective went up from K*'s.
    assert d.trace_weps_inv_vinv > advobs.nominal(A, B, C, Q, R, epsilon=1e-4).trace_weps_inv_vinv


def test_closed_loop_is_a_plus_bk():
    d = advobs.design(A, B, C, Q, R, lam=0.01)
    assert np.allclose(d.closed_loop, np.array(A) + np.array(B) @ d.K, rtol=0, atol=1e-15)
