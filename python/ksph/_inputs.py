"""Checking and converting the arguments before they reach the native module.

Every array is handed over as one C-contiguous float64 array: `np.ascontiguousarray(a,
dtype=np.float64)` returns `a` itself when it already is one (no copy), and converts anything else
once (other dtypes, strided views, lists). Errors name the argument; the native module's errors
add the first bad row.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


def real_array(name: str, value: Any) -> np.ndarray:
    """`value` as an array of real numbers (integers or floats), not yet converted."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{name}: cannot be read as an array of numbers ({e})") from None
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected real numbers, got an array of dtype {arr.dtype}")
    return arr


def as_float_array(name: str, value: Any) -> np.ndarray:
    """`value` as a C-contiguous float64 array (itself if it already is one)."""
    return np.ascontiguousarray(real_array(name, value), dtype=np.float64)


def positions(value: Any) -> np.ndarray:
    """`(n, d)` with `d` in 1, 2, 3; an `(n,)` array is `n` particles in 1-D."""
    arr = as_float_array("positions", value)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or not 1 <= arr.shape[1] <= 3:
        raise ValueError(
            f"positions: expected an array of shape (n, d) with d = 1, 2 or 3, got shape {np.shape(value)}"
        )
    if arr.shape[0] == 0:
        raise ValueError("positions: the particle set is empty")
    return arr


def per_particle(name: str, value: Any, n: int) -> np.ndarray:
    """One number per particle: shape `(n,)`."""
    arr = as_float_array(name, value)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), one value per particle, got shape {arr.shape}")
    return arr


def targets(value: Any, dim: int) -> np.ndarray | None:
    """`(t, dim)` (or `(t,)` in 1-D); `None` stays `None` (the particles)."""
    if value is None:
        return None
    arr = as_float_array("targets", value)
    if arr.ndim == 1 and dim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(
            f"targets: expected shape (t, {dim}) for {dim}-D particles, got shape {np.shape(value)}"
        )
    return arr


class Fields:
    """The fields of one call: one contiguous `(n,)` array each, their names for messages, the
    names of a dict's fields, and whether the input was a single `(n,)` array."""

    __slots__ = ("arrays", "messages", "names", "single")

    def __init__(self, value: Any, n: int):
        self.names: tuple[str, ...] | None = None
        self.single = False
        if isinstance(value, Mapping):
            self.names = tuple(value.keys())
            for k in self.names:
                if not isinstance(k, str):
                    raise TypeError(f"fields: the keys of a dict of fields must be str, got {k!r}")
            self.messages = [f"fields[{k!r}]" for k in self.names]
            self.arrays = [per_particle(m, value[k], n) for m, k in zip(self.messages, self.names)]
            return
        arr = real_array("fields", value)
        if arr.ndim == 1 and arr.shape[0] == n:
            self.single = True
            self.arrays, self.messages = [np.ascontiguousarray(arr, dtype=np.float64)], ["fields"]
        elif arr.ndim == 2 and arr.shape[0] == n:
            # The library reads each field as one contiguous run, i.e. each column of an (n, m)
            # array: read in place when the array is Fortran-ordered float64, else transposed once.
            columns = np.ascontiguousarray(arr.T, dtype=np.float64)
            self.arrays = list(columns)
            self.messages = [f"fields[:, {j}]" for j in range(arr.shape[1])]
        else:
            raise ValueError(
                f"fields: expected an array of shape ({n},) or ({n}, m), one row per particle, or a "
                f"dict of ({n},) arrays; got shape {np.shape(value)}"
            )


def derivs(value: Any) -> str | None:
    """`None`, a comma-separated string or an iterable of names, as one string."""
    if value is None:
        return None
    if isinstance(value, str):
        return value
    if isinstance(value, Iterable):
        names = list(value)
        for v in names:
            if not isinstance(v, str):
                raise TypeError(f"derivs: expected names (str), got {v!r}")
        return ",".join(names)
    raise TypeError(f"derivs: expected a str or a list of str, got {type(value).__name__}")


def integer(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: {value} must be at least {minimum}")
    return int(value)


def real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a real number, got {value!r}")
    return float(value)


def finite_real(name: str, value: Any) -> float:
    v = real(name, value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: {v} is not finite")
    return v
