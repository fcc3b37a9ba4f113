#!/usr/bin/env python3
"""Check every object listed in objects.json (run by make_objects.py, or alone:
`python3 check_objects.py`). Needs numpy and meshio (and gmsh for the
vertex count at size_m). Readers here are small and independent of the tools
that wrote the files.

Surface checks (after welding vertices with identical coordinates):
closed (every edge in exactly two triangles), consistently oriented (no
directed edge twice), one connected component, every vertex's triangle fan
connected (manifold), no degenerate triangle, positive volume.
Tet checks: all tets positive, boundary closed/oriented/connected/manifold,
dihedral angles, nodes on the base plane.
Writes objects_stats.json and prints a Markdown table.
"""
import json
import math
import os
import re
import struct
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}


# ------------------------------------------------------------------ readers
def read_stl(path):
    data = open(path, "rb").read()
    if len(data) >= 84:
        n = struct.unpack("<I", data[80:84])[0]
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")],
                                count=n, offset=84)
            return rec["v"].reshape(-1, 3).astype(float), np.arange(3 * n).reshape(-1, 3)
    txt = data.decode("ascii")
    v = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", txt)
    V = np.array(v, float)
    return V, np.arange(len(V)).reshape(-1, 3)


def read_obj(path):
    V, F = [], []
    for line in open(path):
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            V.append([float(x) for x in p[1:4]])
        elif p[0] == "f":
            idx = [int(x.split("/")[0]) for x in p[1:]]
            idx = [i - 1 if i > 0 else len(V) + i for i in idx]
            for k in range(1, len(idx) - 1):
                F.append([idx[0], idx[k], idx[k + 1]])
    return np.array(V, float), np.array(F, np.int64)


def read_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header") + len(b"end_header")
    end = data.index(b"\n", end) + 1
    head = data[:end].decode("ascii").splitlines()
    fmt = [h.split()[1] for h in head if h.startswith("format")][0]
    elems, cur = [], None
    for h in head:
        p = h.split()
        if p[0] == "element":
            cur = [p[1], int(p[2]), []]
            elems.append(cur)
        elif p[0] == "property":
            cur[2].append(p[1:])
    T = {"char": "b", "uchar": "B", "int8": "b", "uint8": "B", "short": "h", "ushort": "H",
         "int16": "h", "uint16": "H", "int": "i", "uint": "I", "int32": "i", "uint32": "I",
         "float": "f", "float32": "f", "double": "d", "float64": "d"}
    V = F = None
    if fmt == "ascii":
        toks = data[end:].split()
        pos = 0
        for name, n, props in elems:
            rows = []
            for _ in range(n):
                row = []
                for pr in props:
                    if pr[0] == "list":
                        k = int(toks[pos]); pos += 1
                        row.append([int(t) for t in toks[pos:pos + k]]); pos += k
                    else:
                        row.append(float(toks[pos])); pos += 1
                rows.append(row)
            if name == "vertex":
                V = np.array([r[:3] for r in rows], float)
            elif name == "face":
                F = [r[0] for r in rows]
    else:
        assert fmt == "binary_little_endian", fmt
        pos = end
        for name, n, props in elems:
            if all(pr[0] != "list" for pr in props):
                dt = np.dtype([(pr[1], "<" + T[pr[0]]) for pr in props])
                arr = np.frombuffer(data, dt, n, pos)
                pos += n * dt.itemsize
                if name == "vertex":
                    V = np.stack([arr["x"], arr["y"], arr["z"]], 1).astype(float)
            else:
                rows = []
                for _ in range(n):
                    row = []
                    for pr in props:
                        if pr[0] == "list":
                            c = struct.unpack_from("<" + T[pr[1]], data, pos)[0]
                            pos += struct.calcsize(T[pr[1]])
                            row.append(list(struct.unpack_from(f"<{c}{T[pr[2]]}", data, pos)))
                            pos += c * struct.calcsize(T[pr[2]])
                        else:
                            pos += struct.calcsize(T[pr[0]])
                    rows.append(row)
                if name == "face":
                    F = [r[0] for r in rows]
    tri = []
    for f in F:
        for k in range(1, len(f) - 1):
            tri.append([f[0], f[k], f[k + 1]])
    return V, np.array(tri, np.int64)


def read_surface(path):
    ext = os.path.splitext(path)[1].lower()
    V, F = {".stl": read_stl, ".obj": read_obj, ".ply": read_ply}[ext](path)
    raw_vertices = len(V)
    u, inv = np.unique(V, axis=0, return_inverse=True)
    return u, inv.reshape(-1)[F], raw_vertices


