#!/usr/bin/env bash
# Seed 002 Table II for the bottle opening, in MuJoCo: the motion + wrench execution of
# tasks/bottle_open.task with p* (the ground truth, as in the paper) shifted ±3, ±5, ±8 mm along the world x, y
# and z axes, and the bottle tilted ±5, ±10, ±15° about the world x and y axes: 30 cells, one
# run each (TRIALS=N for more). Success: the run ends with `finished` (no protective stop) and
# the cork's hinge turned past 0.5 rad. Results in OUT/{dx,dy,dz,tilt_x,tilt_y}/sweep.md.
#   bash scripts/table2.sh [OUT]        (default OUT=sweeps/table2; needs a release build:
#   cargo build --release --features mujoco, and `source .mujoco/env.sh`)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-sweeps/table2}
TRIALS=${TRIALS:-1}
TASL=${TASL:-target/release/tasl}
common=(--trials "$TRIALS" --seed 1 --success monitor:finished
        --require "scene.cork_hinge.position.max>0.5" --quiet)
run=(-- --robot mujoco --scene tasks/scenes/bottle.xml
     --vision p_star=cork_contact,0 --record joint:cork_hinge)
for axis in dx dy dz; do
  "$TASL" sweep tasks/bottle_open.task --grid "$axis=0.003,0.005,0.008,-0.003,-0.005,-0.008" \
    "${common[@]}" --out "$OUT/$axis" "${run[@]}"
done
for axis in tilt_x tilt_y; do
  "$TASL" sweep tasks/bottle_open.task --scene-grid "$axis=5,10,15,-5,-10,-15" \
    "${common[@]}" --out "$OUT/$axis" "${run[@]}"
done
for axis in dx dy dz tilt_x tilt_y; do
  echo "== $axis"; grep '^| ' "$OUT/$axis/sweep.md"
done
