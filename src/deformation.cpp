// Skinning (JOINTS_0 / WEIGHTS_0) carried onto the output vertices, from the remesh or the
// original, and the remesh's morph targets.
//
// From the remesh: every output vertex lies on the remesh's own surface (its vertices where
// they are kept, and the points the seam cut and the refinement add on its edges and inside its
// triangles). From the original: the output lies near it, as it does for the UVs. Either way a
// vertex takes the blend of the source triangle's corners at its closest point, weighted by the
// barycentrics (on the remesh, a tie between triangles at a hard edge to the one whose normal
// agrees with the vertex's): the weights per joint summed over the three corners, the eight largest kept (ties
// to the lower joint; JOINTS_1 / WEIGHTS_1 hold the last four, written only where some vertex
// has more than four) and scaled to sum to 1. A vertex at a source vertex keeps that vertex's
// influences exactly, in their order. Unused slots (weight 0) name joint 0. Morph target
// displacements blend linearly at the same closest points, on the remesh or on the original (a
// remesh without targets over parts of one original node that has them).
#include <algorithm>
#include <array>
#include <map>
#include <set>
#include <utility>

#include "deformation.h"

#include "uvpreserve/surface_index.h"

namespace uvp {
namespace detail {

namespace {

// Triangles' corners with one JOINTS_0 / WEIGHTS_0 per vertex, and JOINTS_1 / WEIGHTS_1 or
// none (views of a primitive's arrays).
struct Influences {
  const std::vector<uint32_t>& indices;
  const std::vector<glm::u16vec4>& joints;
  const std::vector<glm::vec4>& weights;
  const std::vector<glm::u16vec4>& joints1;
  const std::vector<glm::vec4>& weights1;
  bool second() const { return joints1.size() == joints.size() && weights1.size() == weights.size(); }
};

// Up to 8 influences of one vertex: slots 0-3 are set 0, 4-7 set 1.
struct Eight {
  std::array<uint16_t, 8> joint{};
  std::array<float, 8> weight{};
};

// Per output primitive from `first` on, each vertex's closest point on the triangles.
using Hits = std::vector<std::vector<SurfaceHit>>;
// With `normals` (one per source vertex; empty for none), a vertex with a normal of its own that
// lies as near to several triangles (at a source vertex or on an edge, where a hard edge's faces
// each have their own copy of the corner: a cube's, whose morph targets move each face's normals
// their own way) takes the one whose normal there agrees with its own best; the lowest index when
// they agree alike (a smooth surface: the plain closest point's).
Hits closestHits(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                 const std::vector<OutputPrimitive>& outputs, size_t first, const std::vector<glm::vec3>& normals = {}) {
  const SurfaceIndex index(positions, indices);
  const bool withNormals = !normals.empty() && normals.size() == positions.size();
  // Ties: within a millionth of the size (the seam cut's and refinement's points on an edge are
  // interpolated in floats).
  const double tie = 1e-6 * glm::length(index.boundsMax() - index.boundsMin());
  Hits hits;
  for (size_t o = first; o < outputs.size(); ++o) {
    hits.emplace_back();
    const OutputPrimitive& p = outputs[o];
    const bool ownNormals = withNormals && p.normals.size() == p.positions.size();
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const glm::dvec3 x(p.positions[v]);
      SurfaceHit best = index.closest(x);
      if (ownNormals && best.valid()) {
        const glm::dvec3 own(p.normals[v]);
        auto agreement = [&](const SurfaceHit& h) {
          const uint32_t* c = &indices[3 * size_t(h.triangle)];
          const glm::dvec3 n = glm::dvec3(normals[c[0]]) * h.barycentric.x + glm::dvec3(normals[c[1]]) * h.barycentric.y +
                               glm::dvec3(normals[c[2]]) * h.barycentric.z;
          const double len = glm::length(n);
          return len > 0.0 ? glm::dot(n, own) / len : -2.0;
        };
        double bestAgreement = agreement(best);
        index.forEachWithin(x, std::sqrt(best.distanceSquared) + tie, [&](const SurfaceHit& h) {
          const double a = agreement(h);
          if (a > bestAgreement + 1e-9 || (std::abs(a - bestAgreement) <= 1e-9 && h.triangle < best.triangle))
            best = h, bestAgreement = a;
        });
      }
      hits.back().push_back(best);
    }
  }
  return hits;
}

Eight blendInfluences(const Influences& source, const SurfaceHit& hit) {
  Eight out;
  const uint32_t* corner = &source.indices[3 * size_t(hit.triangle)];
  const bool second = source.second();
  auto influence = [&](uint32_t vertex, int slot, uint16_t& joint, float& weight) {
    joint = slot < 4 ? source.joints[vertex][slot] : second ? source.joints1[vertex][slot - 4] : 0;
    weight = slot < 4 ? source.weights[vertex][slot] : second ? source.weights1[vertex][slot - 4] : 0.0f;
  };
  for (int k = 0; k < 3; ++k)
    if (hit.barycentric[k] >= 1.0 - 1e-9) {  // at a source vertex
      for (int j = 0; j < 8; ++j) {
        influence(corner[k], j, out.joint[size_t(j)], out.weight[size_t(j)]);
        if (out.weight[size_t(j)] == 0.0f) out.joint[size_t(j)] = 0;  // an unused slot names joint 0 (glTF asks for it)
      }
      return out;
    }
  std::array<std::pair<uint16_t, double>, 24> sum{};
  size_t used = 0;
  for (int k = 0; k < 3; ++k) {
    const double b = std::max(0.0, hit.barycentric[k]);
    for (int j = 0; j < 8; ++j) {
      uint16_t id = 0;
      float weight = 0.0f;
      influence(corner[k], j, id, weight);
      const double w = b * double(weight);
      if (w <= 0.0) continue;
      size_t i = 0;
      while (i < used && sum[i].first != id) ++i;
      if (i == used) sum[used++] = {id, 0.0};
      sum[i].second += w;
    }
  }
  std::sort(sum.begin(), sum.begin() + long(used), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first < b.first;
  });
  used = std::min<size_t>(used, 8);
  double total = 0.0;
  for (size_t i = 0; i < used; ++i) total += sum[i].second;
  if (total <= 0.0) {  // no weight at all around it (a broken input): bound to the first joint
    out.weight[0] = 1.0f;
    return out;
  }
  for (size_t i = 0; i < used; ++i) {
    out.weight[i] = float(sum[i].second / total);
    if (out.weight[i] > 0.0f) out.joint[i] = sum[i].first;  // (a weight too small for a float names joint 0)
  }
  return out;
}

void carryInfluences(const Influences& source, const Hits& hits, int skin, bool fromOriginal,
                     std::vector<OutputPrimitive>& outputs, size_t first) {
  for (size_t o = first; o < outputs.size(); ++o) {
    OutputPrimitive& p = outputs[o];
    p.skin = skin;
    p.skinFromOriginal = fromOriginal;
    p.joints.assign(p.positions.size(), glm::u16vec4(0));
    p.weights.assign(p.positions.size(), glm::vec4(1, 0, 0, 0));
    p.joints1.assign(p.positions.size(), glm::u16vec4(0));
    p.weights1.assign(p.positions.size(), glm::vec4(0.0f));
    bool beyondFour = false;
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const SurfaceHit& hit = hits[o - first][v];
      if (hit.triangle == UINT32_MAX) continue;
      const Eight e = blendInfluences(source, hit);
      for (int k = 0; k < 4; ++k) {
        p.joints[v][k] = e.joint[size_t(k)];
        p.weights[v][k] = e.weight[size_t(k)];
        p.joints1[v][k] = e.joint[size_t(k) + 4];
        p.weights1[v][k] = e.weight[size_t(k) + 4];
        beyondFour = beyondFour || e.weight[size_t(k) + 4] != 0.0f;
      }
    }
    if (!beyondFour) {  // (JOINTS_1 / WEIGHTS_1 only where some vertex needs them)
      p.joints1.clear();
      p.weights1.clear();
    }
  }
}

