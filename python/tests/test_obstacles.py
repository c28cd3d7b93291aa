"""Unknown obstacles: points no catalogue entry explains become fixed voxel-box obstacles,
and placements move away from them."""

from __future__ import annotations

import json

import numpy as np
import pytest
import spots
from conftest import SCENES
from render import boxes_of, intrinsics, look_at, pose_matrix, render_depth
from spots import perception as P

SCENE = SCENES / "dish_rack_medium.json"
#: The unknown box on the table: centre and full size.
BOX_CENTRE = np.array([-0.3, 0.1, 0.81])
BOX_SIZE = np.array([0.2, 0.2, 0.12])
RADIUS = 0.04  # of the target cylinder


def boxes_in(o: dict[str, object]) -> list[tuple[np.ndarray, np.ndarray]]:
    """World (min, max) of an obstacle's boxes."""
    c = np.asarray(o["pose"]["position"])  # type: ignore[index]
    out = []
    for part in o["geometry"]["parts"]:  # type: ignore[index]
        m = c + np.asarray(part["pose"]["position"])
        h = np.asarray(part["geometry"]["size"]) / 2
        out.append((m - h, m + h))
    return out


def test_obstacles_from_a_raw_cloud_cover_it() -> None:
    rng = np.random.default_rng(0)
    blob_a = rng.uniform([0, 0, 0.75], [0.1, 0.1, 0.85], (500, 3))
    blob_b = rng.uniform([0.5, 0, 0.75], [0.6, 0.05, 0.8], (300, 3))
    noise = np.array([[2.0, 2.0, 1.0], [2.0, 2.01, 1.0]])  # two stray points: dropped
    obs = P.obstacles_from_points(np.concatenate([blob_a, blob_b, noise]))
    assert [o["name"] for o in obs] == ["unknown_1", "unknown_2"]
    for o, pts in zip(obs, (blob_a, blob_b), strict=True):
        assert o["label"] == "unknown obstacle" and o["attributes"] == {"source": "unknown"}
        assert o["fixed"] is True
        bx = boxes_in(o)
        inside = [
            any(np.all(p >= lo - 1e-9) and np.all(p <= hi + 1e-9) for lo, hi in bx) for p in pts
        ]
        assert all(inside)
    # A coarser voxel gives fewer boxes; the same input the same output.
    coarse = P.obstacles_from_points(blob_a, voxel=0.05)
    assert len(coarse[0]["geometry"]["parts"]) < len(obs[0]["geometry"]["parts"])
    assert P.obstacles_from_points(blob_a) == P.obstacles_from_points(blob_a)
    assert P.obstacles_from_points(np.zeros((0, 3))) == []


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"voxel": 0.0}, "voxel"),
        ({"voxel": 2.0}, "voxel"),
        ({"cluster_distance": -1.0}, "cluster_distance"),
        ({"min_cluster_points": 0}, "min_cluster_points"),
    ],
)
def test_obstacle_options_are_checked(kw: dict[str, float], field: str) -> None:
    with pytest.raises(spots.SceneError) as e:
        P.obstacles_from_points(np.zeros((10, 3)), **kw)  # type: ignore[arg-type]
    assert e.value.field == field
    with pytest.raises(spots.SceneError) as e:
        P.obstacles_from_points(np.zeros((10, 2)))
    assert e.value.field == "points"


