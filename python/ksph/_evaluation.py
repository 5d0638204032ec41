"""The result of an evaluation: values and derivatives as NumPy arrays, and per target a status.

Holds the arrays the native module returned (`values` of shape `(targets, fields, kept
derivatives)`, NaN wherever there is no number) and hands out views and small gathers of them:
`.value`, `.gradient`, `.hessian`, `.laplacian`, `["xy"]`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _ksph

#: The status names, indexed by the codes in `Evaluation.status` (0 is "ok").
STATUS_NAMES: tuple[str, ...] = tuple(_ksph.STATUS_NAMES)

_AXES = "xyz"


def canonical(name: str) -> str:
    """A derivative's canonical name: `value`, or its letters in x, y, z order (`yx` → `xy`,
    `f_xy` → `xy`); `gradient`, `hessian` and `laplacian` stay as they are."""
    if not isinstance(name, str):
        raise TypeError(f"a derivative is named by a str such as 'x', 'xy' or 'laplacian', got {name!r}")
    key = name.strip()
    if key in ("value", "f", "f_"):
        return "value"
    if key in ("gradient", "hessian", "laplacian"):
        return key
    letters = key[2:] if key.startswith("f_") else key
    if not letters or any(c not in _AXES for c in letters):
        raise KeyError(
            f"{name!r} is not a derivative name: use value, gradient, hessian, laplacian, or letters "
            "among x, y, z such as x, xy, xxz (also f_x, f_xy)"
        )
    return "".join(a * letters.count(a) for a in _AXES)


def _unit(axes: list[int]) -> str:
    return "".join(_AXES[a] for a in sorted(axes))


class Evaluation:
    """Values and derivatives of one or more fields at many targets.

    Array shapes, with ``t`` targets, ``d`` dimensions and ``m`` fields:

    ============== ===================== =================================================
    attribute      one ``(n,)`` field    ``(n, m)`` array or dict of ``m`` fields
    ============== ===================== =================================================
    ``value``      ``(t,)``              ``(t, m)``
    ``gradient``   ``(t, d)``            ``(t, m, d)``
    ``hessian``    ``(t, d, d)``         ``(t, m, d, d)`` (symmetric)
    ``laplacian``  ``(t,)``              ``(t, m)``
    ``["xy"]``     ``(t,)``              ``(t, m)``
    ============== ===================== =================================================

    A result of a dict of fields is indexed by field name first: ``result["rho"]`` is that
    field's result (``result["rho"].gradient``, ``result["rho"]["xy"]``); ``result.field(j)``
    does the same by position for any result.

    **Failed targets.** A target that is not ok (``status`` other than 0: too few neighbours,
    an ill-conditioned system, a non-finite result) has NaN in every float array of every field,
    and ``ok`` is False there: a failed target never carries a number that looks valid. With
    ``fallback="lower-order"`` a target solved at a lower order is ok, and the derivatives above
    its ``order_used`` are NaN.

    Per-target arrays (shape ``(t,)``): ``status`` (``uint8`` codes, names in ``STATUS_NAMES``
    and ``status_names``), ``ok``, ``rcond`` (the reciprocal condition number ``1/κ₁(Â)`` of
    the target's scaled system; 0 where none was formed; NaN at the ok targets of plain SPH,
    which solves no system), ``amplification`` (the indicator ``Λ̂`` of the target's stencil,
    on by default for the corrected method; NaN with ``amplification=False`` and where no
    weights exist), ``fit_ratio``, ``order_used``,
    ``neighbors`` (particles the kernel saw) and ``scale`` (the scaling length ``H``).

    A derivative that was not computed (not kept by ``derivs``, or above the order) raises
    ``KeyError`` naming what was kept.
    """

    __slots__ = ("_raw", "_values", "_dim", "_names", "_single", "_field", "_index", "_derivs")

    def __init__(
        self,
        raw: dict[str, Any],
        dim: int,
        names: tuple[str, ...] | None,
        single: bool,
        derivs: str | None = None,
        field: int | None = None,
    ):
        self._raw = raw
        self._values: np.ndarray = raw["values"]
        self._dim = dim
        self._names = names
        self._single = single
        self._field = field
        self._derivs = derivs
        self._index = {name: i for i, name in enumerate(raw["derivatives"])}

    # -- per target ------------------------------------------------------------------------

    def __len__(self) -> int:
        return self._values.shape[0]

    @property
    def status(self) -> np.ndarray:
        """Status code per target (``uint8``; ``STATUS_NAMES[code]`` is its name, 0 is ok)."""
        return self._raw["status"]

    @property
    def status_names(self) -> np.ndarray:
        """Status name per target (``"ok"``, ``"too_few_neighbors"``, ``"ill_conditioned"``,
        ``"unstable_stencil"``, ``"non_finite"``)."""
        return np.asarray(STATUS_NAMES)[self._raw["status"]]

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the targets that have numbers."""
        return self._raw["status"] == 0

    @property
    def rcond(self) -> np.ndarray:
        """``1/κ₁(Â)`` per target (0 where no system was formed; NaN at plain SPH's ok targets)."""
        return self._raw["rcond"]

    @property
    def amplification(self) -> np.ndarray:
        """The amplification indicator ``Λ̂ = max_α H^{|α|} Σ_j |φ_αj|`` per target
        (docs/method.md §10): how much the stencil can amplify errors in the data. On by default for the
        corrected method; NaN with ``amplification=False``, for plain SPH unless asked, and where
        no weights exist; a target above ``lambda_max`` is ``unstable_stencil`` (not ok, NaN derivatives)
        and keeps its ``Λ̂`` here."""
        return self._raw["amplification"]

    @property
    def fit_ratio(self) -> np.ndarray:
        """The fit ratio per target (docs/method.md §12): the kernel-weighted RMS residual of the
        order-k fit at the neighbours over that of the order-(k−1) fit, the largest over the
        fields; below 1 where the higher order fits its own data better. NaN at order 0, for
        plain SPH and where the system was not solved."""
        return self._raw["fit_ratio"]

    @property
    def error_estimate(self) -> np.ndarray:
        """The error estimate of every derivative, laid out like the values (``(t, fields,
        derivatives)``, or ``(t, derivatives)`` for one field; ``derivatives`` order), in each
        derivative's units (docs/method.md §12): below the top order k, ``|D^α f_k − D^α
        f_{k−1}|`` on the same neighbours; at order k, ``Λ̂_α max_j |r_j| / H^{|α|}``. NaN where the
        target is not ok, at order k without the amplification indicator, and below the top
        order at order 0."""
        e = self._raw["error_estimate"]
        if self._field is not None:
            return e[:, self._field]
        if self._single:
            return e[:, 0]
        return e

    @property
    def order_used(self) -> np.ndarray:
        """The order each target was solved at (below ``order`` only with the fallback)."""
        return self._raw["order_used"]

    @property
    def neighbors(self) -> np.ndarray:
        """How many particles each target's kernel saw."""
        return self._raw["neighbors"]

    @property
    def scale(self) -> np.ndarray:
        """The scaling length ``H`` of each target's system (its ``h`` for fixed or adaptive
        smoothing, the mean ``h_j`` of its neighbours for per-particle smoothing lengths)."""
        return self._raw["scale"]

    def status_counts(self) -> dict[str, int]:
        """How many targets ended with each status."""
        counts = np.bincount(self._raw["status"], minlength=len(STATUS_NAMES))
        return {name: int(c) for name, c in zip(STATUS_NAMES, counts)}

    # -- fields ----------------------------------------------------------------------------

    @property
    def derivatives(self) -> tuple[str, ...]:
        """The derivatives computed, in docs/method.md §6 order (``value``, ``x``, ``y``, ``xx``, …)."""
        return tuple(self._raw["derivatives"])

    @property
    def fields(self) -> tuple[str, ...] | None:
        """The field names of a dict of fields (``None`` for arrays)."""
        return self._names

    @property
    def n_fields(self) -> int:
        return 1 if self._field is not None else self._values.shape[1]

    def field(self, key: int | str) -> Evaluation:
        """The result of one field, by position or (for a dict of fields) by name."""
        if self._field is not None:
            raise KeyError("this is already the result of one field")
        if isinstance(key, str):
            if self._names is None or key not in self._names:
                raise KeyError(f"no field named {key!r}; the fields are {self._names}")
            j = self._names.index(key)
        else:
            j = int(key)
            if not -self._values.shape[1] <= j < self._values.shape[1]:
                raise IndexError(f"field {key} is out of range: there are {self._values.shape[1]} fields")
            j %= self._values.shape[1]
        return Evaluation(self._raw, self._dim, self._names, False, self._derivs, field=j)

    def _missing(self, what: str) -> KeyError:
        kept = ", ".join(self._raw["derivatives"]) or "nothing"
        how = f"derivs={self._derivs!r}" if self._derivs is not None else "the order"
        return KeyError(f"{what} was not computed: {how} keeps {kept}")

    def _at(self, index: Any) -> np.ndarray:
        v = self._values[:, :, index]
        if self._field is not None:
            return v[:, self._field]
        if self._single:
            return v[:, 0]
        return v

    def _position(self, letters: str) -> int:
        i = self._index.get(letters or "value")
        if i is None:
            raise self._missing(letters or "value")
        return i

    def _pure_seconds(self) -> list[int]:
        return [self._position(a + a) for a in _AXES[: self._dim]]

    @property
    def value(self) -> np.ndarray:
        """The field's value at every target."""
        return self._at(self._position("value"))

    @property
    def gradient(self) -> np.ndarray:
        """``(∂f/∂x, ∂f/∂y, ∂f/∂z)[:d]`` along the last axis."""
        return self._at(np.array([self._position(a) for a in _AXES[: self._dim]]))

    @property
    def hessian(self) -> np.ndarray:
        """The symmetric matrix of second derivatives, ``d × d`` in the last two axes."""
        d = self._dim
        idx = np.array([[self._position(_unit([a, b])) for b in range(d)] for a in range(d)])
        return self._at(idx)

    @property
    def laplacian(self) -> np.ndarray:
        """``f_xx + f_yy + f_zz`` (summed in that order, as the library and ``ksph approx`` sum
        it). Asked for by ``derivs`` (``"laplacian"``), a Laplacian that overflows makes the
        target ``non_finite``; computed from all derivatives (``derivs=None``) the sum is formed
        here and may overflow to ``inf`` for fields near the float64 limit."""
        parts = self._pure_seconds()
        total = self._at(parts[0])
        for i in parts[1:]:
            total = total + self._at(i)
        return total

    def __getitem__(self, key: str) -> Any:
        """``result["xy"]``, ``result["f_x"]``, ``result["laplacian"]``, …; for a dict of
        fields, ``result["rho"]`` is that field's result."""
        if self._names is not None and self._field is None:
            if key in self._names:
                return self.field(key)
            raise KeyError(
                f"{key!r}: a result of named fields is indexed by field name first "
                f"(the fields are {self._names}), e.g. result[{self._names[0]!r}][{key!r}]"
            )
        name = canonical(key)
        if name == "gradient":
            return self.gradient
        if name == "hessian":
            return self.hessian
        if name == "laplacian":
            return self.laplacian
        letters = "" if name == "value" else name
        if len(letters) > 0 and any(_AXES.index(c) >= self._dim for c in letters):
            raise KeyError(f"{key!r} names an axis that {self._dim}-D particles do not have")
        return self._at(self._position(letters))

    def __repr__(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in self.status_counts().items() if n or s == "ok")
        fields = (
            f"field {self._names[self._field] if self._names else self._field}"
            if self._field is not None
            else (f"fields {list(self._names)}" if self._names else f"{self._values.shape[1]} field(s)")
        )
        return (
            f"<ksph.Evaluation: {len(self)} targets, {fields}, derivatives "
            f"{', '.join(self.derivatives)}; {counts}>"
        )
