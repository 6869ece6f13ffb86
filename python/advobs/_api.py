"""The Python face of advobs: array-likes in, numpy arrays out, python-control's idiom.

Everything numerical, every default and every certification rule is the Rust library's; this
module converts arguments, shapes results and issues warnings. Equation numbers refer to
Fotiadis & Topcu, "Adversarial Observability and Performance Trade-offs in Optimal Control"
(see ``docs/equations.md`` in the repository).

Sign convention (one for the whole package): **u = K x**, the paper's, so ``K* = -R^-1 B' P*``
and the closed loop is ``A + B K``. python-control and SciPy use ``u = -K x``; their gain is
``-K``.
"""

from __future__ import annotations

import copy
import os
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Optional, Sequence, Tuple, Union

import numpy as np

from . import _advobs
from ._advobs import InputError, InternalError, SolverError

__all__ = [
    "InputError",
    "SolverError",
    "InternalError",
    "NotCertifiedWarning",
    "Problem",
    "Design",
    "Nominal",
    "Verdict",
    "Bounds",
    "Sweep",
    "Certificate",
    "Placement",
    "Simulation",
    "load",
    "lqr",
    "nominal",
    "design",
    "bounds",
    "sweep",
    "certify",
    "place",
    "place_observer",
    "simulate",
]


class NotCertifiedWarning(UserWarning):
    """A result came back but is not certified (did not converge, or a check failed).

    The result is still returned (``.certified`` is ``False``; ``.verdict.reasons`` and
    ``.notes`` say why), like the CLI's exit code 1.
    """


ArrayLike = Any


