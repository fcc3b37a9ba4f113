"""Makes the small seed files of the fuzz suite (src/fuzz.rs) with real tools: Gmsh 4.15
(PyPI `gmsh`) writes MSH 2.2 and 4.1 (ASCII and binary), MEDIT and STL (ASCII and binary);
meshio 5.3 (PyPI `meshio`) converts to OBJ, PLY (ASCII and binary) and TetGen .node/.ele.
The meshes are coarse on purpose: a mutation then hits counts, indices and coordinates
often, and a case takes microseconds.

cap_points.csv (a point set as a scanner exports it, with a header) is written by the last
lines of this script.

Usage: python3 make_seeds.py   (run in this folder; deterministic for a given Gmsh version)
"""
import gmsh
import meshio

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.option.setNumber("Mesh.RandomFactor", 1e-9)


def save(name, version, binary=0, save_all=0):
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.option.setNumber("Mesh.Binary", binary)
    gmsh.option.setNumber("Mesh.SaveAll", save_all)
    gmsh.write(name)


# A coarse box, tetrahedralised, with a physical volume (only its tets are saved).
gmsh.model.add("box")
gmsh.model.occ.addBox(0, 0, 0, 0.04, 0.03, 0.02)
gmsh.model.occ.synchronize()
gmsh.model.addPhysicalGroup(3, [1], 1, "body")
gmsh.option.setNumber("Mesh.MeshSizeMin", 0.02)
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.02)
gmsh.model.mesh.generate(3)
save("box_tet_msh22.msh", 2.2)
save("box_tet_msh22_binary.msh", 2.2, binary=1)
save("box_tet_msh41.msh", 4.1)
save("box_tet_msh41_binary.msh", 4.1, binary=1)
save("box_tet.mesh", 4.1)
gmsh.clear()

# A coarse plate with a hole, triangles in the plane (2D MSH).
gmsh.model.add("plate")
gmsh.model.occ.addRectangle(0, 0, 0, 0.1, 0.06, 1)
gmsh.model.occ.addDisk(0.05, 0.03, 0, 0.015, 0.015, 2)
gmsh.model.occ.cut([(2, 1)], [(2, 2)])
gmsh.model.occ.synchronize()
gmsh.model.addPhysicalGroup(2, [1], 1, "plate")
gmsh.option.setNumber("Mesh.MeshSizeMin", 0.02)
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.02)
gmsh.model.mesh.generate(2)
save("plate_tri_msh22.msh", 2.2)
save("plate_tri_msh41.msh", 4.1)
save("plate_tri_msh41_binary.msh", 4.1, binary=1)
gmsh.clear()

# A coarse sphere surface for the surface formats.
gmsh.model.add("ball")
gmsh.model.occ.addSphere(0, 0, 0, 0.03)
gmsh.model.occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMin", 0.025)
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.025)
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.Binary", 0)
gmsh.write("ball_ascii.stl")
gmsh.option.setNumber("Mesh.Binary", 1)
gmsh.write("ball_binary.stl")
gmsh.option.setNumber("Mesh.Binary", 0)
save("ball_surface.msh", 4.1, save_all=1)
gmsh.finalize()

m = meshio.read("ball_surface.msh")
tris = [c for c in m.cells if c.type == "triangle"]
surf = meshio.Mesh(m.points, tris)
meshio.write("ball.obj", surf)
meshio.write("ball_ascii.ply", surf, binary=False)
meshio.write("ball_binary.ply", surf, binary=True)
b = meshio.read("box_tet_msh41.msh")
tets = [c for c in b.cells if c.type == "tetra"]
meshio.write("box_tet.node", meshio.Mesh(b.points, tets), file_format="tetgen")

import math

with open("cap_points.csv", "w") as f:
    f.write("# points on a wavy cap (m)\nx,y,z\n")
    for i in range(24):
        t = 2 * math.pi * i / 24
        r = 0.02 + 0.005 * math.cos(3 * t)
        f.write(f"{r * math.cos(t):.6f},{r * math.sin(t):.6f},{0.01 * math.sin(2 * t) + 0.03:.6f}\n")
