"""spots.perception: point clouds, pose fits, AprilTags, scene building from detections."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import spots
from conftest import SCENES
from render import (
    apriltag_bitmap,
    boxes_of,
    intrinsics,
    look_at,
    pose_matrix,
    render_depth,
    render_tag,
)
from spots import perception as P
from spots.transforms import matrix_from_quaternion, yaw_matrix

K = intrinsics(320, 240, 300.0)


def test_depth_to_points_inverts_the_projection() -> None:
    rng = np.random.default_rng(0)
    t_wc = look_at([0.3, -0.5, 1.2], [0.0, 0.0, 0.7])
    depth = rng.uniform(0.5, 2.0, size=(240, 320))
    depth[0, 0] = 0.0
    depth[0, 1] = np.nan
    pts = P.depth_to_points(depth, K, t_wc)
    assert pts.shape == (240 * 320 - 2, 3)
    # Back into the camera and through K: the pixel grid again.
    cam = (pts - t_wc[:3, 3]) @ t_wc[:3, :3]
    uv = cam @ K.T
    uv = uv[:, :2] / uv[:, 2:]
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    np.testing.assert_allclose(uv, np.stack([u, v], 1), atol=1e-9)
    np.testing.assert_allclose(cam[:, 2], depth[v, u], atol=1e-12)


def test_depth_to_points_mask_stride_and_scale() -> None:
    depth = np.full((240, 320), 1000, dtype=np.uint16)  # millimetres
    mask = np.zeros((240, 320), dtype=bool)
    mask[100:110, 50:60] = True
    pts = P.depth_to_points(depth, K, np.eye(4), mask=mask, depth_scale=0.001)
    assert pts.shape == (100, 3)
    np.testing.assert_allclose(pts[:, 2], 1.0)
    assert P.depth_to_points(depth, K, np.eye(4), stride=4, depth_scale=0.001).shape == (60 * 80, 3)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"K": np.eye(2)}, "K"),
        ({"T_world_cam": np.eye(3)}, "T_world_cam"),
        ({"mask": np.ones((2, 2), bool)}, "mask"),
        ({"stride": 0}, "stride"),
    ],
)
def test_depth_to_points_bad_input(kw: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"K": K, "T_world_cam": np.eye(4)}
    args.update(kw)
    with pytest.raises(spots.SceneError) as e:
        P.depth_to_points(np.ones((240, 320)), **args)  # type: ignore[arg-type]
    assert e.value.field == field


def test_support_points_keep_every_level() -> None:
    xs, ys = np.meshgrid(np.linspace(0, 0.1, 11), np.linspace(0, 0.1, 11))
    low = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.5)], 1)
    high = low + np.array([0.0, 0.0, 0.3])
    pts = P.support_points(np.concatenate([low, high]), spacing=0.05)
    assert set(np.round(pts[:, 2], 6)) == {0.5, 0.8}
    # One point per occupied voxel.
    keys = np.floor(pts / 0.05).astype(int)
    assert len({tuple(k) for k in keys}) == len(pts)


def rack_asset() -> P.Asset:
    asset = P.Catalogue.from_scene(SCENES / "dish_rack_medium.json").get("dish rack")
    assert asset is not None
    return asset


def visible_points(asset: P.Asset, t_wo: np.ndarray, eye: list[float]) -> np.ndarray:
    k = intrinsics(640, 480, 600.0)
    t_wc = look_at(eye, list(t_wo[:3, 3]))
    depth, ids = render_depth([boxes_of(asset.geometry, t_wo)], k, t_wc, 640, 480)
    return P.depth_to_points(depth, k, t_wc, mask=ids == 0)


@pytest.mark.parametrize("yaw", [0.0, 17.0, 95.0])
def test_fit_pose_recovers_a_rendered_pose(yaw: float) -> None:
    asset = rack_asset()
    t_wo = yaw_matrix(yaw, (0.12, -0.05, 0.75))
    pts = visible_points(asset, t_wo, [0.6, -0.7, 1.3])
    rng = np.random.default_rng(1)
    pts += rng.normal(0, 0.0005, pts.shape)  # half a millimetre of sensor noise
    fit = P.fit_pose(asset, pts)
    np.testing.assert_allclose(fit.position, t_wo[:3, 3], atol=0.002)
    # The rack is symmetric under a half turn: either yaw describes the same rack.
    err = (fit.yaw_deg - yaw + 90.0) % 180.0 - 90.0
    assert abs(err) < 0.5, fit
    assert fit.rms < 0.001 and fit.inlier_fraction > 0.9
    np.testing.assert_allclose(fit.matrix()[:3, :3], matrix_from_quaternion(fit.quaternion))


def test_fit_pose_needs_points() -> None:
    with pytest.raises(spots.SceneError) as e:
        P.fit_pose(rack_asset(), np.zeros((5, 3)))
    assert e.value.field == "points"
    with pytest.raises(spots.SceneError):
        P.fit_pose(rack_asset(), np.zeros((50, 2)))


def test_catalogue_matches_labels_exactly() -> None:
    cat = P.Catalogue.from_scene(SCENES / "dish_rack_medium.json")
    assert sorted(cat.labels) == ["dinner plate", "dish rack", "table"]
    assert cat.get("Dish  Rack") is not None
    assert cat.get("dish racks") is None and "rack" not in cat
    plate = cat.get("dinner plate")
    assert plate is not None and plate.orientations
    # Mesh paths are made absolute, so the built scene works from any folder.
    assert plate.geometry["file"].startswith("/")


def test_unknown_labels_are_reported_not_guessed() -> None:
    cat = P.Catalogue.from_scene(SCENES / "dish_rack_medium.json")
    dets = [P.Detection("dish rackk", box=(0, 0, 10, 10)), P.Detection("table")]
    scene = P.scene_from_detections(dets, cat)
    assert scene.objects == []
    assert [(s.index, s.label) for s in scene.skipped] == [(0, "dish rackk"), (1, "table")]
    assert "not in the catalogue" in scene.skipped[0].reason
    assert "no depth image" in scene.skipped[1].reason


def test_tagged_object_pose_comes_from_its_tag() -> None:
    offset = yaw_matrix(0.0, (0.1, 0.0, 0.02))  # the tag sits 0.1 m along the rack's x
    cat = P.Catalogue.from_scene(
        SCENES / "dish_rack_medium.json", tag_offsets={"dish rack": offset}
    )
    t_wo = yaw_matrix(30.0, (0.05, 0.02, 0.75))
    det = P.Detection("dish rack", tag_pose=t_wo @ offset)
    scene = P.scene_from_detections([det], cat, target="dinner plate")
    assert scene.poses == {"rack": "tag"}
    pose = scene.object("rack")["pose"]
    np.testing.assert_allclose(pose["position"], t_wo[:3, 3], atol=1e-12)
    np.testing.assert_allclose(matrix_from_quaternion(pose["quaternion"]), t_wo[:3, :3], atol=1e-12)
    assert scene.candidates == {"on": ["rack"]}  # the receptacle
    scene.validate()
    # A label without an offset cannot use a tag pose: reported.
    bare = P.scene_from_detections([det], P.Catalogue.from_scene(SCENES / "dish_rack_medium.json"))
    assert "tag_offset" in bare.skipped[0].reason


def test_apriltag_pose_from_a_rendered_image() -> None:
    k = intrinsics(640, 480, 500.0)
    bitmap = apriltag_bitmap(7)
    assert bitmap.shape == (10, 10)
    rot = matrix_from_quaternion([0.95, 0.2, -0.15, 0.1])
    t_ct = np.eye(4)
    t_ct[:3, :3] = rot
    t_ct[:3, 3] = [0.05, -0.03, 0.6]
    img = render_tag(bitmap, 0.08, t_ct, k, 640, 480)
    t_wc = look_at([0.0, -0.5, 1.0], [0.0, 0.0, 0.7])
    (tag,) = P.detect_apriltags(img, k, 0.08, T_world_cam=t_wc)
    assert tag.tag_id == 7 and tag.family == "tag36h11"
    np.testing.assert_allclose(tag.T_cam_tag[:3, 3], t_ct[:3, 3], atol=0.003)
    cos = (np.trace(tag.T_cam_tag[:3, :3].T @ rot) - 1) / 2
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 1.5
    assert tag.T_world_tag is not None
    np.testing.assert_allclose(tag.T_world_tag, t_wc @ tag.T_cam_tag)


def test_no_tag_no_detection() -> None:
    k = intrinsics(320, 240, 300.0)
    assert P.detect_apriltags(np.full((240, 320), 128, np.uint8), k, 0.05) == []


def test_detector_protocol() -> None:
    class Fixed:
        def detect(self, image: np.ndarray, labels: list[str]) -> list[P.Detection]:
            return [P.Detection(labels[0], box=(0, 0, 1, 1))]

    assert isinstance(Fixed(), P.Detector)


def test_render_helpers_agree_with_the_scene() -> None:
    data = json.loads((SCENES / "dish_rack_medium.json").read_text())
    rack = data["objects"][1]
    boxes = boxes_of(rack["geometry"], pose_matrix(rack["pose"]))
    assert len(boxes) > 50


MALLOC_DEBUG = Path("/usr/lib/x86_64-linux-gnu/libc_malloc_debug.so.0")


@pytest.mark.skipif(not MALLOC_DEBUG.exists(), reason="needs glibc's libc_malloc_debug")
def test_apriltag_detectors_are_freed_without_touching_freed_memory() -> None:
    # pupil-apriltags' own Detector.__del__ frees the tag family before the detector that
    # still points at it; the heap corruption once aborted the test run far from here.
    # With freed memory poisoned, a use-after-free crashes this child at once.
    code = (
        "import numpy as np, gc\n"
        "from spots import perception as P\n"
        "K = np.array([[300.0, 0, 160], [0, 300, 120], [0, 0, 1]])\n"
        "for _ in range(3):\n"
        "    assert P.detect_apriltags(np.full((240, 320), 128, np.uint8), K, 0.05) == []\n"
        "    gc.collect()\n"
        "print('freed')\n"
    )
    env = dict(os.environ, LD_PRELOAD=str(MALLOC_DEBUG), MALLOC_CHECK_="3", MALLOC_PERTURB_="165")
    run = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0 and "freed" in run.stdout, (run.returncode, run.stderr[-2000:])
