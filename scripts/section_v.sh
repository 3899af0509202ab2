#!/usr/bin/env bash
# Seed 002 section V in MuJoCo, every sweep in one command: for both applications the three
# constraint sets (motion + wrench, motion only, wrench only) x 10 trials with p* from vision
# (± 5 mm), the bottle's Table II (scripts/table2.sh) and its speed-up (the 1.5x opener with
# xi_dot_f x 3.5, from vision and from the ground truth). Success criteria are the scenes' detectors (docs/applications/*.md).
#   cargo build --release --features mujoco && source .mujoco/env.sh
#   bash scripts/section_v.sh [OUT]          (default OUT=sweeps/section_v)
# Prints each sweep's table and the total wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-sweeps/section_v}
TASL=${TASL:-target/release/tasl}
SECONDS=0

touch_sites=()
for k in $(seq -w 0 19); do touch_sites+=("--record=sensor:touch_$k"); done
touch_req=()
for k in $(seq -w 0 19); do touch_req+=("--require=scene.touch_$k.0.max>=1"); done
"$TASL" sweep tasks/contour_follow.task --grid constraint_set=0,1,2 --trials 10 --seed 1 \
  --success monitor:finished --require "scene.workpiece.displacement.max<0.005" \
  "${touch_req[@]}" --quiet --out "$OUT/contour_sets" -- --robot mujoco \
  --scene tasks/scenes/contour.xml --vision p_star=first_contact,0.005 \
  --record body:workpiece "${touch_sites[@]}"

bottle=(--success monitor:finished --require "scene.cork_hinge.position.max>0.5" --quiet)
bottle_run=(-- --robot mujoco --scene tasks/scenes/bottle.xml
            --vision p_star=cork_contact,0.005 --record joint:cork_hinge)
for set in wrench=1 wrench=0 motion=0; do
  "$TASL" sweep tasks/bottle_open.task --grid "$set" --trials 10 --seed 1 "${bottle[@]}" \
    --out "$OUT/bottle_$set" "${bottle_run[@]}"
done
TASL="$TASL" bash scripts/table2.sh "$OUT/table2" > /dev/null
"$TASL" sweep tasks/bottle_open_long.task --grid xi_speed=1,3.5 --trials 10 --seed 1 \
  "${bottle[@]}" --out "$OUT/bottle_speedup" "${bottle_run[@]}"
# The paper's speed-up (Fig. 4d) is one of its robustness experiments from the ground-truth
# contact point, as Table II is; the sweep above adds the vision error on top.
"$TASL" sweep tasks/bottle_open_long.task --grid xi_speed=1,3.5 --trials 10 --seed 1 \
  "${bottle[@]}" --out "$OUT/bottle_speedup_truth" -- --robot mujoco \
  --scene tasks/scenes/bottle.xml --vision p_star=cork_contact,0 --record joint:cork_hinge

echo "== contour following: constraint_set 0 motion + wrench, 1 motion only, 2 wrench only"
grep '^| ' "$OUT/contour_sets/sweep.md"
for set in wrench=1 wrench=0 motion=0; do
  echo "== bottle opening, $set (wrench=1: motion + wrench; wrench=0: motion only; motion=0: wrench only)"
  grep '^| ' "$OUT/bottle_$set/sweep.md"
done
for axis in dx dy dz tilt_x tilt_y; do
  echo "== bottle Table II, $axis"
  grep '^| ' "$OUT/table2/$axis/sweep.md"
done
echo "== bottle speed-up (1.5x opener), p* from vision"
grep '^| ' "$OUT/bottle_speedup/sweep.md"
echo "== bottle speed-up (1.5x opener), p* the ground truth"
grep '^| ' "$OUT/bottle_speedup_truth/sweep.md"
echo "section V sweeps: $SECONDS s of wall time"
