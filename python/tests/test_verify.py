"""spots.verify: inputs, numpy outputs, determinism, errors, the GIL, and the CLI's answer."""

from __future__ import annotations

import json
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import spots
from conftest import REPO, SCENES, cli_binary, small_scene


def test_import_and_version() -> None:
    assert spots.__version__ == spots._spots.__version__
    assert "rapier" in spots.backend_names()
    assert set(spots.reasoner_names()) >= {"embedded", "llm", "none"}


def test_verify_dict_returns_numpy_arrays(scene_dict: dict[str, Any]) -> None:
    r = spots.verify(scene_dict, samples=5)
    c = r.candidates
    n = len(c)
    assert 1 <= n <= 5
    assert c.positions.shape == (n, 3) and c.positions.dtype == np.float64
    assert c.quaternions.shape == (n, 4)
    assert c.stability.shape == (n,) and c.density.shape == (n,)
    np.testing.assert_allclose(np.linalg.norm(c.quaternions, axis=1), 1.0, atol=1e-9)
    # A flat block on a table: identity orientation, [w, x, y, z] with w first.
    np.testing.assert_allclose(np.abs(c.quaternions[:, 0]), 1.0, atol=1e-6)
    # Resting on the table top (z = 0.75) with its centre 0.025 above, plus the gap.
    np.testing.assert_allclose(c.positions[:, 2], 0.777, atol=0.002)
    # Best first by density.
    assert np.all(np.diff(c.density) <= 1e-12)
    rec = c.records
    assert len(rec) == n and rec[0]["orientation"] == "flat"
    assert c[0] == rec[0] and c[-1] == rec[-1]
    with pytest.raises(IndexError):
        c[n]
    assert r.best == rec[0]


def test_tested_candidates_and_stats(scene_dict: dict[str, Any]) -> None:
    r = spots.verify(scene_dict)
    t = r.tested
    assert len(t) == 81 == r.stats["tested"]
    assert t.points.shape == (81, 3)
    assert t.stable.dtype == np.bool_
    assert int(t.stable.sum()) == r.stats["stable"]
    # Points off the 0.6 m table have no support: no start pose, NaN rows.
    off = np.max(np.abs(t.points[:, :2]), axis=1) > 0.35
    assert off.any()
    assert np.all(np.isnan(t.positions[off]))
    assert not t.stable[off].any()
    ends = {rec["end"] for rec, o in zip(t.records, off, strict=True) if o}
    assert ends == {"no_support"}
    assert r.stats["backend"] == "rapier"
    assert r.reasoning is None  # no receptacles: no reasoner, as the CLI
    assert r.params["seed"] == 0


def test_path_dict_and_scene_agree() -> None:
    path = SCENES / "dish_rack_large.json"
    a = spots.verify(path, reasoner="none", samples=3)
    b = spots.verify(spots.Scene.load(path), reasoner="none", samples=3)
    data = json.loads(path.read_text())
    # A dict resolves relative mesh paths against the current directory, so give it
    # absolute ones.
    data["target"]["geometry"]["file"] = str(SCENES / data["target"]["geometry"]["file"])
    c = spots.verify(data, reasoner="none", samples=3)
    for other in (b, c):
        np.testing.assert_array_equal(a.candidates.positions, other.candidates.positions)
        np.testing.assert_array_equal(a.tested.stable, other.tested.stable)


def test_same_result_for_any_thread_count(scene_dict: dict[str, Any]) -> None:
    one = spots.verify(scene_dict, threads=1, seed=3)
    two = spots.verify(scene_dict, threads=2, seed=3)
    assert one.stats["threads"] == 1 and two.stats["threads"] == 2
    np.testing.assert_array_equal(one.candidates.positions, two.candidates.positions)
    np.testing.assert_array_equal(one.tested.stability, two.tested.stability)


def test_seed_and_samples_override(scene_dict: dict[str, Any]) -> None:
    r = spots.verify(scene_dict, seed=7, samples=2)
    assert r.params["seed"] == 7 and r.params["samples"] == 2
    assert len(r.candidates) <= 2


def test_arguments_after_the_scene_are_keyword_only(scene_dict: dict[str, Any]) -> None:
    with pytest.raises(TypeError):
        spots.verify(scene_dict, "rapier")  # type: ignore[misc]


def test_to_json_is_the_cli_format(scene_dict: dict[str, Any]) -> None:
    r = spots.verify(scene_dict)
    d = json.loads(r.to_json())
    assert set(d) >= {"spots_version", "candidates", "modes", "tested", "stats", "params"}
    assert d["candidates"][0]["position"] == list(r.candidates.positions[0])


