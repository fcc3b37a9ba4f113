#!/usr/bin/env python3
"""Regenerate the softgrasp object corpus in this folder (tests/data/objects/).

Every object is either written by Gmsh (OpenCASCADE geometry tessellated or
tet-meshed by Gmsh) or copied byte for byte out of a package published on PyPI.
Nothing here is hand-made geometry: this script only drives the tools, writes
the triangles Gmsh produced (re-oriented outward where needed) and checks them.

Setup (exact versions used to produce the committed files):

    python3 -m venv /tmp/venv
    /tmp/venv/bin/pip install gmsh==4.15.2 numpy==2.4.6 meshio==5.3.5 \
        scipy==1.17.1 scikit-fem==12.0.2
    nice -n 10 /tmp/venv/bin/python make_objects.py          # writes + checks
    nice -n 10 /tmp/venv/bin/python make_objects.py --check  # only checks

Shipped files are taken from installed packages when the installed version is
the pinned one, otherwise the pinned wheel is fetched once with
`pip download --no-deps <pkg>==<version>` into $SOFTGRASP_WHEEL_CACHE
(default ~/.cache/softgrasp-wheels) and read from the wheel (a zip file).
Their SHA-256 is checked, so a different upstream file is caught.
Packages read that way: gmsh 4.15.2 (its wheel ships share/doc/gmsh with the
tutorial and example data), pyvista 0.49.3, robosuite 1.5.2 (156 MB wheel).

Determinism: General.NumThreads=1, Mesh.RandomFactor=1e-9, Mesh.RandomSeed=1,
Delaunay (not HXT) in 3D; files are written in a fixed node/element order.
Running the script twice gives identical bytes (checked with sha256sum).
"""
import argparse
import hashlib
import importlib.metadata as md
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import zipfile

import numpy as np
import gmsh

HERE = os.path.dirname(os.path.abspath(__file__))
GMSH_VERSION = "4.15.2"
PINNED = {"gmsh": GMSH_VERSION, "pyvista": "0.49.3", "robosuite": "1.5.2"}

# (package, path inside the wheel, unused) of every shipped file that is read.
GMSH_DOC = "gmsh-4.15.2.data/data/share/doc/gmsh/"
SHIPPED = {
    "t20_step": ("gmsh", GMSH_DOC + "tutorials/t20_data.step", None),
    "as1_step": ("gmsh", GMSH_DOC + "examples/api/as1-tu-203.stp", None),
    "t13_stl": ("gmsh", GMSH_DOC + "tutorials/t13_data.stl", None),
    "sphere_stl": ("gmsh", GMSH_DOC + "examples/simple_geo/sphere-surf.stl", None),
    "nut_ply": ("pyvista", "pyvista/examples/nut.ply", None),
    "can_obj": ("robosuite", "robosuite/models/assets/objects/meshes/can.obj", None),
    "lemon_obj": ("robosuite", "robosuite/models/assets/objects/meshes/lemon.obj", None),
}
# SHA-256 of the shipped files read from the pinned wheels
SHA256 = {
    "t20_step": "473523083e755b6e2536d4cebdd20f8ada018683e5c1938503f26c588783ad15",
    "as1_step": "d40db2ed6f741d2955329f9751c7e3e0a14cbfeb4e11d8338cf110765b9042f9",
    "t13_stl": "4b9431c0dddde5b7e4f6b09506443c7ae1e3134646e2a9447e09a77379fdbd70",
    "sphere_stl": "3ed4f5d836622462fd4c81faf8a28135084841d698bd2222977098a1ad5116a7",
    "nut_ply": "51df5ca42ddbac9123e59678d532557278b11dee915274c98ea8897acc604c0a",
    "can_obj": "1904183501b49346131ed46bd1ee6fbf2c14f394c233ef9df048758c9a4b5118",
    "lemon_obj": "97cbc7113211f9525427cfd9087b891fb32eef55a5f691b1227c4f498e5bd99e",
}


# --------------------------------------------------------------------------
# shipped files
# --------------------------------------------------------------------------
def _installed_bytes(pkg, member):
    try:
        dist = md.distribution(pkg)
    except md.PackageNotFoundError:
        return None
    if dist.version != PINNED[pkg]:
        return None
    rel = member.split(".data/data/", 1)[1] if ".data/data/" in member else member
    for f in dist.files or []:
        if str(f).replace("\\", "/").endswith(rel):
            p = f.locate()
            if os.path.isfile(p):
                with open(p, "rb") as fh:
                    return fh.read()
    return None


