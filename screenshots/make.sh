#!/usr/bin/env bash
# The README's screenshots are also the snapshot-test references: one per committed scene.
#   bash screenshots/make.sh [path/to/softgrasp]          regenerates them (and the README GIF)
#   bash screenshots/make.sh --check [path/to/softgrasp]  renders every scene afresh and compares
#                                                         it with its reference (fails beyond the
#                                                         tolerance of `softgrasp screenshot`)
# Renders with `softgrasp screenshot` under Xvfb + Mesa lavapipe (WGPU_BACKEND=vulkan).
set -euo pipefail
cd "$(dirname "$0")/.."
check=0
if [ "${1:-}" = "--check" ]; then
  check=1
  shift
fi
sg=${1:-softgrasp}
run() { WGPU_BACKEND=vulkan xvfb-run -a -s "-screen 0 1600x1000x24" "$sg" "$@" 2>/dev/null; }

# scene → reference image (other scripts and the README use these names)
pairs=(
  "assets/scenes/default_mid_squeeze.json screenshots/workbench_default.png"
  "assets/scenes/failing_placement.json screenshots/workbench_failing.png"
  "assets/scenes/map_panel.json screenshots/workbench_map.png"
  "assets/scenes/area_contact.json screenshots/workbench_area.png"
  "assets/scenes/planning_ring.json screenshots/workbench_plan_ring.png"
  "assets/scenes/planning_solid.json screenshots/workbench_plan_solid.png"
  "assets/scenes/bem_engine.json screenshots/workbench_bem.png"
  "assets/scenes/sphere.json screenshots/workbench_sphere.png"
  "assets/scenes/jelly.json screenshots/workbench_jelly.png"
  "assets/scenes/jelly_clipped.json screenshots/workbench_jelly_clipped.png"
  "assets/scenes/foam_cube.json screenshots/workbench_foam_cube.png"
  "assets/scenes/restore_sphere.json screenshots/workbench_restore_sphere.png"
  "assets/scenes/restore_jelly.json screenshots/workbench_restore_jelly.png"
  "assets/scenes/compare_measurement.json screenshots/workbench_compare.png"
  "assets/scenes/pickup_jelly.json screenshots/workbench_pickup_jelly.png"
  "assets/scenes/pickup_foam_cube.json screenshots/workbench_pickup_foam_cube.png"
)

# Every committed scene has a reference.
for scene in assets/scenes/*.json; do
  printf '%s\n' "${pairs[@]}" | grep -q "^$scene " || {
    echo "screenshots/make.sh: $scene has no reference image; add it to the list" >&2
    exit 1
  }
done

if [ "$check" = 1 ]; then
  tmp=$(mktemp -d)
  failed=0
  for p in "${pairs[@]}"; do
    read -r scene ref <<<"$p"
    echo "== $scene"
    run screenshot "$scene" -o "$tmp/$(basename "$ref")" --compare "$ref" || failed=1
  done
  [ "$failed" = 0 ] || { echo "snapshot differences: fresh renders in $tmp" >&2; exit 1; }
  exit 0
fi

for p in "${pairs[@]}"; do
  read -r scene ref <<<"$p"
  run screenshot "$scene" -o "$ref"
done
# The README's animation: the default squeeze, half size.
run animate assets/scenes/default_mid_squeeze.json -o docs/figures/squeeze_default.gif \
  --frames 30 --fps 12 --downscale 2
# A 3D animation: the jelly's sag growing to the scene's exaggeration while the view turns.
run animate assets/scenes/jelly.json -o docs/figures/jelly_sag.gif \
  --frames 24 --fps 12 --downscale 2 --orbit 0.25
# The pick-up of the jelly: every second recorded state, rest → squeeze → lift.
run animate assets/scenes/pickup_jelly.json -o docs/figures/pickup_jelly.gif \
  --frames 39 --fps 8 --downscale 2
