// SPDX-License-Identifier: BSD-3-Clause
// The colour legend cqrender draws into its PNGs (Examples/cqLegend.h): the
// bar shows the colour map from the low end (bottom) to the high end (top),
// the labels and the title are drawn as text beside and above it, and an
// image too small for a legend is left as it was.
#include "cqLegend.h"

#include "vtkColorTransferFunction.h"
#include "vtkNew.h"
#include "vtkUnsignedCharArray.h"

#include <gtest/gtest.h>

namespace
{
vtkSmartPointer<vtkUnsignedCharArray> Black(int w, int h, int nc)
{
  auto a = vtkSmartPointer<vtkUnsignedCharArray>::New();
  a->SetNumberOfComponents(nc);
  a->SetNumberOfTuples(static_cast<vtkIdType>(w) * h);
  a->Fill(0);
  return a;
}

const unsigned char* At(vtkUnsignedCharArray* a, int w, int i, int j)
{
  return a->GetPointer(0) + (static_cast<size_t>(j) * w + i) * a->GetNumberOfComponents();
}
} // namespace

TEST(Legend, BarLabelsAndTitle)
{
  const int w = 400, h = 300;
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->AddRGBPoint(10.0, 1, 0, 0);
  ctf->AddRGBPoint(20.0, 0, 0, 1);
  for (int nc : { 3, 4 })
  {
    auto px = Black(w, h, nc);
    std::string error;
    ASSERT_TRUE(cqlegend::Draw(px, w, h, ctf, 10.0, 20.0, "pressure", error)) << error;
    // The bar: red at the bottom, blue at the top, in the right-hand margin.
    const int barW = std::max(8, w / 40), margin = std::max(6, w / 60);
    const int x = w - margin - barW / 2, barH = h * 3 / 5, y0 = (h - barH) / 2;
    const unsigned char* bottom = At(px, w, x, y0 + 1);
    const unsigned char* top = At(px, w, x, y0 + barH - 2);
    EXPECT_GT(bottom[0], 240);
    EXPECT_LT(bottom[2], 15);
    EXPECT_LT(top[0], 15);
    EXPECT_GT(top[2], 240);
    // Labels left of the bar and the title above it: white text pixels.
    int labels = 0, title = 0;
    for (int j = 0; j < h; ++j)
    {
      for (int i = 0; i < w - margin - barW; ++i)
      {
        const unsigned char* p = At(px, w, i, j);
        const bool white = p[0] > 120 && p[0] == p[1] && p[1] == p[2]; // text, not bar
        (j >= y0 + barH ? title : labels) += white;
      }
    }
    EXPECT_GT(labels, 100) << "no label text";
    EXPECT_GT(title, 30) << "no title text";
  }
}

TEST(Legend, SmallImagesAreLeftAlone)
{
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->AddRGBPoint(0.0, 1, 1, 1);
  auto px = Black(cqlegend::kMinWidth - 1, 200, 3);
  std::string error;
  ASSERT_TRUE(cqlegend::Draw(px, cqlegend::kMinWidth - 1, 200, ctf, 0, 1, "f", error));
  for (vtkIdType k = 0; k < px->GetNumberOfValues(); ++k)
  {
    ASSERT_EQ(px->GetValue(k), 0);
  }
}