// Morph targets: vertices and triangles with displacements (views, as Influences).
struct Displacements {
  const std::vector<uint32_t>& indices;
  const std::vector<std::vector<glm::vec3>>& positions;
  const std::vector<std::vector<glm::vec3>>& normals;
};

void carryMorphs(const Displacements& source, const Hits& hits, int fromOriginalNode, std::vector<OutputPrimitive>& outputs,
                 size_t first) {
  for (size_t o = first; o < outputs.size(); ++o) {
    OutputPrimitive& p = outputs[o];
    const size_t n = p.positions.size();
    p.morphFromOriginalNode = fromOriginalNode;
    p.morphPositions.assign(source.positions.size(), std::vector<glm::vec3>(n, glm::vec3(0.0f)));
    p.morphNormals.assign(source.normals.size(), std::vector<glm::vec3>(n, glm::vec3(0.0f)));
    for (size_t v = 0; v < n; ++v) {
      const SurfaceHit& hit = hits[o - first][v];
      if (hit.triangle == UINT32_MAX) continue;
      const uint32_t* c = &source.indices[3 * size_t(hit.triangle)];
      auto blend = [&](const std::vector<glm::vec3>& d) {
        return glm::vec3(glm::dvec3(d[c[0]]) * hit.barycentric.x + glm::dvec3(d[c[1]]) * hit.barycentric.y +
                         glm::dvec3(d[c[2]]) * hit.barycentric.z);
      };
      for (size_t t = 0; t < source.positions.size(); ++t) p.morphPositions[t][v] = blend(source.positions[t]);
      for (size_t t = 0; t < source.normals.size(); ++t) p.morphNormals[t][v] = blend(source.normals[t]);
    }
  }
}

