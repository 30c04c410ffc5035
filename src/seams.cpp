// Seams: the paper's first failure (its Figure 10). One UV per remesh vertex cannot be right
// inside a remesh triangle whose corners land in different parts of the UV atlas: the renderer
// interpolates across the gap between charts. We find the original's regions (parts of a chart
// reachable without crossing a seam edge) and either
//   split: give every remesh triangle all its corner UVs from one region, splitting vertices, or
//   cut:   split remesh triangles along the original's seams so each piece lies in one region.
#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <unordered_map>

#include "uvpreserve/closest_point.h"
#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

constexpr uint32_t kNoRegion = UINT32_MAX;

bool sameUV(const glm::vec2& a, const glm::vec2& b) {
  return std::abs(a.x - b.x) <= 1e-6f * (1 + std::abs(a.x)) && std::abs(a.y - b.y) <= 1e-6f * (1 + std::abs(a.y));
}

// Output vertices are created once per (kind, id, region) and numbered in creation order.
struct VertexKey {
  // 0 corner (id = target vertex), 1 edge crossing (id = edge*64+j), 2 centre (id = triangle),
  // 3 corner reached across a cut inside its region (split; id = target vertex)
  uint8_t kind;
  uint64_t id;
  uint32_t region;
  bool operator==(const VertexKey& o) const { return kind == o.kind && id == o.id && region == o.region; }
};
struct VertexKeyHash {
  size_t operator()(const VertexKey& k) const {
    return std::hash<uint64_t>()(k.id * 31 + k.kind) ^ (size_t(k.region) * 0x9E3779B97F4A7C15ull);
  }
};

// Accumulates output vertices; UVs of new vertices are computed afterwards, in parallel.
struct OutputBuilder {
  const SeamContext& ctx;
  TransferResult& out;
  std::unordered_map<VertexKey, uint32_t, VertexKeyHash> ids;
  // Most output vertices are remesh corners on the plain side (kind 0, region 0): looked up by
  // array rather than by hash, which is most of the serial work of building the output.
  std::vector<uint32_t> plainCorner;
  // A new vertex's UV comes from one original face's affine map (face != UINT32_MAX), or from
  // the nearest face of `region`.
  struct Pending { uint32_t vertex; uint32_t region; bool extend; uint32_t face; };
  std::vector<Pending> pending;
  bool withNormals;

  OutputBuilder(const SeamContext& c, TransferResult& r)
      : ctx(c), out(r), plainCorner(c.target.positions.size(), UINT32_MAX),
        withNormals(c.target.normals.size() == c.target.positions.size()) {
    // Room for the corners and some seam vertices, so the arrays rarely grow (and copy).
    const size_t expected = c.target.positions.size() + c.target.positions.size() / 8 + 16;
    out.positions.reserve(expected);
    if (withNormals) out.normals.reserve(expected);
    out.sourceVertex.reserve(expected);
    out.uvs.reserve(expected);
    out.matchDistance.reserve(expected);
    out.indices.reserve(c.target.indices.size() + c.target.indices.size() / 8 + 48);
    out.group.reserve(out.indices.capacity() / 3);
  }

  uint32_t add(const VertexKey& key, const glm::dvec3& p, const glm::dvec3& n, uint32_t source,
               const glm::dvec2* uv, float distance, bool extend, uint32_t face = UINT32_MAX) {
    const bool plain = key.kind == 0 && key.region == 0 && key.id < plainCorner.size();
    if (plain) {
      if (plainCorner[key.id] != UINT32_MAX) return plainCorner[key.id];
    } else if (auto it = ids.find(key); it != ids.end()) {
      return it->second;
    }
    uint32_t id = uint32_t(out.positions.size());
    if (plain) plainCorner[key.id] = id;
    else ids.emplace(key, id);
    out.positions.push_back(glm::vec3(p));
    if (withNormals) out.normals.push_back(glm::vec3(n));
    out.sourceVertex.push_back(source);
    out.uvs.push_back(uv ? glm::vec2(*uv) : glm::vec2(0.0f));
    out.matchDistance.push_back(distance);
    if (!uv) pending.push_back({id, key.region, extend, face});
    return id;
  }

  // A remesh corner on the plain side (the key add() gives it: kind 0, region 0), numbered now
  // as add() would number it, its attributes left for fillCorners: the serial loop that numbers
  // the output then only appends, and the attributes (reads scattered over the target and the
  // matches) are gathered in parallel.
  uint32_t addCornerLater(uint32_t corner) {
    if (const uint32_t id = plainCorner[corner]; id != UINT32_MAX) return id;
    const uint32_t id = uint32_t(out.positions.size());
    plainCorner[corner] = id;
    out.positions.emplace_back();
    if (withNormals) out.normals.emplace_back();
    out.sourceVertex.push_back(corner);
    out.uvs.emplace_back();
    out.matchDistance.push_back(0.0f);
    return id;
  }

  // The attributes of every corner addCornerLater numbered: what add() would have stored. (It
  // fills every plain corner: a builder that uses addCornerLater numbers its plain corners with
  // it alone, as buildCut does.)
  void fillCorners();

  // UV of region `region`'s map at p: the closest face of that region, with its affine map
  // extended beyond the face (unclamped barycentrics) when `extend`.
  void resolvePending() {
    const auto& regions = ctx.regions.ofTriangle;
    parallelFor(pending.size(), ctx.options.threads, [&](size_t i) {
      const Pending& pd = pending[i];
      glm::dvec3 p(out.positions[pd.vertex]);
      Match m;
      if (pd.face != UINT32_MAX) {
        const SurfaceIndex& idx = ctx.matcher.index();
        TrianglePoint cp = closestPointOnTriangle(p, idx.corner(pd.face, 0), idx.corner(pd.face, 1),
                                                  idx.corner(pd.face, 2));
        m.triangle = pd.face;
        m.barycentric = cp.barycentric;
        m.distance = std::sqrt(cp.distanceSquared);
      } else {
        m = ctx.matcher.matchIf(p, [&](uint32_t tri) { return regions[tri] == pd.region; });
      }
      if (!m.valid()) return;
      glm::dvec3 bary = m.barycentric;
      if (pd.extend) {
        const SurfaceIndex& idx = ctx.matcher.index();
        glm::dvec3 e = planeBarycentric(p, idx.corner(m.triangle, 0), idx.corner(m.triangle, 1),
                                        idx.corner(m.triangle, 2));
        // A sliver face would extrapolate wildly: keep the clamped point there.
        if (extendable(idx, m.triangle, e)) bary = e;
      }
      out.uvs[pd.vertex] = glm::vec2(interpolateUV(ctx.source, m.triangle, bary));
      out.matchDistance[pd.vertex] = float(m.distance);
    });
  }
};

// The original's junctions (Regions::junctions) bucketed in a uniform grid, for the question a
// triangle that seams cross three or more times asks: which junction lies over me?
class JunctionGrid {
 public:
  JunctionGrid(const std::vector<glm::dvec3>& points, double cell) : points_(points), cell_(cell > 0 ? cell : 1.0) {
    cells_.reserve(points.size());
    for (size_t i = 0; i < points.size(); ++i) cells_.push_back({key(cellOf(points[i])), uint32_t(i)});
    std::sort(cells_.begin(), cells_.end());
  }

