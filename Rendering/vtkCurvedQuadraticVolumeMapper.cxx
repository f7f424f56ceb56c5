// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkAlgorithmOutput.h"
#include "vtkCallbackCommand.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkCommand.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkGarbageCollector.h"
#include "vtkImageData.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkObjectFactory.h"
#include "vtkPlaneCollection.h"
#include "vtkPointData.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkTimerLog.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

vtkStandardNewMacro(vtkCurvedQuadraticVolumeMapper);

namespace
{
// Warnings given once per mapper.
enum : unsigned int
{
  WarnProjection = 1u << 0,
  WarnTransform = 1u << 1,
  WarnClipping = 1u << 2,
  WarnShading = 1u << 3,
  WarnDepth = 1u << 4,
};

// Far enough for any mesh, and finite: the BVH's slab tests would turn an
// infinity times zero into NaN.
constexpr float kNoGeometry = std::numeric_limits<float>::max();

double Norm3(const double v[3])
{
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

}

//------------------------------------------------------------------------------
vtkCurvedQuadraticVolumeMapper::vtkCurvedQuadraticVolumeMapper()
  : RayCaster(vtkCurvedQuadraticRayCaster::New())
{
  // Messages of the ray caster become the mapper's, so observers of the
  // mapper (and users reading the output window) see who failed.
  this->MessageRelay->SetClientData(this);
  this->MessageRelay->SetCallback(&vtkCurvedQuadraticVolumeMapper::RelayMessage);
  this->RayCaster->AddObserver(vtkCommand::ErrorEvent, this->MessageRelay);
  this->RayCaster->AddObserver(vtkCommand::WarningEvent, this->MessageRelay);
  // The executive only repeats "returned failure" after the ray caster's own error.
  this->RayCaster->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, this->MessageRelay);
}

