// Refinement: where a remesh triangle is large compared with the original's faces, or floats
// off the surface, the UV under it is piecewise affine with kinks along the original's edges,
// and no single linear interpolation of three corner UVs follows it. Triangles whose sampled
// texel error exceeds the tolerance are split along the original's edges projected onto them
// (a local overlay), so each piece maps through one original face's affine map and samples
// the texture exactly. Unrefined neighbours receive the new edge points too; between refined
// triangles' pieces some are missed, and the T-junctions left are what TransferOptions::watertight
// closes afterwards (conform.cpp: 633 such edges on sydney_vox2500, every one a piece's). The
// shape does not change (every new vertex lies on the remesh's own triangle).
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include "uvpreserve/closest_point.h"
#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

constexpr size_t kMaxPieces = 32;

struct PositionKey {
  uint32_t b[3];
  bool operator==(const PositionKey& o) const { return b[0] == o.b[0] && b[1] == o.b[1] && b[2] == o.b[2]; }
};
struct PositionKeyHash {
  size_t operator()(const PositionKey& k) const {
    return (size_t(k.b[0]) * 73856093u) ^ (size_t(k.b[1]) * 19349663u) ^ (size_t(k.b[2]) * 83492791u);
  }
};
PositionKey keyOf(const glm::vec3& p) {
  PositionKey k;
  std::memcpy(k.b, &p, sizeof k.b);
  return k;
}

// A table slot for a 64-bit hash: its bits spread first, since the tables use the low ones.
size_t slotFor(uint64_t h, size_t mask) {
  h = (h ^ (h >> 31)) * 0xbf58476d1ce4e5b9ull;
  return size_t(h ^ (h >> 29)) & mask;
}

// Open addressing from a position to the first vertex there: 4 bytes a slot, the key read back
// from that vertex's position. The rebuild below fills it on one thread, and a table is fresh
// memory (its first writes are page faults, see uninitializedArray): the smaller the better.
class FirstVertexAtPosition {
 public:
  FirstVertexAtPosition(const std::vector<glm::vec3>& positions, size_t expected) : positions_(positions) {
    rehash(expected * 2 + 16);
  }
  // The first vertex at p; when there is none, `id` (a vertex about to be added at p) becomes it.
  uint32_t findOrInsert(const glm::vec3& p, uint32_t id) {
    if (2 * (count_ + 1) > slots_.size()) rehash(slots_.size() * 2);
    const PositionKey key = keyOf(p);
    size_t i = slotOf(key);
    while (slots_[i] != kEmpty) {
      if (keyOf(positions_[slots_[i]]) == key) return slots_[i];
      i = (i + 1) & mask_;
    }
    slots_[i] = id;
    ++count_;
    return id;
  }

 private:
  static constexpr uint32_t kEmpty = UINT32_MAX;
  const std::vector<glm::vec3>& positions_;
  std::vector<uint32_t> slots_;
  size_t count_ = 0, mask_ = 0;
  size_t slotOf(const PositionKey& key) const { return slotFor(PositionKeyHash()(key), mask_); }
  void rehash(size_t atLeast) {
    size_t size = 16;
    while (size < atLeast) size *= 2;
    const std::vector<uint32_t> old = std::move(slots_);
    slots_.assign(size, kEmpty);
    mask_ = size - 1;
    for (uint32_t id : old)
      if (id != kEmpty) {
        size_t i = slotOf(keyOf(positions_[id]));
        while (slots_[i] != kEmpty) i = (i + 1) & mask_;
        slots_[i] = id;
      }
  }
};

// The points refined triangles put on edges, by edge: one flat array and an open-addressing
// table from an edge's key to its run. The rebuild's two passes look up every triangle's three
// edges, most of them without points (a hash map of vectors cost a node and a vector per edge).
class EdgePointTable {
 public:
  // `points`: (edge key, parameter) pairs in any order. Per edge, in ascending order, a parameter
  // within 1e-7 of the last one kept is merged into it. Grouped by hashing, each edge's few
  // parameters sorted on their own: sorting all the pairs was 0.8 ms of serial work on
  // mrfixit_dec35's 15,758 points.
  explicit EdgePointTable(const std::vector<std::pair<uint64_t, double>>& points) {
    // 1. Each point's edge, numbered in order of first appearance, through a table of each
    // edge's first point sized for the worst case (a point per edge). (Small entries: fresh
    // memory costs page faults, about 3 ms a MB on this VM.)
    size_t wideSize = 16;
    while (wideSize < 2 * points.size() + 16) wideSize *= 2;
    constexpr uint32_t kNone = UINT32_MAX;
    std::vector<uint32_t> firstPoint(wideSize, kNone);
    const size_t wideMask = wideSize - 1;
    std::vector<uint32_t> edgeOf(points.size());
    std::vector<Slot> runs;  // per edge: its key, and its point count in `end` until laid out
    for (size_t i = 0; i < points.size(); ++i) {
      const uint64_t key = points[i].first;
      size_t slot = slotFor(key, wideMask);
      while (firstPoint[slot] != kNone && points[firstPoint[slot]].first != key) slot = (slot + 1) & wideMask;
      if (firstPoint[slot] == kNone) {
        firstPoint[slot] = uint32_t(i);
        edgeOf[i] = uint32_t(runs.size());
        runs.push_back({key, 0, 0});
      } else {
        edgeOf[i] = edgeOf[firstPoint[slot]];
      }
      ++runs[edgeOf[i]].end;
    }
    release(firstPoint);
    // 2. The runs, edge after edge; each filled, sorted and merged.
    const size_t edges = runs.size();
    size_t offset = 0;
    for (Slot& r : runs) {
      const size_t count = r.end;
      r.begin = r.end = offset;
      offset += count;
    }
    values_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) values_[runs[edgeOf[i]].end++] = points[i].second;
    for (Slot& r : runs) {
      double* v = values_.data() + r.begin;
      std::sort(v, values_.data() + r.end);
      size_t kept = 1;
      for (size_t k = 1; k < r.end - r.begin; ++k)
        if (v[k] - v[kept - 1] > 1e-7) v[kept++] = v[k];
      r.end = r.begin + kept;
    }
    // 3. The lookup table, sized for the edges there are (the rebuild looks up every edge).
    size_t size = 16;
    while (size < 2 * edges + 16) size *= 2;
    slots_.assign(size, Slot{kEmpty, 0, 0});
    mask_ = size - 1;
    for (const Slot& r : runs) {
      size_t slot = slotOf(r.key);
      while (slots_[slot].key != kEmpty) slot = (slot + 1) & mask_;
      slots_[slot] = r;
    }
  }
  // Edge `key`'s parameters, ascending, as [first, last); first == last when it has none.
  std::pair<const double*, const double*> find(uint64_t key) const {
    for (size_t slot = slotOf(key);; slot = (slot + 1) & mask_) {
      const Slot& s = slots_[slot];
      if (s.key == key) return {values_.data() + s.begin, values_.data() + s.end};
      if (s.key == kEmpty) return {nullptr, nullptr};
    }
  }
  bool has(uint64_t key) const { return find(key).first != nullptr; }

 private:
  // No edge has this key: its two welded ids would both be 2^32 - 1 (ids stay below 2^30).
  static constexpr uint64_t kEmpty = UINT64_MAX;
  struct Slot { uint64_t key; size_t begin, end; };
  std::vector<Slot> slots_;
  std::vector<double> values_;
  size_t mask_ = 0;
  size_t slotOf(uint64_t key) const { return slotFor(key, mask_); }
};

