"""Poses and rotations at the Python boundary, in the forms their users write them.

SPOTS's own order is ``[w, x, y, z]`` (scalar first, MuJoCo's); ROS, scipy and Eigen's
``coeffs()`` write ``[x, y, z, w]``. So that nobody has to remember which, a rotation may be
given explicitly:

- ``{"wxyz": [w, x, y, z]}`` or ``{"xyzw": [x, y, z, w]}``;
- a 3x3 rotation matrix;
- a ``scipy.spatial.transform.Rotation`` (one rotation; read with ``scalar_first=True``
  semantics, so its ``[x, y, z, w]`` is never mistaken for ours);
- a bare 4-vector, which is ``[w, x, y, z]``. Exactly ``[0, 0, 0, 1]`` is ROS's identity
  read in the wrong order (as ``[w, x, y, z]`` it is a half turn about z): it works as
  written, with a :class:`QuaternionOrderWarning`; write ``{"xyzw": [0, 0, 0, 1]}`` or
  ``{"wxyz": [0, 0, 0, 1]}`` to say which is meant.

A pose is a dict ``{"position": [x, y, z]}`` plus one of ``quaternion`` (``[w, x, y, z]``,
the scene format's own key), ``wxyz``, ``xyzw``, ``rotation`` (any rotation above) or
``rpy_deg``; a 4x4 homogeneous matrix; or a ``(position, rotation)`` pair.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .errors import SceneError
from .transforms import quaternion_from_matrix

__all__ = [
    "Pose",
    "QuaternionOrderWarning",
    "RotationLike",
    "orientation_dict",
    "pose_dict",
    "quaternion_wxyz",
]


class QuaternionOrderWarning(UserWarning):
    """A bare quaternion that looks like it was written in ROS's ``[x, y, z, w]`` order."""


@runtime_checkable
class ScipyRotation(Protocol):
    """What SPOTS uses of ``scipy.spatial.transform.Rotation`` (no import of scipy)."""

    def as_quat(self, canonical: bool = ...) -> npt.NDArray[np.float64]: ...
    def as_matrix(self) -> npt.NDArray[np.float64]: ...


#: A rotation in any of the forms above.
RotationLike = (
    Mapping[str, Sequence[float] | npt.NDArray[np.float64]]
    | Sequence[float]
    | Sequence[Sequence[float]]
    | npt.NDArray[np.float64]
    | ScipyRotation
)

#: A pose in any of the forms above.
Pose = Mapping[str, Any] | npt.NDArray[np.float64] | tuple[Sequence[float], RotationLike]

_ROTATION_KEYS = ("quaternion", "wxyz", "xyzw", "rotation", "rpy_deg")


def _finite(a: npt.NDArray[np.float64], field: str) -> None:
    if not np.all(np.isfinite(a)):
        raise SceneError("must be finite numbers", field=field)


def _unit(q: npt.NDArray[np.float64], field: str) -> list[float]:
    _finite(q, field)
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise SceneError("a quaternion must not be zero", field=field)
    return [float(x) for x in q / n]


def _vector(v: Any, n: int, field: str) -> npt.NDArray[np.float64]:
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise SceneError(f"expected {n} numbers, got {type(v).__name__}", field=field) from None
    if a.shape != (n,):
        raise SceneError(f"expected {n} numbers, got shape {a.shape}", field=field)
    _finite(a, field)
    return a


def _from_matrix(m: npt.NDArray[np.float64], field: str) -> list[float]:
    _finite(m, field)
    if not np.allclose(m @ m.T, np.eye(3), atol=1e-6) or np.linalg.det(m) <= 0:
        raise SceneError(
            "a 3x3 rotation matrix must be orthonormal with determinant +1", field=field
        )
    return _unit(quaternion_from_matrix(m), field)


