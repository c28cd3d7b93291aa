#!/usr/bin/env bash
# The operator station's OpenAPI document is its contract: runs schemathesis (PyPI, in
# .venv from scripts/build-python.sh) against a real `spots-cli serve` on 127.0.0.1, with
# a token, every check on, a fixed seed and a bounded number of examples per operation.
# The event stream (text/event-stream, endless) is left out. Exits non-zero on any failure.
#
#   bash scripts/schemathesis.sh [EXAMPLES]   (default 30 examples an operation)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
examples="${1:-30}"
bin=target/release/spots-cli
[ -x "$bin" ] || { echo "schemathesis: $bin is missing: cargo build --release -p spots-cli" >&2; exit 1; }
work="$(mktemp -d)"
log="$work/serve.log"
token="schemathesis-$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')"
SPOTS_TOKEN="$token" "$bin" serve --addr 127.0.0.1:0 --assets assets --workers 1 --queue 4 \
    2>"$log" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
base=""
for _ in $(seq 1 100); do
    base="$(sed -n 's/^listening on \(http:[^ ]*\).*/\1/p' "$log" | head -n 1)"
    [ -n "$base" ] && break
    kill -0 "$pid" 2>/dev/null || { cat "$log" >&2; exit 1; }
    sleep 0.1
done
[ -n "$base" ] || { echo "schemathesis: the server did not start" >&2; cat "$log" >&2; exit 1; }
cd "$work"
"$OLDPWD/.venv/bin/st" --config-file "$OLDPWD/tests/schemathesis/schemathesis.toml" run \
    "$base/v1/openapi.json" \
    -H "Authorization: Bearer $token" \
    --checks all \
    --max-examples "$examples" \
    --seed 28 \
    --workers 1 \
    --exclude-path "/v1/proposals/{id}/events" \
    --request-timeout 30 \
    --no-shrink "${@:2}"
