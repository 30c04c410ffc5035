// Mesh topology without node-based hash maps (transfer_internal.h): vertices welded by position
// (one flat open-addressing table), and the edges of a triangle list with the corners using
// each. They replace unordered_maps keyed by positions or vertex pairs: a node allocation per
// entry and scattered writes are what such maps cost, and fresh memory is expensive on the
// virtual machines we run on.
#include <algorithm>
#include <array>
#include <cstring>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

std::vector<uint32_t> weldPositions(const std::vector<glm::vec3>& positions, size_t& count) {
  const size_t n = positions.size();
  std::vector<uint32_t> id(n);
  count = 0;
  if (n == 0) return id;
  // One open-addressing table of first vertices, keyed by the position's bits: ids follow first
  // appearance. (A sort of the vertices by position did the same in 6.7 ms on 50,000 vertices,
  // a third of the original's region build; this is one pass.)
  auto bitsOf = [&](size_t v) {
    std::array<uint32_t, 3> b;
    std::memcpy(b.data(), &positions[v], sizeof(glm::vec3));
    return b;
  };
  size_t capacity = 16;
  while (capacity < 2 * n) capacity *= 2;
  const size_t mask = capacity - 1;
  std::vector<uint32_t> slot(capacity, UINT32_MAX);
  for (size_t v = 0; v < n; ++v) {
    const std::array<uint32_t, 3> b = bitsOf(v);
    uint64_t h = (uint64_t(b[0]) * 0x9E3779B97F4A7C15ull) ^ (uint64_t(b[1]) * 0xC2B2AE3D27D4EB4Full) ^
                 (uint64_t(b[2]) * 0x165667B19E3779F9ull);
    h ^= h >> 29;
    for (size_t i = size_t(h) & mask;; i = (i + 1) & mask) {
      if (slot[i] == UINT32_MAX) {
        slot[i] = uint32_t(v);
        id[v] = uint32_t(count++);
        break;
      }
      if (bitsOf(slot[i]) == b) {
        id[v] = id[slot[i]];
        break;
      }
    }
  }
  return id;
}

CornerEdges groupCornerEdges(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ids, size_t idCount,
                             bool skipDegenerate) {
  CornerEdges out;
  const size_t triangles = indices.size() / 3, corners = 3 * triangles;
  // Calls f(corner, lo, hi) for every corner kept, in ascending corner order: a triangle at a
  // time, its three ids read once.
  auto forEachCorner = [&](auto&& f) {
    for (size_t t = 0; t < triangles; ++t) {
      uint32_t id[3];
      for (int k = 0; k < 3; ++k) id[k] = ids.empty() ? indices[3 * t + size_t(k)] : ids[indices[3 * t + size_t(k)]];
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = id[k], b = id[(k + 1) % 3];
        if (skipDegenerate && a == b) continue;
        f(uint32_t(3 * t + size_t(k)), std::min(a, b), std::max(a, b));
      }
    }
  };
  out.edgeOfCorner.assign(corners, UINT32_MAX);
  // 1. Bucket the corners by their lower endpoint, in ascending corner order, straight into
  //    `corners` (a separate bucket array was the largest fresh memory of the seam cut, and
  //    fresh pages cost some 10 microseconds each on the machines here).
  std::vector<uint32_t> bucketStart(idCount + 1, 0);
  forEachCorner([&](uint32_t, uint32_t lo, uint32_t) { ++bucketStart[lo + 1]; });
  for (size_t i = 0; i < idCount; ++i) bucketStart[i + 1] += bucketStart[i];
  out.corners.resize(bucketStart[idCount]);
  {
    std::vector<uint32_t> fill(bucketStart.begin(), bucketStart.end() - 1);
    forEachCorner([&](uint32_t c, uint32_t lo, uint32_t) { out.corners[fill[lo]++] = c; });
  }
  // 2. Within a bucket, sorted by (upper endpoint, corner); runs of one upper endpoint are
  //    edges, their corners ascending. Reserved for the worst case (an edge per corner): pages
  //    are only touched as they fill, and growing by doubling copied the arrays and touched
  //    fresh pages twice.
  const size_t kept = out.corners.size();
  out.edgeStart.reserve(kept + 1);
  out.lo.reserve(kept);
  out.hi.reserve(kept);
  auto idOf = [&](uint32_t v) { return ids.empty() ? v : ids[v]; };
  auto upperEnd = [&](uint32_t c) {
    const uint32_t a = idOf(indices[c]), b = idOf(indices[c - c % 3 + (c % 3 + 1) % 3]);
    return std::max(a, b);
  };
  std::vector<std::pair<uint32_t, uint32_t>> run;  // (hi, corner) of one bucket
  for (size_t lo = 0; lo < idCount; ++lo) {
    const uint32_t first = bucketStart[lo], last = bucketStart[lo + 1];
    if (first == last) continue;
    run.clear();
    for (uint32_t i = first; i < last; ++i) run.push_back({upperEnd(out.corners[i]), out.corners[i]});
    if (run.size() < 16) {
      // A vertex has a handful of edges: insertion sort.
      for (size_t i = 1; i < run.size(); ++i)
        for (size_t j = i; j > 0 && run[j] < run[j - 1]; --j) std::swap(run[j], run[j - 1]);
    } else {
      std::sort(run.begin(), run.end());
    }
    for (size_t i = 0; i < run.size(); ++i) {
      if (i == 0 || run[i].first != run[i - 1].first) {
        out.edgeStart.push_back(first + uint32_t(i));
        out.lo.push_back(uint32_t(lo));
        out.hi.push_back(run[i].first);
      }
      out.edgeOfCorner[run[i].second] = uint32_t(out.lo.size() - 1);
      out.corners[first + i] = run[i].second;
    }
  }
  out.edgeStart.push_back(uint32_t(out.corners.size()));
  return out;
}

}  // namespace detail
}  // namespace uvp
