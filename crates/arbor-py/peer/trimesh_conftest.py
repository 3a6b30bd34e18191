"""Makes arbor stand in for trimesh's Embree engine, so that trimesh's own ray tests
(../shared/peer-tests/trimesh, unchanged) run on arbor: ``trimesh.ray.ray_pyembree`` becomes
``arbor.trimesh`` before any test imports it, and ``has_embree`` says it is there.

scripts/test-trimesh copies this file beside a scratch copy of those tests.
"""

import sys

import pytest
import trimesh
import trimesh.ray

import arbor.trimesh

sys.modules["trimesh.ray.ray_pyembree"] = arbor.trimesh
trimesh.ray.ray_pyembree = arbor.trimesh
trimesh.ray.has_embree = True


def pytest_report_header(config):
    return f"ray engine: arbor.trimesh standing in for trimesh.ray.ray_pyembree (trimesh {trimesh.__version__})"


@pytest.fixture(autouse=True)
def _engine_is_arbor():
    """Every test runs with arbor in place (a test could not switch it back unnoticed)."""
    assert trimesh.ray.ray_pyembree is arbor.trimesh
    mesh = trimesh.creation.box()
    assert isinstance(mesh.ray, arbor.trimesh.RayMeshIntersector)
    yield
    assert trimesh.ray.ray_pyembree is arbor.trimesh
