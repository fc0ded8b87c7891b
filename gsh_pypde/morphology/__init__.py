r"""Pattern (morphology) analysis of wrinkling fields: hexagons, labyrinths, hybrids.

The input is the normal displacement :math:`u` (positive outward) on

* a periodic planar patch: a py-pde :class:`~pde.fields.ScalarField` on a periodic 2D
  :class:`~pde.grids.CartesianGrid`, or a 2D array plus ``spacing`` (``dx`` or
  ``(dx, dy)``; axis 0 is x, axis 1 is y, cell-centred, periodic in both);
* the surface of a sphere: a 2D array on the ``(theta, phi)`` grid plus ``radius``
  (colatitudes cell-centred, :math:`\theta_j = (j + 1/2)\pi/n_\theta`; azimuths uniform
  and periodic), or a ScalarField on a :class:`~gsh_pypde.grids.SphereSurfaceGrid`.

Which kind of grid a field lies on is decided by :func:`gsh_pypde.grids.grid_view`
(by class).

All shape criteria use the fluctuation :math:`v = u - \langle u\rangle` (area-weighted
mean), so a uniform contraction of the film does not change the morphology.

Dominant wavelength
-------------------
*Plane*: the peak of the radially averaged power spectrum :math:`|\hat v(\mathbf k)|^2`
(rings of width :math:`\Delta k = 2\pi/\min(L_x, L_y)`); the reported :math:`k` is the
power-weighted mean :math:`|\mathbf k|` of the peak ring and its two neighbours, so a
pattern commensurate with the patch is measured exactly. *Sphere*: the degree :math:`l`
of maximum angular power :math:`C_l = \sum_m |a_{lm}|^2/(2l+1)` (ducc0 SHT on the
Fejer-1 grid, exact for band-limited fields), :math:`\lambda = 2\pi R/\sqrt{l(l+1)}`
with :math:`\sqrt{l(l+1)}` averaged over :math:`l^*\pm1` with weights :math:`C_l`. The
wavelength :math:`\lambda` used by the criteria below is the ``wavelength`` argument if
given, otherwise the measured one.

Dimples
-------
An *inward dimple* is a grid point that is a local minimum of :math:`v` over its 8
neighbours (periodic; across the poles on the sphere), with :math:`v<0`, that passes a
*ring test*: sample :math:`v` on a circle of radius :math:`\lambda/2` around it (16
points, bilinear interpolation; geodesic circle on the sphere) and require

* depth: ``mean(ring) - v_p >= 0.25 * local amplitude``. The *local amplitude* is
  :math:`\max v - \min v` within one wavelength of the candidate (a square of
  half-width :math:`\lambda` on the plane, the geodesic box of half-width
  :math:`\lambda` on the sphere, :math:`\lambda` of edge hops on a mesh), at least 0.1
  of the global amplitude. The window of any regular pattern holds a whole dimple and a
  whole ridge (every point of a hexagonal lattice is within :math:`0.67\lambda` of a
  dimple, every point of stripes within :math:`\lambda/2` of a valley), so there the
  local amplitude is the global one; where a weak pattern lies beside a strong one, each
  is judged by its own amplitude (hexagons beside stripes three times deeper keep their
  dimples: relative to the global amplitude they lost them). Ideal hexagons give 0.87
  (ring near the saddles at :math:`-\mathcal A`, centre at :math:`3\mathcal A`); the
  threshold removes noise and weak ripples;
* roundness: ``min(ring) - v_p >= 0.5 * (mean(ring) - v_p)``. Ideal hexagons give
  0.96; a point on a valley (stripe, labyrinth, valley tip) has the valley itself
  crossing the ring, so ``min(ring)`` is close to ``v_p`` and the ratio is near 0.

Candidates closer than :math:`\lambda/2` to a deeper one are merged (dimples are
:math:`2\lambda/\sqrt3` apart in a hexagonal lattice; ties between two grid points
would otherwise count a dimple twice). Positions are refined to sub-grid accuracy
by a parabola through the three values along each axis. *Outward bumps* are the same
construction applied to :math:`-v`; they are reported (``n_bumps``) but are not
dimples: up-hexagons (:math:`\mathcal A > 0`) have no inward dimples (their minima form
a honeycomb joined by shallow saddles and fail the ring test), they get the label
``'hexagonal'`` with ``inward=False``.

Neighbours and defects
----------------------
Coordination numbers of the dimples are their degrees in a triangulation of their
centres: on the plane the Delaunay triangulation of the 3x3 periodic images (degree of
the central copies); on the sphere the convex hull of the unit vectors (the spherical
Delaunay triangulation); on a mesh see :mod:`~.mesh`. Reported: numbers of 5-, 6-,
7-fold and other dimples, the 6-fold fraction and the topological charge
:math:`\sum_i (6 - n_i)`. For any triangulation of a closed surface the charge is
:math:`6\chi` (0 on a torus, 12 on a sphere, :mod:`~.triangulation`), so on a sphere it
checks the triangulation and measures nothing; the information is in how many 5- and
7-fold dimples there are and where. The statistics are over all dimples and are
meaningful in the hexagonal phase; dimples at the rim of a hexagonal domain in a hybrid
get spurious counts from long edges across the labyrinth (on the plane, long edges
between nearly cocircular dimples can also leave the periodic charge off by one).

Phase area fractions (local criterion)
--------------------------------------
The local peak-to-peak amplitude is :math:`a(\mathbf x) = 2\sqrt2\,[G_\sigma *
v^2]^{1/2}` with a Gaussian window :math:`\sigma = \lambda/2` (exact peak-to-peak for a
sinusoid; on the sphere a separable approximation of the geodesic Gaussian). A point is

* **flat** if :math:`a < \max(\text{flat\_threshold},\ 0.1\,\text{amplitude})`: its
  wrinkles are ten times weaker than the strongest ones (tails of a localized patch);
* **hexagonal** otherwise, if it lies within one wavelength :math:`\lambda` of a
  *lattice site*, of dimples or of bumps but not of both. A lattice site is an accepted
  dimple with at least 3 other dimples within :math:`1.5\lambda` and no bump within
  :math:`\lambda` (in a hexagonal lattice each dimple has 6 neighbours at
  :math:`2\lambda/\sqrt3 = 1.15\lambda` and the next shell is at :math:`2\lambda`;
  a dimple next to a vacancy keeps 5, one on the straight rim of a domain 4); the same
  with the roles swapped for bumps. Every point of a
  hexagonal lattice is within :math:`2\lambda/3` of a site, so a perfect lattice is
  covered completely and a vacancy leaves only a hole of radius :math:`0.18\lambda`;
  at a domain boundary the phase reaches about one wavelength beyond the last dimple
  row. Hexagons have round extrema of one sign only (the other sign forms a
  honeycomb of shallow saddles), whereas an isotropic random field (a Gaussian random
  wave) has sparse round minima next to round maxima: the neighbour conditions keep
  such disordered fields out of the hexagonal phase;
* **labyrinth** otherwise: wrinkled, but without round isolated dimples nearby, i.e.
  made of extended ridges and valleys (stripe-like). This is the complement of the two
  above, which makes the three fractions add up to one and needs no second threshold.

Decision rule
-------------
With ``amplitude = max u - min u`` and the hexagonal share of the wrinkled area
:math:`h = f_\mathrm{hex} / (f_\mathrm{hex} + f_\mathrm{lab})`:

1. ``'flat'`` if ``amplitude <= flat_threshold`` (default ``1e-3 * wavelength``: slopes
   of order :math:`\pi\cdot10^{-3}`, far below any wrinkle that is visible or
   mechanically relevant; initial noise of a simulation lands here), or if no point
   is wrinkled;
2. ``'hexagonal'`` if :math:`h \ge 0.8`, ``'labyrinth'`` if :math:`h \le 0.2`,
   ``'hybrid'`` otherwise. The 20 % margins absorb the domain-boundary layers (about
   one wavelength wide), vacancies, and a few stray round dimples in a labyrinth
   (each covers :math:`\pi\lambda^2`, about 1 % of a :math:`16\lambda \times 16\lambda`
   patch) without flipping the label.

``inward`` is True if there are at least as many dimples as bumps, False otherwise,
None if there are neither.

Limitations: the labyrinth phase is "wrinkled and not hexagonal"; there is no separate
test of stripe order (such as the coherence of the structure tensor), so a disordered
wrinkled field counts as labyrinth. An unsaturated Gaussian random wave, which has as
many round minima as maxima, lands near the 0.2 threshold (hexagonal share 0.2-0.35
measured) and may come out as 'hybrid'; saturated ones (soft sign) and relaxed
Swift-Hohenberg labyrinths are well inside (share < 0.15). A warning is issued when
the wavelength is resolved by fewer than 4 grid points.

Surfaces of revolution (a field on a :class:`~gsh_pypde.grids.SurfaceOfRevolutionGrid`:
the torus, inner and outer side; a spheroid, poles and equator) are analysed by region
instead: :func:`analyze` returns a :class:`~.regional.RegionalMorphology` (see
:mod:`gsh_pypde.morphology.regional`). A field on a triangle mesh
(:class:`~gsh_pypde.grids.MeshGrid`) gets the ring test on the surface, geodesic
Delaunay neighbours and regions by curvature: a :class:`~.mesh.MeshMorphology` (see
:mod:`gsh_pypde.morphology.mesh`).

The package is split along its seams: :mod:`~.result` (the result and the thresholds),
:mod:`~.geometry` (the planar and sphere adapters), :mod:`~.detection` (the criteria),
:mod:`~.phases` (the phase fractions, on every surface), :mod:`~.triangulation`
(triangulations of the dimples on genus-0 surfaces), :mod:`~.regional` (regions of
surfaces of revolution), :mod:`~.mesh` (triangle meshes). :mod:`~.reference` makes the
reference fields of known morphology that the labels are validated on (hexagons,
stripes, labyrinths and mixtures with known area shares, on the plane, the sphere and a
mesh; measured there: every label right, hexagonal shares within one wavelength of
the domain walls).

.. autosummary::
   :nosignatures:

   classify
   analyze
   MorphologyResult
   regional_morphology
   RegionalMorphology
   mesh_morphology
   MeshMorphology
"""

from __future__ import annotations

from .detection import analyze, classify
from .mesh import MeshMorphology, mesh_morphology, mesh_stripe_coherence
from .regional import RegionalMorphology, regional_morphology, stripe_coherence
from .result import LABELS, MorphologyResult

__all__ = [
    "LABELS",
    "MeshMorphology",
    "MorphologyResult",
    "RegionalMorphology",
    "analyze",
    "classify",
    "mesh_morphology",
    "mesh_stripe_coherence",
    "regional_morphology",
    "stripe_coherence",
]