def _wheel_bytes(pkg, member):
    cache = os.environ.get("SOFTGRASP_WHEEL_CACHE",
                           os.path.expanduser("~/.cache/softgrasp-wheels"))
    os.makedirs(cache, exist_ok=True)
    ver = PINNED[pkg]
    norm = pkg.replace("-", "_")

    def find():
        for n in sorted(os.listdir(cache)):
            if n.startswith(f"{norm}-{ver}-") and n.endswith(".whl"):
                return os.path.join(cache, n)
        return None
    whl = find()
    if whl is None:
        subprocess.check_call([sys.executable, "-m", "pip", "download", "--no-deps",
                               "--only-binary", ":all:", "-d", cache, f"{pkg}=={ver}"])
        whl = find()
    with zipfile.ZipFile(whl) as z:
        return z.read(member)


def shipped(key):
    pkg, member, _ = SHIPPED[key]
    data = _installed_bytes(pkg, member)
    if data is None:
        data = _wheel_bytes(pkg, member)
    h = hashlib.sha256(data).hexdigest()
    want = SHA256.get(key)
    if want is not None and h != want:
        raise SystemExit(f"{key}: sha256 {h} differs from the recorded {want}")
    return data, h


def shipped_path(key, tmpdir):
    data, h = shipped(key)
    p = os.path.join(tmpdir, os.path.basename(SHIPPED[key][1]))
    with open(p, "wb") as fh:
        fh.write(data)
    return p, h


# --------------------------------------------------------------------------
# gmsh helpers
# --------------------------------------------------------------------------
def gmsh_reset(size):
    gmsh.clear()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.Verbosity", 1)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomFactor", 1e-9)
    gmsh.option.setNumber("Mesh.RandomSeed", 1)
    gmsh.option.setNumber("Mesh.Algorithm", 6)      # Frontal-Delaunay 2D
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)    # Delaunay 3D (deterministic)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 1.0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.ScalingFactor", 1.0)
    gmsh.option.setNumber("Mesh.Optimize", 1)
    gmsh.option.setNumber("Mesh.OptimizeNetgen", 0)
    gmsh.option.setNumber("Mesh.SaveAll", 0)
    gmsh.option.setNumber("Mesh.Binary", 0)
    gmsh.option.setNumber("Geometry.OCCBoundsUseStl", 1)


def single_volume():
    vols = gmsh.model.getEntities(3)
    assert len(vols) == 1, vols
    return vols[0][1]


def surface_triangles():
    """Nodes (N x 3) and triangles (M x 3, 0-based) of the boundary of the
    single volume, after gmsh.model.mesh.generate(2)."""
    vol = single_volume()
    faces = [abs(t) for _, t in gmsh.model.getBoundary([(3, vol)], oriented=False)]
    tris = []
    for f in sorted(faces):
        et, _, nt = gmsh.model.mesh.getElements(2, f)
        for t, n in zip(et, nt):
            assert t == 2, ("non-triangle surface element", t)
            tris.append(np.asarray(n, np.int64).reshape(-1, 3))
    T = np.concatenate(tris)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    xyz = np.asarray(xyz).reshape(-1, 3)
    order = np.argsort(tags)
    tags, xyz = np.asarray(tags)[order], xyz[order]
    used = np.unique(T)
    pos = np.searchsorted(tags, used)
    V = xyz[pos]
    F = np.searchsorted(used, T)
    return V, orient_outward(F, V)


def orient_outward(F, V):
    """Make the orientation consistent (BFS over edge neighbours) and outward
    (positive signed volume). Only flips triangles, never moves nodes."""
    F = F.copy()
    m = len(F)
    edges = {}
    for t in range(m):
        for k in range(3):
            a, b = F[t, k], F[t, (k + 1) % 3]
            edges.setdefault((min(a, b), max(a, b)), []).append(t)
    seen = np.zeros(m, bool)
    for start in range(m):
        if seen[start]:
            continue
        seen[start] = True
        stack = [start]
        while stack:
            t = stack.pop()
            for k in range(3):
                a, b = F[t, k], F[t, (k + 1) % 3]
                for u in edges[(min(a, b), max(a, b))]:
                    if u == t or seen[u]:
                        continue
                    # neighbour must traverse the shared edge as b -> a
                    fu = list(F[u])
                    i = fu.index(a)
                    if fu[(i + 1) % 3] == b:
                        F[u] = F[u][::-1]
                    seen[u] = True
                    stack.append(u)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    return F