// A point of a piece: 2D coordinates in the triangle's frame; on triangle edge `edge` (0..2,
// from corner edge to corner edge+1) at parameter s, or -1 inside.
struct PiecePoint {
  glm::dvec2 q;
  int edge;
  double s;
};
struct Piece {
  std::vector<PiecePoint> pts;  // convex, in the triangle's winding
  uint32_t face = UINT32_MAX;
  // The feature of `face` the piece's closest points lie on: bit k set when corner k takes part
  // (7: the face's interior, two bits: an edge, one bit: a vertex). Each gives an affine map.
  unsigned feature = 7;
  double area = 0;
};

// Parameter of a point along triangle edge k, if it lies on it: a corner k is stored as
// (edge k, s 0) and is also the end (s 1) of edge k-1.
bool paramOn(int edge, double s, int k, double& out) {
  if (edge == k) { out = s; return true; }
  if (edge == (k + 1) % 3 && s <= 1e-12) { out = 1.0; return true; }
  return false;
}
// The triangle edge two points share, if any, with their parameters along it.
bool commonEdge(int ea, double sa, int eb, double sb, int& k, double& pa, double& pb) {
  if (ea < 0 || eb < 0) return false;
  for (int c : {ea, (ea + 2) % 3})
    if (paramOn(ea, sa, c, pa) && paramOn(eb, sb, c, pb)) { k = c; return true; }
  return false;
}

// Splits a convex polygon by the line through a with direction d; returns false if it does not
// cross the polygon's interior.
bool splitPolygon(const Piece& in, const glm::dvec2& a, const glm::dvec2& d, double eps, Piece& left, Piece& right) {
  const glm::dvec2 n(-d.y, d.x);
  std::vector<double> side(in.pts.size());
  bool pos = false, neg = false;
  for (size_t i = 0; i < in.pts.size(); ++i) {
    side[i] = glm::dot(in.pts[i].q - a, n);
    pos = pos || side[i] > eps;
    neg = neg || side[i] < -eps;
  }
  if (!pos || !neg) return false;
  left.pts.clear();
  right.pts.clear();
  for (size_t i = 0; i < in.pts.size(); ++i) {
    const PiecePoint& p = in.pts[i];
    const PiecePoint& q = in.pts[(i + 1) % in.pts.size()];
    double sp = side[i], sq = side[(i + 1) % in.pts.size()];
    if (sp >= -eps) left.pts.push_back(p);
    if (sp <= eps) right.pts.push_back(p);
    if ((sp > eps && sq < -eps) || (sp < -eps && sq > eps)) {
      double t = sp / (sp - sq);
      PiecePoint x{p.q + (q.q - p.q) * t, -1, 0.0};
      // Both ends on the same triangle edge: so is the crossing.
      int k;
      double sp2, sq2;
      if (commonEdge(p.edge, p.s, q.edge, q.s, k, sp2, sq2)) {
        x.edge = k;
        x.s = sp2 + (sq2 - sp2) * t;
      }
      left.pts.push_back(x);
      right.pts.push_back(x);
    }
  }
  return left.pts.size() >= 3 && right.pts.size() >= 3;
}

}  // namespace

