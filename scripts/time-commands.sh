#!/usr/bin/env bash
# How long each visgrasp command takes (docs/cli.md, "How long each command takes"):
#   scripts/time-commands.sh [VISGRASP] [RUNS]
# VISGRASP: the executable (default build/release/bin/visgrasp); RUNS: runs per command (3).
# Runs every command on the shipped default content (the teddy's 13 views, radial3), and the
# reconstruction at a step cap (the paper's literal equations never settle: --literal with a
# cap below their divergence, at step 9810 on the teddy), each RUNS times, and prints a Markdown table of the median wall
# time and the largest peak memory. The machine should be otherwise idle.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli=${1:-$root/build/release/bin/visgrasp}
runs=${2:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$cli" -q render --object teddy --out "$work/scene"
"$cli" -q run --views "$work/scene" --hand radial3 --out "$work/run"

# median of RUNS wall times (s) and the largest peak RSS (MB) of: COMMAND...
measure() {
  local times=() rss=0
  for ((i = 0; i < runs; i++)); do
    rm -rf "$work/out"
    /usr/bin/time -f "%e %M" -o "$work/time" "$@" >/dev/null 2>&1 || true
    read -r t m < <(tail -n 1 "$work/time")
    times+=("$t")
    ((m > rss)) && rss=$m
  done
  local median
  median=$(printf '%s\n' "${times[@]}" | sort -g | sed -n "$(((runs + 1) / 2))p")
  printf '%s %d\n' "$median" $((rss / 1024))
}

row() {
  local name=$1
  shift
  read -r t m < <(measure "$@")
  printf '| `%s` | %s | %s |\n' "$name" "$t" "$m"
}

echo "| command (default content) | median wall time (s) | peak memory (MB) |"
echo "|---|---|---|"
row "render --object teddy" "$cli" -q render --object teddy --out "$work/out"
row "views --views SCENE" "$cli" -q views --views "$work/scene"
row "preshape --views SCENE" "$cli" -q preshape --views "$work/scene" --out "$work/out"
row "reconstruct --views SCENE" "$cli" -q reconstruct --views "$work/scene" --out "$work/out"
row "reconstruct --views SCENE --no-dense-hull" "$cli" -q reconstruct --views "$work/scene" --no-dense-hull --out "$work/out"
row "reconstruct --views SCENE --literal --max-steps 5000 --no-dense-hull" "$cli" -q reconstruct --views "$work/scene" --literal --max-steps 5000 --no-dense-hull --out "$work/out"
row "plan --views SCENE --hand radial3" "$cli" -q plan --views "$work/scene" --hand radial3 --out "$work/out"
row "run --views SCENE --hand radial3" "$cli" -q run --views "$work/scene" --hand radial3 --out "$work/out"
row "demo" "$cli" -q demo --out "$work/out"
row "eval --objects teddy --hands radial3" "$cli" -q eval --objects teddy --hands radial3 --threads 1 --out "$work/out"
row "hand --hand radial4" "$cli" -q hand --hand radial4
row "simulate RUN" "$cli" -q simulate "$work/run"
row "view RUN" "$cli" -q view "$work/run"