def signed_volume(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


# --------------------------------------------------------------------------
# writers (surface files are written here from Gmsh's nodes and triangles)
# --------------------------------------------------------------------------
def write_stl_binary(path, V, F, header):
    V32 = V.astype("<f4")
    a, b, c = V32[F[:, 0]].astype(float), V32[F[:, 1]].astype(float), V32[F[:, 2]].astype(float)
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"] = n
    rec["v"] = V32[F]
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii")[:80].ljust(80, b" "))
        fh.write(struct.pack("<I", len(F)))
        fh.write(rec.tobytes())


def write_obj(path, V, F, comment):
    with open(path, "w", newline="\n") as fh:
        fh.write(f"# {comment}\n")
        fh.write("o object\n")
        for x, y, z in V:
            fh.write(f"v {x:.9g} {y:.9g} {z:.9g}\n")
        for a, b, c in F + 1:
            fh.write(f"f {a} {b} {c}\n")


def write_ply(path, V, F, comment, binary):
    head = ["ply", "format binary_little_endian 1.0" if binary else "format ascii 1.0",
            f"comment {comment}", f"element vertex {len(V)}",
            "property float x", "property float y", "property float z",
            f"element face {len(F)}", "property list uchar int vertex_indices",
            "end_header"]
    with open(path, "wb") as fh:
        fh.write(("\n".join(head) + "\n").encode("ascii"))
        if binary:
            fh.write(V.astype("<f4").tobytes())
            rec = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
            rec["n"] = 3
            rec["i"] = F
            fh.write(rec.tobytes())
        else:
            lines = [f"{x:.8g} {y:.8g} {z:.8g}" for x, y, z in V.astype("<f4").astype(float)]
            lines += [f"3 {a} {b} {c}" for a, b, c in F]
            fh.write(("\n".join(lines) + "\n").encode("ascii"))


def write_surface(name, fmt, V, F, comment):
    path = os.path.join(HERE, name)
    if fmt == "stl":
        write_stl_binary(path, V, F, comment)
    elif fmt == "obj":
        write_obj(path, V, F, comment)
    elif fmt == "ply":
        write_ply(path, V, F, comment, binary=True)
    elif fmt == "ply-ascii":
        write_ply(path, V, F, comment, binary=False)
    else:
        raise ValueError(fmt)


def write_tets(name, scale, version):
    """Write the volume's tetrahedra (only) with Gmsh itself."""
    vol = single_volume()
    gmsh.model.addPhysicalGroup(3, [vol], 1, "solid")
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.option.setNumber("Mesh.ScalingFactor", scale)
    gmsh.option.setNumber("Mesh.Binary", 0)
    gmsh.write(os.path.join(HERE, name))
    gmsh.option.setNumber("Mesh.ScalingFactor", 1.0)


def surf_mesh(size, curvature=0):
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", curvature)
    gmsh.model.mesh.generate(2)


# --------------------------------------------------------------------------
# geometry (all OCC geometry is built in millimetres)
# --------------------------------------------------------------------------
occ = None  # set in main()


def geo_cup(wall=8, bottom=8):
    """Mug: outer R 40, height 95, walls `wall` and `bottom` mm thick, torus handle."""
    body = occ.addCylinder(0, 0, 0, 0, 0, 95, 40)
    handle = occ.addTorus(46, 0, 50, 24, 5.5, zAxis=[0, 1, 0])
    fused, _ = occ.fuse([(3, body)], [(3, handle)])
    cavity = occ.addCylinder(0, 0, bottom, 0, 0, 95, 40 - wall)
    occ.cut(fused, [(3, cavity)])
    occ.synchronize()


def geo_mug_thin():
    """Mug with thin walls: wall 4 mm, bottom 4 mm."""
    geo_cup(wall=4, bottom=4)


def geo_bottle():
    """Solid bottle, 205 mm: body R 32 + shoulder cone + neck R 13, with a
    punt (spherical recess, 12 mm deep, R 22 at the base) so that only a ring
    22 mm < r < 32 mm (minus a 3 mm fillet) touches the table."""
    body = occ.addCylinder(0, 0, 0, 0, 0, 140, 32)
    shoulder = occ.addCone(0, 0, 140, 0, 0, 40, 32, 13)
    neck = occ.addCylinder(0, 0, 180, 0, 0, 25, 13)
    lip = occ.addTorus(0, 0, 202, 13, 2.5)
    out, _ = occ.fuse([(3, body)], [(3, shoulder), (3, neck), (3, lip)])
    occ.synchronize()
    # punt: sphere through the circle r=22 at z=0 with apex at z=12
    zc = (22.0 ** 2 - 12.0 ** 2) / (2 * 12.0)
    punt = occ.addSphere(0, 0, -zc, zc + 12.0)
    out, _ = occ.cut(out, [(3, punt)])
    occ.synchronize()
    # apply fillets one radius at a time (curves are renumbered by each fillet)
    for z0, rad, rr in ((140.0, 20.0, None), (180.0, 8.0, None), (0.0, 3.0, 32.0)):
        vol = single_volume()
        cs = []
        for _, c in gmsh.model.getEntities(1):
            xmin, ymin, zmin, xmax, ymax, zmax = gmsh.model.getBoundingBox(1, c)
            if abs(zmin - z0) < 1e-3 and abs(zmax - z0) < 1e-3:
                if rr is None or abs(max(xmax, ymax) - rr) < 0.5:
                    cs.append(c)
        assert cs, (z0, "no curve")
        occ.fillet([vol], cs, [rad])
        occ.synchronize()


def geo_stool():
    """Three-legged stool, 300 mm: seat R 130 x 30 mm, legs R 14."""
    seat = occ.addCylinder(0, 0, 270, 0, 0, 30, 130)
    legs = []
    for k in range(3):
        a = 2 * math.pi * k / 3 + math.pi / 2
        legs.append((3, occ.addCylinder(95 * math.cos(a), 95 * math.sin(a), 0, 0, 0, 275, 14)))
    occ.fuse([(3, seat)], legs)
    occ.synchronize()


def geo_ball():
    occ.addSphere(0, 0, 32.5, 32.5)
    occ.synchronize()


def geo_blob():
    """Smooth blob: three fused ellipsoids with filleted intersection curves."""
    def ellipsoid(c, a):
        s = occ.addSphere(c[0], c[1], c[2], 1.0)
        occ.dilate([(3, s)], c[0], c[1], c[2], a[0], a[1], a[2])
        return s
    e1 = ellipsoid((0, 0, 26), (40, 28, 26))
    e2 = ellipsoid((24, 8, 40), (22, 20, 18))
    e3 = ellipsoid((-20, -6, 36), (20, 18, 18))
    occ.fuse([(3, e1)], [(3, e2), (3, e3)])
    occ.synchronize()
    vol = single_volume()
    # intersection curves bound two different faces; the sphere seams bound
    # one (periodic) face on both sides and are left alone
    cs = []
    for _, c in gmsh.model.getEntities(1):
        up, _ = gmsh.model.getAdjacencies(1, c)
        if len(set(up)) == 2:
            cs.append(c)
    occ.fillet([vol], cs, [6.0])
    occ.synchronize()
    # rest the blob on the table (z = 0 at its lowest point)
    zmin = gmsh.model.getBoundingBox(-1, -1)[2]
    occ.translate(gmsh.model.getEntities(3), 0, 0, -zmin)
    occ.synchronize()


def geo_block_mm():
    """Block as a CAD tool would export it: millimetres, +y up. 90 (x) x 30
    (y, up) x 50 (z) mm, corners at 0..90, 0..30, 0..50, a vertical (along y)
    through hole R 12 at its centre, vertical edges filleted R 5."""
    box = occ.addBox(0, 0, 0, 90, 30, 50)
    occ.synchronize()
    vertical = []
    for _, c in gmsh.model.getEntities(1):
        b = gmsh.model.getBoundingBox(1, c)
        if abs(b[0] - b[3]) < 1e-9 and abs(b[2] - b[5]) < 1e-9:
            vertical.append(c)
    occ.fillet([box], vertical, [5.0])
    occ.synchronize()
    vol = single_volume()
    hole = occ.addCylinder(45, -1, 25, 0, 32, 0, 12)
    occ.cut([(3, vol)], [(3, hole)])
    occ.synchronize()


def import_step(key, tmp):
    p, _ = shipped_path(key, tmp)
    occ.importShapes(p)
    occ.synchronize()


def keep_volume(tag):
    others = [(3, t) for _, t in gmsh.model.getEntities(3) if t != tag]
    occ.remove(others, recursive=True)
    occ.synchronize()
    assert [t for _, t in gmsh.model.getEntities(3)] == [tag]


# --------------------------------------------------------------------------
# the corpus
# --------------------------------------------------------------------------
GMSH_LIC = "GPL-2.0-or-later (Gmsh licence, with the Gmsh linking exception)"
OCC_SRC = f"generated with Gmsh {GMSH_VERSION} (PyPI gmsh=={GMSH_VERSION}), OpenCASCADE kernel (gmsh.model.occ), script make_objects.py"
GEN_LIC = ("MIT OR Apache-2.0 (softgrasp's licence: geometry made by make_objects.py; "
           "Gmsh, GPL-2.0-or-later, is only the tool that meshed it)")

def build_all(tmp):
    entries = []

    def add(**kw):
        entries.append(kw)

    # 1. cup ------------------------------------------------------------------
    gmsh_reset(4.0)
    geo_cup()
    surf_mesh(5.0, curvature=10)
    V, F = surface_triangles()
    write_surface("cup.stl", "stl", V * 1e-3, F, "softgrasp cup: Gmsh 4.15.2 OCC, metres, z up")
    add(name="cup", file="cup.stl", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_cup()", licence=GEN_LIC,
        covers=["cup_handle", "flat_base"], size_m=0.0045,
        material={"young": 5.0e5, "poisson": 0.45, "density": 1100.0},
        notes="Mug 80 mm diameter x 95 mm tall, wall 8 mm, bottom 8 mm, torus handle (tube 11 mm). Binary STL.")

    # 1b. thin-walled mug ------------------------------------------------------
    gmsh_reset(4.0)
    geo_mug_thin()
    surf_mesh(5.0, curvature=10)
    V, F = surface_triangles()
    write_surface("mug_thin.stl", "stl", V * 1e-3, F, "softgrasp thin mug: Gmsh 4.15.2 OCC, metres, z up")
    add(name="mug_thin", file="mug_thin.stl", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_mug_thin()", licence=GEN_LIC,
        covers=["cup_handle", "flat_base", "thin_wall"], size_m=0.005,
        material={"young": 5.0e5, "poisson": 0.45, "density": 1100.0},
        notes="Mug 80 mm diameter x 95 mm tall, wall 4 mm, bottom 4 mm, torus handle (tube 11 mm): walls thinner than the element size. Binary STL.")

    # 2. bottle ---------------------------------------------------------------
    gmsh_reset(5.0)
    geo_bottle()
    surf_mesh(5.0, curvature=10)
    V, F = surface_triangles()
    write_surface("bottle.stl", "stl", V * 1e-3, F, "softgrasp bottle: Gmsh 4.15.2 OCC, metres, z up")
    add(name="bottle", file="bottle.stl", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_bottle()", licence=GEN_LIC,
        covers=["ring_base"], size_m=0.006,
        material={"young": 3.0e5, "poisson": 0.4, "density": 950.0},
        notes="Solid bottle 64 mm diameter x 205 mm, pushed-in base (spherical punt 12 mm deep, radius 22 mm at z=0): only the annulus 22 mm < r < ~29 mm lies on z=0; centre of mass on the axis above the punt. Binary STL.")

    # 3. stool (surface OBJ) + the same stool as MSH 2.2 tets -----------------
    gmsh_reset(8.0)
    geo_stool()
    surf_mesh(9.0, curvature=12)
    V, F = surface_triangles()
    write_surface("stool.obj", "obj", V * 1e-3, F, "softgrasp stool: Gmsh 4.15.2 OCC, metres, z up")
    add(name="stool", file="stool.obj", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_stool()", licence=GEN_LIC,
        covers=["feet"], size_m=0.01,
        material={"young": 2.0e5, "poisson": 0.3, "density": 300.0},
        notes="Three-legged stool 300 mm tall, seat 260 mm diameter x 30 mm, legs 28 mm diameter on a 95 mm radius; the three leg ends are the only contact (feet). OBJ (v/f only).")
    gmsh_reset(12.0)
    geo_stool()
    gmsh.model.mesh.generate(3)
    write_tets("stool_tets_v22.msh", 1e-3, 2.2)
    add(name="stool_tets_v22", file="stool_tets_v22.msh", unit="m", up="z", kind="tets",
        source=OCC_SRC + ": geo_stool(), tetrahedralised by Gmsh (Delaunay 3D, optimised), MSH 2.2 ASCII",
        licence=GEN_LIC, covers=["feet"], size_m=None,
        material={"young": 2.0e5, "poisson": 0.3, "density": 300.0},
        notes="Same stool as stool.obj, 12 mm tets, Gmsh MSH 2.2 ASCII, only 4-node tetrahedra (physical volume 1 'solid'). Fix the nodes with z=0 (three discs) for a sag test.")

    # 4. ball (binary PLY) ----------------------------------------------------
    gmsh_reset(4.0)
    geo_ball()
    surf_mesh(4.0)
    V, F = surface_triangles()
    write_surface("ball.ply", "ply", V * 1e-3, F, "softgrasp ball Gmsh 4.15.2 OCC metres z up")
    add(name="ball", file="ball.ply", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_ball()", licence=GEN_LIC,
        covers=["ball"], size_m=0.004,
        material={"young": 1.0e5, "poisson": 0.45, "density": 400.0},
        notes="Sphere 65 mm diameter resting on z=0 (centre at z=32.5 mm). Binary little-endian PLY (float32 xyz, uchar/int faces).")

    # 5. blob (ASCII PLY) -----------------------------------------------------
    gmsh_reset(4.0)
    geo_blob()
    surf_mesh(4.0, curvature=10)
    V, F = surface_triangles()
    write_surface("blob.ply", "ply-ascii", V * 1e-3, F, "softgrasp blob Gmsh 4.15.2 OCC metres z up")
    add(name="blob", file="blob.ply", unit="m", up="z", kind="surface",
        source=OCC_SRC + ": geo_blob()", licence=GEN_LIC,
        covers=["blob"], size_m=0.004,
        material={"young": 1.0e6, "poisson": 0.45, "density": 1000.0},
        notes="Three fused ellipsoids with 6 mm fillets on the intersection curves: smooth, no flat face; lowest point at z=0. ASCII PLY.")

    # 6. block with a through hole, millimetres -------------------------------
    gmsh_reset(4.0)
    geo_block_mm()
    surf_mesh(4.0, curvature=10)
    V, F = surface_triangles()
    write_surface("block_hole_mm_yup.stl", "stl", V, F, "softgrasp block_hole: Gmsh 4.15.2 OCC, MILLIMETRES, +y up")
    add(name="block_hole_mm_yup", file="block_hole_mm_yup.stl", unit="mm", up="y", kind="surface",
        source=OCC_SRC + ": geo_block_mm()", licence=GEN_LIC,
        covers=["millimetres", "y_up", "flat_base", "through_hole"], size_m=0.004,
        material={"young": 2.0e5, "poisson": 0.3, "density": 150.0},
        notes="Foam block exported CAD-style: millimetres and +y up. 90 (x) x 30 (y, height) x 50 (z) mm, coordinates 0..90, 0..30, 0..50, base y=0, vertical (along y) through hole 24 mm diameter, vertical edges rounded R 5. OCC leaves a few coordinates at about -9e-16 mm instead of 0. Binary STL in mm.")

    # 7. t20 hex nut (Gmsh tutorial STEP), mm, +y up --------------------------
    gmsh_reset(2.0)
    import_step("t20_step", tmp)
    surf_mesh(2.0, curvature=10)
    V, F = surface_triangles()
    write_surface("gmsh_t20_nut_mm.stl", "stl", V, F, "softgrasp t20_data.step tessellated by Gmsh 4.15.2, MILLIMETRES, -y up")
    add(name="gmsh_t20_nut_mm", file="gmsh_t20_nut_mm.stl", unit="mm", up="-y", kind="surface",
        source=f"PyPI gmsh=={GMSH_VERSION} wheel, {SHIPPED['t20_step'][1]} (same bytes as examples/boolean/component8.step), surface-meshed by Gmsh {GMSH_VERSION}",
        licence=GMSH_LIC, covers=["cad_part", "millimetres", "through_hole", "flat_base"],
        size_m=0.0025, material={"young": 1.0e6, "poisson": 0.4, "density": 1200.0},
        notes="Hex nut with a chamfered bore, axis along y, coordinates as in the STEP file (mm, y from 155.87 to 188.5, not at the origin). Its only flat end face is y=188.5 (annulus, 424 mm^2); the y-min end is curved (BSpline chamfers), so it stands on y=188.5: up is -y. Binary STL.")

    # 8. as1 L-bracket as MSH 4.1 tets (metres) -------------------------------
    gmsh_reset(4.0)
    import_step("as1_step", tmp)
    keep_volume(10)
    occ.translate([(3, 10)], 0, 0, -20)
    occ.synchronize()
    gmsh.model.mesh.generate(3)
    write_tets("l_bracket_tets.msh", 1e-3, 4.1)
    add(name="l_bracket_tets", file="l_bracket_tets.msh", unit="m", up="z", kind="tets",
        source=f"PyPI gmsh=={GMSH_VERSION} wheel, {SHIPPED['as1_step'][1]} (part L-BRACKET-ASSEMBLY::1/L-BRACKET, volume 10), moved down 20 mm, tetrahedralised by Gmsh {GMSH_VERSION} (4 mm, Delaunay 3D, optimised)",
        licence=GMSH_LIC, covers=["cad_part", "flat_base", "through_hole"], size_m=None,
        material={"young": 1.0e6, "poisson": 0.4, "density": 1200.0},
        notes="L-bracket: 10 mm base plate 50 x 100 mm on z=0 with three 10 mm holes, 10 mm upright 60 mm tall with one hole. MSH 4.1 ASCII, only 4-node tets.")

    # 9. as1 plate with slivers (unoptimised Delaunay), MSH 4.1 ---------------
    gmsh_reset(100.0)
    import_step("as1_step", tmp)
    keep_volume(11)
    fld = gmsh.model.mesh.field.add("MathEval")
    gmsh.model.mesh.field.setString(fld, "F", "24 - 0.85*z")   # 24 mm on the base, 7 mm on top
    gmsh.model.mesh.field.setAsBackgroundMesh(fld)
    gmsh.option.setNumber("Mesh.Optimize", 0)
    gmsh.option.setNumber("Mesh.OptimizeNetgen", 0)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)
    gmsh.model.mesh.generate(3)
    write_tets("plate_slivers_tets.msh", 1e-3, 4.1)
    add(name="plate_slivers_tets", file="plate_slivers_tets.msh", unit="m", up="z", kind="tets",
        source=f"PyPI gmsh=={GMSH_VERSION} wheel, {SHIPPED['as1_step'][1]} (part PLATE, volume 11), tetrahedralised by Gmsh {GMSH_VERSION} with Mesh.Optimize=0, Mesh.OptimizeNetgen=0, Delaunay 3D, size field 24 mm at z=0 to 7 mm at z=20 mm",
        licence=GMSH_LIC, covers=["cad_part", "slivers", "flat_base", "through_hole"], size_m=None,
        material={"young": 5.0e5, "poisson": 0.4, "density": 1200.0},
        notes="Plate 180 x 150 x 20 mm with six 10 mm through holes, base z=0, unoptimised tets containing slivers. MSH 4.1 ASCII, only 4-node tets.")

    # 10. as1 L-bracket surface lying tilted (OBJ, metres) --------------------
    gmsh_reset(3.0)
    import_step("as1_step", tmp)
    keep_volume(10)
    occ.rotate([(3, 10)], 30, 75, 50, 1, 0, 0, math.radians(35))
    occ.rotate([(3, 10)], 30, 75, 50, 0, 1, 0, math.radians(-20))
    occ.synchronize()
    zmin = gmsh.model.getBoundingBox(-1, -1)[2]
    occ.translate([(3, 10)], 0, 0, -zmin)
    occ.synchronize()
    surf_mesh(3.0, curvature=10)
    V, F = surface_triangles()
    write_surface("l_bracket_tilted.obj", "obj", V * 1e-3, F, "softgrasp as1 L-bracket tilted 35deg about x then -20deg about y, metres, z up")
    add(name="l_bracket_tilted", file="l_bracket_tilted.obj", unit="m", up="z", kind="surface",
        source=f"PyPI gmsh=={GMSH_VERSION} wheel, {SHIPPED['as1_step'][1]} (L-BRACKET, volume 10), rotated by Gmsh OCC (35 deg about x, -20 deg about y), surface-meshed by Gmsh {GMSH_VERSION}",
        licence=GMSH_LIC, covers=["cad_part", "through_hole"], size_m=0.004,
        material={"young": 1.0e6, "poisson": 0.4, "density": 1200.0},
        notes="The L-bracket lying tilted: no face is horizontal, lowest point at z=0 (a corner). OBJ (v/f only).")

    # shipped surfaces, copied byte for byte -----------------------------------
    for key, fname, entry in (
        ("t13_stl", "gmsh_t13_data.stl", dict(
            name="gmsh_t13_data", unit="mm", up="z",
            covers=["pypi_surface", "millimetres", "flat_base", "through_hole", "cad_part"], size_m=0.004,
            material={"young": 1.0e6, "poisson": 0.4, "density": 1200.0},
            notes="ASCII STL ('solid Created by Gmsh'), coarse CAD tessellation with long thin triangles, genus 2 (a vertical through bore and a side opening), mm, base plane z=-209.84 (far from the origin).")),
        ("sphere_stl", "gmsh_sphere_surf.stl", dict(
            name="gmsh_sphere_surf", unit="in", up="z",
            covers=["pypi_surface", "ball"], size_m=0.003,
            material={"young": 1.0e5, "poisson": 0.45, "density": 400.0},
            notes="ASCII STL of the unit sphere (radius 1, no unit in the file); read here as inches, i.e. a 50.8 mm ball centred at the origin.")),
        ("nut_ply", "pyvista_nut.ply", dict(
            name="pyvista_nut", unit="mm", up="y",
            covers=["pypi_surface", "through_hole", "y_up", "millimetres", "flat_base"], size_m=0.0023,
            material={"young": 1.0e6, "poisson": 0.4, "density": 1200.0},
            notes="Binary PLY written by VTK ('comment VTK generated PLY File'), hex nut 46 mm across corners, 29 mm thick, axis along y; no unit in the file, read as mm; coordinates far from the origin (negative y, z).")),
        ("can_obj", "robosuite_can.obj", dict(
            name="robosuite_can", unit="m", up="z",
            covers=["pypi_surface", "ring_base"], size_m=0.004,
            material={"young": 5.0e5, "poisson": 0.4, "density": 500.0},
            notes="Blender 3.0 OBJ with 'mtllib', 'o', 'vt', 'vn', 's' lines and f v/vt/vn faces; 50 mm x 80 mm drink can, centred at the origin; its bottom is domed in: only a ring 20.1 mm < r < 23.4 mm lies on z=-0.0403 (262 mm^2). Closed as written (faces index a shared v list; 518 v lines, 480 used after merging equal coordinates).")),
        ("lemon_obj", "robosuite_lemon.obj", dict(
            name="robosuite_lemon", unit="m", up="z",
            covers=["pypi_surface", "blob"], size_m=0.0025,
            material={"young": 2.0e5, "poisson": 0.45, "density": 900.0},
            notes="Blender OBJ (v/vt/vn faces), 45 x 40 x 40 mm lemon, no flat face, centred at the origin.")),
    ):
        data, h = shipped(key)
        with open(os.path.join(HERE, fname), "wb") as fh:
            fh.write(data)
        pkg, member, _ = SHIPPED[key]
        lic = {"gmsh": GMSH_LIC, "pyvista": "MIT (pyvista 0.49.3 package licence)",
               "robosuite": "MIT (robosuite 1.5.2 package licence)"}[pkg]
        add(file=fname, kind="surface",
            source=f"PyPI {pkg}=={PINNED[pkg]} wheel, {member}, copied unchanged (sha256 {h})",
            licence=lic, **entry)
    for e in entries:
        e["pickup"] = pickup_settings(e["name"])
    order = ["name", "file", "unit", "up", "kind", "source", "licence", "covers", "size_m", "material",
             "pickup", "notes"]
    out = []
    for e in entries:
        d = {k: e[k] for k in order}
        if e["name"] in SKIP:
            d["skip"] = SKIP[e["name"]]
        out.append(d)
    return out


