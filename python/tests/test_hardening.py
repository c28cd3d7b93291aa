"""Issue #12's Python repros: every bad argument is a SceneError naming it, checked before
any native call, and nothing kills the interpreter."""

from __future__ import annotations

import copy
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import spots
from spots import perception as P

K = np.array([[500.0, 0, 32], [0, 500.0, 32], [0, 0, 1]])


def base() -> dict[str, Any]:
    return {
        "version": 1,
        "objects": [
            {
                "name": "floor",
                "label": "table",
                "receptacle": True,
                "geometry": {"type": "box", "size": [2, 2, 0.1]},
                "pose": {"position": [0, 0, -0.05]},
            }
        ],
        "target": {
            "name": "blk",
            "label": "block",
            "mass": 0.2,
            "geometry": {"type": "box", "size": [0.1, 0.1, 0.05]},
            "orientations": [{"rpy_deg": [0, 0, 0]}],
        },
        "candidates": {"points": [[0, 0, 0]]},
        "params": {"seed": 0},
    }


def box_asset(tmp_path: Path) -> P.Asset:
    return P.Asset(
        label="block",
        name="blk",
        geometry={"type": "box", "size": [0.1, 0.1, 0.05]},
        base_dir=tmp_path,
    )


@pytest.mark.parametrize("shape", [(0, 0), (1, 1), (2, 2), (1, 500), (15, 200)])
def test_tiny_images_are_refused_before_the_tag_detector(shape: tuple[int, int]) -> None:
    with pytest.raises(spots.SceneError) as e:
        P.detect_apriltags(np.zeros(shape, np.uint8), K, 0.05)
    assert e.value.field == "image"


def test_tag_detector_arguments_are_checked() -> None:
    img = np.zeros((64, 64), np.uint8)
    with pytest.raises(spots.SceneError) as e:
        P.detect_apriltags(img, K, 0.05, quad_decimate=float("nan"))
    assert e.value.field == "quad_decimate"
    with pytest.raises(spots.SceneError) as e:
        P.detect_apriltags(img, K, 0.05, family="tag99h99")
    assert e.value.field == "family"
    with pytest.raises(spots.SceneError) as e:
        P.detect_apriltags(img, K, float("inf"))
    assert e.value.field == "tag_size"
    assert P.detect_apriltags(img, K, 0.05, quad_decimate=2.0) == []


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"yaw_deg": float("nan")}, "yaw_deg"),
        ({"yaw_deg": float("inf")}, "yaw_deg"),
        ({"max_points": 0}, "max_points"),
        ({"iterations": -1}, "iterations"),
    ],
)
def test_fit_pose_arguments_are_checked(tmp_path: Path, kw: dict[str, Any], field: str) -> None:
    pts = np.random.default_rng(0).uniform(-0.05, 0.05, (200, 3))
    with pytest.raises(spots.SceneError) as e:
        P.fit_pose(box_asset(tmp_path), pts, **kw)
    assert e.value.field == field


def test_fit_pose_points_are_checked(tmp_path: Path) -> None:
    with pytest.raises(spots.SceneError) as e:
        P.fit_pose(box_asset(tmp_path), np.zeros(30))
    assert e.value.field == "points"
    far = np.full((200, 3), 1e300)
    with pytest.raises(spots.SceneError) as e:
        P.fit_pose(box_asset(tmp_path), far)
    assert e.value.field == "points"


@pytest.mark.parametrize("floor", [float("nan"), float("inf"), 0.0, -1.0])
def test_native_fit_checks_inlier_floor(tmp_path: Path, floor: float) -> None:
    pts = np.random.default_rng(0).uniform(-0.05, 0.05, (200, 3))
    with pytest.raises(spots.SceneError) as e:
        spots._spots.fit_upright(
            '{"type": "box", "size": [0.1, 0.1, 0.05]}',
            pts,
            base_dir=tmp_path,
            inlier_floor=floor,
        )
    assert e.value.field == "inlier_floor"


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"threads": -1}, "threads"),
        ({"threads": 0}, "threads"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"samples": 0}, "samples"),
        ({"samples": 10**6}, "samples"),
        ({"threads": 2.5}, "threads"),
    ],
)
def test_verify_arguments_are_typed_errors(kw: dict[str, Any], field: str) -> None:
    with pytest.raises(spots.SceneError) as e:
        spots.verify(base(), reasoner="none", **kw)
    assert e.value.field == field


def test_too_many_threads_are_capped_with_a_warning() -> None:
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = spots.verify(base(), reasoner="none", threads=100_000)
    assert r.stats["threads"] == 256
    assert any(issubclass(x.category, RuntimeWarning) and "256" in str(x.message) for x in w)


def test_a_nan_size_names_its_field() -> None:
    s = base()
    s["objects"][0]["geometry"]["size"] = [2, 2, math.nan]
    with pytest.raises(spots.SceneError) as e:
        spots.verify(s, reasoner="none")
    assert e.value.field == "objects[0].geometry.size[2]"
    scene = spots.Scene.from_dict(s)
    with pytest.raises(spots.SceneError) as e:
        scene.validate()
    assert e.value.field == "objects[0].geometry.size[2]"


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("params", "settle_time"), 1e7, "params.settle_time"),
        (("params", "perturbation"), {"duration": 1e7}, "params.perturbation.duration"),
        (("params", "perturbation"), {"kicks": 4294967295}, "params.perturbation.kicks"),
        (("params", "timestep"), 1e-300, "params.timestep"),
        (("candidates",), {"on": ["floor"], "spacing": 1e-4}, "candidates.spacing"),
    ],
)
def test_resource_limits_raise_instead_of_killing_the_interpreter(
    path: tuple[str, ...], value: Any, field: str
) -> None:
    s = copy.deepcopy(base())
    d = s
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    with pytest.raises(spots.SceneError) as e:
        spots.verify(s, reasoner="none")
    assert e.value.field == field


def test_a_missing_target_label_is_a_scene_error_with_a_reasoner() -> None:
    s = base()
    del s["target"]["label"]
    with pytest.raises(spots.SceneError) as e:
        spots.verify(s, reasoner="embedded")
    assert e.value.field == "target.label"
    assert spots.verify(s, reasoner="none").stats["tested"] == 1
