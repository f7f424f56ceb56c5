// A CAD-like solid for the benchmark: a mounting bracket (base plate with two
// bolt holes and rounded corners, an upright web with a bore, a cylindrical
// boss). Curved surfaces everywhere, so second-order elements are curved.
//   gmsh cad.geo -3 -order 2 -optimize_ho -setnumber h 0.25 -format vtk -o cad.vtk
// h is the target element size (the bracket is 6 x 4 x 3.5).
SetFactory("OpenCASCADE");
If (!Exists(h))
  h = 0.5;
EndIf

Box(1) = {0, 0, 0, 6, 4, 0.8};
Box(2) = {0, 1.4, 0.8, 6, 1.2, 2.7};
Cylinder(3) = {3, 1.0, 2.4, 0, 2.0, 0, 1.1};
BooleanUnion(4) = { Volume{1}; Delete; }{ Volume{2, 3}; Delete; };
Cylinder(5) = {3, 0.5, 2.4, 0, 3.0, 0, 0.6};
Cylinder(6) = {1.0, 0.7, -0.5, 0, 0, 2, 0.35};
Cylinder(7) = {5.0, 0.7, -0.5, 0, 0, 2, 0.35};
Cylinder(8) = {1.0, 3.3, -0.5, 0, 0, 2, 0.35};
Cylinder(9) = {5.0, 3.3, -0.5, 0, 0, 2, 0.35};
BooleanDifference(10) = { Volume{4}; Delete; }{ Volume{5, 6, 7, 8, 9}; Delete; };
// Rounded vertical corners of the plate.
corners() = Curve In BoundingBox{-0.01, -0.01, -0.01, 0.01, 0.01, 0.81};
corners() += Curve In BoundingBox{5.99, -0.01, -0.01, 6.01, 0.01, 0.81};
corners() += Curve In BoundingBox{-0.01, 3.99, -0.01, 0.01, 4.01, 0.81};
corners() += Curve In BoundingBox{5.99, 3.99, -0.01, 6.01, 4.01, 0.81};
Fillet{10}{corners()}{0.5}

Mesh.MeshSizeMax = h;
Mesh.MeshSizeMin = h / 4;
Mesh.MeshSizeFromCurvature = 5;
Physical Volume("bracket") = Volume{:};
