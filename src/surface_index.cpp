// Bounding-volume hierarchy over triangles for exact closest-point queries.
// Splits along the longest axis of the triangles' box centres where the surface area heuristic
// puts them (binned), so the boxes of uneven meshes (large and small triangles side by side)
// stay tight; queries descend the nearer child first and prune boxes farther than the best hit
// so far. Small leaves keep the per-query cost logarithmic. The tree's shape never decides an
// answer: ties go to the lowest triangle index, and no box that could hold one is pruned
// (BoxTest).
#include "uvpreserve/surface_index.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "closest_point_inline.h"
#include "transfer_internal.h"

namespace uvp {

namespace {
constexpr uint32_t kLeafSize = 2;  // 2 measured 2-3% faster than 4, 8 was 6-17% slower
static_assert(kLeafSize <= 2, "a leaf reference has one bit for its count");
// Splits follow the surface area heuristic down to this depth, the median below it: a lopsided
// split (one triangle off a large node) may repeat on odd inputs, and the depth must stay within
// the queries' stacks of 128 entries: the binary tree is at most 48 + 30 deep (2^30 triangles at
// most), the 4-wide one half that, 39, and a walk holds at most 3 entries per level of it, plus
// one.
constexpr int kMaxHeuristicDepth = 48;

// Box distances in single precision (box bounds are floats; the query point is rounded to float
// once): half the work of double. A box is pruned only when its float distance exceeds the
// distance it is compared with by more than the rounding can account for, so no triangle that
// could reach the distance is skipped, and answers do not depend on the tree's shape. Two margins
// cover it, each about 5 times the worst case it stands for: the test's slack, from the query
// point's own magnitude (rounding it to float moves it by up to 2^-24 of it), and each stored box
// grown by kBoxMargin of its own largest coordinate (the triangle test, in double, errs by far
// less than that within the box). The box's margin was once the slack's too, taken over the whole
// index: one stray vertex at 1e30 then made every box of the tree too near to prune, and every
// query of a fuzzed scene walked the whole tree (5 s instead of 0.2 s).
constexpr double kBoxMargin = 1e-6;
struct BoxTest {
  glm::vec3 p{0.0f};
  double slack = 0.0;
  BoxTest() = default;
  explicit BoxTest(const glm::dvec3& point)
      : p(point), slack(kBoxMargin * std::max({std::abs(point.x), std::abs(point.y), std::abs(point.z)})) {}
  float distanceSquared(const glm::vec3& lo, const glm::vec3& hi) const {
    const float dx = std::max(std::max(lo.x - p.x, p.x - hi.x), 0.0f);
    const float dy = std::max(std::max(lo.y - p.y, p.y - hi.y), 0.0f);
    const float dz = std::max(std::max(lo.z - p.z, p.z - hi.z), 0.0f);
    return dx * dx + dy * dy + dz * dz;
  }
  // Boxes whose distanceSquared exceeds this hold nothing within sqrt(d2).
  float pruneAbove(double d2) const {
    if (!(d2 >= 0)) return -1.0f;  // negative radius: nothing qualifies
    if (!std::isfinite(d2)) return std::numeric_limits<float>::infinity();
    const double r = std::sqrt(d2) + slack;
    return float(r * r * (1 + 1e-6));
  }
};

// A box grown by kBoxMargin of its largest coordinate magnitude on every side (see BoxTest), in
// place. Rounding the new bounds may take back an ulp of the 8 or so in the margin; an overflow
// to infinity only grows the box.
void growBox(glm::vec3& lo, glm::vec3& hi) {
  float scale = 0.0f;
  for (int axis = 0; axis < 3; ++axis) scale = std::max({scale, std::abs(lo[axis]), std::abs(hi[axis])});
  const float margin = float(kBoxMargin * double(scale));
  lo -= glm::vec3(margin);
  hi += glm::vec3(margin);
}

// Whether no triangle inside the box [lo, hi] can lie within `radius` of p: the box's distance
// from p, in double, beyond the radius by more than any rounding of the triangle test. The walks
// ask it where a finite radius gave an infinite float limit (the slack of a point some 1e19 or
// more from the origin overflows): their float test would then reject no box, and the walk would
// test every triangle to find that none is near. (Asked of every query, it cost 3% more
// instructions on the real pairs.)
bool beyondReach(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi, double radius) {
  if (!(radius >= 0) || !std::isfinite(radius)) return !(radius >= 0);
  const glm::dvec3 d = glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0));
  double scale = 0.0;
  for (int axis = 0; axis < 3; ++axis) scale = std::max({scale, std::abs(p[axis]), std::abs(lo[axis]), std::abs(hi[axis])});
  return glm::length(d) * (1 - 1e-9) > radius + kBoxMargin * scale;
}

