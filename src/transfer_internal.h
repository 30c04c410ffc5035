// Internal pieces shared by the transfer stages (not part of the public API).
#pragma once
#include <glm/glm.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <type_traits>
#include <vector>

#include "release.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"

namespace uvp {
namespace detail {

// Runs body(i) for i in [0, n) on `threads` threads (0 = hardware). Each index is processed
// exactly once, independently, so results never depend on the thread count.
// minChunk: the fewest indices a thread takes at a time (and below 4 chunks' worth everything
// runs on the calling thread); 1 for bodies that are each a block of work, which are then taken
// one at a time.
void parallelFor(size_t n, int threads, const std::function<void(size_t)>& body, size_t minChunk = 64);

// parallelFor that also runs `side` once, on another thread than the caller's where there is one:
// that thread runs it first and then takes its share of the loop, which the caller helps finish.
// Serial work that needs no core of its own (a thread beside the loop would make three threads
// share two cores). With one thread, side() runs first. Returns when both are done.
void parallelForBeside(size_t n, int threads, const std::function<void(size_t)>& body, const std::function<void()>& side,
                       size_t minChunk = 64);

// The thread count a `threads` option means: itself when positive, else all hardware threads
// (at least 1).
unsigned threadCount(int threads);

// A development aid for the 2-thread timeline (CMake option UVP_LOOP_TRACE, off by default:
// then nothing is recorded and traceMark does nothing). Recorded: every parallelFor's span (the
// address it was called from, its start and end in steady-clock milliseconds, its index count)
// and the transfer's stage marks. The stretches between loops are the work no second thread
// shares. uvp-perf --loop-trace writes them out, bench/loop_timeline.py lays them out.
struct LoopTraceEvent {
  const void* caller = nullptr;  // the parallelFor's call site; null for a mark
  const char* mark = nullptr;    // a stage mark's name (a string literal); null for a loop
  double start = 0, end = 0;     // milliseconds (steady clock); a mark's are equal
  size_t count = 0;              // the loop's index count
};
void traceMark(const char* what);
std::vector<LoopTraceEvent> takeLoopTrace();  // what was recorded, in order of ending; clears it
bool loopTraceEnabled();

// Runs `side` on a thread of its own while the caller runs `main`, and returns when both are
// done; then rethrows what main threw, else what side threw. An empty `side`: main alone.
void runBeside(const std::function<void()>& side, const std::function<void()>& main);

// runBeside with `side` on the worker pool's thread when the pool is free (a thread kept between
// calls, whose allocator arena and caches stay warm), else on a thread of its own.
void runOnPool(const std::function<void()>& side, const std::function<void()>& main);

// An array whose elements are left unwritten, for buffers that a parallelFor fills completely.
// A std::vector would zero it first on one thread, and first writes to fresh memory are page
// faults: on a virtual machine they cost about 3 ms per MB, serial work the second thread
// cannot share. Written inside the parallel loop, they are spread over the threads.
template <typename T>
std::unique_ptr<T[]> uninitializedArray(size_t n) {
  static_assert(std::is_trivially_default_constructible<T>::value, "elements are left unwritten");
  return std::unique_ptr<T[]>(new T[n]);
}

// Vertices with bit-identical positions share an id; ids are numbered in order of first
// appearance (0..count-1), as a hash map filled in vertex order would number them.
std::vector<uint32_t> weldPositions(const std::vector<glm::vec3>& positions, size_t& count);

// The undirected edges of a triangle list, with the corners that use each. Corner c = 3t + k is
// the edge from indices[c] to the next corner of triangle t; endpoints are compared by
// ids[vertex] (ids empty: the vertex itself). Built by counting sort, without hashing: edges in
// order of (lo, hi), the corners of an edge in ascending order, so the result is deterministic.
struct CornerEdges {
  std::vector<uint32_t> lo, hi;       // per edge: its endpoint ids, lo <= hi
  std::vector<uint32_t> edgeStart;    // edge e has corners corners[edgeStart[e] .. edgeStart[e + 1])
  std::vector<uint32_t> corners;
  std::vector<uint32_t> edgeOfCorner; // per corner: its edge, UINT32_MAX when skipped
  size_t edgeCount() const { return lo.size(); }
};
// skipDegenerate: leave out corners whose two ends have the same id.
CornerEdges groupCornerEdges(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ids, size_t idCount,
                             bool skipDegenerate);

// The same edges without the per-edge and per-corner arrays: visit(lo, hi, first, last) for each
// edge in groupCornerEdges' order, its corners being corners[first .. last) (ascending). What a
// caller that reads each edge once needs: the bucketed corners and one bucket array (about a
// third of CornerEdges' memory; the original's region build at 1.6M triangles held 95 MB in it).
template <typename Visit>
void forEachCornerEdge(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ids, size_t idCount,
                       bool skipDegenerate, std::vector<uint32_t>& corners, Visit&& visit) {
  const size_t triangles = indices.size() / 3;
  auto idOf = [&](uint32_t v) { return ids.empty() ? v : ids[v]; };
  // Calls f(corner, lo) for every corner kept, in ascending corner order: a triangle at a time,
  // its three ids read once.
  auto forEachCorner = [&](auto&& f) {
    for (size_t t = 0; t < triangles; ++t) {
      uint32_t id[3];
      for (int k = 0; k < 3; ++k) id[k] = idOf(indices[3 * t + size_t(k)]);
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = id[k], b = id[(k + 1) % 3];
        if (skipDegenerate && a == b) continue;
        f(uint32_t(3 * t + size_t(k)), std::min(a, b));
      }
    }
  };
  // 1. Bucket the corners by their lower endpoint, in ascending corner order, straight into
  //    `corners` (a separate bucket array was the largest fresh memory of the seam cut, and
  //    fresh pages cost some 10 microseconds each on the machines here).
  std::vector<uint32_t> bucketStart(idCount + 1, 0);
  forEachCorner([&](uint32_t, uint32_t lo) { ++bucketStart[lo + 1]; });
  for (size_t i = 0; i < idCount; ++i) bucketStart[i + 1] += bucketStart[i];
  corners.resize(bucketStart[idCount]);
  {
    std::vector<uint32_t> fill(bucketStart.begin(), bucketStart.end() - 1);
    forEachCorner([&](uint32_t c, uint32_t lo) { corners[fill[lo]++] = c; });
  }
  // 2. Within a bucket, sorted by (upper endpoint, corner); runs of one upper endpoint are edges,
  //    their corners ascending.
  auto upperEnd = [&](uint32_t c) {
    const uint32_t a = idOf(indices[c]), b = idOf(indices[c - c % 3 + (c % 3 + 1) % 3]);
    return std::max(a, b);
  };
  std::vector<std::pair<uint32_t, uint32_t>> run;  // (hi, corner) of one bucket
  for (size_t lo = 0; lo < idCount; ++lo) {
    const uint32_t first = bucketStart[lo], last = bucketStart[lo + 1];
    if (first == last) continue;
    run.clear();
    for (uint32_t i = first; i < last; ++i) run.push_back({upperEnd(corners[i]), corners[i]});
    if (run.size() < 16) {
      // A vertex has a handful of edges: insertion sort.
      for (size_t i = 1; i < run.size(); ++i)
        for (size_t j = i; j > 0 && run[j] < run[j - 1]; --j) std::swap(run[j], run[j - 1]);
    } else {
      std::sort(run.begin(), run.end());
    }
    for (size_t i = 0; i < run.size(); ++i) corners[first + i] = run[i].second;
    for (size_t i = 0; i < run.size();) {
      size_t j = i + 1;
      while (j < run.size() && run[j].first == run[i].first) ++j;
      visit(uint32_t(lo), run[i].first, first + uint32_t(i), first + uint32_t(j));
      i = j;
    }
  }
}

// Disjoint sets over 0..n-1; a set's root is its smallest member.
struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Where a target point lands on the original surface.
struct Match {
  uint32_t triangle = UINT32_MAX;  // original triangle, UINT32_MAX when unmatched
  glm::dvec3 barycentric{0.0};
  double distance = 0.0;
  bool valid() const { return triangle != UINT32_MAX; }
};

// UV of the original at barycentric coordinates of one of its triangles (unclamped allowed).
glm::dvec2 interpolateUV(const SourceSurface& s, uint32_t triangle, const glm::dvec3& bary);
// The same for any UV set of the source (one UV per position).
glm::dvec2 interpolateUV(const std::vector<glm::vec2>& uvs, const std::vector<uint32_t>& indices, uint32_t triangle,
                         const glm::dvec3& bary);
// The UV sets whose seams bound the regions (computeRegions) and the seam cut's continuity:
// TEXCOORD_0, then each further set (a lightmap's or an occlusion map's TEXCOORD_1 has seams of
// its own) that holds one UV per position.
std::vector<const std::vector<glm::vec2>*> seamUVSets(const SourceSurface& s);

// Area-weighted per-vertex normals of a triangle mesh (unit length; zero for isolated vertices).
std::vector<glm::dvec3> vertexNormals(const std::vector<glm::vec3>& positions,
                                      const std::vector<uint32_t>& indices);
// Unit normal of a triangle (zero when degenerate).
glm::dvec3 triangleNormal(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c);

// Whether a face's affine map may be extended to barycentric coordinates `b` outside it: always
// for a well-shaped face, only moderately for a sliver (whose map extrapolates wildly).
inline bool extendable(const SurfaceIndex& index, uint32_t f, const glm::dvec3& b) {
  if (!(std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.z))) return false;
  const glm::dvec3 p = index.corner(f, 0), q = index.corner(f, 1), r = index.corner(f, 2);
  double longest = std::max({glm::dot(q - p, q - p), glm::dot(r - q, r - q), glm::dot(p - r, p - r)});
  double quality = longest > 0 ? glm::length(glm::cross(q - p, r - p)) / longest : 0.0;
  if (quality > 0.05) return std::abs(b.x) < 1e3 && std::abs(b.y) < 1e3 && std::abs(b.z) < 1e3;
  return b.x > -1 && b.y > -1 && b.z > -1 && b.x < 2 && b.y < 2 && b.z < 2;
}

