// --method paper on the bundled sample: it runs, and where the 1-ring of the nearest original
// vertex holds the true closest face its UVs agree with the exact method's.
#include <doctest/doctest.h>

#include <filesystem>
#include <limits>
#include <map>
#include <tuple>

#include "uvpreserve/gltf.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"

namespace fs = std::filesystem;
using namespace uvp;

TEST_CASE("paper method on the sample agrees with the exact method where its 1-ring holds the closest face") {
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  LoadedScene scene, remesh;
  REQUIRE(loadScene((assets / "sample_scene.glb").string(), {}, scene).ok());
  REQUIRE(loadScene((assets / "sample_remesh.glb").string(), {}, remesh).ok());
  REQUIRE(scene.primitives.size() == 1);
  REQUIRE(remesh.primitives.size() == 1);
  const MeshPrimitive& o = scene.primitives[0];
  const MeshPrimitive& r = remesh.primitives[0];
  const SourceSurface source{o.positions, o.uvs, o.indices, {}};
  const TargetMesh target{r.positions, r.indices, r.normals};
  TransferOptions exact;
  exact.seams = Seams::Off;
  exact.fit = Fit::Point;
  TransferOptions paper = exact;
  paper.method = Method::Paper;
  TransferResult re, rp;
  REQUIRE(transferUVs(source, target, exact, re).ok());
  REQUIRE(transferUVs(source, target, paper, rp).ok());
  REQUIRE(rp.uvs.size() == target.positions.size());

  // The 1-ring of every welded original vertex, and the exact closest face of every remesh vertex.
  std::map<std::tuple<float, float, float>, uint32_t> weld;
  std::vector<uint32_t> welded(o.positions.size());
  std::vector<glm::vec3> unique;
  for (size_t v = 0; v < o.positions.size(); ++v) {
    auto it = weld.emplace(std::make_tuple(o.positions[v].x, o.positions[v].y, o.positions[v].z), uint32_t(unique.size()));
    if (it.second) unique.push_back(o.positions[v]);
    welded[v] = it.first->second;
  }
  std::vector<std::vector<uint32_t>> ring(unique.size());
  for (size_t t = 0; t < o.indices.size() / 3; ++t)
    for (int k = 0; k < 3; ++k) ring[welded[o.indices[3 * t + k]]].push_back(uint32_t(t));
  const SurfaceIndex index(o.positions, o.indices);
  const double texels = scene.materials[0].baseColorWidth;
  REQUIRE(texels == 512);
  size_t inRing = 0, agree = 0;
  double worstInRing = 0;
  for (size_t v = 0; v < target.positions.size(); ++v) {
    const glm::vec3& p = target.positions[v];
    uint32_t nearest = 0;
    double best = std::numeric_limits<double>::infinity();
    for (uint32_t u = 0; u < unique.size(); ++u) {
      double d = glm::dot(glm::dvec3(unique[u] - p), glm::dvec3(unique[u] - p));
      if (d < best) { best = d; nearest = u; }
    }
    uint32_t face = index.closest(glm::dvec3(p)).triangle;
    bool held = std::find(ring[nearest].begin(), ring[nearest].end(), face) != ring[nearest].end();
    double err = glm::length(glm::dvec2(rp.uvs[v] - re.uvs[v])) * texels;
    if (held) {
      ++inRing;
      worstInRing = std::max(worstInRing, err);
      agree += err < 0.05;
    }
  }
  MESSAGE("1-ring holds the closest face for " << inRing << " of " << target.positions.size()
                                               << " vertices; worst difference there " << worstInRing << " texels");
  CHECK(inRing > target.positions.size() / 2);
  // The paper projects onto the face's plane, the exact method onto the face: where a vertex
  // floats beside a face's edge the two differ by the (tiny) projection offset.
  CHECK(double(agree) >= 0.99 * double(inRing));
  CHECK(worstInRing < 0.5);
}