def observe(with_box: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    data = json.loads(SCENE.read_text())
    table = data["objects"][0]
    objects = [boxes_of(table["geometry"], pose_matrix(table.get("pose")))]
    if with_box:
        t = np.eye(4)
        t[:3, 3] = BOX_CENTRE
        objects.append(boxes_of({"type": "box", "size": BOX_SIZE.tolist()}, t))
    w, h = 320, 240
    k = intrinsics(w, h, 260.0)
    t_wc = look_at([0.9, -0.9, 1.5], [0.0, 0.0, 0.75])
    depth, ids = render_depth(objects, k, t_wc, w, h)
    return depth, ids, k, t_wc


def perceive(unknown: str, *, segment_box: bool = True) -> P.PerceivedScene:
    depth, ids, k, t_wc = observe(with_box=True)
    cat = P.Catalogue.from_scene(SCENE, tag_offsets={"table": np.eye(4)})
    # The table comes from its tag; the box is a segment the catalogue does not know (or,
    # with segment_box=False, no detector saw it at all).
    dets = [P.Detection("table", tag_pose=np.eye(4), mask=ids == 0)]
    if segment_box:
        dets.append(P.Detection("cardboard box", mask=ids == 1))
    scene = P.scene_from_detections(
        dets,
        cat,
        depth=depth,
        K=k,
        T_world_cam=t_wc,
        unknown=unknown,
        candidates_on=["table"],
        spacing=0.1,
    )
    scene.set_target(
        {"type": "cylinder", "radius": RADIUS, "length": 0.1},
        orientations=[{"name": "upright"}],
        mass=0.3,
    )
    return scene


def overlaps_box(xy: np.ndarray) -> np.ndarray:
    """Whether a target cylinder at each xy overlaps the unknown box's footprint."""
    lo, hi = BOX_CENTRE[:2] - BOX_SIZE[:2] / 2, BOX_CENTRE[:2] + BOX_SIZE[:2] / 2
    d = np.linalg.norm(np.maximum(np.maximum(lo - xy, xy - hi), 0.0), axis=1)
    return d < RADIUS


def test_an_unknown_box_becomes_an_obstacle_and_placements_avoid_it() -> None:
    scene = perceive("obstacles")
    assert [s.label for s in scene.skipped] == ["cardboard box"]
    names = [o["name"] for o in scene.objects]
    assert names == ["table", "unknown_1"], names
    ob = scene.object("unknown_1")
    assert ob["label"] == "unknown obstacle" and ob["attributes"] == {"source": "unknown"}
    assert scene.poses["unknown_1"] == "unknown"
    # The obstacle covers the box's top (to a voxel) and stands where the box does.
    bx = boxes_in(ob)
    top = max(hi[2] for _, hi in bx)
    assert BOX_CENTRE[2] + BOX_SIZE[2] / 2 - 1e-6 <= top <= BOX_CENTRE[2] + BOX_SIZE[2] / 2 + 0.021
    np.testing.assert_allclose(ob["pose"]["position"][:2], BOX_CENTRE[:2], atol=0.03)
    scene.validate()

    dropped = perceive("drop")
    assert [o["name"] for o in dropped.objects] == ["table"]

    with_ob = spots.verify(scene, reasoner="none", samples=8)
    without = spots.verify(dropped, reasoner="none", samples=8)
    print("with the obstacle:", with_ob, "without:", without)
    # Without the obstacle, stable placements are recommended inside the box ...
    stable_without = without.tested.positions[without.tested.stable]
    assert overlaps_box(stable_without[:, :2]).any()
    # ... with it, none of the returned poses overlaps it, and there are still some.
    stable_with = with_ob.tested.positions[with_ob.tested.stable]
    assert len(stable_with) > 0 and len(with_ob.candidates) > 0
    assert not overlaps_box(stable_with[:, :2]).any()
    assert not overlaps_box(with_ob.candidates.positions[:, :2]).any()
    assert with_ob.best is not None
    assert not overlaps_box(np.asarray([with_ob.best["position"][:2]])).any()


def test_residual_points_above_the_table_become_an_obstacle() -> None:
    # No detection covers the box: its points are residual, above the table, unexplained.
    scene = perceive("obstacles", segment_box=False)
    assert scene.skipped == []
    assert [o["name"] for o in scene.objects] == ["table", "unknown_1"]
    ob = scene.object("unknown_1")
    np.testing.assert_allclose(ob["pose"]["position"][:2], BOX_CENTRE[:2], atol=0.03)
    # The floor and the table legs are not above a support; the table top is explained.
    assert [o["name"] for o in perceive("drop", segment_box=False).objects] == ["table"]


def test_unknown_must_be_obstacles_or_drop() -> None:
    cat = P.Catalogue.from_scene(SCENE)
    with pytest.raises(spots.SceneError) as e:
        P.scene_from_detections([], cat, unknown="keep")
    assert e.value.field == "unknown"