# Objects the corpus test does not run yet, and why.
SKIP = {
    "gmsh_t13_data": "its walls (down to 0.45 mm) are thinner than isosurface stuffing on a uniform lattice "
                     "resolves at any size down to 1.5 mm (a non-manifold edge in the stuffed mesh); it meshes "
                     "with --mesher graded (issue 29), which is not yet the corpus default",
    "mug_thin": "its 4 mm walls are thinner than isosurface stuffing on a uniform lattice resolves at 5 mm; "
                "it meshes with --mesher graded (issue 29), which is not yet the corpus default",
}


# The pick-up of each object in softgrasp's corpus test (tests/corpus.rs): fingertip radius,
# friction at the fingers and at the table, step, squeeze limit and lift, in SI units. The
# finger points are chosen by the test (two opposite surface points through the centre of mass).
PICKUP = json.loads(open(os.path.join(HERE, "pickup_settings.json")).read())


def pickup_settings(name):
    return PICKUP[name]


def main():
    global occ
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true", help="only check the existing files")
    args = ap.parse_args()
    if not args.check:
        gmsh.initialize()
        occ = gmsh.model.occ
        tmp = os.path.join(HERE, ".tmp_make")
        os.makedirs(tmp, exist_ok=True)
        try:
            entries = build_all(tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            gmsh.finalize()
        with open(os.path.join(HERE, "objects.json"), "w", newline="\n") as fh:
            json.dump(entries, fh, indent=1)
            fh.write("\n")
    import check_objects
    ok = check_objects.main()
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    main()
