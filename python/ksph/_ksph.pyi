# Type stubs of the native module `ksph._ksph` (python/src/*.rs). Not for direct use: the
# public API is `ksph` (ksph/__init__.py), which checks and converts the arguments first. The
# tests check that these stubs and the module name the same things (tests/test_stubs.py).
from typing import Any

import numpy as np
import numpy.typing as npt

KERNELS: list[str]
KERNEL_SMOOTHNESS: list[int | None]
STATUS_NAMES: list[str]
DEFAULT_RCOND_MIN: float
MAX_ORDER: int
VERSION: str
ADAPTIVE_SUPPORT: tuple[float, float]
CONVENTIONS: list[str]

def h_factor(convention: str, kernel: str, dim: int) -> float: ...

_F64 = npt.NDArray[np.float64]

class Approximator:
    def __init__(
        self,
        positions: _F64,
        volumes: _F64 | None,
        smoothing_lengths: _F64 | None,
        kernel: str,
        order: int,
        h: float | None,
        neighbors: int | None,
        plain: bool,
        rcond_min: float | None,
        refine: str,
        lower_order: bool,
        threads: int | None,
        amplification: bool | None = None,
        lambda_max: float | None = None,
        masses: _F64 | None = None,
        densities: _F64 | None = None,
        convention: str | None = None,
        box_lo: list[float] | None = None,
        box_hi: list[float] | None = None,
        periodic: list[bool] | None = None,
        support: tuple[float, float] | None = None,
        fast_gauss: float | None = None,
    ) -> None: ...
    @property
    def dim(self) -> int: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def order(self) -> int: ...
    @property
    def kernel(self) -> str: ...
    @property
    def threads_count(self) -> int | None: ...
    @property
    def set_seconds(self) -> float: ...
    @property
    def advice(self) -> str | None: ...
    def derivatives(self, derivs: str | None = None) -> list[str]: ...
    def uses_generated_code(self, derivs: str | None = None) -> bool: ...
    def evaluate(
        self,
        fields: list[_F64],
        names: list[str],
        targets: _F64 | None = None,
        derivs: str | None = None,
        vectors: list[tuple[str, list[int]]] = ...,
    ) -> dict[str, Any]: ...
    def stencils(self, targets: _F64 | None = None, derivs: str | None = None) -> Stencils: ...
    def audit(
        self, targets: _F64 | None = None, degree: int | None = None, constant: float | None = None
    ) -> dict[str, Any]: ...

class Stencils:
    def __len__(self) -> int: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def derivatives(self) -> list[str]: ...
    @property
    def stored_weights(self) -> int: ...
    def outcomes(self) -> dict[str, npt.NDArray[Any]]: ...
    def apply(self, fields: list[_F64], names: list[str]) -> dict[str, Any]: ...
    def weights(self, t: int) -> tuple[npt.NDArray[np.int64], _F64] | None: ...
    def csr(
        self, derivative: str, nan_rows: bool
    ) -> tuple[_F64, npt.NDArray[np.int64], npt.NDArray[np.int64], tuple[int, int]]: ...
