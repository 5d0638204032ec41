"""`Approximator`, `Stencils` and the module-level `stencils` and `audit`: the arguments are checked
and converted here (`_inputs`), the work is done by the native module with the GIL released."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from . import _inputs, _ksph
from ._evaluation import STATUS_NAMES, Evaluation, _Units

KERNELS: tuple[str, ...] = tuple(_ksph.KERNELS)
#: The codes whose smoothing-length conventions ``convention=`` names (``ksph.conventions``).
CONVENTIONS: tuple[str, ...] = tuple(_ksph.CONVENTIONS)
_AXES = "xyz"
_SMOOTHNESS = dict(zip(_ksph.KERNELS, _ksph.KERNEL_SMOOTHNESS))


class KsphAdviceWarning(UserWarning):
    """The smoothing length is below the advised ``h/Δx`` for the kernel and order
    (docs/stability.md, "Recommended h/Δx"): many targets may be flagged or inaccurate. The
    message gives the ``h/Δx`` found, the advised value and the advised ``h``."""


def _kernel(name: Any) -> str:
    if not isinstance(name, str):
        raise TypeError(f"kernel: expected a kernel name (str), one of {', '.join(KERNELS)}; got {name!r}")
    # `wendland_c2` and `Wendland-C2` mean `wendland-c2`; an unknown name gets the library's message.
    return name.strip().lower().replace("_", "-")


def _refine(refine: Any) -> str:
    """``refine=``: False/None, True (or ``"system"``: the residual of the assembled system in
    twice the working precision), ``"data"`` (against the data), ``"fma"``."""
    if refine is None or refine is False or (isinstance(refine, np.bool_) and not refine):
        return "none"
    if refine is True or (isinstance(refine, np.bool_) and refine):
        return "system"
    if isinstance(refine, str):
        mode = {"compensated": "system"}.get(refine.strip().lower(), refine.strip().lower())
        if mode in ("none", "system", "data", "fma"):
            return mode
        raise ValueError(f"refine: {refine!r} is none of False, True (or 'system'), 'data', 'fma'")
    raise TypeError(f"refine: expected True, False or 'system', 'data', 'fma'; got {refine!r}")


def _support(support: Any) -> tuple[float, float] | None:
    """``support=``: ``"fixed"`` (None), ``"adaptive"`` (the library's growth and limit) or a dict
    with ``growth`` and ``max_factor``."""
    if support is None or support == "fixed":
        return None
    growth, max_factor = _ksph.ADAPTIVE_SUPPORT
    if support == "adaptive":
        return (growth, max_factor)
    if isinstance(support, dict):
        unknown = set(support) - {"growth", "max_factor"}
        if unknown:
            raise ValueError(f"support: unknown keys {sorted(unknown)}; give growth and/or max_factor")
        return (
            _inputs.real("support", support.get("growth", growth)),
            _inputs.real("support", support.get("max_factor", max_factor)),
        )
    raise ValueError(f"support: {support!r} is neither 'fixed' nor 'adaptive' (nor a dict of growth, max_factor)")


def _box(box: Any, periodic: Any, dim: int, length: Any) -> tuple[Any, Any, Any]:
    """``box=(lo, hi)`` (each a number or ``d`` numbers, in the positions' units) and
    ``periodic=`` (True: every axis; axis names ``"x"``, ``("x", "z")``; or ``d`` booleans) as the
    native module's corners and periodic axes."""
    from . import _units

    if box is None:
        if periodic is not None and periodic is not False:
            raise ValueError("periodic: the periodic axes need the box: give box=(lo, hi) too")
        return None, None, None
    try:
        lo, hi = box
    except (TypeError, ValueError):
        raise ValueError(f"box: expected (lo, hi), the lower and upper corners; got {box!r}") from None
    corners = []
    for which, c in (("lower", lo), ("upper", hi)):
        c = np.asarray(_units.in_units("box", c, length), dtype=np.float64)
        if c.ndim == 0:
            c = np.full(dim, float(c))
        if c.shape != (dim,):
            raise ValueError(f"box: the {which} corner has shape {c.shape}, but the particles are {dim}-D")
        corners.append([float(v) for v in c])
    if periodic is None or periodic is True:
        axes = [True] * dim
    elif periodic is False:
        raise ValueError("periodic: False with box=: leave the box out for an open domain, or name the periodic axes")
    elif isinstance(periodic, str) or all(isinstance(a, str) for a in periodic):
        names = [a.strip() for a in (periodic.replace(",", " ").split() if isinstance(periodic, str) else periodic)]
        for a in names:
            if a not in _AXES[:dim]:
                raise ValueError(f"periodic: unknown axis {a!r} for {dim}-D particles (axes {', '.join(_AXES[:dim])})")
        axes = [a in names for a in _AXES[:dim]]
    else:
        axes = [bool(a) for a in periodic]
    return corners[0], corners[1], axes


class Approximator:
    """Fields and all their derivatives up to order ``k`` on scattered particles (corrected SPH).

    ``Approximator(positions, volumes=None, *, kernel="gaussian", order=2, h=None,
    neighbors=None, smoothing_lengths=None, method="corrected", rcond_min=None, refine=False,
    fallback=None, amplification=None, lambda_max=None, threads=None, masses=None,
    densities=None, convention=None, box=None, periodic=None, support="fixed", fast_gauss=None,
    data=None)``

    Every array argument may be any array-like (anything ``np.asarray`` reads: lists, pandas
    columns, h5py datasets) or, with ``data=``, the name of one of its columns (``positions``: a
    list of names, one per axis). unyt arrays keep their units: lengths (``h``,
    ``smoothing_lengths``, ``targets``, ``box``) are converted to the positions' units, and the
    results carry the field's units over the length to the derivative's order.

    Parameters
    ----------
    positions : array_like, shape (n, d) with d = 1, 2 or 3 (or (n,) in 1-D)
        Particle coordinates.
    volumes : array_like, shape (n,), optional
        Particle volumes ``ΔΩ_j > 0`` (mass / density). Default 1 each; the corrected method does
        not depend on a common factor of the volumes, plain SPH does.
    kernel : str
        ``gaussian``, ``cubic-spline``, ``quintic-spline``, ``wendland-c2``, ``wendland-c4`` or
        ``wendland-c6`` (``ksph.KERNELS``; underscores are accepted for hyphens).
    order : int
        The highest derivative order ``k``: polynomials of degree ≤ k are reproduced exactly
        (to rounding). It must not exceed the kernel's smoothness (2 for the cubic spline and
        Wendland C2, 4 for the quintic spline and Wendland C4, 6 for Wendland C6; any for the
        Gaussian).
    h : float
        One smoothing length for every particle and target ...
    neighbors : int
        ... or a per-target smoothing length that takes the ``neighbors`` nearest particles ...
    smoothing_lengths : array_like, shape (n,)
        ... or each particle's own ``h_j``. Give exactly one of the three.
    method : str
        ``"corrected"`` (default) or ``"plain"`` (the uncorrected SPH sums, for comparison).
    rcond_min : float, optional
        Targets whose ``1/κ₁(Â)`` is below this are ``ill_conditioned`` (default
        ``ksph.DEFAULT_RCOND_MIN``, 1e-12).
    refine : bool or str
        ``True`` (or ``"system"``): one step of iterative refinement per solve, the residual of
        the assembled system in twice the working precision; ``"data"``: refinement against the
        data (the residual of the fit at the neighbours, projected like the data, repeated while
        it shrinks); ``"fma"``: one step with the residual in float64.
    fallback : None or "lower-order"
        Retry ``ill_conditioned`` and ``too_few_neighbors`` targets at orders ``k-1, …, 0``.
    amplification : bool, optional
        Compute the amplification indicator ``Λ̂ = max_α H^{|α|} Σ_j |φ_αj|`` of every target's
        stencil (``Evaluation.amplification``) and mark targets above ``lambda_max`` as
        ``unstable_stencil``. On by default for the corrected method (``None``: the library's
        default); ``False`` turns it off (and the top-order ``error_estimate`` with it).
    lambda_max : float, optional
        The threshold for ``Λ̂`` (default ``10^(m+1)`` for a highest kept order ``m``); giving it
        turns ``amplification`` on.
    threads : int, optional
        Run on a pool of this many threads (default: every core, or ``RAYON_NUM_THREADS``). The
        pool of each size is started once per process and shared.
    masses, densities : array_like, shape (n,), optional
        Instead of ``volumes``: the volumes are ``masses / densities`` (``ksph::conventions``,
        as the command line reads snapshots); every mass and density must be finite and > 0.
    convention : str, optional
        How ``smoothing_lengths`` were stored: ``"swift"`` (twice the kernel's standard
        deviation), ``"gadget"`` (the support radius), ``"pysph"`` or ``"ksph"`` (ksph's ``h``);
        converted to ksph's ``h`` for the kernel (``ksph.h_factor``, docs/formats.md).
    box : (lo, hi), optional
        A periodic box, its lower and upper corners (a number or ``d`` numbers each): searches
        wrap around it and offsets are nearest images. Particles must lie in it; targets may lie
        anywhere. The support must be at most half the box along every periodic axis.
    periodic : True, axis names or d booleans, optional
        The periodic axes of ``box`` (default every axis; ``"x"`` for a channel along x).
    support : "fixed", "adaptive" or dict
        ``"adaptive"``: a target that is ``too_few_neighbors``, ``ill_conditioned`` or
        ``unstable_stencil`` is solved again with ``h`` grown by 1.25 per step up to twice its
        own, and keeps the first that is ok (``Evaluation.h_used``); a dict ``{"growth": g,
        "max_factor": f}`` sets the steps. With ``h`` or ``neighbors``.
    fast_gauss : float, optional
        Form the moments with the fast Gauss transform at this tolerance in (0, 1) (kernel
        ``gaussian-uncut``, one ``h``, order ≤ 4; docs/fast-gauss.md).
    data : DataFrame, dict or h5py group, optional
        Where names given for arrays are looked up (also for ``evaluate``'s fields and vectors).

    Every argument is checked here: a wrong shape, dtype, NaN or inf, a volume ≤ 0, an unknown
    kernel or an order above its smoothness raises ``ValueError`` or ``TypeError`` naming the
    argument and the first bad row.

    Arrays are read in place when they are C-contiguous float64; any other array (another dtype,
    a strided view, a list) is converted once. Do not modify them from another thread during a
    call: the GIL is released while the library works.

    Example
    -------
    >>> import numpy as np, ksph
    >>> rng = np.random.default_rng(0)
    >>> x = rng.random((2000, 2))
    >>> f = 1 + 2 * x[:, 0] + 3 * x[:, 1] ** 2
    >>> approx = ksph.Approximator(x, np.full(2000, 1 / 2000), kernel="wendland-c4", order=2, h=0.06)
    >>> r = approx.evaluate(f, targets=[[0.5, 0.5]])
    >>> bool(r.ok[0]), round(float(r.gradient[0, 1]), 9), round(float(r.laplacian[0]), 7)
    (True, 3.0, 6.0)
    """

    def __init__(
        self,
        positions: Any,
        volumes: Any = None,
        *,
        kernel: str = "gaussian",
        order: int = 2,
        h: float | None = None,
        neighbors: int | None = None,
        smoothing_lengths: Any = None,
        method: str = "corrected",
        rcond_min: float | None = None,
        refine: bool | str = False,
        fallback: str | None = None,
        amplification: bool | None = None,
        lambda_max: float | None = None,
        threads: int | None = None,
        masses: Any = None,
        densities: Any = None,
        convention: str | None = None,
        box: Any = None,
        periodic: Any = None,
        support: Any = "fixed",
        fast_gauss: float | None = None,
        data: Any = None,
    ):
        from . import _units

        raw_positions, length = _inputs.position_columns(positions, data)
        pos = _inputs.positions(raw_positions)
        n, dim = pos.shape
        self._length = length
        volumes = _inputs.lookup("volumes", volumes, data)
        vol = None if volumes is None else _inputs.per_particle("volumes", volumes, n)
        # The units of ΔΩ: plain SPH's sums carry them (ΔΩ / L^d), the corrected method's do not.
        self._volume_units = _units.units_of(volumes)
        masses = _inputs.lookup("masses", masses, data)
        densities = _inputs.lookup("densities", densities, data)
        if (masses is None) != (densities is None):
            given, missing = ("masses", "densities") if densities is None else ("densities", "masses")
            raise ValueError(f"{given}, {missing}: the volumes are masses / densities: give both (or volumes=)")
        if masses is not None and vol is not None:
            raise ValueError("volumes, masses, densities: give volumes= or masses= and densities=, not both")
        m = rho = None
        if masses is not None:
            if np.ndim(masses) == 0:
                masses = np.full(n, _inputs.real("masses", float(np.asarray(masses))))
            m = _inputs.per_particle("masses", masses, n)
            rho = _inputs.per_particle("densities", densities, n)
            mu, ru = _units.units_of(masses), _units.units_of(densities)
            if mu is not None or ru is not None:
                self._volume_units = (mu if mu is not None else 1) / (ru if ru is not None else 1)
        smoothing_lengths = _inputs.lookup("smoothing_lengths", smoothing_lengths, data)
        hs = None
        if smoothing_lengths is not None:
            smoothing_lengths = _units.in_units("smoothing_lengths", smoothing_lengths, length)
            hs = _inputs.per_particle("smoothing_lengths", smoothing_lengths, n)
        given = [name for name, v in (("h", h), ("neighbors", neighbors), ("smoothing_lengths", hs)) if v is not None]
        if len(given) != 1:
            raise ValueError(
                "h, neighbors, smoothing_lengths: give exactly one of them "
                f"({'none was given' if not given else ', '.join(given) + ' were given'})"
            )
        if convention is not None:
            if not isinstance(convention, str):
                raise TypeError(f"convention: expected a code's name ({', '.join(CONVENTIONS)}), got {convention!r}")
            if hs is None:
                raise ValueError("convention: it says how smoothing_lengths= were stored, and none were given")
        if h is not None:
            h = _units.in_units("h", h, length)
            if isinstance(h, np.ndarray) and h.ndim == 0:
                h = float(h)
        h_value = None if h is None else _inputs.real("h", h)
        n_value = None if neighbors is None else _inputs.integer("neighbors", neighbors, 1)
        order = _inputs.integer("order", order, 0)
        if method not in ("corrected", "plain"):
            raise ValueError(f"method: {method!r} is neither 'corrected' nor 'plain'")
        refine_mode = _refine(refine)
        if fallback not in (None, "none", "lower-order", "lower_order"):
            raise ValueError(f"fallback: {fallback!r} is neither None nor 'lower-order'")
        lower = fallback in ("lower-order", "lower_order")
        plain = method == "plain"
        adaptive = _support(support)
        if plain and (refine_mode != "none" or lower or adaptive is not None):
            raise ValueError(
                "method='plain' has no system to refine, to solve at a lower order or to grow: drop "
                "refine/fallback/support"
            )
        rmin = None if rcond_min is None else _inputs.real("rcond_min", rcond_min)
        if amplification is not None and not isinstance(amplification, (bool, np.bool_)):
            raise TypeError(f"amplification: expected None, True or False, got {amplification!r}")
        lmax = None if lambda_max is None else _inputs.real("lambda_max", lambda_max)
        if plain and (amplification or lmax is not None):
            raise ValueError("method='plain' has no corrected stencil to judge: drop amplification/lambda_max")
        nthreads = None if threads is None else _inputs.integer("threads", threads, 1)
        lo, hi, axes = _box(box, periodic, dim, length)
        tol = None if fast_gauss is None else _inputs.real("fast_gauss", fast_gauss)
        self._native = _ksph.Approximator(
            pos, vol, hs, _kernel(kernel), order, h_value, n_value, plain, rmin, refine_mode, lower, nthreads,
            None if amplification is None else bool(amplification), lmax, m, rho, convention, lo, hi, axes, adaptive, tol,
        )
        self._method = method
        self._fallback = "lower-order" if lower else None
        self._adaptive = adaptive is not None
        self._data = data
        advice = self._native.advice
        if advice is not None:
            warnings.warn(advice, KsphAdviceWarning, stacklevel=2)

    @property
    def dim(self) -> int:
        """The particles' dimension."""
        return self._native.dim

    @property
    def n_particles(self) -> int:
        return self._native.n_particles

    @property
    def kernel(self) -> str:
        return self._native.kernel

    @property
    def order(self) -> int:
        return self._native.order

    @property
    def method(self) -> str:
        return self._method

    @property
    def threads(self) -> int | None:
        """The size of the pinned thread pool (``None``: the global pool)."""
        return self._native.threads_count

    def derivatives(self, derivs: Any = None) -> tuple[str, ...]:
        """The derivatives an evaluation with ``derivs`` computes (all up to the order for None)."""
        return tuple(self._native.derivatives(_inputs.derivs(derivs)))

    def uses_generated_code(self, derivs: Any = None) -> bool:
        """Whether the (dimension, order) pair runs on generated code (else the slower reference path)."""
        return self._native.uses_generated_code(_inputs.derivs(derivs))

    def evaluate(
        self, fields: Any = None, targets: Any = None, derivs: Any = None, *, vectors: Any = None, data: Any = None
    ) -> Evaluation:
        """Every kept derivative of ``fields`` at ``targets``.

        Parameters
        ----------
        fields : array_like (n,) or (n, m), dict of str to (n,) arrays, or column names
            Values at the particles: one field, ``m`` fields (columns), named fields, or the
            names of columns of ``data`` (``"rho"``, ``["u", "v"]``: named fields).
        targets : array_like (t, d), optional
            Where to evaluate (default: at the particles).
        derivs : str or list of str, optional
            Only these derivatives: ``value`` (or ``f``), ``gradient``, ``hessian``,
            ``laplacian``, or letters such as ``x``, ``xy``, ``xxz``; e.g. ``"gradient,laplacian"``
            or ``["x", "laplacian"]``. Only the rows of each system they need are solved (at the
            approximator's order, which must be at least the highest one asked for). For the
            ``vectors``: ``divergence``, ``curl`` (or ``vorticity``), ``gradient-tensor``,
            ``strain-rate``.
        vectors : dict, optional
            Vector fields, by name: an ``(n, d)`` array (one column per axis) or the names of
            their components (fields of a dict of fields, or columns of ``data``), in axis order.
            ``result.vector(name)`` (or ``result[name]``) has their operators.
        data : DataFrame, dict, h5py group, optional
            Where column names are looked up (default: the approximator's ``data``).

        Returns
        -------
        Evaluation
            ``.value``, ``.gradient``, ``.hessian``, ``.laplacian``, ``["xy"]``; ``.status``,
            ``.ok``, ``.rcond``, ``.order_used``. Failed targets have NaN and ``ok == False``.
        """
        from . import _units

        if fields is None and vectors is None:
            raise ValueError("fields: give the fields (or vectors=) to evaluate")
        data = self._data if data is None else data
        fs = _inputs.Fields(fields, self.n_particles, data, vectors)
        tg = _inputs.targets(_units.in_units("targets", targets, self._length), self.dim)
        d = _inputs.derivs(derivs)
        raw = self._native.evaluate(fs.arrays, fs.messages, tg, d, [(name, c) for name, c, _ in fs.vectors])
        plain_factor = None
        if self._method == "plain" and self._volume_units is not None:
            plain_factor = self._volume_units / (self._length**self.dim if self._length is not None else 1)
        units = _Units(fs.units[: fs.user], self._length, plain_factor, [u for _, _, u in fs.vectors])
        return Evaluation(raw, self.dim, fs.names, fs.single, d, units=units, user=fs.user, adaptive=self._adaptive)

    def stencils(self, targets: Any = None, derivs: Any = None) -> Stencils:
        """Stencil weights at ``targets`` (default: the particles): factor each target's system
        once, then ``.apply`` them to any number of fields or export them with ``.to_scipy``."""
        tg = _inputs.targets(targets, self.dim)
        d = _inputs.derivs(derivs)
        return Stencils(self._native.stencils(tg, d), d)

    def audit(self, targets: Any = None, degree: int | None = None, constant: float | None = None) -> dict[str, Any]:
        """The reproduction audit at ``targets`` (default: the particles): does this layout,
        kernel, smoothing and order reproduce every monomial of degree ≤ ``degree`` (default the
        order) to ``C ε κ₁(Â)`` (docs/method.md §3; ``C = n + 4M`` unless ``constant`` is given)?

        Returns a dict: ``verdict`` (``passed``, ``passed_partly``, ``failed``,
        ``nothing_checked``), ``passed``, ``max_scaled_error``, ``max_observed_constant``,
        ``status_counts``, ``per_monomial`` (a list with each monomial's largest scaled error per
        derivative) and ``targets`` (per-target arrays: ``position``, ``status``, ``rcond``,
        ``neighbors``, ``scale``, ``max_scaled_error``, ``tolerance``, ``failed``, ``moments`` of
        the uncorrected kernel).
        """
        tg = _inputs.targets(targets, self.dim)
        deg = None if degree is None else _inputs.integer("degree", degree, 0)
        c = None if constant is None else _inputs.finite_real("constant", constant)
        return self._native.audit(tg, deg, c)

    def __repr__(self) -> str:
        return (
            f"<ksph.Approximator: {self.n_particles} particles in {self.dim}-D, {self.kernel} kernel, "
            f"order {self.order}, {self._method}>"
        )


class Stencils:
    """Stencil weights ``φ_{αj}`` per target (docs/method.md §5): ``D^α f(x_t) ≈ Σ_j φ_{αj} f_j``.

    ``.apply(fields)`` gives the same kind of result as ``Approximator.evaluate`` for any number
    of fields; ``.to_scipy("laplacian")`` (or ``"x"``, ``"xy"``, …) the operator as a
    ``scipy.sparse.csr_matrix`` with one row per target and one column per particle, for PDE
    solves. ``.status``, ``.ok``, ``.rcond``: per target, as in ``Evaluation``.
    """

    def __init__(self, native: Any, derivs: str | None):
        self._native = native
        self._derivs = derivs
        self._outcomes: dict[str, np.ndarray] | None = None

    def _outcome(self, key: str) -> np.ndarray:
        if self._outcomes is None:
            self._outcomes = self._native.outcomes()
        return self._outcomes[key]

    def __len__(self) -> int:
        return len(self._native)

    @property
    def dim(self) -> int:
        return self._native.dim

    @property
    def n_particles(self) -> int:
        return self._native.n_particles

    @property
    def derivatives(self) -> tuple[str, ...]:
        """The derivatives the stencils compute (rows of each stencil)."""
        return tuple(self._native.derivatives)

    @property
    def stored_weights(self) -> int:
        return self._native.stored_weights

    @property
    def status(self) -> np.ndarray:
        return self._outcome("status")

    @property
    def status_names(self) -> np.ndarray:
        return np.asarray(STATUS_NAMES)[self.status]

    @property
    def ok(self) -> np.ndarray:
        return self.status == 0

    @property
    def rcond(self) -> np.ndarray:
        return self._outcome("rcond")

    @property
    def neighbors(self) -> np.ndarray:
        """Neighbours per target (0 for a failed target: its weights are not kept)."""
        return self._outcome("neighbors")

    def apply(self, fields: Any) -> Evaluation:
        """``D^α f`` of ``fields`` (as for ``Approximator.evaluate``) at every target."""
        fs = _inputs.Fields(fields, self.n_particles)
        raw = self._native.apply(fs.arrays, fs.messages)
        return Evaluation(raw, self.dim, fs.names, fs.single, self._derivs)

    def weights(self, target: int) -> tuple[np.ndarray, np.ndarray] | None:
        """``(particle indices, weights)`` of one target, the weights of shape
        ``(len(derivatives), neighbours)``; ``None`` if the target failed."""
        t = _inputs.integer("target", target, -len(self))
        return self._native.weights(t % len(self) if t < 0 else t)

    def to_scipy(self, derivative: str, *, failed: str = "nan") -> Any:
        """One derivative (``"x"``, ``"xy"``, ``"value"``, …) or ``"laplacian"`` as a
        ``scipy.sparse.csr_matrix`` of shape ``(targets, particles)``: ``M @ f`` is that
        derivative of ``f`` at every target.

        A failed target's row holds one NaN (``failed="nan"``, the default), so that ``M @ f``
        is NaN there rather than a 0 that looks like a result; ``failed="empty"`` leaves the row
        empty (then mind ``.ok``). For the Laplacian each entry is the sum of the parts'
        weights. Column indices are sorted within each row.
        """
        if failed not in ("nan", "empty"):
            raise ValueError(f"failed: {failed!r} is neither 'nan' nor 'empty'")
        if not isinstance(derivative, str):
            raise TypeError(f"derivative: expected a name such as 'x', 'xy' or 'laplacian', got {derivative!r}")
        try:
            import scipy.sparse
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Stencils.to_scipy needs scipy: pip install scipy") from e
        data, indices, indptr, shape = self._native.csr(derivative, failed == "nan")
        return scipy.sparse.csr_matrix((data, indices, indptr), shape=shape)

    def __repr__(self) -> str:
        return (
            f"<ksph.Stencils: {len(self)} targets over {self.n_particles} particles, derivatives "
            f"{', '.join(self.derivatives)}; {int(self.ok.sum())} ok>"
        )


def stencils(positions: Any, volumes: Any = None, *, targets: Any = None, derivs: Any = None, **options: Any) -> Stencils:
    """``Approximator(positions, volumes, **options).stencils(targets, derivs)``."""
    return Approximator(positions, volumes, **options).stencils(targets, derivs)


def audit(
    positions: Any,
    volumes: Any = None,
    *,
    targets: Any = None,
    degree: int | None = None,
    constant: float | None = None,
    **options: Any,
) -> dict[str, Any]:
    """``Approximator(positions, volumes, **options).audit(targets, degree, constant)``: the
    reproduction audit as a dict (see ``Approximator.audit``)."""
    return Approximator(positions, volumes, **options).audit(targets, degree, constant)


def h_factor(convention: str, kernel: str, dim: int) -> float:
    """The factor that turns a smoothing length stored in a code's ``convention`` (``"swift"``:
    twice the kernel's standard deviation; ``"gadget"``: the support radius; ``"pysph"``, ``"ksph"``:
    ksph's ``h``) into ksph's ``h`` for ``kernel`` in ``dim`` dimensions: what
    ``Approximator(..., smoothing_lengths=h, convention=...)`` multiplies by (docs/formats.md)."""
    if not isinstance(convention, str):
        raise TypeError(f"convention: expected a code's name ({', '.join(CONVENTIONS)}), got {convention!r}")
    return _ksph.h_factor(convention, _kernel(kernel), _inputs.integer("dim", dim, 1))


def kernel_smoothness(kernel: str) -> int | None:
    """The highest order a kernel is smooth to (``None``: any order, the Gaussian)."""
    name = _kernel(kernel)
    if name not in _SMOOTHNESS:
        raise ValueError(f"kernel: unknown kernel {kernel!r}; the known kernels are {', '.join(KERNELS)}")
    return _SMOOTHNESS[name]