// The squared distances from the box test's point to a node's children's boxes (as
// BoxTest::distanceSquared computes each, the same float operations in the same order), and the
// mask of the children in use whose distance is at most `limit`. (A template: the node type is
// private to SurfaceIndex.)
template <class NodeT>
unsigned childrenWithin(const NodeT& node, const BoxTest& box, float limit, float d2[4]) {
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps();
  __m128 sum = zero;
  for (int axis = 0; axis < 3; ++axis) {
    const __m128 p = _mm_set1_ps(box.p[axis]);
    const __m128 d = _mm_max_ps(_mm_max_ps(_mm_sub_ps(_mm_load_ps(node.lo[axis]), p), _mm_sub_ps(p, _mm_load_ps(node.hi[axis]))), zero);
    sum = axis == 0 ? _mm_mul_ps(d, d) : _mm_add_ps(sum, _mm_mul_ps(d, d));
  }
  _mm_storeu_ps(d2, sum);
  const unsigned within = unsigned(_mm_movemask_ps(_mm_cmple_ps(sum, _mm_set1_ps(limit))));
#else
  unsigned within = 0;
  for (int k = 0; k < 4; ++k) {
    d2[k] = box.distanceSquared({node.lo[0][k], node.lo[1][k], node.lo[2][k]}, {node.hi[0][k], node.hi[1][k], node.hi[2][k]});
    within |= unsigned(d2[k] <= limit) << k;
  }
#endif
  return within & ((1u << node.count) - 1u);
}

// Where each of a node's four children goes on a walk's stack, above its top: the children in
// `mask` (all keys >= 0) by key, farthest first (pushed in this order, the nearest is walked
// next), equal keys in child order; then the others, which the top never covers. Without a
// branch: the order of the children is what a branch cannot predict (an insertion sort's
// branches were most of a walk's mispredictions).
inline void farthestFirst(unsigned mask, const float keyIn[4], int rank[4]) {
#if defined(__SSE2__)
  // Lane k: rank[k] counts the lanes j with key[j] > key[k], or equal and j < k, over three
  // rotations of the keys (lane k of rotation r holds key[(k + r) % 4]).
  const __m128i bit = _mm_setr_epi32(1, 2, 4, 8);
  const __m128 in = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(_mm_set1_epi32(int(mask)), bit), bit));
  const __m128 key = _mm_or_ps(_mm_and_ps(in, _mm_loadu_ps(keyIn)), _mm_andnot_ps(in, _mm_set1_ps(-1.0f)));
  const __m128 r1 = _mm_shuffle_ps(key, key, _MM_SHUFFLE(0, 3, 2, 1));
  const __m128 r2 = _mm_shuffle_ps(key, key, _MM_SHUFFLE(1, 0, 3, 2));
  const __m128 r3 = _mm_shuffle_ps(key, key, _MM_SHUFFLE(2, 1, 0, 3));
  // (k + r) % 4 < k: rotation 1 in lane 3, rotation 2 in lanes 2 and 3, rotation 3 in lanes 1-3.
  const __m128 t1 = _mm_castsi128_ps(_mm_setr_epi32(0, 0, 0, -1));
  const __m128 t2 = _mm_castsi128_ps(_mm_setr_epi32(0, 0, -1, -1));
  const __m128 t3 = _mm_castsi128_ps(_mm_setr_epi32(0, -1, -1, -1));
  auto before = [&](const __m128& r, const __m128& tie) {  // all ones where lane (k + r) % 4 goes first
    return _mm_castps_si128(_mm_or_ps(_mm_cmpgt_ps(r, key), _mm_and_ps(_mm_cmpeq_ps(r, key), tie)));
  };
  const __m128i count = _mm_sub_epi32(_mm_sub_epi32(_mm_sub_epi32(_mm_setzero_si128(), before(r1, t1)), before(r2, t2)), before(r3, t3));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(rank), count);
#else
  float key[4];
  for (int k = 0; k < 4; ++k) key[k] = (mask >> k & 1u) ? keyIn[k] : -1.0f;
  for (int k = 0; k < 4; ++k) {
    int r = 0;
    for (int j = 0; j < 4; ++j) r += int(key[j] > key[k]) | (int(key[j] == key[k]) & int(j < k));
    rank[k] = r;
  }
#endif
}

// Set bits of a 4-bit mask, from a table of sixteen nibbles (__builtin_popcount is a library
// call on x86-64 without POPCNT, the baseline this builds for).
inline int bitsIn4(unsigned mask) { return int(0x4332322132212110ull >> (4 * (mask & 15u)) & 15u); }

// A leaf as a child reference (SurfaceIndex::Node): the high bit | (count - 1) << 30 | first slot.
constexpr uint32_t kLeafBit = 0x80000000u;
uint32_t leafReference(uint32_t first, uint32_t count) { return kLeafBit | (count - 1) << 30 | first; }
uint32_t leafFirst(uint32_t ref) { return ref & 0x3fffffffu; }
uint32_t leafCount(uint32_t ref) { return ((ref >> 30) & 1u) + 1; }

// The builder's node (one per box, leaves included); the finished tree keeps inner nodes only,
// each with its children's boxes (SurfaceIndex::Node).
struct BuildNode {
  glm::vec3 lo, hi;
  uint32_t first = 0, count = 0;  // leaf: range in leafTriangles_/order_; inner: count == 0
  uint32_t left = 0, right = 0;   // inner: children
};

// Better = closer, and on an exact tie the lower triangle index, so results never depend on
// traversal order.
bool better(double d2, uint32_t tri, const SurfaceHit& best) {
  return d2 < best.distanceSquared || (d2 == best.distanceSquared && tri < best.triangle);
}
}  // namespace

