"""Meshes from Python objects (trimesh, Open3D, dicts of numpy arrays) as inline scene
meshes, and ``orientations="stable"``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import spots
import trimesh
from spots.meshes import StableOrientations, geometry_dict


def table_scene() -> spots.Scene:
    return spots.Scene().add_object(
        "table", {"type": "box", "size": [0.6, 0.6, 0.04]}, pose={"position": [0, 0, 0.73]}
    )


def grid(scene: spots.Scene) -> spots.Scene:
    return scene.candidates_grid([-0.1, -0.1, 0.75], [0.1, 0.1, 0.75], 0.1)


class BoxLikeOpen3D:
    """Stands in for ``open3d.geometry.TriangleMesh`` where Open3D is not installed: the
    same two attributes (``vertices``, ``triangles``), nothing else."""

    def __init__(self, extents: tuple[float, float, float]) -> None:
        box = trimesh.creation.box(extents=extents)
        self.vertices = np.asarray(box.vertices)
        self.triangles = np.asarray(box.faces, dtype=np.int32)


def files_under(d: Path) -> set[str]:
    return {str(p) for p in d.rglob("*")}


def test_a_trimesh_target_verifies_without_writing_files(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    s = grid(table_scene().set_target(box, orientations=[{"name": "flat"}], mass=0.2))
    g = s.to_dict()["target"]["geometry"]
    assert g["type"] == "mesh" and "file" not in g
    assert len(g["vertices"]) == 8 and len(g["faces"]) == 12
    assert np.allclose(np.array(g["vertices"]), box.vertices)
    before = files_under(tmp_path)
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        r = spots.verify(s, seed=1)
    finally:
        os.chdir(cwd)
    assert files_under(tmp_path) == before
    assert r.tested.stable.all(), r.tested.records
    # The same box as a scene-format box gives the same verdicts and start poses.
    b = grid(
        table_scene().set_target(
            {"type": "box", "size": [0.08, 0.06, 0.04]}, orientations=[{"name": "flat"}], mass=0.2
        )
    )
    rb = spots.verify(b, seed=1)
    assert np.allclose(r.tested.positions, rb.tested.positions, atol=1e-5)


def test_open3d_meshes_and_dicts_of_numpy_arrays_are_inline_meshes() -> None:
    fake = BoxLikeOpen3D((0.1, 0.1, 0.1))
    g = geometry_dict(fake)
    assert g == {
        "type": "mesh",
        "vertices": fake.vertices.tolist(),
        "faces": fake.triangles.tolist(),
    }
    try:
        import open3d as o3d  # type: ignore[import-untyped,unused-ignore]
    except ImportError:
        o3d = None
    if o3d is not None:
        real = o3d.geometry.TriangleMesh.create_box(0.1, 0.2, 0.3)
        g = geometry_dict(real)
        assert len(g["vertices"]) == 8 and len(g["faces"]) == 12
        assert np.allclose(np.max(g["vertices"], axis=0), [0.1, 0.2, 0.3])
        spots.Scene().add_object("o3d", real).object("o3d")
    # A dict with numpy arrays, inside a compound too, with the mesh's other fields kept.
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    d: dict[str, Any] = {
        "type": "mesh",
        "vertices": box.vertices,
        "faces": box.faces.astype(np.uint16),
        "scale": np.array([2.0, 1.0, 1.0]),
        "collision": {"method": "convex_hull"},
    }
    comp = {"type": "compound", "parts": [{"pose": {"position": [0, 0, 0.1]}, "geometry": box}]}
    s = grid(
        table_scene()
        .add_object("rack", comp, pose={"position": [0.2, 0.2, 0.8]})
        .set_target(d, orientations=[{}], mass=0.1)
    )
    s.validate()
    t = s.to_dict()["target"]["geometry"]
    assert t["scale"] == [2.0, 1.0, 1.0] and isinstance(t["faces"][0][0], int)
    part = s.object("rack")["geometry"]["parts"][0]["geometry"]
    assert part["type"] == "mesh" and len(part["faces"]) == 12


def test_bad_meshes_name_their_field() -> None:
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    with pytest.raises(spots.SceneError) as e:
        table_scene().set_target(
            {"type": "mesh", "vertices": box.vertices, "faces": np.zeros((4, 4), int)},
            orientations=[{}],
        )
    assert e.value.field == "target.geometry.faces"
    with pytest.raises(spots.SceneError) as e:
        table_scene().add_object(
            "bad", {"type": "mesh", "vertices": box.vertices[:, :2], "faces": box.faces}
        )
    assert e.value.field == "objects[1].geometry.vertices"
    with pytest.raises(spots.SceneError) as e:
        table_scene().set_target(
            {"type": "mesh", "vertices": box.vertices, "faces": box.faces + 0.5},
            orientations=[{}],
        )
    assert "integer" in str(e.value)
    # An index past the vertices: the core names the face and the corner.
    faces = box.faces.copy()
    faces[3, 1] = 99
    s = grid(
        table_scene().set_target(
            {"type": "mesh", "vertices": box.vertices, "faces": faces}, orientations=[{}]
        )
    )
    with pytest.raises(spots.SceneError) as e:
        s.validate()
    assert e.value.field == "target.geometry.faces[3][1]"
    with pytest.raises(TypeError, match="trimesh"):
        table_scene().add_object("x", [1, 2, 3])  # type: ignore[arg-type]


def test_stable_orientations_of_a_trimesh_box() -> None:
    box = trimesh.creation.box(extents=(0.12, 0.08, 0.04))
    s = grid(table_scene().set_target(box, orientations=StableOrientations(max=2), mass=0.2))
    r = spots.verify(s, seed=2)
    names = {c["orientation"] for c in r.candidates.records}
    assert names and all(n.startswith("stable_") and "(p=" in n for n in names), names
    # The two largest faces down: the box lies flat, 2 cm half height above the table.
    z = r.tested.positions[:, 2]
    assert np.allclose(z, 0.75 + 0.02 + 0.002, atol=1e-3), z
    assert r.tested.stable.all()
    with pytest.raises(spots.SceneError) as e:
        grid(table_scene().set_target(box, orientations=StableOrientations(max=0))).validate()
    assert e.value.field == "target.stable.max"
    # The defaults: all six faces of the box, named by decreasing probability.
    r = spots.verify(grid(table_scene().set_target(box, orientations="stable")), seed=2)
    assert {t["orientation"] for t in r.tested.records} == set(range(6))
    assert all(c["orientation"].startswith("stable_") for c in r.candidates.records)
    with pytest.raises(spots.SceneError) as e:
        table_scene().set_target(box, orientations="upright")  # type: ignore[arg-type]
    assert e.value.field == "target.orientations"
