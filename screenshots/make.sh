#!/usr/bin/env bash
# Regenerates the README's screenshots with `softgrasp screenshot` under Xvfb + Mesa lavapipe.
# Usage: bash screenshots/make.sh [path/to/softgrasp]
set -euo pipefail
cd "$(dirname "$0")/.."
sg=${1:-softgrasp}
shot() { WGPU_BACKEND=vulkan xvfb-run -a -s "-screen 0 1600x1000x24" "$sg" screenshot "$@" 2>/dev/null; }
shot assets/scenes/default_mid_squeeze.json -o screenshots/workbench_default.png
shot assets/scenes/failing_placement.json -o screenshots/workbench_failing.png
shot assets/scenes/map_panel.json -o screenshots/workbench_map.png
shot assets/scenes/area_contact.json -o screenshots/workbench_area.png
shot assets/scenes/planning_ring.json -o screenshots/workbench_plan_ring.png
shot assets/scenes/planning_solid.json -o screenshots/workbench_plan_solid.png
shot assets/scenes/bem_engine.json -o screenshots/workbench_bem.png