def _mat(origin: str, key: str, x: ArrayLike) -> np.ndarray:
    """``x`` as a 2-D float64 array (a number is a 1 x 1 matrix)."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{origin}: {key}: not a numeric array ({e})") from None
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim != 2:
        raise InputError(
            f"{origin}: {key}: expected a matrix (a 2-D array), got a {a.ndim}-D array of "
            f"shape {a.shape}"
        )
    return a


def _is_system(x: Any) -> bool:
    """Duck-typed state-space system (python-control's ``StateSpace``: ``.A``, ``.B``, ``.C``)."""
    return (
        not isinstance(x, (np.ndarray, list, tuple))
        and hasattr(x, "A")
        and hasattr(x, "B")
        and hasattr(x, "C")
    )


def _check_continuous(origin: str, sys: Any) -> None:
    dt = getattr(sys, "dt", 0)
    if dt not in (0, None) and dt is not False:
        raise InputError(
            f"{origin}: sys: a discrete-time system (dt = {dt}); advobs designs for continuous "
            "time (dt = 0)"
        )


def _matrices(origin: str, args: Sequence[Any], names: Sequence[str]) -> list:
    """Unpack ``(sys, *rest)`` or ``(A, B, C, *rest)`` into the matrices named in ``names``.

    With a state-space system first, its ``A``, ``B`` (and ``C`` when named) come from it and
    the remaining positional arguments fill the other names in order.
    """
    args = list(args)
    if args and _is_system(args[0]):
        sys = args.pop(0)
        _check_continuous(origin, sys)
        head = [getattr(sys, k) for k in names if k in ("A", "B", "C")]
        names_rest = [k for k in names if k not in ("A", "B", "C")]
        values = dict(zip([k for k in names if k in ("A", "B", "C")], head))
        values.update(zip(names_rest, args))
        if len(args) > len(names_rest):
            raise InputError(f"{origin}: too many positional arguments after the system")
    else:
        if len(args) > len(names):
            raise InputError(f"{origin}: too many positional arguments")
        values = dict(zip(names, args))
    return [values.get(k) for k in names]


_KEYS = {
    "A": "plant.A",
    "B": "plant.B",
    "C": "adversary.C",
    "Q": "weights.Q",
    "R": "weights.R",
    "V": "weights.V",
}


class Problem:
    """A validated problem: plant ``(A, B)``, the adversary's sensors ``C``, weights ``(Q, R, V)``.

    The paper's Section II set-up: ``dx/dt = A x + B u``, ``u = K x``, the adversary sees
    ``y = C x``; ``Q``, ``R`` weigh the LQ cost (eq. 2), ``V`` is the covariance of ``x(0)``.
    Validation is the problem file's (shapes, finite entries, ``Q`` symmetric PSD, ``R`` and
    ``V`` symmetric PD, ``(A, B)`` stabilizable); a violation raises :class:`InputError` naming
    the key (``weights.Q``, ...) and the entry.

    Parameters
    ----------
    A, B, C, Q, R : array_like
        ``n x n``, ``n x m``, ``p x n``, ``n x n``, ``m x m``. ``A``, ``B``, ``C`` may instead come
        from a state-space system passed first: ``Problem(sys, Q, R)``.
    V : array_like, optional
        ``n x n`` covariance of ``x(0)``; ``None`` is the library's default (``I``).
    name : str, optional
    lam, epsilon, delta, max_iterations : optional
        The ``[design]`` defaults of a problem file (``lam`` is ``lambda``).

    Attributes
    ----------
    A, B, C, Q, R, V : ndarray
        The validated (symmetrised) matrices. ``A``, ``B``, ``C`` make a ``Problem`` usable
        wherever a state-space system is accepted.
    """

    _origin = "advobs.Problem()"

    def __init__(
        self,
        *args: ArrayLike,
        V: ArrayLike = None,
        name: Optional[str] = None,
        lam: Optional[float] = None,
        epsilon: Optional[float] = None,
        delta: Optional[float] = None,
        max_iterations: Optional[int] = None,
        _origin: Optional[str] = None,
        _inner: Any = None,
    ) -> None:
        if _inner is not None:
            self._p = _inner
            return
        origin = _origin or self._origin
        A, B, C, Q, R, V_pos = _matrices(origin, args, ["A", "B", "C", "Q", "R", "V"])
        if V_pos is not None and V is not None:
            raise InputError(f"{origin}: V given twice (positionally and as V=)")
        V = V if V is not None else V_pos
        mats = {}
        for k, x in (("A", A), ("B", B), ("C", C), ("Q", Q), ("R", R)):
            if x is None:
                raise InputError(f"{origin}: {_KEYS[k]}: missing (argument {k})")
            mats[k] = _mat(origin, _KEYS[k], x)
        v = None if V is None else _mat(origin, _KEYS["V"], V)
        self._p = _advobs.Problem(
            mats["A"],
            mats["B"],
            mats["C"],
            mats["Q"],
            mats["R"],
            v,
            name=name,
            lam=lam,
            epsilon=epsilon,
            delta=delta,
            max_iterations=max_iterations,
            origin=origin,
        )

    @classmethod
    def from_toml(cls, text: str, origin: str = "<string>") -> "Problem":
        """Parse problem-file text (the CLI's format; see the main README)."""
        return cls(_inner=_advobs.Problem.from_toml(text, origin))

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "Problem":
        """Load a problem file (TOML), as ``advobs design FILE`` does."""
        return cls(_inner=_advobs.Problem.load(os.fspath(path)))

    def to_toml(self) -> str:
        """The problem as problem-file text (reads back to the same problem bit for bit)."""
        return self._p.to_toml()

    A = property(lambda self: self._p.A, doc="State matrix A (n x n).")
    B = property(lambda self: self._p.B, doc="Input matrix B (n x m).")
    C = property(lambda self: self._p.C, doc="The adversary's sensing matrix C (p x n).")
    Q = property(lambda self: self._p.Q, doc="State weight Q (n x n).")
    R = property(lambda self: self._p.R, doc="Input weight R (m x m).")
    V = property(lambda self: self._p.V, doc="Covariance V of x(0) (n x n).")
    name = property(lambda self: self._p.name, doc="The problem's name (or None).")
    origin = property(lambda self: self._p.origin, doc="The file, or the constructor's name.")
    n = property(lambda self: self._p.n, doc="Number of states.")
    m = property(lambda self: self._p.m, doc="Number of inputs.")
    p = property(lambda self: self._p.p, doc="Number of adversary sensors.")
    controllable = property(
        lambda self: self._p.controllable,
        doc="True when (A, B) is controllable (the paper's Assumption 1).",
    )
    design_defaults = property(
        lambda self: self._p.design_defaults,
        doc="The [design] defaults: lambda, epsilon, delta, max_iterations (None when absent).",
    )

    def __repr__(self) -> str:
        name = f" {self.name!r}" if self.name else ""
        return f"<advobs.Problem{name}: n = {self.n}, m = {self.m}, p = {self.p} ({self.origin})>"


def load(path: Union[str, os.PathLike]) -> Problem:
    """Load and validate a problem file (TOML), the CLI's input format.

    Raises
    ------
    InputError
        With the CLI's one-line message (file, key, entry), e.g.
        ``bad.toml: weights.Q: not symmetric: entry (1,2) = 0.3 but (2,1) = 0.1``.
    """
    return Problem.load(path)


def _problem(origin: str, args: Sequence[Any], V: ArrayLike = None) -> Problem:
    """A :class:`Problem` from ``(problem)``, ``(path)``, ``(sys, Q, R[, V])`` or
    ``(A, B, C, Q, R[, V])``."""
    if len(args) == 1 and isinstance(args[0], Problem):
        if V is not None:
            raise InputError(f"{origin}: V given with a Problem (it has its own)")
        return args[0]
    if len(args) == 1 and isinstance(args[0], (str, os.PathLike)):
        if V is not None:
            raise InputError(f"{origin}: V given with a problem file (it has its own)")
        return Problem.load(args[0])
    return Problem(*args, V=V, _origin=origin)


def lqr(*args: ArrayLike) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The optimal LQ design, like ``control.lqr`` but in the paper's sign convention.

    Solves the ARE ``A'P + PA - P B R^-1 B' P + Q = 0`` (eq. 6, ``eq:realARE``) for the
    stabilizing ``P`` and returns ``K = -R^-1 B' P`` for **u = K x** (``control.lqr`` returns
    ``R^-1 B' P`` for ``u = -K x``: its gain is ``-K``).

    Parameters
    ----------
    A, B, Q, R : array_like
        Or ``lqr(sys, Q, R)`` with a state-space system (``.A``, ``.B``).

    Returns
    -------
    K : ndarray (m x n)
        ``-R^-1 B' P``; ``A + B K`` is Hurwitz.
    P : ndarray (n x n)
        The stabilizing solution of the ARE (``control.lqr``'s ``S``).
    E : ndarray of complex (n,)
        Eigenvalues of ``A + B K``.

    Raises
    ------
    InputError
        Bad shapes, non-finite entries, ``Q`` not symmetric PSD, ``R`` not symmetric PD,
        ``(A, B)`` not stabilizable (messages as for problem files, origin ``advobs.lqr()``).
    """
    origin = "advobs.lqr()"
    if args and _is_system(args[0]):
        sys = args[0]
        _check_continuous(origin, sys)
        if len(args) != 3:
            raise InputError(f"{origin}: expected lqr(sys, Q, R)")
        A, B, Q, R = sys.A, sys.B, args[1], args[2]
    elif len(args) == 4:
        A, B, Q, R = args
    else:
        raise InputError(f"{origin}: expected lqr(A, B, Q, R) or lqr(sys, Q, R)")
    return _advobs.lqr(
        _mat(origin, "plant.A", A),
        _mat(origin, "plant.B", B),
        _mat(origin, "weights.Q", Q),
        _mat(origin, "weights.R", R),
        origin,
    )


@dataclass(frozen=True)
class Verdict:
    """Whether a result is certified, and why not (the library's certification rule).

    Attributes
    ----------
    certified : bool
        Converged, and every residual, stability and bound check passed.
    status : str
        ``"certified"`` or ``"not_certified"``.
    reasons : tuple of str
        What failed (empty when certified).
    """

    certified: bool
    status: str
    reasons: Tuple[str, ...] = ()

    def __bool__(self) -> bool:
        return self.certified

    def __str__(self) -> str:
        if self.certified:
            return "certified"
        return "not certified: " + "; ".join(self.reasons)


def _warn(what: str, verdict: Verdict, notes: Iterable[str] = (), stacklevel: int = 3) -> None:
    if not verdict.certified:
        extra = list(notes)
        msg = f"{what} is not certified: {'; '.join(verdict.reasons)}"
        if extra:
            msg += f" (notes: {'; '.join(extra)})"
        warnings.warn(msg, NotCertifiedWarning, stacklevel=stacklevel)


def _complex_pairs(v: Any) -> np.ndarray:
    if v is None:
        return np.zeros(0, dtype=complex)
    return np.array([complex(re, im) for re, im in v], dtype=complex)


def _opt_array(v: Any) -> Optional[np.ndarray]:
    return None if v is None else np.array(v, dtype=float)


class _Metrics:
    """The metrics of one gain (eqs. 2–5): shared by :class:`Design` and :class:`Nominal`."""

    _data: dict

    def _init_metrics(self, data: dict) -> None:
        d = data
        self.K: np.ndarray = np.array(d["K"], dtype=float)
        self.closed_loop: np.ndarray = np.array(d["closed_loop"], dtype=float)
        self.P: np.ndarray = np.array(d["P"], dtype=float)
        self.W: np.ndarray = np.array(d["W"], dtype=float)
        self.lq_cost: float = d["lq_cost"]
        self.lq_cost_optimal: float = d["lq_cost_optimal"]
        self.lq_excess: float = d["lq_excess"]
        self.trace_wv: float = d["trace_WV"]
        self.trace_w: float = d["trace_W"]
        self.trace_winv_vinv: Optional[float] = d.get("trace_Winv_Vinv")
        self.trace_winv: Optional[float] = d.get("trace_Winv")
        self.trace_weps_inv_vinv: Optional[float] = d.get("trace_Weps_inv_Vinv")
        self.epsilon: Optional[float] = d.get("epsilon")
        self.gramian_eigenvalues: np.ndarray = np.array(d["gramian_eigenvalues"], dtype=float)
        self.closed_loop_eigenvalues: np.ndarray = _complex_pairs(d["closed_loop_eigenvalues"])
        self.evidence: dict = dict(d["evidence"])

    def to_dict(self) -> dict:
        """The same keys and values as the CLI's ``--json`` output (a deep copy)."""
        return copy.deepcopy(self._data)


class Nominal(_Metrics):
    """The nominal LQR design ``K*`` of a problem with its metrics (``advobs lqr --json``).

    Attributes
    ----------
    K, P, W, closed_loop : ndarray
        ``K* = -R^-1 B' P*`` (u = K x), ``P*``, the adversary's Gramian ``W`` (eq. 5) and
        ``A + B K*``.
    lq_cost, trace_wv, trace_w, trace_winv_vinv, trace_winv, trace_weps_inv_vinv : float
        ``J* = tr(P* V)``, ``tr(W V)`` (eq. 4), ``tr(W)``, ``tr(W^-1 V^-1)``, ``tr(W^-1)``,
        ``tr(W_eps^-1 V^-1)``.
    evidence : dict
        Riccati and Lyapunov residuals, stability margin.
    verdict, certified
    """

    def __init__(self, data: dict, certified: bool, word: str, reasons: Sequence[str]) -> None:
        self._data = data
        self._init_metrics(data)
        self.name: Optional[str] = data.get("name")
        self.verdict = Verdict(certified, word, tuple(reasons))
        self.certified: bool = certified

    def __repr__(self) -> str:
        return (
            f"<advobs.Nominal K* ({self.K.shape[0]}x{self.K.shape[1]}): J* = {self.lq_cost:.6g}, "
            f"tr(WV) = {self.trace_wv:.6g}, {self.verdict}>"
        )


def nominal(*args: ArrayLike, V: ArrayLike = None, epsilon: Optional[float] = None) -> Nominal:
    """The nominal design ``K*`` and the adversary's metrics at it (``advobs lqr FILE --json``).

    Parameters
    ----------
    *args
        A :class:`Problem`, a problem-file path, ``(sys, Q, R[, V])`` or ``(A, B, C, Q, R[, V])``.
    V : array_like, optional
        Covariance of ``x(0)`` (default: the library's, ``I``).
    epsilon : float, optional
        Report ``tr(W_eps^-1 V^-1)`` with this ``epsilon`` (default: the problem's).
    """
    problem = _problem("advobs.nominal()", args, V)
    data, c, w, reasons = _advobs.nominal(problem._p, epsilon)
    out = Nominal(data, c, w, reasons)
    _warn("the nominal design", out.verdict)
    return out


class Design(_Metrics):
    """A designed gain with its metrics and evidence (the result of :func:`design`).

    Attributes
    ----------
    K : ndarray (m x n)
        The designed gain, u = K x.
    P : ndarray (n x n)
        LQ cost matrix of ``K`` (eq. 3): ``J_s(K) = tr(P V)``.
    W : ndarray (n x n)
        The adversary's observability Gramian of ``(A + B K, C)`` (eq. 5).
    closed_loop : ndarray (n x n)
        ``A + B K``.
    lq_cost, lq_cost_optimal, lq_excess : float
        ``J_s(K)``, ``J* = tr(P* V)`` and ``tr((P - P*) V)`` (the constraint's left side, computed
        without cancellation from Lemma 1's identity).
    trace_wv : float
        ``tr(W V)``, Problem 1's objective (eq. 4).
    trace_w, trace_winv : float
        ``tr(W)`` and ``tr(W^-1)`` (Table I).
    trace_winv_vinv, trace_weps_inv_vinv : float or None
        ``tr(W^-1 V^-1)`` and Problem 2's objective ``T = tr(W_eps^-1 V^-1)`` (None when
        singular).
    gramian_eigenvalues : ndarray
        Eigenvalues of ``W``, descending.
    closed_loop_eigenvalues : ndarray of complex
    objective, method : str
        ``"trace"`` (Problem 1) or ``"trace-inverse"`` (Problem 2); ``"dual"``, ``"sdp"``
        (Algorithm 1), ``"ccp"`` (Algorithm 2) or ``"gradient"``.
    lam : float
        The absolute ``lambda`` of ``tr((P - P*) V) <= lambda``.
    status : str
        How the method stopped: ``"converged"``, ``"max_iterations"``, ``"time_limit"``,
        ``"stalled"``, ``"cancelled"``, ...
    constraint_slack : float
        ``lambda - tr((P - P*) V)``.
    dual_multiplier : float or None
        ``nu*`` of the dual search.
    solver : dict
        Iterations, residuals, seconds.
    evidence : dict
        Riccati and Lyapunov residuals, stability margin.
    history : list of dict or None
        Per-iteration records of the iterative methods (Figure 3's data).
    notes : list of str
    verdict : Verdict
    certified : bool
        ``verdict.certified``: converged and every check passed.
    """

    def __init__(self, data: dict, certified: bool, word: str, reasons: Sequence[str]) -> None:
        self._data = data
        self._init_metrics(data)
        self.objective: str = data["objective"]
        self.method: str = data["method"]
        self.lam: float = data["lambda"]
        self.status: str = data["status"]
        self.constraint_slack: float = data["constraint_slack"]
        self.dual_multiplier: Optional[float] = data.get("dual_multiplier")
        self.solver: dict = dict(data["solver"])
        self.history: Optional[list] = copy.deepcopy(data.get("history"))
        self.notes: list = list(data["notes"])
        self.verdict = Verdict(certified, word, tuple(reasons))
        self.certified: bool = certified

    @property
    def history_arrays(self) -> dict:
        """The history as arrays (``iteration``, ``T``, ``trace_y``, ``lq_excess``, ``seconds``,
        ``gramian_eigenvalues`` as an (iterations x n) array), ready for plotting (Figure 3)."""
        h = self.history or []
        out = {
            k: np.array([r.get(k) if r.get(k) is not None else np.nan for r in h], dtype=float)
            for k in ("iteration", "T", "trace_y", "trace_winv", "lq_excess", "seconds")
        }
        out["gramian_eigenvalues"] = np.array([r["gramian_eigenvalues"] for r in h], dtype=float)
        return out

    def __repr__(self) -> str:
        prob = "Problem 1" if self.objective == "trace" else "Problem 2"
        value = (
            f"tr(WV) = {self.trace_wv:.9g}"
            if self.objective == "trace"
            else f"T = tr(W_eps^-1 V^-1) = {self.trace_weps_inv_vinv!r}"
        )
        return (
            f"<advobs.Design {prob} ({self.method}), lambda = {self.lam:.6g}: {value}, "
            f"excess {self.lq_excess:.6g}, status {self.status}, {self.verdict}>"
        )


def design(
    *args: ArrayLike,
    V: ArrayLike = None,
    lam: Optional[float] = None,
    relative: bool = False,
    objective: str = "trace",
    method: Optional[str] = None,
    epsilon: Optional[float] = None,
    delta: Optional[float] = None,
    max_iterations: Optional[int] = None,
    time_limit: Optional[float] = None,
    split: Optional[str] = None,
    progress: Optional[Callable[[dict], Any]] = None,
    force: bool = False,
) -> Design:
    """Design a gain that hides the state from the adversary within a cost budget.

    Problem 1 (``objective="trace"``) minimises ``tr(W V)``; Problem 2
    (``objective="trace-inverse"``) maximises ``tr(W_eps^-1 V^-1)``; both subject to
    ``tr((P - P*) V) <= lambda`` (the paper's Problems 1 and 2, Section II). ``W`` is the
    observability Gramian of ``(A + B K, C)`` (eq. 5), ``P`` the LQ cost matrix (eq. 3).

    Parameters
    ----------
    *args
        ``(A, B, C, Q, R[, V])``, ``(sys, Q, R[, V])`` with a state-space system (``.A``,
        ``.B``, ``.C``; e.g. python-control's ``StateSpace``), a :class:`Problem`, or a
        problem-file path.
    V : array_like, optional
        Covariance of ``x(0)`` (default: the library's, ``I``).
    lam : float
        The trade-off ``lambda > 0`` (default: the problem file's ``[design] lambda``).
    relative : bool
        Read ``lam`` as a fraction of ``J* = tr(P* V)``.
    objective : {"trace", "trace-inverse"}
    method : {"dual", "sdp", "ccp", "gradient"}, optional
        Default: the library's (``dual`` for Problem 1, ``ccp`` = Algorithm 2 for Problem 2).
    epsilon : float, optional
        Regularisation of ``W_eps = W + eps I`` terms (Problem 2; default the library's 1e-4).
    delta : float, optional
        Algorithm 2's tolerance on ``|tr(Y_j - Y_{j-1})|`` (default 1e-3).
    max_iterations : int, optional
    time_limit : float, optional
        Wall-clock seconds (every method): the best feasible gain so far (at least ``K*``) is
        returned with status ``"time_limit"`` (not certified).
    split : {"whitened", "scaled", "paper"}, optional
        Algorithm 2's convex-concave split (default ``whitened``).
    force : bool
        Run ``sdp`` / ``ccp`` even when the size guard estimates them beyond its limits (4 GiB,
        10 minutes); without it such a call raises :class:`InputError` naming the estimate.
    progress : callable, optional
        Called with each iteration's record (a dict: ``iteration``, ``T``, ``trace_y``,
        ``lq_excess``, ``feasible``, ``seconds``, ...) as soon as it is known (Algorithm 2).
        An exception raised by it stops the run and is re-raised.

    Returns
    -------
    Design
        Check ``.certified``; a result that did not converge is returned with
        ``certified == False`` and a :class:`NotCertifiedWarning`.

    Raises
    ------
    InputError
        Bad matrices or parameters (the CLI's one-line message).
    SolverError
        The method failed without a usable result.
    KeyboardInterrupt
        Ctrl-C: Algorithms 1 and 2 stop at their next check; the call returns at once.

    Notes
    -----
    The GIL is released during the solve, so designs run in parallel from a thread pool.
    """
    problem = _problem("advobs.design()", args, V)
    data, c, w, reasons = _advobs.design(
        problem._p,
        objective,
        method,
        lam,
        relative,
        epsilon,
        delta,
        max_iterations,
        time_limit,
        split,
        progress,
        force,
    )
    out = Design(data, c, w, reasons)
    _warn(f"the design ({out.method}, lambda = {out.lam:g})", out.verdict, out.notes)
    return out


class Bounds:
    """The trade-off limits of Section III for one problem and ``epsilon``.

    Lemma 1: ``||K - K*|| <= f(lambda)`` for every feasible ``K``; Theorem 2: ``J_1(lambda) >=
    trace_lower_bound`` (item 1) and ``T(lambda) <= trace_inverse_upper_bound`` (item 2, finite
    for ``lambda < lambda_star``); Proposition 1: ``T <= proposition1_bound``.

    Attributes
    ----------
    constants : dict
        The ``lambda``-independent constants (``norm_Zstar``, ``T0``, ``J1_0``, ``lambda_star``,
        ...; the JSON of ``advobs bounds``).
    lambda_star : float
    verdict, certified
    """

    def __init__(self, inner: Any) -> None:
        self._b = inner
        self.constants: dict = inner.constants
        self.lambda_star: float = self.constants["lambda_star"]
        c, w, reasons = inner.verdict
        self.verdict = Verdict(c, w, tuple(reasons))
        self.certified: bool = c

    def at(self, lam: Union[float, ArrayLike]) -> dict:
        """The bounds at ``lam`` (a number: a dict of floats; an array: a dict of arrays).

        Keys: ``lambda``, ``f``, ``trace_lower_bound``, ``trace_inverse_upper_bound`` (``None``
        / NaN where not finite), ``proposition1_bound``, ``theorem2_a``, ``theorem2_b``.
        """
        lams = np.asarray(lam, dtype=float)
        if lams.ndim == 0:
            return self._b.at(float(lams))
        rows = [self._b.at(float(x)) for x in lams.ravel()]
        keys = rows[0].keys() if rows else []
        return {
            k: np.array([np.nan if r[k] is None else r[k] for r in rows], dtype=float).reshape(
                lams.shape
            )
            for k in keys
        }

    def __repr__(self) -> str:
        return f"<advobs.Bounds lambda* = {self.lambda_star:.6g}, {self.verdict}>"


def bounds(*args: ArrayLike, V: ArrayLike = None, epsilon: Optional[float] = None) -> Bounds:
    """The limits of Section III (Lemma 1, Theorem 2, Proposition 1).

    Parameters
    ----------
    *args
        As for :func:`design`.
    epsilon : float, optional
        Problem 2's regularisation (default: the problem's, else the library's).

    Returns
    -------
    Bounds
        Evaluate with ``.at(lam)`` (a number or an array).
    """
    problem = _problem("advobs.bounds()", args, V)
    out = Bounds(_advobs.bounds(problem._p, epsilon))
    _warn("the bounds' constants", out.verdict)
    return out


class Sweep:
    """A sweep of Problems 1 and 2 over ``lambda`` (Figures 1 and 2), as arrays.

    Attributes
    ----------
    lam : ndarray
        The ``lambda`` values.
    J1 : ndarray
        Problem 1's value ``min tr(W V)`` (NaN where not solved).
    bound1 : ndarray
        Theorem 2.1's lower bound on ``J_1``.
    T : ndarray
        Problem 2's value ``tr(W_eps^-1 V^-1)`` (NaN where not solved).
    bound2 : ndarray
        Theorem 2.2's upper bound on ``T`` (NaN for ``lambda >= lambda*``).
    prop1 : ndarray
        Proposition 1's bound on ``T``.
    f : ndarray
        Lemma 1's ``f(lambda)``.
    status : ndarray of str
        Per point: ``certified``, ``not_certified`` or ``failed``.
    certified : ndarray of bool
    lambda_star : float
    points : list of dict
        The per-point records (``sweep.json``'s ``points``).
    """

    def __init__(self, data: dict) -> None:
        self._data = data
        pts = data["points"]

        def col(key: str) -> np.ndarray:
            return np.array([np.nan if p.get(key) is None else p[key] for p in pts], dtype=float)

        self.lam = col("lambda")
        self.J1 = col("J_1")
        self.bound1 = col("trace_lower_bound")
        self.T = col("T")
        self.bound2 = col("trace_inverse_upper_bound")
        self.prop1 = col("proposition1_bound")
        self.f = col("f")
        self.status = np.array([p["status"] for p in pts], dtype=object)
        self.certified = self.status == "certified"
        self.lambda_star: float = data["lambda_star"]
        self.points: list = pts

    def to_dict(self) -> dict:
        """The same keys as ``sweep.json`` of ``advobs sweep`` (a deep copy)."""
        return copy.deepcopy(self._data)

    def __repr__(self) -> str:
        return (
            f"<advobs.Sweep {len(self.lam)} lambdas, {int(self.certified.sum())} certified, "
            f"lambda* = {self.lambda_star:.6g}>"
        )


def sweep(
    *args: ArrayLike,
    lambdas: ArrayLike,
    V: ArrayLike = None,
    objective: str = "both",
    method: Union[None, str, Sequence[str]] = None,
    epsilon: Optional[float] = None,
    delta: Optional[float] = None,
    max_iterations: Optional[int] = None,
    time_limit: Optional[float] = None,
    split: Optional[str] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
    warn: bool = True,
    force: bool = False,
) -> Sweep:
    """Solve Problems 1 and/or 2 at every ``lambda`` and check the Section III bounds on each.

    The data of the paper's Figures 1 and 2; the designs run in parallel (the GIL is released).

    Parameters
    ----------
    *args
        As for :func:`design`.
    lambdas : array_like
        Absolute ``lambda`` values (positive).
    objective : {"both", "trace", "trace-inverse"}
    method : str or list of str, optional
        At most one method per problem (default: the library's).
    threads : int, optional
        Worker threads (default: all cores).
    progress : callable, optional
        ``progress(done, total)`` after each design.
    warn : bool
        Warn when some point is not certified.
    time_limit : float, optional
        One wall-clock deadline for the whole sweep (points not reached return ``K*`` with
        status ``"time_limit"``).
    force : bool
        As for :func:`design`.

    Returns
    -------
    Sweep
        Arrays ``lam``, ``J1``, ``bound1``, ``T``, ``bound2``, ``prop1``, ``f``, ``status``.
    """
    problem = _problem("advobs.sweep()", args, V)
    lams = np.asarray(lambdas, dtype=float).ravel()
    methods = [] if method is None else ([method] if isinstance(method, str) else list(method))
    data = _advobs.sweep_lambdas(
        problem._p,
        [float(x) for x in lams],
        objective,
        methods,
        epsilon,
        delta,
        max_iterations,
        time_limit,
        split,
        threads,
        progress,
        force,
    )
    out = Sweep(data)
    if warn and not out.certified.all():
        bad = [f"{lv:g}" for lv, c in zip(out.lam, out.certified) if not c]
        warnings.warn(
            f"sweep: {len(bad)} of {len(out.lam)} points not certified (lambda = "
            f"{', '.join(bad)}); see .points",
            NotCertifiedWarning,
            stacklevel=2,
        )
    return out


class Certificate:
    """Proposition 3's certificate for a gain against subsets of the adversary's sensors.

    Attributes
    ----------
    holds : bool
        Every inequality holds for every subset: ``tr(W_hat V) <= tr(W V)`` and
        ``tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1)`` (also for ``W_eps``).
    superset : dict
    subsets : list of dict
    verdict, certified
    """

    def __init__(self, data: dict, certified: bool, word: str, reasons: Sequence[str]) -> None:
        self._data = data
        self.holds: bool = data["holds"]
        self.superset: dict = data["superset"]
        self.subsets: list = data["subsets"]
        self.verdict = Verdict(certified, word, tuple(reasons))
        self.certified = certified

    def to_dict(self) -> dict:
        """The keys of ``advobs certify --json`` (a deep copy)."""
        return copy.deepcopy(self._data)

    def __repr__(self) -> str:
        return f"<advobs.Certificate {len(self.subsets)} subsets, holds = {self.holds}, {self.verdict}>"


def certify(
    *args: ArrayLike,
    K: ArrayLike,
    V: ArrayLike = None,
    subsets: Optional[Sequence[Sequence[int]]] = None,
    max_size: Optional[int] = None,
    epsilon: Optional[float] = None,
) -> Certificate:
    """Proposition 3: the adversary observes no more through any subset of ``C``'s rows.

    Parameters
    ----------
    *args
        As for :func:`design`; ``C`` is the superset of the adversary's possible sensors.
    K : array_like (m x n)
        The gain, u = K x (e.g. ``design(...).K``).
    subsets : list of list of int, optional
        Rows of ``C``, **1-based** as in the CLI and the JSON (default: every proper subset,
        or those with at most ``max_size`` rows).
    """
    problem = _problem("advobs.certify()", args, V)
    k = _mat("advobs.certify()", "K", K)
    subs = None if subsets is None else [[int(r) for r in s] for s in subsets]
    data, c, w, reasons = _advobs.certify(problem._p, k, subs, max_size, epsilon)
    out = Certificate(data, c, w, reasons)
    _warn("the certificate", out.verdict)
    return out


@dataclass(frozen=True)
class Placement:
    """A placed gain with its evidence.

    Attributes
    ----------
    gain : ndarray
        ``K`` with ``eig(A + B K)`` = poles (:func:`place`, u = K x) or ``L`` with
        ``eig(A - L C)`` = poles (:func:`place_observer`).
    achieved_poles : ndarray of complex
        Recomputed eigenvalues of the closed loop.
    max_pole_error : float
        Largest relative mismatch to the requested poles.
    iterations : int
    eigenvector_condition : float
        Condition number of the closed loop's eigenvector matrix (1 is ideal).
    """

    gain: np.ndarray
    achieved_poles: np.ndarray
    max_pole_error: float
    iterations: int
    eigenvector_condition: float


def _poles(origin: str, poles: ArrayLike) -> np.ndarray:
    try:
        p = np.asarray(poles, dtype=complex).ravel()
    except (TypeError, ValueError) as e:
        raise InputError(f"{origin}: poles: not numbers ({e})") from None
    return p


def place(*args: ArrayLike, poles: ArrayLike = None) -> Placement:
    """State-feedback pole placement (Kautsky–Nichols–Van Dooren with Tits–Yang pairs).

    Returns ``K`` with ``eig(A + B K) = poles`` (**u = K x**; ``control.place`` and
    ``scipy.signal.place_poles`` return ``-K``). A real pole may be repeated up to ``rank B``
    times (with ``rank B = 1``, any number of times: a Jordan block).

    Parameters
    ----------
    A, B : array_like
        Or a state-space system.
    poles : array_like of complex
        ``n`` poles; complex ones in conjugate pairs. May also be the last positional argument.
    """
    origin = "advobs.place()"
    args = list(args)
    if args and _is_system(args[0]):
        sys = args.pop(0)
        args = [sys.A, sys.B] + args
    if poles is None and len(args) == 3:
        poles = args.pop()
    if len(args) != 2 or poles is None:
        raise InputError(f"{origin}: expected place(A, B, poles) or place(sys, poles)")
    k, ach, err, it, cond = _advobs.place(
        _mat(origin, "A", args[0]), _mat(origin, "B", args[1]), _poles(origin, poles)
    )
    return Placement(k, ach, err, it, cond)


def place_observer(*args: ArrayLike, poles: ArrayLike = None) -> Placement:
    """Observer pole placement: ``L`` with ``eig(A - L C) = poles`` (Luenberger observer
    ``dx_hat/dt = A x_hat + L (y - C x_hat)``).

    Parameters
    ----------
    A, C : array_like
        Or a state-space system (its ``A`` and ``C``).
    poles : array_like of complex
    """
    origin = "advobs.place_observer()"
    args = list(args)
    if args and _is_system(args[0]):
        sys = args.pop(0)
        args = [sys.A, sys.C] + args
    if poles is None and len(args) == 3:
        poles = args.pop()
    if len(args) != 2 or poles is None:
        raise InputError(f"{origin}: expected place_observer(A, C, poles) or (sys, poles)")
    l, ach, err, it, cond = _advobs.place_observer(
        _mat(origin, "A", args[0]), _mat(origin, "C", args[1]), _poles(origin, poles)
    )
    return Placement(l, ach, err, it, cond)


class Simulation:
    """A simulated run of the plant under ``K`` and the adversary's observer (Figure 4).

    Attributes
    ----------
    t : ndarray (N+1,)
    x, x_hat, error : ndarray (N+1, n)
        True state, the adversary's estimate, ``x - x_hat``.
    noise : ndarray (N+1, p)
    cost : ndarray (N+1,)
        Running LQ cost.
    L : ndarray (n x p)
        The adversary's observer gain (``eig(A + B K - L C)`` = ``observer_poles``).
    observer_poles, achieved_poles : ndarray of complex
    rms_error, peak_error, rms_error_second_half : ndarray (n,)
    final_cost : float
    x0 : ndarray (n,)
    poles_source, x0_source : str
        Where the observer poles and ``x0`` come from.
    certified : bool
        The library's checks of the run passed (observer poles placed, the cost matrix's
        Lyapunov residual); otherwise a :class:`NotCertifiedWarning` was issued.
    notes : list of str
        Why the run is not certified.
    record : dict
        The run's record as in the CLI's ``simulation.json`` (observer, summary, evidence).
    """

    def __init__(self, d: dict) -> None:
        self.__dict__.update(d)
        self.notes = list(d["record"].get("notes", []))

    def __repr__(self) -> str:
        return (
            f"<advobs.Simulation {len(self.t)} samples to t = {self.t[-1]:g}, "
            f"final cost {self.final_cost:.6g}>"
        )


def simulate(
    *args: ArrayLike,
    K: ArrayLike,
    V: ArrayLike = None,
    observer_poles: ArrayLike = None,
    x0: ArrayLike = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    noise_sinusoids: Optional[int] = None,
    noise_magnitude: Optional[float] = None,
    noise_max_freq: Optional[float] = None,
) -> Simulation:
    """Run the closed loop under ``K`` with the adversary's Luenberger observer on noisy
    sensors ``y = C x + n(t)`` (Section V-B, Figure 4; exact first-order-hold discretisation).

    Parameters
    ----------
    *args
        As for :func:`design`.
    K : array_like (m x n)
        The gain, u = K x.
    observer_poles : array_like of complex, optional
        Default: the problem file's, else 3 x eig(A + B K*) (the library's rule).
    x0 : array_like, optional
        Default: the file's, else a seeded draw from N(0, V).
    t_end, dt, seed, noise_* : optional
        Default: the file's ``[simulation]`` values, else the library's (20, 0.01, 0; 5
        sinusoids of amplitude 0.01 up to 1/(2 pi) cycles per unit time).
    """
    origin = "advobs.simulate()"
    problem = _problem(origin, args, V)
    k = _mat(origin, "K", K)
    poles = None if observer_poles is None else _poles(origin, observer_poles)
    x = None if x0 is None else np.asarray(x0, dtype=float).ravel()
    d = _advobs.simulate(
        problem._p,
        k,
        poles,
        x,
        t_end,
        dt,
        seed,
        noise_sinusoids,
        noise_magnitude,
        noise_max_freq,
    )
    out = Simulation(d)
    _warn(
        "the simulation",
        Verdict(out.certified, out.record["status"], tuple(out.notes)),
    )
    return out