//------------------------------------------------------------------------------
vtkCurvedQuadraticVolumeMapper::~vtkCurvedQuadraticVolumeMapper()
{
  // The garbage collector may have taken the ray caster already.
  if (this->RayCaster)
  {
    this->RayCaster->RemoveObserver(this->MessageRelay);
    this->RayCaster->GetExecutive()->RemoveObserver(this->MessageRelay);
    this->RayCaster->Delete();
    this->RayCaster = nullptr;
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::ReportReferences(vtkGarbageCollector* collector)
{
  this->Superclass::ReportReferences(collector);
  // The ray caster shares our input: mapper -> ray caster -> input -> ... is
  // a loop only the collector can see (as in vtkDataSetMapper).
  vtkGarbageCollectorReport(collector, this->RayCaster, "RayCaster");
}

//------------------------------------------------------------------------------
vtkCurvedQuadraticRayCaster* vtkCurvedQuadraticVolumeMapper::GetRayCaster()
{
  return this->RayCaster;
}

//------------------------------------------------------------------------------
// Accuracy settings live in the ray caster; the mapper's MTime follows them.
// Modified only when the caster's value changed (a clamped value may equal
// the old one although `value` does not).
#define vtkCQForwardMacro(name, type)                                                              \
  void vtkCurvedQuadraticVolumeMapper::Set##name(type value)                                       \
  {                                                                                                \
    const type before = this->RayCaster->Get##name();                                              \
    this->RayCaster->Set##name(value);                                                             \
    if (this->RayCaster->Get##name() != before)                                                    \
    {                                                                                              \
      this->Modified();                                                                            \
    }                                                                                              \
  }                                                                                                \
  type vtkCurvedQuadraticVolumeMapper::Get##name()                                                 \
  {                                                                                                \
    return this->RayCaster->Get##name();                                                           \
  }
vtkCQForwardMacro(Method, int);
vtkCQForwardMacro(TessellationLevel, int);
vtkCQForwardMacro(SampleDistance, double);
vtkCQForwardMacro(FieldTolerance, double);
vtkCQForwardMacro(IntegrationTolerance, double);
vtkCQForwardMacro(TerminationTransmittance, double);
#undef vtkCQForwardMacro

void vtkCurvedQuadraticVolumeMapper::SetMethodToExact()
{
  this->SetMethod(vtkCurvedQuadraticRayCaster::EXACT);
}
void vtkCurvedQuadraticVolumeMapper::SetMethodToPaper()
{
  this->SetMethod(vtkCurvedQuadraticRayCaster::PAPER);
}
void vtkCurvedQuadraticVolumeMapper::SetMethodToSampled()
{
  this->SetMethod(vtkCurvedQuadraticRayCaster::SAMPLED);
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::RelayMessage(
  vtkObject* caller, unsigned long event, void* clientData, void* callData)
{
  auto* self = static_cast<vtkCurvedQuadraticVolumeMapper*>(clientData);
  if (!self->RayCaster || caller != self->RayCaster)
  {
    return; // the executive's generic failure note
  }
  std::string text = callData ? static_cast<const char*>(callData) : "";
  // Drop the "ERROR: In file, line n" header and the "vtkClass (0x...): " prefix.
  if (text.rfind("ERROR: In ", 0) == 0 || text.rfind("Warning: In ", 0) == 0)
  {
    const size_t nl = text.find('\n');
    text = nl == std::string::npos ? std::string() : text.substr(nl + 1);
  }
  const std::string prefix = std::string(self->RayCaster->GetClassName()) + " (";
  if (text.rfind(prefix, 0) == 0)
  {
    const size_t end = text.find("): ");
    if (end != std::string::npos)
    {
      text = text.substr(end + 3);
    }
  }
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())))
  {
    text.pop_back();
  }
  if (event == vtkCommand::ErrorEvent)
  {
    vtkErrorWithObjectMacro(self, "Ray caster: " << text);
  }
  else
  {
    vtkWarningWithObjectMacro(self, "Ray caster: " << text);
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::WarnOnce(unsigned int flag, const std::string& text)
{
  if (!(this->WarningsGiven & flag))
  {
    this->WarningsGiven |= flag;
    vtkWarningMacro(<< text);
  }
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticVolumeMapper::ComputeViewFrame(
  vtkRenderer* ren, vtkVolume* vol, int width, int height, ViewFrame& f)
{
  vtkCamera* camera = ren->GetActiveCamera();
  const double aspect = ren->GetTiledAspectRatio();

  // The matrices OpenGL draws the geometry with (vtkOpenGLCamera::GetKeyMatrices),
  // composed with the volume's: data -> eye -> clip.
  double dataToEye[16], proj[16], dataToClip[16];
  vtkMatrix4x4::Multiply4x4(
    camera->GetModelViewTransformMatrix()->GetData(), vol->GetMatrix()->GetData(), dataToEye);
  std::copy_n(camera->GetProjectionTransformMatrix(aspect, -1, 1)->GetData(), 16, proj);
  vtkMatrix4x4::Multiply4x4(proj, dataToEye, dataToClip);
  vtkMatrix4x4::Invert(dataToClip, f.ClipToData);

  // Rays of an orthonormal camera frame exist in data space only if data ->
  // eye is a similarity: L^T L = s^2 I with det L > 0.
  const double* m = dataToEye;
  double g[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      g[r][c] = m[r] * m[c] + m[4 + r] * m[4 + c] + m[8 + r] * m[8 + c];
    }
  }
  const double s2 = (g[0][0] + g[1][1] + g[2][2]) / 3;
  bool similarity =
    s2 > 0 && std::isfinite(s2) && m[12] == 0 && m[13] == 0 && m[14] == 0 && m[15] == 1;
  for (int r = 0; r < 3 && similarity; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      similarity = similarity && std::abs(g[r][c] - (r == c ? s2 : 0.0)) <= 1e-9 * s2;
    }
  }
  const double lin[3][3] = { { m[0], m[1], m[2] }, { m[4], m[5], m[6] }, { m[8], m[9], m[10] } };
  if (!similarity || !(vtkMath::Determinant3x3(lin) > 0))
  {
    this->WarnOnce(WarnTransform,
      "The volume's matrix (with the camera's model and user transforms) is not a rotation, "
      "uniform scale and translation: the curved volume is not drawn");
    return false;
  }
  f.DataPerEye = 1.0 / std::sqrt(s2);

  double eyeToData[16];
  vtkMatrix4x4::Invert(dataToEye, eyeToData);
  const double origin[4] = { 0, 0, 0, 1 };
  double eye[4];
  vtkMatrix4x4::MultiplyPoint(eyeToData, origin, eye);
  for (int k = 0; k < 3; ++k)
  {
    f.Eye[k] = eye[k] / eye[3];
    f.Forward[k] = -eyeToData[4 * k + 2];
    f.Up[k] = eyeToData[4 * k + 1];
  }
  vtkMath::Normalize(f.Forward);
  vtkMath::Normalize(f.Up);

  // The projection: VTK's perspective (bottom row 0 0 -1 0) or parallel
  // (0 0 0 1) one; the ray caster knows only the centred, square-pixel kind.
  const double* p = proj;
  const double tiny = 1e-12;
  const bool parallel =
    std::abs(p[12]) + std::abs(p[13]) + std::abs(p[14]) < tiny && std::abs(p[15] - 1) < tiny;
  const bool perspective = std::abs(p[12]) + std::abs(p[13]) < tiny && std::abs(p[14] + 1) < tiny &&
    std::abs(p[15]) < tiny;
  if ((!parallel && !perspective) || !(p[0] > 0) || !(p[5] > 0) || !std::isfinite(p[0] + p[5]))
  {
    this->WarnOnce(WarnProjection,
      "The camera's projection matrix is neither a perspective nor a parallel one: the curved "
      "volume is not drawn");
    return false;
  }
  f.Parallel = parallel;
  const double offCentre =
    parallel ? std::abs(p[3]) + std::abs(p[7]) : std::abs(p[2]) / p[0] + std::abs(p[6]) / p[5];
  const double shear = std::abs(p[1]) / p[0] + std::abs(p[4]) / p[5];
  const double pixelAspect = std::abs(p[0] * width / height - p[5]) / p[5];
  if (offCentre > 1e-9 || shear > 1e-9 || pixelAspect > 1e-6)
  {
    this->WarnOnce(WarnProjection,
      "The camera's projection is off-centre, sheared or has non-square pixels (WindowCenter, "
      "ViewShear, stereo, an explicit matrix, tiles or a pixel aspect): the curved volume is "
      "drawn with the centred frustum of the same vertical view angle and does not line up with "
      "the other props exactly");
  }
  f.TanHalfAngle = parallel ? 0.0 : 1.0 / p[5];
  f.ParallelScale = parallel ? f.DataPerEye / p[5] : 0.0;

  // The ray caster's camera: same rays, in data coordinates.
  double distance = camera->GetDistance() * f.DataPerEye;
  if (!(distance > 0) || !std::isfinite(distance))
  {
    distance = 1;
  }
  vtkCamera* rc = this->RayCamera;
  rc->SetPosition(f.Eye);
  rc->SetFocalPoint(f.Eye[0] + distance * f.Forward[0], f.Eye[1] + distance * f.Forward[1],
    f.Eye[2] + distance * f.Forward[2]);
  rc->SetViewUp(f.Up);
  rc->SetParallelProjection(parallel);
  if (parallel)
  {
    rc->SetParallelScale(f.ParallelScale);
  }
  else
  {
    rc->SetViewAngle(vtkMath::DegreesFromRadians(2 * std::atan(f.TanHalfAngle)));
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::ComputeRayLengths(const ViewFrame& f, int width, int height)
{
  std::vector<float> lengths(static_cast<size_t>(width) * height);
  for (int j = 0; j < height; ++j)
  {
    for (int i = 0; i < width; ++i)
    {
      const size_t pix = static_cast<size_t>(j) * width + i;
      const float z = this->DepthBuffer[pix];
      if (!(z < 1.0f))
      {
        lengths[pix] = kNoGeometry; // the cleared depth: nothing drawn here
        continue;
      }
      // The point the pixel shows, unprojected at the pixel's centre (the ray
      // caster's pixel convention is OpenGL's).
      const double ndc[4] = { (i + 0.5) / width * 2 - 1, (j + 0.5) / height * 2 - 1, 2.0 * z - 1.0,
        1.0 };
      double q[4];
      vtkMatrix4x4::MultiplyPoint(f.ClipToData, ndc, q);
      if (!(q[3] != 0) || !std::isfinite(q[3]))
      {
        lengths[pix] = kNoGeometry;
        continue;
      }
      const double d[3] = { q[0] / q[3] - f.Eye[0], q[1] / q[3] - f.Eye[1],
        q[2] / q[3] - f.Eye[2] };
      // Perspective rays start at the eye; parallel ones on the plane through
      // it, normal to the view direction.
      const double s = f.Parallel ? vtkMath::Dot(d, f.Forward) : Norm3(d);
      lengths[pix] = std::isfinite(s) ? static_cast<float>(std::max(0.0, s)) : kNoGeometry;
    }
  }
  // Same lengths: leave the ray caster up to date, so an unchanged view is not cast again.
  if (!this->RayLengthsSet || lengths != this->RayLengths)
  {
    this->RayLengths.swap(lengths);
    this->RayCaster->SetRayLengths(this->RayLengths.data(), width, height);
    this->RayLengthsSet = true;
  }
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticVolumeMapper::ForwardScalarSelection(vtkUnstructuredGrid* input)
{
  int association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
  int attribute = -1;
  std::string name;
  switch (this->ScalarMode)
  {
    case VTK_SCALAR_MODE_DEFAULT:
      association = vtkDataObject::FIELD_ASSOCIATION_POINTS_THEN_CELLS;
      attribute = vtkDataSetAttributes::SCALARS;
      break;
    case VTK_SCALAR_MODE_USE_POINT_DATA:
      attribute = vtkDataSetAttributes::SCALARS;
      break;
    case VTK_SCALAR_MODE_USE_CELL_DATA:
      association = vtkDataObject::FIELD_ASSOCIATION_CELLS;
      attribute = vtkDataSetAttributes::SCALARS;
      break;
    case VTK_SCALAR_MODE_USE_POINT_FIELD_DATA:
    case VTK_SCALAR_MODE_USE_CELL_FIELD_DATA:
    {
      const bool cells = this->ScalarMode == VTK_SCALAR_MODE_USE_CELL_FIELD_DATA;
      association =
        cells ? vtkDataObject::FIELD_ASSOCIATION_CELLS : vtkDataObject::FIELD_ASSOCIATION_POINTS;
      if (this->ArrayAccessMode == VTK_GET_ARRAY_BY_NAME)
      {
        if (!this->ArrayName || !*this->ArrayName)
        {
          vtkErrorMacro("ScalarMode " << this->GetScalarModeAsString()
                                      << " needs an array: call SelectScalarArray");
          return false;
        }
        name = this->ArrayName;
      }
      else
      {
        // The ray caster selects arrays by name: look the index up.
        vtkDataSetAttributes* data = cells
          ? static_cast<vtkDataSetAttributes*>(input->GetCellData())
          : static_cast<vtkDataSetAttributes*>(input->GetPointData());
        vtkAbstractArray* array = data->GetAbstractArray(this->ArrayId);
        if (!array)
        {
          vtkErrorMacro("No " << (cells ? "cell" : "point") << " array with index " << this->ArrayId
                              << " (the input has " << data->GetNumberOfArrays() << ")");
          return false;
        }
        if (!array->GetName() || !*array->GetName())
        {
          vtkErrorMacro("The " << (cells ? "cell" : "point") << " array with index "
                               << this->ArrayId
                               << " has no name; select it by name or make it the scalars");
          return false;
        }
        name = array->GetName();
      }
      break;
    }
    default:
      vtkErrorMacro("ScalarMode " << this->GetScalarModeAsString()
                                  << " is not supported: use point or cell data");
      return false;
  }
  // SetInputArrayToProcess always marks the ray caster modified: call it only
  // for a new selection, so an unchanged view is not cast again.
  if (association != this->ForwardedAssociation || attribute != this->ForwardedAttribute ||
    name != this->ForwardedArray)
  {
    if (attribute >= 0)
    {
      this->RayCaster->SetInputArrayToProcess(0, 0, 0, association, attribute);
    }
    else
    {
      this->RayCaster->SetInputArrayToProcess(0, 0, 0, association, name.c_str());
    }
    this->ForwardedAssociation = association;
    this->ForwardedAttribute = attribute;
    this->ForwardedArray = name;
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::Render(vtkRenderer* ren, vtkVolume* vol)
{
  if (!ren || !vol)
  {
    vtkErrorMacro("Render needs a renderer and a volume");
    return;
  }
  vtkRenderWindow* win = ren->GetRenderWindow();
  if (!win)
  {
    vtkErrorMacro("The renderer has no render window");
    return;
  }
  vtkNew<vtkTimerLog> timer;
  timer->StartTimer();

  // The input, brought up to date (the ray caster would do it too, but the
  // scalar selection needs the arrays first).
  vtkAlgorithmOutput* connection =
    this->GetNumberOfInputConnections(0) > 0 ? this->GetInputConnection(0, 0) : nullptr;
  if (!connection || !connection->GetProducer())
  {
    vtkErrorMacro("No input: call SetInputConnection or SetInputData");
    return;
  }
  connection->GetProducer()->Update(connection->GetIndex());
  vtkUnstructuredGridBase* base = this->GetInput();
  vtkUnstructuredGrid* input = vtkUnstructuredGrid::SafeDownCast(base);
  if (!input)
  {
    vtkErrorMacro("The input is " << (base ? base->GetClassName() : "missing")
                                  << ", not a vtkUnstructuredGrid");
    return;
  }
  if (input->GetNumberOfCells() == 0)
  {
    return; // nothing to draw (e.g. an empty threshold)
  }
  if (this->BlendMode != vtkUnstructuredGridVolumeMapper::COMPOSITE_BLEND)
  {
    vtkErrorMacro("BlendMode " << this->BlendMode << " is not supported: only COMPOSITE_BLEND");
    return;
  }
  if (this->ClippingPlanes && this->ClippingPlanes->GetNumberOfItems() > 0)
  {
    this->WarnOnce(WarnClipping, "Clipping planes are not applied to the curved volume");
  }
  vtkVolumeProperty* property = vol->GetProperty();
  if (property->GetShade())
  {
    this->WarnOnce(WarnShading, "Shading is not applied to the curved volume");
  }

  int width = 0, height = 0, x0 = 0, y0 = 0;
  ren->GetTiledSizeAndOrigin(&width, &height, &x0, &y0);
  if (width < 1 || height < 1)
  {
    return;
  }
  ViewFrame frame;
  if (!this->ComputeViewFrame(ren, vol, width, height, frame))
  {
    return;
  }
  if (!this->ForwardScalarSelection(input))
  {
    return;
  }

  const int x1 = x0 + width - 1, y1 = y0 + height - 1;
  bool useDepth = this->IntermixIntersectingGeometry;
  if (useDepth)
  {
    this->DepthBuffer.resize(static_cast<size_t>(width) * height);
    if (win->GetZbufferData(x0, y0, x1, y1, this->DepthBuffer.data()) != VTK_OK)
    {
      this->WarnOnce(WarnDepth,
        "The render window cannot read its depth buffer: rays are not stopped at geometry");
      useDepth = false;
    }
  }
  if (useDepth)
  {
    this->ComputeRayLengths(frame, width, height);
  }
  else if (this->RayLengthsSet)
  {
    this->RayCaster->SetRayLengths(nullptr, 0, 0);
    this->RayLengths.clear();
    this->RayLengthsSet = false;
  }

  this->RayCaster->SetInputConnection(connection);
  this->RayCaster->SetVolumeProperty(property);
  this->RayCaster->SetCamera(this->RayCamera);
  this->RayCaster->SetImageSize(width, height);
  vtkImageData* image = this->RayCaster->GetOutput();
  const vtkMTimeType before = image->GetMTime();
  this->RayCaster->Update();
  image = this->RayCaster->GetOutput();
  vtkFloatArray* rgba = vtkArrayDownCast<vtkFloatArray>(image->GetPointData()->GetArray("RGBA"));
  const vtkIdType npix = static_cast<vtkIdType>(width) * height;
  if (!rgba || rgba->GetNumberOfComponents() != 4 || rgba->GetNumberOfTuples() != npix)
  {
    return; // the ray caster's error was relayed
  }
  if (image->GetMTime() != before)
  {
    ++this->NumberOfRayCasts;
  }

  // Premultiplied "over" onto what the renderer drew so far. The colour
  // buffer has 8 bits per channel, so unsigned chars lose nothing; the char
  // variant of SetPixelData also restores the depth test and depth writes that
  // drawing the pixels switches off.
  if (win->GetRGBACharPixelData(x0, y0, x1, y1, 0, this->Pixels) != VTK_OK ||
    this->Pixels->GetNumberOfValues() != 4 * npix)
  {
    vtkErrorMacro("The render window cannot read its colour buffer");
    return;
  }
  const float* src = rgba->GetPointer(0);
  unsigned char* dst = this->Pixels->GetPointer(0);
  for (vtkIdType k = 0; k < npix; ++k)
  {
    const float a = std::min(1.0f, std::max(0.0f, src[4 * k + 3]));
    const float t = (1.0f - a) / 255.0f;
    for (int c = 0; c < 3; ++c)
    {
      const float v = src[4 * k + c] + t * dst[4 * k + c];
      dst[4 * k + c] =
        static_cast<unsigned char>(std::min(1.0f, std::max(0.0f, v)) * 255.0f + 0.5f);
    }
    const float alpha = std::min(1.0f, a + t * dst[4 * k + 3]);
    dst[4 * k + 3] = static_cast<unsigned char>(alpha * 255.0f + 0.5f);
  }
  if (win->SetRGBACharPixelData(x0, y0, x1, y1, dst, 0, 0, 0) != VTK_OK)
  {
    vtkErrorMacro("The render window cannot write its colour buffer");
  }
  timer->StopTimer();
  this->TimeToDraw = timer->GetElapsedTime();
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "IntermixIntersectingGeometry: " << this->IntermixIntersectingGeometry << "\n";
  os << indent << "NumberOfRayCasts: " << this->NumberOfRayCasts << "\n";
  os << indent << "RayCaster:";
  if (this->RayCaster)
  {
    os << "\n";
    this->RayCaster->PrintSelf(os, indent.GetNextIndent());
  }
  else
  {
    os << " (none)\n";
  }
  os << indent << "MessageRelay: " << this->MessageRelay.GetPointer() << "\n";
  os << indent << "RayCamera:\n";
  this->RayCamera->PrintSelf(os, indent.GetNextIndent());
  os << indent << "RayLengths: "
     << (this->RayLengthsSet ? std::to_string(this->RayLengths.size()) + " set" : "none") << "\n";
  os << indent << "DepthBuffer: " << this->DepthBuffer.size() << " values\n";
  os << indent << "Pixels: " << this->Pixels->GetNumberOfValues() << " values\n";
  os << indent << "ForwardedScalars: association " << this->ForwardedAssociation << ", attribute "
     << this->ForwardedAttribute << ", array '" << this->ForwardedArray << "'\n";
  os << indent << "WarningsGiven: 0x" << std::hex << this->WarningsGiven << std::dec << "\n";
}
