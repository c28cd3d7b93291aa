#!/usr/bin/env bash
# The fuzz campaign: builds the afl targets (cargo afl build --release, in fuzz/), then runs
# afl-fuzz on each target in turn, one process on one core, from its seed corpus
# fuzz/corpus/<target>/ (and its dictionary fuzz/dict/<target>.dict), and prints each
# target's executions, coverage, crashes and hangs from afl's fuzzer_stats.
#
#   bash fuzz/run.sh [options] [target[:EXECS] ...]   (default: every target)
#
#   -t SECONDS   time budget per target (afl-fuzz -V); default 300 unless -e or -T is given
#   -e EXECS     execution budget per target (afl-fuzz -E)
#   -T EXECS     total execution budget, split evenly over the targets run (afl-fuzz -E);
#                the 10^7 campaign of docs/reliability.md is  bash fuzz/run.sh -T 10000000
#   -r           resume: keep fuzz/out/<target>/ and continue it (default: start afresh)
#   -n           no build (use the targets already in fuzz/target/release/)
#
# A target written as NAME:EXECS gets its own execution budget (afl-fuzz -E EXECS), e.g. the
# 10^7 campaign weighted by speed (docs/reliability.md):
#   bash fuzz/run.sh scene:3000000 query:3000000 urdf:1500000 mesh_stl:1000000 \
#     mjcf:600000 verify_tiny:500000 mesh_obj:400000
#
# Limits per input, as issue #12 asks: 10 s (afl-fuzz -t 10000: a hang past that) and
# 2 GB of address space (-m 2048: an allocation past that aborts, a crash).
# Output: fuzz/out/<target>/default/{crashes,hangs,queue,fuzzer_stats}; the summary table is
# also written to fuzz/out/summary.md (or $FUZZ_SUMMARY). FUZZ_BIN: run the targets from
# that folder instead of fuzz/target/release/ (a frozen copy, so that builds do not touch
# them). Targets: scene query mjcf urdf mesh_obj mesh_stl verify_tiny. Run `bash fuzz/setup.sh` once first.
set -euo pipefail
FUZZ="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ALL=(scene query mjcf urdf mesh_obj mesh_stl verify_tiny)

secs="" execs="" total="" resume=0 build=1
while getopts "t:e:T:rnh" opt; do
  case "$opt" in
    t) secs="$OPTARG" ;;
    e) execs="$OPTARG" ;;
    T) total="$OPTARG" ;;
    r) resume=1 ;;
    n) build=0 ;;
    *) sed -n '2,26p' "${BASH_SOURCE[0]}"; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
targets=()
declare -A own=() # per-target execution budgets (NAME:EXECS)
for a in "$@"; do
  t="${a%%:*}"
  [[ "$a" == *:* ]] && own[$t]="${a#*:}"
  targets+=("$t")
done
[[ ${#targets[@]} -gt 0 ]] || targets=("${ALL[@]}")
for t in "${targets[@]}"; do
  [[ " ${ALL[*]} " == *" $t "* ]] || { echo "fuzz/run: unknown target $t (have: ${ALL[*]})" >&2; exit 2; }
done
if [[ -n "$total" ]]; then
  execs=$(((total + ${#targets[@]} - 1) / ${#targets[@]}))
fi
budget=()
[[ -n "$execs" ]] && budget+=(-E "$execs")
[[ -n "$secs" ]] && budget+=(-V "$secs")
[[ ${#budget[@]} -gt 0 ]] || budget=(-V 300)

if [[ "$build" == 1 ]]; then
  (cd "$FUZZ" && cargo afl build --release)
fi

# afl-fuzz settings: no CPU pinning (other work shares the machine; one afl-fuzz is one core
# anyway), no frequency-scaling check (VMs have none), plain status lines for a log, and a
# private temporary directory (the harness's fixture directory lives there).
export AFL_NO_AFFINITY=1 AFL_SKIP_CPUFREQ=1 AFL_NO_UI=1
export AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_SUPPRESS_LIB_WARNINGS=1

stat() { # stat FILE KEY
  awk -F' *: *' -v k="$2" '$1 == k { print $2 }' "$1" 2>/dev/null || true
}

mkdir -p "$FUZZ/out"
summary="${FUZZ_SUMMARY:-$FUZZ/out/summary.md}" # FUZZ_SUMMARY: for two runs side by side
{
  echo "| target | executions | execs/s | run time (s) | edges found | bitmap_cvg | corpus | crashes | hangs |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
} >"$summary.tmp"

for t in "${targets[@]}"; do
  out="$FUZZ/out/$t"
  input=(-i "$FUZZ/corpus/$t")
  if [[ "$resume" == 1 && -d "$out/default" ]]; then
    input=(-i -)
  else
    rm -rf "$out"
  fi
  mkdir -p "$out/tmp"
  dict=()
  [[ -f "$FUZZ/dict/$t.dict" ]] && dict=(-x "$FUZZ/dict/$t.dict")
  b=("${budget[@]}")
  [[ -n "${own[$t]:-}" ]] && b=(-E "${own[$t]}")
  echo "== fuzz/run: $t (${b[*]})"
  TMPDIR="$out/tmp" cargo afl fuzz "${input[@]}" -o "$out" "${dict[@]}" \
    -t 10000 -m 2048 "${b[@]}" -- "${FUZZ_BIN:-$FUZZ/target/release}/$t" \
    >"$out/afl.log" 2>&1 || { echo "fuzz/run: afl-fuzz failed on $t, see $out/afl.log:" >&2; tail -20 "$out/afl.log" >&2; }
  s="$out/default/fuzzer_stats"
  row="| $t | $(stat "$s" execs_done) | $(stat "$s" execs_per_sec) | $(stat "$s" run_time) | $(stat "$s" edges_found)/$(stat "$s" total_edges) | $(stat "$s" bitmap_cvg) | $(stat "$s" corpus_count) | $(stat "$s" saved_crashes) | $(stat "$s" saved_hangs) |"
  echo "$row" >>"$summary.tmp"
  echo "   executions $(stat "$s" execs_done), $(stat "$s" execs_per_sec)/s; edges $(stat "$s" edges_found) ($(stat "$s" bitmap_cvg)); crashes $(stat "$s" saved_crashes), hangs $(stat "$s" saved_hangs)"
done
mv "$summary.tmp" "$summary"
echo
cat "$summary"
awk -F'|' 'NR > 2 { e += $3; c += $9; h += $10 } END { printf "total: %d executions, %d crashes, %d hangs\n", e, c, h }' "$summary"
echo "Crashes and hangs: fuzz/out/<target>/default/{crashes,hangs}/; minimize and save them with"
echo "  bash fuzz/triage.sh <target>"
