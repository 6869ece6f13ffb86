"""advobs.lqr against scipy.linalg.solve_continuous_are and control.lqr.

Sign convention: advobs uses the paper's u = K x, so its K is -R^-1 B' P; control.lqr returns
R^-1 B' P for u = -K x. Hence K_advobs == -K_control, and P and E agree.
"""

import numpy as np
import pytest
import scipy.linalg

import advobs


def random_system(seed, n, m):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    G = rng.standard_normal((n, n))
    Q = G @ G.T / n + 0.1 * np.eye(n)
    H = rng.standard_normal((m, m))
    R = H @ H.T + np.eye(m)
    return A, B, Q, R


@pytest.mark.parametrize("seed,n,m", [(0, 2, 1), (1, 5, 2), (2, 10, 3), (3, 20, 5), (4, 40, 20)])
def test_lqr_matches_scipy_care(seed, n, m):
    A, B, Q, R = random_system(seed, n, m)
    K, P, E = advobs.lqr(A, B, Q, R)
    X = scipy.linalg.solve_continuous_are(A, B, Q, R)
    assert np.allclose(P, X, rtol=1e-8, atol=1e-10 * np.abs(X).max())
    assert np.allclose(K, -np.linalg.solve(R, B.T @ X), rtol=1e-8, atol=1e-9)
    assert np.all(E.real < 0)
    assert np.allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A + B @ K)))
    assert K.shape == (m, n) and P.shape == (n, n) and E.shape == (n,)


@pytest.mark.parametrize("seed,n,m", [(5, 3, 1), (6, 6, 2), (7, 12, 4)])
def test_lqr_matches_control_lqr_up_to_the_sign(seed, n, m):
    control = pytest.importorskip("control")
    A, B, Q, R = random_system(seed, n, m)
    K, P, E = advobs.lqr(A, B, Q, R)
    Kc, S, Ec = control.lqr(A, B, Q, R)
    Kc, S, Ec = np.asarray(Kc), np.asarray(S), np.asarray(Ec)
    assert np.allclose(K, -Kc, rtol=1e-8, atol=1e-9)  # u = Kx here, u = -Kx there
    assert np.allclose(P, S, rtol=1e-8, atol=1e-10)
    assert np.allclose(np.sort_complex(E), np.sort_complex(Ec), rtol=1e-8, atol=1e-10)


def test_lqr_accepts_a_statespace_and_lists():
    control = pytest.importorskip("control")
    A, B, Q, R = random_system(8, 4, 2)
    sys = control.ss(A, B, np.eye(4), np.zeros((4, 2)))
    K1, P1, E1 = advobs.lqr(sys, Q, R)
    K2, P2, E2 = advobs.lqr(A.tolist(), B.tolist(), Q.tolist(), R.tolist())
    assert np.array_equal(K1, K2) and np.array_equal(P1, P2) and np.array_equal(E1, E2)


def test_lqr_returns_numpy_float_arrays():
    K, P, E = advobs.lqr([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), 1.0)
    assert isinstance(K, np.ndarray) and K.dtype == np.float64
    assert isinstance(P, np.ndarray) and P.dtype == np.float64
    assert E.dtype == np.complex128
