// Gmsh input for tests/data/plate_with_hole_gmsh.msh: a 0.1 m square with a 0.02 m hole.
// Regenerate with: gmsh -2 -format msh41 -save_all plate_with_hole.geo -o plate_with_hole_gmsh.msh
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 0.1, 0.1};
Disk(2) = {0.05, 0.05, 0, 0.02};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }
Mesh.MeshSizeMax = 0.01;
Physical Curve("outer", 1) = {1, 2, 3, 4};
Physical Surface("plate", 2) = {1};
