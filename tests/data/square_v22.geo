// Gmsh input for tests/data/square_gmsh22.msh (legacy MSH 2.2 ASCII, all elements saved).
// Regenerate with: gmsh -2 -format msh22 -save_all square_v22.geo -o square_gmsh22.msh
Point(1) = {0, 0, 0, 0.25}; Point(2) = {1, 0, 0, 0.25}; Point(3) = {1, 1, 0, 0.25}; Point(4) = {0, 1, 0, 0.25};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