// Builds the subtree over items[first, first + count) into `nodes` (its root first), with node
// ids offset by `base` (where `nodes` will start in the final array). The two halves of a split
// are independent: the right one may be built on another thread into a vector of its own and
// appended, which gives exactly the serial layout, whichever splits get a thread.
struct SurfaceIndex::Build {
  // A triangle as the builder sees it: its box beside its index, so that the passes over a
  // node's triangles read one array front to back instead of gathering three corners per
  // triangle (the build was 15% of a 100k -> 10k transfer). Splits are placed by the boxes'
  // centres, computed where needed (halves summed: no overflow near the float range): the
  // build's passes are bound by memory traffic (at 2 threads, each half of the root split ran
  // 1.5x slower beside the other), and a stored centroid made an item 48 bytes instead of 32.
  // 32 bytes, each corner at a 16-byte boundary with a fourth lane after it (the triangle after
  // lo, zero after hi), so the bounds below take an item in two SSE loads.
  struct alignas(16) Item {
    glm::vec3 lo;
    uint32_t triangle;
    glm::vec3 hi;
    float zero = 0.0f;
    float centre(int axis) const { return 0.5f * lo[axis] + 0.5f * hi[axis]; }
  };
  std::vector<Item>& items;  // in tree order when the build is done
  // Threads the build may still start (one less than it may use); taken by a split that hands
  // its right half to a thread, given back when that thread is done.
  mutable std::atomic<int> spareThreads;

  bool takeThread() const {
    int spare = spareThreads.load();
    while (spare > 0)
      if (spareThreads.compare_exchange_weak(spare, spare - 1)) return true;
    return false;
  }

  // A node's box and the box of its triangles' centres (x, y, z in lanes 0-2 under SSE2; the
  // fourth lane is unused). min / max as glm's (the first operand unless the second is less,
  // resp. greater), so the boxes are those of the plain version bit for bit.
  struct Bounds {
#if defined(__SSE2__)
    __m128 lo = _mm_set1_ps(std::numeric_limits<float>::infinity()), hi = _mm_set1_ps(-std::numeric_limits<float>::infinity());
    __m128 clo = lo, chi = hi;
    // glm::min(a, b) is (b < a) ? b : a, which MINPS gives with the operands swapped.
    static __m128 minOf(__m128 a, __m128 b) { return _mm_min_ps(b, a); }
    static __m128 maxOf(__m128 a, __m128 b) { return _mm_max_ps(b, a); }
    static glm::vec3 xyz(__m128 v) {
      alignas(16) float f[4];
      _mm_store_ps(f, v);
      return {f[0], f[1], f[2]};
    }
    void add(const Bounds& o) {
      lo = minOf(lo, o.lo);
      hi = maxOf(hi, o.hi);
      clo = minOf(clo, o.clo);
      chi = maxOf(chi, o.chi);
    }
    void add(const Item& t) {
      // (lo's fourth lane holds the triangle's bits: masked off.)
      const __m128 l = _mm_and_ps(_mm_load_ps(&t.lo.x), _mm_castsi128_ps(_mm_setr_epi32(-1, -1, -1, 0)));
      const __m128 h = _mm_load_ps(&t.hi.x);
      const __m128 half = _mm_set1_ps(0.5f);
      const __m128 c = _mm_add_ps(_mm_mul_ps(l, half), _mm_mul_ps(h, half));  // lanes 0-2: centre(axis), bit for bit
      lo = minOf(lo, l);
      hi = maxOf(hi, h);
      clo = minOf(clo, c);
      chi = maxOf(chi, c);
    }
    glm::vec3 low() const { return xyz(lo); }
    glm::vec3 high() const { return xyz(hi); }
    glm::vec3 centreLow() const { return xyz(clo); }
    glm::vec3 centreHigh() const { return xyz(chi); }
#else
    glm::vec3 lo{std::numeric_limits<float>::infinity()}, hi{-std::numeric_limits<float>::infinity()};
    glm::vec3 clo{std::numeric_limits<float>::infinity()}, chi{-std::numeric_limits<float>::infinity()};
    void add(const Bounds& o) {
      lo = glm::min(lo, o.lo);
      hi = glm::max(hi, o.hi);
      clo = glm::min(clo, o.clo);
      chi = glm::max(chi, o.chi);
    }
    void add(const Item& t) {
      lo = glm::min(lo, t.lo);
      hi = glm::max(hi, t.hi);
      clo = glm::min(clo, 0.5f * t.lo + 0.5f * t.hi);
      chi = glm::max(chi, 0.5f * t.lo + 0.5f * t.hi);
    }
    glm::vec3 low() const { return lo; }
    glm::vec3 high() const { return hi; }
    glm::vec3 centreLow() const { return clo; }
    glm::vec3 centreHigh() const { return chi; }
#endif
  };