  // A junction over triangle abc, projected onto its plane: of those whose projection lies inside
  // the triangle (clear of its edges) within the triangle's size of its plane, the one nearest
  // `near` (the first of equals, in the junctions' order). False when there is none.
  bool inside(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& near,
              glm::dvec3& at) const {
    if (points_.empty()) return false;
    const glm::dvec3 n = triangleNormal(a, b, c);
    if (glm::dot(n, n) == 0) return false;
    const double size = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    // Every junction passing the test below lies in this box (its projection is inside the
    // triangle, itself within `size` of the plane): the cells to read.
    const glm::dvec3 lo = glm::min(a, glm::min(b, c)) - size, hi = glm::max(a, glm::max(b, c)) + size;
    bool found = false;
    double nearest = 0;
    uint32_t nearestIndex = 0;
    auto consider = [&](const glm::dvec3& j, uint32_t index) {
      const double h = glm::dot(j - a, n);
      if (!(std::abs(h) <= size)) return;
      const glm::dvec3 q = j - n * h;
      const glm::dvec3 w = planeBarycentric(q, a, b, c);
      if (!(w.x > 1e-3 && w.y > 1e-3 && w.z > 1e-3)) return;
      // The cells are visited in an order of their own: ties go to the lower junction index.
      const double d = glm::length(q - near);
      if (!found || d < nearest || (d == nearest && index < nearestIndex)) found = true, nearest = d, nearestIndex = index, at = q;
    };
    const glm::ivec3 from = cellOf(lo), to = cellOf(hi);
    const double cells = double(to.x - from.x + 1) * double(to.y - from.y + 1) * double(to.z - from.z + 1);
    if (!(cells <= double(points_.size()))) {  // a triangle large against the cells: every junction
      for (size_t i = 0; i < points_.size(); ++i) consider(points_[i], uint32_t(i));
    } else {
      for (int x = from.x; x <= to.x; ++x)
        for (int y = from.y; y <= to.y; ++y)
          for (int z = from.z; z <= to.z; ++z) {
            const uint64_t k = key({x, y, z});
            for (auto it = std::lower_bound(cells_.begin(), cells_.end(), std::make_pair(k, 0u));
                 it != cells_.end() && it->first == k; ++it)
              consider(points_[it->second], it->second);
          }
    }
    return found;
  }

 private:
  glm::ivec3 cellOf(const glm::dvec3& p) const {
    // Clamped: a cell index must fit the key's 21 bits an axis (far outliers share the last cells).
    auto axis = [&](double x) {
      const double c = std::floor(x / cell_);
      return std::isfinite(c) ? int(std::clamp(c, -1048575.0, 1048575.0)) : 0;
    };
    return {axis(p.x), axis(p.y), axis(p.z)};
  }
  static uint64_t key(const glm::ivec3& c) {
    auto bits = [](int v) { return uint64_t(uint32_t(v + 1048576)) & 0x1FFFFF; };
    return (bits(c.x) << 42) | (bits(c.y) << 21) | bits(c.z);
  }
  const std::vector<glm::dvec3>& points_;
  double cell_;
  std::vector<std::pair<uint64_t, uint32_t>> cells_;
};

// Whether two original faces are on one side of every seam at a point: they share a region and
// their UV maps agree there, in every seam set (each face's affine maps extended beyond it). The
// second test also catches a cut inside one chart (a cylinder unrolled into one rectangle), which
// region ids alone cannot see.
class SeamContinuity {
 public:
  explicit SeamContinuity(const SeamContext& ctx)
      : ctx_(ctx), idx_(ctx.index), sets_(seamUVSets(ctx.source)),
        uvDiam_(sets_.size(), std::vector<double>(ctx.index.triangleCount())) {
    // Per original face: its UV diameter in each seam set (how far UVs move across it), and the
    // mean edge length. (The lengths in parallel, the perimeters summed in triangle order on one
    // thread: the same sum for any thread count.)
    std::vector<double> perimeter(idx_.triangleCount());
    parallelFor(idx_.triangleCount(), ctx.options.threads, [&](size_t t) {
      const uint32_t* v = &ctx.source.indices[3 * t];
      for (size_t k = 0; k < sets_.size(); ++k) {
        const std::vector<glm::vec2>& uv = *sets_[k];
        glm::dvec2 a(uv[v[0]]), b(uv[v[1]]), c(uv[v[2]]);
        uvDiam_[k][t] = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
      }
      const uint32_t f = uint32_t(t);
      perimeter[t] = glm::length(idx_.corner(f, 1) - idx_.corner(f, 0)) +
                     glm::length(idx_.corner(f, 2) - idx_.corner(f, 1)) + glm::length(idx_.corner(f, 0) - idx_.corner(f, 2));
    }, 1024);
    for (double p : perimeter) meanEdge_ += p;
    meanEdge_ /= std::max<double>(1, 3.0 * idx_.triangleCount());
    for (const glm::dvec3& bound : {idx_.boundsMin(), idx_.boundsMax()})
      for (int axis = 0; axis < 3; ++axis) coordinateScale_ = std::max(coordinateScale_, std::abs(bound[axis]));
  }

  bool operator()(uint32_t f, uint32_t g, const glm::dvec3& p) const {
    if (f == g) return true;
    const auto& regionOf = ctx_.regions.ofTriangle;
    if (regionOf[f] != regionOf[g]) return false;
    return mapsAgree(f, g, p, [&](size_t k, const glm::dvec2& uf, const glm::dvec2& ug) {
      return glm::length(uf - ug) <= 0.5 * std::max(uvDiam_[k][f], uvDiam_[k][g]) + 1e-12;
    });
  }

  // Whether the two faces' maps give p the same UVs, in every seam set, to float rounding (the
  // regions' test of UVs at a shared vertex, computeRegions' sameUV).
  bool sameAt(uint32_t f, uint32_t g, const glm::dvec3& p) const {
    if (f == g) return true;
    return mapsAgree(f, g, p, [](size_t, const glm::dvec2& uf, const glm::dvec2& ug) {
      return sameUV(glm::vec2(uf), glm::vec2(ug));
    });
  }

  // The original's mean edge length.
  double meanEdge() const { return meanEdge_; }
  // A point this close to a face lies on it: 1e-7 of the mean edge and 1e-9 of the coordinates'
  // magnitude (room for double rounding there).
  double tieTolerance() const { return 1e-7 * meanEdge_ + 1e-9 * coordinateScale_; }
  // Spacing of the samples along a remesh line: half the mean edge, so a seam that enters and
  // leaves the line between two samples is still seen.
  double spacing() const { return std::max(meanEdge_ * 0.5, 1e-12); }

 private:
  // agree(set, f's UV, g's UV) for each seam set, both faces' affine maps evaluated at p (each
  // face's plane barycentrics computed once for every set); false at the first set that fails.
  template <typename Agree>
  bool mapsAgree(uint32_t f, uint32_t g, const glm::dvec3& p, const Agree& agree) const {
    const glm::dvec3 wf = planeBarycentric(p, idx_.corner(f, 0), idx_.corner(f, 1), idx_.corner(f, 2));
    const glm::dvec3 wg = planeBarycentric(p, idx_.corner(g, 0), idx_.corner(g, 1), idx_.corner(g, 2));
    for (size_t k = 0; k < sets_.size(); ++k)
      if (!agree(k, interpolateUV(*sets_[k], ctx_.source.indices, f, wf), interpolateUV(*sets_[k], ctx_.source.indices, g, wg)))
        return false;
    return true;
  }

  const SeamContext& ctx_;
  const SurfaceIndex& idx_;
  std::vector<const std::vector<glm::vec2>*> sets_;
  std::vector<std::vector<double>> uvDiam_;
  double meanEdge_ = 0, coordinateScale_ = 0;
};

std::vector<uint32_t> regionGroups(const SeamContext& ctx) {
  std::vector<uint32_t> g(ctx.regions.count, 0);
  for (size_t t = 0; t < ctx.regions.ofTriangle.size(); ++t)
    g[ctx.regions.ofTriangle[t]] = ctx.source.group.empty() ? 0 : uint32_t(ctx.source.group[t]);
  return g;
}

