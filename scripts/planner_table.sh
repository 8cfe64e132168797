#!/bin/sh
# The planner's acceptance table (docs/planner.md): every acceptance object, hand and k_cm, in
# the continuous and the paper's discrete mode. Usage: scripts/planner_table.sh [extra plan flags]
set -e
bin=${VISGRASP:-build/release/bin/visgrasp}
out=${OUT:-/tmp/visgrasp-planner-table}
extra="$*"
printf '| object | hand | k_cm | mode | status | snapshots | iterations (final) | equilateral error (deg) | centre of mass to plane (mm) | polygon (cm^2) | worst IK residual (mm) | min clearance (mm) | wall (ms) |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'
for case in "sphere radial3 3" "sphere radial4 4" "ellipsoid radial3 3" "ellipsoid radial4 4" \
            "teddy radial3 3" "bottle radial4 4"; do
  set -- $case
  for kcm in 1 0; do
    for mode in continuous discrete; do
      flags="--object $1 --hand $2 --fingers $3 --kcm $kcm"
      [ "$mode" = discrete ] && flags="$flags --discrete"
      d="$out/$1-$2-$kcm-$mode"
      "$bin" plan $flags $extra --out "$d" >/dev/null 2>&1 || true
      /usr/bin/python3 - "$d/result.json" "$1" "$2" "$kcm" "$mode" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); g = r['grasp']; h = g.get('hand', {})
fs = h.get('fingers', [])
res = max((f['ik_residual_m'] for f in fs), default=float('nan')) * 1e3
clear = min(h.get('min_finger_distance_m', 1), h.get('min_palm_distance_m', 1), h.get('min_table_clearance_m') or 1) * 1e3
its = g['iterations_per_snapshot'][-1] if g['iterations_per_snapshot'] else 0
print(f"| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {g['status']} | {g['snapshots_planned']} | {its} | "
      f"{g['equilateral_error_deg']:.2f} | {g['com_plane_distance_m']*1e3:.2f} | {g['polygon_area_m2']*1e4:.1f} | {res:.2f} | {clear:.1f} | "
      f"{r['timing_ms']['reconstruction_and_planning_wall']:.1f} |")
PY
    done
  done
done
