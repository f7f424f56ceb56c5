// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkCamera.h"
#include "vtkCellArray.h"
#include "vtkColorTransferFunction.h"
#include "vtkPiecewiseFunction.h"
#include "vtkVolumeProperty.h"
#include "vtkCellType.h"
#include "vtkDoubleArray.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkUnstructuredGrid.h"

#include <array>
#include <cmath>
#include <unordered_map>
#include <vector>

vtkStandardNewMacro(vtkCurvedQuadraticPaperSource);

namespace
{
// Corner pairs of the edge nodes 4..9 in VTK's quadratic tetra order.
constexpr int kEdge[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

double OrientedVolume(const double* a, const double* b, const double* c, const double* d)
{
  double u[3], v[3], w[3];
  for (int i = 0; i < 3; ++i)
  {
    u[i] = b[i] - a[i];
    v[i] = c[i] - a[i];
    w[i] = d[i] - a[i];
  }
  double x[3];
  vtkMath::Cross(v, w, x);
  return vtkMath::Dot(u, x);
}

// Writes nodal or Bezier cells from per-cell nodal point ids and values.
void EmitCells(vtkUnstructuredGrid* out, const std::vector<std::array<vtkIdType, 10>>& cells,
  vtkPoints* nodalPoints, vtkDoubleArray* nodalValues, int cellType)
{
  if (cellType != VTK_BEZIER_TETRAHEDRON)
  {
    out->SetPoints(nodalPoints);
    out->GetPointData()->SetScalars(nodalValues);
    out->Allocate(static_cast<vtkIdType>(cells.size()));
    for (const auto& c : cells)
    {
      out->InsertNextCell(cellType, 10, c.data());
    }
    return;
  }
  // Bezier: control point b_ij = 2 x_ij - (x_i + x_j)/2 (and the same for values).
  // Edge nodes are shared, so converting them once per point is consistent.
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->DeepCopy(nodalPoints);
  vtkNew<vtkDoubleArray> vals;
  vals->DeepCopy(nodalValues);
  std::vector<char> done(static_cast<size_t>(pts->GetNumberOfPoints()), 0);
  for (const auto& c : cells)
  {
    for (int e = 0; e < 6; ++e)
    {
      const vtkIdType m = c[4 + e];
      if (done[m])
      {
        continue;
      }
      done[m] = 1;
      double a[3], b[3], x[3];
      nodalPoints->GetPoint(c[kEdge[e][0]], a);
      nodalPoints->GetPoint(c[kEdge[e][1]], b);
      nodalPoints->GetPoint(m, x);
      for (int i = 0; i < 3; ++i)
      {
        x[i] = 2 * x[i] - 0.5 * (a[i] + b[i]);
      }
      pts->SetPoint(m, x);
      vals->SetValue(m,
        2 * nodalValues->GetValue(m) -
          0.5 * (nodalValues->GetValue(c[kEdge[e][0]]) + nodalValues->GetValue(c[kEdge[e][1]])));
    }
  }
  out->SetPoints(pts);
  out->GetPointData()->SetScalars(vals);
  out->Allocate(static_cast<vtkIdType>(cells.size()));
  for (const auto& c : cells)
  {
    out->InsertNextCell(VTK_BEZIER_TETRAHEDRON, 10, c.data());
  }
}
} // namespace

vtkCurvedQuadraticPaperSource::vtkCurvedQuadraticPaperSource()
  : TwistAngle(vtkMath::Pi() / 2)
  , OutputCellType(VTK_QUADRATIC_TETRA)
{
  this->SetNumberOfInputPorts(0);
}

int vtkCurvedQuadraticPaperSource::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outputVector, 0);
  if (this->OutputCellType != VTK_QUADRATIC_TETRA &&
    this->OutputCellType != VTK_LAGRANGE_TETRAHEDRON &&
    this->OutputCellType != VTK_BEZIER_TETRAHEDRON)
  {
    vtkErrorMacro("OutputCellType " << this->OutputCellType
                                    << " is not 24 (VTK_QUADRATIC_TETRA), 71 "
                                       "(VTK_LAGRANGE_TETRAHEDRON) or 78 (VTK_BEZIER_TETRAHEDRON)");
    return 0;
  }
  if (!std::isfinite(this->TwistAngle) || !std::isfinite(this->Curvature))
  {
    vtkErrorMacro("TwistAngle (" << this->TwistAngle << ") and Curvature (" << this->Curvature
                                 << ") must be finite");
    return 0;
  }
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkNew<vtkDoubleArray> values;
  std::vector<std::array<vtkIdType, 10>> cells;

  if (this->Scene == FIGURE7_TETRAHEDRON)
  {
    values->SetName("density");
    const double s3 = std::sqrt(3.0);
    const double c[4][3] = { { 0, 0, 0 }, { 1, 0, 0 }, { 0.5, s3 / 2, 0 },
      { 0.5, s3 / 6, std::sqrt(2.0 / 3.0) } };
    double centroid[3] = { 0, 0, 0 };
    for (int k = 0; k < 4; ++k)
    {
      points->InsertNextPoint(c[k]);
      values->InsertNextValue(0.0);
      for (int i = 0; i < 3; ++i)
      {
        centroid[i] += 0.25 * c[k][i];
      }
    }
    for (int e = 0; e < 6; ++e)
    {
      const double* a = c[kEdge[e][0]];
      const double* b = c[kEdge[e][1]];
      double m[3], d[3];
      for (int i = 0; i < 3; ++i)
      {
        m[i] = 0.5 * (a[i] + b[i]);
        d[i] = m[i] - centroid[i];
      }
      vtkMath::Normalize(d);
      const double len = std::sqrt(vtkMath::Distance2BetweenPoints(a, b));
      for (int i = 0; i < 3; ++i)
      {
        m[i] += this->Curvature * len * d[i];
      }
      points->InsertNextPoint(m);
      values->InsertNextValue(0.5); // nodal 0.5 <=> Bezier coefficient 1 with corners 0
    }
    cells.push_back({ 0, 1, 2, 3, 4, 5, 6, 7, 8, 9 });
  }
  else
  {
    values->SetName("f");
    const int n = this->Resolution;
    const int m = 2 * n + 1; // lattice of corners and edge midpoints
    std::unordered_map<long long, vtkIdType> ids;
    auto node = [&](int a, int b, int c) -> vtkIdType {
      const long long key = a + static_cast<long long>(m) * (b + static_cast<long long>(m) * c);
      auto it = ids.find(key);
      if (it != ids.end())
      {
        return it->second;
      }
      const double x = -0.5 + a / (2.0 * n), y = -0.5 + b / (2.0 * n), z = -0.5 + c / (2.0 * n);
      const double th = (z + 0.5) * this->TwistAngle;
      const double p[3] = { std::cos(th) * x - std::sin(th) * y,
        std::sin(th) * x + std::cos(th) * y, z };
      const vtkIdType id = points->InsertNextPoint(p);
      values->InsertNextValue(0.75 * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]));
      ids.emplace(key, id);
      return id;
    };
    // Cube corners v0..v7 (x fastest, then y, then z in the usual hexahedron order)
    // and the two mirrored 5-tetrahedron decompositions.
    const int v[8][3] = { { 0, 0, 0 }, { 1, 0, 0 }, { 1, 1, 0 }, { 0, 1, 0 }, { 0, 0, 1 },
      { 1, 0, 1 }, { 1, 1, 1 }, { 0, 1, 1 } };
    const int even[5][4] = { { 1, 3, 4, 6 }, { 0, 1, 3, 4 }, { 2, 1, 3, 6 }, { 5, 1, 4, 6 },
      { 7, 3, 4, 6 } };
    const int odd[5][4] = { { 0, 2, 5, 7 }, { 1, 0, 2, 5 }, { 3, 2, 0, 7 }, { 4, 5, 7, 0 },
      { 6, 7, 5, 2 } };
    cells.reserve(static_cast<size_t>(5) * n * n * n);
    for (int k = 0; k < n; ++k)
    {
      for (int j = 0; j < n; ++j)
      {
        for (int i = 0; i < n; ++i)
        {
          const auto& split = ((i + j + k) % 2 == 0) ? even : odd;
          for (int t = 0; t < 5; ++t)
          {
            int lat[4][3];
            for (int q = 0; q < 4; ++q)
            {
              const int* o = v[split[t][q]];
              lat[q][0] = 2 * (i + o[0]);
              lat[q][1] = 2 * (j + o[1]);
              lat[q][2] = 2 * (k + o[2]);
            }
            // Orient positively before the twist (the twist keeps orientation).
            const double p[4][3] = { { double(lat[0][0]), double(lat[0][1]), double(lat[0][2]) },
              { double(lat[1][0]), double(lat[1][1]), double(lat[1][2]) },
              { double(lat[2][0]), double(lat[2][1]), double(lat[2][2]) },
              { double(lat[3][0]), double(lat[3][1]), double(lat[3][2]) } };
            if (OrientedVolume(p[0], p[1], p[2], p[3]) < 0)
            {
              std::swap(lat[1], lat[2]);
            }
            std::array<vtkIdType, 10> cell;
            for (int q = 0; q < 4; ++q)
            {
              cell[q] = node(lat[q][0], lat[q][1], lat[q][2]);
            }
            for (int e = 0; e < 6; ++e)
            {
              const int* a = lat[kEdge[e][0]];
              const int* b = lat[kEdge[e][1]];
              cell[4 + e] = node((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
            }
            cells.push_back(cell);
          }
        }
      }
    }
  }
  EmitCells(output, cells, points, values, this->OutputCellType);
  return 1;
}

void vtkCurvedQuadraticPaperSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: "
     << (this->Scene == FIGURE7_TETRAHEDRON ? "FIGURE7_TETRAHEDRON" : "TWISTED_CUBES") << "\n";
  os << indent << "Resolution: " << this->Resolution << "\n";
  os << indent << "TwistAngle: " << this->TwistAngle << "\n";
  os << indent << "Curvature: " << this->Curvature << "\n";
  os << indent << "OutputCellType: " << this->OutputCellType << "\n";
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(
  vtkColorTransferFunction* ctf, double lo, double hi)
{
  ctf->RemoveAllPoints();
  ctf->SetColorSpaceToRGB();
  const double rgb[5][3] = { { 1, 0, 0 }, { 1, 0.5, 0 }, { 1, 1, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  for (int k = 0; k < 5; ++k)
  {
    ctf->AddRGBPoint(lo + (hi - lo) * k / 4.0, rgb[k][0], rgb[k][1], rgb[k][2]);
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(int scene, vtkVolumeProperty* property)
{
  if (!property)
  {
    return;
  }
  const double fig7[3] = { 0.2, 0.575, 0.725 };
  const double fig8[3] = { 0.2, 0.43, 0.5 };
  const double* peaks = scene == FIGURE7_TETRAHEDRON ? fig7 : fig8;
  vtkNew<vtkPiecewiseFunction> opacity;
  opacity->AddPoint(0.0, 0.0);
  const double w = 0.01;
  for (int k = 0; k < 3; ++k)
  {
    opacity->AddPoint(peaks[k] - w, 0.0);
    opacity->AddPoint(peaks[k], 0.8);
    opacity->AddPoint(peaks[k] + w, 0.0);
  }
  opacity->AddPoint(1.0, 0.0);
  vtkNew<vtkColorTransferFunction> color;
  ConfigurePaperColorMap(color, 0.0, scene == FIGURE7_TETRAHEDRON ? 1.0 : 0.6);
  property->SetScalarOpacity(opacity);
  property->SetColor(color);
  property->SetScalarOpacityUnitDistance(0.05);
  property->SetInterpolationTypeToLinear();
  property->ShadeOff();
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticPaperSource::ConfigureCamera(int scene, vtkCamera* camera)
{
  if (!camera)
  {
    return;
  }
  if (scene == FIGURE7_TETRAHEDRON)
  {
    camera->SetFocalPoint(0.5, std::sqrt(3.0) / 6, 0.2);
    camera->SetPosition(0.5 + 0.6, std::sqrt(3.0) / 6 - 2.3, 0.2 + 1.0);
    camera->SetViewUp(0, 0, 1);
  }
  else
  {
    camera->SetFocalPoint(0, 0, 0);
    camera->SetPosition(1.5, -2.4, 1.3);
    camera->SetViewUp(0, 0, 1);
  }
  camera->SetViewAngle(30);
  camera->ParallelProjectionOff();
}
