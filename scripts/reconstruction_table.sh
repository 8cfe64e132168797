#!/usr/bin/env bash
# Prints the per-object reconstruction table of docs/reconstruction.md: every procedural object,
# every mesh in ../shared/data/objects (when present) and the Middlebury dino, 13 views, n_s 1446.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/release/bin/visgrasp
data=../shared/data
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| object | steps | reconstruction ms | image-consistent | dense hull mean (mm / px) | dense hull max mm | true surface mean / max mm | coverage |"
echo "|---|---|---|---|---|---|---|---|"
row() {
  python3 - "$1" "$2" <<'PY'
import json, sys
r = json.load(open(sys.argv[2]))
rec, acc = r["reconstruction"], r["evaluation"]["reconstruction"]
hull, truth = acc["dense_hull"], acc.get("true_surface")
t = f'{truth["mean_mm"]:.2f} / {truth["max_mm"]:.1f}' if truth else "n/a"
c = f'{truth["coverage"]:.3f}' if truth else "n/a"
print(f'| {sys.argv[1]} | {rec["steps"]} | {r["timing_ms"]["reconstruction"]:.1f} | '
      f'{100 * acc["consistent_fraction"]:.1f} % | {hull["mean_mm"]:.3f} / {hull["mean_px"]:.2f} | '
      f'{hull["max_mm"]:.2f} | {t} | {c} |')
PY
}
for o in teddy bottle sphere box cylinder ellipsoid torus; do
  "$bin" -q reconstruct --object "$o" --out "$out/$o"
  row "$o (procedural)" "$out/$o/result.json"
done
if [ -d "$data/objects" ]; then
  for f in "$data"/objects/*.obj; do
    n=$(basename "$f" .obj)
    up=z; [ "$n" = teddy ] && up=y
    "$bin" -q reconstruct --object "$f" --up "$up" --out "$out/m_$n"
    row "$n.obj" "$out/m_$n/result.json"
  done
fi
if [ -d "$data/views/dinoSparseRing" ]; then
  "$bin" -q reconstruct --views "$data/views/dinoSparseRing" --threshold 0.19 --open 0 --close 0 \
    --dilate 10 --erode 7 --out "$out/dino"
  row "Middlebury dino (16 real images)" "$out/dino/result.json"
fi
