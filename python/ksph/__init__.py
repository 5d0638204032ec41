"""ksph — corrected SPH: a field and every derivative up to order k on scattered particles.

From values sampled on scattered particles (with volumes), ksph computes at any point the value
and every derivative up to order ``k``, exactly for polynomials of degree ≤ k whatever the
particle layout, and says per target how far the result can be trusted (a status and the
reciprocal condition number of its system). The work is done by the Rust library ``ksph`` with
the GIL released, on every core.

Quick start::

    import numpy as np, ksph

    x = np.random.default_rng(0).random((10_000, 2))          # particle positions
    f = np.sin(3 * x[:, 0]) * np.cos(2 * x[:, 1])             # a field at the particles
    approx = ksph.Approximator(x, np.full(len(x), 1e-4), kernel="wendland-c4", order=2, h=0.025)
    r = approx.evaluate(f)                                   # at the particles
    r.value, r.gradient, r.hessian, r.laplacian, r["xy"], r.ok, r.status, r.rcond

Main names: ``Approximator`` (``.evaluate``, ``.stencils``, ``.audit``), ``Evaluation`` (the
result; ``.vector(name)`` → ``VectorResult``: divergence, curl, gradient tensor, strain rate),
``Stencils`` (``.apply``, ``.to_scipy`` → ``scipy.sparse.csr_matrix``), ``stencils()``,
``audit()``, ``h_factor()`` (the SPH codes' smoothing-length conventions, ``CONVENTIONS``),
``KERNELS``, ``STATUS_NAMES``. Failed targets have NaN in every float array and
``ok == False``. The method is described in the repository's docs/method.md; the Python package in
docs/python.md.
"""

from . import _ksph
from ._approximator import CONVENTIONS, KERNELS, Approximator, KsphAdviceWarning, Stencils, audit, h_factor, kernel_smoothness, stencils
from ._evaluation import STATUS_NAMES, Evaluation, VectorResult

__version__: str = _ksph.VERSION

# help() and reprs name the public module, not the private one each is defined in.
for _obj in (Approximator, KsphAdviceWarning, Stencils, Evaluation, VectorResult, stencils, audit, kernel_smoothness, h_factor):
    _obj.__module__ = __name__
del _obj

#: The default threshold on ``1/κ₁(Â)`` below which a target is ``ill_conditioned``.
DEFAULT_RCOND_MIN: float = _ksph.DEFAULT_RCOND_MIN
#: The highest order accepted.
MAX_ORDER: int = _ksph.MAX_ORDER

__all__ = [
    "Approximator",
    "Evaluation",
    "Stencils",
    "VectorResult",
    "KsphAdviceWarning",
    "stencils",
    "audit",
    "kernel_smoothness",
    "h_factor",
    "KERNELS",
    "CONVENTIONS",
    "STATUS_NAMES",
    "DEFAULT_RCOND_MIN",
    "MAX_ORDER",
    "__version__",
]
