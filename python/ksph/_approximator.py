"""`Approximator`, `Stencils` and the module-level `stencils` and `audit`: the arguments are checked
and converted here (`_inputs`), the work is done by the native module with the GIL released."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from . import _inputs, _ksph
from ._evaluation import STATUS_NAMES, Evaluation

KERNELS: tuple[str, ...] = tuple(_ksph.KERNELS)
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


class Approximator:
    """Fields and all their derivatives up to order ``k`` on scattered particles (corrected SPH).

    ``Approximator(positions, volumes=None, *, kernel="gaussian", order=2, h=None,
    neighbors=None, smoothing_lengths=None, method="corrected", rcond_min=None, refine=False,
    fallback=None, amplification=None, lambda_max=None, threads=None)``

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
    refine : bool
        One step of iterative refinement per solve, the residual in twice the working precision.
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
        refine: bool = False,
        fallback: str | None = None,
        amplification: bool | None = None,
        lambda_max: float | None = None,
        threads: int | None = None,
    ):
        pos = _inputs.positions(positions)
        n = pos.shape[0]
        vol = None if volumes is None else _inputs.per_particle("volumes", volumes, n)
        hs = None if smoothing_lengths is None else _inputs.per_particle("smoothing_lengths", smoothing_lengths, n)
        given = [name for name, v in (("h", h), ("neighbors", neighbors), ("smoothing_lengths", hs)) if v is not None]
        if len(given) != 1:
            raise ValueError(
                "h, neighbors, smoothing_lengths: give exactly one of them "
                f"({'none was given' if not given else ', '.join(given) + ' were given'})"
            )
        h_value = None if h is None else _inputs.real("h", h)
        n_value = None if neighbors is None else _inputs.integer("neighbors", neighbors, 1)
        order = _inputs.integer("order", order, 0)
        if method not in ("corrected", "plain"):
            raise ValueError(f"method: {method!r} is neither 'corrected' nor 'plain'")
        if not isinstance(refine, (bool, np.bool_)):
            raise TypeError(f"refine: expected True or False, got {refine!r}")
        if fallback not in (None, "none", "lower-order", "lower_order"):
            raise ValueError(f"fallback: {fallback!r} is neither None nor 'lower-order'")
        lower = fallback in ("lower-order", "lower_order")
        plain = method == "plain"
        if plain and (refine or lower):
            raise ValueError("method='plain' has no system to refine or to solve at a lower order: drop refine/fallback")
        rmin = None if rcond_min is None else _inputs.real("rcond_min", rcond_min)
        if amplification is not None and not isinstance(amplification, (bool, np.bool_)):
            raise TypeError(f"amplification: expected None, True or False, got {amplification!r}")
        lmax = None if lambda_max is None else _inputs.real("lambda_max", lambda_max)
        if plain and (amplification or lmax is not None):
            raise ValueError("method='plain' has no corrected stencil to judge: drop amplification/lambda_max")
        nthreads = None if threads is None else _inputs.integer("threads", threads, 1)
        self._native = _ksph.Approximator(
            pos, vol, hs, _kernel(kernel), order, h_value, n_value, plain, rmin, bool(refine), lower, nthreads,
            None if amplification is None else bool(amplification), lmax,
        )
        self._method = method
        self._fallback = "lower-order" if lower else None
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

    def evaluate(self, fields: Any, targets: Any = None, derivs: Any = None) -> Evaluation:
        """Every kept derivative of ``fields`` at ``targets``.

        Parameters
        ----------
        fields : array_like (n,) or (n, m), or dict of str to (n,) arrays
            Values at the particles: one field, ``m`` fields (columns), or named fields.
        targets : array_like (t, d), optional
            Where to evaluate (default: at the particles).
        derivs : str or list of str, optional
            Only these derivatives: ``value`` (or ``f``), ``gradient``, ``hessian``,
            ``laplacian``, or letters such as ``x``, ``xy``, ``xxz``; e.g. ``"gradient,laplacian"``
            or ``["x", "laplacian"]``. Only the rows of each system they need are solved (at the
            approximator's order, which must be at least the highest one asked for).

        Returns
        -------
        Evaluation
            ``.value``, ``.gradient``, ``.hessian``, ``.laplacian``, ``["xy"]``; ``.status``,
            ``.ok``, ``.rcond``, ``.order_used``. Failed targets have NaN and ``ok == False``.
        """
        fs = _inputs.Fields(fields, self.n_particles)
        tg = _inputs.targets(targets, self.dim)
        d = _inputs.derivs(derivs)
        raw = self._native.evaluate(fs.arrays, fs.messages, tg, d)
        return Evaluation(raw, self.dim, fs.names, fs.single, d)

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


def kernel_smoothness(kernel: str) -> int | None:
    """The highest order a kernel is smooth to (``None``: any order, the Gaussian)."""
    name = _kernel(kernel)
    if name not in _SMOOTHNESS:
        raise ValueError(f"kernel: unknown kernel {kernel!r}; the known kernels are {', '.join(KERNELS)}")
    return _SMOOTHNESS[name]