  // known: the node's bounds when the parent's bins already hold them (the same min and max
  // over the same triangles), which saves a pass over the triangles per node.
  uint32_t node(std::vector<BuildNode>& nodes, uint32_t base, uint32_t first, uint32_t count,
                int depth, const Bounds* known = nullptr) const {
    const uint32_t local = uint32_t(nodes.size());
    nodes.emplace_back();
    Bounds box;
    if (known) box = *known;
    else
      for (uint32_t i = first; i < first + count; ++i) box.add(items[i]);
    nodes[local].lo = box.low();
    nodes[local].hi = box.high();
    if (count <= kLeafSize) {
      nodes[local].first = first;
      nodes[local].count = count;
      return base + local;
    }
    const glm::vec3 centreLow = box.centreLow(), ext = box.centreHigh() - centreLow;
    const int axis = (ext.x >= ext.y && ext.x >= ext.z) ? 0 : (ext.y >= ext.z ? 1 : 2);
    auto begin = items.begin() + first;
    // Surface area heuristic over binned centres along the axis: the split whose two boxes
    // have the least (area x triangle count); the median when the bins cannot tell.
    uint32_t half = count / 2;
    Bounds sides[2];
    bool binned = false;
    auto area = [](const glm::vec3& lo, const glm::vec3& hi) {
      const glm::vec3 d = glm::max(hi - lo, glm::vec3(0.0f));
      return double(d.x) * d.y + double(d.y) * d.z + double(d.z) * d.x;
    };
    auto byCentre = [axis](const Item& a, const Item& b) {
      const float ca = a.centre(axis), cb = b.centre(axis);
      return ca < cb || (ca == cb && a.triangle < b.triangle);
    };
    constexpr int kBins = 16;
    // Binned only where the bin of a centre is a finite number: an extent so small that
    // kBins / extent overflows (or so large that it overflowed itself) takes the median.
    if (ext[axis] > 0 && std::isfinite(ext[axis]) && std::isfinite(kBins / ext[axis]) && depth < kMaxHeuristicDepth) {
      Bounds bins[kBins];
      uint32_t binCount[kBins] = {};
      // Monotone in the centre, so the bins' order is the centres' order.
      const float origin = centreLow[axis], perUnit = kBins / ext[axis];
      auto binOf = [&](const Item& t) {
        int b = int((t.centre(axis) - origin) * perUnit);
        return std::clamp(b, 0, kBins - 1);
      };
      for (uint32_t i = first; i < first + count; ++i) {
        const int b = binOf(items[i]);
        bins[b].add(items[i]);
        binCount[b]++;
      }
      // The splits between non-empty bins only: a split beside an empty bin is the same split
      // (the same sets, boxes and cost) as the one before it, and the first of equal costs wins
      // either way. Most nodes are small, with a few bins in use; these loops over all sixteen
      // were most of the build.
      int used[kBins], usedCount = 0;
      for (int b = 0; b < kBins; ++b)
        if (binCount[b]) used[usedCount++] = b;
      double rightCost[kBins];  // of the bins used[j..] together
      {
        Bounds right;
        uint32_t n = 0;
        for (int j = usedCount - 1; j > 0; --j) {
          right.add(bins[used[j]]);
          n += binCount[used[j]];
          rightCost[j] = area(right.low(), right.high()) * n;
        }
      }
      Bounds left;
      uint32_t n = 0, bestLeft = 0;
      int lastLeftBin = -1, lastLeftUsed = -1;
      double bestCost = std::numeric_limits<double>::infinity();
      for (int j = 0; j + 1 < usedCount; ++j) {
        left.add(bins[used[j]]);
        n += binCount[used[j]];
        const double cost = area(left.low(), left.high()) * n + rightCost[j + 1];
        if (cost < bestCost) { bestCost = cost; bestLeft = n; lastLeftBin = used[j]; lastLeftUsed = j; }
      }
      if (bestLeft > 0) {
        half = bestLeft;
        binned = true;
        for (int j = 0; j < usedCount; ++j) sides[j <= lastLeftUsed ? 0 : 1].add(bins[used[j]]);
        std::partition(begin, begin + count, [&](const Item& t) { return binOf(t) <= lastLeftBin; });
      }
    }
    if (!binned)
      std::nth_element(begin, begin + half, begin + count, byCentre);
    const Bounds* leftBounds = binned ? &sides[0] : nullptr;
    const Bounds* rightBounds = binned ? &sides[1] : nullptr;
    uint32_t left, right;
    if (count >= 4096 && takeThread()) {
      // The right half on another thread; its nodes follow the left subtree's. The thread
      // hands its turn back when it is done, so a large split still running below can pass
      // on half of its work again (a split is rarely even: one thread per half of the root
      // left one core idle for a third of the build). The first split takes the worker pool's
      // kept thread (later ones, with the pool busy, a thread of their own): a new thread
      // for it made the 2-thread build of 14k triangles 0.05-0.09 ms slower (1.57-1.62 against
      // 1.65-1.67 ms, uvp-perf --profile bvh2, three alternating rounds).
      std::vector<BuildNode> rightNodes;
      rightNodes.reserve(2 * size_t(count - half));  // at most 2m - 1 nodes over m triangles
      uint32_t rightLocal = 0;
      detail::runOnPool(
          [&] {
            rightLocal = node(rightNodes, 0, first + half, count - half, depth + 1, rightBounds);
            spareThreads.fetch_add(1);
          },
          [&] { left = node(nodes, base, first, half, depth + 1, leftBounds); });
      const uint32_t offset = base + uint32_t(nodes.size());
      for (BuildNode& n : rightNodes)
        if (n.count == 0) {
          n.left += offset;
          n.right += offset;
        }
      right = offset + rightLocal;
      nodes.insert(nodes.end(), rightNodes.begin(), rightNodes.end());
    } else {
      left = node(nodes, base, first, half, depth + 1, leftBounds);
      right = node(nodes, base, first + half, count - half, depth + 1, rightBounds);
    }
    nodes[local].left = left;
    nodes[local].right = right;
    nodes[local].count = 0;
    return base + local;
  }
};

