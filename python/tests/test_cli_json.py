"""Design.to_dict() (and Nominal/Sweep/Certificate.to_dict()) equal the CLI's JSON on the same
problem file: the same keys and the same values. Timings (`seconds`, `solve_seconds`,
`wall_seconds`) differ between any two runs and are compared as numbers only; everything else
must match exactly (the runs are deterministic), except where noted."""

import json
import math

import pytest

import advobs

from conftest import EXAMPLES

TIMING_KEYS = {"seconds", "solve_seconds", "wall_seconds"}


def same(a, b, path="$", rel=0.0):
    """Assert JSON-like values are equal (floats exactly, or to `rel`); timings only typed."""
    if isinstance(a, dict):
        assert isinstance(b, dict), path
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            if k in TIMING_KEYS:
                assert isinstance(a[k], (int, float)) and isinstance(b[k], (int, float)), path
                continue
            same(a[k], b[k], f"{path}.{k}", rel)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]", rel)
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, (int, float)) and isinstance(b, (int, float)), path
        if rel == 0.0:
            assert a == b, (path, a, b)
        else:
            assert math.isclose(a, b, rel_tol=rel, abs_tol=rel * 1e-3), (path, a, b)
    else:
        assert a == b, (path, a, b)


def cli_json(cli, *args):
    proc = cli(*args)
    assert proc.returncode in (0, 1), proc.stderr
    return json.loads(proc.stdout)


CASES = [
    ("intuitive.toml", ["--objective", "trace", "--lambda", "0.01"], dict(lam=0.01)),
    ("intuitive.toml", ["--objective", "trace", "--lambda", "0.1", "--method", "sdp"],
     dict(lam=0.1, method="sdp")),
    ("intuitive.toml", ["--objective", "trace-inverse", "--lambda", "0.01"],
     dict(lam=0.01, objective="trace-inverse")),
    ("admire.toml", ["--objective", "trace", "--lambda", "0.05", "--relative"],
     dict(lam=0.05, relative=True)),
    ("admire.toml", ["--objective", "trace-inverse", "--lambda", "0.1", "--method", "gradient",
                     "--max-iterations", "300"],
     dict(lam=0.1, objective="trace-inverse", method="gradient", max_iterations=300)),
]


@pytest.mark.parametrize("file,flags,kwargs", CASES, ids=[" ".join([c[0]] + c[1]) for c in CASES])
def test_design_to_dict_is_the_cli_json(file, flags, kwargs, cli):
    path = EXAMPLES / file
    want = cli_json(cli, "design", path, *flags, "--json")
    d = advobs.design(advobs.load(path), **kwargs)
    same(d.to_dict(), want)
    # The attributes are the dict's values.
    assert d.status == want["status"] and d.lam == want["lambda"]
    assert d.trace_wv == want["trace_WV"] and d.K.tolist() == want["K"]


def test_nominal_to_dict_is_lqr_json(cli, admire_path):
    want = cli_json(cli, "lqr", admire_path, "--json")
    n = advobs.nominal(admire_path)
    same(n.to_dict(), want)


def test_certificate_to_dict_is_certify_json(cli, admire_path, tmp_path):
    d = advobs.design(admire_path, lam=0.5)
    gain = tmp_path / "K.json"
    gain.write_text(json.dumps(d.to_dict()))
    want = cli_json(cli, "certify", admire_path, "--gain", gain, "--json")
    got = advobs.certify(admire_path, K=d.K).to_dict()
    want.pop("inequalities")  # prose for the reader of the JSON file
    want.pop("name")
    same(got, want)


def test_sweep_to_dict_is_sweep_json(cli, intuitive_path, tmp_path):
    out = tmp_path / "sweep"
    proc = cli("sweep", intuitive_path, "--objective", "both", "--lambda-min", "0.001",
               "--lambda-max", "0.1", "--points", "3", "--log", "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    want = json.loads((out / "sweep.json").read_text())
    lams = [p["lambda"] for p in want["points"]]  # the CLI's grid, bit for bit
    s = advobs.sweep(intuitive_path, lambdas=lams, warn=False)
    got = s.to_dict()
    got.pop("threads"), want.pop("threads")
    same(got, want)
    assert s.lam.tolist() == lams
