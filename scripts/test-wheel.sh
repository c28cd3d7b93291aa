#!/usr/bin/env bash
# Installs the built wheels into a fresh virtual environment outside the checkout and runs
# spots.verify there with the embedded reasoner, on the Rapier and MuJoCo backends: the
# wheel must work with nothing of the build (no target/, no .venv, no .mujoco, no
# SPOTS_MODEL_DIR), its model and MuJoCo coming from its own dependencies.
#
# Usage: scripts/test-wheel.sh      (after scripts/build-python.sh, which it runs if the
#                                    wheels are missing; scripts/test.sh runs both)
# Environment: REPO (default: the parent of this script's folder), CARGO_TARGET_DIR
# (default: $REPO/target), PYTHON (the interpreter that creates the venv; default python3).
#
# Instead of moving the build tree away (other processes may be using it), the test runs
# under `env -i` with a minimal PATH from a temporary folder outside the checkout, and
# checks from inside the process that nothing under the checkout is loaded: spots, its
# compiled module, libmujoco and the model all come from the fresh venv. Then, with the
# model package uninstalled, the model must be reported missing, so it was not found in
# the checkout either. numpy and mujoco come from PyPI, spots and spots-models from the
# wheels built here.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="${REPO:-$(cd "$here/.." && pwd)}"
PYTHON="${PYTHON:-python3}"
wheels="${CARGO_TARGET_DIR:-$REPO/target}/wheels"
# The scene: receptacles (so the embedded reasoner ranks) and primitive geometry only.
SCENE="$REPO/assets/scenes/bookshelf_two_tier.json"

if ! ls "$wheels"/spots-*manylinux*.whl "$wheels"/spots_models-*.whl >/dev/null 2>&1; then
    bash "$REPO/scripts/build-python.sh"
fi
spots_wheel="$(ls "$wheels"/spots-*manylinux*.whl)"
models_wheel="$(ls "$wheels"/spots_models-*.whl)"

# Both wheels carry LICENSE and NOTICE (PEP 639: .dist-info/licenses/), and the spots wheel's
# NOTICE is the checkout's.
"$PYTHON" - "$spots_wheel" "$models_wheel" "$REPO/NOTICE" <<'PY'
import sys, zipfile
spots, models, notice = sys.argv[1:]
for wheel in (spots, models):
    names = zipfile.ZipFile(wheel).namelist()
    for f in ("LICENSE", "NOTICE"):
        hits = [n for n in names if n.endswith(f".dist-info/licenses/{f}")]
        assert hits, f"{wheel}: no .dist-info/licenses/{f} (has {[n for n in names if 'dist-info' in n]})"
z = zipfile.ZipFile(spots)
inside = next(n for n in z.namelist() if n.endswith(".dist-info/licenses/NOTICE"))
assert z.read(inside).decode() == open(notice).read(), "the spots wheel's NOTICE is stale"
print("test-wheel: LICENSE and NOTICE are in both wheels", file=sys.stderr)
PY

tmp="$(mktemp -d "${TMPDIR:-/tmp}/spots-wheel-test.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
case "$tmp/" in
    "$REPO"/*) echo "test-wheel: $tmp is inside the checkout; set TMPDIR elsewhere" >&2; exit 1 ;;
esac
mkdir "$tmp/wheels" "$tmp/work"
cp "$spots_wheel" "$models_wheel" "$tmp/wheels/"
cp "$SCENE" "$tmp/work/scene.json"

clean_env=(env -i HOME="$HOME" PATH=/usr/local/bin:/usr/bin:/bin LANG=C.UTF-8
    PYTHONNOUSERSITE=1 PIP_DISABLE_PIP_VERSION_CHECK=1)
echo "test-wheel: fresh venv in $tmp/venv" >&2
(cd "$tmp/work" && "${clean_env[@]}" "$(command -v "$PYTHON")" -m venv "$tmp/venv")
py="$tmp/venv/bin/python"
echo "test-wheel: pip install $(basename "$spots_wheel") (and its dependencies)" >&2
(cd "$tmp/work" && "${clean_env[@]}" "$py" -m pip install --quiet \
    --find-links "$tmp/wheels" "$tmp/wheels/$(basename "$spots_wheel")")

check() {
    (cd "$tmp/work" && "${clean_env[@]}" SPOTS_TEST_REPO="$REPO" SPOTS_TEST_VENV="$tmp/venv" \
        timeout 600 "$py" -c "$1")
}

echo "test-wheel: spots.verify with the embedded reasoner, rapier and mujoco" >&2
check '
import os, sys
from pathlib import Path

import spots

repo = Path(os.environ["SPOTS_TEST_REPO"]).resolve()
venv = Path(os.environ["SPOTS_TEST_VENV"]).resolve()
assert "SPOTS_MODEL_DIR" not in os.environ

def inside(path, root):
    return Path(path).resolve().is_relative_to(root)

assert inside(spots.__file__, venv), spots.__file__
assert inside(spots._spots.__file__, venv), spots._spots.__file__
model = spots.model_dir()
assert inside(model, venv) and "spots_models" in model.parts, model
results = {}
for backend in ("rapier", "mujoco"):
    r = spots.verify("scene.json", backend=backend, reasoner="embedded", threads=2)
    assert len(r.candidates) > 0, backend
    assert r.stats["backend"] == backend, r.stats
    reasoning = r.reasoning
    assert reasoning is not None and reasoning["reasoner"] == "embedded", reasoning
    assert reasoning["ranking"], reasoning
    # The green novel goes with the other novels on the lower tier (as in the checkout).
    assert reasoning["chosen"] == "lower_tier", reasoning["chosen"]
    results[backend] = (len(r.candidates), r.stats["stable"])

maps = Path("/proc/self/maps").read_text().split()
files = {m for m in maps if m.startswith("/")}
mujoco_libs = [f for f in files if "libmujoco.so" in f]
assert mujoco_libs and all(inside(f, venv) for f in mujoco_libs), mujoco_libs
from_repo = sorted(f for f in files if inside(f, repo))
assert not from_repo, f"loaded from the checkout: {from_repo}"
print("test-wheel: spots", spots.__version__, "from", Path(spots.__file__).parent)
print("test-wheel: model", model, "; libmujoco", mujoco_libs[0])
for backend, (n, stable) in results.items():
    print(f"test-wheel: {backend}: {n} candidates, {stable} stable rollouts, reasoner embedded")
'

echo "test-wheel: without spots-models the model is reported missing" >&2
(cd "$tmp/work" && "${clean_env[@]}" "$py" -m pip uninstall --quiet -y spots-models)
check '
import spots

try:
    spots.model_dir()
except spots.ReasonerError as e:
    assert "pip install spots-models" in str(e), e
else:
    raise SystemExit("test-wheel: the model was found without its package")
try:
    spots.verify("scene.json", reasoner="embedded")
except spots.ReasonerError as e:
    assert "not found" in str(e), e
else:
    raise SystemExit("test-wheel: verify ran without the model")
print("test-wheel: missing model reported")
'
echo "test-wheel: passed" >&2
