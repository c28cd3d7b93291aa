"""spots.ray on a real local Ray cluster: two nodes (a head and a second raylet) on
127.0.0.1, started by Ray's own multi-node harness (``ray.cluster_utils.Cluster``).

Why not the ``ray start`` command (Ray 2.60, Linux; docs/ray.md, "Testing"): a head started
with ``ray start --head`` binds its GCS and raylet to every interface (``*:6379``) unless
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``; with that set it binds 127.0.0.1, but then the
second ``ray start --address 127.0.0.1:PORT`` aborts ("Multi-node Ray clusters are not
supported"), and without it the second node rewrites 127.0.0.1 to the machine's network
address and never reaches the head. These tests must listen on 127.0.0.1 only. The harness
starts each node through ``ray._private.node.Node``, the class ``ray start`` itself runs, so
the nodes are the same GCS and raylet processes, each on 127.0.0.1.
"""

from __future__ import annotations

import json
import os

os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
os.environ["RAY_USAGE_STATS_ENABLED"] = "0"

import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import ray
import spots
import spots.ray
from ray.cluster_utils import Cluster

ROOT = Path(__file__).resolve().parents[2]
TIMING = ("wall_seconds", "rollout_seconds", "rollouts_per_second", "threads")


def comparable(text: str) -> dict[str, Any]:
    d: dict[str, Any] = json.loads(text)
    for k in TIMING:
        d["stats"].pop(k)
    return d


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    node = {"num_cpus": 1, "object_store_memory": 100_000_000}
    c = Cluster(initialize_head=True, head_node_args={**node, "include_dashboard": False})
    c.add_node(**node)
    c.wait_for_nodes()
    ray.init(address=c.address, log_to_driver=False)
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    yield c
    ray.shutdown()
    c.shutdown()


def scenes(tmp: Path, n: int, *, bad: int | None = None) -> list[Path]:
    """``n`` variants of the two-tier bookshelf (seeds 0 to n-1); scene ``bad`` has an
    unknown field."""
    base = json.loads((ROOT / "assets/scenes/bookshelf_two_tier.json").read_text())
    out = []
    for i in range(n):
        s = json.loads(json.dumps(base))
        s.setdefault("params", {})["seed"] = i
        if i == bad:
            s["params"]["sede"] = 1
        p = tmp / f"shelf-{i:02d}.json"
        p.write_text(json.dumps(s))
        out.append(p)
    return out


@pytest.mark.parametrize("backend", spots.backend_names())
def test_a_sharded_query_equals_one_verify(cluster: Cluster, backend: str) -> None:
    scene = ROOT / "assets/scenes/category_shelf.json"
    want = comparable(spots.verify(scene, backend=backend, seed=4, exhaustive=True).to_json())
    for shards in (1, 2, 7):
        got = spots.ray.verify(scene, shards=shards, backend=backend, seed=4)
        assert comparable(got.to_json()) == want, f"{shards} shards"


def test_a_bad_scene_fails_before_any_task(cluster: Cluster, tmp_path: Path) -> None:
    (bad,) = scenes(tmp_path, 1, bad=0)
    with pytest.raises(spots.SceneError) as e:
        spots.ray.verify(bad, shards=2)
    assert e.value.file == str(bad) and e.value.field == "params.sede"


def _ray_task_pids(name: str) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(f"ray::{name}".encode()):
                pids.append(int(d.name))
    return pids


def test_a_batch_survives_a_killed_worker(cluster: Cluster, tmp_path: Path) -> None:
    paths = scenes(tmp_path, 20)
    out = tmp_path / "results"
    killed: list[int] = []

    def kill_one() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            pids = _ray_task_pids("_verify_one")
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
            time.sleep(0.02)

    t = threading.Thread(target=kill_one)
    t.start()
    report = spots.ray.verify_many(paths, out, reasoner="none", progress=False)
    t.join()
    assert killed, "no worker was running a scene to kill"
    assert report.ok, report.failed
    assert len(report.written) == 20 and not report.skipped
    for p in paths:
        want = comparable(spots.verify(p, reasoner="none").to_json())
        assert comparable((out / f"{p.stem}.json").read_text()) == want, p.name


DRIVER = """
import os, sys
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
import ray, spots.ray
ray.init(address=sys.argv[1], log_to_driver=False)
spots.ray.verify_many(sys.argv[3:], sys.argv[2], reasoner="none", progress=False,
                      max_in_flight=2)
"""


def test_a_killed_driver_resumes_where_it_stopped(cluster: Cluster, tmp_path: Path) -> None:
    paths = scenes(tmp_path, 20)
    out = tmp_path / "results"
    driver = subprocess.Popen(
        [sys.executable, "-c", DRIVER, cluster.address, str(out), *map(str, paths)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(out.glob("*.json"))) < 3:
        time.sleep(0.05)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    done = sorted(out.glob("*.json"))
    assert 3 <= len(done) < 20, f"{len(done)} results when the driver was killed"
    for p in done:
        json.loads(p.read_text())  # every result there is whole

    report = spots.ray.verify_many(paths, out, reasoner="none", progress=False)
    assert report.ok, report.failed
    assert sorted(report.skipped) == done
    assert len(report.written) == 20 - len(done)
    assert len(list(out.glob("*.json"))) == 20
    assert not list(out.glob(".*.tmp")), "no temporary file is left behind"


def test_a_bad_scene_in_a_batch_fails_alone(cluster: Cluster, tmp_path: Path) -> None:
    paths = scenes(tmp_path, 4, bad=2)
    paths.append(tmp_path / "missing.json")
    out = tmp_path / "results"
    seen: list[tuple[int, int]] = []
    report = spots.ray.verify_many(
        paths, out, reasoner="none", progress=lambda d, t: seen.append((d, t))
    )
    assert sorted(report.failed) == ["missing", "shelf-02"]
    assert str(paths[2]) in report.failed["shelf-02"]
    assert "params.sede" in report.failed["shelf-02"]
    assert "cannot read" in report.failed["missing"]
    assert len(report.written) == 3
    assert seen[-1] == (5, 5)


def test_batch_names_must_be_distinct(tmp_path: Path) -> None:
    a = tmp_path / "a" / "s.json"
    b = tmp_path / "b" / "s.json"
    with pytest.raises(spots.SceneError, match=r"both write s\.json") as e:
        spots.ray.verify_many([a, b], tmp_path / "out")
    assert e.value.field == "scenes[1]"


def test_a_batch_reasons_on_the_workers(cluster: Cluster, tmp_path: Path) -> None:
    scene = ROOT / "assets/scenes/category_shelf.json"
    out = tmp_path / "results"
    report = spots.ray.verify_many({"shelf": scene}, out, instruction="sort by colour")
    assert report.ok, report.failed
    got = comparable((out / "shelf.json").read_text())
    assert got["reasoning"] is not None
    assert got == comparable(spots.verify(scene, instruction="sort by colour").to_json())