std::vector<uint32_t> vertexRegions(const SeamContext& ctx) {
  std::vector<uint32_t> r(ctx.vertexMatches.size(), kNoRegion);
  for (size_t v = 0; v < r.size(); ++v)
    if (ctx.vertexMatches[v].valid()) r[v] = ctx.regions.ofTriangle[ctx.vertexMatches[v].triangle];
  return r;
}

glm::dvec2 vertexUV(const SeamContext& ctx, uint32_t v) {
  const Match& m = ctx.vertexMatches[v];
  return m.valid() ? interpolateUV(ctx.source, m.triangle, m.barycentric) : glm::dvec2(0.0);
}

float vertexDistance(const SeamContext& ctx, uint32_t v) {
  const Match& m = ctx.vertexMatches[v];
  return m.valid() ? float(m.distance) : -1.0f;
}

void OutputBuilder::fillCorners() {
  const TargetMesh& target = ctx.target;
  parallelFor(plainCorner.size(), ctx.options.threads, [&](size_t corner) {
    const uint32_t id = plainCorner[corner];
    if (id == UINT32_MAX) return;
    out.positions[id] = target.positions[corner];
    if (withNormals) out.normals[id] = target.normals[corner];
    out.uvs[id] = glm::vec2(vertexUV(ctx, uint32_t(corner)));
    out.matchDistance[id] = vertexDistance(ctx, uint32_t(corner));
  });
}

void finish(const SeamContext& ctx, TransferResult& out) {
  out.stats.verticesAddedBySeams = out.positions.size() - ctx.target.positions.size();
  out.stats.trianglesAddedBySeams = out.indices.size() / 3 - ctx.target.indices.size() / 3;
}

}  // namespace

double insetMargin(const TargetMesh& target, const SurfaceIndex& index, double maxDistance) {
  // The points just inside an edge's ends lie kSeamInset of its length from them (give or take a
  // rounding of the coordinates): the longest edge bounds them all. (One margin for every vertex:
  // it is a few ten-thousandths of an edge, which adds next to nothing to a walk.)
  // (Squared lengths compared, one root taken: the same longest length.)
  double longestSquared = 0;
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = target.indices[t + size_t(k)], b = target.indices[t + size_t(k + 1) % 3];
      const glm::dvec3 d = glm::dvec3(target.positions[b]) - glm::dvec3(target.positions[a]);
      longestSquared = std::max(longestSquared, glm::dot(d, d));
    }
  const double longest = std::sqrt(longestSquared);
  double scale = 0;
  for (const glm::dvec3& bound : {index.boundsMin(), index.boundsMax()})
    for (int axis = 0; axis < 3; ++axis) scale = std::max(scale, std::abs(bound[axis]));
  for (const glm::vec3& p : target.positions)
    for (int axis = 0; axis < 3; ++axis) scale = std::max(scale, double(std::abs(p[axis])));
  // matchAround's test reaches twice the points' distance beyond the nearest face, grown by 1e-9
  // of itself and of the coordinates' magnitude: covered here with room to spare. (matchAround
  // checks that it is; a margin too small would only make it search as before.)
  return 2 * kSeamInset * longest * (1 + 1e-6) + 2e-9 * (maxDistance + scale);
}

Regions computeRegions(const SourceSurface& s) {
  Regions regions;
  const size_t triCount = s.indices.size() / 3;
  // Weld by exact position: glTF splits vertices along seams, the surface is still connected.
  size_t weldCount = 0;
  const std::vector<uint32_t> weld = weldPositions(s.positions, weldCount);
  UnionFind uf(triCount);
  auto groupOf = [&](uint32_t t) { return s.group.empty() ? 0 : s.group[t]; };
  const std::vector<const std::vector<glm::vec2>*> sets = seamUVSets(s);
  // A corner's UVs in one set at the edge's lower and upper (welded) end.
  auto uvsAt = [&](const std::vector<glm::vec2>& uv, uint32_t c) {
    const uint32_t a = s.indices[c], b = s.indices[c - c % 3 + (c % 3 + 1) % 3];
    return weld[a] < weld[b] ? std::make_pair(uv[a], uv[b]) : std::make_pair(uv[b], uv[a]);
  };
  {
    std::vector<uint32_t> corners;
    forEachCornerEdge(s.indices, weld, weldCount, true, corners, [&](uint32_t, uint32_t, uint32_t first, uint32_t last) {
      // Two faces on an edge are in one region when every set's UVs agree at both ends (no seam).
      for (uint32_t a = first; a < last; ++a)
        for (uint32_t b = a + 1; b < last; ++b) {
          const uint32_t ca = corners[a], cb = corners[b];
          if (groupOf(ca / 3) != groupOf(cb / 3)) continue;
          bool same = true;
          for (size_t k = 0; k < sets.size() && same; ++k) {
            const auto ua = uvsAt(*sets[k], ca), ub = uvsAt(*sets[k], cb);
            same = sameUV(ua.first, ub.first) && sameUV(ua.second, ub.second);
          }
          if (same) uf.unite(ca / 3, cb / 3);
        }
    });
  }
  // Whether two vertices carry the same UVs in every set.
  auto sameUVs = [&](uint32_t a, uint32_t b) {
    for (const auto* set : sets)
      if (!sameUV((*set)[a], (*set)[b])) return false;
    return true;
  };
  // The junctions: welded positions whose vertices carry three or more distinct UVs.
  {
    std::vector<uint32_t> start(weldCount + 1, 0), members(s.positions.size());
    for (uint32_t w : weld) ++start[w + 1];
    for (size_t w = 0; w < weldCount; ++w) start[w + 1] += start[w];
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (size_t v = 0; v < weld.size(); ++v) members[fill[weld[v]]++] = uint32_t(v);
    // Weld ids follow first appearance (weldPositions), so the junctions come in the order of
    // their first vertex.
    for (size_t w = 0; w < weldCount; ++w) {
      if (start[w + 1] - start[w] < 3) continue;
      int distinct = 0;
      for (uint32_t i = start[w]; i < start[w + 1] && distinct < 3; ++i) {
        bool seen = false;
        for (uint32_t j = start[w]; j < i && !seen; ++j) seen = sameUVs(members[i], members[j]);
        distinct += seen ? 0 : 1;
      }
      if (distinct >= 3) regions.junctions.push_back(glm::dvec3(s.positions[members[start[w]]]));
    }
  }
  regions.ofTriangle.resize(triCount);
  std::vector<uint32_t> compact(triCount, kNoRegion);
  for (size_t t = 0; t < triCount; ++t) {
    uint32_t root = uf.find(uint32_t(t));
    if (compact[root] == kNoRegion) compact[root] = regions.count++;
    regions.ofTriangle[t] = compact[root];
  }
  return regions;
}

