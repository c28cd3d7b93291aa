"""Real-to-sim helpers: RGB-D observations to a :class:`spots.Scene`.

The paper's front end: an open-vocabulary detector finds objects in the colour image, a
catalogue says which shipped asset each label is, and each object's pose comes from its
AprilTag or from the depth points inside its mask.

* :func:`depth_to_points`: a depth image through the intrinsics ``K`` and the extrinsics
  ``T_world_cam`` to world-frame points.
* :func:`support_points`: candidate points from an observed cloud.
* :func:`obstacles_from_points`: points no known object explains (or a raw ``(N, 3)``
  cloud, e.g. Open3D's ``np.asarray(pcd.points)``) to fixed unknown obstacles: Euclidean
  clusters, each a compound of voxel boxes.
* :class:`Catalogue` / :class:`Asset`: labels to shipped assets (e.g. from the scenes
  under ``assets/scenes``).
* :func:`scene_from_detections`: detections to a scene, with a report of what was skipped
  and why (unknown labels are reported, never guessed); what no known object explains
  becomes unknown obstacles.
* :func:`detect_apriltags`: AprilTag poses with ``pupil-apriltags``.
* :class:`Detector` (a protocol) and :class:`OwlVitDetector` (OWL-ViT through
  ``transformers``, the optional extra ``spots[owlvit]``).

Camera convention: the optical frame of OpenCV and ROS (x right, y down, z forward);
``K`` is the 3x3 pinhole matrix, ``T_world_cam`` the 4x4 pose of the camera in the world
(it maps camera-frame points to world points). World z is up, quaternions ``[w, x, y, z]``.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from . import _spots
from ._spots import PoseFit
from .errors import SceneError, check_int
from .poses import pose_dict
from .scene import Scene

__all__ = [
    "UNKNOWN_LABEL",
    "Asset",
    "Catalogue",
    "Detection",
    "Detector",
    "OwlVitDetector",
    "PerceivedScene",
    "Skipped",
    "TagDetection",
    "depth_to_points",
    "detect_apriltags",
    "fit_pose",
    "obstacles_from_points",
    "scene_from_detections",
    "support_points",
]

Array = npt.NDArray[np.float64]


# -- point clouds ---------------------------------------------------------------------


def _matrix(a: npt.ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    m = np.asarray(a, dtype=np.float64)
    if m.shape != shape:
        raise SceneError(f"expected shape {shape}, got {m.shape}", field=name)
    if not np.all(np.isfinite(m)):
        raise SceneError("must be finite", field=name)
    return m


def depth_to_points(
    depth: npt.ArrayLike,
    K: npt.ArrayLike,
    T_world_cam: npt.ArrayLike,
    *,
    mask: npt.ArrayLike | None = None,
    stride: int = 1,
    depth_scale: float = 1.0,
    max_depth: float = float("inf"),
) -> Array:
    """World-frame points ``(N, 3)`` of a depth image.

    Args:
        depth: ``(H, W)`` depth along the optical axis (z-depth, not ray length), in
            ``depth_scale`` metres per unit (``0.001`` for 16-bit millimetre images).
            Zero, negative, NaN and infinite pixels have no point.
        K: ``3x3`` intrinsics ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` (pixel centres at
            integer coordinates, as OpenCV).
        T_world_cam: ``4x4`` pose of the camera's optical frame in the world: a rigid
            transform (orthonormal rotation to 1e-6, last row ``[0, 0, 0, 1]``).
        mask: optional ``(H, W)`` boolean mask: only these pixels.
        stride: use every ``stride``-th row and column.
        max_depth: drop points farther than this (metres).

    Points come in row-major pixel order. The back-projection is ``spots-perception``'s
    (the Rust crate), so a Rust controller gets the same points.
    """
    d = np.asarray(depth)
    if d.ndim != 2:
        raise SceneError(f"expected a 2-D image, got shape {d.shape}", field="depth")
    k = _matrix(K, (3, 3), "K")
    t = _matrix(T_world_cam, (4, 4), "T_world_cam")
    if not isinstance(stride, int | np.integer) or stride < 1:
        raise SceneError(f"must be a positive integer, got {stride!r}", field="stride")
    if k[0, 0] <= 0 or k[1, 1] <= 0:
        raise SceneError("focal lengths K[0,0] and K[1,1] must be positive", field="K")
    z = d.astype(np.float64) * float(depth_scale)
    valid = np.isfinite(z) & (z > 0) & (z <= max_depth)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != d.shape:
            raise SceneError(f"shape {m.shape} differs from the depth's {d.shape}", field="mask")
        valid &= m
    if not math.isfinite(float(depth_scale)) or not float(depth_scale) > 0:
        raise SceneError(f"must be a positive number, got {depth_scale}", field="depth_scale")
    # The back-projection itself is spots-perception's (`_spots.depth_points`).
    zz = np.ascontiguousarray(np.where(valid, z, 0.0))
    out: Array = _spots.depth_points(
        zz, k.tolist(), t.tolist(), stride=int(stride), max_depth=float(max_depth)
    )
    return out


def support_points(points: npt.ArrayLike, *, spacing: float = 0.02) -> Array:
    """Candidate points from an observed cloud: the highest point in each ``spacing``-sized
    voxel (world z up), so every visible surface level gets points (a shelf's tiers, a
    rack's floor and its tines). Placement lowers the target onto each point and the
    rollouts judge it, so points on unsuitable surfaces just come out unstable.

    Returns ``(M, 3)``, ordered by voxel.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SceneError(f"expected shape (N, 3), got {p.shape}", field="points")
    if not spacing > 0:
        raise SceneError(f"must be positive, got {spacing}", field="spacing")
    out: Array = _spots.support_points(np.ascontiguousarray(p), spacing=float(spacing))
    return out


#: The label of every unknown obstacle (its ``attributes`` also have ``source: unknown``).
UNKNOWN_LABEL = "unknown obstacle"


def obstacles_from_points(
    points: npt.ArrayLike,
    *,
    voxel: float = 0.02,
    cluster_distance: float = 0.02,
    min_cluster_points: int = 30,
    base_z: float | None = None,
    prefix: str = "unknown",
) -> list[dict[str, Any]]:
    """Fixed unknown obstacles (scene-format object dicts) from world points ``(N, 3)``.

    Works on a raw cloud as well (Open3D: ``np.asarray(pcd.points)``). Points closer than
    ``cluster_distance`` metres share a cluster (Euclidean clustering); clusters of fewer
    than ``min_cluster_points`` points are sensor noise and dropped. Each cluster becomes a
    fixed object named ``{prefix}_{k}``, labelled ``"unknown obstacle"`` with the attribute
    ``{"source": "unknown"}``, whose geometry is a ``compound`` of boxes on a ``voxel``-sized
    grid anchored at the world origin: each occupied column from the cluster's lowest point
    (or ``base_z``) up to the top of its highest voxel, neighbouring columns of one height
    merged. The boxes cover every point; what lies under a seen surface is taken as solid.

    Limits: at most 1,000,000 points, 1,000 obstacles and 10,000 boxes each; ``voxel`` and
    ``cluster_distance`` from 0.001 to 1 m (``SceneError`` naming the argument otherwise).
    """
    p = _points(points, "points")
    check_int("min_cluster_points", min_cluster_points, 1, 1_000_000)
    texts = _spots.obstacles_from_points(
        p,
        voxel=float(voxel),
        cluster_distance=float(cluster_distance),
        min_cluster_points=min_cluster_points,
        base_z=None if base_z is None else float(base_z),
        prefix=prefix,
    )
    return [json.loads(t) for t in texts]


def _points(points: npt.ArrayLike, name: str) -> Array:
    try:
        p = np.ascontiguousarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SceneError(f"expected an (N, 3) array of numbers: {e}", field=name) from None
    if p.ndim == 1 and p.size == 0:
        p = p.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SceneError(f"expected shape (N, 3), got {p.shape}", field=name)
    return p


def fit_pose(
    asset: Asset,
    points: npt.ArrayLike,
    *,
    viewpoint: npt.ArrayLike | None = None,
    yaw_deg: float | None = None,
    max_points: int = 3000,
    iterations: int = 300,
) -> PoseFit:
    """The upright pose (yaw about world z and a translation) of ``asset`` that best
    explains observed world points ``(N, 3)`` of its surface: ICP against its exact
    collision geometry, from 24 yaws 15 degrees apart (or from ``yaw_deg`` only). Objects
    on tables and shelves stand upright; a tilted object needs a tag.

    ``viewpoint`` is the camera position ``(3,)`` in the world (``T_world_cam[:3, 3]``): with
    it the fit is point-to-plane, which lets flat faces slide into place. The points must
    be ones the camera saw.
    """
    try:
        p = np.ascontiguousarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SceneError(f"expected an (N, 3) array of numbers: {e}", field="points") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise SceneError(f"expected shape (N, 3), got {p.shape}", field="points")
    if yaw_deg is not None and not math.isfinite(yaw_deg):
        raise SceneError(f"must be finite, got {yaw_deg}", field="yaw_deg")
    check_int("max_points", max_points, 1, 1_000_000)
    check_int("iterations", iterations, 1, 100_000)
    view = None if viewpoint is None else _floats3(viewpoint)
    return _spots.fit_upright(
        json.dumps(asset.geometry),
        p,
        base_dir=asset.base_dir,
        viewpoint=view,
        yaw_deg=yaw_deg,
        max_points=max_points,
        iterations=iterations,
    )


def _floats3(v: npt.ArrayLike) -> list[float]:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise SceneError(f"expected 3 finite numbers, got {a.tolist()}", field="viewpoint")
    return [float(x) for x in a]


# -- detections and the catalogue -------------------------------------------------------


@dataclass
class Detection:
    """One detected object.

    Attributes:
        label: what the detector called it (looked up in the :class:`Catalogue`).
        box: ``(x0, y0, x1, y1)`` in pixels, if known.
        mask: ``(H, W)`` boolean mask, if known (better than a box: a box also holds the
            background).
        score: the detector's confidence.
        tag_pose: ``4x4`` pose of the object's AprilTag in the world, if it carries one.
        attributes: extra attributes for the reasoner (colour, ...), merged over the asset's.
    """

    label: str
    box: tuple[float, float, float, float] | None = None
    mask: npt.NDArray[np.bool_] | None = None
    score: float = 1.0
    tag_pose: Array | None = None
    attributes: dict[str, str] = field(default_factory=dict)


@runtime_checkable
class Detector(Protocol):
    """An open-vocabulary detector: finds objects named by free-text labels."""

    def detect(self, image: npt.NDArray[Any], labels: Sequence[str]) -> list[Detection]:
        """Detections in an ``(H, W, 3)`` RGB image, each labelled with one of ``labels``."""
        ...


def _absolute_files(geometry: Any, base: Path) -> Any:
    """A copy of a geometry with mesh and URDF paths (and URDF package folders) made
    absolute."""
    g = copy.deepcopy(geometry)

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if node.get("type") in ("mesh", "urdf") and "file" in node:
                node["file"] = str((base / node["file"]).resolve())
            if node.get("type") == "urdf" and isinstance(node.get("package_dirs"), list):
                node["package_dirs"] = [
                    str((base / d).resolve()) if isinstance(d, str) else d
                    for d in node["package_dirs"]
                ]
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(g)
    return g


def _norm(label: str) -> str:
    return " ".join(label.casefold().split())


@dataclass(frozen=True)
class Asset:
    """A known object: its geometry and physical properties, in its own frame.

    ``tag_offset`` is the ``4x4`` pose of its AprilTag in the object's frame
    (``T_object_tag``), when it carries one. ``orientations`` are set for assets that can be
    the target (the object the robot holds).
    """

    label: str
    name: str
    geometry: dict[str, Any]
    base_dir: Path
    attributes: dict[str, str] = field(default_factory=dict)
    fixed: bool = True
    receptacle: bool = False
    regions: list[dict[str, Any]] = field(default_factory=list)
    physical: dict[str, float] = field(default_factory=dict)
    orientations: list[dict[str, Any]] | None = None
    tag_offset: Array | None = None


class Catalogue:
    """Labels to assets. Labels match exactly, ignoring case and repeated spaces; nothing
    is matched by similarity (an unknown label is reported, not guessed)."""

    def __init__(self, assets: Iterable[Asset]) -> None:
        self._assets: dict[str, Asset] = {}
        for a in assets:
            key = _norm(a.label)
            if not key:
                raise SceneError(f"asset {a.name!r} has an empty label", field="label")
            if key in self._assets:
                raise SceneError(f"two assets have the label {a.label!r}", field="label")
            self._assets[key] = a

    @classmethod
    def from_scene(
        cls,
        path: str | Path,
        *,
        tag_offsets: Mapping[str, npt.ArrayLike] | None = None,
        include_target: bool = True,
    ) -> Catalogue:
        """Every object (and the target) of a shipped scene file, by label. The scene is
        validated first. ``tag_offsets`` maps labels to ``T_object_tag``."""
        p = Path(path)
        Scene.load(p).validate()
        data = json.loads(p.read_text(encoding="utf-8"))
        base = p.parent.resolve()
        offsets = {
            _norm(k): _matrix(v, (4, 4), f"tag_offsets[{k!r}]")
            for k, v in (tag_offsets or {}).items()
        }
        assets: list[Asset] = []
        for o in data["objects"]:
            label = o.get("label") or o["name"]
            assets.append(
                Asset(
                    label=label,
                    name=o["name"],
                    geometry=_absolute_files(o["geometry"], base),
                    base_dir=base,
                    attributes=dict(o.get("attributes", {})),
                    fixed=o.get("fixed", True),
                    receptacle=o.get("receptacle", False),
                    regions=list(o.get("regions", [])),
                    physical={
                        k: o[k] for k in ("mass", "density", "friction", "restitution") if k in o
                    },
                    tag_offset=offsets.get(_norm(label)),
                )
            )
        if include_target:
            t = data["target"]
            label = t.get("label") or t.get("name", "target")
            assets.append(
                Asset(
                    label=label,
                    name=t.get("name", "target"),
                    geometry=_absolute_files(t["geometry"], base),
                    base_dir=base,
                    attributes=dict(t.get("attributes", {})),
                    fixed=False,
                    physical={
                        k: t[k] for k in ("mass", "density", "friction", "restitution") if k in t
                    },
                    orientations=list(t["orientations"]),
                    tag_offset=offsets.get(_norm(label)),
                )
            )
        return cls(assets)

    def get(self, label: str) -> Asset | None:
        """The asset with this label, or None."""
        return self._assets.get(_norm(label))

    @property
    def labels(self) -> list[str]:
        """The labels, as the assets spell them."""
        return [a.label for a in self._assets.values()]

    def __contains__(self, label: object) -> bool:
        return isinstance(label, str) and _norm(label) in self._assets

    def __len__(self) -> int:
        return len(self._assets)


@dataclass(frozen=True)
class Skipped:
    """A detection that did not become an object, and why."""

    index: int
    label: str
    reason: str


class PerceivedScene(Scene):
    """A :class:`Scene` built from detections, with what was left out and how each object
    was posed (``"tag"``, or the depth fit)."""

    skipped: list[Skipped]
    poses: dict[str, PoseFit | str]

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.skipped = []
        self.poses = {}


def scene_from_detections(
    detections: Sequence[Detection],
    catalogue: Catalogue,
    *,
    depth: npt.ArrayLike | None = None,
    K: npt.ArrayLike | None = None,
    T_world_cam: npt.ArrayLike | None = None,
    target: str | None = None,
    candidates_on: Sequence[str] | None = None,
    spacing: float | None = None,
    yaw_deg: Sequence[float] | None = None,
    instruction: str = "",
    params: Mapping[str, Any] | None = None,
    depth_scale: float = 1.0,
    min_points: int = 50,
    max_rms: float = 0.005,
    unknown: str = "obstacles",
    voxel: float = 0.02,
    cluster_distance: float = 0.02,
    min_cluster_points: int = 30,
    explained_distance: float = 0.01,
) -> PerceivedScene:
    """Turns detections into a scene.

    Each detection's label is looked up in ``catalogue``; an unknown label is skipped and
    reported in ``.skipped``. Its pose comes from ``tag_pose`` (with the asset's
    ``tag_offset``), or else from the depth points inside its mask (or box) through
    :func:`fit_pose`. A fit with fewer than ``min_points`` points, or whose RMS distance to
    the surface is above ``max_rms`` metres, is skipped and reported, not kept.

    Args:
        depth, K, T_world_cam: the depth image and camera (see :func:`depth_to_points`);
            needed for detections without a tag.
        target: the label of the object the robot holds (an asset with orientations).
        candidates_on: labels or names of the objects to sample candidates on; default:
            the receptacles found, else every fixed object.
        spacing, yaw_deg: as :meth:`Scene.candidates_on`.
        instruction, params: copied into the scene.
        unknown: ``"obstacles"`` (default): with a depth image, the points that no posed
            object explains become fixed unknown obstacles (:func:`obstacles_from_points`
            with ``voxel``, ``cluster_distance`` and ``min_cluster_points``), so nothing is
            placed inside a real object the catalogue does not know. Those points are the
            ones of detections that match no catalogue entry or were skipped, and those in
            no detection's region that lie above a posed fixed object (a support; floors
            and walls stay out), each kept only when farther than ``explained_distance``
            metres from every posed object. Their ``poses`` entry is ``"unknown"``.
            ``"drop"``: such points are left out (the behaviour before obstacles).

    Object names are the assets' names, with ``_2``, ``_3``... for repeats.
    """
    if unknown not in ("obstacles", "drop"):
        raise SceneError(f"must be 'obstacles' or 'drop', got {unknown!r}", field="unknown")
    scene = PerceivedScene(params=params, instruction=instruction)
    unexplained: list[Array] = []
    regions: list[npt.NDArray[np.bool_]] = []
    d_arr = np.asarray(depth) if depth is not None else None
    k_arr = _matrix(K, (3, 3), "K") if K is not None else None
    t_arr = _matrix(T_world_cam, (4, 4), "T_world_cam") if T_world_cam is not None else None
    used: dict[str, int] = {}
    by_label: dict[str, list[str]] = {}
    for i, det in enumerate(detections):
        asset = catalogue.get(det.label)
        if asset is None:
            scene.skipped.append(Skipped(i, det.label, "label not in the catalogue"))
            if d_arr is not None and k_arr is not None and t_arr is not None:
                region = _region(det, d_arr.shape, i)
                if region is not None:
                    regions.append(region)
                    unexplained.append(
                        depth_to_points(d_arr, k_arr, t_arr, mask=region, depth_scale=depth_scale)
                    )
            continue
        how: PoseFit | str
        if det.tag_pose is not None:
            if asset.tag_offset is None:
                scene.skipped.append(
                    Skipped(i, det.label, "has a tag pose but its asset has no tag_offset")
                )
                continue
            tag = _matrix(det.tag_pose, (4, 4), f"detections[{i}].tag_pose")
            pose = tag @ np.linalg.inv(asset.tag_offset)
            how = "tag"
        else:
            if d_arr is None or k_arr is None or t_arr is None:
                scene.skipped.append(
                    Skipped(i, det.label, "no tag pose and no depth image to fit a pose to")
                )
                continue
            region = _region(det, d_arr.shape, i)
            if region is None:
                scene.skipped.append(Skipped(i, det.label, "has neither a mask nor a box"))
                continue
            regions.append(region)
            pts = depth_to_points(d_arr, k_arr, t_arr, mask=region, depth_scale=depth_scale)
            if len(pts) < min_points:
                unexplained.append(pts)
                scene.skipped.append(
                    Skipped(i, det.label, f"only {len(pts)} depth points (need {min_points})")
                )
                continue
            fit = fit_pose(asset, pts, viewpoint=t_arr[:3, 3])
            if not fit.rms <= max_rms:
                unexplained.append(pts)
                scene.skipped.append(
                    Skipped(
                        i,
                        det.label,
                        f"pose fit RMS {fit.rms * 1000:.1f} mm is above max_rms "
                        f"{max_rms * 1000:.1f} mm",
                    )
                )
                continue
            pose = np.asarray(fit.matrix())
            how = fit
        n = used.get(asset.name, 0) + 1
        used[asset.name] = n
        name = asset.name if n == 1 else f"{asset.name}_{n}"
        scene.add_object(
            name,
            asset.geometry,
            pose=pose_dict(pose),
            label=asset.label,
            attributes={**asset.attributes, **det.attributes},
            fixed=asset.fixed,
            receptacle=asset.receptacle,
            regions=asset.regions,
            **asset.physical,
        )
        scene.poses[name] = how
        by_label.setdefault(_norm(asset.label), []).append(name)

    if unknown == "obstacles" and d_arr is not None and k_arr is not None and t_arr is not None:
        _add_obstacles(
            scene,
            unexplained,
            regions,
            (d_arr, k_arr, t_arr, depth_scale),
            voxel=voxel,
            cluster_distance=cluster_distance,
            min_cluster_points=min_cluster_points,
            explained_distance=explained_distance,
        )

    if target is not None:
        t = catalogue.get(target)
        if t is None or t.orientations is None:
            raise SceneError(
                f"{target!r} is not a catalogue asset with orientations", field="target"
            )
        scene.set_target(
            t.geometry,
            orientations=t.orientations,
            name=t.name,
            label=t.label,
            attributes=t.attributes,
            **t.physical,
        )

    if candidates_on is None:
        on = [o["name"] for o in scene.objects if o.get("receptacle") or o.get("regions")]
        if not on:
            on = [o["name"] for o in scene.objects if o.get("fixed", True)]
    else:
        on = []
        for key in candidates_on:
            names = by_label.get(_norm(key))
            if names:
                on.extend(names)
            elif any(o["name"] == key for o in scene.objects):
                on.append(key)
            else:
                raise SceneError(
                    f"no detected object is called or labelled {key!r}", field="candidates_on"
                )
    if on:
        scene.candidates_on(on, spacing=spacing, yaw_deg=yaw_deg)
    return scene


def _add_obstacles(
    scene: PerceivedScene,
    unexplained: list[Array],
    regions: list[npt.NDArray[np.bool_]],
    view: tuple[npt.NDArray[Any], Array, Array, float],
    *,
    voxel: float,
    cluster_distance: float,
    min_cluster_points: int,
    explained_distance: float,
) -> None:
    """Adds the unknown obstacles of :func:`scene_from_detections` to ``scene``."""
    d_arr, k_arr, t_arr, depth_scale = view
    free = np.ones(d_arr.shape, dtype=bool)
    for r in regions:
        free &= ~r
    residual = depth_to_points(d_arr, k_arr, t_arr, mask=free, depth_scale=depth_scale)
    unknown_pts = np.concatenate(unexplained) if unexplained else np.zeros((0, 3))
    pts = _spots.unexplained_points(
        [json.dumps(o) for o in scene.objects],
        np.ascontiguousarray(unknown_pts),
        np.ascontiguousarray(residual),
        base_dir=Path.cwd(),
        distance=float(explained_distance),
    )
    names = {o["name"] for o in scene.objects}
    prefix = "unknown"
    while any(n.startswith(prefix) for n in names):
        prefix += "_"
    for o in obstacles_from_points(
        pts,
        voxel=voxel,
        cluster_distance=cluster_distance,
        min_cluster_points=min_cluster_points,
        prefix=prefix,
    ):
        scene.add_object(
            o["name"],
            o["geometry"],
            pose=o["pose"],
            label=o["label"],
            attributes=o["attributes"],
            fixed=True,
        )
        scene.poses[o["name"]] = "unknown"


def _region(det: Detection, shape: tuple[int, ...], i: int) -> npt.NDArray[np.bool_] | None:
    if det.mask is not None:
        m = np.asarray(det.mask, dtype=bool)
        if m.shape != shape:
            raise SceneError(
                f"shape {m.shape} differs from the depth's {shape}", field=f"detections[{i}].mask"
            )
        return m
    if det.box is not None:
        x0, y0, x1, y1 = det.box
        m = np.zeros(shape[:2], dtype=bool)
        m[
            max(int(np.floor(y0)), 0) : max(int(np.ceil(y1)), 0),
            max(int(np.floor(x0)), 0) : max(int(np.ceil(x1)), 0),
        ] = True
        return m
    return None


# -- AprilTags --------------------------------------------------------------------------


@dataclass(frozen=True)
class TagDetection:
    """One AprilTag: its id, corners in pixels and pose.

    ``T_cam_tag`` is the tag's pose in the camera's optical frame, in the AprilTag library's
    tag frame (origin at the tag centre, x right and y down as the tag is printed, z into
    the tag). ``T_world_tag`` is the same in the world, when ``T_world_cam`` was given.
    """

    tag_id: int
    family: str
    corners: Array
    center: Array
    T_cam_tag: Array
    T_world_tag: Array | None
    decision_margin: float
    pose_error: float


#: The tag families ``pupil-apriltags`` detects.
APRILTAG_FAMILIES = (
    "tag36h11",
    "tag25h9",
    "tag16h5",
    "tagCircle21h7",
    "tagCircle49h12",
    "tagStandard41h12",
    "tagStandard52h13",
    "tagCustom48h12",
)


def detect_apriltags(
    image: npt.ArrayLike,
    K: npt.ArrayLike,
    tag_size: float,
    *,
    T_world_cam: npt.ArrayLike | None = None,
    family: str = "tag36h11",
    quad_decimate: float = 1.0,
) -> list[TagDetection]:
    """Detects AprilTags and their poses with ``pupil-apriltags``.

    Args:
        image: ``(H, W)`` grayscale or ``(H, W, 3)`` RGB, uint8.
        K: ``3x3`` intrinsics.
        tag_size: the edge length of the tag's black square, metres.
        T_world_cam: the camera pose, to also give ``T_world_tag``.
        family: tag family (``tag36h11`` by default).
    """
    try:
        import pupil_apriltags
    except ImportError as e:  # pragma: no cover - a dependency of the test setup
        raise ImportError(
            "detect_apriltags needs pupil-apriltags: pip install pupil-apriltags"
        ) from e
    img = np.asarray(image)
    if not (isinstance(quad_decimate, int | float) and 1.0 <= quad_decimate <= 16.0):
        raise SceneError(
            f"must be a number from 1 to 16, got {quad_decimate!r}", field="quad_decimate"
        )
    if (
        not isinstance(family, str)
        or not family.split()
        or any(f not in APRILTAG_FAMILIES for f in family.split())
    ):
        raise SceneError(
            f"unknown family {family!r}; expected one of {', '.join(APRILTAG_FAMILIES)}",
            field="family",
        )
    # The detector itself crashes the interpreter on tiny images (SIGFPE on 0x0, SIGSEGV
    # on 1x1), so the size is checked first: no tag fits in fewer than 8 decimated pixels.
    if img.ndim in (2, 3):
        h, w = img.shape[:2]
        if min(h, w) < 16 or min(h, w) / quad_decimate < 8:
            raise SceneError(
                f"image is {h}x{w} pixels; it needs at least 16 on each side and 8 after "
                f"quad_decimate={quad_decimate}",
                field="image",
            )
        if h * w > 100_000_000:
            raise SceneError(f"image is {h}x{w} pixels; the limit is 100 megapixels", field="image")
    if img.ndim == 3 and img.shape[2] == 3:
        img = (img[..., 0] * 0.299 + img[..., 1] * 0.587 + img[..., 2] * 0.114).round()
    if img.ndim != 2:
        raise SceneError(f"expected (H, W) or (H, W, 3), got {img.shape}", field="image")
    gray = np.ascontiguousarray(np.clip(img, 0, 255).astype(np.uint8))
    k = _matrix(K, (3, 3), "K")
    if not (isinstance(tag_size, int | float) and math.isfinite(tag_size) and tag_size > 0):
        raise SceneError(f"must be a positive number of metres, got {tag_size!r}", field="tag_size")
    t_wc = _matrix(T_world_cam, (4, 4), "T_world_cam") if T_world_cam is not None else None
    det = pupil_apriltags.Detector(families=family, quad_decimate=quad_decimate)
    try:
        found = det.detect(
            gray,
            estimate_tag_pose=True,
            camera_params=(k[0, 0], k[1, 1], k[0, 2], k[1, 2]),
            tag_size=tag_size,
        )
    finally:
        _destroy_detector(det)
    out = []
    for f in found:
        t = np.eye(4)
        t[:3, :3] = np.asarray(f.pose_R, dtype=np.float64)
        t[:3, 3] = np.asarray(f.pose_t, dtype=np.float64).reshape(3)
        out.append(
            TagDetection(
                tag_id=int(f.tag_id),
                family=str(
                    f.tag_family.decode() if isinstance(f.tag_family, bytes) else f.tag_family
                ),
                corners=np.asarray(f.corners, dtype=np.float64),
                center=np.asarray(f.center, dtype=np.float64),
                T_cam_tag=t,
                T_world_tag=None if t_wc is None else t_wc @ t,
                decision_margin=float(f.decision_margin),
                pose_error=float(f.pose_err),
            )
        )
    return out


def _destroy_detector(det: Any) -> None:
    """Frees a ``pupil_apriltags.Detector`` in the order the C library needs.

    ``Detector.__del__`` (pupil-apriltags 1.0.4) frees the tag families before the
    detector, and ``apriltag_detector_destroy`` then writes into the freed families: a
    use-after-free that corrupts the heap and aborts the process later, somewhere else.
    Here the detector goes first, then its families, and ``__del__`` is left nothing to do.
    The detections ``detect`` returned are Python copies, so they stay valid.
    """
    ptr = getattr(det, "tag_detector_ptr", None)
    families = getattr(det, "tag_families", None)
    libc = getattr(det, "libc", None)
    if ptr is None or libc is None or not isinstance(families, dict):
        return  # not the layout this was written for: leave it to the library
    det.tag_detector_ptr = None
    libc.apriltag_detector_destroy.restype = None
    libc.apriltag_detector_destroy(ptr)
    for name, tf in families.items():
        destroy = getattr(libc, f"{name}_destroy")
        destroy.restype = None
        destroy(tf)
    det.tag_families = {}


# -- OWL-ViT ----------------------------------------------------------------------------


class OwlVitDetector:
    """OWL-ViT open-vocabulary detection through ``transformers`` (extra ``spots[owlvit]``).

    Real use needs the published weights, e.g.
    ``OwlVitDetector.from_pretrained("google/owlvit-base-patch32")`` (downloaded by
    ``transformers`` from the Hugging Face hub, or a local copy of them). Any
    ``OwlViTForObjectDetection`` and ``OwlViTProcessor`` pair works, which is how the tests
    run the real code path with a tiny randomly initialised model.
    """

    def __init__(self, model: Any, processor: Any, *, threshold: float = 0.1) -> None:
        self.model = model
        self.processor = processor
        self.threshold = threshold

    @classmethod
    def from_pretrained(cls, name_or_path: str, *, threshold: float = 0.1) -> OwlVitDetector:
        """Loads a published OWL-ViT checkpoint (a hub name or a local folder)."""
        from transformers import OwlViTForObjectDetection, OwlViTProcessor

        model = OwlViTForObjectDetection.from_pretrained(name_or_path)
        processor = OwlViTProcessor.from_pretrained(name_or_path)
        return cls(model.eval(), processor, threshold=threshold)

    def detect(self, image: npt.NDArray[Any], labels: Sequence[str]) -> list[Detection]:
        """Boxes (pixels) with scores above ``threshold``, one label each."""
        import torch

        if not labels:
            return []
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] != 3:
            raise SceneError(f"expected an (H, W, 3) RGB image, got {img.shape}", field="image")
        inputs = self.processor(text=[list(labels)], images=img, return_tensors="pt")
        with torch.no_grad():
            outputs = self.model(**inputs)
        h, w = img.shape[:2]
        post = getattr(self.processor, "post_process_grounded_object_detection", None)
        sizes = torch.tensor([[h, w]])
        if post is not None:
            res = post(
                outputs=outputs,
                threshold=self.threshold,
                target_sizes=sizes,
                text_labels=[list(labels)],
            )[0]
        else:  # older transformers
            res = self.processor.post_process_object_detection(
                outputs=outputs, threshold=self.threshold, target_sizes=sizes
            )[0]
        out = []
        for box, score, lab in zip(res["boxes"], res["scores"], res["labels"], strict=True):
            x0, y0, x1, y1 = (float(v) for v in box.tolist())
            out.append(
                Detection(
                    label=labels[int(lab)],
                    box=(max(x0, 0.0), max(y0, 0.0), min(x1, float(w)), min(y1, float(h))),
                    score=float(score),
                )
            )
        return out