// Exact matching: the closest point on the original, fold-aware. Where the surface folds or two
// sheets lie close, the nearest point can be on the wrong sheet: when the nearest face opposes
// the point's normal and the nearest agreeing face within 1.5 times its distance is another
// sheet (fromNearest), that one is taken.
class Matcher {
 public:
  // threads: for computing the face normals (0 = all hardware threads).
  Matcher(const SurfaceIndex& index, double maxDistance, int threads = 1);
  // normal may be zero (no preference). Unmatched when nothing lies within maxDistance.
  Match match(const glm::dvec3& p, const glm::dvec3& normal) const;
  // match(points[i], normal) for `count` points that share one normal (a triangle's sample
  // points, points along an edge), the same answers from one walk of the index per
  // SurfaceIndex::kBatch points: points close together share most of the nodes they visit.
  void matchBatch(const glm::dvec3* points, size_t count, const glm::dvec3& normal, Match* matches) const;
  // The same with a normal per point.
  void matchBatch(const glm::dvec3* points, const glm::dvec3* normals, size_t count, Match* matches) const;
  // The same for points that all lie within `radius` of `centre` (the points just inside the
  // ends of one vertex's edges). When face `hint` (the centre's own match, say) is nearer to the
  // centre than any other face by more than 2 * radius, it is the nearest face of every such
  // point, so each point costs one triangle test instead of a walk of the index; otherwise (or
  // with no hint, UINT32_MAX) they are matched as above.
  // aloneMargin >= 0: the centre's own match is the hint, and its walk (matchWithRunnerUp with
  // that margin) found no other face within the margin beyond it; where that covers the
  // distance the test needs, the test takes it instead of a search. (-1: not known.)
  void matchAround(const glm::dvec3& centre, double radius, uint32_t hint, const glm::dvec3* points,
                   const glm::dvec3* normals, size_t count, Match* matches, double aloneMargin = -1) const;
  // match(p, normal), the same answer, and beside it the runner-up of its walk `margin` beyond
  // the nearest face (SurfaceIndex::closestWithinRunnerUp) when the match is that face; when it
  // is not (an agreeing face taken over it, or none), nothing is covered (coveredSquared < 0).
  Match matchWithRunnerUp(const glm::dvec3& p, const glm::dvec3& normal, double margin,
                          SurfaceIndex::RunnerUp& runnerUp) const;
  // The closest point among triangles accepted by `accept`, within maxDistance (else unmatched).
  Match matchIf(const glm::dvec3& p, const std::function<bool(uint32_t)>& accept) const;
  // The same within `bound` instead of maxDistance.
  Match matchIf(const glm::dvec3& p, const std::function<bool(uint32_t)>& accept, double bound) const;
  const glm::dvec3& faceNormal(uint32_t tri) const { return faceNormals_[tri]; }
  const SurfaceIndex& index() const { return index_; }
  double maxDistance() const { return maxDistance_; }

