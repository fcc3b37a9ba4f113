"""Makes the 3D test files in this folder with real tools: Gmsh 4.15 (PyPI `gmsh`) writes
the MSH (4.1 ASCII and binary, 2.2 ASCII), MEDIT .mesh and STL (ASCII and binary) files;
meshio 5 (PyPI `meshio`) converts Gmsh's meshes to OBJ, PLY (ASCII and binary) and TetGen
.node/.ele, formats Gmsh does not write.

Usage: python3 make_3d.py   (run in this folder; deterministic for a given Gmsh version)
"""
import gmsh
import meshio

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.option.setNumber("Mesh.RandomFactor", 1e-9)


def sphere(r, h):
    gmsh.model.add("sphere")
    gmsh.model.occ.addSphere(0, 0, r, r)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", h)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)


def save(name, fmt_version=4.1, binary=0, save_all=1):
    gmsh.option.setNumber("Mesh.MshFileVersion", fmt_version)
    gmsh.option.setNumber("Mesh.Binary", binary)
    gmsh.option.setNumber("Mesh.SaveAll", save_all)
    gmsh.write(name)


# Sphere of radius 0.05 m at size R/5 (the thesis's ball; also the volume reference: Gmsh's
# own mesh at this size is short of 4/3 pi R^3).
sphere(0.05, 0.01)
gmsh.model.mesh.generate(3)
save("sphere_gmsh41.msh")              # 4.1 ASCII, all elements (points, lines, triangles, tets)
save("sphere_gmsh41_binary.msh", binary=1)
save("sphere_gmsh22.msh", fmt_version=2.2)
save("sphere_gmsh.mesh")               # MEDIT
gmsh.clear()

# A box with physical groups: only the tagged volume is saved (no SaveAll), node tags
# are not contiguous in the file.
gmsh.model.add("box")
gmsh.model.occ.addBox(-0.02, -0.015, 0, 0.04, 0.03, 0.02)
gmsh.model.occ.synchronize()
gmsh.model.addPhysicalGroup(3, [1], 7, "body")
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.008)
gmsh.model.mesh.generate(3)
save("box_gmsh41_physical_binary.msh", binary=1, save_all=0)
save("box_gmsh41_physical.msh", save_all=0)
gmsh.clear()

# Closed surfaces: a torus (R = 0.04, r = 0.015) as STL, ASCII and binary, and as a
# triangle-only MSH (a surface in space, meshed by softgrasp).
gmsh.model.add("torus")
gmsh.model.occ.addTorus(0, 0, 0.015, 0.04, 0.015)
gmsh.model.occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.008)
gmsh.model.mesh.generate(2)
save("torus_surface_gmsh.msh")
gmsh.option.setNumber("Mesh.Binary", 0)
gmsh.write("torus_gmsh_ascii.stl")
gmsh.option.setNumber("Mesh.Binary", 1)
gmsh.write("torus_gmsh_binary.stl")
gmsh.clear()

# A cylinder (R = 0.03, H = 0.05) tetrahedralised by Gmsh, converted by meshio to TetGen
# .node/.ele, and its surface to OBJ and PLY.
gmsh.model.add("cylinder")
gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, 0.05, 0.03)
gmsh.model.occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.008)
gmsh.model.mesh.generate(3)
save("cylinder_gmsh41.msh")
gmsh.finalize()

m = meshio.read("cylinder_gmsh41.msh")
tets = [c for c in m.cells if c.type == "tetra"]
meshio.write("cylinder_meshio.node", meshio.Mesh(m.points, tets), file_format="tetgen")
tris = [c for c in m.cells if c.type == "triangle"]
surface = meshio.Mesh(m.points, tris)
meshio.write("cylinder_surface_meshio.obj", surface, file_format="obj")
meshio.write("cylinder_surface_meshio_ascii.ply", surface, file_format="ply", binary=False)
meshio.write("cylinder_surface_meshio_binary.ply", surface, file_format="ply", binary=True)