void refineByOverlay(const SeamContext& ctx, double toleranceTexels, TransferResult& out,
                     std::vector<uint32_t>& triangleRegion, FitTargets* keepTargets) {
  const size_t nt = out.indices.size() / 3;
  if (nt == 0 || toleranceTexels <= 0) return;
  // The rebuild's requests carry vertex and triangle ids with two flag bits (see Request below).
  // Beyond 2^30 (tens of gigabytes of output) the triangles are left as they are.
  if (nt >= (size_t(1) << 30) || out.positions.size() >= (size_t(1) << 30)) return;
  const SurfaceIndex& idx = ctx.index;
  const auto& regionOf = ctx.regions.ofTriangle;
  const bool withNormals = out.normals.size() == out.positions.size();
  // Texels per UV unit of group g, as the tolerance sees them. A quantized original's UVs lie
  // off their true values by up to half a step of its grid on each axis, so a sample can differ
  // from them by the tolerance plus that rounding without the remesh being any worse: the
  // group's texels are scaled down so that every test below (split, partition, merge) allows
  // it. (Floats: no rounding, the texels as they are.)
  std::vector<glm::dvec2> groupTexels;
  for (size_t g = 0; g < std::max<size_t>(1, ctx.options.groupTextureSize.size()); ++g) {
    const auto& sizes = ctx.options.groupTextureSize;
    const glm::dvec2 size = g < sizes.size() ? sizes[g] : glm::dvec2(1024.0);
    const double quantum = g < ctx.options.groupUVQuantum.size() ? ctx.options.groupUVQuantum[g] : 0.0;
    const double rounding = 0.5 * quantum * glm::length(size);
    groupTexels.push_back(size * (toleranceTexels / (toleranceTexels + rounding)));
  }
  auto texels = [&](int g) {
    return (g >= 0 && size_t(g) < groupTexels.size()) ? groupTexels[size_t(g)] : glm::dvec2(1024.0);
  };
  std::vector<uint32_t> groupOfRegion(ctx.regions.count, 0);
  for (size_t t = 0; t < regionOf.size(); ++t)
    groupOfRegion[regionOf[t]] = ctx.source.group.empty() ? 0 : uint32_t(ctx.source.group[t]);
  // The closest-point map restricted to one feature is affine: projection onto the face's plane,
  // onto an edge's line, or the vertex itself.
  auto featureUV = [&](uint32_t f, unsigned feature, const glm::dvec3& p) {
    const uint32_t* c = &ctx.source.indices[3 * size_t(f)];
    if (feature == 7) return glm::dvec2(0.0);  // handled by faceUV
    int ks[3], nk = 0;
    for (int k = 0; k < 3; ++k)
      if (feature & (1u << k)) ks[nk++] = k;
    if (nk == 1) return glm::dvec2(ctx.source.uvs[c[ks[0]]]);
    glm::dvec3 a = idx.corner(f, ks[0]), b = idx.corner(f, ks[1]);
    double len2 = glm::dot(b - a, b - a);
    double t = len2 > 0 ? glm::dot(p - a, b - a) / len2 : 0.0;
    return glm::dvec2(ctx.source.uvs[c[ks[0]]]) * (1 - t) + glm::dvec2(ctx.source.uvs[c[ks[1]]]) * t;
  };
  auto faceUV = [&](uint32_t f, const glm::dvec3& p) {
    glm::dvec3 b = planeBarycentric(p, idx.corner(f, 0), idx.corner(f, 1), idx.corner(f, 2));
    if (!extendable(idx, f, b))
      b = closestPointOnTriangle(p, idx.corner(f, 0), idx.corner(f, 1), idx.corner(f, 2)).barycentric;
    return interpolateUV(ctx.source, f, b);
  };

  // 1. Which triangles need it: the worst sampled error against the closest point. The probes
  //    are the fit's sample points, so on a triangle that passes them all, what the fit will
  //    look up is known here: its targets are kept (keepTargets->rows, row t for triangle t;
  //    `probed` says which rows are complete).
  std::vector<char> needs(nt, 0), probed;
  glm::vec2* keptRows = nullptr;
  if (keepTargets) {
    *keepTargets = FitTargets{};
    keepTargets->rows = uninitializedArray<glm::vec2>(nt * kTriangleSampleCount);
    keepTargets->rowCount = nt;
    keptRows = keepTargets->rows.get();
    probed.assign(nt, 0);
  }
  parallelFor(nt, ctx.options.threads, [&](size_t t) {
    const uint32_t* v = &out.indices[3 * t];
    glm::dvec3 P[3] = {glm::dvec3(out.positions[v[0]]), glm::dvec3(out.positions[v[1]]), glm::dvec3(out.positions[v[2]])};
    glm::dvec3 n = triangleNormal(P[0], P[1], P[2]);
    if (glm::dot(n, n) == 0) return;
    const uint32_t region = triangleRegion[t];
    glm::dvec3 samples[kTriangleSampleCount];
    for (int s = 0; s < kTriangleSampleCount; ++s) {
      const glm::dvec3& b = kTriangleSamples[s];
      samples[s] = P[0] * b.x + P[1] * b.y + P[2] * b.z;
    }
    Match matches[kTriangleSampleCount];
    ctx.matcher.matchBatch(samples, kTriangleSampleCount, n, matches);
    for (int s = 0; s < kTriangleSampleCount; ++s) {
      const glm::dvec3& b = kTriangleSamples[s];
      const Match& m = matches[s];
      const glm::dvec2 truth = m.valid() ? interpolateUV(ctx.source, m.triangle, m.barycentric) : glm::dvec2(0.0);
      if (keptRows) {
        // As the fit would store it (see FitTargets).
        glm::vec2& kept = keptRows[t * kTriangleSampleCount + size_t(s)];
        kept = glm::vec2(std::numeric_limits<float>::quiet_NaN());
        if (m.valid() && region != UINT32_MAX)
          kept = regionOf[m.triangle] == region ? glm::vec2(truth) : otherRegionTarget(regionOf[m.triangle]);
      }
      if (!m.valid()) continue;
      glm::dvec2 uv = glm::dvec2(out.uvs[v[0]]) * b.x + glm::dvec2(out.uvs[v[1]]) * b.y + glm::dvec2(out.uvs[v[2]]) * b.z;
      int g = int(groupOfRegion[regionOf[m.triangle]]);
      if (glm::length((uv - truth) * texels(g)) > toleranceTexels) { needs[t] = 1; return; }
    }
    if (keptRows) probed[t] = 1;
  });
  if (std::find(needs.begin(), needs.end(), 1) == needs.end()) {
    if (keepTargets) {  // every triangle stays as it is, in place
      keepTargets->rowOf.resize(nt);
      for (size_t t = 0; t < nt; ++t) keepTargets->rowOf[t] = probed[t] ? uint32_t(t) : UINT32_MAX;
    }
    return;
  }

  // 2. Pieces of every such triangle, by an error-driven binary partition: a piece whose
  //    probes all agree (to the tolerance) with the affine map of the feature its centre lands
  //    on is final; otherwise it is split along a cell boundary of the closest-point map between
  //    its centre's face and its worst probe's face (a side of a face's prism, i.e. its edge
  //    swept along its normal, or the bisector of two faces' planes), or failing that
  //    half-way between the two. So pieces appear only where the texture needs them.
  auto mapUV = [&](uint32_t f, unsigned feature, const glm::dvec3& x) {
    return feature == 7 ? faceUV(f, x) : featureUV(f, feature, x);
  };
  // Pieces are kept for the refined triangles only (refined[i]'s are pieces[i]): a list per
  // output triangle cost 24 bytes a triangle, most of them empty.
  std::vector<uint32_t> refined;
  for (size_t t = 0; t < nt; ++t)
    if (needs[t]) refined.push_back(uint32_t(t));
  std::vector<std::vector<Piece>> pieces(refined.size());
  auto piecesOf = [&](size_t t) -> const std::vector<Piece>& {
    return pieces[size_t(std::lower_bound(refined.begin(), refined.end(), uint32_t(t)) - refined.begin())];
  };
  const double ambiguity = 1e-3 * glm::length(idx.boundsMax() - idx.boundsMin());
  parallelFor(refined.size(), ctx.options.threads, [&](size_t refinedIndex) {
    const size_t t = refined[refinedIndex];
    const uint32_t* v = &out.indices[3 * t];
    glm::dvec3 P[3] = {glm::dvec3(out.positions[v[0]]), glm::dvec3(out.positions[v[1]]), glm::dvec3(out.positions[v[2]])};
    glm::dvec3 n = triangleNormal(P[0], P[1], P[2]);
    glm::dvec3 e1 = glm::normalize(P[1] - P[0]), e2 = glm::cross(n, e1);
    auto flat = [&](const glm::dvec3& x) { return glm::dvec2(glm::dot(x - P[0], e1), glm::dot(x - P[0], e2)); };
    auto lift = [&](const glm::dvec2& q) { return P[0] + e1 * q.x + e2 * q.y; };
    glm::dvec2 Q[3] = {flat(P[0]), flat(P[1]), flat(P[2])};
    double reach = 0;
    for (int k = 0; k < 3; ++k) reach = std::max(reach, glm::length(P[k] - (P[0] + P[1] + P[2]) / 3.0));
    const double eps = 1e-9 * (1 + reach);
    auto polyArea = [](const Piece& pc) {
      double a = 0;
      for (size_t i = 0; i < pc.pts.size(); ++i) {
        const glm::dvec2 &p = pc.pts[i].q, &q = pc.pts[(i + 1) % pc.pts.size()].q;
        a += p.x * q.y - p.y * q.x;
      }
      return a / 2;
    };
    auto featureOf = [](const Match& m) {
      unsigned f = 0;
      for (int k = 0; k < 3; ++k)
        if (m.barycentric[k] > 1e-9) f |= 1u << k;
      return f == 0 ? 7u : f;
    };
    // The line where the edge (a, b) swept along dir meets the triangle's plane.
    auto sweep = [&](const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& dir,
                     std::vector<std::pair<glm::dvec2, glm::dvec2>>& into) {
      double den = glm::dot(dir, n);
      if (std::abs(den) < 1e-3) return;
      glm::dvec2 qa = flat(a + dir * (glm::dot(P[0] - a, n) / den));
      glm::dvec2 qb = flat(b + dir * (glm::dot(P[0] - b, n) / den));
      if (glm::length(qb - qa) > eps) into.push_back({qa, qb});
    };
    // Candidate boundaries between the cells of faces f and g, as lines in the triangle's plane;
    // `centre` (a point of f's cell) tells on which side of each face's plane the piece lies.
    auto boundaries = [&](uint32_t f, uint32_t g, const glm::dvec3& centre,
                          std::vector<std::pair<glm::dvec2, glm::dvec2>>& into) {
      into.clear();
      int shared[2], ns = 0;
      for (int a = 0; a < 3 && ns < 2; ++a)
        for (int b = 0; b < 3; ++b)
          if (idx.corner(f, a) == idx.corner(g, b)) { shared[ns++] = a; break; }
      if (ns == 2) {
        glm::dvec3 m = ctx.matcher.faceNormal(f) + ctx.matcher.faceNormal(g);
        if (glm::dot(m, m) > 1e-12) sweep(idx.corner(f, shared[0]), idx.corner(f, shared[1]), glm::normalize(m), into);
      } else {
        // Faces sharing no edge meet directly in a concave corner (a crease's two sides, a
        // vertex's opposite faces), where the boundary is the bisector of their planes: the
        // points as far from one plane as from the other. It is no side of either's prism, and
        // without it the partition only halved such pieces until its limits.
        const glm::dvec3 &nf = ctx.matcher.faceNormal(f), &ng = ctx.matcher.faceNormal(g);
        if (glm::dot(nf, nf) > 0 && glm::dot(ng, ng) > 0) {
          const glm::dvec3 &af = idx.corner(f, 0), &ag = idx.corner(g, 0);
          const double sf = glm::dot(centre - af, nf) < 0 ? -1.0 : 1.0;
          const double sg = glm::dot(centre - ag, ng) < 0 ? -1.0 : 1.0;
          // Equal unsigned distances on the centre's sides: sf nf.(x - af) = sg ng.(x - ag),
          // the plane w.x = k, met by the triangle's plane along w2.q = k - w.P0.
          const glm::dvec3 w = sf * nf - sg * ng;
          const double k = sf * glm::dot(nf, af) - sg * glm::dot(ng, ag);
          const glm::dvec2 w2(glm::dot(w, e1), glm::dot(w, e2));
          const double len2 = glm::dot(w2, w2);
          if (len2 > 1e-12) {
            const glm::dvec2 q0 = w2 * ((k - glm::dot(w, P[0])) / len2);
            into.push_back({q0, q0 + glm::dvec2(-w2.y, w2.x)});
          }
        }
      }
      for (uint32_t h : {f, g}) {
        const glm::dvec3& nh = ctx.matcher.faceNormal(h);
        if (glm::dot(nh, nh) == 0) continue;
        for (int k = 0; k < 3; ++k) sweep(idx.corner(h, k), idx.corner(h, (k + 1) % 3), nh, into);
      }
    };
    const double minArea = 1e-3 * std::abs(polyArea(Piece{{{Q[0], 0, 0.0}, {Q[1], 1, 0.0}, {Q[2], 2, 0.0}}}));
    std::vector<Piece> done, todo(1);
    for (int k = 0; k < 3; ++k) todo[0].pts.push_back({Q[k], k, 0.0});
    std::vector<std::pair<glm::dvec2, glm::dvec2>> lines;
    Piece left, right;
    std::vector<glm::dvec2> probeQ;
    std::vector<glm::dvec3> probeX;
    std::vector<Match> probeMatch;
    while (!todo.empty()) {
      Piece piece = std::move(todo.back());
      todo.pop_back();
      glm::dvec2 c(0.0);
      for (auto& p : piece.pts) c += p.q;
      c /= double(piece.pts.size());
      // Probes: towards every corner and edge middle, slightly inside. They lie together across
      // the piece: matched in batches (one walk of the index for each), the centre last in
      // them (a triangle's six probes and its centre: one batch, where the centre's own walk
      // made this loop 8% slower on mrfixit_dec35). (Not matchAround: a piece usually borders a
      // cell boundary, so its centre's face is seldom the nearest across the whole piece; on
      // jeep_dec35 it was in 339 of 21,356.)
      const size_t np = piece.pts.size();
      probeQ.clear(), probeX.clear();
      for (size_t i = 0; i < 2 * np; ++i) {
        glm::dvec2 q = i < np ? piece.pts[i].q : 0.5 * (piece.pts[i - np].q + piece.pts[(i - np + 1) % np].q);
        q = c + (q - c) * 0.85;
        probeQ.push_back(q);
        probeX.push_back(lift(q));
      }
      probeX.push_back(lift(c));
      probeMatch.resize(probeX.size());
      ctx.matcher.matchBatch(probeX.data(), probeX.size(), n, probeMatch.data());
      const Match mc = probeMatch.back();
      if (!mc.valid()) { done.push_back(std::move(piece)); continue; }
      piece.face = mc.triangle;
      piece.feature = featureOf(mc);
      double worst = toleranceTexels;
      glm::dvec2 worstQ(0.0);
      uint32_t worstFace = UINT32_MAX;
      for (size_t i = 0; i < 2 * np; ++i) {
        const glm::dvec2 q = probeQ[i];
        const glm::dvec3& x = probeX[i];
        const Match& m = probeMatch[i];
        if (!m.valid()) continue;
        // Where another sheet lies within a hair of the piece's own face (double-sided or
        // coincident geometry), which one is nearest flips arbitrarily: splitting there only
        // multiplies triangles. Such probes do not drive the partition.
        if (m.triangle != piece.face) {
          double own = std::sqrt(closestPointOnTriangle(x, idx.corner(piece.face, 0), idx.corner(piece.face, 1),
                                                        idx.corner(piece.face, 2)).distanceSquared);
          if (own - m.distance < ambiguity) continue;
        }
        glm::dvec2 truth = interpolateUV(ctx.source, m.triangle, m.barycentric);
        int g = int(groupOfRegion[regionOf[m.triangle]]);
        double e = glm::length((mapUV(piece.face, piece.feature, x) - truth) * texels(g));
        if (e > worst) { worst = e; worstQ = q; worstFace = m.triangle; }
      }
      if (worstFace == UINT32_MAX || done.size() + todo.size() + 2 > kMaxPieces || polyArea(piece) < 4 * minArea) {
        done.push_back(std::move(piece));
        continue;
      }
      boundaries(piece.face, worstFace, lift(c), lines);
      bool split = false;
      for (const auto& [a, b] : lines) {
        glm::dvec2 d = b - a, nn(-d.y, d.x);
        // Only a boundary that separates the centre from the worst probe helps.
        if (glm::dot(c - a, nn) * glm::dot(worstQ - a, nn) >= 0) continue;
        if (splitPolygon(piece, a, d, eps, left, right) && polyArea(left) > minArea && polyArea(right) > minArea) {
          split = true;
          break;
        }
      }
      if (!split) {
        glm::dvec2 mid = 0.5 * (c + worstQ), d = worstQ - c;
        split = splitPolygon(piece, mid, glm::dvec2(-d.y, d.x), eps, left, right) && polyArea(left) > minArea &&
                polyArea(right) > minArea;
      }
      if (!split) { done.push_back(std::move(piece)); continue; }
      todo.push_back(left);
      todo.push_back(right);
    }
    pieces[refinedIndex] = std::move(done);
  }, 4);  // (each a few microseconds to milliseconds: fine chunks at the end of the loop)

  // 3. Edge points, shared by both triangles on an edge (edges keyed by welded positions).
  size_t weldCount = 0;
  const std::vector<uint32_t> weld = weldPositions(out.positions, weldCount);
  auto edgeKey = [&](uint32_t a, uint32_t b) {
    uint32_t wa = weld[a], wb = weld[b];
    return (uint64_t(std::min(wa, wb)) << 32) | std::max(wa, wb);
  };
  std::vector<std::pair<uint64_t, double>> pointsOnEdges;  // (edge, s along lo -> hi, welded ids)
  size_t piecePoints = 0;
  for (size_t i = 0; i < refined.size(); ++i) {
    const size_t t = refined[i];
    for (const Piece& piece : pieces[i]) {
      piecePoints += piece.pts.size();
      for (const PiecePoint& p : piece.pts) {
        if (p.edge < 0 || p.s <= 1e-9 || p.s >= 1 - 1e-9) continue;
        uint32_t a = out.indices[3 * t + p.edge], b = out.indices[3 * t + (p.edge + 1) % 3];
        double s = weld[a] < weld[b] ? p.s : 1 - p.s;
        pointsOnEdges.push_back({edgeKey(a, b), s});
      }
    }
  }
  // The rebuild's vertices, at most: the old ones, one per piece point, and one per edge point
  // on the neighbour's side (where an edge has two triangles). Reserved, so the arrays never
  // grow: growing them (from the old count and a quarter, which refinement can exceed tenfold)
  // was most of the serial vertex resolution below (mrfixit_dec35, 1,759 -> 18,799 vertices:
  // 2.1-2.5 ms of it, 0.8 ms without the copies). The arrays' reserve the rebuild does not use
  // is never touched, so it costs no page; the position table (8 bytes a vertex of the bound)
  // is, and is freed with the rebuild.
  const size_t expected = out.positions.size() + piecePoints + pointsOnEdges.size();
  const EdgePointTable edgePoints(pointsOnEdges);
  release(pointsOnEdges);

  // 4. Rebuild. New vertices are deduplicated by (position, UV).
  TransferResult next;
  next.stats = out.stats;
  next.positions.reserve(expected);
  if (withNormals) next.normals.reserve(expected);
  next.uvs.reserve(expected);
  next.sourceVertex.reserve(expected);
  next.matchDistance.reserve(expected);
  std::vector<uint32_t> nextRegion;
  // Vertices by position: the first of each position's chain, the others linked through
  // nextAtPosition in creation order (no list allocation per position).
  FirstVertexAtPosition byPosition(next.positions, expected);
  std::vector<uint32_t> nextAtPosition;
  nextAtPosition.reserve(expected);
  // Points shared by pieces whose maps agree within half the tolerance become one vertex:
  // neighbouring faces' maps differ a little along the boundaries between them (the kink
  // between them times the distance), and a vertex per piece there would only add weight (and
  // a crack in the UV map). Half the tolerance keeps what merging moves well inside it; on the
  // shared cases it removes 3-12% of the output vertices for <= 0.05 points of share over 1 texel.
  // Elsewhere only points whose UVs are equal up to float noise are one vertex.
  const double mergeTexels = 0.5 * toleranceTexels;
  constexpr float kSameUV = 1e-7f;
  auto mergeUVOf = [&](size_t t) {
    const glm::dvec2 size = texels(out.group[t]);
    return float(mergeTexels / std::max(size.x, size.y));
  };
  // A vertex of the output and what it carries (the output's own precision: float).
  struct NewVertex {
    glm::vec3 position, normal;
    glm::vec2 uv;
    float distance;
  };
  auto addVertex = [&](const NewVertex& nv, uint32_t source, float mergeUV) {
    const uint32_t id = uint32_t(next.positions.size());
    const uint32_t first = byPosition.findOrInsert(nv.position, id);
    if (first != id) {
      uint32_t last = first;
      for (uint32_t other = first; other != UINT32_MAX; other = nextAtPosition[other]) {
        if (std::abs(next.uvs[other].x - nv.uv.x) <= mergeUV && std::abs(next.uvs[other].y - nv.uv.y) <= mergeUV)
          return other;
        last = other;
      }
      nextAtPosition[last] = id;
    }
    nextAtPosition.push_back(UINT32_MAX);
    next.positions.push_back(nv.position);
    if (withNormals) next.normals.push_back(nv.normal);
    next.uvs.push_back(nv.uv);
    next.sourceVertex.push_back(source);
    next.matchDistance.push_back(nv.distance);
    return id;
  };
  // Copies an existing vertex (keeps its identity and attributes).
  std::vector<uint32_t> copied(out.positions.size(), UINT32_MAX);
  auto keepVertex = [&](uint32_t v, float mergeUV) {
    if (copied[v] == UINT32_MAX) {
      const glm::vec3 nrm = withNormals ? out.normals[v] : glm::vec3(0.0f);
      copied[v] = addVertex({out.positions[v], nrm, out.uvs[v], out.matchDistance[v]}, out.sourceVertex[v], mergeUV);
    }
    return copied[v];
  };
  // A polygon (boundary points with their output vertices; each point may lie on a triangle
  // edge) triangulated without T-junctions: the strict corners are fanned, then every
  // boundary edge that carries extra points is fanned from its opposite vertex.
  // extra(a, b, points) gives the points (parameter, vertex) to insert between boundary points
  // a and b. The triangles go to one block of the output, whose buffers are reused.
  struct Corner { uint32_t vertex; int edge; double s; };
  using EdgePoints = std::vector<std::pair<double, uint32_t>>;
  struct OutputBlock {
    std::vector<uint32_t> indices, region;
    std::vector<int> group;
    std::vector<std::array<uint32_t, 3>> tris;
    std::vector<uint32_t> chain;
    EdgePoints points;
  };
  // The polygon's boundary edges in order, as triangulate asks for their extra points (pass a
  // of the rebuild below asks in the same order).
  auto forEachEdge = [](const std::vector<Corner>& poly, const auto& body) {
    for (size_t i = 0; i < poly.size(); ++i) body(poly[i], poly[(i + 1) % poly.size()]);
  };
  auto triangulate = [&](OutputBlock& o, const std::vector<Corner>& poly, int group, uint32_t region, const auto& extra) {
    auto& tris = o.tris;
    tris.clear();
    for (size_t k = 1; k + 1 < poly.size(); ++k) tris.push_back({poly[0].vertex, poly[k].vertex, poly[k + 1].vertex});
    forEachEdge(poly, [&](const Corner& a, const Corner& b) {
      extra(a, b, o.points);
      if (o.points.empty()) return;
      for (size_t k = 0; k < tris.size(); ++k) {
        auto& tr = tris[k];
        for (int j = 0; j < 3; ++j) {
          if (tr[j] != a.vertex || tr[(j + 1) % 3] != b.vertex) continue;
          uint32_t w = tr[(j + 2) % 3];
          o.chain.assign(1, a.vertex);
          for (auto& [s, id] : o.points) o.chain.push_back(id);
          o.chain.push_back(b.vertex);
          tris.erase(tris.begin() + long(k));
          for (size_t c = 0; c + 1 < o.chain.size(); ++c) tris.push_back({w, o.chain[c], o.chain[c + 1]});
          k = tris.size();
          break;
        }
      }
    });
    for (auto& tr : tris) {
      if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) continue;
      o.indices.insert(o.indices.end(), tr.begin(), tr.end());
      o.group.push_back(group);
      o.region.push_back(region);
    }
  };

  // A triangle's corners, and the points on its edges computed from each edge's canonical
  // direction (lower welded id first), so both triangles on an edge get identical floats.
  struct TriangleFrame {
    const uint32_t* v;
    glm::dvec3 P[3], N[3];
    bool forward[3];  // edge k (corner k to k+1) runs in its canonical direction
    double local(int k, double s) const { return forward[k] ? s : 1 - s; }  // canonical <-> local
    glm::dvec3 pointOnEdge(int k, double sLocal) const {
      const double s = local(k, sLocal);
      const glm::dvec3& lo = forward[k] ? P[k] : P[(k + 1) % 3];
      const glm::dvec3& hi = forward[k] ? P[(k + 1) % 3] : P[k];
      return lo + (hi - lo) * s;
    }
    glm::dvec3 normalOnEdge(int k, double s) const {
      glm::dvec3 nn = N[k] * (1 - s) + N[(k + 1) % 3] * s;
      return glm::dot(nn, nn) > 0 ? glm::normalize(nn) : nn;
    }
  };
  auto frameOf = [&](size_t t) {
    TriangleFrame g;
    g.v = &out.indices[3 * t];
    for (int k = 0; k < 3; ++k) {
      g.P[k] = glm::dvec3(out.positions[g.v[k]]);
      g.N[k] = withNormals ? glm::dvec3(out.normals[g.v[k]]) : glm::dvec3(0.0);
      g.forward[k] = weld[g.v[k]] < weld[g.v[(k + 1) % 3]];
    }
    return g;
  };
  // The points neighbours put on edge k strictly between local parameters s0 and s1, into pts:
  // make(s) turns each into a vertex, called in the edge's canonical order; ordered from s0 to s1.
  auto extraFor = [&](const TriangleFrame& g, int k, double s0, double s1, const auto& make, EdgePoints& pts) {
    pts.clear();
    const auto [first, last] = edgePoints.find(edgeKey(g.v[k], g.v[(k + 1) % 3]));
    for (const double* it = first; it != last; ++it) {
      const double sc = *it;
      double s = g.local(k, sc);  // canonical -> local
      if (s > std::min(s0, s1) + 1e-7 && s < std::max(s0, s1) - 1e-7) pts.push_back({s, make(s)});
    }
    std::sort(pts.begin(), pts.end());
    if (s1 < s0) std::reverse(pts.begin(), pts.end());
  };

  // Refined triangle t's pieces as polygons of output vertices, through three callbacks:
  // vertex(compute, mergeUV) for a new vertex whose attributes compute() gives (the costly part:
  // a face's map and a closest point), keep(v, mergeUV) for an existing vertex, and
  // polygon(poly, group, region, extra). The calls depend on the geometry only, never on the
  // vertex ids the callbacks return, so two runs over a triangle make the same calls.
  auto refinedPieces = [&](size_t t, const auto& vertex, const auto& keep, const auto& polygon) {
    const TriangleFrame g = frameOf(t);
    const float pieceMergeUV = mergeUVOf(t);
    const glm::dvec3 n = triangleNormal(g.P[0], g.P[1], g.P[2]);
    const glm::dvec3 e1 = glm::normalize(g.P[1] - g.P[0]), e2 = glm::cross(n, e1);
    std::vector<Corner> poly;
    for (const Piece& piece : piecesOf(t)) {
      const uint32_t f = piece.face;
      const uint32_t region = f == UINT32_MAX ? triangleRegion[t] : regionOf[f];
      const int group = f == UINT32_MAX ? out.group[t] : int(groupOfRegion[region]);
      auto vertexAt = [&](const glm::dvec3& x) {
        return vertex([&] {
          // Barycentric of the point in the triangle, for its normal.
          const glm::dvec3 b = planeBarycentric(x, g.P[0], g.P[1], g.P[2]);
          glm::dvec3 nrm = g.N[0] * b.x + g.N[1] * b.y + g.N[2] * b.z;
          if (glm::dot(nrm, nrm) > 0) nrm = glm::normalize(nrm);
          const glm::dvec2 uv = f == UINT32_MAX ? glm::dvec2(out.uvs[g.v[0]]) * b.x + glm::dvec2(out.uvs[g.v[1]]) * b.y +
                                                      glm::dvec2(out.uvs[g.v[2]]) * b.z
                                                : (piece.feature == 7 ? faceUV(f, x) : featureUV(f, piece.feature, x));
          const float d = f == UINT32_MAX ? -1.0f
                                          : float(std::sqrt(closestPointOnTriangle(x, idx.corner(f, 0), idx.corner(f, 1),
                                                                                   idx.corner(f, 2)).distanceSquared));
          return NewVertex{glm::vec3(x), glm::vec3(nrm), glm::vec2(uv), d};
        }, pieceMergeUV);
      };
      poly.clear();
      for (const PiecePoint& p : piece.pts) {
        const int edge = p.edge;
        const double s = p.s;
        uint32_t id;
        if (edge >= 0 && (s <= 1e-9 || s >= 1 - 1e-9) && f == UINT32_MAX) id = keep(g.v[s <= 1e-9 ? edge : (edge + 1) % 3], pieceMergeUV);
        else if (edge >= 0 && s <= 1e-9) id = vertexAt(g.P[edge]);
        else if (edge >= 0 && s >= 1 - 1e-9) id = vertexAt(g.P[(edge + 1) % 3]);
        else if (edge >= 0) id = vertexAt(g.pointOnEdge(edge, s));
        else id = vertexAt(g.P[0] + e1 * p.q.x + e2 * p.q.y);
        poly.push_back({id, edge, s});
      }
      auto extra = [&](const Corner& a, const Corner& b, EdgePoints& pts) {
        // Both ends on one triangle edge: the neighbour's points between them belong here.
        int k;
        double sa, sb;
        if (!commonEdge(a.edge, a.s, b.edge, b.s, k, sa, sb)) { pts.clear(); return; }
        extraFor(g, k, sa, sb, [&](double s) { return vertexAt(g.pointOnEdge(k, s)); }, pts);
      };
      polygon(poly, group, region, extra);
    }
  };

  // Most triangles are unchanged: not refined, and no refined neighbour put points on their edges.
  auto unchanged = [&](size_t t) {
    if (needs[t]) return false;
    const uint32_t* v = &out.indices[3 * t];
    for (int k = 0; k < 3; ++k)
      if (edgePoints.has(edgeKey(v[k], v[(k + 1) % 3]))) return false;
    return true;
  };
  // Other unrefined triangle t through the same callbacks: its corners kept, and the points
  // refined neighbours put on its edges inserted (on its own linear UVs, so its texture does not
  // change).
  auto unrefinedTriangle = [&](size_t t, const auto& vertex, const auto& keep, const auto& polygon) {
    const TriangleFrame g = frameOf(t);
    const uint32_t* v = g.v;
    std::vector<Corner> poly;
    for (int k = 0; k < 3; ++k) poly.push_back({keep(v[k], kSameUV), k, 0.0});
    const float pieceMergeUV = mergeUVOf(t);
    auto extra = [&](const Corner& a, const Corner&, EdgePoints& pts) {
      const int k = a.edge;
      extraFor(g, k, 0.0, 1.0, [&](double s) {
        // The refined neighbour (built first) already has a vertex here on the exact map; when
        // this triangle's linear UV agrees with it as closely as pieces must to merge, the two
        // sides share it instead of leaving a crack in the UV map.
        return vertex([&] {
          const glm::dvec2 uv = glm::dvec2(out.uvs[v[k]]) * (1 - s) + glm::dvec2(out.uvs[v[(k + 1) % 3]]) * s;
          const float d = float(out.matchDistance[v[k]] * (1 - s) + out.matchDistance[v[(k + 1) % 3]] * s);
          return NewVertex{glm::vec3(g.pointOnEdge(k, s)), glm::vec3(g.normalOnEdge(k, s)), glm::vec2(uv), d};
        }, pieceMergeUV);
      }, pts);
    };
    polygon(poly, out.group[t], triangleRegion[t], extra);
  };
  auto rebuildTriangle = [&](size_t t, const auto& vertex, const auto& keep, const auto& polygon) {
    if (needs[t]) refinedPieces(t, vertex, keep, polygon);
    else unrefinedTriangle(t, vertex, keep, polygon);
  };

  // The rebuild in three passes over the triangles in output order (refined ones first, so the
  // unrefined ones find their vertices on shared edges), in blocks:
  //   a. in parallel, each triangle's requests to the vertex table, in the order it makes them:
  //      a vertex to keep, or a new one with its attributes (the costly part: face maps and
  //      closest points);
  //   b. one block at a time, in block order, the requests become vertex ids (deduplicated by
  //      position and UV, numbered in order of first request): the only step that needs the
  //      global order, run beside pass a (see resolveReady);
  //   c. in parallel, each triangle again with those ids, making its triangles.
  // A triangle's calls depend on its geometry only, never on the ids, so pass c repeats the
  // calls of pass a, and the output is the one a serial rebuild makes, for any thread count.
  std::vector<uint32_t> order = refined;
  order.reserve(nt);
  for (size_t t = 0; t < nt; ++t)
    if (!needs[t]) order.push_back(uint32_t(t));
  // A request: a kept vertex (kKept | its id), a new one (its index in the block's `created`),
  // or all three corners of an unchanged triangle (kUnchanged | the triangle), with the UV
  // tolerance it merges within; pass b replaces `ref` by the vertex id (unchanged triangles find
  // their corners' ids in `copied`). Ids and counts stay below 2^30.
  struct Request {
    uint32_t ref;
    float mergeUV;
  };
  constexpr uint32_t kKept = 0x80000000u, kUnchanged = 0x40000000u;
  struct Block {
    std::vector<Request> requests;
    std::vector<NewVertex> created;
    OutputBlock output;
    std::vector<std::pair<uint32_t, uint32_t>> kept;  // (output triangle in the block, triangle) of unchanged ones
  };
  // Blocks of 16 refined triangles (each is many pieces) or 512 others, so the threads share
  // the costly ones.
  std::vector<size_t> blockStart;
  const size_t refinedCount = refined.size();
  for (size_t i = 0; i < refinedCount; i += 16) blockStart.push_back(i);
  for (size_t i = refinedCount; i < nt; i += 512) blockStart.push_back(i);
  blockStart.push_back(nt);
  std::vector<Block> blocks(blockStart.size() - 1);
  auto trianglesOf = [&](size_t b) { return std::make_pair(blockStart[b], blockStart[b + 1]); };
  // Pass b of one block: its requests become vertex ids.
  auto resolveBlock = [&](Block& block) {
    for (Request& r : block.requests) {
      if (r.ref & kUnchanged) {
        const uint32_t* v = &out.indices[3 * size_t(r.ref & ~kUnchanged)];
        for (int k = 0; k < 3; ++k) keepVertex(v[k], r.mergeUV);
      } else {
        r.ref = (r.ref & kKept) ? keepVertex(r.ref & ~kKept, r.mergeUV) : addVertex(block.created[r.ref], UINT32_MAX, r.mergeUV);
      }
    }
    release(block.created);  // copied into the output: freed at once
  };
  // Pass b runs while pass a goes on: whenever the calling thread finishes a block, it resolves
  // every finished block in order from the first unresolved one. Blocks are resolved in block
  // order whatever the threads, so the ids are those of a serial rebuild; the serial pass hides
  // behind the parallel one, and only the blocks in flight hold their new vertices (all of them
  // at once were the transfer's memory peak where refinement adds much). Only the caller, so
  // that the vertex table and the new arrays stay in one core's cache: when any thread that
  // finished a block took the turn, they moved between the cores with it, and the resolution
  // took twice as long at 2 threads as at 1 (sydney_vox10000: 3.7-4.1 ms against 1.7 ms a
  // transfer; the two vCPUs here share no cache).
  std::vector<std::atomic<bool>> ready(blocks.size());  // value-initialized: false
  size_t resolved = 0;  // the caller's alone
  const std::thread::id caller = std::this_thread::get_id();
  auto resolveReady = [&] {
    if (std::this_thread::get_id() != caller) return;
    while (resolved < blocks.size() && ready[resolved].load(std::memory_order_acquire)) resolveBlock(blocks[resolved++]);
  };
  parallelFor(blocks.size(), ctx.options.threads, [&](size_t b) {
    Block& block = blocks[b];
    EdgePoints pts;
    const auto [first, last] = trianglesOf(b);
    for (size_t i = first; i < last; ++i) {
      if (unchanged(order[i])) {
        block.requests.push_back({kUnchanged | order[i], kSameUV});
        continue;
      }
      rebuildTriangle(
          order[i],
          [&](const auto& compute, float mergeUV) {
            block.requests.push_back({uint32_t(block.created.size()), mergeUV});
            block.created.push_back(compute());
            return 0u;
          },
          [&](uint32_t v, float mergeUV) {
            block.requests.push_back({kKept | v, mergeUV});
            return 0u;
          },
          [&](const std::vector<Corner>& poly, int, uint32_t, const auto& extra) {
            forEachEdge(poly, [&](const Corner& a, const Corner& b) { extra(a, b, pts); });
          });
    }
    ready[b].store(true, std::memory_order_release);
    resolveReady();
  }, 1);
  // What the caller found unfinished (the other thread's last blocks); the order is the same
  // either way.
  for (; resolved < blocks.size(); ++resolved) resolveBlock(blocks[resolved]);
  parallelFor(blocks.size(), ctx.options.threads, [&](size_t b) {
    Block& block = blocks[b];
    size_t used = 0;
    auto nextId = [&] { return block.requests[used++].ref; };
    const auto [first, last] = trianglesOf(b);
    for (size_t i = first; i < last; ++i) {
      const uint32_t t = order[i];
      if (!needs[t] && block.requests[used].ref == (kUnchanged | t)) {  // (unrefined ones always made a request)
        ++used;
        const uint32_t* v = &out.indices[3 * size_t(t)];
        const uint32_t a = copied[v[0]], b = copied[v[1]], c = copied[v[2]];
        if (a != b && b != c && a != c) {
          if (keepTargets && probed[t]) block.kept.push_back({uint32_t(block.output.group.size()), t});
          block.output.indices.insert(block.output.indices.end(), {a, b, c});
          block.output.group.push_back(out.group[t]);
          block.output.region.push_back(triangleRegion[t]);
        }
        continue;
      }
      rebuildTriangle(
          t, [&](const auto&, float) { return nextId(); }, [&](uint32_t, float) { return nextId(); },
          [&](const std::vector<Corner>& poly, int group, uint32_t region, const auto& extra) {
            triangulate(block.output, poly, group, region, extra);
          });
    }
    release(block.requests);
  }, 1);
  // The old output is read no more (`next` carries its statistics): freed before the new
  // triangles are gathered, which would otherwise be the transfer's peak (both outputs at once:
  // 9 MB more on the shoe last 100k -> 120k). Its vertex count is all that is left to report.
  const size_t oldVertexCount = out.positions.size();
  out = TransferResult{};  // (a move from an empty result frees every array)
  release(triangleRegion);
  size_t outputTriangles = 0;
  for (const Block& block : blocks) outputTriangles += block.output.group.size();
  next.indices.reserve(3 * outputTriangles);
  next.group.reserve(outputTriangles);
  nextRegion.reserve(outputTriangles);
  // An unchanged triangle (same corners, same positions) has the fit's targets refinement found.
  if (keepTargets) keepTargets->rowOf.assign(outputTriangles, UINT32_MAX);
  for (Block& block : blocks) {
    const OutputBlock& o = block.output;
    for (const auto& [local, t] : block.kept) keepTargets->rowOf[next.group.size() + local] = t;
    next.indices.insert(next.indices.end(), o.indices.begin(), o.indices.end());
    next.group.insert(next.group.end(), o.group.begin(), o.group.end());
    nextRegion.insert(nextRegion.end(), o.region.begin(), o.region.end());
    block.output = {};
  }
  next.stats.verticesAddedBySeams += next.positions.size() - oldVertexCount;
  next.stats.trianglesAddedBySeams += next.indices.size() / 3 - nt;
  out = std::move(next);
  triangleRegion.swap(nextRegion);
}

}  // namespace detail
}  // namespace uvp
