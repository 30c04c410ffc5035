// Spatial index over a triangle soup: exact closest point queries (bounding-volume hierarchy).
#pragma once
#include <glm/glm.hpp>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace uvp {

struct SurfaceHit {
  uint32_t triangle = UINT32_MAX;  // UINT32_MAX when the index is empty / nothing within range
  glm::dvec3 barycentric{0.0};      // of the closest point, in the triangle's corner order
  glm::dvec3 point{0.0};
  double distanceSquared = 0.0;
  bool valid() const { return triangle != UINT32_MAX; }
};

class SurfaceIndex {
 public:
  SurfaceIndex() = default;
  // positions: vertices; indices: 3 per triangle. The index keeps copies. threads: how many
  // threads may build it (0 = all hardware threads); the index is the same for any count.
  SurfaceIndex(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices, int threads = 1);

  size_t triangleCount() const { return slot_.size(); }
  // Whether this index was built over exactly these triangles (the same count, and corner for
  // corner the same positions): then it answers every query as one built from them would, and
  // can stand in for that build (a caller that needs the same surface's index several times).
  bool sameTriangles(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices) const;
  bool empty() const { return slot_.empty(); }

  // The true closest point over all triangles. Ties are broken by the lowest triangle index,
  // so the answer does not depend on the tree's shape.
  SurfaceHit closest(const glm::dvec3& p) const;

  // Same, restricted to triangles for which accept(triangle) returns true.
  SurfaceHit closestIf(const glm::dvec3& p, const std::function<bool(uint32_t)>& accept) const;

  // The closest point among triangles within `radius` of p (and accepted, when accept is set);
  // invalid when there is none. Points far from every triangle cost one box test, not a walk.
  SurfaceHit closestWithin(const glm::dvec3& p, double radius,
                           const std::function<bool(uint32_t)>& accept = nullptr) const;

  // What closestWithinRunnerUp reports beside the closest point: the least squared distance
  // from p of any triangle other than the one returned (infinity when none was tested), exact
  // wherever it is at most coveredSquared: every triangle that near was tested.
  // coveredSquared >= (distance of the returned triangle + margin)^2, or of `radius` + margin
  // when nothing lies within it; negative when nothing was covered (a negative radius).
  struct RunnerUp {
    double distanceSquared = std::numeric_limits<double>::infinity();
    double coveredSquared = -1.0;
    // Whether no other triangle lies within what was covered.
    bool noOtherCovered() const { return coveredSquared >= 0 && distanceSquared > coveredSquared; }
  };
  // closestWithin(p, radius) (no filter; the same answer, bit for bit), walking `margin` (0 when
  // negative) farther than it needs to: whether some other triangle lies within r of p, for any r up to the
  // nearest's distance + margin, is then known without a second walk (distanceSquared <= r^2).
  SurfaceHit closestWithinRunnerUp(const glm::dvec3& p, double radius, double margin, RunnerUp& runnerUp) const;

  // closestWithin(points[i], radius) for each of `count` points, in one walk of the tree per
  // kBatch of them: the answers are those of one query at a time, bit for bit. Meant for points
  // that lie close together (a triangle's sample points), whose walks share most of their nodes:
  // a node is read once for all of them.
  static constexpr size_t kBatch = 8;
  void closestWithinBatch(const glm::dvec3* points, size_t count, double radius, SurfaceHit* hits) const;

  // Calls visit(hit) for every triangle whose closest point to p is within `radius`.
  void forEachWithin(const glm::dvec3& p, double radius,
                     const std::function<void(const SurfaceHit&)>& visit) const;

  // Triangle corners (world space).
  glm::dvec3 corner(uint32_t triangle, int k) const { return glm::dvec3(leafTriangles_[slot_[triangle]].v[k]); }
  // Axis-aligned bounds of all triangles.
  glm::dvec3 boundsMin() const { return boundsMin_; }
  glm::dvec3 boundsMax() const { return boundsMax_; }

 private:
  // Single precision: the corners come from float positions, so every value (and every box
  // bound, a min or max of them) is exact in float; queries compute in double. Half the
  // memory of double corners, and a leaf's triangles sit side by side.
  struct Tri { glm::vec3 v[3]; };
  // An inner node of the 4-wide tree: a node of the binary tree the build makes, with each inner
  // child replaced by that child's two children, so 2 to 4 children. It holds their boxes axis
  // by axis (lo[axis][child]), so a query tests all of them in one SIMD pass, and a walk takes
  // half the steps of the binary tree's. A child is a leaf (high bit set, with its first slot and
  // count of at most 2 triangles; surface_index.cpp) or the index of an inner node.
  struct alignas(64) Node {
    float lo[3][4], hi[3][4];
    uint32_t child[4] = {0, 0, 0, 0};
    uint32_t count = 0;  // children in use: slots [count, 4) hold empty boxes and are never visited
  };
  std::vector<Tri> leafTriangles_;  // in leaf order
  std::vector<uint32_t> order_;     // leaf slot -> triangle index
  std::vector<uint32_t> slot_;      // triangle index -> leaf slot
  std::vector<Node> nodes_;         // inner nodes, depth first, children in the binary tree's order
  uint32_t root_ = 0;               // a child reference (a leaf when there are 1 or 2 triangles)
  glm::dvec3 boundsMin_{0.0}, boundsMax_{0.0};
  glm::vec3 rootLo_{0.0f}, rootHi_{0.0f};  // the bounds grown by the boxes' margin (surface_index.cpp)
  struct Build;  // the tree builder (surface_index.cpp)
  // The walk of closestWithin, and with kRunnerUp that of closestWithinRunnerUp (surface_index.cpp).
  template <bool kRunnerUp>
  SurfaceHit walkClosest(const glm::dvec3& p, double radius, const std::function<bool(uint32_t)>& accept,
                         double margin, RunnerUp* runnerUp) const;
};

}  // namespace uvp
