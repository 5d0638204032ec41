"""Units through unyt, when the inputs carry them (swiftsimio returns unyt arrays): the numbers go
to the library as plain float64, the lengths in the positions' units, and the results come back
as unyt arrays with the units of the field over the length to the derivative's order (a gradient
of km/s over Mpc positions is km/s/Mpc). unyt is optional: without it, or for inputs without
units, nothing changes (``units_of`` is ``None`` and every result is a plain ndarray)."""

from __future__ import annotations

from typing import Any

import numpy as np


def _unyt() -> Any:
    try:
        import unyt
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    return unyt


def units_of(value: Any) -> Any:
    """The unyt units of ``value``, or None (a plain array, or unyt not installed)."""
    if getattr(value, "units", None) is None:
        return None
    unyt = _unyt()
    if unyt is None or not isinstance(value, unyt.unyt_array):
        return None
    return value.units


def in_units(name: str, value: Any, length: Any) -> Any:
    """``value`` as plain numbers in the units ``length`` (the positions'), if both carry units;
    its plain numbers if only it has units; else ``value`` unchanged."""
    units = units_of(value)
    if units is None:
        return value
    if length is None:
        return np.asarray(value)
    try:
        return np.asarray(value.to(length))
    except Exception as e:  # unyt's UnitConversionError and friends
        raise ValueError(f"{name}: its units {units} cannot be converted to the positions' units {length} ({e})") from None


def common(name: str, values: list[Any]) -> Any:
    """The one unit of several arrays (components of one vector), or None if none has units;
    a ValueError if they differ."""
    units = [units_of(v) for v in values]
    first = units[0]
    for u in units[1:]:
        if (u is None) != (first is None) or (u is not None and u != first):
            raise ValueError(f"{name}: the components have different units ({', '.join(str(u) for u in units)})")
    return first


def attach(values: np.ndarray, field: Any, length: Any, degree: int, factor: Any = None) -> Any:
    """``values`` as a unyt array of ``field / length**degree`` (times ``factor``), or the plain
    array when nothing has units."""
    if field is None and length is None and factor is None:
        return values
    unyt = _unyt()
    if unyt is None:  # pragma: no cover - units come only from unyt arrays
        return values
    u = unyt.dimensionless if field is None else field
    if length is not None and degree:
        u = u / length**degree
    if factor is not None:
        u = u * factor
    return unyt.unyt_array(values, u)
