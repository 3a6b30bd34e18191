"""arbor as trimesh's ray engine: ``mesh.ray = arbor.trimesh.RayMeshIntersector(mesh)``.

:class:`RayMeshIntersector` has the interface of trimesh's own intersectors
(``trimesh.ray.ray_triangle`` and the Embree one, ``trimesh.ray.ray_pyembree``), so trimesh's
``contains``, proximity queries and ray voxelisation run on arbor once it is assigned. trimesh
itself is not imported here; any object with ``vertices``, ``faces`` (and, for the optional
precision steps, ``bounds`` and ``scale``) works.

What differs from the Embree engine, on purpose:

- Rays never slip through shared edges or vertices (arbor's watertight test), and a hit is
  never reported twice: ``multiple_hits`` returns each surface crossing once (hits that share a
  point, as at an edge, count once, as Embree's stepping past each hit would).
- ``contains_points`` uses the generalised winding number (:meth:`arbor.Mesh.contains`): no ray
  is cast, so the answer depends on no direction and stays right beside small holes.
- Hit locations are computed in float64 on the hit triangle's plane, as trimesh does.
"""

from __future__ import annotations

import numpy as np

from . import Mesh

__all__ = ["RayMeshIntersector"]

# Hits along one ray closer together than this fraction of the mesh's scale are one crossing
# (an edge or vertex shared by several triangles), as trimesh's Embree engine steps past each
# hit by 1e-6 of the scale.
_SAME_HIT = 1e-6


def _unitize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1)
    out = np.zeros_like(v)
    ok = n > 0
    out[ok] = v[ok] / n[ok, None]
    return out


class RayMeshIntersector:
    """Ray queries on a trimesh mesh by arbor.

    ``geometry``: a ``trimesh.Trimesh`` (or anything with ``vertices`` and ``faces``).
    ``scale_to_box``: as trimesh's Embree engine, move the mesh to the origin of its box (and
    rays with it) before rounding to float32, so large coordinates keep their precision.
    ``builder``: arbor's BVH builder.
    """

    def __init__(self, geometry, scale_to_box: bool = True, builder: str = "sah"):
        self.mesh = geometry
        self._scale_to_box = scale_to_box
        self._builder = builder
        self._key = None
        self._arbor = None

    def _key_of_mesh(self):
        """What says the mesh changed: trimesh's hash is of its data; the arrays' identity
        and shape for other objects."""
        v, f = self.mesh.vertices, self.mesh.faces
        return (hash(self.mesh), id(v), np.shape(v), id(f), np.shape(f))

    @property
    def _scene(self) -> Mesh:
        """The arbor mesh, rebuilt when the trimesh mesh changed."""
        key = self._key_of_mesh()
        if self._arbor is None or key != self._key:
            v = np.asarray(self.mesh.vertices, dtype=np.float64)
            f = np.asarray(self.mesh.faces, dtype=np.int64)
            self._origin = v.min(axis=0) if (self._scale_to_box and len(v)) else np.zeros(3)
            self._arbor = Mesh(v - self._origin, f, builder=self._builder)
            self._key = key
        return self._arbor

    def _rays(self, origins, directions):
        o = np.array(origins, dtype=np.float64).reshape(-1, 3)
        d = np.array(directions, dtype=np.float64).reshape(-1, 3)
        if o.shape != d.shape:
            raise ValueError("Ray origin and direction don't match!")
        scene = self._scene
        return scene, o, _unitize(d), o - self._origin

    def _distances(self, o, d, tri, t):
        """The distances along rays (origins ``o``, unit directions ``d``) to the planes of
        the triangles ``tri`` they hit, in float64 from the mesh's own vertices, as trimesh
        computes hit locations; arbor's float32 ``t`` where a ray runs along the plane."""
        if len(tri) == 0:
            return np.zeros(0)
        v = np.asarray(self.mesh.vertices, dtype=np.float64)
        corners = v[np.asarray(self.mesh.faces)[tri]]
        n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        along = np.einsum("ij,ij->i", n, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t64 = np.einsum("ij,ij->i", n, corners[:, 0] - o) / along
        fine = np.isfinite(t64) & (np.abs(along) > 1e-12 * np.linalg.norm(n, axis=1))
        return np.where(fine, t64, np.asarray(t, dtype=np.float64))

    def intersects_first(self, ray_origins, ray_directions) -> np.ndarray:
        """The index of the first triangle each ray hits, or -1: (n,) int64."""
        scene, _, d, local = self._rays(ray_origins, ray_directions)
        return scene.intersect(local, d).prim

    def intersects_any(self, ray_origins, ray_directions) -> np.ndarray:
        """Whether each ray hits the mesh: (n,) bool."""
        scene, _, d, local = self._rays(ray_origins, ray_directions)
        return scene.occluded(local, d)

    def intersects_id(
        self,
        ray_origins,
        ray_directions,
        multiple_hits: bool = True,
        max_hits: int = 100,
        return_locations: bool = False,
    ):
        """The triangles hit by each ray: ``(index_tri, index_ray)`` (and ``locations`` with
        ``return_locations``), every crossing along each ray with ``multiple_hits`` (at most
        ``max_hits`` a ray, nearest first), else the first."""
        scene, o, d, local = self._rays(ray_origins, ray_directions)
        if multiple_hits:
            every = scene.intersect_all(local, d)
            ray, tri = every.ray, every.prim
            t = self._distances(o[ray], d[ray], tri, every.t)
            if len(ray):
                # One crossing per point: a hit at the same place along the same ray as the
                # one before it (another triangle sharing the edge or vertex there) is dropped.
                gap = _SAME_HIT * max(float(getattr(self.mesh, "scale", 1.0)), 1e-12)
                same = np.zeros(len(ray), dtype=bool)
                same[1:] = (ray[1:] == ray[:-1]) & (np.abs(np.diff(t)) <= gap)
                ray, tri, t = ray[~same], tri[~same], t[~same]
                # At most max_hits a ray: the rank of each hit within its ray.
                start = np.searchsorted(ray, ray, side="left")
                keep = (np.arange(len(ray)) - start) < max_hits
                ray, tri, t = ray[keep], tri[keep], t[keep]
        else:
            hits = scene.intersect(local, d)
            ray = np.nonzero(hits.prim >= 0)[0]
            tri = hits.prim[ray]
            t = self._distances(o[ray], d[ray], tri, hits.t[ray]) if return_locations else None
        index_tri = np.asarray(tri, dtype=np.int64)
        index_ray = np.asarray(ray, dtype=np.int64)
        if return_locations:
            locations = o[index_ray] + d[index_ray] * np.asarray(t)[:, None]
            return index_tri, index_ray, locations.reshape(-1, 3)
        return index_tri, index_ray

    def intersects_location(self, ray_origins, ray_directions, multiple_hits: bool = True):
        """``(locations, index_ray, index_tri)`` of the hits, as :meth:`intersects_id`."""
        index_tri, index_ray, locations = self.intersects_id(
            ray_origins, ray_directions, multiple_hits=multiple_hits, return_locations=True
        )
        return locations, index_ray, index_tri

    def contains_points(self, points) -> np.ndarray:
        """Whether each point is inside the mesh, by its winding number: (n,) bool."""
        p = np.array(points, dtype=np.float64).reshape(-1, 3)
        scene = self._scene
        return scene.contains(p - self._origin)

    def __copy__(self, *args):
        return RayMeshIntersector(self.mesh, scale_to_box=self._scale_to_box, builder=self._builder)

    def __deepcopy__(self, *args):
        return self.__copy__()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_arbor"] = None
        state["_key"] = None
        return state