 private:
  // matchBatch with point i's normal at normals[i * normalStride] (stride 0: one for all).
  void matchBatch(const glm::dvec3* points, const glm::dvec3* normals, size_t normalStride, size_t count,
                  Match* matches) const;
  // The rest of match() once the nearest hit within maxDistance is known.
  Match fromNearest(const glm::dvec3& p, const glm::dvec3& normal, const SurfaceHit& nearest) const;
  // Whether `alt` is the other sheet of a thin shell or fold around p, `nearest` being one.
  bool anotherSheet(const SurfaceHit& nearest, const SurfaceHit& alt, const glm::dvec3& p) const;
  // Whether `alt` is the other side of a double-sided sheet `nearest` lies on: antiparallel, the
  // point's closest points on both the same.
  bool otherSide(const SurfaceHit& nearest, const SurfaceHit& alt) const;

  const SurfaceIndex& index_;
  double maxDistance_;
  double roundingSlack_;
  std::vector<glm::dvec3> faceNormals_;
};

// matchExact: Matcher::match for every point, in parallel. pointNormals may be empty.
void matchExact(const SourceSurface& s, const SurfaceIndex& index,
                const std::vector<glm::dvec3>& points, const std::vector<glm::dvec3>& pointNormals,
                double maxDistance, int threads, std::vector<Match>& matches);

