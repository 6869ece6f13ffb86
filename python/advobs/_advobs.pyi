"""Type stubs of the extension module ``advobs._advobs`` (PyO3). Use the package ``advobs``;
these are its building blocks. Sign convention: u = K x (the paper's)."""

from typing import Any, Callable, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
C128 = npt.NDArray[np.complex128]
VerdictParts = Tuple[bool, str, list[str]]

class InputError(ValueError):
    """Bad input, with the CLI's one-line message (argument or file key, entry)."""

class SolverError(RuntimeError):
    """A solve failed without any usable result."""

class InternalError(RuntimeError):
    """A bug in advobs (a Rust panic, caught before it reached Python)."""

class Problem:
    def __init__(
        self,
        a: F64,
        b: F64,
        c: F64,
        q: F64,
        r: F64,
        v: Optional[F64] = None,
        *,
        name: Optional[str] = None,
        lam: Optional[float] = None,
        epsilon: Optional[float] = None,
        delta: Optional[float] = None,
        max_iterations: Optional[int] = None,
        origin: str = "advobs.Problem()",
    ) -> None: ...
    @staticmethod
    def load(path: str) -> "Problem": ...
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> "Problem": ...
    def to_toml(self) -> str: ...
    @property
    def A(self) -> F64: ...
    @property
    def B(self) -> F64: ...
    @property
    def C(self) -> F64: ...
    @property
    def Q(self) -> F64: ...
    @property
    def R(self) -> F64: ...
    @property
    def V(self) -> F64: ...
    @property
    def name(self) -> Optional[str]: ...
    @property
    def origin(self) -> str: ...
    @property
    def n(self) -> int: ...
    @property
    def m(self) -> int: ...
    @property
    def p(self) -> int: ...
    @property
    def controllable(self) -> bool: ...
    @property
    def design_defaults(self) -> dict[str, Any]: ...

class Bounds:
    def at(self, lam: float) -> dict[str, Any]: ...
    @property
    def constants(self) -> dict[str, Any]: ...
    @property
    def riccati_residual(self) -> float: ...
    @property
    def verdict(self) -> VerdictParts: ...

def lqr(a: F64, b: F64, q: F64, r: F64, origin: str = "advobs.lqr()") -> Tuple[F64, F64, C128]:
    """(K, P, E): K = -R^-1 B' P (u = K x), P the stabilizing ARE solution (eq. 6), E = eig(A + BK)."""

def _lqr_rust_seconds(a: F64, b: F64, q: F64, r: F64, reps: int) -> float: ...
def nominal(problem: Problem, epsilon: Optional[float] = None) -> Tuple[dict[str, Any], bool, str, list[str]]: ...
def design(
    problem: Problem,
    objective: str = "trace",
    method: Optional[str] = None,
    lam: Optional[float] = None,
    relative: bool = False,
    epsilon: Optional[float] = None,
    delta: Optional[float] = None,
    max_iterations: Optional[int] = None,
    time_limit: Optional[float] = None,
    split: Optional[str] = None,
    progress: Optional[Callable[[dict[str, Any]], Any]] = None,
    force: bool = False,
) -> Tuple[dict[str, Any], bool, str, list[str]]: ...
def bounds(problem: Problem, epsilon: Optional[float] = None) -> Bounds: ...
def certify(
    problem: Problem,
    k: F64,
    subsets: Optional[Sequence[Sequence[int]]] = None,
    max_size: Optional[int] = None,
    epsilon: Optional[float] = None,
) -> Tuple[dict[str, Any], bool, str, list[str]]: ...
def place(a: F64, b: F64, poles: C128) -> Tuple[F64, C128, float, int, float]: ...
def place_observer(a: F64, c: F64, poles: C128) -> Tuple[F64, C128, float, int, float]: ...
def simulate(
    problem: Problem,
    k: F64,
    observer_poles: Optional[C128] = None,
    x0: Optional[F64] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    noise_sinusoids: Optional[int] = None,
    noise_magnitude: Optional[float] = None,
    noise_max_freq: Optional[float] = None,
) -> dict[str, Any]: ...
def sweep_lambdas(
    problem: Problem,
    lambdas: Sequence[float],
    objective: str = "both",
    methods: Sequence[str] = ...,
    epsilon: Optional[float] = None,
    delta: Optional[float] = None,
    max_iterations: Optional[int] = None,
    time_limit: Optional[float] = None,
    split: Optional[str] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
    force: bool = False,
) -> dict[str, Any]: ...
def _panic_for_tests() -> None: ...
def _library_info() -> dict[str, Any]: ...
