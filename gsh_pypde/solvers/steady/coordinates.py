r"""Real coordinates of a basis: the retained degrees of freedom, Parseval-scaled.

Coefficients are complex and partly redundant (the Hermitian plane of a real FFT, the
imaginary part of the :math:`m = 0` harmonics). The retained real degrees of freedom are
found from the basis' own projection ``forward(backward(.))`` and scaled by the Parseval
weights of ``basis.norm``, so that the Euclidean inner product of the real vector
:math:`y` is the mean of :math:`u v` over the surface. In these coordinates the Jacobian
of the GSH (a gradient flow) is a symmetric matrix, exactly so where the discrete rate is
the gradient of the discrete energy (:mod:`gsh_pypde.pde`). On a mesh the coefficients
are the vertex values and :math:`y_j = \sqrt{m_j/|S|}\,u_j` (m the lumped mass).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ...grids.bases import SpectralBasis

__all__ = ["RealSpace"]

#: relative round-off level below which a projection component counts as zero
_PROBE_TOL = 1e-9


def _to_components(c: np.ndarray) -> np.ndarray:
    if np.iscomplexobj(c):
        return np.concatenate([c.real.ravel(), c.imag.ravel()])
    return np.asarray(c, dtype=float).ravel()


class RealSpace:
    r"""The real degrees of freedom of a basis, in Parseval-scaled coordinates.

    ``pack(coeffs) -> y`` and ``unpack(y) -> coeffs`` are linear, ``unpack(pack(c)) ==
    c`` for every ``c`` in the range of the basis' projection, and
    ``y @ y == basis.norm(coeffs)**2`` (the mean square of the field). Built by probing
    the basis (:meth:`from_basis`): the Parseval weight of every coefficient from
    ``basis.norm``, and the structure of the projection ``forward(backward(.))`` from
    two random vectors: every real component is kept (identity), dropped (mapped to
    zero) or paired with one other as :math:`(c_j \pm c_{j'})/2` (the Hermitian
    redundancy of real transforms). A basis whose projection is not of that form is
    refused with a ValueError.
    """

    def __init__(
        self,
        basis: SpectralBasis,
        template: np.ndarray,
        weights: np.ndarray,
        keep: np.ndarray,
        partner: np.ndarray,
        sign: np.ndarray,
    ):
        self.basis = basis
        self.coeff_shape = template.shape
        self.is_complex = bool(np.iscomplexobj(template))
        self.dtype = template.dtype
        self._ncoef = template.size
        self.keep = keep  # indices of the represented components
        self.partner = partner  # partner component of each kept one, or -1
        self.sign = sign
        self._has_partner = partner >= 0
        w = weights[keep] + np.where(self._has_partner, weights[np.maximum(partner, 0)], 0.0)
        self.scale = np.sqrt(w)
        self.dim = int(keep.size)
        self._ncomp = weights.size

    @classmethod
    def from_basis(cls, basis: SpectralBasis, *, seed: int = 12345) -> RealSpace:
        """Probe ``basis`` (module docstring); cached on the basis object."""
        cached = getattr(basis, "_gsh_real_space", None)
        if isinstance(cached, RealSpace):
            return cached
        template = basis.forward(np.zeros(basis.shape))
        weights = _component_weights(basis, template)
        keep, partner, sign = _projection_structure(basis, template, weights, seed)
        space = cls(basis, template, weights, keep, partner, sign)
        try:
            basis._gsh_real_space = space  # type: ignore[attr-defined]
        except AttributeError:  # pragma: no cover - slotted bases
            pass
        return space

    def components_to_coeffs(self, comps: np.ndarray) -> np.ndarray:
        if self.is_complex:
            n = self._ncoef
            return (comps[:n] + 1j * comps[n:]).reshape(self.coeff_shape)
        return comps.reshape(self.coeff_shape).astype(self.dtype, copy=False)

    def pack(self, coeffs: np.ndarray) -> np.ndarray:
        """Coefficients -> real vector y (the representative of each pair)."""
        return _to_components(coeffs)[self.keep] * self.scale

    def unpack(self, y: np.ndarray) -> np.ndarray:
        """Real vector y -> coefficients (partners filled in)."""
        comps = np.zeros(self._ncomp)
        x = np.asarray(y, dtype=float) / self.scale
        comps[self.keep] = x
        hp = self._has_partner
        comps[self.partner[hp]] = self.sign[hp] * x[hp]
        return self.components_to_coeffs(comps)

    def values(self, y: np.ndarray) -> np.ndarray:
        """Grid values of the field with real coordinates y."""
        return self.basis.backward(self.unpack(y))

    def diagonal(self, per_coefficient: np.ndarray) -> np.ndarray:
        """A real per-coefficient factor (e.g. the linear rates) as a vector on y."""
        d = np.asarray(per_coefficient, dtype=float).ravel()
        if self.is_complex:
            d = np.concatenate([d, d])
        return d[self.keep]

    def matrix(self, operator: sp.spmatrix) -> sp.csr_matrix:
        r"""A sparse operator on the coefficients (the linear part on a mesh) as a matrix
        on y: :math:`S A S^{-1}` with the Parseval scaling S, symmetrised (A is symmetric
        in the basis' weighted product, so the result is symmetric up to round-off).
        Only for bases whose coefficients are all kept, real and unpaired (vertex values);
        ValueError otherwise."""
        trivial = not self.is_complex and self.dim == self._ncoef and not np.any(self._has_partner)
        if not trivial or not np.array_equal(self.keep, np.arange(self.dim)):
            raise ValueError(
                f"{type(self.basis).__name__}: a sparse linear part needs real, unpaired "
                "coefficients (vertex values)"
            )
        scale = sp.diags(self.scale)
        mat = scale @ sp.csr_matrix(operator) @ sp.diags(1.0 / self.scale)
        return sp.csr_matrix(0.5 * (mat + mat.T))


def _component_weights(basis: SpectralBasis, template: np.ndarray) -> np.ndarray:
    """Parseval weight of every real component: ``norm(e_j)**2`` (real and imaginary
    parts of a coefficient share it; checked on a random vector)."""
    e = np.zeros_like(template)
    flat = e.reshape(-1)
    w = np.empty(template.size)
    for j in range(template.size):
        flat[j] = 1.0
        w[j] = basis.norm(e) ** 2
        flat[j] = 0.0
    rng = np.random.default_rng(7)
    trial = rng.standard_normal(template.shape)
    if np.iscomplexobj(template):
        trial = trial + 1j * rng.standard_normal(template.shape)
    if not math.isclose(
        float(np.sum(w * np.abs(trial.ravel()) ** 2)), basis.norm(trial) ** 2, rel_tol=1e-10
    ):
        raise ValueError(f"{type(basis).__name__}.norm is not a weighted sum of |c|^2")
    return np.concatenate([w, w]) if np.iscomplexobj(template) else w


def _project(basis: SpectralBasis, comps: np.ndarray, template: np.ndarray) -> np.ndarray:
    if np.iscomplexobj(template):
        n = template.size
        c = (comps[:n] + 1j * comps[n:]).reshape(template.shape)
    else:
        c = comps.reshape(template.shape)
    return _to_components(basis.forward(basis.backward(c)))


def _projection_structure(basis, template, weights, seed):
    """Kept components, their partners (or -1) and signs, from two probes of P."""
    rng = np.random.default_rng(seed)
    live = weights > 0
    r = rng.standard_normal(weights.size) * live
    pr = _project(basis, r, template)
    tol = _PROBE_TOL * float(np.max(np.abs(r)))
    free = live & (np.abs(pr - r) <= tol)
    dead = ~free & (np.abs(pr) <= tol)
    paired = np.flatnonzero(~free & ~dead)
    order = paired[np.argsort(np.abs(pr[paired]), kind="stable")]
    partner = np.full(weights.size, -1)
    sign = np.zeros(weights.size)
    for i in range(0, order.size - 1, 2):
        j, k = order[i], order[i + 1]
        s = float(np.sign(pr[j] * pr[k]))
        if abs(0.5 * (r[j] + s * r[k]) - pr[j]) > tol:
            raise ValueError(f"{type(basis).__name__}: projection not of the supported form")
        lo, hi = min(j, k), max(j, k)
        partner[lo], sign[lo] = hi, s
    if order.size % 2:
        raise ValueError(f"{type(basis).__name__}: unpaired redundant component")
    keep = np.flatnonzero(free | (partner >= 0))
    # verify on a second probe that P is exactly this structure
    r2 = rng.standard_normal(weights.size) * live
    expect = np.zeros_like(r2)
    expect[free] = r2[free]
    lo = np.flatnonzero(partner >= 0)
    hi, s = partner[lo], sign[lo]
    expect[lo] = 0.5 * (r2[lo] + s * r2[hi])
    expect[hi] = s * expect[lo]
    if np.max(np.abs(_project(basis, r2, template) - expect)) > tol * 10:
        raise ValueError(f"{type(basis).__name__}: projection not of the supported form")
    return keep, partner[keep], sign[keep]