// The paper's Algorithm 1 for every point. Fills, per point, the UV and the face it used
// (matches[i].barycentric holds the percentages as (1 - Pct1 - Pct2, Pct1, Pct2)).
// linearScan: find the nearest original vertex by the paper's O(n*m) scan instead of a kd-tree.
void transferPaper(const SourceSurface& s, const std::vector<glm::dvec3>& points, bool linearScan,
                   int threads, std::vector<glm::dvec2>& uvs, std::vector<Match>& matches);

// The two percentages of Algorithm 1 (lines 7-13) of p in face (a, b, c): p is projected onto
// the face's plane, lines through it parallel to edges ac and ab meet edges ab and ac.
glm::dvec2 paperPercentages(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                            const glm::dvec3& c);
// Lines 15-18: the point where the parallels through the percentages meet in UV space.
glm::dvec2 paperUV(const glm::dvec2& pct, const glm::dvec2& ua, const glm::dvec2& ub,
                   const glm::dvec2& uc);

// Regions of the original: parts of a UV chart reachable without crossing a seam edge. Built on
// welded positions, so glTF's duplicated seam vertices connect their triangles geometrically;
// an edge is a seam when the two triangles' UVs at its ends disagree, in TEXCOORD_0 or in any
// further UV set (SourceSurface::uvSets: a lightmap's TEXCOORD_1 has seams of its own).
struct Regions {
  std::vector<uint32_t> ofTriangle;  // region id per original triangle
  uint32_t count = 0;
  // Where seams meet: the positions of the original that carry three or more distinct UVs (three
  // or more sides of the atlas touch there), in order of their first vertex.
  std::vector<glm::dvec3> junctions;
};
Regions computeRegions(const SourceSurface& s);

