"""The result of an evaluation: values and derivatives as NumPy arrays, and per target a status.

Holds the arrays the native module returned (`values` of shape `(targets, fields, kept
derivatives)`, NaN wherever there is no number) and hands out views and small gathers of them:
`.value`, `.gradient`, `.hessian`, `.laplacian`, `["xy"]`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _ksph, _units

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


class _Units:
    """The units of an evaluation's inputs (None where they have none): per field, the
    positions' length, plain SPH's factor ``ΔΩ / L^d``, and per vector field."""

    __slots__ = ("fields", "length", "factor", "vectors")

    def __init__(self, fields: list[Any], length: Any = None, factor: Any = None, vectors: list[Any] | None = None):
        self.fields, self.length, self.factor, self.vectors = fields, length, factor, vectors or []

    def field(self, j: int | None) -> Any:
        """Field ``j``'s units; for all fields (``None``) their one unit (None if they differ)."""
        if j is not None:
            return self.fields[j] if j < len(self.fields) else None
        first = self.fields[0] if self.fields else None
        if any((u is None) != (first is None) or (u is not None and u != first) for u in self.fields):
            return None
        return first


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

    __slots__ = (
        "_raw", "_values", "_dim", "_names", "_single", "_field", "_index", "_derivs", "_units", "_user", "_adaptive",
    )

    def __init__(
        self,
        raw: dict[str, Any],
        dim: int,
        names: tuple[str, ...] | None,
        single: bool,
        derivs: str | None = None,
        field: int | None = None,
        *,
        units: _Units | None = None,
        user: int | None = None,
        adaptive: bool = False,
    ):
        self._raw = raw
        # The caller's fields; the components of vectors given as arrays come after them.
        self._user = raw["values"].shape[1] if user is None else user
        self._values: np.ndarray = raw["values"][:, : self._user]
        self._units = units if units is not None else _Units([None] * self._user)
        self._adaptive = adaptive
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
        return _units.attach(self._raw["scale"], self._units.length, None, 0)

    @property
    def h_used(self) -> np.ndarray:
        """With ``support="adaptive"``: the smoothing length each target's numbers, status, rcond
        and amplification come from (its own ``h``, or the grown one that made it ok), as
        ``ksph approx --support adaptive`` writes it in ``h_used``."""
        if not self._adaptive:
            raise AttributeError("h_used: only with Approximator(..., support='adaptive') (see .scale otherwise)")
        return self.scale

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
        return Evaluation(
            self._raw, self._dim, self._names, False, self._derivs, field=j, units=self._units, user=self._user,
            adaptive=self._adaptive,
        )

    def _missing(self, what: str) -> KeyError:
        kept = ", ".join(self._raw["derivatives"]) or "nothing"
        how = f"derivs={self._derivs!r}" if self._derivs is not None else "the order"
        return KeyError(f"{what} was not computed: {how} keeps {kept}")

    def _at(self, index: Any, degree: int) -> np.ndarray:
        """The values of derivative(s) ``index`` of order ``degree``, with their units if any."""
        v = self._values[:, :, index]
        if self._field is not None:
            v, unit = v[:, self._field], self._units.field(self._field)
        elif self._single:
            v, unit = v[:, 0], self._units.field(0)
        else:
            unit = self._units.field(None)
        return _units.attach(v, unit, self._units.length, degree, self._units.factor)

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
        return self._at(self._position("value"), 0)

    @property
    def gradient(self) -> np.ndarray:
        """``(∂f/∂x, ∂f/∂y, ∂f/∂z)[:d]`` along the last axis."""
        return self._at(np.array([self._position(a) for a in _AXES[: self._dim]]), 1)

    @property
    def hessian(self) -> np.ndarray:
        """The symmetric matrix of second derivatives, ``d × d`` in the last two axes."""
        d = self._dim
        idx = np.array([[self._position(_unit([a, b])) for b in range(d)] for a in range(d)])
        return self._at(idx, 2)

    @property
    def laplacian(self) -> np.ndarray:
        """``f_xx + f_yy + f_zz`` (summed in that order, as the library and ``ksph approx`` sum
        it). Asked for by ``derivs`` (``"laplacian"``), a Laplacian that overflows makes the
        target ``non_finite``; computed from all derivatives (``derivs=None``) the sum is formed
        here and may overflow to ``inf`` for fields near the float64 limit."""
        parts = self._pure_seconds()
        total = self._at(parts[0], 2)
        for i in parts[1:]:
            total = total + self._at(i, 2)
        return total

    def __getitem__(self, key: str) -> Any:
        """``result["xy"]``, ``result["f_x"]``, ``result["laplacian"]``, …; for a dict of
        fields, ``result["rho"]`` is that field's result."""
        if self._field is None and key in self.vectors:
            return self.vector(key)
        if self._names is not None and self._field is None:
            if key in self._names:
                return self.field(key)
            example = f", e.g. result[{self._names[0]!r}][{key!r}]" if self._names else ""
            raise KeyError(
                f"{key!r}: a result of named fields is indexed by field name first "
                f"(the fields are {self._names}, the vectors {self.vectors}){example}"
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
        return self._at(self._position(letters), len(letters))

    # -- vector fields ---------------------------------------------------------------------

    @property
    def vectors(self) -> tuple[str, ...]:
        """The names of the vector fields (``evaluate(..., vectors=...)``)."""
        return tuple(self._raw.get("vector_names", ()))

    def vector(self, name: str) -> VectorResult:
        """The operators of the vector field ``name`` that ``derivs`` asked for."""
        names = self.vectors
        if name not in names:
            raise KeyError(f"no vector named {name!r}; the vectors are {names}")
        v = names.index(name)
        unit = self._units.vectors[v] if v < len(self._units.vectors) else None
        return VectorResult(
            name, self._raw["vector_values"][:, v, :], tuple(self._raw["vector_columns"]), self._dim, unit,
            self._units.length, self._derivs,
        )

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


class VectorResult:
    """The operators of one vector field ``u`` at every target, as ``derivs`` asked for them
    (docs/method.md §11), each the library's sum of first derivatives of the components (the same
    bits as ``ksph approx --vector``), NaN at targets that are not ok:

    =================== ============================= =====================================
    attribute           shape                         what
    =================== ============================= =====================================
    ``divergence``      ``(t,)``                      ``Σ_i ∂u_i/∂x_i``
    ``curl``            ``(t,)`` in 2-D, ``(t, 3)``   ``∂u_y/∂x − ∂u_x/∂y``; ``∇ × u`` in 3-D
    ``gradient_tensor`` ``(t, d, d)``                 ``G[:, i, j] = ∂u_i/∂x_j``
    ``strain_rate``     ``(t, d, d)``                 ``(G_ij + G_ji)/2``, symmetric
    =================== ============================= =====================================
    """

    __slots__ = ("name", "_values", "_index", "_dim", "_unit", "_length", "_derivs")

    def __init__(self, name: str, values: np.ndarray, columns: tuple[str, ...], dim: int, unit: Any, length: Any,
                 derivs: str | None):
        self.name = name
        self._values = values
        self._index = {c: i for i, c in enumerate(columns)}
        self._dim, self._unit, self._length, self._derivs = dim, unit, length, derivs

    def _column(self, key: str, operator: str) -> np.ndarray:
        i = self._index.get(key)
        if i is None:
            kept = ", ".join(self._index) or "no vector operator"
            raise KeyError(f"{operator} of {self.name} was not computed: derivs={self._derivs!r} keeps {kept}")
        return self._values[:, i]

    def _shaped(self, arr: np.ndarray) -> Any:
        return _units.attach(arr, self._unit, self._length, 1)

    @property
    def divergence(self) -> Any:
        return self._shaped(self._column("divergence", "divergence"))

    @property
    def curl(self) -> Any:
        if self._dim == 2:
            return self._shaped(self._column("curl", "curl"))
        return self._shaped(np.stack([self._column(f"curl_{a}", "curl") for a in _AXES], axis=-1))

    @property
    def gradient_tensor(self) -> Any:
        d = self._dim
        cols = [[self._column(f"grad_{_AXES[i]}{_AXES[j]}", "gradient-tensor") for j in range(d)] for i in range(d)]
        return self._shaped(np.stack([np.stack(row, axis=-1) for row in cols], axis=-2))

    @property
    def strain_rate(self) -> Any:
        d = self._dim
        key = lambda i, j: f"strain_{_AXES[min(i, j)]}{_AXES[max(i, j)]}"  # noqa: E731
        cols = [[self._column(key(i, j), "strain-rate") for j in range(d)] for i in range(d)]
        return self._shaped(np.stack([np.stack(row, axis=-1) for row in cols], axis=-2))

    def __getitem__(self, key: str) -> Any:
        """One column by the name ``ksph approx`` gives it after the vector's name:
        ``"divergence"``, ``"curl"`` (2-D), ``"curl_x"``, ``"grad_xy"`` (``∂u_x/∂y``),
        ``"strain_xy"``; or an operator (``"gradient-tensor"``, ``"strain-rate"``)."""
        operators = {
            "divergence": "divergence", "curl": "curl", "vorticity": "curl", "gradient-tensor": "gradient_tensor",
            "gradient_tensor": "gradient_tensor", "strain-rate": "strain_rate", "strain_rate": "strain_rate",
        }
        if key in operators:
            return getattr(self, operators[key])
        return self._shaped(self._column(key, key))

    @property
    def columns(self) -> tuple[str, ...]:
        """The columns computed (``divergence``, ``curl``, ``grad_xy``, …)."""
        return tuple(self._index)

    def __repr__(self) -> str:
        return f"<ksph.VectorResult {self.name!r}: {', '.join(self._index)} at {len(self._values)} targets>"