bool SurfaceIndex::sameTriangles(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices) const {
  if (indices.size() % 3 != 0 || indices.size() / 3 != triangleCount()) return false;
  for (size_t t = 0; t < triangleCount(); ++t) {
    const Tri& stored = leafTriangles_[slot_[t]];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = indices[3 * t + size_t(k)];
      // Bit for bit: 0 and -0 compare equal as floats, and could give a zero of the other sign.
      if (v >= positions.size() || std::memcmp(&stored.v[k], &positions[v], sizeof(glm::vec3)) != 0) return false;
    }
  }
  return true;
}

SurfaceIndex::SurfaceIndex(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                           int threads) {
  const size_t n = indices.size() / 3;
  if (n == 0) return;
  // A leaf reference has 30 bits for its first slot.
  if (n >= (size_t(1) << 30)) throw std::length_error("SurfaceIndex: more than 2^30 - 1 triangles");
  std::vector<Build::Item> items(n);
  for (size_t t = 0; t < n; ++t) {
    const uint32_t* corner = &indices[3 * t];
    const glm::vec3 &a = positions[corner[0]], &b = positions[corner[1]], &c = positions[corner[2]];
    Build::Item& item = items[t];
    item.lo = glm::min(glm::min(a, b), c);
    item.hi = glm::max(glm::max(a, b), c);
    item.triangle = uint32_t(t);
  }
  std::vector<BuildNode> built;
  built.reserve(2 * n);  // at most 2n - 1 nodes (leaves of one triangle): never reallocated
  const Build build{items, int(detail::threadCount(threads)) - 1};
  build.node(built, 0, 0, uint32_t(n), 0);
  order_.resize(n);
  for (size_t i = 0; i < n; ++i) order_[i] = items[i].triangle;
  detail::release(items);
  // The 4-wide tree, depth first: a binary node's children, or their children where they are
  // inner nodes. Serial: a walk over a third of the binary nodes (about 1 ms on 100k triangles).
  // Its nodes are the binary inner nodes at even depth (the builder lists parents first).
  {
    std::vector<bool> odd(built.size(), false);
    size_t count = 0;
    for (size_t b = 0; b < built.size(); ++b)
      if (built[b].count == 0) {
        count += !odd[b];
        odd[built[b].left] = odd[built[b].right] = !odd[b];
      }
    nodes_.reserve(count);
  }
  struct Collapse {
    const std::vector<BuildNode>& built;
    std::vector<Node>& nodes;
    uint32_t operator()(uint32_t b) const {  // b: an inner binary node; returns its node's index
      const uint32_t id = uint32_t(nodes.size());
      nodes.emplace_back();
      uint32_t kids[4];
      uint32_t n = 0;
      for (const uint32_t c : {built[b].left, built[b].right}) {
        if (built[c].count > 0) kids[n++] = c;
        else kids[n++] = built[c].left, kids[n++] = built[c].right;
      }
      Node node;
      node.count = n;
      for (uint32_t k = 0; k < 4; ++k) {
        glm::vec3 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
        if (k < n) {
          lo = built[kids[k]].lo, hi = built[kids[k]].hi;
          growBox(lo, hi);  // (empty slots: boxes no point is near; the walks also mask them by count)
        }
        for (int axis = 0; axis < 3; ++axis) node.lo[axis][k] = lo[axis], node.hi[axis][k] = hi[axis];
      }
      for (uint32_t k = 0; k < n; ++k) {
        const BuildNode& c = built[kids[k]];
        node.child[k] = c.count > 0 ? leafReference(c.first, c.count) : (*this)(kids[k]);
      }
      nodes[id] = node;  // by index: the recursion may have grown the vector
      return id;
    }
  };
  root_ = built[0].count > 0 ? leafReference(built[0].first, built[0].count) : Collapse{built, nodes_}(0);
  const int buildThreads = int(detail::threadCount(threads));
  const glm::vec3 rootLo = built[0].lo, rootHi = built[0].hi;
  detail::release(built);
  leafTriangles_.resize(n);
  slot_.resize(n);
  detail::parallelFor(n, buildThreads, [&](size_t i) {
    const uint32_t* corner = &indices[3 * size_t(order_[i])];
    for (int k = 0; k < 3; ++k) leafTriangles_[i].v[k] = positions[corner[k]];
    slot_[order_[i]] = uint32_t(i);
  });
  boundsMin_ = glm::dvec3(rootLo);
  boundsMax_ = glm::dvec3(rootHi);
  rootLo_ = rootLo, rootHi_ = rootHi;
  growBox(rootLo_, rootHi_);
}