// Inputs shared by the seam-aware builders.
struct SeamContext {
  const SourceSurface& source;
  const SurfaceIndex& index;
  const Regions& regions;
  const TargetMesh& target;
  const std::vector<glm::dvec3>& targetNormals;  // per target vertex
  const std::vector<Match>& vertexMatches;       // per target vertex
  const TransferOptions& options;
  const Matcher& matcher;
  // Per target vertex, 1 when its matching walk (Matcher::matchWithRunnerUp, insetMargin beyond
  // its match) found no other face that near: the seam cut's first test then needs no search.
  // Empty when not known (then it searches).
  const std::vector<uint8_t>& vertexAlone;
  double insetMargin = -1;
};

// The seam cut looks for the faces just inside the ends of every remesh edge, at this fraction
// of the edge's length from each end (a vertex lying on a seam belongs to both sides, and each
// edge sees its own side).
constexpr double kSeamInset = 1e-4;
// How far beyond its nearest face a target vertex's matching walk must look for the seam cut's
// test of the points just inside the ends of its edges (Matcher::matchAround): twice their
// largest distance from their vertex, plus the test's own slack.
double insetMargin(const TargetMesh& target, const SurfaceIndex& index, double maxDistance);
// --seams split and --seams cut: fills result (positions, normals, uvs, indices, group,
// sourceVertex, matchDistance) and the seam statistics.
// triangleRegion receives the region of every output triangle.
void buildSplit(const SeamContext& ctx, TransferResult& result, std::vector<uint32_t>& triangleRegion);
void buildCut(const SeamContext& ctx, TransferResult& result, std::vector<uint32_t>& triangleRegion);

// Seven points of a triangle (barycentric): its centre, three points between the centre and
// the corners, and its edge midpoints. Refinement probes a triangle's error there and the L2 fit
// samples it there: on a triangle refinement leaves as it is, the fit's closest points are the
// ones refinement found.
constexpr int kTriangleSampleCount = 7;
extern const glm::dvec3 kTriangleSamples[kTriangleSampleCount];

// The fit's (fit.cpp) map of where each corner's row of a component takes each corner's column:
// an offset into that row, UINT32_MAX where the column's corner is exact (a constant). Nine per
// triangle, the fit's largest per-triangle array at 32 bits, so 16 bits where every row is short
// enough: a row holds its own column and at most two more per triangle its vertex lies in, so
// rows whose vertices lie in fewer than 32,767 triangles all fit (UINT16_MAX means none).
struct CornerColumns {
  static bool needsWide(uint32_t mostTrianglesAtVertex) { return 1 + 2 * uint64_t(mostTrianglesAtVertex) >= UINT16_MAX; }
  bool wide = false;
  std::vector<uint16_t> narrow;
  std::vector<uint32_t> full;
  void reset(size_t n, bool useWide) {
    wide = useWide;
    release(narrow);
    release(full);
    if (wide) full.assign(n, UINT32_MAX);
    else narrow.assign(n, UINT16_MAX);
  }
  void set(size_t i, uint32_t offset) {
    if (wide) full[i] = offset;
    else narrow[i] = uint16_t(offset);
  }
  uint32_t get(size_t i) const {
    if (wide) return full[i];
    return narrow[i] == UINT16_MAX ? UINT32_MAX : narrow[i];
  }
};

