// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticDistributed.h"

#include "vtkAlgorithm.h"
#include "vtkCommand.h"
#include "vtkCommunicator.h"
#include "vtkInformation.h"
#include "vtkMultiProcessController.h"
#include "vtkPoints.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include "cqMesh.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <numeric>

namespace vtkCurvedQuadraticDistributed
{

vtkMultiProcessController* Active(vtkMultiProcessController* controller)
{
  return controller && controller->GetNumberOfProcesses() > 1 ? controller : nullptr;
}

//------------------------------------------------------------------------------
struct ErrorCaptureCommand : public vtkCommand
{
  static ErrorCaptureCommand* New() { return new ErrorCaptureCommand; }
  ErrorCapture* Owner = nullptr;
  void Execute(vtkObject*, unsigned long, void* data) override
  {
    // VTK's text: "ERROR: In <file>, line <n>\n<class> (<address>): <message>\n\n".
    std::string text = data ? static_cast<const char*>(data) : "";
    const size_t line = text.find('\n');
    if (line != std::string::npos)
    {
      const size_t colon = text.find("): ", line);
      text = colon != std::string::npos ? text.substr(colon + 3) : text.substr(line + 1);
    }
    while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
    {
      text.pop_back();
    }
    if (this->Owner && this->Owner->Message.empty())
    {
      this->Owner->Message = text.empty() ? "(an error without a message)" : text;
    }
    this->SetAbortFlag(1); // the other observers hear the agreed message instead
  }
};

ErrorCapture::ErrorCapture(vtkAlgorithm* alg)
  : Algorithm(alg)
{
  vtkNew<ErrorCaptureCommand> command;
  command->Owner = this;
  this->Tag = alg->AddObserver(vtkCommand::ErrorEvent, command, 1e30f);
}

ErrorCapture::~ErrorCapture()
{
  this->Release();
}

void ErrorCapture::Release()
{
  if (this->Tag)
  {
    this->Algorithm->RemoveObserver(this->Tag);
    this->Tag = 0;
  }
}

//------------------------------------------------------------------------------
void RequestPiece(vtkMultiProcessController* controller, vtkInformation* inInfo)
{
  vtkMultiProcessController* c = Active(controller);
  if (!c || !inInfo)
  {
    return;
  }
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER(), c->GetLocalProcessId());
  inInfo->Set(
    vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES(), c->GetNumberOfProcesses());
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_GHOST_LEVELS(), 0);
}

//------------------------------------------------------------------------------
Status Agree(vtkMultiProcessController* controller, Status local, const std::string& message,
  std::string& error)
{
  const int n = controller->GetNumberOfProcesses();
  const int rank = controller->GetLocalProcessId();
  // The worst status, and the lowest rank that failed (n: none).
  int mine[2] = { static_cast<int>(local), local == FAILED ? rank : n };
  int worst[2] = { 0, n };
  controller->AllReduce(mine, worst, 1, vtkCommunicator::MAX_OP);
  controller->AllReduce(mine + 1, worst + 1, 1, vtkCommunicator::MIN_OP);
  if (worst[0] != FAILED)
  {
    return static_cast<Status>(worst[0]);
  }
  std::string text = message;
  Broadcast(controller, text, worst[1]);
  error = "rank " + std::to_string(worst[1]) + " of " + std::to_string(n) + ": " + text;
  return FAILED;
}

//------------------------------------------------------------------------------
Agreement::Agreement(vtkAlgorithm* alg, vtkMultiProcessController* controller)
  : Algorithm(alg)
  , Controller(controller)
  , Capture(alg)
{
}

Status Agreement::operator()(Status local)
{
  std::string error;
  const Status s = Agree(this->Controller, local, this->Capture.First(), error);
  if (s == FAILED)
  {
    this->Fail(error);
  }
  return s;
}

void Agreement::Fail(const std::string& message)
{
  this->Capture.Release();
  vtkErrorWithObjectMacro(this->Algorithm, << message);
}

