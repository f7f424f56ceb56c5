// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkCurvedQuadraticCamera.h"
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
#include "vtkSMPTools.h"
#include "vtkTimerLog.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>

vtkStandardNewMacro(vtkCurvedQuadraticVolumeMapper);

// An error of Render() through ReportError, written as vtkErrorMacro is.
#define CQ_MAPPER_ERROR(x)                                                                         \
  do                                                                                               \
  {                                                                                                \
    std::ostringstream cqMessage;                                                                  \
    cqMessage << x;                                                                                \
    this->ReportError(cqMessage.str());                                                            \
  } while (false)

namespace
{
// Warnings given once per mapper.
enum : unsigned int
{
  WarnTransform = 1u << 1,
  WarnClipping = 1u << 2,
  WarnDepth = 1u << 4,
  WarnCamera = 1u << 5,
};

}

//------------------------------------------------------------------------------
vtkCurvedQuadraticVolumeMapper::vtkCurvedQuadraticVolumeMapper()
  : RayCaster(vtkCurvedQuadraticRayCaster::New())
{
  // An identity view transform: the ray camera's model and explicit
  // projection matrices carry the whole view (UpdateRayCamera).
  this->RayCamera->SetPosition(0, 0, 0);
  this->RayCamera->SetFocalPoint(0, 0, -1);
  this->RayCamera->SetViewUp(0, 1, 0);
  // A render window draws what this process holds: the ray caster renders
  // alone, even in an MPI program (no rank would see the others' image).
  this->RayCaster->SetController(nullptr);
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
vtkCQForwardMacro(MaximumError, double);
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

static_assert(
  int(vtkCurvedQuadraticVolumeMapper::VOLUME) == int(vtkCurvedQuadraticRayCaster::VOLUME) &&
    int(vtkCurvedQuadraticVolumeMapper::SURFACE) == int(vtkCurvedQuadraticRayCaster::SURFACE),
  "the mapper forwards Representation as it is");
static_assert(int(vtkUnstructuredGridVolumeMapper::COMPOSITE_BLEND) ==
      int(vtkCurvedQuadraticRayCaster::COMPOSITE_BLEND) &&
    int(vtkUnstructuredGridVolumeMapper::MAXIMUM_INTENSITY_BLEND) ==
      int(vtkCurvedQuadraticRayCaster::MAXIMUM_INTENSITY_BLEND),
  "the mapper forwards BlendMode as it is");

void vtkCurvedQuadraticVolumeMapper::SetBlendModeToMinimumIntensity()
{
  this->SetBlendMode(vtkCurvedQuadraticRayCaster::MINIMUM_INTENSITY_BLEND);
}
void vtkCurvedQuadraticVolumeMapper::SetBlendModeToAverageIntensity()
{
  this->SetBlendMode(vtkCurvedQuadraticRayCaster::AVERAGE_INTENSITY_BLEND);
}
void vtkCurvedQuadraticVolumeMapper::SetBlendModeToIsoSurface()
{
  this->SetBlendMode(vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND);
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
    self->ReportError("Ray caster: " + text);
  }
  else
  {
    vtkWarningWithObjectMacro(self, "Ray caster: " << text);
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::ReportError(const std::string& text)
{
  if (text == this->LastError &&
    std::equal(this->RenderKey, this->RenderKey + 3, this->LastErrorKey))
  {
    return;
  }
  this->LastError = text;
  std::copy(this->RenderKey, this->RenderKey + 3, this->LastErrorKey);
  vtkErrorMacro(<< text);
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
bool vtkCurvedQuadraticVolumeMapper::UpdateRayCamera(vtkRenderer* ren, vtkVolume* vol)
{
  // The matrices OpenGL draws the geometry with (vtkOpenGLCamera::GetKeyMatrices),
  // composed with the volume's: data -> eye -> clip.
  vtkCamera* camera = ren->GetActiveCamera();
  std::string why;
  if (!vtkCurvedQuadraticCamera::CheckCamera(camera, why))
  {
    // Named here: its matrices would only say "singular".
    this->WarnOnce(
      WarnCamera, "The renderer's active camera: " + why + ": the curved volume is not drawn");
    return false;
  }
  double dataToEye[16], proj[16], dataToClip[16];
  vtkMatrix4x4::Multiply4x4(
    camera->GetModelViewTransformMatrix()->GetData(), vol->GetMatrix()->GetData(), dataToEye);
  std::copy_n(
    camera->GetProjectionTransformMatrix(ren->GetTiledAspectRatio(), -1, 1)->GetData(), 16, proj);
  vtkMatrix4x4::Multiply4x4(proj, dataToEye, dataToClip);
  // The cast image's NDC x' maps to the viewport's x = scale x' + shift, so
  // that its pixel centres are the sample grid's positions: the projection
  // the ray caster sees is S proj, S = the inverse of that map on clip
  // coordinates. One ray per pixel is the identity, skipped to keep the
  // full-resolution rays bit for bit.
  double scale[2], shift[2];
  for (int a = 0; a < 2; ++a)
  {
    const double n = this->GridSize[a], size = this->ViewportSize[a];
    scale[a] = n * this->GridStep / size;
    shift[a] = scale[a] - 1 + (2 * this->GridOrigin + 1 - this->GridStep) / size;
  }
  if (scale[0] != 1 || scale[1] != 1 || shift[0] != 0 || shift[1] != 0)
  {
    double grid[16] = { 1 / scale[0], 0, 0, -shift[0] / scale[0], 0, 1 / scale[1], 0,
      -shift[1] / scale[1], 0, 0, 1, 0, 0, 0, 0, 1 };
    double viewport[16];
    std::copy_n(proj, 16, viewport);
    vtkMatrix4x4::Multiply4x4(grid, viewport, proj);
  }
  const double det = vtkMatrix4x4::Determinant(dataToClip);
  if (!(std::abs(det) > 0) || !std::isfinite(det))
  {
    this->WarnOnce(WarnTransform,
      "The volume's data-to-clip matrix (the volume's matrix with the camera's model-view and "
      "projection) is singular or not finite: the curved volume is not drawn");
    return false;
  }
  // The ray caster's camera: an identity view, data -> eye as its model
  // transform and the projection as an explicit one, so its composite is this
  // data-to-clip matrix exactly (shear, non-uniform scale, off-axis and
  // off-centre projections included). Set only on a change: each set marks
  // the camera, and so the ray caster, modified.
  vtkCamera* rc = this->RayCamera;
  vtkMatrix4x4* model = rc->GetModelTransformMatrix();
  vtkMatrix4x4* explicitProj = rc->GetExplicitProjectionTransformMatrix();
  const bool sameModel = std::equal(dataToEye, dataToEye + 16, model->GetData());
  const bool sameProj = explicitProj && rc->GetUseExplicitProjectionTransformMatrix() &&
    std::equal(proj, proj + 16, explicitProj->GetData());
  if (!sameModel)
  {
    rc->SetModelTransformMatrix(dataToEye);
  }
  if (!sameProj)
  {
    this->RayProjection->DeepCopy(proj);
    rc->SetExplicitProjectionTransformMatrix(this->RayProjection);
    rc->UseExplicitProjectionTransformMatrixOn();
    rc->Modified();
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::UpdateSampleGrid(int width, int height)
{
  const double d = this->ImageSampleDistance;
  const int size[2] = { width, height };
  // d >= 1: rays through viewport pixel centres 0, d, 2d ... (the last one
  // inside the last pixel centre); d < 1: rays centred in the pixels,
  // (i + 1/2) d - 1/2. The slack absorbs the rounding of d (a float).
  this->GridStep = d;
  this->GridOrigin = d < 1 ? 0.5 * (d - 1) : 0.0;
  for (int a = 0; a < 2; ++a)
  {
    const double cells = d < 1 ? size[a] / d : (size[a] - 1) / d + 1;
    const int n = std::max(1, static_cast<int>(std::floor(cells * (1 + 1e-6) + 1e-9)));
    this->GridSize[a] = n;
    this->ViewportSize[a] = size[a];
    // Taps of viewport pixel k: bilinear between the two rays around it
    // (d >= 1), or the mean of the rays inside it (d < 1).
    std::vector<int>& start = this->TapStart[a];
    std::vector<int>& index = this->TapIndex[a];
    std::vector<float>& weight = this->TapWeight[a];
    start.assign(1, 0);
    index.clear();
    weight.clear();
    for (int k = 0; k < size[a]; ++k)
    {
      if (d >= 1)
      {
        const double u = (k - this->GridOrigin) / d;
        const int i0 = static_cast<int>(std::floor(u));
        const double f = u - i0;
        if (i0 >= n - 1)
        {
          index.push_back(n - 1);
          weight.push_back(1);
        }
        else
        {
          index.push_back(i0);
          weight.push_back(static_cast<float>(1 - f));
          if (f > 0)
          {
            index.push_back(i0 + 1);
            weight.push_back(static_cast<float>(f));
          }
        }
      }
      else
      {
        int first = static_cast<int>(std::ceil((k - 0.5 - this->GridOrigin) / d));
        int last = static_cast<int>(std::ceil((k + 0.5 - this->GridOrigin) / d)) - 1;
        first = std::max(first, 0);
        last = std::min(last, n - 1);
        if (last < first) // no ray inside: the nearest one
        {
          first = last =
            std::min(n - 1, std::max(0, static_cast<int>(std::lround((k - this->GridOrigin) / d))));
        }
        for (int i = first; i <= last; ++i)
        {
          index.push_back(i);
          weight.push_back(1.0f / static_cast<float>(last - first + 1));
        }
      }
      start.push_back(static_cast<int>(index.size()));
    }
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::UpdateRayLengths(int width, int height)
{
  // The depth at each ray's own position: the viewport pixel it passes
  // through (the nearest one for a distance that is not a whole number).
  const int w = this->GridSize[0], h = this->GridSize[1];
  const float* depth = this->DepthBuffer.data();
  if (w != width || h != height || this->GridStep != 1)
  {
    std::vector<int> column(w);
    for (int i = 0; i < w; ++i)
    {
      const long x = std::lround(this->GridOrigin + i * this->GridStep);
      column[i] = static_cast<int>(std::min<long>(width - 1, std::max<long>(0, x)));
    }
    this->GridDepth.resize(static_cast<size_t>(w) * h);
    for (int j = 0; j < h; ++j)
    {
      const long y = std::lround(this->GridOrigin + j * this->GridStep);
      const float* row =
        depth + static_cast<size_t>(std::min<long>(height - 1, std::max<long>(0, y))) * width;
      for (int i = 0; i < w; ++i)
      {
        this->GridDepth[static_cast<size_t>(j) * w + i] = row[column[i]];
      }
    }
    depth = this->GridDepth.data();
  }
  std::vector<float> lengths;
  std::string error;
  if (!vtkCurvedQuadraticCamera::RayLengthsFromDepth(this->RayCamera, w, h, depth, lengths, error))
  {
    lengths.assign(static_cast<size_t>(w) * h, vtkCurvedQuadraticCamera::kNoGeometry);
  }
  // Same lengths: leave the ray caster up to date, so an unchanged view is not cast again.
  if (!this->RayLengthsSet || lengths != this->RayLengths)
  {
    this->RayLengths.swap(lengths);
    this->RayCaster->SetRayLengths(this->RayLengths.data(), w, h);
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
          CQ_MAPPER_ERROR("ScalarMode " << this->GetScalarModeAsString()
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
          CQ_MAPPER_ERROR("No " << (cells ? "cell" : "point") << " array with index "
                                << this->ArrayId << " (the input has " << data->GetNumberOfArrays()
                                << ")");
          return false;
        }
        if (!array->GetName() || !*array->GetName())
        {
          CQ_MAPPER_ERROR("The " << (cells ? "cell" : "point") << " array with index "
                                 << this->ArrayId
                                 << " has no name; select it by name or make it the scalars");
          return false;
        }
        name = array->GetName();
      }
      break;
    }
    default:
      CQ_MAPPER_ERROR("ScalarMode " << this->GetScalarModeAsString()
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
    CQ_MAPPER_ERROR("Render needs a renderer and a volume");
    return;
  }
  vtkRenderWindow* win = ren->GetRenderWindow();
  if (!win)
  {
    CQ_MAPPER_ERROR("The renderer has no render window");
    return;
  }
  vtkDataObject* data = this->GetInputDataObject(0, 0);
  this->RenderKey[0] = data ? data->GetMTime() : 0;
  this->RenderKey[1] = this->GetMTime();
  this->RenderKey[2] = vol->GetProperty() ? vol->GetProperty()->GetMTime() : 0;

  // The input, brought up to date (the ray caster would do it too, but the
  // scalar selection needs the arrays first).
  vtkAlgorithmOutput* connection =
    this->GetNumberOfInputConnections(0) > 0 ? this->GetInputConnection(0, 0) : nullptr;
  if (!connection || !connection->GetProducer())
  {
    CQ_MAPPER_ERROR("No input: call SetInputConnection or SetInputData");
    return;
  }
  connection->GetProducer()->Update(connection->GetIndex());
  // Timed from here, as vtkUnstructuredGridVolumeRayCastMapper: the time the
  // sample distance is adapted to is the mapper's own, not the pipeline's.
  vtkNew<vtkTimerLog> timer;
  timer->StartTimer();
  vtkUnstructuredGridBase* base = this->GetInput();
  vtkUnstructuredGrid* input = vtkUnstructuredGrid::SafeDownCast(base);
  if (!input)
  {
    CQ_MAPPER_ERROR("The input is " << (base ? base->GetClassName() : "missing")
                                    << ", not a vtkUnstructuredGrid");
    return;
  }
  if (input->GetNumberOfCells() == 0)
  {
    return; // nothing to draw (e.g. an empty threshold)
  }
  const int blend = this->BlendMode;
  if (blend != vtkCurvedQuadraticRayCaster::COMPOSITE_BLEND &&
    blend != vtkCurvedQuadraticRayCaster::MAXIMUM_INTENSITY_BLEND &&
    blend != vtkCurvedQuadraticRayCaster::MINIMUM_INTENSITY_BLEND &&
    blend != vtkCurvedQuadraticRayCaster::AVERAGE_INTENSITY_BLEND &&
    blend != vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND)
  {
    CQ_MAPPER_ERROR("BlendMode "
      << blend
      << " is not supported: use vtkVolumeMapper's COMPOSITE_BLEND (0), "
         "MAXIMUM_INTENSITY_BLEND (1), MINIMUM_INTENSITY_BLEND (2), AVERAGE_INTENSITY_BLEND (3) "
         "or ISOSURFACE_BLEND (5)");
    return;
  }
  if (this->ClippingPlanes && this->ClippingPlanes->GetNumberOfItems() > 0)
  {
    this->WarnOnce(WarnClipping, "Clipping planes are not applied to the curved volume");
  }
  vtkVolumeProperty* property = vol->GetProperty();

  int width = 0, height = 0, x0 = 0, y0 = 0;
  ren->GetTiledSizeAndOrigin(&width, &height, &x0, &y0);
  if (width < 1 || height < 1)
  {
    return;
  }
  // The distance from the previous render's time and the time allocated to
  // this one (vtkUnstructuredGridVolumeRayCastMapper's rule: the number of
  // rays goes as 1 / d^2). A first render (no time yet) or a still render
  // (an allocated time of thousands of seconds) gets the minimum.
  if (this->AutoAdjustSampleDistances)
  {
    const double oldTime = this->RetrieveRenderTime(ren, vol);
    const double newTime = vol->GetAllocatedRenderTime();
    double ratio = newTime > 0 ? oldTime / newTime : (oldTime > 0 ? VTK_DOUBLE_MAX : 0.0);
    if (!(ratio >= 0)) // NaN
    {
      ratio = 0;
    }
    double d = this->ImageSampleDistance * std::sqrt(std::min(ratio, VTK_DOUBLE_MAX));
    d = std::min(d, static_cast<double>(this->MaximumImageSampleDistance));
    d = std::max(d, static_cast<double>(this->MinimumImageSampleDistance));
    // The distance used, not a setting: no Modified().
    this->ImageSampleDistance = static_cast<float>(d);
  }
  this->UpdateSampleGrid(width, height);
  if (!this->UpdateRayCamera(ren, vol))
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
    this->UpdateRayLengths(width, height);
  }
  else if (this->RayLengthsSet)
  {
    this->RayCaster->SetRayLengths(nullptr, 0, 0);
    this->RayLengths.clear();
    this->RayLengthsSet = false;
  }

  this->RayCaster->SetInputConnection(connection);
  // Each set marks the ray caster modified only on a change, so an unchanged
  // view is not cast again; and only what the representation draws with is
  // forwarded, so that the others' changes cast nothing.
  this->RayCaster->SetRepresentation(this->Representation);
  if (this->Representation == SURFACE)
  {
    this->RayCaster->SetSurfaceColor(this->SurfaceColor);
    this->RayCaster->SetEdgeVisibility(this->EdgeVisibility);
    // EdgeWidth is in screen pixels; the cast image's pixels are GridStep
    // screen pixels apart while interacting.
    this->RayCaster->SetEdgeWidth(this->EdgeWidth / std::max(this->GridStep, 1e-3));
    this->RayCaster->SetEdgeColor(this->EdgeColor);
  }
  else
  {
    this->RayCaster->SetBlendMode(blend);
  }
  this->RayCaster->SetVolumeProperty(property);
  this->RayCaster->SetCamera(this->RayCamera);
  this->RayCaster->SetImageSize(this->GridSize[0], this->GridSize[1]);
  vtkImageData* image = this->RayCaster->GetOutput();
  const vtkMTimeType before = image->GetMTime();
  this->RayCaster->Update();
  image = this->RayCaster->GetOutput();
  vtkFloatArray* rgba = vtkArrayDownCast<vtkFloatArray>(image->GetPointData()->GetArray("RGBA"));
  const vtkIdType npix = static_cast<vtkIdType>(width) * height;
  const vtkIdType nrays = static_cast<vtkIdType>(this->GridSize[0]) * this->GridSize[1];
  if (!rgba || rgba->GetNumberOfComponents() != 4 || rgba->GetNumberOfTuples() != nrays)
  {
    return; // the ray caster's error was relayed
  }
  const bool cast = image->GetMTime() != before;
  if (cast)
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
    CQ_MAPPER_ERROR("The render window cannot read its colour buffer");
    return;
  }
  unsigned char* dst = this->Pixels->GetPointer(0);
  this->CompositeImage(rgba->GetPointer(0), dst, width, height);
  if (win->SetRGBACharPixelData(x0, y0, x1, y1, dst, 0, 0, 0) != VTK_OK)
  {
    CQ_MAPPER_ERROR("The render window cannot write its colour buffer");
    return;
  }
  this->LastError.clear(); // drawn: the next failure is news
  timer->StopTimer();
  this->TimeToDraw = timer->GetElapsedTime();
  // A reused image measured only the composite: the cast's time stays, so
  // the next distance is still chosen from what a cast costs.
  if (cast)
  {
    this->StoreRenderTime(ren, vol, this->TimeToDraw);
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::CompositeImage(
  const float* rgba, unsigned char* dst, int width, int height)
{
  const int w = this->GridSize[0], h = this->GridSize[1];
  const bool direct = w == width && h == height && this->GridStep == 1;
  // Separable resampling of the premultiplied image: every cast row once to
  // the viewport's width (the rows of d viewport rows share them), then the
  // viewport rows from those.
  const float* rows = rgba;
  if (!direct)
  {
    this->WideRows.resize(4 * static_cast<size_t>(width) * h);
    vtkSMPTools::For(0, h,
      [&](vtkIdType rowBegin, vtkIdType rowEnd)
      {
        for (vtkIdType r = rowBegin; r < rowEnd; ++r)
        {
          const float* line = rgba + 4 * static_cast<size_t>(r) * w;
          float* out = this->WideRows.data() + 4 * static_cast<size_t>(r) * width;
          for (int k = 0; k < width; ++k, out += 4)
          {
            float acc[4] = { 0, 0, 0, 0 };
            for (int c = this->TapStart[0][k]; c < this->TapStart[0][k + 1]; ++c)
            {
              const float wt = this->TapWeight[0][c];
              const float* in = line + 4 * this->TapIndex[0][c];
              acc[0] += wt * in[0];
              acc[1] += wt * in[1];
              acc[2] += wt * in[2];
              acc[3] += wt * in[3];
            }
            std::copy_n(acc, 4, out);
          }
        }
      });
    rows = this->WideRows.data();
  }
  vtkSMPTools::For(0, height,
    [&](vtkIdType rowBegin, vtkIdType rowEnd)
    {
      std::vector<float> row(direct ? 0 : 4 * static_cast<size_t>(width));
      for (vtkIdType j = rowBegin; j < rowEnd; ++j)
      {
        const float* src = rows + 4 * static_cast<size_t>(j) * width;
        if (!direct)
        {
          std::fill(row.begin(), row.end(), 0.0f);
          for (int r = this->TapStart[1][j]; r < this->TapStart[1][j + 1]; ++r)
          {
            const float wr = this->TapWeight[1][r];
            const float* line = rows + 4 * static_cast<size_t>(this->TapIndex[1][r]) * width;
            for (int k = 0; k < 4 * width; ++k)
            {
              row[k] += wr * line[k];
            }
          }
          src = row.data();
        }
        // Premultiplied "over" onto what the renderer drew so far; where
        // nothing was hit the pixel would come back unchanged.
        unsigned char* pix = dst + 4 * static_cast<size_t>(j) * width;
        for (int k = 0; k < width; ++k)
        {
          const float* in = src + 4 * k;
          if (in[0] == 0 && in[1] == 0 && in[2] == 0 && in[3] == 0)
          {
            continue;
          }
          const float a = std::min(1.0f, std::max(0.0f, in[3]));
          const float t = (1.0f - a) / 255.0f;
          for (int c = 0; c < 3; ++c)
          {
            const float v = in[c] + t * pix[4 * k + c];
            pix[4 * k + c] =
              static_cast<unsigned char>(std::min(1.0f, std::max(0.0f, v)) * 255.0f + 0.5f);
          }
          const float alpha = std::min(1.0f, a + t * pix[4 * k + 3]);
          pix[4 * k + 3] = static_cast<unsigned char>(alpha * 255.0f + 0.5f);
        }
      }
    });
}

//------------------------------------------------------------------------------
double vtkCurvedQuadraticVolumeMapper::RetrieveRenderTime(vtkRenderer* ren, vtkVolume* vol) const
{
  for (const RenderTime& entry : this->RenderTimes)
  {
    if (entry.Renderer == ren && entry.Volume == vol)
    {
      return entry.Seconds;
    }
  }
  return 0.0;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::StoreRenderTime(
  vtkRenderer* ren, vtkVolume* vol, double seconds)
{
  for (RenderTime& entry : this->RenderTimes)
  {
    if (entry.Renderer == ren && entry.Volume == vol)
    {
      entry.Seconds = seconds;
      return;
    }
  }
  this->RenderTimes.push_back({ ren, vol, seconds });
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticVolumeMapper::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "IntermixIntersectingGeometry: " << this->IntermixIntersectingGeometry << "\n";
  os << indent << "ImageSampleDistance: " << this->ImageSampleDistance << "\n";
  os << indent << "MinimumImageSampleDistance: " << this->MinimumImageSampleDistance << "\n";
  os << indent << "MaximumImageSampleDistance: " << this->MaximumImageSampleDistance << "\n";
  os << indent << "AutoAdjustSampleDistances: " << this->AutoAdjustSampleDistances << "\n";
  os << indent << "NumberOfRayCasts: " << this->NumberOfRayCasts << "\n";
  const char* blends[] = { "COMPOSITE_BLEND", "MAXIMUM_INTENSITY_BLEND", "MINIMUM_INTENSITY_BLEND",
    "AVERAGE_INTENSITY_BLEND", "ADDITIVE_BLEND", "ISOSURFACE_BLEND", "SLICE_BLEND" };
  os << indent << "BlendMode: " << this->BlendMode << " ("
     << (this->BlendMode >= 0 && this->BlendMode <= 6 ? blends[this->BlendMode] : "not a mode")
     << ")\n";
  os << indent << "Representation: " << (this->Representation == SURFACE ? "SURFACE" : "VOLUME")
     << " (" << this->Representation << ")\n";
  os << indent << "SurfaceColor: " << this->SurfaceColor[0] << ", " << this->SurfaceColor[1] << ", "
     << this->SurfaceColor[2] << "\n";
  os << indent << "EdgeVisibility: " << this->EdgeVisibility << "\n";
  os << indent << "EdgeWidth: " << this->EdgeWidth << "\n";
  os << indent << "EdgeColor: " << this->EdgeColor[0] << ", " << this->EdgeColor[1] << ", "
     << this->EdgeColor[2] << "\n";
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
  os << indent << "RayProjection:\n";
  this->RayProjection->PrintSelf(os, indent.GetNextIndent());
  os << indent << "RayLengths: "
     << (this->RayLengthsSet ? std::to_string(this->RayLengths.size()) + " set" : "none") << "\n";
  os << indent << "DepthBuffer: " << this->DepthBuffer.size() << " values\n";
  os << indent << "SampleGrid: " << this->GridSize[0] << " x " << this->GridSize[1] << " rays over "
     << this->ViewportSize[0] << " x " << this->ViewportSize[1] << " pixels, origin "
     << this->GridOrigin << ", step " << this->GridStep << "\n";
  os << indent << "RenderTimes:";
  for (const RenderTime& entry : this->RenderTimes)
  {
    os << " " << entry.Seconds << " s";
  }
  os << (this->RenderTimes.empty() ? " none\n" : "\n");
  os << indent << "Pixels: " << this->Pixels->GetNumberOfValues() << " values\n";
  os << indent << "ForwardedScalars: association " << this->ForwardedAssociation << ", attribute "
     << this->ForwardedAttribute << ", array '" << this->ForwardedArray << "'\n";
  os << indent << "WarningsGiven: 0x" << std::hex << this->WarningsGiven << std::dec << "\n";
  os << indent << "LastError: '" << this->LastError << "' (input, mapper, property MTimes "
     << this->LastErrorKey[0] << ", " << this->LastErrorKey[1] << ", " << this->LastErrorKey[2]
     << "; at this render " << this->RenderKey[0] << ", " << this->RenderKey[1] << ", "
     << this->RenderKey[2] << ")\n";
}

#undef CQ_MAPPER_ERROR