void buildSplit(const SeamContext& ctx, TransferResult& out, std::vector<uint32_t>& triangleRegion) {
  triangleRegion.clear();
  const auto& target = ctx.target;
  const std::vector<uint32_t> vreg = vertexRegions(ctx);
  const std::vector<uint32_t> groups = regionGroups(ctx);
  OutputBuilder builder(ctx, out);
  double scale = 1e-6 * glm::length(ctx.index.boundsMax() - ctx.index.boundsMin());
  // The region under each triangle's centre (in parallel: a search each): the triangle's region.
  // Its corners lie on seams wherever the remesh follows them (a remesh whose vertices are the
  // original's: each corner's own match is either side's), and a vote of the corners' regions
  // then picks a neighbouring chart for a triangle with two corners on its seam (the original as
  // its own remesh: jeep_dec35 20% of samples over 1 texel, against 0.99% by the centre; on the
  // shared pairs the centre is better on all 15, jeep_vox30k_dec 49% -> 32%).
  //
  // A region may also hold a cut of its own (a cylinder's chart, unrolled into one rectangle: the
  // faces either side of its wrap-around edge are one region, their UVs a period apart), which
  // region ids cannot see: a triangle across it would take the corners' own UVs and smear the
  // whole texture (the paper's Figure 10). So the line from the centre to each corner is walked
  // as the cut samples a remesh edge; where the UV maps break along it (and the corner's own map
  // disagrees with the last face before the break), the corner takes the map of that face,
  // extended to it. A corner in another chart is reached the same way (the chart's face nearest
  // to the corner, used before, can lie across a cut of its own or far along the chart: the walk
  // is better on 14 of the 15 shared pairs, e.g. jeep_dec35 58.3% -> 54.7% of samples over 1
  // texel with the point fit, and on sydney_dec35 61.3% -> 62.4%).
  const SeamContinuity continuous(ctx);
  const double spacing = continuous.spacing();
  const double tieTolerance = continuous.tieTolerance();
  const SurfaceIndex& idx = ctx.index;
  const auto& regionOf = ctx.regions.ofTriangle;
  std::vector<uint32_t> centreRegion(target.indices.size() / 3, kNoRegion);
  std::vector<std::array<uint32_t, 3>> acrossFace(target.indices.size() / 3, {UINT32_MAX, UINT32_MAX, UINT32_MAX});
  parallelFor(centreRegion.size(), ctx.options.threads, [&](size_t tri) {
    glm::dvec3 P[3];
    for (int k = 0; k < 3; ++k) P[k] = glm::dvec3(target.positions[target.indices[3 * tri + size_t(k)]]);
    const glm::dvec3 centre = (P[0] + P[1] + P[2]) / 3.0, n = triangleNormal(P[0], P[1], P[2]);
    const Match m = ctx.matcher.match(centre, n);
    if (!m.valid()) return;
    centreRegion[tri] = regionOf[m.triangle];
    for (int k = 0; k < 3; ++k) {
      const Match& own = ctx.vertexMatches[target.indices[3 * tri + size_t(k)]];
      if (!own.valid() || own.triangle == m.triangle) continue;
      // Whether the corner's own map continues face f's there. A corner on the original (a remesh
      // keeping its vertices) lies on both faces, whose maps then agree at it exactly unless a
      // seam passes there: a jump at a seam vertex smaller than half the faces' UV diameter
      // passes the continuity test, which is made for the walk's neighbouring samples.
      auto ownContinues = [&](uint32_t f) {
        if (own.distance <= tieTolerance &&
            closestPointOnTriangle(P[k], idx.corner(f, 0), idx.corner(f, 1), idx.corner(f, 2)).distanceSquared <=
                tieTolerance * tieTolerance)
          return continuous.sameAt(f, own.triangle, P[k]);
        return continuous(f, own.triangle, P[k]);
      };
      const int steps = int(std::clamp(std::ceil(glm::length(P[k] - centre) / spacing), 1.0, 32.0));
      uint32_t previous = m.triangle;
      for (int i = 1; i <= steps; ++i) {
        const glm::dvec3 p = centre + (P[k] - centre) * (double(i) / steps);
        const Match s = i == steps ? own : ctx.matcher.match(p, n);
        if (!s.valid()) continue;
        // (At the last step s is the corner's own match: the break is its own test.)
        const bool last = i == steps;
        if (last ? !ownContinues(previous) : !continuous(previous, s.triangle, p)) {
          if (last || !ownContinues(previous)) acrossFace[tri][size_t(k)] = previous;
          break;
        }
        previous = s.triangle;
      }
    }
  });
  for (size_t t = 0; t + 2 < target.indices.size(); t += 3) {
    const uint32_t* v = &target.indices[t];
    glm::dvec3 nT = triangleNormal(glm::dvec3(target.positions[v[0]]), glm::dvec3(target.positions[v[1]]),
                                   glm::dvec3(target.positions[v[2]]));
    // Where the centre has no match (beyond --max-distance), a vote: corners close to the
    // original and facing the same way count most.
    uint32_t chosen = centreRegion[t / 3];
    const bool byCentre = chosen != kNoRegion;
    double bestWeight = -1;
    for (int k = 0; k < 3 && !byCentre; ++k) {
      uint32_t r = vreg[v[k]];
      if (r == kNoRegion) continue;
      double w = 0;
      for (int j = 0; j < 3; ++j) {
        if (vreg[v[j]] != r) continue;
        const Match& m = ctx.vertexMatches[v[j]];
        double facing = glm::clamp(glm::dot(nT, ctx.matcher.faceNormal(m.triangle)), 0.05, 1.0);
        w += facing / (m.distance + scale);
      }
      if (w > bestWeight || (w == bestWeight && r < chosen)) { bestWeight = w; chosen = r; }
    }
    uint32_t tri[3];
    for (int k = 0; k < 3; ++k) {
      uint32_t r = chosen == kNoRegion ? kNoRegion : chosen;
      glm::dvec3 p(target.positions[v[k]]);
      glm::dvec3 n = builder.withNormals ? glm::dvec3(target.normals[v[k]]) : glm::dvec3(0.0);
      if (const uint32_t face = acrossFace[t / 3][size_t(k)]; face != UINT32_MAX) {
        tri[k] = builder.add({uint8_t(vreg[v[k]] == r ? 3 : 0), v[k], r}, p, n, v[k], nullptr, -1.0f, true, face);
      } else if (vreg[v[k]] == r || r == kNoRegion) {
        glm::dvec2 uv = vertexUV(ctx, v[k]);
        tri[k] = builder.add({0, v[k], r}, p, n, v[k], &uv, vertexDistance(ctx, v[k]), false);
      } else {
        tri[k] = builder.add({0, v[k], r}, p, n, v[k], nullptr, -1.0f, true);
      }
    }
    out.indices.insert(out.indices.end(), tri, tri + 3);
    out.group.push_back(chosen == kNoRegion ? 0 : int(groups[chosen]));
    triangleRegion.push_back(chosen);
  }
  builder.resolvePending();
  finish(ctx, out);
}