def read_msh_tets(path):
    import meshio
    m = meshio.read(path)
    tets = np.concatenate([c.data for c in m.cells if c.type == "tetra"])
    others = sorted({c.type for c in m.cells} - {"tetra"})
    return np.asarray(m.points, float), np.asarray(tets, np.int64), others


# ------------------------------------------------------------------ checks
def surface_report(V, F):
    r = {}
    used = np.unique(F)
    r["vertices"] = int(len(used))
    r["triangles"] = int(len(F))
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    cr = np.cross(b - a, c - a)
    area2 = np.linalg.norm(cr, axis=1)
    L = np.ptp(V[used], axis=0).max()
    same = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])
    r["degenerate"] = int(((area2 <= 1e-12 * L * L) | same).sum())
    he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    und, cnt = np.unique(np.sort(he, 1), axis=0, return_counts=True)
    r["edges_not_shared_by_2"] = int((cnt != 2).sum())
    _, dcnt = np.unique(he, axis=0, return_counts=True)
    r["directed_edges_repeated"] = int((dcnt > 1).sum())
    # components over edges
    parent = np.arange(len(V))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x
    for p, q in und:
        rp, rq = find(p), find(q)
        if rp != rq:
            parent[rp] = rq
    r["components"] = len({find(x) for x in used})
    # vertex fans
    bad = 0
    inc = {}
    for t, f in enumerate(F):
        for v in f:
            inc.setdefault(int(v), []).append(t)
    for v, ts in inc.items():
        nb = {}
        for t in ts:
            for x in F[t]:
                if x != v:
                    nb.setdefault(int(x), []).append(t)
        seen, st = {ts[0]}, [ts[0]]
        while st:
            t = st.pop()
            for x in F[t]:
                if x == v:
                    continue
                for t2 in nb[int(x)]:
                    if t2 not in seen:
                        seen.add(t2)
                        st.append(t2)
        bad += len(seen) != len(ts)
    r["nonmanifold_vertices"] = bad
    r["euler"] = int(len(used) - len(und) + len(F))
    r["genus"] = (2 - r["euler"]) // 2
    r["volume"] = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    r["area"] = float(area2.sum() / 2)
    r["bbox_min"] = V[used].min(0).tolist()
    r["bbox_max"] = V[used].max(0).tolist()
    r["ok"] = bool(r["degenerate"] == 0 and r["edges_not_shared_by_2"] == 0
                   and r["directed_edges_repeated"] == 0 and r["components"] == 1
                   and r["nonmanifold_vertices"] == 0 and r["volume"] > 0)
    return r


def dihedral_angles(P, T):
    """All 6 interior dihedral angles (degrees) of every tet."""
    X = P[T]
    # faces opposite to vertex i; outward normals
    faces = [(1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)]
    N = []
    for (i, j, k) in faces:
        n = np.cross(X[:, j] - X[:, i], X[:, k] - X[:, i])
        N.append(n / np.linalg.norm(n, axis=1)[:, None])
    ang = []
    for p in range(4):
        for q in range(p + 1, 4):
            c = np.clip(-(N[p] * N[q]).sum(1), -1, 1)
            ang.append(np.degrees(np.arccos(c)))
    return np.stack(ang, 1)


def tet_report(P, T):
    r = {}
    X = P[T]
    vol6 = np.einsum("ij,ij->i", X[:, 1] - X[:, 0], np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 0]))
    used = np.unique(T)
    r["vertices"] = int(len(used))
    r["unused_nodes"] = int(len(P) - len(used))
    r["tets"] = int(len(T))
    r["nonpositive_tets"] = int((vol6 <= 0).sum())
    r["volume"] = float(vol6.sum() / 6)
    d = dihedral_angles(P, T)
    r["min_dihedral_deg"] = float(d.min())
    r["max_dihedral_deg"] = float(d.max())
    r["tets_min_dihedral_below_3deg"] = int((d.min(1) < 3).sum())
    r["tets_min_dihedral_below_10deg"] = int((d.min(1) < 10).sum())
    # boundary faces: faces used once, oriented outward (vertex-order of a positive tet)
    fl = np.concatenate([T[:, [1, 2, 3]], T[:, [0, 3, 2]], T[:, [0, 1, 3]], T[:, [0, 2, 1]]])
    key = np.sort(fl, 1)
    _, idx, cnt = np.unique(key, axis=0, return_index=True, return_counts=True)
    r["interior_faces_shared_by_more_than_2"] = int((cnt > 2).sum())
    B = fl[idx[cnt == 1]]
    s = surface_report(P, B)
    r["boundary"] = {k: s[k] for k in ("triangles", "vertices", "edges_not_shared_by_2",
                                        "directed_edges_repeated", "components",
                                        "nonmanifold_vertices", "degenerate", "genus", "volume")}
    r["bbox_min"] = s["bbox_min"]
    r["bbox_max"] = s["bbox_max"]
    zmin = P[used, 2].min()
    r["nodes_on_zmin"] = int((np.abs(P[used, 2] - zmin) <= 1e-9 * np.ptp(P[used], 0).max()).sum())
    r["ok"] = bool(s["ok"] and r["nonpositive_tets"] == 0 and r["unused_nodes"] == 0
                   and r["interior_faces_shared_by_more_than_2"] == 0
                   and abs(s["volume"] - r["volume"]) <= 1e-9 * abs(r["volume"]))
    return r


