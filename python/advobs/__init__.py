"""advobs: near-optimal feedback control that hides the state from an adversary's sensors.

An implementation of Fotiadis & Topcu, "Adversarial Observability and Performance Trade-offs
in Optimal Control". For ``dx/dt = A x + B u`` under ``u = K x`` (the paper's sign convention,
used throughout this package: ``K* = -R^-1 B' P*``), an adversary sees ``y = C x``. Problem 1
minimises ``tr(W V)``, Problem 2 maximises ``tr(W_eps^-1 V^-1)`` (``W``: the observability
Gramian of ``(A + B K, C)``), both subject to ``tr((P - P*) V) <= lambda``.

>>> import advobs
>>> d = advobs.design([[0, 1], [0, 0]], [[1], [1]], [[1, 0]], 0.2 * np.eye(2), 1.0, lam=0.01)
... # doctest: +SKIP
>>> round(d.trace_wv, 9)  # doctest: +SKIP
0.805505716

The numerical work is the Rust library's (``advobs`` crate), called with the GIL released.
"""

from ._api import (
    Bounds,
    Certificate,
    Design,
    InputError,
    InternalError,
    Nominal,
    NotCertifiedWarning,
    Placement,
    Problem,
    Simulation,
    SolverError,
    Sweep,
    Verdict,
    bounds,
    certify,
    design,
    load,
    lqr,
    nominal,
    place,
    place_observer,
    simulate,
    sweep,
)
from . import _advobs

__version__: str = _advobs._library_info()["version"]

__all__ = [
    "Bounds",
    "Certificate",
    "Design",
    "InputError",
    "InternalError",
    "Nominal",
    "NotCertifiedWarning",
    "Placement",
    "Problem",
    "Simulation",
    "SolverError",
    "Sweep",
    "Verdict",
    "bounds",
    "certify",
    "design",
    "load",
    "lqr",
    "nominal",
    "place",
    "place_observer",
    "simulate",
    "sweep",
]