void buildCut(const SeamContext& ctx, TransferResult& out, std::vector<uint32_t>& triangleRegion) {
  triangleRegion.clear();
  const auto& target = ctx.target;
  const auto& regionOf = ctx.regions.ofTriangle;
  const SurfaceIndex& idx = ctx.index;
  const std::vector<uint32_t> groups = regionGroups(ctx);
  const bool withNormals = target.normals.size() == target.positions.size();

  const SeamContinuity continuous(ctx);
  const double meanEdge = continuous.meanEdge();
  // Sample spacing along remesh edges: half the original's mean edge length, so a seam that
  // enters and leaves an edge between its ends is still seen.
  const double spacing = continuous.spacing();

  // A point this close to an edge two faces share lies on it (onSide's tie): the bisection's
  // tolerance for a crossing, and room for double rounding at the coordinates' magnitude. (A
  // remesh whose vertices are the original's, a UV-stripped copy or a decimation, puts its edges
  // on the original's within about 1e-16 of them. One whose floats were rounded otherwise, by
  // baking a transform, is off by about 1e-7 of them: no tie, its edges are sampled as any
  // other's. A tolerance that wide would also swallow the seams between faces closer than that
  // together, as a mirrored model's halves meeting at the mirror plane are.)
  const double tieTolerance = continuous.tieTolerance();
  // Face `found` (the closest to p), or, when a face on `side`'s side of the seams is as close and
  // p lies on an edge both faces share (a tie), that one: a point on a seam edge lies on both
  // sides, and an edge that runs along a seam (a remesh whose edges are the original's) must not
  // be seen crossing it wherever rounding picks the other side's face. Two faces that overlap (a
  // mirrored model's halves, both reaching a little past the mirror plane) are no tie: p lies
  // inside both, and the closest stays. Nor is a point off the surface over a convex seam edge,
  // where both faces' closest points are that edge: the crossing lies between (bracketCrossing's
  // planes). (The other side's search only where `found` lies across a seam from `side`.)
  // (farFromFound: p's distance from `found` where the caller knows it, else -1; well beyond the
  // tie's tolerance, the answer is `found` without a test.)
  auto onSide = [&](const glm::dvec3& p, uint32_t found, uint32_t side, double farFromFound = -1) {
    if (farFromFound > 2 * tieTolerance) return found;
    if (found == UINT32_MAX || side == UINT32_MAX || continuous(side, found, p)) return found;
    auto closestOn = [&](uint32_t f) { return closestPointOnTriangle(p, idx.corner(f, 0), idx.corner(f, 1), idx.corner(f, 2)); };
    // Whether the closest point lies on the face's boundary (within the tolerance of its edges).
    auto onBoundary = [&](uint32_t f, const TrianglePoint& cp) {
      const glm::dvec3 c[3] = {idx.corner(f, 0), idx.corner(f, 1), idx.corner(f, 2)};
      const double twiceArea = glm::length(glm::cross(c[1] - c[0], c[2] - c[0]));
      for (int i = 0; i < 3; ++i) {
        const double opposite = glm::length(c[(i + 2) % 3] - c[(i + 1) % 3]);
        if (!(opposite > 0) || cp.barycentric[i] * twiceArea <= tieTolerance * opposite) return true;
      }
      return false;
    };
    const TrianglePoint atFound = closestOn(found);
    const double distance = std::sqrt(atFound.distanceSquared);
    if (distance > tieTolerance || !onBoundary(found, atFound)) return found;
    auto ties = [&](uint32_t f) {
      const TrianglePoint cp = closestOn(f);
      return std::sqrt(cp.distanceSquared) <= distance + tieTolerance && glm::length(cp.point - atFound.point) <= tieTolerance &&
             onBoundary(f, cp);
    };
    if (ties(side)) return side;  // (`side` itself first: no search)
    const uint32_t sideRegion = regionOf[side];
    const Match tie = ctx.matcher.matchIf(
        p, [&](uint32_t f) { return regionOf[f] == sideRegion && continuous(side, f, p); }, distance + tieTolerance);
    return tie.valid() && ties(tie.triangle) ? tie.triangle : found;
  };

  // Unique undirected edges of the target (degenerate ones too: every corner needs its edge).
  CornerEdges edges = groupCornerEdges(target.indices, {}, target.positions.size(), false);
  // (Only the ends of each edge and each corner's edge are read below: the corners grouped by
  // edge go now, before the output grows beside them.)
  release(edges.corners);
  release(edges.edgeStart);
  const std::vector<uint32_t>& triEdges = edges.edgeOfCorner;

  // Where each edge crosses a seam: sample the closest face along it (lo -> hi), then bisect
  // every discontinuity down to a tiny fraction of the edge.
  struct Crossing { double t; uint32_t before, after; };  // faces on either side
  std::vector<std::pair<uint32_t, uint32_t>> edgeEnds(edges.edgeCount(), {UINT32_MAX, UINT32_MAX});
  // An edge's sample points lie along it, and only their closest faces are wanted.
  auto sampleLine = [&](size_t e, glm::dvec3& a, glm::dvec3& b, glm::dvec3& n) {
    const uint32_t lo = edges.lo[e], hi = edges.hi[e];
    if (!ctx.vertexMatches[lo].valid() || !ctx.vertexMatches[hi].valid()) return false;
    a = glm::dvec3(target.positions[lo]), b = glm::dvec3(target.positions[hi]);
    n = ctx.targetNormals[lo] + ctx.targetNormals[hi];
    if (glm::dot(n, n) > 0) n = glm::normalize(n);
    return true;
  };
  // The faces just inside the edges' ends (at kSeamInset of the edge from each end: a vertex lying on a seam
  // belongs to both sides, and each edge sees its own side), found vertex by vertex: the points
  // just inside the ends of a vertex's edges lie together, and one walk of the index (a batch)
  // serves them all. insetFace[2e] is edge e's face near its lo end, [2e + 1] near hi.
  std::vector<uint32_t> insetFace(2 * edges.edgeCount(), UINT32_MAX);
  {
    const size_t nv = target.positions.size();
    std::vector<uint32_t> endStart(nv + 1, 0), endsAt(2 * edges.edgeCount());
    for (size_t e = 0; e < edges.edgeCount(); ++e) ++endStart[edges.lo[e] + 1], ++endStart[edges.hi[e] + 1];
    for (size_t v = 0; v < nv; ++v) endStart[v + 1] += endStart[v];
    {
      std::vector<uint32_t> fill(endStart.begin(), endStart.end() - 1);
      for (size_t e = 0; e < edges.edgeCount(); ++e) {
        endsAt[fill[edges.lo[e]]++] = uint32_t(2 * e);
        endsAt[fill[edges.hi[e]]++] = uint32_t(2 * e + 1);
      }
    }
    // Blocks of vertices, so the scratch arrays serve many.
    constexpr size_t kBlock = 256;
    parallelFor((nv + kBlock - 1) / kBlock, ctx.options.threads, [&](size_t block) {
      std::vector<glm::dvec3> points, normals;
      std::vector<uint32_t> which;
      std::vector<Match> found;
      for (size_t v = block * kBlock; v < std::min(nv, (block + 1) * kBlock); ++v) {
        points.clear(), normals.clear(), which.clear();
        const glm::dvec3 centre(target.positions[v]);
        double radius = 0;
        for (uint32_t i = endStart[v]; i < endStart[v + 1]; ++i) {
          const uint32_t end = endsAt[i];
          glm::dvec3 a, b, n;
          if (!sampleLine(end / 2, a, b, n)) continue;
          points.push_back(a + (b - a) * ((end & 1) ? 1 - kSeamInset : kSeamInset));
          normals.push_back(n);
          which.push_back(end);
          radius = std::max(radius, glm::length(points.back() - centre));
        }
        found.resize(points.size());
        const Match& own = ctx.vertexMatches[v];
        // (vertexAlone speaks of the vertex's own match, the hint; a match filled from a neighbour
        // is never marked alone.)
        const bool alone = !ctx.vertexAlone.empty() && ctx.vertexAlone[v];
        ctx.matcher.matchAround(centre, radius, own.valid() ? own.triangle : UINT32_MAX, points.data(), normals.data(),
                                points.size(), found.data(), alone ? ctx.insetMargin : -1.0);
        for (size_t i = 0; i < found.size(); ++i)
          if (found[i].valid()) insetFace[which[i]] = found[i].triangle;
      }
    }, 1);
  }
  // Narrows [tl, th] (tl on fl's side, th across the seam on fh) to a bracket of half the
  // bisection's tolerance around a plane through the edge fl and fh share, when one of the
  // candidate planes brackets the switch (checked by two searches, with the bisection's rules:
  // an unmatched point counts as fl's side), and returns true; else leaves them as they are.
  auto bracketCrossing = [&](const glm::dvec3& a, const glm::dvec3& b, double& tl, uint32_t& fl, double& th,
                             uint32_t& fh, const auto& faceAt) {
    if (fl == UINT32_MAX || fh == UINT32_MAX || fl == fh) return false;
    int shared[2], ns = 0;
    for (int i = 0; i < 3 && ns < 2; ++i)
      for (int j = 0; j < 3; ++j)
        if (idx.corner(fl, i) == idx.corner(fh, j)) { shared[ns++] = i; break; }
    if (ns != 2) return false;
    const double len = glm::length(b - a);
    if (!(len > 0)) return false;
    const double half = 0.25e-7 * meanEdge / len;  // the bracket is half the tolerance wide
    const glm::dvec3 p0 = idx.corner(fl, shared[0]), d = idx.corner(fl, shared[1]) - p0;
    const glm::dvec3 &nf = ctx.matcher.faceNormal(fl), &ng = ctx.matcher.faceNormal(fh);
    const glm::dvec3 directions[3] = {nf + ng, nf, ng};
    for (const glm::dvec3& v : directions) {
      const glm::dvec3 m = glm::cross(d, v);
      const double den = glm::dot(b - a, m);
      if (glm::dot(m, m) == 0 || den == 0) continue;
      const double tc = glm::dot(p0 - a, m) / den;
      const double lo = tc - half, hi = tc + half;
      if (!(lo > tl && hi < th)) continue;
      const uint32_t fLo = faceAt(lo, fl);
      if (fLo != UINT32_MAX && !continuous(fl, fLo, a + (b - a) * lo)) continue;
      const uint32_t left = fLo != UINT32_MAX ? fLo : fl;
      const uint32_t fHi = faceAt(hi, left);
      if (fHi == UINT32_MAX || continuous(left, fHi, a + (b - a) * hi)) continue;
      tl = lo, fl = left, th = hi, fh = fHi;
      return true;
    }
    return false;
  };
  auto sampleEdge = [&](size_t e, std::vector<Crossing>& list) {
    const uint32_t lo = edges.lo[e], hi = edges.hi[e];
    const Match &ma = ctx.vertexMatches[lo], &mb = ctx.vertexMatches[hi];
    glm::dvec3 a, b, n;
    if (!sampleLine(e, a, b, n)) return;
    auto at = [&](double t) { return a + (b - a) * t; };
    // The face at t, on `side`'s side of the seams where that is a tie (onSide).
    auto faceAt = [&](double t, uint32_t side) {
      const glm::dvec3 p = at(t);
      const Match m = ctx.matcher.match(p, n);
      return m.valid() ? onSide(p, m.triangle, side, m.distance) : UINT32_MAX;
    };
    const int steps = int(std::clamp(std::ceil(glm::length(b - a) / spacing), 1.0, 32.0));
    const uint32_t fa = insetFace[2 * e], fb = insetFace[2 * e + 1];
    edgeEnds[e] = {fa != UINT32_MAX ? fa : ma.triangle, fb != UINT32_MAX ? fb : mb.triangle};
    // (At most 33 entries: steps <= 32. On the stack: an allocation per edge was a measurable
    // part of the sampling.)
    struct { double t; uint32_t face; } seq[34];
    size_t seqSize = 0;
    seq[seqSize++] = {0.0, edgeEnds[e].first};
    for (int i = 1; i < steps; ++i) {
      double t = double(i) / steps;
      uint32_t f = faceAt(t, seq[seqSize - 1].face);
      if (f != UINT32_MAX) seq[seqSize++] = {t, f};
    }
    // The face just inside the hi end, on the last sample's side when it is as close.
    if (fb != UINT32_MAX) edgeEnds[e].second = onSide(at(1 - kSeamInset), fb, seq[seqSize - 1].face);
    seq[seqSize++] = {1.0, edgeEnds[e].second};
    for (size_t i = 0; i + 1 < seqSize && list.size() < 32; ++i) {
      double tl = seq[i].t;
      uint32_t fl = seq[i].face;
      const double tEnd = seq[i + 1].t;
      const uint32_t fEnd = seq[i + 1].face;
      while (!continuous(fl, fEnd, at(tEnd)) && list.size() < 32) {
        double th = tEnd;
        uint32_t fh = fEnd;
        // Each new pair of faces the bisection reaches is first tried by bracketCrossing: a couple
        // of searches instead of the bisection's twenty-odd down to the tolerance.
        std::pair<uint32_t, uint32_t> tried(UINT32_MAX, UINT32_MAX);
        for (int it = 0; it < 40 && (th - tl) * glm::length(b - a) > 1e-7 * meanEdge; ++it) {
          if (std::make_pair(fl, fh) != tried) {
            tried = {fl, fh};
            if (bracketCrossing(a, b, tl, fl, th, fh, faceAt)) break;
          }
          double mid = 0.5 * (tl + th);
          uint32_t fm = faceAt(mid, fl);
          if (fm == UINT32_MAX || continuous(fl, fm, at(mid))) { tl = mid; if (fm != UINT32_MAX) fl = fm; }
          else { th = mid; fh = fm; }
        }
        list.push_back({0.5 * (tl + th), fl, fh});
        tl = th;
        fl = fh;
      }
    }
  };
  // Gathered per block of edges, in edge order, then laid out flat (deterministic for any thread
  // count): a vector per edge would be fresh memory for each of the many edges crossing nothing.
  constexpr size_t kEdgeBlock = 64;
  const size_t edgeBlocks = (edges.edgeCount() + kEdgeBlock - 1) / kEdgeBlock;
  std::vector<std::vector<Crossing>> blockCrossings(edgeBlocks);
  std::vector<uint32_t> crossingStart(edges.edgeCount() + 1, 0);  // counts, then where each edge's crossings begin
  parallelFor(edgeBlocks, ctx.options.threads, [&](size_t block) {
    std::vector<Crossing> list;
    for (size_t e = block * kEdgeBlock; e < std::min(edges.edgeCount(), (block + 1) * kEdgeBlock); ++e) {
      list.clear();
      sampleEdge(e, list);
      crossingStart[e + 1] = uint32_t(list.size());
      blockCrossings[block].insert(blockCrossings[block].end(), list.begin(), list.end());
    }
  }, 1);
  for (size_t e = 0; e < edges.edgeCount(); ++e) crossingStart[e + 1] += crossingStart[e];
  std::vector<Crossing> crossings;
  crossings.reserve(crossingStart.back());
  for (const auto& b : blockCrossings) crossings.insert(crossings.end(), b.begin(), b.end());
  release(blockCrossings);

  // Corner k of the triangle at indices[t]: the face seen along the previous edge before it,
  // and along edge k after it.
  auto facesAtCorner = [&](size_t t, int k) {
    const uint32_t a = target.indices[t + size_t(k)];
    const uint32_t e = triEdges[t + size_t(k)], ePrev = triEdges[t + size_t(k + 2) % 3];
    const bool forward = edges.lo[e] == a, prevForward = edges.hi[ePrev] == a;  // previous edge runs (k-1) -> k
    uint32_t before = prevForward ? edgeEnds[ePrev].second : edgeEnds[ePrev].first;
    uint32_t after = forward ? edgeEnds[e].first : edgeEnds[e].second;
    if (before == UINT32_MAX || after == UINT32_MAX) {
      const uint32_t own = ctx.vertexMatches[a].valid() ? ctx.vertexMatches[a].triangle : UINT32_MAX;
      if (before == UINT32_MAX) before = own;
      if (after == UINT32_MAX) after = own;
    }
    return std::make_pair(before, after);
  };
  // Whether the faces before and after a corner lie across a seam from each other.
  auto cutAtCorner = [&](uint32_t before, uint32_t after, const glm::dvec3& p) {
    return before != UINT32_MAX && after != UINT32_MAX && !continuous(before, after, p);
  };
  // Whether a corner keeps its own UV on the piece after it (else a copy on the piece's map).
  auto keepsOwnUV = [&](uint32_t corner, uint32_t face, const glm::dvec3& p) {
    const Match& own = ctx.vertexMatches[corner];
    return face == UINT32_MAX || !own.valid() || continuous(face, own.triangle, p);
  };
  // Cells about twice the remesh's edges (the mean over a spread sample of them: the same for any
  // thread count): a triangle's query then reads a few cells, and the junctions it reads are
  // those near it.
  double remeshEdge = 0;
  {
    const size_t stride = std::max<size_t>(1, edges.edgeCount() / 4096);
    size_t sampled = 0;
    for (size_t e = 0; e < edges.edgeCount(); e += stride, ++sampled)
      remeshEdge += glm::length(glm::dvec3(target.positions[edges.hi[e]]) - glm::dvec3(target.positions[edges.lo[e]]));
    remeshEdge = sampled ? remeshEdge / double(sampled) : 0.0;
  }
  JunctionGrid junctions(ctx.regions.junctions, std::isfinite(remeshEdge) && remeshEdge > 0 ? 2 * remeshEdge : meanEdge);
  OutputBuilder builder(ctx, out);
  // A remesh corner as an output vertex with its own UV: numbered when first seen, its
  // attributes gathered after the loop (builder.fillCorners).
  auto ownCorner = [&](uint32_t corner) { return builder.addCornerLater(corner); };
  struct LoopPoint {
    glm::dvec3 p, n;
    uint32_t corner;             // target vertex, or UINT32_MAX for a crossing
    uint64_t crossingId;         // edge * 64 + index, for crossings
    uint32_t before, after;      // original faces on either side, in this triangle's loop order
    uint8_t sideBefore, sideAfter;  // which output copy of a crossing serves each side
    unsigned edgeMask;           // which triangle edges (bits 0..2) the point lies on
  };
  std::vector<LoopPoint> loop;
  std::vector<size_t> cuts;
  // A loop point as an output vertex, seen from the piece on its `after` side or `before` side.
  auto vertexFor = [&](const LoopPoint& lp, bool afterSide) {
    if (lp.corner != UINT32_MAX) {
      // The corner's own UV, unless the piece lies across a seam from the corner's own match
      // (the corner sits on the seam): then a copy on the piece's face map.
      uint32_t face = afterSide ? lp.after : lp.before;
      if (keepsOwnUV(lp.corner, face, lp.p)) return ownCorner(lp.corner);  // (lp.p, lp.n: the corner's own)
      return builder.add({3, lp.corner, face}, lp.p, lp.n, lp.corner, nullptr, -1.0f, true, face);
    }
    uint8_t side = afterSide ? lp.sideAfter : lp.sideBefore;
    uint32_t face = afterSide ? lp.after : lp.before;
    return builder.add({1, lp.crossingId, side}, lp.p, lp.n, UINT32_MAX, nullptr, -1.0f, true, face);
  };
  // Output vertices are numbered in creation order, so a triangle's corners are always looked up
  // in one fixed order, last corner first (the order earlier versions got from GCC's argument
  // evaluation; spelled out, the output no longer depends on the compiler).
  auto emit = [&](uint32_t a, uint32_t b, uint32_t c, uint32_t face) {
    out.indices.push_back(a);
    out.indices.push_back(b);
    out.indices.push_back(c);
    uint32_t region = face == UINT32_MAX ? kNoRegion : regionOf[face];
    out.group.push_back(region == kNoRegion ? 0 : int(groups[region]));
    triangleRegion.push_back(region);
  };

  // Most triangles cross no seam and keep their corners' own UVs. Found in parallel (the tests
  // evaluate face maps), so the serial loop below only numbers their corners.
  // plainFace: such a triangle's face, as the loop would find it (after its first corner).
  std::vector<char> plainTriangle(target.indices.size() / 3, 0);
  std::vector<uint32_t> plainFace(plainTriangle.size());
  // (2: no seam crosses its edges, but the faces before and after a corner lie across one.)
  parallelFor(plainTriangle.size(), ctx.options.threads, [&](size_t tri) {
    const size_t t = 3 * tri;
    for (int k = 0; k < 3; ++k) {
      const uint32_t e = triEdges[t + size_t(k)];
      if (crossingStart[e + 1] != crossingStart[e]) return;
    }
    bool cut = false, own = true;
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = target.indices[t + size_t(k)];
      const glm::dvec3 pa(target.positions[a]);
      const auto [before, after] = facesAtCorner(t, k);
      cut = cut || cutAtCorner(before, after, pa);
      own = own && keepsOwnUV(a, after, pa);
      if (k == 0) plainFace[tri] = after;
    }
    plainTriangle[tri] = cut ? 2 : own ? 1 : 0;
  });
  // A triangle no seam crosses whose corners still see different sides: one of its edges may run
  // along a seam (a remesh whose edges are the original's, a UV-stripped copy or a decimation),
  // where the edge's faces are one side's, the side its sampling started on, and the triangle
  // lies on the other. Seen from just inside the triangle, each edge end is taken on the side of
  // the face there where that is a tie (onSide); when every corner then agrees, the triangle lies
  // whole on one side (plainTriangle 3, sideFaces: the face after each corner). Otherwise it is
  // cut as before: cutting it along its own edge would leave slivers, or a centre vertex and a
  // fan where two or three of its edges run along seams.
  std::vector<uint32_t> sideCandidates;
  for (size_t tri = 0; tri < plainTriangle.size(); ++tri)
    if (plainTriangle[tri] == 2) sideCandidates.push_back(uint32_t(tri));
  std::vector<std::array<uint32_t, 3>> sideFaces(sideCandidates.size());
  parallelFor(sideCandidates.size(), ctx.options.threads, [&](size_t i) {
    const size_t t = 3 * size_t(sideCandidates[i]);
    const uint32_t* v = &target.indices[t];
    const glm::dvec3 p[3] = {glm::dvec3(target.positions[v[0]]), glm::dvec3(target.positions[v[1]]),
                             glm::dvec3(target.positions[v[2]])};
    const glm::dvec3 centroid = (p[0] + p[1] + p[2]) / 3.0, normal = triangleNormal(p[0], p[1], p[2]);
    // Edge k's faces near its corner k (start) and near corner k + 1 (end), from inside, and
    // whether either changed.
    uint32_t start[3], end[3];
    bool moved[3];
    glm::dvec3 startAt[3], endAt[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t e = triEdges[t + size_t(k)];
      const bool forward = edges.lo[e] == v[k];
      const auto [fromK, fromNext] = forward ? edgeEnds[e] : std::make_pair(edgeEnds[e].second, edgeEnds[e].first);
      const glm::dvec3 &a = p[k], &b = p[(k + 1) % 3];
      auto inside = [&](uint32_t found, const glm::dvec3& onEdge) {
        // (No tie off the surface, onSide's first test: then no search for the face inside.)
        if (found == UINT32_MAX ||
            std::sqrt(closestPointOnTriangle(onEdge, idx.corner(found, 0), idx.corner(found, 1), idx.corner(found, 2))
                          .distanceSquared) > tieTolerance)
          return found;
        const Match m = ctx.matcher.match(onEdge + (centroid - onEdge) * kSeamInset, normal);
        return onSide(onEdge, found, m.valid() ? m.triangle : UINT32_MAX);
      };
      startAt[k] = a + (b - a) * kSeamInset, endAt[k] = b + (a - b) * kSeamInset;
      start[k] = inside(fromK, startAt[k]);
      end[k] = inside(fromNext, endAt[k]);
      moved[k] = start[k] != fromK || end[k] != fromNext;
    }
    // Every corner on one side, and along each edge whose ends moved, its two faces continuous
    // where one of them was found (an edge whose ends stayed is continuous by its sampling).
    for (int k = 0; k < 3; ++k) {
      if (start[k] == UINT32_MAX || end[k] == UINT32_MAX) return;
      if (moved[k] && !continuous(start[k], end[k], startAt[k]) && !continuous(start[k], end[k], endAt[k])) return;
      if (!continuous(end[(k + 2) % 3], start[k], p[k])) return;
    }
    plainTriangle[sideCandidates[i]] = 3;
    sideFaces[i] = {start[0], start[1], start[2]};
  });
  size_t nextCandidate = 0;

  for (size_t t = 0; t + 2 < target.indices.size(); t += 3) {
    const uint32_t* v = &target.indices[t];
    if (plainTriangle[t / 3] == 1) {
      uint32_t id[3];
      for (int k = 2; k >= 0; --k) id[k] = ownCorner(v[k]);  // last corner first, as everywhere below
      emit(id[0], id[1], id[2], plainFace[t / 3]);
      continue;
    }
    // (Candidates come in triangle order: the next one is this triangle's.)
    const std::array<uint32_t, 3>* candidate = plainTriangle[t / 3] >= 2 ? &sideFaces[nextCandidate++] : nullptr;
    if (plainTriangle[t / 3] == 3) {
      const std::array<uint32_t, 3>& faces = *candidate;
      uint32_t id[3];
      for (int k = 2; k >= 0; --k) {
        const glm::dvec3 pk(target.positions[v[k]]);
        const glm::dvec3 nk = withNormals ? glm::dvec3(target.normals[v[k]]) : glm::dvec3(0.0);
        id[k] = keepsOwnUV(v[k], faces[k], pk)
                    ? ownCorner(v[k])
                    : builder.add({3, v[k], faces[k]}, pk, nk, v[k], nullptr, -1.0f, true, faces[k]);
      }
      emit(id[0], id[1], id[2], faces[0]);
      continue;
    }
    loop.clear();
    cuts.clear();
    for (int k = 0; k < 3; ++k) {
      uint32_t a = v[k], b = v[(k + 1) % 3];
      glm::dvec3 pa(target.positions[a]), pb(target.positions[b]);
      glm::dvec3 na = withNormals ? glm::dvec3(target.normals[a]) : glm::dvec3(0.0);
      glm::dvec3 nb = withNormals ? glm::dvec3(target.normals[b]) : glm::dvec3(0.0);
      const uint32_t e = triEdges[t + k];
      const bool forward = edges.lo[e] == a;
      const auto [before, after] = facesAtCorner(t, k);
      if (cutAtCorner(before, after, pa)) cuts.push_back(loop.size());
      loop.push_back({pa, na, a, 0, before, after, 0, 0, (1u << k) | (1u << ((k + 2) % 3))});
      const Crossing* list = crossings.data() + crossingStart[e];
      const size_t listSize = crossingStart[e + 1] - crossingStart[e];
      for (size_t j = 0; j < listSize; ++j) {
        size_t jj = forward ? j : listSize - 1 - j;
        const Crossing& c = list[jj];
        double s = forward ? c.t : 1 - c.t;  // parameter from a to b
        glm::dvec3 n = na * (1 - s) + nb * s;
        if (glm::dot(n, n) > 0) n = glm::normalize(n);
        LoopPoint lp{pa + (pb - pa) * s, n, UINT32_MAX, uint64_t(e) * 64 + jj,
                     forward ? c.before : c.after, forward ? c.after : c.before,
                     uint8_t(forward ? 0 : 1), uint8_t(forward ? 1 : 0), 1u << k};
        cuts.push_back(loop.size());
        loop.push_back(lp);
      }
    }

    if (cuts.empty()) {
      const uint32_t c2 = vertexFor(loop[2], true), c1 = vertexFor(loop[1], true), c0 = vertexFor(loop[0], true);
      emit(c0, c1, c2, loop[0].after);
      continue;
    }
    // Two or more crossings, first as seams that cross the triangle without meeting inside it:
    // chords between crossings. A stretch of the boundary between two crossings whose neighbours
    // on either side are on one side of the seams (continuous) is a piece cut off by the chord
    // joining its ends; the rest of the triangle, still convex, is reduced again, the two
    // neighbours now one stretch, until one piece is left (two crossings: one chord, two pieces).
    // Every piece is convex (the triangle cut by straight chords): fanned from its first point.
    if (cuts.size() >= 2) {
      struct Stretch {
        std::vector<std::pair<size_t, bool>> points;  // loop index, and whether its after side serves
        uint32_t face;
      };
      std::vector<Stretch> stretches(cuts.size()), pieces;
      for (size_t j = 0; j < cuts.size(); ++j) {
        const size_t from = cuts[j], to = cuts[(j + 1) % cuts.size()];
        stretches[j].face = loop[from].after;
        for (size_t i = from;; i = (i + 1) % loop.size()) {
          stretches[j].points.push_back({i, i != to});
          if (i == to) break;
        }
      }
      bool chords = true;
      while (stretches.size() > 1) {
        const size_t n = stretches.size();
        size_t cap = n == 2 ? 0 : n;  // two stretches: the two sides of one chord
        for (size_t i = 0; i < n && cap == n; ++i) {
          const uint32_t before = stretches[(i + n - 1) % n].face, after = stretches[(i + 1) % n].face;
          const glm::dvec3 chordMid =
              0.5 * (loop[stretches[i].points.front().first].p + loop[stretches[i].points.back().first].p);
          if (before != UINT32_MAX && after != UINT32_MAX && continuous(before, after, chordMid)) cap = i;
        }
        if (cap == n) {  // the seams meet inside
          chords = false;
          break;
        }
        pieces.push_back(std::move(stretches[cap]));
        if (n == 2) {
          pieces.push_back(std::move(stretches[1 - cap]));
          stretches.clear();
          break;
        }
        const size_t prev = (cap + n - 1) % n, next = (cap + 1) % n;
        stretches[prev].points.insert(stretches[prev].points.end(), stretches[next].points.begin(),
                                      stretches[next].points.end());
        std::vector<Stretch> rest;
        for (size_t i = 0; i < n; ++i)
          if (i != cap && i != next) rest.push_back(std::move(stretches[i]));
        stretches.swap(rest);
      }
      if (chords) {
        if (!stretches.empty()) pieces.push_back(std::move(stretches[0]));
        for (const Stretch& piece : pieces) {
          const auto& poly = piece.points;
          for (size_t k = 1; k + 1 < poly.size(); ++k) {
            const LoopPoint &p0 = loop[poly[0].first], &p1 = loop[poly[k].first], &p2 = loop[poly[k + 1].first];
            if (p0.edgeMask & p1.edgeMask & p2.edgeMask) continue;  // collinear on one edge
            const uint32_t c2 = vertexFor(p2, poly[k + 1].second), c1 = vertexFor(p1, poly[k].second),
                           c0 = vertexFor(p0, poly[0].second);
            emit(c0, c1, c2, piece.face);
          }
        }
        continue;
      }
    }
    // The seams meet inside (or one crossing only). A centre vertex (one copy per piece, on that
    // piece's face map) and a fan of one triangle per boundary segment. The centre is where the
    // seams meet on the original, a junction over the triangle (the one nearest the crossings'
    // centroid when there are several); else that centroid, which can lie well inside one
    // piece's neighbour.
    glm::dvec3 centroid(0.0), centre, centreNormal(0.0);
    for (size_t i : cuts) centroid += loop[i].p;
    centroid /= double(cuts.size());
    if (!junctions.inside(glm::dvec3(target.positions[v[0]]), glm::dvec3(target.positions[v[1]]),
                          glm::dvec3(target.positions[v[2]]), centroid, centre))
      centre = centroid;
    if (withNormals) {
      for (int k = 0; k < 3; ++k) centreNormal += glm::dvec3(target.normals[v[k]]);
      if (glm::dot(centreNormal, centreNormal) > 0) centreNormal = glm::normalize(centreNormal);
    }
    size_t run = 0;
    for (size_t i = 0; i < loop.size(); ++i) {
      const LoopPoint &p1 = loop[i], &p2 = loop[(i + 1) % loop.size()];
      if (std::binary_search(cuts.begin(), cuts.end(), i)) ++run;  // a new piece starts after every cut point
      uint32_t face = p1.after;
      uint32_t c = builder.add({2, uint64_t(t / 3) * 64 + (run % cuts.size()), 0}, centre, centreNormal,
                               UINT32_MAX, nullptr, -1.0f, true, face);
      const uint32_t c2 = vertexFor(p2, false), c1 = vertexFor(p1, true);
      emit(c, c1, c2, face);
    }
  }
  release(plainFace);
  builder.fillCorners();
  builder.resolvePending();
  finish(ctx, out);
}

}  // namespace detail
}  // namespace uvp
