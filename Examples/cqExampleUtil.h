// SPDX-License-Identifier: BSD-3-Clause
// Shared by the examples: a cut shown with the paper's colour map.
#ifndef cqExampleUtil_h
#define cqExampleUtil_h

#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnsignedCharArray.h"

#include <cmath>

namespace cqexample
{
/// An RGB image of a cutter output: array `name` (component `component`, or
/// the magnitude when it is < 0 and the array has several) through the
/// paper's colour map over [lo, hi]; samples outside the mesh are black.
/// Null when the array or the mask is missing.
inline vtkSmartPointer<vtkImageData> PaperColors(
  vtkImageData* cut, const char* name, int component, double lo, double hi)
{
  vtkDataArray* v = cut->GetPointData()->GetArray(name);
  vtkDataArray* mask = cut->GetPointData()->GetArray("vtkValidPointMask");
  if (!v || !mask)
  {
    return nullptr;
  }
  vtkNew<vtkColorTransferFunction> ctf;
  vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(ctf, lo, hi);
  vtkNew<vtkUnsignedCharArray> rgb;
  rgb->SetName("Colors");
  rgb->SetNumberOfComponents(3);
  rgb->SetNumberOfTuples(cut->GetNumberOfPoints());
  for (vtkIdType i = 0; i < cut->GetNumberOfPoints(); ++i)
  {
    double c[3] = { 0, 0, 0 };
    if (mask->GetComponent(i, 0) != 0)
    {
      double s = 0;
      if (v->GetNumberOfComponents() == 1 || component >= 0)
      {
        s = v->GetComponent(i, component < 0 ? 0 : component);
      }
      else
      {
        for (int k = 0; k < v->GetNumberOfComponents(); ++k)
        {
          s += v->GetComponent(i, k) * v->GetComponent(i, k);
        }
        s = std::sqrt(s);
      }
      ctf->GetColor(s, c);
    }
    for (int k = 0; k < 3; ++k)
    {
      rgb->SetComponent(i, k, std::round(255 * c[k]));
    }
  }
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(cut->GetDimensions());
  image->GetPointData()->SetScalars(rgb);
  return image;
}
} // namespace cqexample

#endif
