// The remesh's skinning (JOINTS_0 / WEIGHTS_0) carried onto the output vertices.
//
// Every output vertex lies on the remesh's own surface: its vertices where they are kept, and
// the points the seam cut and the refinement add on its edges and inside its triangles. So each
// takes the blend of its remesh triangle's corners at its closest point, weighted by the
// barycentrics: the weights per joint summed over the three corners, the four largest kept (ties
// to the lower joint) and scaled to sum to 1. A vertex at a remesh vertex keeps that vertex's
// influences exactly, in their order. Unused slots (weight 0) name joint 0.
#include <algorithm>
#include <array>
#include <utility>

#include "skinning.h"

#include "uvpreserve/surface_index.h"

namespace uvp {
namespace detail {

namespace {

void blendInfluences(const MeshPrimitive& remesh, const SurfaceHit& hit, glm::u16vec4& joints, glm::vec4& weights) {
  const uint32_t* corner = &remesh.indices[3 * size_t(hit.triangle)];
  for (int k = 0; k < 3; ++k)
    if (hit.barycentric[k] >= 1.0 - 1e-9) {  // at a remesh vertex
      joints = remesh.joints[corner[k]];
      weights = remesh.weights[corner[k]];
      for (int j = 0; j < 4; ++j)
        if (weights[j] == 0.0f) joints[j] = 0;  // an unused slot names joint 0 (glTF asks for it)
      return;
    }
  std::array<std::pair<uint16_t, double>, 12> sum{};
  size_t used = 0;
  for (int k = 0; k < 3; ++k) {
    const double b = std::max(0.0, hit.barycentric[k]);
    for (int j = 0; j < 4; ++j) {
      const double w = b * double(remesh.weights[corner[k]][j]);
      if (w <= 0.0) continue;
      const uint16_t id = remesh.joints[corner[k]][j];
      size_t i = 0;
      while (i < used && sum[i].first != id) ++i;
      if (i == used) sum[used++] = {id, 0.0};
      sum[i].second += w;
    }
  }
  std::sort(sum.begin(), sum.begin() + long(used), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first < b.first;
  });
  used = std::min<size_t>(used, 4);
  double total = 0.0;
  for (size_t i = 0; i < used; ++i) total += sum[i].second;
  joints = glm::u16vec4(0);
  weights = glm::vec4(0.0f);
  if (total <= 0.0) {  // no weight at all around it (a broken input): bound to the first joint
    weights[0] = 1.0f;
    return;
  }
  for (size_t i = 0; i < used; ++i) {
    weights[int(i)] = float(sum[i].second / total);
    if (weights[int(i)] > 0.0f) joints[int(i)] = sum[i].first;  // (a weight too small for a float names joint 0)
  }
}

}  // namespace

void carrySkinning(const MeshPrimitive& remesh, std::vector<OutputPrimitive>& outputs, size_t first) {
  if (remesh.skin < 0 || remesh.joints.size() != remesh.positions.size() ||
      remesh.weights.size() != remesh.positions.size() || remesh.indices.empty() || first >= outputs.size())
    return;
  const SurfaceIndex index(remesh.positions, remesh.indices);
  for (size_t o = first; o < outputs.size(); ++o) {
    OutputPrimitive& p = outputs[o];
    p.skin = remesh.skin;
    p.joints.resize(p.positions.size());
    p.weights.resize(p.positions.size());
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const SurfaceHit hit = index.closest(glm::dvec3(p.positions[v]));
      if (hit.triangle == UINT32_MAX) {
        p.joints[v] = glm::u16vec4(0);
        p.weights[v] = glm::vec4(1, 0, 0, 0);
        continue;
      }
      blendInfluences(remesh, hit, p.joints[v], p.weights[v]);
    }
  }
}

}  // namespace detail
}  // namespace uvp
