#!/usr/bin/env bash
# Runs every check and test: formatting, clippy (the whole workspace, spots-py included),
# the Rust workspace (release profile: rollouts are slow in debug), the wheels installed
# into a fresh venv (scripts/test-wheel.sh), the licences (cargo deny, scripts/licenses.py),
# schemathesis against the operator station
# (scripts/schemathesis.sh) and the Python package. Installs what the tests need first (idempotent).
#
#   bash scripts/test.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install-deps.sh
cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --release --workspace --exclude spots-py
bash scripts/build-python.sh
# Licences: the crates' (deny.toml), NOTICE current, the npm and Python ones allowed.
.venv/bin/cargo-deny check licenses bans sources
.venv/bin/python scripts/licenses.py check
# The built wheels in a fresh venv outside the checkout (embedded reasoner, rapier and mujoco).
bash scripts/test-wheel.sh
# The operator station's OpenAPI document against the running server (schemathesis, seeded).
bash scripts/schemathesis.sh
.venv/bin/python -m pytest python/tests -q
