// Mesh topology without hash maps (transfer_internal.h): vertices welded by position, and the
// edges of a triangle list with the corners using each. They replace unordered_maps keyed by
// positions or vertex pairs: a node allocation per entry and scattered writes are what such maps
// cost, and fresh memory is expensive on the virtual machines we run on.
#include <algorithm>
#include <array>
#include <cstring>
#include <numeric>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

std::vector<uint32_t> weldPositions(const std::vector<glm::vec3>& positions, size_t& count) {
  const size_t n = positions.size();
  std::vector<std::array<uint32_t, 3>> bits(n);
  for (size_t v = 0; v < n; ++v) std::memcpy(bits[v].data(), &positions[v], sizeof(glm::vec3));
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return bits[a] < bits[b] || (bits[a] == bits[b] && a < b); });
  // Each run of equal positions starts with its lowest vertex: ids follow first appearance.
  std::vector<uint32_t> first(n);
  for (size_t i = 0; i < n; ++i) first[order[i]] = (i > 0 && bits[order[i]] == bits[order[i - 1]]) ? first[order[i - 1]] : order[i];
  std::vector<uint32_t> id(n);
  count = 0;
  for (size_t v = 0; v < n; ++v) id[v] = first[v] == v ? uint32_t(count++) : id[first[v]];
  return id;
}

CornerEdges groupCornerEdges(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ids, size_t idCount,
                             bool skipDegenerate) {
  CornerEdges out;
  const size_t corners = indices.size() - indices.size() % 3;
  auto idOf = [&](uint32_t v) { return ids.empty() ? v : ids[v]; };
  auto ends = [&](size_t c) {
    const uint32_t a = idOf(indices[c]), b = idOf(indices[c - c % 3 + (c % 3 + 1) % 3]);
    return std::make_pair(std::min(a, b), std::max(a, b));
  };
  out.edgeOfCorner.assign(corners, UINT32_MAX);
  // 1. Bucket the corners by their lower endpoint, in ascending corner order.
  std::vector<uint32_t> bucketStart(idCount + 1, 0);
  for (size_t c = 0; c < corners; ++c) {
    const auto [lo, hi] = ends(c);
    if (skipDegenerate && lo == hi) continue;
    ++bucketStart[lo + 1];
  }
  for (size_t i = 0; i < idCount; ++i) bucketStart[i + 1] += bucketStart[i];
  std::vector<uint32_t> bucket(bucketStart[idCount]);
  {
    std::vector<uint32_t> fill(bucketStart.begin(), bucketStart.end() - 1);
    for (size_t c = 0; c < corners; ++c) {
      const auto [lo, hi] = ends(c);
      if (skipDegenerate && lo == hi) continue;
      bucket[fill[lo]++] = uint32_t(c);
    }
  }
  // 2. Within a bucket, a stable sort by the upper endpoint; runs of one upper endpoint are edges.
  out.corners.reserve(bucket.size());
  out.edgeStart.reserve(bucket.size() / 2 + 1);
  std::vector<std::pair<uint32_t, uint32_t>> run;  // (hi, corner)
  for (size_t lo = 0; lo < idCount; ++lo) {
    const uint32_t first = bucketStart[lo], last = bucketStart[lo + 1];
    if (first == last) continue;
    run.clear();
    for (uint32_t i = first; i < last; ++i) run.push_back({ends(bucket[i]).second, bucket[i]});
    std::sort(run.begin(), run.end());  // (hi, corner): corners stay ascending within an edge
    for (size_t i = 0; i < run.size(); ++i) {
      if (i == 0 || run[i].first != run[i - 1].first) {
        out.edgeStart.push_back(uint32_t(out.corners.size()));
        out.lo.push_back(uint32_t(lo));
        out.hi.push_back(run[i].first);
      }
      out.edgeOfCorner[run[i].second] = uint32_t(out.lo.size() - 1);
      out.corners.push_back(run[i].second);
    }
  }
  out.edgeStart.push_back(uint32_t(out.corners.size()));
  return out;
}

}  // namespace detail
}  // namespace uvp
