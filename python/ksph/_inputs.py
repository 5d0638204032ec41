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


def columns_of(data: Any) -> str:
    """The column names of ``data`` for messages."""
    keys = getattr(data, "columns", None)
    if keys is None and hasattr(data, "keys"):
        keys = list(data.keys())
    return ", ".join(repr(str(k)) for k in (keys if keys is not None else []))[:400] or "none known"


def lookup(name: str, value: Any, data: Any) -> Any:
    """The column of ``data`` (a DataFrame, a dict, an h5py group, …) that ``value`` names, when
    ``value`` is a str and ``data`` is given; else ``value`` itself."""
    if not isinstance(value, str):
        return value
    if data is None:
        raise TypeError(f"{name}: {value!r} names a column, but no data= was given to look it up in")
    try:
        return data[value]
    except (KeyError, IndexError, TypeError, ValueError):
        raise ValueError(f"{name}: data has no column {value!r} (its columns are {columns_of(data)})") from None


def position_columns(value: Any, data: Any) -> tuple[Any, Any]:
    """Positions given as column names (``["x", "y"]``, looked up in ``data``) stacked into one
    ``(n, d)`` array, in the first column's units (if it has any); anything else as it is. Returns
    the array-like and the positions' units."""
    from . import _units

    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        cols = [lookup("positions", v, data) for v in value]
        length = _units.units_of(cols[0])
        cols = [np.asarray(_units.in_units(f"positions[{v!r}]", c, length)) for v, c in zip(value, cols)]
        return np.column_stack(cols), length
    value = lookup("positions", value, data)
    return value, _units.units_of(value)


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
    names of a dict's fields, whether the input was a single `(n,)` array, each field's units
    (None without), and the vector fields: `(name, component fields, units)`, whose components
    given as arrays are appended after the caller's fields (`user` of them)."""

    __slots__ = ("arrays", "messages", "names", "single", "units", "vectors", "user")

    def __init__(self, value: Any, n: int, data: Any = None, vectors: Any = None, length: Any = None):
        from . import _units

        self.names: tuple[str, ...] | None = None
        self.single = False
        self.vectors: list[tuple[str, list[int], Any]] = []
        if value is None and vectors is not None:
            value = {}
        if isinstance(value, str) or (
            isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value)
        ):
            keys = [value] if isinstance(value, str) else list(value)
            value = {k: lookup("fields", k, data) for k in keys}
        if isinstance(value, Mapping):
            self.names = tuple(value.keys())
            for k in self.names:
                if not isinstance(k, str):
                    raise TypeError(f"fields: the keys of a dict of fields must be str, got {k!r}")
            self.messages = [f"fields[{k!r}]" for k in self.names]
            self.arrays = [per_particle(m, value[k], n) for m, k in zip(self.messages, self.names)]
            self.units = [_units.units_of(value[k]) for k in self.names]
        else:
            arr = real_array("fields", value)
            unit = _units.units_of(value)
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
            self.units = [unit] * len(self.arrays)
        self.user = len(self.arrays)
        if vectors is not None:
            self._vectors(vectors, n, data)

    def _vectors(self, vectors: Any, n: int, data: Any) -> None:
        """``vectors``: a dict of name to an ``(n, d)`` array-like, or to the names of its
        components (fields of a dict of fields, or columns of ``data``), in axis order."""
        from . import _units

        if not isinstance(vectors, Mapping):
            raise TypeError(
                "vectors: expected a dict of name to an (n, d) array or to the component names, e.g. "
                f"vectors={{'vel': v}} or vectors={{'vel': ('u', 'v')}}; got {type(vectors).__name__}"
            )
        for name, spec in vectors.items():
            if not isinstance(name, str):
                raise TypeError(f"vectors: the names of vectors must be str, got {name!r}")
            if isinstance(spec, (list, tuple)) and spec and all(isinstance(c, str) for c in spec):
                components, units = [], []
                for c in spec:
                    if self.names is not None and c in self.names:
                        j = self.names.index(c)
                        components.append(j)
                        units.append(self.units[j])
                        continue
                    column = lookup(f"vectors[{name!r}]", c, data)
                    components.append(self._append(f"vectors[{name!r}][{c!r}]", column, n))
                    units.append(_units.units_of(column))
                self.vectors.append((name, components, self._one_unit(name, units)))
                continue
            arr = real_array(f"vectors[{name!r}]", spec)
            if arr.ndim != 2 or arr.shape[0] != n:
                raise ValueError(
                    f"vectors[{name!r}]: expected shape ({n}, d), one row per particle and one column per "
                    f"axis, or the names of its components; got shape {np.shape(spec)}"
                )
            components = [self._append(f"vectors[{name!r}][:, {i}]", arr[:, i], n) for i in range(arr.shape[1])]
            self.vectors.append((name, components, _units.units_of(spec)))

    @staticmethod
    def _one_unit(name: str, units: list[Any]) -> Any:
        first = units[0]
        if any((u is None) != (first is None) or (u is not None and u != first) for u in units):
            raise ValueError(
                f"vectors[{name!r}]: the components have different units ({', '.join(str(u) for u in units)})"
            )
        return first

    def _append(self, message: str, value: Any, n: int) -> int:
        self.arrays.append(per_particle(message, value, n))
        self.messages.append(message)
        self.units.append(None)
        return len(self.arrays) - 1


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