def vertices_at_size(path, unit, size_m):
    """Tet-mesh the surface with Gmsh at the uniform size size_m after
    classifying and reparametrising it (as in Gmsh tutorial t13) and return the
    vertex count; None if Gmsh cannot do it."""
    try:
        import gmsh
    except ImportError:
        return None
    V, F, _ = read_surface(path)
    V = V * UNIT[unit]
    tmp = os.path.join(HERE, ".tmp_check.stl")
    from make_objects import write_stl_binary
    write_stl_binary(tmp, V, F, "tmp")
    try:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.merge(tmp)
        gmsh.model.mesh.classifySurfaces(40 * math.pi / 180, True, True, math.pi)
        gmsh.model.mesh.createGeometry()
        s = gmsh.model.getEntities(2)
        sl = gmsh.model.geo.addSurfaceLoop([t for _, t in s])
        gmsh.model.geo.addVolume([sl])
        gmsh.model.geo.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", size_m)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size_m)
        gmsh.option.setNumber("Mesh.Algorithm3D", 1)
        gmsh.model.mesh.generate(3)
        n = len(gmsh.model.mesh.getNodes()[0])
    except Exception as e:  # noqa
        print("   (gmsh remesh failed:", e, ")")
        n = None
    finally:
        gmsh.finalize()
        os.remove(tmp)
    return n


def main():
    entries = json.load(open(os.path.join(HERE, "objects.json")))
    stats, ok_all = {}, True
    for e in entries:
        p = os.path.join(HERE, e["file"])
        s = UNIT[e["unit"]]
        if e["kind"] == "surface":
            V, F, raw = read_surface(p)
            r = surface_report(V, F)
            r["file_vertices"] = raw
            r["vertices_at_size_m"] = vertices_at_size(p, e["unit"], e["size_m"])
        else:
            P, T, others = read_msh_tets(p)
            r = tet_report(P, T)
            r["other_cell_types"] = others
        r["bbox_min_m"] = [x * s for x in r["bbox_min"]]
        r["bbox_max_m"] = [x * s for x in r["bbox_max"]]
        r["volume_m3"] = r["volume"] * s ** 3
        r["bytes"] = os.path.getsize(p)
        stats[e["name"]] = r
        ok_all &= r["ok"]
        print(("OK  " if r["ok"] else "BAD ") + e["name"], json.dumps(
            {k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.items()
             if k not in ("bbox_min", "bbox_max", "bbox_min_m", "bbox_max_m")}))
    with open(os.path.join(HERE, "objects_stats.json"), "w", newline="\n") as fh:
        json.dump(stats, fh, indent=1, sort_keys=True)
        fh.write("\n")
    print()
    print("| name | file | unit | up | triangles / tets | vertices | bbox (m) | volume (m^3) | covers |")
    print("|---|---|---|---|---|---|---|---|---|")
    for e in entries:
        r = stats[e["name"]]
        n = f"{r['triangles']} tri" if e["kind"] == "surface" else f"{r['tets']} tets"
        ext = [b - a for a, b in zip(r["bbox_min_m"], r["bbox_max_m"])]
        bb = "[" + ", ".join(f"{a:.4g}" for a in r["bbox_min_m"]) + "] .. [" + \
             ", ".join(f"{b:.4g}" for b in r["bbox_max_m"]) + "] (" + \
             " x ".join(f"{x * 1000:.1f}" for x in ext) + " mm)"
        print(f"| {e['name']} | {e['file']} | {e['unit']} | {e['up']} | {n} | {r['vertices']} | {bb} | "
              f"{r['volume_m3']:.4e} | {', '.join(e['covers'])} |")
    print()
    print("total bytes", sum(r["bytes"] for r in stats.values()))
    return ok_all


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    sys.exit(0 if main() else 1)
