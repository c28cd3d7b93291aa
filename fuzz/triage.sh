#!/usr/bin/env bash
# Triage of a target's findings: every crash and hang afl saved in fuzz/out/<target>/default/
# is minimized (afl-tmin, same limits as the campaign), run once more outside afl to get the
# panic message and stack, and saved as a regression input
#
#   fuzz/regressions/<target>/<crash|hang>-<sha1 of the input, 12 hex>
#
# with what it printed beside it (<same name>.txt). The corpus-replay test
# (crates/spots-bench/tests/fuzz_corpus_replay.rs) runs every regression input, so each one
# fails `cargo test` until the bug is fixed. Idempotent: an input already saved is skipped.
#
#   bash fuzz/triage.sh <target> [...]
#   bash fuzz/triage.sh --describe <target> FILE...    (writes FILE.txt for a hand-made input)
set -euo pipefail
FUZZ="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
[[ $# -gt 0 ]] || { sed -n '2,12p' "${BASH_SOURCE[0]}"; exit 2; }
export AFL_NO_AFFINITY=1 AFL_SKIP_CPUFREQ=1

# describe BIN INPUT ORIGIN: what the target prints on INPUT, run once outside afl (it then
# reads its input from stdin), with a backtrace, under the campaign's limits.
describe() {
  echo "found by: $3"
  echo "input: ${2#"$FUZZ/"} ($(wc -c <"$2") bytes)"
  echo "---"
  local log rc
  log="$(mktemp)"
  # stderr of the group dropped: bash's own "Aborted" notice is noise here.
  # With the campaign's memory limit (2 GiB of address space, as afl-fuzz -m 2048).
  { (ulimit -v 2097152 && RUST_BACKTRACE=1 exec timeout 30 "$1") <"$2" >"$log" 2>&1 && rc=0 || rc=$?; } 2>/dev/null
  grep -v '^ *at /rustc/\|^ *[0-9]*: std::\|^ *[0-9]*: core::' "$log" | head -50
  rm -f "$log"
  echo "--- exit status: $rc (134: abort after a panic; 124: still running after 30 s)"
}

if [[ "${1:-}" == "--describe" ]]; then
  # bash fuzz/triage.sh --describe TARGET FILE...: writes FILE.txt for hand-made regressions.
  t="$2"
  shift 2
  for f in "$@"; do
    describe "$FUZZ/target/release/$t" "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "hand-made" >"$f.txt"
    echo "$f.txt"
  done
  exit 0
fi

for t in "$@"; do
  bin="$FUZZ/target/release/$t"
  [[ -x "$bin" ]] || { echo "fuzz/triage: no $bin (bash fuzz/run.sh builds it)" >&2; exit 1; }
  reg="$FUZZ/regressions/$t"
  n=0
  for kind in crash hang; do
    dir="$FUZZ/out/$t/default/${kind}es"
    [[ "$kind" == hang ]] && dir="$FUZZ/out/$t/default/hangs"
    [[ -d "$dir" ]] || continue
    for f in "$dir"/id:*; do
      [[ -f "$f" ]] || continue
      tmp="$(mktemp)"
      hang=()
      [[ "$kind" == hang ]] && hang=(-H)
      if ! TMPDIR="$FUZZ/out/$t/tmp" cargo afl tmin "${hang[@]}" -t 10000 -m 2048 -i "$f" -o "$tmp" \
        -- "$bin" >/dev/null 2>&1; then
        cp "$f" "$tmp" # not reproducible under tmin (flaky): keep it whole
      fi
      name="$kind-$(sha1sum "$tmp" | cut -c1-12)"
      if [[ -f "$reg/$name" ]]; then
        rm -f "$tmp"
        continue
      fi
      mkdir -p "$reg"
      mv "$tmp" "$reg/$name"
      describe "$bin" "$reg/$name" "fuzz/out/$t/default/${dir##*/}/$(basename "$f")" \
        >"$reg/$name.txt"
      n=$((n + 1))
      echo "fuzz/triage: $t: $reg/$name"
      grep -m1 -A1 "panicked at" "$reg/$name.txt" || tail -2 "$reg/$name.txt"
    done
  done
  echo "fuzz/triage: $t: $n new regression input(s)"
done