def quaternion_wxyz(value: Any, field: str = "rotation") -> list[float]:
    """The unit quaternion ``[w, x, y, z]`` of a rotation given in any form of
    :data:`RotationLike`, or a :class:`spots.SceneError` naming ``field``."""
    if isinstance(value, ScipyRotation):
        rot: Any = value  # scipy's own type: `single`, `len` and `scalar_first` vary by version
        if getattr(rot, "single", True) is False:
            raise SceneError(
                f"expected one rotation, got a scipy Rotation holding {len(rot)}",
                field=field,
            )
        try:
            q = np.asarray(rot.as_quat(scalar_first=True), dtype=np.float64)
        except TypeError:  # scipy < 1.14 has no scalar_first: its order is [x, y, z, w].
            q = np.asarray(rot.as_quat(), dtype=np.float64)[[3, 0, 1, 2]]
        return _unit(q.reshape(4), field)
    if isinstance(value, Mapping):
        keys = set(value) & {"wxyz", "xyzw"}
        if len(keys) != 1 or len(value) != 1:
            raise SceneError(
                'expected {"wxyz": [w, x, y, z]} or {"xyzw": [x, y, z, w]}, '
                f"got keys {sorted(map(str, value))}",
                field=field,
            )
        (key,) = keys
        q = _vector(value[key], 4, f"{field}.{key}")
        return _unit(q if key == "wxyz" else q[[3, 0, 1, 2]], f"{field}.{key}")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.shape == (3, 3):
        return _from_matrix(a, field)
    if a.shape == (4,):
        _finite(a, field)
        if a[0] == 0 and a[1] == 0 and a[2] == 0 and abs(a[3]) == 1:
            warnings.warn(
                f"{field}: [0, 0, 0, 1] read as [w, x, y, z] is a half turn about z; if you "
                'meant ROS\'s identity ([x, y, z, w]), write {"xyzw": [0, 0, 0, 1]} '
                '(or {"wxyz": [0, 0, 0, 1]} to keep the half turn without this warning)',
                QuaternionOrderWarning,
                stacklevel=3,
            )
        return _unit(a, field)
    raise SceneError(
        "expected a rotation: [w, x, y, z], {'wxyz': ...}, {'xyzw': ...}, a 3x3 matrix or a "
        f"scipy Rotation; got {type(value).__name__}" + (f" of shape {a.shape}" if a.size else ""),
        field=field,
    )


def pose_dict(pose: Pose | None, field: str = "pose") -> dict[str, Any]:
    """A pose in the scene format's form (``position`` and ``quaternion`` ``[w, x, y, z]``,
    or ``rpy_deg``), from any form of :data:`Pose`; errors name ``field``."""
    if pose is None:
        return {"position": [0.0, 0.0, 0.0]}
    if isinstance(pose, Mapping):
        out: dict[str, Any] = {}
        given = [k for k in _ROTATION_KEYS if k in pose]
        if len(given) > 1:
            raise SceneError(f"give one rotation, got {given}", field=field)
        for k, v in pose.items():
            if k == "position":
                out["position"] = [float(x) for x in _vector(v, 3, f"{field}.position")]
            elif k == "quaternion":
                out["quaternion"] = quaternion_wxyz(v, f"{field}.quaternion")
            elif k in ("wxyz", "xyzw"):
                out["quaternion"] = quaternion_wxyz({k: v}, field)
            elif k == "rotation":
                out["quaternion"] = quaternion_wxyz(v, f"{field}.rotation")
            elif k == "rpy_deg":
                out["rpy_deg"] = [float(x) for x in _vector(v, 3, f"{field}.rpy_deg")]
            else:
                # Unknown keys go to the core, which rejects them by name.
                out[str(k)] = v
        return out
    if isinstance(pose, tuple) and len(pose) == 2:
        pos, rot = pose
        return {
            "position": [float(x) for x in _vector(pos, 3, f"{field}[0] (position)")],
            "quaternion": quaternion_wxyz(rot, f"{field}[1] (rotation)"),
        }
    try:
        m = np.asarray(pose, dtype=np.float64)
    except (TypeError, ValueError):
        m = np.empty(0)
    if m.shape == (4, 4):
        _finite(m, field)
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0]):
            raise SceneError("a 4x4 pose matrix's last row must be [0, 0, 0, 1]", field=field)
        return {
            "position": [float(x) for x in m[:3, 3]],
            "quaternion": _from_matrix(m[:3, :3], field),
        }
    raise SceneError(
        "expected a pose: {'position': ..., 'quaternion' | 'wxyz' | 'xyzw' | 'rotation' | "
        "'rpy_deg': ...}, a 4x4 matrix, or a (position, rotation) pair; got "
        f"{type(pose).__name__}" + (f" of shape {m.shape}" if m.size else ""),
        field=field,
    )


def orientation_dict(o: Any, field: str) -> dict[str, Any]:
    """An allowed orientation of the target in the scene format's form: a dict with an
    optional ``name`` and one rotation key (as in :func:`pose_dict`), or a bare rotation."""
    if isinstance(o, Mapping) and not (set(o) <= {"wxyz", "xyzw"} and len(o) == 1):
        out: dict[str, Any] = {}
        rest = {k: v for k, v in o.items() if k != "name"}
        if "name" in o:
            out["name"] = o["name"]
        if rest:
            out.update(pose_dict(rest, field))
        return out
    return {"quaternion": quaternion_wxyz(o, field)}
