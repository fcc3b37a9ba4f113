#!/usr/bin/env bash
# Regenerates the reference meshes in this folder with softgrasp's own meshers
# (2D: constrained Delaunay + quality refinement; 3D: isosurface stuffing, extruded
# layers, Kuhn boxes). Deterministic: the same command gives the
# same file. Usage: bash meshes/make.sh [path/to/softgrasp]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sg=${1:-softgrasp}
cd "$here"
rm -f ./*_tri3_*.msh ./*_tet4_*.msh
gen() { # name-prefix, mesh args...
  local prefix=$1; shift
  local elem=tri3
  "$sg" mesh "$@" -o tmp.msh --json > tmp.json
  local n; n=$(python3 -c 'import json,sys; print(json.load(open("tmp.json"))["nodes"])')
  if [ "$(python3 -c 'import json,sys; print(json.load(open("tmp.json"))["dimension"])')" = 3 ]; then elem=tet4; fi
  mv tmp.msh "${prefix}_${elem}_${n}.msh"; rm tmp.json
  echo "${prefix}_${elem}_${n}.msh"
}
# The thesis's rubber-foam square (§5.5): 0.1 m × 0.1 m.
gen square --shape square --width 0.1 --size 0.005
# Ellipse ring, outer axes 0.164 × 0.118 m (semi-axes 0.082, 0.059), 2 mm wall.
gen ellipse-ring --shape ring --a 0.082 --b 0.059 --wall 0.002 --size 0.0007
# Solid of the scale of Fig. 3.3 (~3,100 vertices, 156 on the boundary): a three-lobed shape.
gen lobed --shape lobed --radius 0.05 --amplitude 0.18 --lobes 3 --size 0.00217 --boundary-size 0.00217
# Disk of radius 0.05 m.
gen disk --shape disk --radius 0.05 --size 0.004
# 3D (isosurface stuffing and extruded layers; see the README's 3D section).
# The thesis's ball: radius 0.05 m, about 367 vertices.
gen sphere --shape sphere --radius 0.05 --size 0.0165
# The same ball at size R/5 (volume 1.0 % short of 4/3 pi R^3).
gen sphere --shape sphere --radius 0.05 --size 0.01
# The thesis's jelly: frustum of height 0.031 m, bottom diameter 0.062 m, top 0.050 m,
# about 1,100 vertices; its base lies exactly in z = 0.
gen jelly --shape frustum --bottom-radius 0.031 --top-radius 0.025 --height 0.031 --size 0.0055
# A 0.1 m cube of foam.
gen cube --shape box --extent 0.1,0.1,0.1 --size 0.01
