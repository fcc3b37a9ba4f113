#!/usr/bin/env bash
# Regenerates the reference meshes in this folder with softgrasp's own mesher
# (constrained Delaunay + quality refinement). Deterministic: the same command gives the
# same file. Usage: bash meshes/make.sh [path/to/softgrasp]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sg=${1:-softgrasp}
cd "$here"
rm -f ./*_tri3_*.msh
gen() { # name-prefix, mesh args...
  local prefix=$1; shift
  "$sg" mesh "$@" -o tmp.msh --json > tmp.json
  local n; n=$(python3 -c 'import json,sys; print(json.load(open("tmp.json"))["nodes"])')
  mv tmp.msh "${prefix}_tri3_${n}.msh"; rm tmp.json
  echo "${prefix}_tri3_${n}.msh"
}
# The thesis's rubber-foam square (§5.5): 0.1 m × 0.1 m.
gen square --shape square --width 0.1 --size 0.005
# Ellipse ring, outer axes 0.164 × 0.118 m (semi-axes 0.082, 0.059), 2 mm wall.
gen ellipse-ring --shape ring --a 0.082 --b 0.059 --wall 0.002 --size 0.0007
# Solid of the scale of Fig. 3.3 (~3,100 vertices, 156 on the boundary): a three-lobed shape.
gen lobed --shape lobed --radius 0.05 --amplitude 0.18 --lobes 3 --size 0.00217 --boundary-size 0.00217
# Disk of radius 0.05 m.
gen disk --shape disk --radius 0.05 --size 0.004
