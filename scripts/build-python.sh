#!/usr/bin/env bash
# Builds the `spots` Python package (the compiled `spots._spots` module plus the pure-Python
# package in python/spots) as an abi3 wheel and installs it into the project's virtual
# environment, together with the tools its tests use. Idempotent: a second run reinstalls
# only what changed (maturin and cargo rebuild incrementally).
#
# Usage: scripts/build-python.sh [--extra owlvit] [--release|--dev]
#   --extra owlvit   also install the optional OWL-ViT adapter's dependencies (torch,
#                    transformers, pillow: about 5 GB and 9 minutes more, see docs/python.md)
#   --release        build with the release profile (the default; rollouts are slow in debug)
#   --dev            build with the dev profile (faster to compile, slower to run)
# Environment:
#   REPO             the repository root (default: the parent of this script's folder)
#   PYTHON           the interpreter that creates the venv (default: python3, >= 3.10)
#   CARGO_TARGET_DIR where cargo builds (default: $REPO/target)
# The wheel is left in $REPO/target/wheels (or $CARGO_TARGET_DIR/wheels).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="${REPO:-$(cd "$here/.." && pwd)}"
VENV="$REPO/.venv"
PYTHON="${PYTHON:-python3}"
PROFILE="--release"
EXTRAS=()

while [ $# -gt 0 ]; do
    case "$1" in
        --extra) EXTRAS+=("$2"); shift 2 ;;
        --release) PROFILE="--release"; shift ;;
        --dev) PROFILE=""; shift ;;
        *) echo "build-python: unknown argument $1" >&2; exit 2 ;;
    esac
done

# Pinned tool versions: the wheel is built and tested the same way everywhere.
MATURIN="maturin==1.16.0"
TEST_DEPS=(
    "numpy>=1.24"
    "pytest==9.2.0"
    "mypy==2.4.1"
    "ruff==0.17.5"
    "pupil-apriltags==1.0.4.post11"
    # Meshes from trimesh objects (spots.meshes) and its tests. Open3D is duck-typed and
    # tested through a stand-in: its wheel needs libusb-1.0 from the system and some 60
    # packages (dash, flask, ipython, ...).
    "trimesh==5.2.0"
    # spots.ray and its tests (a local two-node cluster on 127.0.0.1).
    "ray==2.60.0"
)

if [ ! -x "$VENV/bin/python" ]; then
    echo "build-python: creating $VENV" >&2
    "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python"
pip_install() {
    "$PY" -m pip install --quiet --disable-pip-version-check "$@"
}

# Only ask the index when something is missing or at another version.
need=()
for req in "$MATURIN" "${TEST_DEPS[@]}"; do
    if ! "$PY" - "$req" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version, PackageNotFoundError
req = sys.argv[1]
for op in ("==", ">="):
    if op in req:
        name, want = req.split(op)
        break
try:
    have = version(name)
except PackageNotFoundError:
    sys.exit(1)
if op == "==" and have != want:
    sys.exit(1)
PY
        need+=("$req")
    fi
done
if [ ${#need[@]} -gt 0 ]; then
    echo "build-python: pip install ${need[*]}" >&2
    pip_install "${need[@]}"
fi

for extra in "${EXTRAS[@]}"; do
    case "$extra" in
        owlvit)
            if ! "$PY" -c 'import torch, transformers, PIL' 2>/dev/null; then
                echo "build-python: pip install the owlvit extra (torch, transformers, pillow)" >&2
                # PyPI's torch is its CUDA build (about 5 GB with its nvidia-* wheels); the
                # CPU-only index is not reachable from here.
                pip_install "torch>=2.2" "transformers>=4.40" "pillow>=10"
            fi
            ;;
        *) echo "build-python: unknown extra $extra (known: owlvit)" >&2; exit 2 ;;
    esac
done

# The wheel's MuJoCo backend links the library of the mujoco==3.17.0 wheel (idempotent).
bash "$REPO/scripts/install-mujoco.sh" >&2

export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$REPO/target}"
wheels="$CARGO_TARGET_DIR/wheels"
echo "build-python: building the wheel (maturin ${PROFILE:---dev})" >&2
rm -f "$wheels"/spots-*.whl
(cd "$REPO" && "$VENV/bin/maturin" build $PROFILE --quiet --interpreter "$PY" \
    --manifest-path crates/spots-py/Cargo.toml --out "$wheels")
wheel="$(ls "$wheels"/spots-*.whl)"
# --no-deps: numpy is already installed above; --force-reinstall: same version, new build.
pip_install --no-deps --force-reinstall "$wheel"
"$PY" -c 'import spots; print("build-python: installed spots", spots.__version__, "from", spots.__file__)'
