"""arbor: fast, exact BVH queries on triangle meshes, from numpy.

    >>> import numpy as np, arbor
    >>> mesh = arbor.Mesh(vertices, faces)           # (n, 3) floats, (m, 3) integers
    >>> hits = mesh.intersect(origins, directions)   # hits.t, hits.prim, hits.uv
    >>> mesh.occluded(origins, directions)           # bool per ray
    >>> near = mesh.closest_point(points)            # near.point, near.distance, near.prim

Every query takes arrays of any leading shape ending in 3 (rays or points), answers in that
shape, releases the GIL, and runs on all cores unless ``threads=`` says otherwise. Answers
are exact: every query returns what testing every triangle would (brute force), ray by ray;
rays through a shared edge or vertex never slip between its triangles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from . import _arbor

__all__ = ["Mesh", "Hits", "AllHits", "ClosestPoints", "builders"]


def builders() -> list:
    """The names of arbor's BVH builders, any of which ``Mesh(builder=...)`` takes."""
    return list(_arbor.builders())


@dataclass(frozen=True)
class Hits:
    """Closest hits of rays, in the rays' leading shape.

    ``t``: float32 distance along each ray in units of its direction (``inf`` on a miss);
    ``prim``: int64 index of the triangle hit (``-1`` on a miss); ``uv``: float32 barycentric
    weights of the triangle's corners 1 and 2 at the hit (shape ``(..., 2)``).
    """

    t: np.ndarray
    prim: np.ndarray
    uv: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """Whether each ray hit anything."""
        return self.prim >= 0


@dataclass(frozen=True)
class AllHits:
    """Every hit of a set of rays, as flat arrays sorted by ray, then nearest first.

    ``ray``: int64 index of the ray (into the rays flattened to ``(n, 3)``); ``prim``: int64
    triangle index; ``t``: float32 distance along the ray.
    """

    ray: np.ndarray
    prim: np.ndarray
    t: np.ndarray


@dataclass(frozen=True)
class ClosestPoints:
    """The nearest points of a mesh to query points, in the points' leading shape.

    ``point``: float32 ``(..., 3)``; ``distance``: float32; ``prim``: int64 triangle index;
    ``uv``: barycentric weights of corners 1 and 2. Where nothing lies within the maximum
    distance, ``point`` and ``uv`` are NaN, ``distance`` is ``inf`` and ``prim`` is ``-1``.
    """

    point: np.ndarray
    distance: np.ndarray
    prim: np.ndarray
    uv: np.ndarray


def _rows(a, name: str) -> Tuple[np.ndarray, tuple]:
    """An array of shape ``(..., 3)`` as contiguous float32 ``(n, 3)`` and its leading shape."""
    a = np.asarray(a)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{name} must hold numbers, not {a.dtype}")
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), not {a.shape}")
    lead = a.shape[:-1]
    return np.ascontiguousarray(a.reshape(-1, 3), dtype=np.float32), lead


def _ray_rows(origins, directions) -> Tuple[np.ndarray, np.ndarray, tuple]:
    o, lead = _rows(origins, "origins")
    d, dlead = _rows(directions, "directions")
    if lead != dlead:
        # One origin for many directions (or the reverse) broadcasts, as numpy would.
        try:
            shape = np.broadcast_shapes(lead + (3,), dlead + (3,))
        except ValueError:
            raise ValueError(
                f"origins {lead + (3,)} and directions {dlead + (3,)} do not broadcast"
            ) from None
        lead = shape[:-1]
        o = np.ascontiguousarray(np.broadcast_to(np.asarray(origins, np.float32), shape).reshape(-1, 3))
        d = np.ascontiguousarray(np.broadcast_to(np.asarray(directions, np.float32), shape).reshape(-1, 3))
    return o, d, lead