bool morphed(const MeshPrimitive& p) {
  if (p.morphPositions.empty() || p.indices.empty()) return false;
  for (const auto& d : p.morphPositions)
    if (d.size() != p.positions.size()) return false;
  for (const auto& d : p.morphNormals)
    if (d.size() != p.positions.size()) return false;
  return true;
}

bool skinned(const MeshPrimitive& p) {
  return p.skin >= 0 && p.joints.size() == p.positions.size() && p.weights.size() == p.positions.size() &&
         !p.indices.empty();
}

}  // namespace

void carryDeformation(const MeshPrimitive& remesh, const LoadedScene& original, const std::vector<size_t>& paired,
                      std::vector<OutputPrimitive>& outputs, size_t first, std::vector<std::string>& warnings) {
  if (first >= outputs.size()) return;
  // The remesh's own skinning and morph targets share one closest-point pass over it.
  const bool ownMorphs = morphed(remesh), ownSkin = skinned(remesh);
  if (ownSkin || ownMorphs) {
    const Hits hits = closestHits(remesh.positions, remesh.indices, outputs, first, remesh.normals);
    if (ownMorphs) carryMorphs({remesh.indices, remesh.morphPositions, remesh.morphNormals}, hits, -1, outputs, first);
    if (ownSkin)
      carryInfluences({remesh.indices, remesh.joints, remesh.weights, remesh.joints1, remesh.weights1}, hits, remesh.skin,
                      false, outputs, first);
  }
  if (paired.empty() || (ownSkin && ownMorphs)) return;
  // What the remesh lacks comes from the original parts it lies on, when they agree on it.
  const MeshPrimitive& lead = original.primitives[paired[0]];
  bool wantSkin = false, wantMorphs = false;
  if (!ownSkin) {
    size_t withSkin = 0;
    for (size_t oi : paired) withSkin += skinned(original.primitives[oi]);
    bool one = withSkin == paired.size();
    for (size_t oi : paired) {
      const MeshPrimitive& o = original.primitives[oi];
      one = one && o.skin == lead.skin && o.worldFromLocal == lead.worldFromLocal;
    }
    if (withSkin > 0 && !one)
      warnings.push_back(original.path + ": the primitives the remesh's " + remesh.label() +
                         " lies on are not all skinned with one skin under one node transform; their skinning is not carried to it");
    wantSkin = withSkin > 0 && one;
  }
  if (!ownMorphs) {
    // Morph targets are indexed per mesh: the parts must be one node's, each with the same
    // targets (glTF gives every primitive of a mesh the same count).
    size_t withMorphs = 0;
    bool one = true;
    for (size_t oi : paired) {
      const MeshPrimitive& o = original.primitives[oi];
      withMorphs += morphed(o);
      one = one && o.node == lead.node && o.morphPositions.size() == lead.morphPositions.size() &&
            o.morphNormals.size() == lead.morphNormals.size();
    }
    one = one && withMorphs == paired.size();
    if (withMorphs > 0 && !one)
      warnings.push_back(original.path + ": the primitives the remesh's " + remesh.label() +
                         " lies on are not all one node's with the same morph targets; their morph targets are not carried to it");
    wantMorphs = withMorphs > 0 && one;
  }
  if (!wantSkin && !wantMorphs) return;
  // The paired originals as one set of triangles (one primitive: its own arrays).
  const bool single = paired.size() == 1;
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  std::vector<glm::u16vec4> joints, joints1;
  std::vector<glm::vec4> weights, weights1;
  std::vector<std::vector<glm::vec3>> morphPositions(wantMorphs ? lead.morphPositions.size() : 0),
      morphNormals(wantMorphs ? lead.morphNormals.size() : 0);
  if (!single)
    for (size_t oi : paired) {
      const MeshPrimitive& o = original.primitives[oi];
      const uint32_t base = uint32_t(positions.size());
      positions.insert(positions.end(), o.positions.begin(), o.positions.end());
      for (uint32_t i : o.indices) indices.push_back(base + i);
      if (wantSkin) {
        joints.insert(joints.end(), o.joints.begin(), o.joints.end());
        weights.insert(weights.end(), o.weights.begin(), o.weights.end());
        if (o.joints1.size() == o.joints.size() && o.weights1.size() == o.weights.size()) {
          joints1.insert(joints1.end(), o.joints1.begin(), o.joints1.end());
          weights1.insert(weights1.end(), o.weights1.begin(), o.weights1.end());
        } else {  // (four influences at most: an empty second set)
          joints1.insert(joints1.end(), o.joints.size(), glm::u16vec4(0));
          weights1.insert(weights1.end(), o.weights.size(), glm::vec4(0.0f));
        }
      }
      for (size_t t = 0; t < morphPositions.size(); ++t)
        morphPositions[t].insert(morphPositions[t].end(), o.morphPositions[t].begin(), o.morphPositions[t].end());
      for (size_t t = 0; t < morphNormals.size(); ++t)
        morphNormals[t].insert(morphNormals[t].end(), o.morphNormals[t].begin(), o.morphNormals[t].end());
    }
  const std::vector<uint32_t>& triangles = single ? lead.indices : indices;
  const Hits hits = closestHits(single ? lead.positions : positions, triangles, outputs, first);
  if (wantMorphs)
    carryMorphs({triangles, single ? lead.morphPositions : morphPositions, single ? lead.morphNormals : morphNormals}, hits,
                lead.node, outputs, first);
  if (wantSkin) {
    carryInfluences({triangles, single ? lead.joints : joints, single ? lead.weights : weights, single ? lead.joints1 : joints1,
                     single ? lead.weights1 : weights1},
                    hits, lead.skin, true, outputs, first);
    // The skin's bind space is the original mesh's: the outputs' positions are written there (a
    // renderer ignores a skinned node's own transform).
    for (size_t o = first; o < outputs.size(); ++o) outputs[o].worldFromLocal = lead.worldFromLocal;
  }
}

void agreeOnMorphTargets(std::vector<OutputPrimitive>& outputs, const std::string& remeshPath,
                         std::vector<std::string>& warnings) {
  std::map<int, std::pair<int, size_t>> first;  // remesh node -> (source, target count) of its first morphed output
  std::set<int> warned;
  for (OutputPrimitive& p : outputs) {
    if (p.morphPositions.empty()) continue;
    const auto key = std::make_pair(p.morphFromOriginalNode, p.morphPositions.size());
    const auto [it, fresh] = first.emplace(p.remeshNode, key);
    if (fresh || it->second == key) continue;
    p.morphPositions.clear();
    p.morphNormals.clear();
    p.morphFromOriginalNode = -1;
    if (warned.insert(p.remeshNode).second)
      warnings.push_back(remeshPath + ": node " + std::to_string(p.remeshNode) +
                         ": its primitives have, or lie on parts with, different morph targets; only the first's are carried "
                         "(one mesh has one set)");
  }
}

}  // namespace detail
}  // namespace uvp