SurfaceHit SurfaceIndex::closest(const glm::dvec3& p) const {
  return closestIf(p, nullptr);
}

SurfaceHit SurfaceIndex::closestIf(const glm::dvec3& p,
                                   const std::function<bool(uint32_t)>& accept) const {
  return closestWithin(p, std::numeric_limits<double>::infinity(), accept);
}

SurfaceHit SurfaceIndex::closestWithin(const glm::dvec3& p, double radius,
                                       const std::function<bool(uint32_t)>& accept) const {
  return walkClosest<false>(p, radius, accept, 0.0, nullptr);
}

SurfaceHit SurfaceIndex::closestWithinRunnerUp(const glm::dvec3& p, double radius, double margin,
                                               RunnerUp& runnerUp) const {
  // (A negative or NaN margin would walk less than the nearest needs: taken as 0.)
  return walkClosest<true>(p, radius, nullptr, margin > 0 ? margin : 0.0, &runnerUp);
}

template <bool kRunnerUp>
SurfaceHit SurfaceIndex::walkClosest(const glm::dvec3& p, double radius, const std::function<bool(uint32_t)>& accept,
                                     double margin, RunnerUp* runnerUp) const {
  SurfaceHit best;
  // Starting from radius^2 prunes every box beyond the radius; a hit at exactly the radius still
  // counts (best.triangle is UINT32_MAX, so `better` takes it).
  best.distanceSquared = radius >= 0 ? radius * radius : -1.0;
  if (kRunnerUp) *runnerUp = RunnerUp{};
  // The squared distance the walk covers for a best of d2: d2 itself, or with kRunnerUp `margin`
  // beyond it. It only shrinks as the best does, so every triangle within the final one is
  // tested: a box was pruned only beyond the reach of its time.
  auto reachOf = [&](double d2) {
    if (!kRunnerUp || !(d2 >= 0)) return d2;
    const double r = std::sqrt(d2) + margin;
    return r * r;
  };
  double reach = reachOf(best.distanceSquared);
  if (leafTriangles_.empty()) {
    if (kRunnerUp) runnerUp->coveredSquared = reach;
    return best;
  }
  // Every triangle that could tie or beat the best is tested (see BoxTest), so the answer is the
  // least (distance, triangle) over all triangles.
  const BoxTest box(p);
  float limit = box.pruneAbove(reach);
  // (The distance the walk covers; without kRunnerUp the radius itself, as closestWithin had it.)
  const double reachRadius = !kRunnerUp ? radius : reach >= 0 ? std::sqrt(reach) : -1.0;
  if (std::isinf(limit) && beyondReach(p, boundsMin_, boundsMax_, reachRadius)) {
    if (kRunnerUp) runnerUp->coveredSquared = reach;
    return best;
  }
  // Explicit stack of (node, box distance); at most 3 entries per level of the tree, plus one
  // (see kMaxHeuristicDepth).
  struct Entry { uint32_t node; float d2; };
  Entry stack[132];  // 128 as the walk needs (kMaxHeuristicDepth), and 4 written above its top
  int top = 0;
  stack[top++] = {root_, box.distanceSquared(rootLo_, rootHi_)};
  while (top > 0) {
    Entry e = stack[--top];
    if (e.d2 > limit) continue;
    if (e.node & kLeafBit) {
      const uint32_t first = leafFirst(e.node), count = leafCount(e.node);
      for (uint32_t i = first; i < first + count; ++i) {
        uint32_t tri = order_[i];
        if (!kRunnerUp && accept && !accept(tri)) continue;
        const Tri& t = leafTriangles_[i];
        TrianglePoint cp = detail::closestPointOnTriangleInline(p, glm::dvec3(t.v[0]), glm::dvec3(t.v[1]), glm::dvec3(t.v[2]));
        if (better(cp.distanceSquared, tri, best)) {
          // (The best it replaces, if any, is now one of the others.)
          if (kRunnerUp && best.valid()) runnerUp->distanceSquared = std::min(runnerUp->distanceSquared, best.distanceSquared);
          best.triangle = tri;
          best.distanceSquared = cp.distanceSquared;
          best.barycentric = cp.barycentric;
          best.point = cp.point;
          reach = reachOf(best.distanceSquared);
          limit = box.pruneAbove(reach);
        } else if (kRunnerUp) {
          runnerUp->distanceSquared = std::min(runnerUp->distanceSquared, cp.distanceSquared);
        }
      }
      continue;
    }
    // The children within reach, the farther first so the nearer one is walked next.
    const Node& node = nodes_[e.node];
    float d2[4];
    int rank[4];
    const unsigned within = childrenWithin(node, box, limit, d2);
    farthestFirst(within, d2, rank);
    for (int k = 0; k < 4; ++k) stack[top + rank[k]] = {node.child[k], d2[k]};
    top += bitsIn4(within);
  }
  if (kRunnerUp) runnerUp->coveredSquared = reach;
  return best;
}

