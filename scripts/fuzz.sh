#!/usr/bin/env bash
# Runs the readers' libFuzzer harnesses (docs/fuzzing.md): scripts/fuzz.sh BUILD SECONDS JOBS READER...
# FUZZ_RUNS (environment): stop a fuzzer after this many executions (or SECONDS, whichever
# comes first); unset, SECONDS alone.
# FUZZ_SEED (environment): libFuzzer's -seed; 0 or unset, a new one each run. CI sets one, so
# that a short run tries the same inputs each time (a finding there is reproducible).
# Each READER's fuzzer runs SECONDS from its seeds (tests/fuzz/seeds/READER), the inputs that
# once crashed it (tests/fuzz/regressions/READER) and the corpus it grew before
# (BUILD/fuzz/READER), JOBS fuzzers at a time. Prints one line per fuzzer (executions, corpus,
# findings) and exits 1 when any found a crash, a leak, a timeout or ran out of memory; the
# input is then BUILD/fuzz/READER-crash-* (or -leak-, -timeout-, -oom-), its report in
# BUILD/fuzz/READER.log.
set -euo pipefail
build=$1 seconds=$2 jobs=$3
shift 3
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$build/fuzz"
mkdir -p "$out"

run_one() {
  local reader=$1 seeds="$root/tests/fuzz/seeds/$1" regressions="$root/tests/fuzz/regressions/$1"
  mkdir -p "$out/$reader"
  local dirs=("$out/$reader" "$seeds")
  [[ -d "$regressions" ]] && dirs+=("$regressions")
  # The reader's dictionary (tests/fuzz/dicts): keywords that random mutation would take long to
  # spell (YAML keys, PLY headers, URDF tags, PNG chunk types).
  local dict
  case $reader in
    views | calibration | config | ros) dict=yaml ;;
    middlebury | colmap) dict=text ;;
    *) dict=$reader ;;
  esac
  local rc=0
  # -timeout: one input over 10 s is a hang; -rss_limit_mb: over 2 GiB is a finding (the
  # readers' documented limits keep every valid input far below both).
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1 \
    "$build/bin/fuzz_$reader" -max_total_time="$seconds" -seed="${FUZZ_SEED:-0}" -timeout=10 -rss_limit_mb=2048 \
    -runs="${FUZZ_RUNS:--1}" \
    -dict="$root/tests/fuzz/dicts/$dict.dict" -print_final_stats=1 -artifact_prefix="$out/$reader-" "${dirs[@]}" >"$out/$reader.log" 2>&1 || rc=$?
  local execs corpus
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$out/$reader.log" | tail -1)
  corpus=$(find "$out/$reader" -type f | wc -l)
  # The one-line contract: a reader prints nothing itself (its error is the caller's one line).
  # Lines in the log that are not libFuzzer's (its progress, INFO, stats, the recommended
  # dictionary, "Loaded 1024/3024 files from" for a corpus of over 1024 files) or the
  # sanitizers' (==PID==) were printed by a reader or a library under it.
  local printed
  printed=$(awk '/^###### Recommended dictionary/ {skip = 1} !skip && !/^#[0-9]+\t|^INFO:|^stat::|^Done [0-9]+ runs|^Loaded [0-9]+\/[0-9]+ files from |^Dictionary:|^[ \t]*NEW_FUNC|^==[0-9]+==|^[ \t]*$/ {n++} /^###### End of recommended dictionary/ {skip = 0} END {print n + 0}' "$out/$reader.log")
  if [[ $rc -eq 0 && $printed -gt 0 ]]; then
    echo "fuzz $reader: FINDING: $printed lines printed by the reader (one line on stderr is the caller's), e.g.:"
    awk '/^###### Recommended dictionary/ {skip = 1} !skip && !/^#[0-9]+\t|^INFO:|^stat::|^Done [0-9]+ runs|^Loaded [0-9]+\/[0-9]+ files from |^Dictionary:|^[ \t]*NEW_FUNC|^==[0-9]+==|^[ \t]*$/' "$out/$reader.log" | head -3 | sed 's/^/  /'
    return 1
  fi
  if [[ $rc -eq 0 ]]; then
    echo "fuzz $reader: ${execs:-0} executions in $(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$out/$reader.log" | tail -1) s (limit $seconds s), corpus $corpus, no finding"
  else
    echo "fuzz $reader: FINDING after ${execs:-?} executions (exit $rc): $(ls "$out/$reader"-* 2>/dev/null | head -1); report in $out/$reader.log"
    grep -m3 -E "ERROR|SUMMARY|runtime error|deadly signal|terminate" "$out/$reader.log" | sed 's/^/  /' || true
    return 1
  fi
}
export -f run_one
export build seconds root out

printf '%s\n' "$@" | xargs -P "$jobs" -I{} bash -c 'run_one "$1"' _ {}
