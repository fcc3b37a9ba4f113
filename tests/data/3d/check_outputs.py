"""Opens softgrasp's 3D outputs with the real tools: the VTU with VTK's own XML reader (the
one ParaView uses) and the MSH with Gmsh. Prints what they see. Not run by `cargo test`
(it needs the Python packages `vtk` and `gmsh`).

Usage: python3 check_outputs.py MESH.vtu MESH.msh
"""
import sys

import gmsh
import vtk
from vtk.util.numpy_support import vtk_to_numpy

vtu, msh = sys.argv[1], sys.argv[2]
r = vtk.vtkXMLUnstructuredGridReader()
r.SetFileName(vtu)
r.Update()
g = r.GetOutput()
types = {g.GetCellType(i) for i in range(g.GetNumberOfCells())}
q = vtk.vtkMeshQuality()
q.SetInputData(g)
q.SetTetQualityMeasureToMinAngle()
q.Update()
angles = vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))
vol = vtk.vtkMeshQuality()
vol.SetInputData(g)
vol.SetTetQualityMeasureToVolume()
vol.Update()
v = vtk_to_numpy(vol.GetOutput().GetCellData().GetArray("Quality"))
pd, cd = g.GetPointData(), g.GetCellData()
print(f"VTK {vtk.vtkVersion.GetVTKVersion()}: {g.GetNumberOfPoints()} points, {g.GetNumberOfCells()} cells of types {types}")
print(f"  point arrays {[pd.GetArrayName(i) + '/' + str(pd.GetArray(i).GetNumberOfComponents()) for i in range(pd.GetNumberOfArrays())]}")
print(f"  cell arrays {[cd.GetArrayName(i) + '/' + str(cd.GetArray(i).GetNumberOfComponents()) for i in range(cd.GetNumberOfArrays())]}")
print(f"  min dihedral (VTK's tet min angle) {angles.min():.2f} deg, volumes {v.min():.3e}..{v.max():.3e}, total {v.sum():.6e}")

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.open(msh)
tags, _, _ = gmsh.model.mesh.getNodes()
types, etags, _ = gmsh.model.mesh.getElements(3)
print(f"Gmsh {gmsh.__version__}: {len(tags)} nodes, element types {list(types)} with {[len(e) for e in etags]} elements")
gmsh.finalize()
