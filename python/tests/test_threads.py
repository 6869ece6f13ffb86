"""Designs release the GIL: two designs in two threads finish and match the serial results,
and Python keeps running while a design is in progress."""

import concurrent.futures as cf
import threading
import time

import numpy as np

import advobs

from conftest import EXAMPLES


def run(args):
    path, kwargs = args
    return advobs.design(path, **kwargs)


JOBS = [
    (EXAMPLES / "intuitive.toml", dict(lam=0.1, objective="trace-inverse")),
    (EXAMPLES / "random" / "rand_n5.toml", dict(lam=0.1, relative=True, objective="trace-inverse",
                                               method="gradient")),
    (EXAMPLES / "admire.toml", dict(lam=0.3)),
    (EXAMPLES / "intuitive.toml", dict(lam=0.01, objective="trace-inverse")),
]


def test_two_threads_match_serial():
    serial = [run(j) for j in JOBS]
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        threaded = list(ex.map(run, JOBS))
    for s, t in zip(serial, threaded):
        assert np.array_equal(s.K, t.K)
        assert s.status == t.status and s.certified == t.certified
        assert s.trace_wv == t.trace_wv and s.trace_weps_inv_vinv == t.trace_weps_inv_vinv


def test_python_runs_while_a_design_is_solving():
    ticks = 0
    done = threading.Event()

    def solve():
        # The gradient method on rand_n20: about a second, long enough to count ticks.
        advobs.design(EXAMPLES / "random" / "rand_n20.toml", lam=0.1, relative=True,
                      objective="trace-inverse", method="gradient")
        done.set()

    t = threading.Thread(target=solve)
    start = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks += 1  # pure-Python work: only possible while the solve does not hold the GIL
        time.sleep(0)
    t.join()
    elapsed = time.perf_counter() - start
    assert ticks > 100, (ticks, elapsed)
