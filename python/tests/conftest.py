"""Shared fixtures: the repository's example and bad-input files, and the CLI binary.

The CLI is found through ``ADVOBS_CLI`` (``.ci/run`` sets it); without it the tests look for
``target/release/advobs`` then ``target/debug/advobs`` and skip the CLI comparisons when neither
exists. When ``ADVOBS_CLI`` is set but does not exist, that is an error, not a skip.
"""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
BAD = REPO / "tests" / "data" / "bad"


def _cli_path():
    env = os.environ.get("ADVOBS_CLI")
    if env:
        p = pathlib.Path(env)
        if not p.exists():
            raise RuntimeError(f"ADVOBS_CLI={env} does not exist")
        return p
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "advobs"
        if p.exists():
            return p
    return None


@pytest.fixture(scope="session")
def cli():
    """Run the advobs CLI: ``cli(*args) -> CompletedProcess`` (text mode)."""
    path = _cli_path()
    if path is None:
        pytest.skip("the advobs CLI binary is not built (set ADVOBS_CLI or cargo build)")

    def run(*args):
        return subprocess.run(
            [str(path), *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=600
        )

    return run


@pytest.fixture(scope="session")
def intuitive_path():
    return EXAMPLES / "intuitive.toml"


@pytest.fixture(scope="session")
def admire_path():
    return EXAMPLES / "admire.toml"
