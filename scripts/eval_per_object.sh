#!/bin/bash
# usage: scripts/eval_per_object.sh BINARY OUTDIR [OBJECT ...]
# The eval batch of docs/eval_table.md (or the OBJECTs given), one process per object, two at a
# time (the same rows as one eval process gives: docs/eval_table.md), then OUTDIR/eval.csv with
# every row. HANDS (comma-separated) overrides the hands; EVAL_FLAGS adds eval options.
S=$(realpath "${SHARED_DATA:-$(dirname "$0")/../../shared/data}")
H=${HANDS:-radial3,radial4,$S/hands/allegro_hand/allegro_hand_right.urdf,$S/hands/barrett_hand/bhand_model.urdf}
BIN=$(realpath "$1")
OUT=$2
shift 2
if [ $# -eq 0 ]; then
  set -- sphere ellipsoid box cylinder bottle teddy torus $S/objects/teddy.obj $S/objects/ycb_banana.obj \
    $S/objects/ycb_foam_brick.obj $S/objects/ycb_mustard_bottle.obj $S/objects/ycb_power_drill.obj \
    $S/objects/ycb_tomato_soup_can.obj
fi
mkdir -p "$OUT"
printf "%s\n" "$@" | xargs -P2 -I{} sh -c \
  "\"$BIN\" eval -q --objects {} --hands $H --threads 1 $EVAL_FLAGS --out \"$OUT/\$(basename {} | tr ':' '_')\" > /dev/null 2>&1 || echo \"FAILED {}\""
first=$(ls "$OUT"/*/eval.csv | head -1)
head -1 "$first" > "$OUT/eval.csv"
for f in "$OUT"/*/eval.csv; do tail -n +2 "$f" >> "$OUT/eval.csv"; done
