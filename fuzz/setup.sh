#!/usr/bin/env bash
# Installs what the fuzz campaign needs (idempotent: a second run checks and changes nothing):
#
#   1. a C toolchain (cc, make), from Debian, if missing: cargo-afl compiles AFL++ with it;
#   2. cargo-afl 0.18.2 from crates.io (`cargo install`); on install it builds its own
#      AFL++ 4.40c (afl-fuzz, afl-cmin, afl-tmin, the LLVM runtime) from the sources it
#      carries, for the stable toolchain in use: no nightly, no download beyond crates.io;
#   3. MuJoCo 3.17.0 for the `mjcf` target (scripts/install-mujoco.sh; PyPI).
#
# Debian's own `afl++` package (4.04c) is not needed: cargo-afl runs the AFL++ it built, and
# mixing a 4.04c afl-fuzz with a 4.40c runtime is asking for trouble.
#
#   bash fuzz/setup.sh
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CARGO_AFL_VERSION=0.18.2

if ! command -v cc >/dev/null || ! command -v make >/dev/null; then
  echo "fuzz/setup: installing a C toolchain (build-essential)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq build-essential
fi

have="$(cargo afl --version 2>/dev/null | awk '{print $2}' || true)"
if [[ "$have" != "$CARGO_AFL_VERSION" ]]; then
  echo "fuzz/setup: cargo install cargo-afl $CARGO_AFL_VERSION"
  cargo install --locked --force cargo-afl --version "$CARGO_AFL_VERSION"
fi

# The AFL++ runtime for this rustc: `config --build` refuses when it is there already.
if ! out="$(cargo afl config --build 2>&1)"; then
  if ! grep -q "already built" <<<"$out"; then
    echo "$out" >&2
    echo "fuzz/setup: cargo afl config --build failed" >&2
    exit 1
  fi
fi
# (`afl-fuzz -h` prints its usage and exits 1.)
help="$(cargo afl fuzz -h 2>&1 || true)"
grep -q "afl-fuzz++" <<<"$help" || {
  echo "fuzz/setup: cargo afl fuzz does not run; try: cargo afl config --build --force" >&2
  exit 1
}

bash "$ROOT/scripts/install-mujoco.sh" >/dev/null

echo "fuzz/setup: ready: $(cargo afl --version)"
echo "  Build and fuzz:  bash fuzz/run.sh        (see docs/reliability.md)"
