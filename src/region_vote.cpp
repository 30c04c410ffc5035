// Region vote (--seams cut, after refinement): an output triangle takes the UVs of one region of
// the original (the region its corners' UVs come from). Seam cutting decides it from the faces
// met along the triangle's edges, refinement from the centre of each piece, and both pass over
// what they cannot follow: a seam that kinks inside a triangle between two crossings, a small
// island lying between the probes, a layer (a decal, a double-sided copy) lying a hair from
// another one with other UVs, where refinement does not split (refine.cpp: such probes do not
// drive the partition). So some triangles end up wholly or mostly over another region than their
// own, and their texture is a whole chart away from the right one. Each triangle's sample points
// (the fit's, kTriangleSamples) say where its area lies; when most of them lie closest to one
// other region, the triangle is moved there: its corners become copies whose UVs follow that
// region's nearest face, extended over the corner as seam splitting does. Positions do not
// change; where a moved triangle meets its neighbours, the UV map has a seam (as along any cut).
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "uvpreserve/closest_point.h"
#include "transfer_internal.h"

namespace uvp {
namespace detail {

void voteRegions(const SeamContext& ctx, std::vector<uint32_t>& triangleRegion, TransferResult& out,
                 FitTargets& targets) {
  const size_t nt = out.indices.size() / 3;
  // (Further UV sets and colours are carried after the fit: none yet to copy.)
  if (nt == 0 || out.positions.size() >= (size_t(1) << 32) - 1 || !out.uvSets.empty() || !out.colors.empty()) return;
  sampleTargets(ctx, triangleRegion, out, targets);
  const auto& regionOf = ctx.regions.ofTriangle;

  // 1. Per triangle, the other region under a strict majority of its seven samples (UINT32_MAX:
  //    none; samples without a target, beyond the match bound, count against moving). Each
  //    triangle on its own: in parallel, the same for any thread count.
  std::vector<uint32_t> moveTo(nt, UINT32_MAX);
  parallelFor(nt, ctx.options.threads, [&](size_t t) {
    if (triangleRegion[t] == UINT32_MAX) return;
    const glm::vec2* row = targets.row(targets.rowOf[t]);
    uint32_t others[kTriangleSampleCount];
    int otherCount = 0;
    for (int s = 0; s < kTriangleSampleCount; ++s)
      if (std::isinf(row[s].x) && !std::isnan(row[s].y)) others[otherCount++] = uint32_t(row[s].y);
    if (2 * otherCount <= kTriangleSampleCount) return;
    for (int i = 1; i < otherCount; ++i)  // (seven at most: an insertion sort)
      for (int j = i; j > 0 && others[j - 1] > others[j]; --j) std::swap(others[j - 1], others[j]);
    for (int i = 0; i < otherCount;) {
      int j = i;
      while (j < otherCount && others[j] == others[i]) ++j;
      if (2 * (j - i) > kTriangleSampleCount) {
        moveTo[t] = others[i];
        return;
      }
      i = j;
    }
  });

  // 2. The corners to copy, each (vertex, region) once, in triangle order (so the copies' ids
  //    do not depend on the threads), and their faces in the new region, found in parallel.
  //    The region lies within the match bound of the samples that voted for it, and they lie
  //    on the triangle: a corner's nearest face in it is at most the triangle's longest edge
  //    plus the bound away, and the search reaches that far, no farther.
  std::unordered_map<uint64_t, uint32_t> copyOf;  // (vertex << 32 | region) -> index in `copies`
  struct Copy { uint32_t vertex, region; double reach; };
  std::vector<Copy> copies;
  for (size_t t = 0; t < nt; ++t) {
    if (moveTo[t] == UINT32_MAX) continue;
    const uint32_t* v = &out.indices[3 * t];
    double longest = 0;
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, glm::length(glm::dvec3(out.positions[v[(k + 1) % 3]]) - glm::dvec3(out.positions[v[k]])));
    for (int k = 0; k < 3; ++k) {
      const auto [it, fresh] = copyOf.emplace((uint64_t(v[k]) << 32) | moveTo[t], uint32_t(copies.size()));
      if (fresh) copies.push_back({v[k], moveTo[t], longest});
      else copies[it->second].reach = std::max(copies[it->second].reach, longest);
    }
  }
  if (copies.empty()) return;
  std::vector<Match> faceOf(copies.size());
  parallelFor(copies.size(), ctx.options.threads, [&](size_t i) {
    const Copy& c = copies[i];
    faceOf[i] = ctx.matcher.matchIf(glm::dvec3(out.positions[c.vertex]), [&](uint32_t tri) { return regionOf[tri] == c.region; },
                                    c.reach + ctx.matcher.maxDistance());
  });

