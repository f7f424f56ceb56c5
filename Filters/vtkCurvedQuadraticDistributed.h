// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticDistributed.h
 * @brief   What the filters do together over a vtkMultiProcessController:
 *          agree on failures, reduce bounds and ranges, exchange and gather
 *          byte buffers.
 *
 * Every function here is collective: all processes of the controller call it
 * in the same order, whatever their local state (a process whose input failed
 * still takes part, with its failure), so no process waits on one that left.
 */
#ifndef vtkCurvedQuadraticDistributed_h
#define vtkCurvedQuadraticDistributed_h

#include "CurvedQuadraticFiltersModule.h" // for export macro

#include "vtkType.h"

#include <cstdint>
#include <string>
#include <vector>

class vtkAlgorithm;
class vtkInformation;
class vtkMultiProcessController;
class vtkPoints;
namespace cq
{
struct Mesh;
}

namespace vtkCurvedQuadraticDistributed
{
/// `controller` when it has more than one process, else nullptr (one
/// process: the filters run as without a controller).
CURVEDQUADRATICFILTERS_EXPORT vtkMultiProcessController* Active(
  vtkMultiProcessController* controller);

/// Holds back the errors `alg` reports while it lives (an ErrorEvent
/// observer of the highest priority that stops the others), so that the
/// processes can agree on one message. The first is kept.
class CURVEDQUADRATICFILTERS_EXPORT ErrorCapture
{
public:
  explicit ErrorCapture(vtkAlgorithm* alg);
  ~ErrorCapture();
  /// The first error's text, without VTK's file, line and object prefix.
  const std::string& First() const { return this->Message; }
  /// Stops capturing (later errors reach the algorithm's observers or the
  /// output window again).
  void Release();
  /// Forgets the errors held (a failure that turned out not to be one).
  void Clear() { this->Message.clear(); }

private:
  ErrorCapture(const ErrorCapture&) = delete;
  void operator=(const ErrorCapture&) = delete;
  vtkAlgorithm* Algorithm;
  unsigned long Tag = 0;
  std::string Message;
  friend struct ErrorCaptureCommand;
};

/// What a process's local step came to.
enum Status : int
{
  OK = 0,
  ABORTED = 1, ///< AbortExecute (no message): every process returns an empty output
  FAILED = 2,  ///< an error: `message` says what
};

/// Asks the input of `inInfo` for this process's piece (its rank of N, no
/// ghost levels) when `controller` has more than one process: a reader
/// upstream (a .pvtu's) then reads this rank's pieces, not the whole mesh.
CURVEDQUADRATICFILTERS_EXPORT void RequestPiece(
  vtkMultiProcessController* controller, vtkInformation* inInfo);

/// The worst status over all processes. FAILED: `error` is
/// "rank R of N: <message of R>", R the lowest failing rank.
CURVEDQUADRATICFILTERS_EXPORT Status Agree(vtkMultiProcessController* controller, Status local,
  const std::string& message, std::string& error);

/// One distributed update's agreements: holds back the algorithm's errors
/// (an ErrorCapture) and at each step agrees on the worst status over the
/// processes; a failure is then reported once on the algorithm, the same
/// text on every process, naming the failing rank.
class CURVEDQUADRATICFILTERS_EXPORT Agreement
{
public:
  Agreement(vtkAlgorithm* alg, vtkMultiProcessController* controller);
  /// Agree (collective); FAILED has been reported when it returns.
  Status operator()(Status local);
  /// Reports `message` on the algorithm (each process, the same text).
  void Fail(const std::string& message);
  /// Lets later errors through (after the last step that can fail).
  void Release() { this->Capture.Release(); }
  /// Forgets the errors held (a failure that turned out not to be one).
  void Clear() { this->Capture.Clear(); }

private:
  vtkAlgorithm* Algorithm;
  vtkMultiProcessController* Controller;
  ErrorCapture Capture;
};

/// Union of VTK bounds (xmin, xmax, ...) over the processes with `have`;
/// false (bounds untouched) when none has any.
CURVEDQUADRATICFILTERS_EXPORT bool ReduceBounds(
  vtkMultiProcessController* controller, double bounds[6], bool have);

/// Union of ranges [lo, hi] over the processes with `have`; false when none has any.
CURVEDQUADRATICFILTERS_EXPORT bool ReduceRange(
  vtkMultiProcessController* controller, double range[2], bool have);

/// Sums of n counters over the processes, on every process.
CURVEDQUADRATICFILTERS_EXPORT void SumCounts(
  vtkMultiProcessController* controller, const int64_t* local, int64_t* sums, int n);

/// Direct send: send[r] goes to process r, recv[r] is what process r sent
/// here (one gather per destination: no ordering of sends and receives can
/// deadlock, and any size goes). Returns the bytes this process sent to
/// others.
CURVEDQUADRATICFILTERS_EXPORT int64_t Exchange(vtkMultiProcessController* controller,
  const std::vector<std::vector<char>>& send, std::vector<std::vector<char>>& recv);

/// Every process's `local` on process `root`, in rank order (elsewhere
/// `all` is left empty). Returns the bytes this process sent.
CURVEDQUADRATICFILTERS_EXPORT int64_t Gather(vtkMultiProcessController* controller,
  const std::vector<char>& local, std::vector<std::vector<char>>& all, int root);

/// The faces on the boundary of this process's piece that another process's
/// piece has too (the same three corner points, compared exactly): one flag
/// per face of `mesh`, whose node ids index `points` (the input's). Keys go
/// to an owner process by hash and the matches come back: two exchanges of
/// about 80 bytes per boundary face. `mesh` null: a process without cells.
CURVEDQUADRATICFILTERS_EXPORT std::vector<uint8_t> SharedBoundaryFaces(
  vtkMultiProcessController* controller, const cq::Mesh* mesh, vtkPoints* points);

/// `text` of process `root` on every process.
CURVEDQUADRATICFILTERS_EXPORT void Broadcast(
  vtkMultiProcessController* controller, std::string& text, int root);
}

#endif