// The fit's targets, per output triangle: the original's UV at the closest point of each
// sample point (kTriangleSamples). Refinement keeps those of the triangles it leaves as they are
// (most of them); the region vote finds the others (fresh rows) and moves triangles onto the
// region under most of their samples; the fit completes and uses them.
struct FitTargets {
  // kTriangleSampleCount per row: rows 0 .. rowCount-1 in `rows` (refinement's), the next
  // extraCount in `extra` (found later). A sample's entry: NaN: no target (nothing within
  // reach); x = +infinity: its closest face lies in another region, whose id is y (a float,
  // exact below 2^24; NaN beyond), and the fit searches again within the triangle's own.
  std::unique_ptr<glm::vec2[]> rows, extra;
  size_t rowCount = 0, extraCount = 0;
  // Per triangle of the current output: its row, or UINT32_MAX when it has none yet. Empty:
  // none known. Each row belongs to one triangle at most.
  std::vector<uint32_t> rowOf;
  glm::vec2* row(uint32_t r) const {
    return r < rowCount ? &rows[size_t(r) * kTriangleSampleCount] : &extra[(size_t(r) - rowCount) * kTriangleSampleCount];
  }
};
// The marker of a sample whose closest face lies in region `region`, not the triangle's.
inline glm::vec2 otherRegionTarget(uint32_t region) {
  return glm::vec2(std::numeric_limits<float>::infinity(),
                   region < (1u << 24) ? float(region) : std::numeric_limits<float>::quiet_NaN());
}

// Triangle t's row: seven closest points in one batch (fold-aware, with the triangle's normal),
// each the original's UV there when its face lies in the triangle's region, else the marker of
// the region it lies in.
void findTargetRow(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion, const TransferResult& out,
                   size_t t, glm::vec2* row);
// Gives every output triangle without a row a fresh one (unrestricted closest points, other
// regions marked as above), so `targets.rowOf` covers all of them.
void sampleTargets(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion, const TransferResult& out,
                   FitTargets& targets);

// With --seams cut, after refinement: an output triangle most of whose sample points lie closest
// to one other region than its own (a piece cut off on the wrong side of a seam, a triangle over
// a small island, a layer lying on another) is moved onto that region: its corners become copies
// whose UVs are that region's nearest face maps, extended. Fills `targets` (sampleTargets) and
// renews the rows of the triangles it moves.
void voteRegions(const SeamContext& ctx, std::vector<uint32_t>& triangleRegion, TransferResult& out,
                 FitTargets& targets);

// --fit l2: least-squares corner UVs per region against the original's UVs at sample points.
// Vertices lying on the original (match distance ~0) keep their exact UVs. known: targets found
// earlier (consumed), or null.
void fitLeastSquares(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion,
                     TransferResult& result, FitTargets* known = nullptr);

// Splits output triangles whose sampled texel error exceeds the tolerance along the original's
// edges projected onto them, conforming the neighbours (see refine.cpp). keepTargets: where to
// keep the fit's targets of the triangles it leaves unchanged (null: not wanted).
void refineByOverlay(const SeamContext& ctx, double toleranceTexels, TransferResult& result,
                     std::vector<uint32_t>& triangleRegion, FitTargets* keepTargets = nullptr);

// What closeCracks did.
struct ConformStats {
  size_t positionsSnapped = 0;  // open-edge ends moved onto another a few float steps away
  size_t trianglesSplit = 0;    // triangles split at T-junctions on their open edges
  size_t trianglesAdded = 0;    // the triangles those splits made, less the ones they replaced
  size_t verticesAdded = 0;     // vertices those splits added (others reuse the one there)
};

// Makes the output watertight where the seam cut and the refinement left cracks (conform.cpp):
// open-edge ends a few float steps apart become one position, and triangles are split at the
// T-junctions on their open edges, keeping what they draw. triangleRegion (one per triangle, or
// empty) follows the triangles.
ConformStats closeCracks(TransferResult& result, std::vector<uint32_t>& triangleRegion);

}  // namespace detail
}  // namespace uvp