namespace {
// Eight points' float coordinates (or distances, or limits) side by side: the batched walk's
// box tests, four lanes to an SSE register (plain loops elsewhere).
struct Lanes8 {
#if defined(__SSE2__)
  __m128 v[2];
  static Lanes8 all(float x) { return {{_mm_set1_ps(x), _mm_set1_ps(x)}}; }
  static Lanes8 load(const float* x) { return {{_mm_loadu_ps(x), _mm_loadu_ps(x + 4)}}; }
  void store(float* x) const { _mm_storeu_ps(x, v[0]), _mm_storeu_ps(x + 4, v[1]); }
  // Per lane: the squared distance from the lane's point (x, y, z) to the box [lo, hi].
  static Lanes8 boxDistance(const Lanes8& x, const Lanes8& y, const Lanes8& z, const glm::vec3& lo, const glm::vec3& hi) {
    Lanes8 d;
    const __m128 zero = _mm_setzero_ps();
    const __m128 lx = _mm_set1_ps(lo.x), ly = _mm_set1_ps(lo.y), lz = _mm_set1_ps(lo.z);
    const __m128 hx = _mm_set1_ps(hi.x), hy = _mm_set1_ps(hi.y), hz = _mm_set1_ps(hi.z);
    for (int k = 0; k < 2; ++k) {
      const __m128 dx = _mm_max_ps(_mm_max_ps(_mm_sub_ps(lx, x.v[k]), _mm_sub_ps(x.v[k], hx)), zero);
      const __m128 dy = _mm_max_ps(_mm_max_ps(_mm_sub_ps(ly, y.v[k]), _mm_sub_ps(y.v[k], hy)), zero);
      const __m128 dz = _mm_max_ps(_mm_max_ps(_mm_sub_ps(lz, z.v[k]), _mm_sub_ps(z.v[k], hz)), zero);
      d.v[k] = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
    }
    return d;
  }
  // Bit j set when lane j of a <= lane j of b.
  static unsigned lessEqual(const Lanes8& a, const Lanes8& b) {
    return unsigned(_mm_movemask_ps(_mm_cmple_ps(a.v[0], b.v[0]))) |
           unsigned(_mm_movemask_ps(_mm_cmple_ps(a.v[1], b.v[1]))) << 4;
  }
  // The lane sums of four (for four children at once: one transpose instead of four
  // horizontal sums).
  static void sums(const Lanes8 d[4], float out[4]) {
    __m128 a = _mm_add_ps(d[0].v[0], d[0].v[1]), b = _mm_add_ps(d[1].v[0], d[1].v[1]);
    __m128 c = _mm_add_ps(d[2].v[0], d[2].v[1]), e = _mm_add_ps(d[3].v[0], d[3].v[1]);
    _MM_TRANSPOSE4_PS(a, b, c, e);
    _mm_storeu_ps(out, _mm_add_ps(_mm_add_ps(a, b), _mm_add_ps(c, e)));
  }
#else
  float v[8];
  static Lanes8 all(float x) { Lanes8 l; std::fill(l.v, l.v + 8, x); return l; }
  static Lanes8 load(const float* x) { Lanes8 l; std::copy(x, x + 8, l.v); return l; }
  void store(float* x) const { std::copy(v, v + 8, x); }
  static Lanes8 boxDistance(const Lanes8& x, const Lanes8& y, const Lanes8& z, const glm::vec3& lo, const glm::vec3& hi) {
    Lanes8 d;
    for (int j = 0; j < 8; ++j) {
      const float dx = std::max(std::max(lo.x - x.v[j], x.v[j] - hi.x), 0.0f);
      const float dy = std::max(std::max(lo.y - y.v[j], y.v[j] - hi.y), 0.0f);
      const float dz = std::max(std::max(lo.z - z.v[j], z.v[j] - hi.z), 0.0f);
      d.v[j] = dx * dx + dy * dy + dz * dz;
    }
    return d;
  }
  static unsigned lessEqual(const Lanes8& a, const Lanes8& b) {
    unsigned m = 0;
    for (int j = 0; j < 8; ++j) m |= unsigned(a.v[j] <= b.v[j]) << j;
    return m;
  }
  static void sums(const Lanes8 d[4], float out[4]) {
    for (int k = 0; k < 4; ++k) out[k] = d[k].sum();
  }
  float sum() const { float s = 0; for (float x : v) s += x; return s; }
#endif
};
}  // namespace

