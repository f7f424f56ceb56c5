// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticPaperSource
 * @brief   The curved quadratic meshes of Wiley et al. (2004), built in memory.
 *
 * Two scenes:
 * - FIGURE7_TETRAHEDRON: one curved quadratic tetrahedron. The paper does not
 *   give its geometry; we use the regular tetrahedron of edge 1 with corners
 *   (0,0,0), (1,0,0), (1/2,sqrt(3)/2,0), (1/2,sqrt(3)/6,sqrt(2/3)) and every
 *   edge node pushed away from the centroid by `Curvature` (default 0.12) times
 *   the edge length. Point array "density": Bezier coefficients 0 at the
 *   corners and 1 on the edges, i.e. nodal value 0 at corners and 0.5 at edge
 *   nodes (the paper's Figure 7 field).
 * - TWISTED_CUBES (paper Figure 8): Resolution^3 cubes of 5 tetrahedra on
 *   [-1/2, 1/2]^3 (alternating decompositions so faces match), all nodes
 *   turned about z by (z + 1/2) * TwistAngle (default a quarter turn, pi/2,
 *   from bottom to top). Point array "f" = 3/4 (x^2 + y^2 + z^2) at the nodes.
 *   Resolution 4 gives the paper's 320 tetrahedra; 8, 16, 32, 64 give 2560,
 *   20480, 163840 and 1310720.
 *
 * OutputCellType chooses VTK_QUADRATIC_TETRA (default), VTK_LAGRANGE_TETRAHEDRON
 * (same nodes) or VTK_BEZIER_TETRAHEDRON (edge points and values converted to
 * Bezier control points and coefficients).
 */
#ifndef vtkCurvedQuadraticPaperSource_h
#define vtkCurvedQuadraticPaperSource_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "vtkUnstructuredGridAlgorithm.h"

class vtkCamera;
class vtkColorTransferFunction;
class vtkVolumeProperty;

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticPaperSource
  : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkCurvedQuadraticPaperSource* New();
  vtkTypeMacro(vtkCurvedQuadraticPaperSource, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Scenes
  {
    FIGURE7_TETRAHEDRON = 0,
    TWISTED_CUBES = 1,
  };

  ///@{
  /// Which mesh to build (default TWISTED_CUBES).
  vtkSetClampMacro(Scene, int, FIGURE7_TETRAHEDRON, TWISTED_CUBES);
  vtkGetMacro(Scene, int);
  void SetSceneToFigure7() { this->SetScene(FIGURE7_TETRAHEDRON); }
  void SetSceneToTwistedCubes() { this->SetScene(TWISTED_CUBES); }
  ///@}

  ///@{
  /// Cubes per side of TWISTED_CUBES (default 4: the paper's 320 tetrahedra),
  /// clamped to [1, 128] (128: 10.5 M tetrahedra, ~6 GB of tables downstream).
  vtkSetClampMacro(Resolution, int, 1, 128);
  vtkGetMacro(Resolution, int);
  ///@}

  ///@{
  /// Total twist of TWISTED_CUBES from z = -1/2 to z = 1/2, radians (default
  /// pi/2); a non-finite value is an error.
  vtkSetMacro(TwistAngle, double);
  vtkGetMacro(TwistAngle, double);
  ///@}

  ///@{
  /// Edge-node offset of FIGURE7_TETRAHEDRON relative to the edge length
  /// (default 0.12); a non-finite value is an error.
  vtkSetMacro(Curvature, double);
  vtkGetMacro(Curvature, double);
  ///@}

  ///@{
  /// Cell type written: 24 (default), 71 or 78.
  vtkSetMacro(OutputCellType, int);
  vtkGetMacro(OutputCellType, int);
  ///@}

  /**
   * The paper's transfer functions for a scene: narrow opacity peaks (half
   * width 0.01, peak opacity 0.8 per unit distance 0.05) near 0.2, 0.575 and
   * 0.725 (Figure 7) or 0.2, 0.43 and 0.5 (Figure 8), coloured by the paper's
   * map (red, orange, yellow, green, blue uniformly over [0, 1] for Figure 7,
   * over [0, 0.6] for the twisted mesh, whose field spans [0, 0.5625]).
   */
  static void ConfigureVolumeProperty(int scene, vtkVolumeProperty* property);
  /// The paper's colour map (red, orange, yellow, green, blue) over [lo, hi].
  static void ConfigurePaperColorMap(vtkColorTransferFunction* ctf, double lo, double hi);
  /// A camera that frames the scene obliquely (30 degree perspective).
  static void ConfigureCamera(int scene, vtkCamera* camera);

protected:
  vtkCurvedQuadraticPaperSource();
  ~vtkCurvedQuadraticPaperSource() override = default;

  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  int Scene = TWISTED_CUBES;
  int Resolution = 4;
  double TwistAngle;
  double Curvature = 0.12;
  int OutputCellType;

private:
  vtkCurvedQuadraticPaperSource(const vtkCurvedQuadraticPaperSource&) = delete;
  void operator=(const vtkCurvedQuadraticPaperSource&) = delete;
};

#endif
