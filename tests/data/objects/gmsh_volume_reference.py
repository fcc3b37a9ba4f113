#!/usr/bin/env python3
"""Gmsh's tetrahedral meshes of the corpus surfaces, the reference `softgrasp bench mesh` puts
beside softgrasp's own (issue 29): for every surface of objects.json, in metres, Gmsh 4.15.2
classifies the triangles into patches (`classifySurfaces`, 40°, boundary kept, parametrizable
patches), makes a geometry and a volume from the surface loop, and meshes it with
`Mesh.MeshSizeMax` = the object's `size_m`. Writes gmsh_volume_reference.json: per object the
size, vertices, tetrahedra, meshing time (s, best of `--repeat`), the volume against the
surface's, and the smallest and largest dihedral angle.

    pip install gmsh==4.15.2 meshio==5.3.5 numpy
    python3 gmsh_volume_reference.py [--repeat 3] [--only cup,bottle]   # in this folder
"""
import argparse
import json
import math
import os
import time

import gmsh
import meshio
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}


def read_obj(path):
    """v and f lines only (meshio refuses OBJ files with more vt than v lines)."""
    v, f = [], []
    for line in open(path, errors="replace"):
        w = line.split()
        if w and w[0] == "v":
            v.append([float(x) for x in w[1:4]])
        elif w and w[0] == "f":
            idx = [int(x.split("/")[0]) for x in w[1:]]
            idx = [i - 1 if i > 0 else len(v) + i for i in idx]
            f += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    return np.array(v), np.array(f)


def read_surface(path, scale):
    if path.endswith(".obj"):
        pts, tris = read_obj(path)
    else:
        m = meshio.read(path)
        tris = np.vstack([c.data for c in m.cells if c.type == "triangle"])
        pts = m.points[:, :3]
    pts = pts * scale
    # Weld coincident vertices (STL repeats them).
    key = np.round(pts / (1e-9 * np.ptp(pts, axis=0).max()))
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return pts[first], inverse.reshape(-1)[tris]


def surface_volume(p, t):
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    return abs(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def dihedrals(p, tets):
    """Smallest and largest dihedral angle (degrees) over the tetrahedra."""
    x = p[tets]
    lo, hi = 180.0, 0.0
    faces = [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]
    normals = []
    for f in faces:
        n = np.cross(x[:, f[1]] - x[:, f[0]], x[:, f[2]] - x[:, f[0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        # Point away from the opposite vertex.
        opp = [k for k in range(4) if k not in f][0]
        s = np.sign(np.einsum("ij,ij->i", n, x[:, f[0]] - x[:, opp]))
        normals.append(n * s[:, None])
    for i in range(4):
        for j in range(i + 1, 4):
            c = np.clip(-np.einsum("ij,ij->i", normals[i], normals[j]), -1, 1)
            ang = np.degrees(np.arccos(c))
            lo, hi = min(lo, ang.min()), max(hi, ang.max())
    return lo, hi


def mesh_once(p, t, size):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.model.add("s")
    start = time.perf_counter()
    s = gmsh.model.addDiscreteEntity(2)
    gmsh.model.mesh.addNodes(2, s, list(range(1, len(p) + 1)), p.reshape(-1).tolist())
    gmsh.model.mesh.addElementsByType(s, 2, [], (t.reshape(-1) + 1).tolist())
    gmsh.model.mesh.classifySurfaces(math.radians(40), True, True, math.pi)
    gmsh.model.mesh.createGeometry()
    surfaces = [e[1] for e in gmsh.model.getEntities(2)]
    loop = gmsh.model.geo.addSurfaceLoop(surfaces)
    gmsh.model.geo.addVolume([loop])
    gmsh.model.geo.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.model.mesh.generate(3)
    elapsed = time.perf_counter() - start
    tags, coords, _ = gmsh.model.mesh.getNodes()
    xyz = coords.reshape(-1, 3)
    index = {int(tg): k for k, tg in enumerate(tags)}
    _, etags, enodes = gmsh.model.mesh.getElements(3)
    tets = np.array([index[int(n)] for n in enodes[0]]).reshape(-1, 4) if len(enodes) else np.zeros((0, 4), int)
    used = np.unique(tets)
    gmsh.finalize()
    return elapsed, xyz, tets, len(used)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    only = set(filter(None, args.only.split(",")))
    entries = json.load(open(os.path.join(HERE, "objects.json")))
    path = os.path.join(HERE, "gmsh_volume_reference.json")
    out = json.load(open(path)) if os.path.exists(path) else {}
    for e in entries:
        if e["kind"] != "surface" or (only and e["name"] not in only):
            continue
        p, t = read_surface(os.path.join(HERE, e["file"]), UNIT[e["unit"]])
        size = e["size_m"]
        best = None
        for _ in range(args.repeat):
            r = mesh_once(p, t, size)
            if best is None or r[0] < best[0]:
                best = r
        elapsed, xyz, tets, nv = best
        x = xyz[tets]
        vol = np.abs(np.einsum("ij,ij->i", x[:, 1] - x[:, 0], np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))).sum() / 6
        lo, hi = dihedrals(xyz, tets)
        out[e["name"]] = {
            "size_m": size,
            "vertices": int(nv),
            "tets": int(len(tets)),
            "seconds": round(elapsed, 4),
            "volume_m3": float(vol),
            "surface_volume_m3": float(surface_volume(p, t)),
            "min_dihedral_deg": round(float(lo), 3),
            "max_dihedral_deg": round(float(hi), 3),
        }
        print(e["name"], out[e["name"]], flush=True)
    with open(path, "w", newline="\n") as fh:
        json.dump(out, fh, indent=1, sort_keys=True)
        fh.write("\n")


if __name__ == "__main__":
    main()
