// SPDX-License-Identifier: BSD-3-Clause
// Two quadratic tetrahedra sharing the face (1, 2, 3) of the unit tetrahedron,
// as the flat arrays the intake reads: corners (0,0,0), (1,0,0), (0,1,0),
// (0,0,1) and (0.7,0.7,0.7), then the 9 mid-edge nodes (shared where the edge
// is), in VTK_QUADRATIC_TETRA order. Used by TestRayTrace (straight, exact
// chords) and the kernel fuzzer (curved by moving the mid-edge nodes).
#ifndef cqTwoTets_h
#define cqTwoTets_h

#include "cqMesh.h"
#include "cqTypes.h"

#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <utility>
#include <vector>

namespace cqtest
{
inline const cq::Vec3 kTwoTetCorner[5] = { cq::Vec3(0, 0, 0), cq::Vec3(1, 0, 0), cq::Vec3(0, 1, 0),
  cq::Vec3(0, 0, 1), cq::Vec3(0.7, 0.7, 0.7) };
inline const int kTwoTetCorners[2][4] = { { 0, 1, 2, 3 }, { 1, 2, 3, 4 } };

struct TwoTetArrays
{
  std::vector<cq::Vec3> Nodes; ///< reference positions: 5 corners, then the 9 midpoints
  std::vector<double> Xyz;     ///< placed positions, 3 per node
  std::vector<int64_t> Conn;   ///< 2 x 10 node ids
  cq::CellKind Kinds[2] = { cq::CellKind::QuadraticTet, cq::CellKind::QuadraticTet };
  int64_t Offsets[3] = { 0, 10, 20 };

  /// The intake's view of the arrays (valid while this object lives).
  cq::MeshInput Input() const
  {
    cq::MeshInput in;
    in.Points = this->Xyz.data();
    in.NumPoints = static_cast<int64_t>(this->Nodes.size());
    in.CellKinds = this->Kinds;
    in.NumCells = 2;
    in.Offsets = this->Offsets;
    in.Connectivity = this->Conn.data();
    return in;
  }
};

/// place: reference position -> world position; midOffset: a reference-frame
/// displacement for each new mid-edge node (curves the shared edges alike).
inline TwoTetArrays MakeTwoTets(const std::function<cq::Vec3(const cq::Vec3&)>& place,
  const std::function<cq::Vec3()>& midOffset = nullptr)
{
  static const int kEdge[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };
  TwoTetArrays a;
  a.Nodes.assign(kTwoTetCorner, kTwoTetCorner + 5);
  std::map<std::pair<int, int>, int64_t> mid;
  for (const auto& c : kTwoTetCorners)
  {
    a.Conn.insert(a.Conn.end(), c, c + 4);
    for (const auto& e : kEdge)
    {
      const std::pair<int, int> key(std::min(c[e[0]], c[e[1]]), std::max(c[e[0]], c[e[1]]));
      auto it = mid.find(key);
      if (it == mid.end())
      {
        it = mid.emplace(key, static_cast<int64_t>(a.Nodes.size())).first;
        cq::Vec3 p = 0.5 * (kTwoTetCorner[key.first] + kTwoTetCorner[key.second]);
        if (midOffset)
        {
          p += midOffset();
        }
        a.Nodes.push_back(p);
      }
      a.Conn.push_back(it->second);
    }
  }
  for (const cq::Vec3& p : a.Nodes)
  {
    const cq::Vec3 q = place(p);
    a.Xyz.insert(a.Xyz.end(), { q.x, q.y, q.z });
  }
  return a;
}
} // namespace cqtest

#endif
