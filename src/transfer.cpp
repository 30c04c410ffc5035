// The transfer entry point: validates the inputs, matches every target vertex on the original,
// then hands over to the chosen seam treatment and fit. Reads like the pipeline it runs.
#include "uvpreserve/transfer.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>

#include "transfer_internal.h"

namespace uvp {

namespace {

Status checkMesh(const char* what, size_t vertexCount, const std::vector<uint32_t>& indices) {
  if (indices.size() % 3 != 0)
    return Status::error(ErrorKind::InvalidInput, std::string(what) + ": index count is not a multiple of 3");
  for (uint32_t i : indices)
    if (i >= vertexCount)
      return Status::error(ErrorKind::InvalidInput, std::string(what) + ": index " + std::to_string(i) +
                                                        " out of range (" + std::to_string(vertexCount) + " vertices)");
  return Status::success();
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Unmatched vertices take the mean UV of matched neighbours, spreading inwards ring by ring, so
// a patch beyond maxDistance still gets a continuous (if approximate) UV.
size_t fillUnmatched(const TargetMesh& target, std::vector<detail::Match>& matches,
                     std::vector<glm::dvec2>& uvs, std::vector<bool>& known) {
  size_t unmatched = std::count(known.begin(), known.end(), false);
  if (unmatched == 0 || unmatched == known.size()) return unmatched;
  std::vector<std::vector<uint32_t>> adj(target.positions.size());
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      adj[target.indices[t + k]].push_back(target.indices[t + (k + 1) % 3]);
      adj[target.indices[t + (k + 1) % 3]].push_back(target.indices[t + k]);
    }
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<bool> next = known;
    for (size_t v = 0; v < known.size(); ++v) {
      if (known[v]) continue;
      glm::dvec2 sum(0.0);
      int n = 0;
      uint32_t donor = UINT32_MAX;
      for (uint32_t w : adj[v])
        if (known[w]) { sum += uvs[w]; ++n; donor = std::min(donor, w); }
      if (n == 0) continue;
      uvs[v] = sum / double(n);
      matches[v].triangle = matches[donor].triangle;  // for the material vote only
      matches[v].barycentric = glm::dvec3(1.0 / 3);
      next[v] = true;
      changed = true;
    }
    known.swap(next);
  }
  return unmatched;
}

// The source's further UV sets, vertex colours and tangents at each output vertex's closest point on the
// faces of its region (the region of the first triangle using it: the seam cut leaves a vertex in
// one region, and the regions are bounded by every set's seams, computeRegions), else of its
// group. So a vertex the cut made on one side of a seam takes the further sets of that side, not
// of whichever side's face lies closest (at the seam, both do). Without seam handling (Seams::Off,
// the paper's method) a triangle across a seam interpolates across it, in every set.
void carryAttributes(const SourceSurface& source, const SurfaceIndex& index, const detail::Matcher& matcher,
                     const std::vector<uint32_t>& triangleRegion, const std::vector<uint32_t>& regionOf,
                     TransferResult& result, int threads) {
  result.uvSets.assign(source.uvSets.size(), {});
  result.colors.clear();
  result.tangents.clear();
  if (source.uvSets.empty() && source.colors.empty() && source.tangents.empty()) return;
  const size_t nv = result.positions.size();
  std::vector<int> groupOfVertex(nv, -1);
  std::vector<uint32_t> regionOfVertex(nv, UINT32_MAX);
  for (size_t t = 0; t < result.indices.size() / 3; ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = result.indices[3 * t + size_t(k)];
      if (groupOfVertex[v] >= 0) continue;
      groupOfVertex[v] = t < result.group.size() ? result.group[t] : 0;
      if (t < triangleRegion.size()) regionOfVertex[v] = triangleRegion[t];
    }
  for (auto& set : result.uvSets) set.assign(nv, glm::vec2(0.0f));
  if (!source.colors.empty()) result.colors.assign(nv, glm::vec4(1.0f));
  if (!source.tangents.empty()) result.tangents.assign(nv, glm::vec4(1.0f, 0.0f, 0.0f, 1.0f));
  const bool withNormals = result.normals.size() == nv;
  // Faces this much farther than the closest are as close (the rounding of a point on an edge
  // both share).
  const double tieRadius = 1e-7 * glm::length(index.boundsMax() - index.boundsMin());
  detail::parallelFor(nv, threads, [&](size_t v) {
    const glm::dvec3 p(result.positions[v]);
    const int g = groupOfVertex[v];
    auto inGroup = [&](uint32_t tri) { return source.group.empty() ? g <= 0 : source.group[tri] == g; };
    const uint32_t region = regionOfVertex[v];
    // The faces a vertex may take its attributes from: its region's, else its group's.
    auto onItsSide = [&](uint32_t tri) { return region == UINT32_MAX ? inGroup(tri) : regionOf[tri] == region; };
    detail::Match m;
    if (region != UINT32_MAX) m = matcher.matchIf(p, onItsSide);
    if (!m.valid())
      m = source.group.empty() && g <= 0 ? matcher.match(p, withNormals ? glm::dvec3(result.normals[v]) : glm::dvec3(0.0))
                                         : matcher.matchIf(p, inGroup);
    uint32_t tri;
    glm::dvec3 bary;
    double distance;
    if (m.valid()) {
      tri = m.triangle, bary = m.barycentric, distance = m.distance;
    } else {
      // Beyond the matching's reach (an unmatched vertex): the group's nearest face all the same.
      SurfaceHit h = index.closestIf(p, inGroup);
      if (!h.valid()) h = index.closest(p);
      if (!h.valid()) return;
      tri = h.triangle, bary = h.barycentric, distance = std::sqrt(h.distanceSquared);
    }
    // Where several faces are as close (the vertex lies on a seam: the cut made a copy of it for
    // each side, all at one point), the one whose TEXCOORD_0 at the point is the vertex's own: the
    // side the vertex is on. (Only there: a face strictly closest stays.)
    if (result.uvs.size() == nv) {
      const glm::dvec2 own(result.uvs[v]);
      double best = glm::length(detail::interpolateUV(source, tri, bary) - own);
      index.forEachWithin(p, distance + tieRadius, [&](const SurfaceHit& h) {
        if (h.triangle == tri || !onItsSide(h.triangle)) return;
        const double d = glm::length(detail::interpolateUV(source, h.triangle, h.barycentric) - own);
        if (d < best || (d == best && h.triangle < tri)) best = d, tri = h.triangle, bary = h.barycentric;
      });
    }
    const uint32_t* c = &source.indices[3 * size_t(tri)];
    // The face's three values blended in double, stored back in the attribute's float type.
    auto blend = [&](const auto& values, auto& into) {
      using Wide = glm::vec<std::decay_t<decltype(values[0])>::length(), double>;
      into = std::decay_t<decltype(into)>(Wide(values[c[0]]) * bary.x + Wide(values[c[1]]) * bary.y + Wide(values[c[2]]) * bary.z);
    };
    for (size_t k = 0; k < source.uvSets.size(); ++k) blend(source.uvSets[k], result.uvSets[k][v]);
    if (!source.colors.empty()) blend(source.colors, result.colors[v]);
    if (!source.tangents.empty()) {
      blend(source.tangents, result.tangents[v]);
      result.tangents[v].w = result.tangents[v].w < 0.0f ? -1.0f : 1.0f;  // a handedness, not a blend
    }
  });
}

// Which way each connected part of the remesh faces against the original, read off the
// vertices' matches. A remesh exported inside out (its winding reversed, or its normals) turns
// the fold tests around: they prefer faces that face the way the remesh does, so inside out they
// prefer the original's far sheets wherever it has two close together (with its winding
// reversed, sydney_vox10000 went from 0.6% of samples over 1 texel to 2.9%, jeep_vox10000 from
// 1.7% to 3.4%). Per part (triangles joined by shared vertices), as a merged remesh may hold one
// object inside out among others (Blender's applied negative scale). Votes: each triangle whose
// corners all matched, its winding's normal against the sum of its corners' face normals,
// weighted by its area; each vertex with a normal of its own (given, not computed from the
// winding), that normal against its face's. Only clear votes count (|cos| >= 0.5), and
// "reversed" needs three times as many against as for: on a sheet whose two sides lie together
// the vote is a coin's, and nothing turns.
struct Orientation {
  std::vector<uint32_t> partOf;  // per target vertex
  std::vector<uint8_t> windingReversed, normalsReversed;  // per part
  size_t parts = 0, windingParts = 0, normalParts = 0;   // parts, and those reversed
  bool any() const { return windingParts > 0 || normalParts > 0; }
};
Orientation orientationAgainst(const detail::Matcher& matcher, const TargetMesh& target,
                               const std::vector<detail::Match>& matches) {
  Orientation o;
  const size_t nv = target.positions.size();
  // Parts: union-find over the vertices, numbered in order of their lowest vertex.
  std::vector<uint32_t> parent(nv);
  for (size_t v = 0; v < nv; ++v) parent[v] = uint32_t(v);
  auto root = [&](uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3)
    for (int k = 1; k < 3; ++k) {
      const uint32_t a = root(target.indices[t]), b = root(target.indices[t + size_t(k)]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  o.partOf.assign(nv, 0);
  std::vector<uint32_t> partOfRoot(nv, UINT32_MAX);
  for (size_t v = 0; v < nv; ++v) {
    uint32_t& part = partOfRoot[root(uint32_t(v))];
    if (part == UINT32_MAX) part = uint32_t(o.parts++);
    o.partOf[v] = part;
  }
  std::vector<double> windingFor(o.parts, 0.0), windingAgainst(o.parts, 0.0);
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3) {
    const uint32_t* v = &target.indices[t];
    glm::dvec3 faces(0.0);
    bool all = true;
    for (int k = 0; k < 3 && all; ++k) {
      all = matches[v[k]].valid();
      if (all) faces += matcher.faceNormal(matches[v[k]].triangle);  // (unit, or 0 for a degenerate face)
    }
    if (!all) continue;
    const glm::dvec3 a(target.positions[v[0]]), b(target.positions[v[1]]), c(target.positions[v[2]]);
    const glm::dvec3 n = glm::cross(b - a, c - a);
    const double area = glm::length(n), facesLength = glm::length(faces);
    if (!(area > 0) || !(facesLength > 0)) continue;
    const double cosine = glm::dot(n, faces) / (area * facesLength);
    if (cosine >= 0.5) windingFor[o.partOf[v[0]]] += area;
    else if (cosine <= -0.5) windingAgainst[o.partOf[v[0]]] += area;
  }
  std::vector<size_t> normalsFor(o.parts, 0), normalsAgainst(o.parts, 0);
  if (target.normals.size() == nv)
    for (size_t i = 0; i < nv; ++i) {
      if (!matches[i].valid()) continue;
      const glm::dvec3 n(target.normals[i]), &fn = matcher.faceNormal(matches[i].triangle);
      const double length = glm::length(n);
      if (!(length > 0) || !std::isfinite(length)) continue;
      const double cosine = glm::dot(n, fn) / length;  // (fn: unit, or 0)
      normalsFor[o.partOf[i]] += cosine >= 0.5;
      normalsAgainst[o.partOf[i]] += cosine <= -0.5;
    }
  // A part decides by its own votes when it holds a tenth of them or more; the rest follow the
  // votes of the whole remesh. Real remeshes have small loose parts (sydney_vox30k_dec: 27, most
  // of a few triangles, bubbles inside the body among them) whose few votes say little.
  const auto reversed = [](double against, double forIt) { return against > 0 && against >= 3 * forIt; };
  double windingForAll = 0, windingAgainstAll = 0;
  size_t normalsForAll = 0, normalsAgainstAll = 0;
  for (size_t p = 0; p < o.parts; ++p) {
    windingForAll += windingFor[p], windingAgainstAll += windingAgainst[p];
    normalsForAll += normalsFor[p], normalsAgainstAll += normalsAgainst[p];
  }
  const bool windingAll = reversed(windingAgainstAll, windingForAll);
  const bool normalsAll = reversed(double(normalsAgainstAll), double(normalsForAll));
  const double windingVotes = windingForAll + windingAgainstAll;
  const double normalVotes = double(normalsForAll + normalsAgainstAll);
  o.windingReversed.assign(o.parts, 0);
  o.normalsReversed.assign(o.parts, 0);
  for (size_t p = 0; p < o.parts; ++p) {
    const double wv = windingFor[p] + windingAgainst[p], nv = double(normalsFor[p] + normalsAgainst[p]);
    o.windingReversed[p] = wv >= 0.1 * windingVotes && wv > 0 ? reversed(windingAgainst[p], windingFor[p]) : windingAll;
    o.normalsReversed[p] =
        nv >= 0.1 * normalVotes && nv > 0 ? reversed(double(normalsAgainst[p]), double(normalsFor[p])) : normalsAll;
    o.windingParts += o.windingReversed[p];
    o.normalParts += o.normalsReversed[p];
  }
  return o;
}

// The transfer, over `prebuilt` (an index over exactly the source's triangles) or an index of its
// own when that is null. `oriented`: the remesh's orientation was already put right (the second
// call below).
Status transfer(const SourceSurface& source, const SurfaceIndex* prebuilt, const TargetMesh& target,
                const TransferOptions& options, TransferResult& result, bool oriented = false) {
  result = TransferResult{};
  if (Status s = checkMesh("original", source.positions.size(), source.indices); !s) return s;
  if (Status s = checkMesh("remesh", target.positions.size(), target.indices); !s) return s;
  if (source.uvs.size() != source.positions.size())
    return Status::error(ErrorKind::InvalidInput, "original: needs one UV per vertex");
  if (!source.group.empty() && source.group.size() != source.indices.size() / 3)
    return Status::error(ErrorKind::InvalidInput, "original: needs one group per triangle");
  if (source.indices.empty()) return Status::error(ErrorKind::InvalidInput, "original: has no triangles");
  for (size_t k = 0; k < source.uvSets.size(); ++k)
    if (source.uvSets[k].size() != source.positions.size())
      return Status::error(ErrorKind::InvalidInput, "original: UV set " + std::to_string(k + 1) + " needs one UV per vertex");
  if (!source.colors.empty() && source.colors.size() != source.positions.size())
    return Status::error(ErrorKind::InvalidInput, "original: needs one colour per vertex (or none)");
  if (!source.tangents.empty() && source.tangents.size() != source.positions.size())
    return Status::error(ErrorKind::InvalidInput, "original: needs one tangent per vertex (or none)");
  for (const auto& p : source.positions)
    if (!finite(p)) return Status::error(ErrorKind::InvalidInput, "original: non-finite position");
  for (const auto& p : target.positions)
    if (!finite(p)) return Status::error(ErrorKind::InvalidInput, "remesh: non-finite position");

  if (prebuilt && !prebuilt->sameTriangles(source.positions, source.indices))
    return Status::error(ErrorKind::InvalidInput, "original: the index given was not built over its triangles");
  // The original's UV regions (serial work) depend on the original alone: with a second thread
  // they are built during the vertices' matching, by the pool thread before it takes its share
  // of the matches (parallelForBeside), after the index build, which uses both threads itself.
  // A thread of their own beside the matching made three threads share two cores: no faster
  // than building them after it (shoe 100k -> 10k at 2 threads, 96.6-97.1 ms both ways); on the
  // pool thread, 88.6 against 90.3 ms (uvp-perf --profile default2, three alternating rounds).
  detail::Regions regions;
  const std::function<void()> buildRegions = [&] { regions = detail::computeRegions(source); };
  detail::traceMark("start");
  std::optional<SurfaceIndex> own;
  if (!prebuilt) own.emplace(source.positions, source.indices, options.threads);
  const SurfaceIndex& index = prebuilt ? *prebuilt : *own;
  detail::traceMark("index built");
  const double diag = glm::length(index.boundsMax() - index.boundsMin());
  const double maxDistance = options.maxDistance >= 0 ? options.maxDistance : 0.05 * diag;

  std::vector<glm::dvec3> points(target.positions.begin(), target.positions.end());
  std::vector<glm::dvec3> normals;
  if (target.normals.size() == target.positions.size()) {
    normals.assign(target.normals.begin(), target.normals.end());
    for (auto& n : normals) {
      double len = glm::length(n);
      n = (std::isfinite(len) && len > 0) ? n / len : glm::dvec3(0.0);
    }
  } else {
    normals = detail::vertexNormals(target.positions, target.indices);
  }

  // 1. Match every target vertex on the original.
  const detail::Matcher matcher(index, maxDistance, options.threads);
  std::vector<detail::Match> matches(points.size());
  std::vector<glm::dvec2> uvs;
  const bool paper = options.method != Method::Exact;
  // The seam cut asks, of every vertex, whether a face other than its match lies just beyond it
  // (Matcher::matchAround): the vertex's own walk answers that too when it walks a little farther
  // and keeps its runner-up (a second walk per vertex otherwise: a third of the seam cut's first
  // loop on the shoe last). vertexAlone: no other face within insetMargin beyond the vertex's
  // match. Not where the margin is large against the original (a stray remesh vertex far out
  // makes one long edge): every walk would have to cover it.
  std::vector<uint8_t> vertexAlone;
  const double insetMargin = !paper && options.seams == Seams::Cut ? detail::insetMargin(target, index, maxDistance) : -1.0;
  const bool withRunnerUps = insetMargin >= 0 && insetMargin <= 1e-3 * diag;
  if (paper) {
    // (The baseline's own loops: the regions on a thread beside them, as before; after them
    // with one thread.)
    const bool beside = detail::threadCount(options.threads) >= 2;
    detail::runBeside(beside ? buildRegions : nullptr, [&] {
      detail::transferPaper(source, points, options.method == Method::PaperLinearScan, options.threads, uvs,
                            matches);
    });
    if (!beside) buildRegions();
  } else {
    uvs.assign(points.size(), glm::dvec2(0.0));
    if (withRunnerUps) vertexAlone.assign(points.size(), 0);
    detail::parallelForBeside(points.size(), options.threads, [&](size_t i) {
      if (withRunnerUps) {
        SurfaceIndex::RunnerUp runnerUp;
        matches[i] = matcher.matchWithRunnerUp(points[i], normals[i], insetMargin, runnerUp);
        vertexAlone[i] = runnerUp.noOtherCovered();
      } else {
        matches[i] = matcher.match(points[i], normals[i]);
      }
      if (matches[i].valid()) uvs[i] = detail::interpolateUV(source, matches[i].triangle, matches[i].barycentric);
    }, buildRegions);
  }
  // An inside-out remesh: transferred again as the outward one (winding and normals turned
  // around), and the result turned back, so the output keeps the remesh's own orientation. Only
  // such a remesh pays for the second matching (and a copy of itself).
  if (!paper && !oriented) {
    Orientation o = orientationAgainst(matcher, target, matches);
    if (o.any()) {
      // (This call's matching is done with: only the index is kept for the second.)
      detail::release(points);
      detail::release(normals);
      detail::release(matches);
      detail::release(uvs);
      detail::release(vertexAlone);
      regions = detail::Regions{};
      TargetMesh outward;
      outward.positions = target.positions;
      outward.indices = target.indices;
      outward.normals = target.normals;
      for (size_t t = 0; t + 2 < outward.indices.size(); t += 3)
        if (o.windingReversed[o.partOf[outward.indices[t]]]) std::swap(outward.indices[t + 1], outward.indices[t + 2]);
      for (size_t v = 0; v < outward.normals.size(); ++v)
        if (o.normalsReversed[o.partOf[v]]) outward.normals[v] = -outward.normals[v];
      if (Status s = transfer(source, &index, outward, options, result, true); !s) return s;
      // Turned back, part by part. When every part turned alike (a remesh of one part, or all
      // its parts inside out) that is every triangle or normal; otherwise each output triangle
      // and new vertex is put on its part by the remesh triangle it lies on (the nearest to its
      // centre, or to it: the output lies on the remesh), found in an index of the remesh.
      const bool allWinding = o.windingParts == o.parts, allNormals = o.normalParts == o.parts;
      std::optional<SurfaceIndex> parts;
      auto partAt = [&](const glm::dvec3& p) {
        if (!parts) parts.emplace(outward.positions, outward.indices, options.threads);
        const SurfaceHit h = parts->closest(p);
        return h.valid() ? o.partOf[outward.indices[3 * size_t(h.triangle)]] : 0u;
      };
      if (o.windingParts > 0)
        for (size_t t = 0; t + 2 < result.indices.size(); t += 3) {
          const uint32_t* v = &result.indices[t];
          bool turn = allWinding;
          if (!turn) {
            const glm::dvec3 centre =
                (glm::dvec3(result.positions[v[0]]) + glm::dvec3(result.positions[v[1]]) + glm::dvec3(result.positions[v[2]])) / 3.0;
            turn = o.windingReversed[partAt(centre)];
          }
          if (turn) std::swap(result.indices[t + 1], result.indices[t + 2]);
        }
      if (o.normalParts > 0)
        for (size_t v = 0; v < result.normals.size(); ++v) {
          const uint32_t source = v < result.sourceVertex.size() ? result.sourceVertex[v] : UINT32_MAX;
          const bool turn = allNormals || o.normalsReversed[source != UINT32_MAX ? o.partOf[source]
                                                                                  : partAt(glm::dvec3(result.positions[v]))];
          if (turn) result.normals[v] = -result.normals[v];
        }
      result.stats.windingReversed = o.windingParts > 0;
      result.stats.normalsReversed = o.normalParts > 0;
      result.stats.remeshParts = o.parts;
      result.stats.partsWindingReversed = o.windingParts;
      result.stats.partsNormalsReversed = o.normalParts;
      return Status::success();
    }
  }
  detail::release(points);  // the matches are what the rest reads
  const size_t vertexCount = matches.size();
  std::vector<bool> known(vertexCount);
  double sumDistance = 0, maxSeen = 0;
  size_t matchedCount = 0;
  for (size_t i = 0; i < vertexCount; ++i) {
    known[i] = matches[i].valid();
    if (known[i]) {
      sumDistance += matches[i].distance;
      maxSeen = std::max(maxSeen, matches[i].distance);
      ++matchedCount;
    }
  }
  // Unmatched vertices borrow a neighbour's face from here on (for the material and region
  // votes); `matched` remembers which ones had a match of their own.
  const std::vector<bool> matched = known;
  std::vector<detail::Match>& filledMatches = matches;
  result.stats.unmatchedCorners = fillUnmatched(target, filledMatches, uvs, known);
  result.stats.meanDistance = matchedCount ? sumDistance / double(matchedCount) : 0.0;
  result.stats.maxDistance = maxSeen;
  result.stats.targetVertices = target.positions.size();
  result.stats.targetTriangles = target.indices.size() / 3;

  detail::traceMark("regions joined");
  const detail::SeamContext ctx{source, index, regions, target, normals, filledMatches, options, matcher, vertexAlone, insetMargin};
  // Seam-straddling target triangles: corners matched into different regions.
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3) {
    uint32_t r[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const auto& m = filledMatches[target.indices[t + k]];
      ok = ok && m.valid();
      r[k] = ok ? regions.ofTriangle[m.triangle] : 0;
    }
    if (ok && (r[0] != r[1] || r[1] != r[2])) result.stats.straddlingTriangles++;
  }

  // 2. Seams. The paper's method is the per-vertex baseline: it never splits.
  const Seams seams = paper ? Seams::Off : options.seams;
  std::vector<uint32_t> triangleRegion;
  const bool fitL2 = !paper && options.fit == Fit::L2;
  detail::FitTargets fitTargets;  // refinement's closest points, which the vote and the fit reuse
  if (seams == Seams::Off) {
    result.positions = target.positions;
    if (target.normals.size() == target.positions.size()) result.normals = target.normals;
    result.uvs.resize(uvs.size());
    for (size_t i = 0; i < uvs.size(); ++i) result.uvs[i] = glm::vec2(uvs[i]);
    result.indices = target.indices;
    result.sourceVertex.resize(target.positions.size());
    result.matchDistance.resize(target.positions.size());
    for (size_t i = 0; i < target.positions.size(); ++i) {
      result.sourceVertex[i] = uint32_t(i);
      result.matchDistance[i] = matched[i] ? float(matches[i].distance) : -1.0f;
    }
    // Each triangle lies on the group its centre lands on (not a vote of its corners: a corner on
    // the line between two materials would otherwise decide for the lower-numbered one).
    // (With one group only, as a single-material original has, every triangle lies on it: no
    // search per triangle, which was most of this method's time after the vertices' matching.)
    const bool oneGroup = source.group.empty() ||
                          std::all_of(source.group.begin(), source.group.end(), [&](int g) { return g == source.group[0]; });
    result.group.resize(target.indices.size() / 3, source.group.empty() ? 0 : source.group[0]);
    if (!oneGroup) {
      detail::parallelFor(result.group.size(), options.threads, [&](size_t t) {
        glm::dvec3 P[3];
        for (int k = 0; k < 3; ++k) P[k] = glm::dvec3(target.positions[target.indices[3 * t + k]]);
        detail::Match m = matcher.match((P[0] + P[1] + P[2]) / 3.0, detail::triangleNormal(P[0], P[1], P[2]));
        if (!m.valid()) m = filledMatches[target.indices[3 * t]];
        result.group[t] = m.valid() ? source.group[m.triangle] : source.group[0];
      });
    }
    // The region a triangle lies in, for the fit: where most of its corners landed.
    triangleRegion.resize(result.group.size());
    for (size_t t = 0; t < triangleRegion.size(); ++t) {
      uint32_t r[3];
      for (int k = 0; k < 3; ++k) {
        const auto& m = filledMatches[target.indices[3 * t + k]];
        r[k] = m.valid() ? regions.ofTriangle[m.triangle] : UINT32_MAX;
      }
      triangleRegion[t] = (r[1] == r[2]) ? r[1] : r[0];
    }
  } else if (seams == Seams::Split) {
    detail::release(uvs);  // the seam treatments interpolate from the matches
    detail::buildSplit(ctx, result, triangleRegion);
  } else {
    detail::release(uvs);
    detail::buildCut(ctx, result, triangleRegion);
  }
  // The seam stage was the last to read the target's matches and normals (ctx.vertexMatches,
  // ctx.targetNormals; only seams.cpp does): refinement, the fit and what follows read the
  // output. Freed before them, where the transfer's peak lies (7.7 MB of it on the shoe last
  // 100k -> 120k).
  detail::traceMark("seams done");
  detail::release(matches);
  detail::release(normals);
  detail::release(vertexAlone);
  if (seams == Seams::Cut) {
    const bool vote = options.regionVote;
    detail::refineByOverlay(ctx, options.refineTexels, result, triangleRegion, fitL2 || vote ? &fitTargets : nullptr);
    detail::traceMark("refined");
    if (vote) detail::voteRegions(ctx, triangleRegion, result, fitTargets);
    detail::traceMark("voted");
  }
  // 3. Fit.
  if (fitL2) detail::fitLeastSquares(ctx, triangleRegion, result, &fitTargets);
  fitTargets = detail::FitTargets{};  // (the transfer's largest arrays: freed before what follows)
  detail::traceMark("fitted");

  // Seam cutting can leave zero-area slivers where a remesh vertex lies exactly on a seam; they
  // draw nothing and only confuse later tools.
  if (seams != Seams::Off) {
    size_t kept = 0;
    for (size_t t = 0; t < result.indices.size() / 3; ++t) {
      const uint32_t* v = &result.indices[3 * t];
      bool fresh = result.sourceVertex[v[0]] == UINT32_MAX || result.sourceVertex[v[1]] == UINT32_MAX ||
                   result.sourceVertex[v[2]] == UINT32_MAX;
      glm::dvec3 a(result.positions[v[0]]), b(result.positions[v[1]]), c(result.positions[v[2]]);
      bool flat = v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || glm::length(glm::cross(b - a, c - a)) == 0.0;
      if (fresh && flat) continue;
      for (int k = 0; k < 3; ++k) result.indices[3 * kept + k] = v[k];
      result.group[kept] = result.group[t];
      if (t < triangleRegion.size()) triangleRegion[kept] = triangleRegion[t];
      ++kept;
    }
    result.stats.trianglesAddedBySeams -= std::min(result.stats.trianglesAddedBySeams, result.indices.size() / 3 - kept);
    result.indices.resize(3 * kept);
    result.group.resize(kept);
    if (triangleRegion.size() > kept) triangleRegion.resize(kept);
  }
  if (seams == Seams::Cut && options.watertight) {
    const detail::ConformStats closed = detail::closeCracks(result, triangleRegion);
    result.stats.verticesAddedBySeams += closed.verticesAdded;
    result.stats.trianglesAddedBySeams += closed.trianglesAdded;
  }
  carryAttributes(source, index, matcher, triangleRegion, regions.ofTriangle, result, options.threads);
  result.stats.outputVertices = result.positions.size();
  result.stats.outputTriangles = result.indices.size() / 3;
  detail::traceMark("end");
  return Status::success();
}

}  // namespace

Status transferUVs(const SourceSurface& source, const TargetMesh& target, const TransferOptions& options,
                   TransferResult& result) {
  return transfer(source, nullptr, target, options, result);
}

Status transferUVs(const SourceSurface& source, const SurfaceIndex& sourceIndex, const TargetMesh& target,
                   const TransferOptions& options, TransferResult& result) {
  return transfer(source, &sourceIndex, target, options, result);
}

}  // namespace uvp
