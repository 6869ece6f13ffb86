"""Every bad-input class raises advobs.InputError (a ValueError) with the CLI's message.

Three layers, each compared with the CLI's `error:` line on the same input:
- problem files: every file in tests/data/bad/ through advobs.load and `advobs lqr FILE`;
- matrices passed as arguments: the same defects in memory, against the CLI on a problem file
  written from the same matrices (the messages differ only in the origin: the file name there,
  `advobs.design()` here);
- design parameters (lambda, epsilon, delta, method, ...): against `advobs design FILE --flag`,
  whose message names the flag (`--lambda ...`) where the library's names the parameter.
"""

import math
import pathlib

import numpy as np
import pytest

import advobs

from conftest import BAD, EXAMPLES

BAD_FILES = sorted(BAD.glob("*.toml"))


def cli_error(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [l for l in proc.stderr.splitlines() if l.startswith("error: ")]
    assert len(lines) == 1, proc.stderr
    return lines[0][len("error: "):]


def test_input_error_is_a_value_error():
    assert issubclass(advobs.InputError, ValueError)


@pytest.mark.parametrize("path", BAD_FILES, ids=[p.stem for p in BAD_FILES])
def test_bad_file_message_is_the_clis(path, cli):
    want = cli_error(cli("lqr", path))
    with pytest.raises(advobs.InputError) as e:
        advobs.load(path)
    assert str(e.value) == want
    assert "\n" not in str(e.value)


def toml_matrix(m):
    def num(x):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(float(x))

    return "[" + ", ".join("[" + ", ".join(num(x) for x in row) + "]" for row in m) + "]"


def write_problem(tmp_path, A, B, C, Q, R, V):
    text = "\n".join(
        [
            "[plant]",
            f"A = {toml_matrix(A)}",
            f"B = {toml_matrix(B)}",
            "[adversary]",
            f"C = {toml_matrix(C)}",
            "[weights]",
            f"Q = {toml_matrix(Q)}",
            f"R = {toml_matrix(R)}",
            f"V = {toml_matrix(V)}",
            "",
        ]
    )
    p = tmp_path / "case.toml"
    p.write_text(text)
    return p


GOOD = dict(
    A=[[0.0, 1.0], [0.0, 0.0]],
    B=[[1.0], [1.0]],
    C=[[1.0, 0.0]],
    Q=[[0.2, 0.0], [0.0, 0.2]],
    R=[[1.0]],
    V=[[1.0, 0.0], [0.0, 1.0]],
)

MATRIX_CASES = {
    "nonsym_q": dict(Q=[[1.0, 0.3], [0.1, 1.0]]),
    "q_not_psd": dict(Q=[[1.0, 0.0], [0.0, -1.0]]),
    "r_not_pd": dict(R=[[0.0]]),
    "v_not_pd": dict(V=[[1.0, 2.0], [2.0, 1.0]]),
    "nan_a": dict(A=[[0.0, 1.0], [float("nan"), 0.0]]),
    "inf_v": dict(V=[[1.0, 0.0], [0.0, float("inf")]]),
    "a_not_square": dict(A=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    "dims_b": dict(B=[[1.0], [1.0], [1.0]]),
    "dims_c": dict(C=[[1.0, 0.0, 0.0]]),
    "dims_q": dict(Q=np.eye(3).tolist()),
    "dims_r": dict(R=np.eye(2).tolist()),
    "unstabilizable": dict(A=[[1.0, 0.0], [0.0, -1.0]], B=[[0.0], [1.0]]),
}


@pytest.mark.parametrize("case", sorted(MATRIX_CASES))
def test_bad_matrices_give_the_clis_message(case, cli, tmp_path):
    m = dict(GOOD, **MATRIX_CASES[case])
    path = write_problem(tmp_path, **m)
    want = cli_error(cli("lqr", path))
    assert want.startswith(f"{path}: ")
    with pytest.raises(advobs.InputError) as e:
        advobs.design(m["A"], m["B"], m["C"], m["Q"], m["R"], m["V"], lam=0.01)
    assert str(e.value) == "advobs.design(): " + want[len(f"{path}: "):]


def test_bad_matrices_in_lqr_name_the_key():
    with pytest.raises(advobs.InputError, match=r"^advobs.lqr\(\): weights.Q: not symmetric: "
                       r"entry \(1,2\) = 0.3 but \(2,1\) = 0.1$"):
        advobs.lqr(GOOD["A"], GOOD["B"], [[1.0, 0.3], [0.1, 1.0]], 1.0)
    with pytest.raises(advobs.InputError, match=r"plant.A, plant.B: \(A, B\) is not stabilizable"):
        advobs.lqr([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]], np.eye(2), 1.0)
    with pytest.raises(advobs.InputError, match=r"plant.A: expected a matrix \(a 2-D array\)"):
        advobs.lqr(np.zeros((2, 2, 2)), GOOD["B"], np.eye(2), 1.0)
    with pytest.raises(advobs.InputError, match=r"weights.R: not a numeric array"):
        advobs.lqr(GOOD["A"], GOOD["B"], np.eye(2), "one")


PARAM_CASES = [
    # (CLI flags, Python keyword arguments)
    (["--lambda=-0.01"], dict(lam=-0.01)),
    (["--lambda=0"], dict(lam=0.0)),
    (["--epsilon=0"], dict(epsilon=0.0)),
    (["--delta=NaN"], dict(delta=float("nan"))),
    (["--lambda=0.01", "--max-iterations=0"], dict(lam=0.01, max_iterations=0)),
    (["--lambda=0.01", "--method=ccp"], dict(lam=0.01, method="ccp")),
    (["--lambda=0.01", "--objective=trace-inverse", "--method=dual"],
     dict(lam=0.01, objective="trace-inverse", method="dual")),
    (["--lambda=0.01", "--time-limit=-1"], dict(lam=0.01, time_limit=-1.0)),
]


@pytest.mark.parametrize("flags,kwargs", PARAM_CASES, ids=[" ".join(f) for f, _ in PARAM_CASES])
def test_bad_parameters_give_the_clis_message(flags, kwargs, cli, intuitive_path):
    want = cli_error(cli("design", intuitive_path, *flags))
    with pytest.raises(advobs.InputError) as e:
        advobs.design(intuitive_path, **kwargs)
    # The CLI names the flag (--lambda), the library the parameter (lambda).
    assert want.replace("--", "") == str(e.value)


def test_missing_lambda(tmp_path, cli):
    text = (EXAMPLES / "intuitive.toml").read_text()
    text = "\n".join(l for l in text.splitlines() if not l.startswith("lambda"))
    path = tmp_path / "nolambda.toml"
    path.write_text(text)
    want = cli_error(cli("design", path))
    with pytest.raises(advobs.InputError) as e:
        advobs.design(path)
    assert want.replace("--", "") == str(e.value)


def test_unknown_names():
    with pytest.raises(advobs.InputError, match=r"unknown objective `foo` \(expected one of: "
                       r"trace, trace-inverse\)"):
        advobs.design(EXAMPLES / "intuitive.toml", objective="foo")
    with pytest.raises(advobs.InputError, match=r"unknown method `newton`"):
        advobs.design(EXAMPLES / "intuitive.toml", method="newton")
    with pytest.raises(advobs.InputError, match=r"unknown split `diagonal`"):
        advobs.design(EXAMPLES / "intuitive.toml", objective="trace-inverse", split="diagonal")


def test_bad_gain_shapes_and_subsets(intuitive_path):
    p = advobs.load(EXAMPLES / "admire.toml")
    with pytest.raises(advobs.InputError, match=r"^K: gain K must be 7x5, got 1x2$"):
        advobs.certify(p, K=[[1.0, 2.0]])
    K = advobs.nominal(p).K
    with pytest.raises(advobs.InputError, match=r"row 4 in subset 1 is out of range 1..=3"):
        advobs.certify(p, K=K, subsets=[[1, 4]])
    with pytest.raises(advobs.InputError, match=r"A \+ BK is not Hurwitz"):
        advobs.certify(p, K=100.0 * p.B.T)


def test_panic_becomes_internal_error():
    with pytest.raises(advobs.InternalError, match="deliberate panic"):
        advobs._advobs._panic_for_tests()
    assert issubclass(advobs.InternalError, RuntimeError)
    # The interpreter is fine afterwards.
    assert advobs.lqr([[0.0]], [[1.0]], [[1.0]], [[1.0]])[0].shape == (1, 1)