class Mesh:
    """A triangle mesh with its bounding volume hierarchies, ready for queries.

    ``vertices``: ``(n, 3)`` float32 or float64 (float64 is rounded to float32, the precision
    arbor computes in; float32 is used without a copy). ``faces``: ``(m, 3)`` of any integer
    type, indices into ``vertices``. ``builder``: one of :func:`builders` (``"sah"``, the
    default, traces fastest).

    Raises ``ValueError`` for arrays of the wrong shape or type, faces that refer outside the
    vertices, and vertices that are not finite. Degenerate triangles (zero area) are kept and
    never hit.
    """

    def __init__(self, vertices, faces, builder: str = "sah"):
        v = np.asarray(vertices)
        f = np.asarray(faces)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must have shape (n, 3), not {v.shape}")
        if v.dtype.kind != "f":
            raise ValueError(f"vertices must be float32 or float64, not {v.dtype}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must have shape (m, 3), not {f.shape}")
        if f.dtype.kind not in "iu" and f.size > 0:
            raise ValueError(f"faces must be integers, not {f.dtype}")
        if f.dtype.kind == "u" and f.size > 0 and f.max() > np.iinfo(np.int64).max:
            raise ValueError("faces refer to vertices beyond what int64 indexes")
        self._v = np.ascontiguousarray(v, dtype=np.float32)
        self._f = np.ascontiguousarray(f, dtype=np.int64)
        self._mesh = _arbor.Mesh(self._v, self._f, builder)

    @property
    def vertices(self) -> np.ndarray:
        """The vertices as arbor holds them (float32)."""
        return self._v

    @property
    def faces(self) -> np.ndarray:
        """The faces (int64)."""
        return self._f

    def __len__(self) -> int:
        return self._mesh.triangles

    @property
    def builder(self) -> str:
        return self._mesh.builder

    @property
    def nbytes(self) -> int:
        """Bytes of the trees and their copy of the triangles."""
        return self._mesh.nbytes

    def __repr__(self) -> str:
        return f"arbor.Mesh({len(self)} triangles, builder={self.builder!r})"

    def intersect(
        self,
        origins,
        directions,
        tmin: float = 0.0,
        tmax: float = math.inf,
        threads: Optional[int] = None,
    ) -> Hits:
        """The closest hit of each ray ``origin + t * direction`` with ``tmin <= t <= tmax``.

        Directions need not be unit length; ``t`` is in their units. A ray with a zero or
        non-finite direction or origin hits nothing.
        """
        o, d, lead = _ray_rows(origins, directions)
        t, prim, uv = self._mesh.intersect(o, d, float(tmin), float(tmax), threads)
        return Hits(t.reshape(lead), prim.reshape(lead), uv.reshape(lead + (2,)))

    def occluded(
        self,
        origins,
        directions,
        tmin: float = 0.0,
        tmax: float = math.inf,
        threads: Optional[int] = None,
    ) -> np.ndarray:
        """Whether each ray hits anything with ``tmin <= t <= tmax`` (shadow rays): bool."""
        o, d, lead = _ray_rows(origins, directions)
        return self._mesh.occluded(o, d, float(tmin), float(tmax), threads).reshape(lead)

    def intersect_all(
        self,
        origins,
        directions,
        tmin: float = 0.0,
        tmax: float = math.inf,
        max_hits: Optional[int] = None,
        threads: Optional[int] = None,
    ) -> AllHits:
        """Every hit of each ray, nearest first, each triangle at most once, at most
        ``max_hits`` a ray (the nearest; ``None`` for all).

        A ray through an edge or vertex hits every triangle that shares it, each once.
        """
        o, d, _ = _ray_rows(origins, directions)
        cap = (1 << 62) if max_hits is None else int(max_hits)
        if cap < 0:
            raise ValueError("max_hits must not be negative")
        ray, prim, t = self._mesh.intersect_all(o, d, float(tmin), float(tmax), cap, threads)
        return AllHits(ray, prim, t)

    def closest_point(
        self,
        points,
        max_distance: float = math.inf,
        threads: Optional[int] = None,
    ) -> ClosestPoints:
        """The point of the mesh nearest to each point, within ``max_distance``."""
        p, lead = _rows(points, "points")
        point, distance, prim, uv = self._mesh.closest_point(p, float(max_distance), threads)
        return ClosestPoints(
            point.reshape(lead + (3,)),
            distance.reshape(lead),
            prim.reshape(lead),
            uv.reshape(lead + (2,)),
        )

    def winding_number(self, points, threads: Optional[int] = None) -> np.ndarray:
        """The generalised winding number of the mesh at each point (float64): 1 inside a
        closed mesh whose faces run counter-clockwise seen from outside, 0 outside, 0.5 on the
        surface, fractional near holes and around open meshes.

        Computed by a tree (Barill et al. 2018, "Fast winding numbers for soups and clouds"):
        far subtrees contribute by a second-order expansion, near triangles exactly; the error
        is far below the 0.5 that separates inside from outside except at the rim of a hole.
        The tree is built on the first call of this, :meth:`contains` or
        :meth:`signed_distance`.
        """
        p, lead = _rows(points, "points")
        return self._mesh.winding_number(p, threads).reshape(lead)

    def contains(self, points, threads: Optional[int] = None) -> np.ndarray:
        """Whether each point is inside the mesh: its winding number is above one half (bool).

        Right for closed meshes whatever their shape, and for meshes with small holes away
        from the holes (no ray is cast, so no answer depends on a direction or slips through
        an edge). On an open mesh a point counts as inside where more than half of the
        surface winds around it. Points that are not finite are outside.
        """
        p, lead = _rows(points, "points")
        return self._mesh.contains(p, threads).reshape(lead)

    def signed_distance(self, points, threads: Optional[int] = None) -> np.ndarray:
        """The distance from each point to the mesh, **negative inside** (as Open3D and most
        work on signed distance fields define it; trimesh's ``proximity.signed_distance`` has
        the opposite sign): float32, the closest point's distance signed by :meth:`contains`.
        NaN for points that are not finite and for an empty mesh.
        """
        p, lead = _rows(points, "points")
        return self._mesh.signed_distance(p, threads).reshape(lead)
