// SPDX-License-Identifier: BSD-3-Clause
// A colour legend drawn into an image's pixels: a vertical bar of the colour
// map at the right edge, five labelled values and a title, with VTK's
// FreeType text rendering (vtkFreeTypeTools: no OpenGL, no window). Text is
// white with a black outline, so it reads on any background.
#ifndef cqLegend_h
#define cqLegend_h

#include "vtkFreeTypeTools.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkScalarsToColors.h"
#include "vtkTextProperty.h"
#include "vtkUnsignedCharArray.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace cqlegend
{
/// Images smaller than this get no legend (it would hide the picture).
constexpr int kMinWidth = 200;
constexpr int kMinHeight = 120;

/// "%.4g", but -0 as 0.
inline std::string Label(double v)
{
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v == 0 ? 0.0 : v);
  return buf;
}

/// Blends the RGBA text image `text` (FreeType's output, alpha coverage)
/// into `pixels` (w x h, nc = 3 or 4 bytes, row 0 at the bottom) with its
/// lower left corner at (x, y), clipped to the image.
inline void Blend(vtkImageData* text, vtkUnsignedCharArray* pixels, int w, int h, int x, int y)
{
  int ext[6];
  text->GetExtent(ext);
  const int nc = pixels->GetNumberOfComponents();
  unsigned char* dst = pixels->GetPointer(0);
  for (int j = ext[2]; j <= ext[3]; ++j)
  {
    for (int i = ext[0]; i <= ext[1]; ++i)
    {
      const auto* src = static_cast<unsigned char*>(text->GetScalarPointer(i, j, 0));
      const int px = x + i - ext[0], py = y + j - ext[2];
      if (px < 0 || py < 0 || px >= w || py >= h || src[3] == 0)
      {
        continue;
      }
      unsigned char* d = dst + (static_cast<size_t>(py) * w + px) * nc;
      const double a = src[3] / 255.0;
      for (int c = 0; c < 3; ++c)
      {
        d[c] = static_cast<unsigned char>(std::lround(a * src[c] + (1 - a) * d[c]));
      }
    }
  }
}

/// Renders `s` with `tprop` and blends it with its lower left corner at (x,
/// y); `width`/`height` receive its size. False when FreeType fails.
inline bool Text(vtkTextProperty* tprop, const std::string& s, vtkUnsignedCharArray* pixels, int w,
  int h, int x, int y, int* width = nullptr, int* height = nullptr, bool measureOnly = false)
{
  vtkNew<vtkImageData> img;
  int dims[2] = { 0, 0 };
  if (!vtkFreeTypeTools::GetInstance()->RenderString(tprop, s, 72, img, dims))
  {
    return false;
  }
  if (width)
  {
    *width = dims[0];
  }
  if (height)
  {
    *height = dims[1];
  }
  if (!measureOnly)
  {
    Blend(img, pixels, w, h, x, y);
  }
  return true;
}

/**
 * Draws the legend of `colors` over [lo, hi] titled `title` into `pixels`
 * (w x h, 3 or 4 unsigned char components, row 0 at the bottom, as VTK's
 * images are). Nothing is drawn below kMinWidth x kMinHeight (returns true).
 * False with `error` when the text cannot be rendered.
 */
inline bool Draw(vtkUnsignedCharArray* pixels, int w, int h, vtkScalarsToColors* colors, double lo,
  double hi, const std::string& title, std::string& error)
{
  if (w < kMinWidth || h < kMinHeight)
  {
    return true;
  }
  const int nc = pixels->GetNumberOfComponents();
  const int font = std::max(12, std::min(h / 25, w / 35));
  vtkNew<vtkTextProperty> tprop;
  tprop->SetFontFamilyToArial();
  tprop->SetFontSize(font);
  tprop->SetColor(1, 1, 1);
  tprop->SetFrame(false);
  tprop->SetJustificationToLeft();
  tprop->SetVerticalJustificationToBottom();
  // FreeType draws no outline in VTK 9.1's tools: a black copy offset one
  // pixel around the white text makes one.
  vtkNew<vtkTextProperty> shadow;
  shadow->ShallowCopy(tprop);
  shadow->SetColor(0, 0, 0);

  const int barW = std::max(8, w / 40);
  const int barH = h * 3 / 5;
  const int margin = std::max(6, w / 60);
  const int barX = w - margin - barW;
  const int barY = (h - barH) / 2;
  unsigned char* dst = pixels->GetPointer(0);
  for (int j = 0; j < barH; ++j)
  {
    double rgb[3];
    colors->GetColor(lo + (hi - lo) * (j + 0.5) / barH, rgb);
    for (int i = 0; i < barW; ++i)
    {
      unsigned char* d = dst + (static_cast<size_t>(barY + j) * w + barX + i) * nc;
      for (int c = 0; c < 3; ++c)
      {
        d[c] = static_cast<unsigned char>(std::lround(255 * std::min(1.0, std::max(0.0, rgb[c]))));
      }
      if (nc == 4)
      {
        d[3] = 255;
      }
    }
  }
  auto outlined = [&](const std::string& s, int x, int y)
  {
    for (int dy = -1; dy <= 1; ++dy)
    {
      for (int dx = -1; dx <= 1; ++dx)
      {
        if ((dx || dy) && !Text(shadow, s, pixels, w, h, x + dx, y + dy))
        {
          return false;
        }
      }
    }
    return Text(tprop, s, pixels, w, h, x, y);
  };
  for (int k = 0; k <= 4; ++k)
  {
    const std::string s = Label(lo + (hi - lo) * k / 4.0);
    int tw = 0, th = 0;
    if (!Text(tprop, s, pixels, w, h, 0, 0, &tw, &th, true))
    {
      error = "the legend's text cannot be rendered (FreeType)";
      return false;
    }
    const int y = barY + (barH - 1) * k / 4 - th / 2;
    if (!outlined(s, barX - margin / 2 - tw, y))
    {
      error = "the legend's text cannot be rendered (FreeType)";
      return false;
    }
  }
  int tw = 0, th = 0;
  if (!Text(tprop, title, pixels, w, h, 0, 0, &tw, &th, true) ||
    !outlined(title, std::max(0, w - margin - tw), std::min(h - th - 1, barY + barH + th)))
  {
    error = "the legend's text cannot be rendered (FreeType)";
    return false;
  }
  return true;
}
} // namespace cqlegend

#endif