void SurfaceIndex::closestWithinBatch(const glm::dvec3* points, size_t count, double radius,
                                      SurfaceHit* hits) const {
  static_assert(kBatch == 8, "one Lanes8 per batch");
  for (; count > kBatch; points += kBatch, hits += kBatch, count -= kBatch) closestWithinBatch(points, kBatch, radius, hits);
  for (size_t j = 0; j < count; ++j) {
    hits[j] = SurfaceHit{};
    hits[j].distanceSquared = radius >= 0 ? radius * radius : -1.0;
  }
  if (leafTriangles_.empty() || count == 0) return;
  // Each point is pruned as its own query would be (its own BoxTest and limit), and `better`
  // keeps the least (distance, triangle): visiting a node for one point's sake only gives the
  // others more candidates, never a different answer. Lanes past `count` repeat the first point
  // and never take part (limit -1).
  BoxTest test[kBatch];
  float x[kBatch], y[kBatch], z[kBatch], limitOf[kBatch];
  for (size_t j = 0; j < kBatch; ++j) {
    test[j] = BoxTest(points[j < count ? j : 0]);
    x[j] = test[j].p.x, y[j] = test[j].p.y, z[j] = test[j].p.z;
    limitOf[j] = j < count ? test[j].pruneAbove(hits[j].distanceSquared) : -1.0f;
    if (std::isinf(limitOf[j]) && beyondReach(points[j], boundsMin_, boundsMax_, radius)) limitOf[j] = -1.0f;
  }
  const Lanes8 px = Lanes8::load(x), py = Lanes8::load(y), pz = Lanes8::load(z);
  Lanes8 limit = Lanes8::load(limitOf);
  // Explicit stack of (node, box distance per point), as in closestWithin.
  struct Entry { uint32_t node; Lanes8 d2; };
  Entry stack[132];  // 128 as the walk needs (kMaxHeuristicDepth), and 4 written above its top
  int top = 0;
  stack[top++] = {root_, Lanes8::boxDistance(px, py, pz, rootLo_, rootHi_)};
  while (top > 0) {
    const Entry e = stack[--top];
    const unsigned active = Lanes8::lessEqual(e.d2, limit);
    if (!active) continue;
    if (e.node & kLeafBit) {
      const uint32_t first = leafFirst(e.node), n = leafCount(e.node);
      bool improved = false;
      for (uint32_t i = first; i < first + n; ++i) {
        const uint32_t tri = order_[i];
        const Tri& t = leafTriangles_[i];
        const glm::dvec3 a(t.v[0]), b(t.v[1]), c(t.v[2]);
        // The lanes within reach of the leaf's box when it was popped; a lane that improves on
        // the first triangle still tests the second, as a query of its own would.
        for (unsigned m = active; m; m &= m - 1) {
          const unsigned j = unsigned(__builtin_ctz(m));
          const TrianglePoint cp = detail::closestPointOnTriangleInline(points[j], a, b, c);
          SurfaceHit& best = hits[j];
          if (better(cp.distanceSquared, tri, best)) {
            best.triangle = tri;
            best.distanceSquared = cp.distanceSquared;
            best.barycentric = cp.barycentric;
            best.point = cp.point;
            limitOf[j] = test[j].pruneAbove(best.distanceSquared);
            improved = true;
          }
        }
      }
      if (improved) limit = Lanes8::load(limitOf);
      continue;
    }
    // The children within reach of any point, the nearest (summed over the points) walked next.
    const Node& node = nodes_[e.node];
    Lanes8 d[4];
    float sum[4];
    unsigned within = 0;
    for (int k = 0; k < 4; ++k) {  // (empty slots: infinite distances, masked off below)
      d[k] = Lanes8::boxDistance(px, py, pz, {node.lo[0][k], node.lo[1][k], node.lo[2][k]},
                                 {node.hi[0][k], node.hi[1][k], node.hi[2][k]});
      within |= unsigned(Lanes8::lessEqual(d[k], limit) != 0) << k;
    }
    Lanes8::sums(d, sum);
    within &= (1u << node.count) - 1u;
    int rank[4];
    farthestFirst(within, sum, rank);
    for (int k = 0; k < 4; ++k) stack[top + rank[k]] = {node.child[k], d[k]};
    top += bitsIn4(within);
  }
}

void SurfaceIndex::forEachWithin(const glm::dvec3& p, double radius,
                                 const std::function<void(const SurfaceHit&)>& visit) const {
  if (leafTriangles_.empty()) return;
  const double r2 = radius * radius;
  const BoxTest box(p);
  const float limit = box.pruneAbove(r2);
  if (std::isinf(limit) && beyondReach(p, boundsMin_, boundsMax_, std::abs(radius))) return;  // (a negative radius: r2)
  // Children are tested before they are pushed (the parent holds their boxes).
  uint32_t stack[128];
  int top = 0;
  if (box.distanceSquared(rootLo_, rootHi_) <= limit) stack[top++] = root_;
  while (top > 0) {
    const uint32_t ref = stack[--top];
    if (ref & kLeafBit) {
      const uint32_t first = leafFirst(ref), count = leafCount(ref);
      for (uint32_t i = first; i < first + count; ++i) {
        uint32_t tri = order_[i];
        const Tri& t = leafTriangles_[i];
        TrianglePoint cp = detail::closestPointOnTriangleInline(p, glm::dvec3(t.v[0]), glm::dvec3(t.v[1]), glm::dvec3(t.v[2]));
        if (cp.distanceSquared <= r2) {
          SurfaceHit h;
          h.triangle = tri;
          h.distanceSquared = cp.distanceSquared;
          h.barycentric = cp.barycentric;
          h.point = cp.point;
          visit(h);
        }
      }
      continue;
    }
    const Node& node = nodes_[ref];
    float d2[4];
    for (unsigned within = childrenWithin(node, box, limit, d2); within; within &= within - 1)
      stack[top++] = node.child[__builtin_ctz(within)];
  }
}

}  // namespace uvp