  // 3. Move the triangles whose three corners all have a face in the new region; their copies
  //    are made as they are first used, so no copy is left unused.
  const SurfaceIndex& idx = ctx.index;
  std::vector<uint32_t> copyId(copies.size(), UINT32_MAX);
  const bool withNormals = out.normals.size() == out.positions.size();
  size_t added = 0;
  std::vector<uint32_t> movedTriangles;
  for (size_t t = 0; t < nt; ++t) {
    const uint32_t region = moveTo[t];
    if (region == UINT32_MAX) continue;
    uint32_t* v = &out.indices[3 * t];
    uint32_t slot[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      slot[k] = copyOf.at((uint64_t(v[k]) << 32) | region);
      ok = ok && faceOf[slot[k]].valid();
    }
    if (!ok) continue;
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = slot[k];
      if (copyId[i] == UINT32_MAX) {
        const uint32_t from = copies[i].vertex;
        const Match& m = faceOf[i];
        const glm::dvec3 p(out.positions[from]);
        // The face's affine map carried over the corner (the corner may lie outside the region).
        glm::dvec3 b = planeBarycentric(p, idx.corner(m.triangle, 0), idx.corner(m.triangle, 1), idx.corner(m.triangle, 2));
        if (!extendable(idx, m.triangle, b)) b = m.barycentric;
        copyId[i] = uint32_t(out.positions.size());
        out.positions.push_back(out.positions[from]);
        if (withNormals) out.normals.push_back(out.normals[from]);
        out.uvs.push_back(glm::vec2(interpolateUV(ctx.source, m.triangle, b)));
        out.sourceVertex.push_back(out.sourceVertex[from]);
        out.matchDistance.push_back(float(m.distance));
        ++added;
      }
      v[k] = copyId[i];
    }
    triangleRegion[t] = region;
    const uint32_t face = faceOf[slot[0]].triangle;
    out.group[t] = ctx.source.group.empty() ? 0 : ctx.source.group[face];
    movedTriangles.push_back(uint32_t(t));
  }
  // A corner whose triangles all moved is used no more: the output keeps only used vertices.
  std::vector<char> used(out.positions.size(), 0);
  for (uint32_t v : out.indices) used[v] = 1;
  const size_t unused = size_t(std::count(used.begin(), used.end(), 0));
  if (unused > 0) {
    std::vector<uint32_t> newId(used.size(), UINT32_MAX);
    size_t kept = 0;
    for (size_t v = 0; v < used.size(); ++v) {
      if (!used[v]) continue;
      newId[v] = uint32_t(kept);
      out.positions[kept] = out.positions[v];
      if (withNormals) out.normals[kept] = out.normals[v];
      out.uvs[kept] = out.uvs[v];
      out.sourceVertex[kept] = out.sourceVertex[v];
      out.matchDistance[kept] = out.matchDistance[v];
      ++kept;
    }
    for (uint32_t& v : out.indices) v = newId[v];
    out.positions.resize(kept);
    if (withNormals) out.normals.resize(kept);
    out.uvs.resize(kept);
    out.sourceVertex.resize(kept);
    out.matchDistance.resize(kept);
  }
  // (The copies replace what they no longer need; the count can only grow by what stays.)
  out.stats.verticesAddedBySeams = out.stats.verticesAddedBySeams + added >= unused
                                       ? out.stats.verticesAddedBySeams + added - unused
                                       : 0;
  out.stats.trianglesMovedByRegionVote += movedTriangles.size();
  // The moved triangles' rows spoke of their old region: found anew, in place.
  parallelFor(movedTriangles.size(), ctx.options.threads, [&](size_t i) {
    const uint32_t t = movedTriangles[i];
    findTargetRow(ctx, triangleRegion, out, t, targets.row(targets.rowOf[t]));
  });
}

}  // namespace detail
}  // namespace uvp