@pytest.mark.parametrize(
    ("mutate", "field", "cls"),
    [
        (
            lambda s: s["objects"][0]["geometry"].update(size=[0.6, -1, 0.04]),
            "objects[0].geometry.size[1]",
            spots.SceneError,
        ),
        (lambda s: s["target"].pop("orientations"), "target", spots.SceneError),
        (lambda s: s.update(colour="red"), "colour", spots.SceneError),
        (
            lambda s: s["candidates"]["grid"].update(spacing=0),
            "candidates.grid.spacing",
            spots.SceneError,
        ),
    ],
)
def test_bad_scene_names_the_field(mutate: Any, field: str, cls: type) -> None:
    s = small_scene()
    mutate(s)
    with pytest.raises(cls) as e:
        spots.verify(s)
    assert e.value.field == field, str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, spots.SpotsError)


def test_bad_file_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "objects": [')
    with pytest.raises(spots.SceneError) as e:
        spots.verify(bad)
    assert e.value.file == str(bad)
    assert "malformed JSON" in str(e.value)
    with pytest.raises(spots.SceneError) as e:
        spots.verify(tmp_path / "missing.json")
    assert "cannot read" in str(e.value)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"threads": 0}, "threads"),
        ({"samples": 0}, "samples"),
        ({"backend": "bullet"}, "backend"),
        ({"reasoner": "oracle"}, "reasoner"),
        ({"exhaustive": 1}, "exhaustive"),
    ],
)
def test_bad_arguments_name_the_argument(
    scene_dict: dict[str, Any], kw: dict[str, Any], field: str
) -> None:
    with pytest.raises(spots.SceneError) as e:
        spots.verify(scene_dict, **kw)
    assert e.value.field == field


def test_wrong_scene_type_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="scene"):
        spots.verify(42)  # type: ignore[arg-type]


def test_missing_model_is_a_reasoner_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("SPOTS_MODEL_DIR", str(tmp_path))
    with pytest.raises(spots.ReasonerError, match="not found"):
        spots.verify(SCENES / "dish_rack_large.json", reasoner="embedded")


def test_gil_is_released_during_rollouts() -> None:
    scene = spots.Scene.load(SCENES / "dish_rack_small.json")
    done = threading.Event()
    ticks = 0

    def run() -> None:
        spots.verify(scene, reasoner="none", threads=1)
        done.set()

    th = threading.Thread(target=run)
    t0 = time.perf_counter()
    th.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    th.join()
    wall = time.perf_counter() - t0
    # With the GIL held for the whole query this loop would not run at all meanwhile.
    assert wall > 0.05
    assert ticks > 0.3 * wall / 0.001 * 0.5, (ticks, wall)


def test_record_writes_an_mcap_file(scene_dict: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    spots.verify(scene_dict, record=out)
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"
    with pytest.raises(spots.SpotsError, match="recording"):
        spots.verify(scene_dict, record=tmp_path / "no" / "such" / "dir" / "run.mcap")


def test_pickled_scene_error_keeps_its_field() -> None:
    import pickle

    e = spots.SceneError("must be positive", field="a.b", file="x.json")
    f = pickle.loads(pickle.dumps(e))
    assert (f.field, f.file, str(f)) == ("a.b", "x.json", str(e))


@pytest.mark.skipif(
    cli_binary() is None, reason="spots-cli is not built (cargo build --release -p spots-cli)"
)
def test_same_answer_as_the_cli(tmp_path: Path) -> None:
    cli = cli_binary()
    assert cli is not None
    scene = SCENES / "dish_rack_medium.json"
    out = tmp_path / "r.json"
    subprocess.run(
        [str(cli), "verify", str(scene), "--json", str(out), "--quiet", "--reasoner", "none"],
        check=True,
        capture_output=True,
        cwd=REPO,
    )
    want = json.loads(out.read_text())
    got = json.loads(spots.verify(scene, reasoner="none").to_json())
    for d in (want, got):
        for k in ("wall_seconds", "rollout_seconds", "rollouts_per_second", "threads"):
            d["stats"].pop(k)
    assert got == want


def test_coarse_to_fine_by_default_and_exhaustive_on_request() -> None:
    rack = SCENES / "dish_rack_medium.json"
    fine = spots.verify(rack, reasoner="none")
    full = spots.verify(rack, reasoner="none", exhaustive=True)
    ends = fine.stats["ends"]
    placed = full.stats["simulated"]
    assert "skipped" not in full.stats["ends"]
    assert fine.stats["simulated"] + ends["skipped"] == placed
    assert 2 * fine.stats["simulated"] <= placed
    # Only simulated poses come back.
    tested = fine.tested.records
    for i in fine.candidates.index:
        assert tested[int(i)]["end"] in ("at_rest", "horizon")