//------------------------------------------------------------------------------
bool ReduceBounds(vtkMultiProcessController* controller, double bounds[6], bool have)
{
  double lo[3], hi[3], glo[3], ghi[3];
  for (int i = 0; i < 3; ++i)
  {
    // Maxima of -min and max: one reduction for both.
    lo[i] = have ? -bounds[2 * i] : -1e300;
    hi[i] = have ? bounds[2 * i + 1] : -1e300;
  }
  double send[6] = { lo[0], lo[1], lo[2], hi[0], hi[1], hi[2] }, recv[6];
  controller->AllReduce(send, recv, 6, vtkCommunicator::MAX_OP);
  std::copy(recv, recv + 3, glo);
  std::copy(recv + 3, recv + 6, ghi);
  if (!(ghi[0] > -1e300))
  {
    return false;
  }
  for (int i = 0; i < 3; ++i)
  {
    bounds[2 * i] = -glo[i];
    bounds[2 * i + 1] = ghi[i];
  }
  return true;
}

bool ReduceRange(vtkMultiProcessController* controller, double range[2], bool have)
{
  double send[2] = { have ? -range[0] : -1e300, have ? range[1] : -1e300 }, recv[2];
  controller->AllReduce(send, recv, 2, vtkCommunicator::MAX_OP);
  if (!(recv[1] > -1e300))
  {
    return false;
  }
  range[0] = -recv[0];
  range[1] = recv[1];
  return true;
}

void SumCounts(vtkMultiProcessController* controller, const int64_t* local, int64_t* sums, int n)
{
  std::vector<long long> a(local, local + n), b(static_cast<size_t>(n));
  controller->AllReduce(a.data(), b.data(), n, vtkCommunicator::SUM_OP);
  std::copy(b.begin(), b.end(), sums);
}

//------------------------------------------------------------------------------
int64_t Gather(vtkMultiProcessController* controller, const std::vector<char>& local,
  std::vector<std::vector<char>>& all, int root)
{
  const int n = controller->GetNumberOfProcesses();
  const int rank = controller->GetLocalProcessId();
  vtkIdType size = static_cast<vtkIdType>(local.size());
  std::vector<vtkIdType> sizes(static_cast<size_t>(n), 0);
  controller->Gather(&size, sizes.data(), 1, root);
  all.clear();
  std::vector<vtkIdType> offsets(static_cast<size_t>(n), 0);
  std::vector<char> buffer;
  if (rank == root)
  {
    vtkIdType total = 0;
    for (int r = 0; r < n; ++r)
    {
      offsets[r] = total;
      total += sizes[r];
    }
    buffer.resize(static_cast<size_t>(std::max<vtkIdType>(total, 1)));
  }
  // GatherV wants a buffer even when this process sends nothing.
  const char empty = 0;
  controller->GatherV(
    local.empty() ? &empty : local.data(), buffer.data(), size, sizes.data(), offsets.data(), root);
  if (rank == root)
  {
    all.resize(static_cast<size_t>(n));
    for (int r = 0; r < n; ++r)
    {
      all[r].assign(buffer.begin() + offsets[r], buffer.begin() + offsets[r] + sizes[r]);
    }
  }
  return rank == root ? 0 : size;
}

int64_t Exchange(vtkMultiProcessController* controller, const std::vector<std::vector<char>>& send,
  std::vector<std::vector<char>>& recv)
{
  const int n = controller->GetNumberOfProcesses();
  const int rank = controller->GetLocalProcessId();
  int64_t sent = 0;
  recv.assign(static_cast<size_t>(n), std::vector<char>());
  for (int dest = 0; dest < n; ++dest)
  {
    std::vector<std::vector<char>> all;
    sent += Gather(controller, send[dest], all, dest);
    if (dest == rank)
    {
      recv = std::move(all);
    }
  }
  return sent;
}

void Broadcast(vtkMultiProcessController* controller, std::string& text, int root)
{
  vtkIdType size = static_cast<vtkIdType>(text.size());
  controller->Broadcast(&size, 1, root);
  std::vector<char> buffer(text.begin(), text.end());
  buffer.resize(static_cast<size_t>(size) + 1, 0);
  controller->Broadcast(buffer.data(), size + 1, root);
  text.assign(buffer.data(), static_cast<size_t>(size));
}

