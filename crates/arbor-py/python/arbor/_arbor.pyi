"""Type stubs of the compiled module (the public API is in arbor/__init__.py)."""

from typing import List, Optional, Tuple

import numpy as np

def builders() -> List[str]: ...

class Mesh:
    def __init__(self, vertices: np.ndarray, faces: np.ndarray, builder: str) -> None: ...
    @property
    def triangles(self) -> int: ...
    @property
    def builder(self) -> str: ...
    @property
    def nbytes(self) -> int: ...
    def intersect(
        self, origins: np.ndarray, directions: np.ndarray, tmin: float, tmax: float,
        threads: Optional[int] = None,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def occluded(
        self, origins: np.ndarray, directions: np.ndarray, tmin: float, tmax: float,
        threads: Optional[int] = None,
    ) -> np.ndarray: ...
    def intersect_all(
        self, origins: np.ndarray, directions: np.ndarray, tmin: float, tmax: float,
        max_hits: int, threads: Optional[int] = None,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def closest_point(
        self, points: np.ndarray, max_distance: float, threads: Optional[int] = None,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...
