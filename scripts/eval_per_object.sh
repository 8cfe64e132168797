#!/bin/bash
# usage: scripts/eval_per_object.sh BINARY OUTDIR: the eval batch of docs/eval_table.md, one
# process per object (CGAL meshes follow the heap history of their process: library.md).
S=$(realpath "${SHARED_DATA:-$(dirname "$0")/../../shared/data}")
H=radial3,radial4,$S/hands/allegro_hand/allegro_hand_right.urdf,$S/hands/barrett_hand/bhand_model.urdf
for o in sphere ellipsoid box cylinder bottle teddy torus $S/objects/teddy.obj $S/objects/ycb_banana.obj $S/objects/ycb_foam_brick.obj $S/objects/ycb_mustard_bottle.obj $S/objects/ycb_power_drill.obj $S/objects/ycb_tomato_soup_can.obj; do
  n=$(basename $o)
  $1 eval -q --objects $o --hands $H --out $2/$n > /dev/null 2>&1 || echo "FAILED $o"
done