//------------------------------------------------------------------------------
namespace
{
using FaceKey = std::array<double, 9>; // the corners, sorted

struct KeyedFace
{
  FaceKey Key;
  int64_t Face;
  int Rank;
};

uint64_t Hash(const FaceKey& k)
{
  uint64_t h = 1469598103934665603ull; // FNV-1a over the bits
  for (double v : k)
  {
    uint64_t bits;
    v = v == 0 ? 0.0 : v; // -0 and 0 are one point
    std::memcpy(&bits, &v, sizeof(bits));
    for (int b = 0; b < 8; ++b)
    {
      h = (h ^ ((bits >> (8 * b)) & 0xffu)) * 1099511628211ull;
    }
  }
  return h;
}
}

std::vector<uint8_t> SharedBoundaryFaces(
  vtkMultiProcessController* controller, const cq::Mesh* mesh, vtkPoints* points)
{
  const int n = controller->GetNumberOfProcesses();
  const int64_t nf = mesh ? mesh->NumFaces() : 0;
  constexpr size_t kRecord = sizeof(FaceKey) + sizeof(int64_t);
  std::vector<std::vector<char>> send(static_cast<size_t>(n));
  for (int64_t f = 0; f < nf; ++f)
  {
    if (mesh->FaceOther[f].Element >= 0)
    {
      continue;
    }
    const cq::FaceSide& o = mesh->FaceOwner[f];
    std::array<std::array<double, 3>, 3> c;
    for (int k = 0; k < 3; ++k)
    {
      const int64_t id =
        mesh->NodeIds[10 * static_cast<int64_t>(o.Element) + cq::kTetFace[o.LocalFace][k]];
      points->GetPoint(id, c[k].data());
      for (double& v : c[k])
      {
        v = v == 0 ? 0.0 : v;
      }
    }
    std::sort(c.begin(), c.end());
    FaceKey key;
    for (int k = 0; k < 3; ++k)
    {
      std::copy(c[k].begin(), c[k].end(), key.begin() + 3 * k);
    }
    std::vector<char>& b = send[Hash(key) % static_cast<uint64_t>(n)];
    const size_t at = b.size();
    b.resize(at + kRecord);
    std::memcpy(b.data() + at, key.data(), sizeof(FaceKey));
    std::memcpy(b.data() + at + sizeof(FaceKey), &f, sizeof(int64_t));
  }
  std::vector<std::vector<char>> recv;
  Exchange(controller, send, recv);

  // Here: the keys this process owns, from every process; a key from two
  // processes is a face between their pieces.
  std::vector<KeyedFace> keys;
  for (int r = 0; r < n; ++r)
  {
    for (size_t at = 0; at + kRecord <= recv[r].size(); at += kRecord)
    {
      KeyedFace k;
      std::memcpy(k.Key.data(), recv[r].data() + at, sizeof(FaceKey));
      std::memcpy(&k.Face, recv[r].data() + at + sizeof(FaceKey), sizeof(int64_t));
      k.Rank = r;
      keys.push_back(k);
    }
  }
  std::sort(keys.begin(), keys.end(),
    [](const KeyedFace& a, const KeyedFace& b)
    { return a.Key != b.Key ? a.Key < b.Key : a.Rank < b.Rank; });
  std::vector<std::vector<char>> reply(static_cast<size_t>(n));
  for (size_t i = 0; i < keys.size();)
  {
    size_t j = i + 1;
    while (j < keys.size() && keys[j].Key == keys[i].Key)
    {
      ++j;
    }
    if (keys[j - 1].Rank != keys[i].Rank)
    {
      for (size_t k = i; k < j; ++k)
      {
        std::vector<char>& b = reply[keys[k].Rank];
        const size_t at = b.size();
        b.resize(at + sizeof(int64_t));
        std::memcpy(b.data() + at, &keys[k].Face, sizeof(int64_t));
      }
    }
    i = j;
  }
  Exchange(controller, reply, recv);
  std::vector<uint8_t> shared(static_cast<size_t>(nf), 0);
  for (int r = 0; r < n; ++r)
  {
    for (size_t at = 0; at + sizeof(int64_t) <= recv[r].size(); at += sizeof(int64_t))
    {
      int64_t f;
      std::memcpy(&f, recv[r].data() + at, sizeof(int64_t));
      if (f >= 0 && f < nf)
      {
        shared[f] = 1;
      }
    }
  }
  return shared;
}

}
