// Watertight output (TransferOptions::watertight, src/conform.cpp): the cracks the seam cut and
// the refinement leave are closed, and the UVs drawn stay the same.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include "test_surfaces.h"
#include "transfer_internal.h"
#include "uvpreserve/closest_point.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"

using namespace uvp;
namespace fs = std::filesystem;
namespace ts = uvp::testsurf;

namespace {

// The ends of the edges with one triangle, in the connectivity of the exact positions (the
// output splits vertices along UV seams; the surface is what the positions join), as positions,
// two per edge. Triangles with two corners at one position draw nothing and are not counted.
std::vector<glm::vec3> openEdgeEnds(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices) {
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> uses;
  auto key = [&](uint32_t v) { return std::array<float, 3>{positions[v].x, positions[v].y, positions[v].z}; };
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const auto a = key(indices[t]), b = key(indices[t + 1]), c = key(indices[t + 2]);
    if (a == b || b == c || a == c) continue;
    for (auto [u, v] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) ++uses[{std::min(u, v), std::max(u, v)}];
  }
  std::vector<glm::vec3> out;
  for (const auto& [edge, n] : uses)
    if (n == 1)
      for (const auto& e : {edge.first, edge.second}) out.emplace_back(e[0], e[1], e[2]);
  return out;
}

size_t openEdges(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices) {
  return openEdgeEnds(positions, indices).size() / 2;
}

// Every triangle of `closed` lies in a triangle of `plain` and draws the UVs it draws there: at
// each triangle's centre, some plain triangle within `radius` of it gives, interpolated there,
// closed's UV there (a centre may lie as close to the triangle across a seam, whose UVs are
// another chart's: the best of them counts; a split point may lie a few float steps off its
// edge, so the radius is a few steps at the coordinates' magnitude). Returns the worst difference
// over the triangles, infinity where none lies within the radius.
double worstDrawnDifference(const std::vector<glm::vec3>& plainPositions, const std::vector<glm::vec2>& plainUVs,
                            const std::vector<uint32_t>& plainIndices, const std::vector<glm::vec3>& positions,
                            const std::vector<glm::vec2>& uvs, const std::vector<uint32_t>& indices) {
  double scale = 0;
  for (const glm::vec3& p : plainPositions) scale = std::max({scale, double(std::abs(p.x)), double(std::abs(p.y)), double(std::abs(p.z))});
  const double radius = 32 * double(std::numeric_limits<float>::epsilon()) * scale;
  const SurfaceIndex index(plainPositions, plainIndices);
  double worst = 0;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const glm::dvec3 a(positions[indices[t]]), b(positions[indices[t + 1]]), c(positions[indices[t + 2]]);
    // A sliver (all corners near one line) draws next to nothing, and its centre lies as near the
    // slivers beside it: not compared.
    const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    if (glm::length(glm::cross(b - a, c - a)) <= 1e-3 * longest * longest) continue;
    const glm::dvec3 centre = (a + b + c) / 3.0;
    const glm::dvec2 uv = (glm::dvec2(uvs[indices[t]]) + glm::dvec2(uvs[indices[t + 1]]) + glm::dvec2(uvs[indices[t + 2]])) / 3.0;
    double best = std::numeric_limits<double>::infinity();
    index.closestWithin(centre, radius, [&](uint32_t f) {
      const uint32_t* v = &plainIndices[3 * size_t(f)];
      const TrianglePoint hit = closestPointOnTriangle(centre, glm::dvec3(plainPositions[v[0]]), glm::dvec3(plainPositions[v[1]]),
                                                       glm::dvec3(plainPositions[v[2]]));
      if (hit.distanceSquared <= radius * radius) {
        const glm::dvec2 there = glm::dvec2(plainUVs[v[0]]) * hit.barycentric.x + glm::dvec2(plainUVs[v[1]]) * hit.barycentric.y +
                                 glm::dvec2(plainUVs[v[2]]) * hit.barycentric.z;
        best = std::min(best, glm::length(there - uv));
      }
      return false;  // every triangle within the radius is seen
    });
    worst = std::max(worst, best);
  }
  return worst;
}

}  // namespace

TEST_CASE("conform: a T-junction splits the triangle whose edge runs past it, on its own UVs, and near copies of a point join") {
  // Below the x axis one triangle (a, c, b) has the edge b -> a; above it two triangles meet at
  // w = (1, 0), a vertex the lower triangle does not have: a T-junction. The right one's corner on
  // the axis is a copy of w a float step off. Upper UVs come from another chart than the lower.
  TransferResult r;
  const float off = std::nextafter(1.0f, 2.0f);
  r.positions = {{0, 0, 0}, {2, 0, 0}, {1, -1, 0}, {1, 0, 0}, {1, 1, 0}, {off, 0, 0}, {0, 0, 0}, {2, 0, 0}};
  r.uvs = {{0.0f, 0.5f}, {0.4f, 0.5f}, {0.2f, 0.3f}, {0.7f, 0.6f}, {0.7f, 0.8f}, {0.7f, 0.6f}, {0.6f, 0.6f}, {0.8f, 0.6f}};
  r.normals.assign(r.positions.size(), glm::vec3(0, 0, 1));
  r.sourceVertex = {0, 1, 2, UINT32_MAX, 4, UINT32_MAX, 0, 1};
  r.matchDistance = {0, 0.25f, 0, 0, 0, 0, 0, 0.25f};
  r.indices = {0, 2, 1,   // lower: (a, c, b)
               6, 3, 4,   // upper left: (a', w, d)
               5, 7, 4};  // upper right: (w', b', d)
  r.group = {0, 1, 1};
  std::vector<uint32_t> region = {10, 20, 21};
  CHECK(openEdges(r.positions, r.indices) == 9);  // (w and its copy differ: no edge is shared)

  const detail::ConformStats stats = detail::closeCracks(r, region);
  CHECK(stats.positionsSnapped == 1);
  CHECK(stats.trianglesSplit == 1);
  CHECK(stats.trianglesAdded == 1);
  CHECK(stats.verticesAdded == 1);  // w's own UV is the other chart's: the lower side gets its own vertex
  CHECK(r.positions[5] == glm::vec3(1, 0, 0));  // w' joined w
  REQUIRE(r.indices.size() == 12);
  REQUIRE(r.positions.size() == 9);
  const uint32_t n = 8;  // the new vertex: at w, on the lower triangle's UVs halfway from b to a
  CHECK(r.positions[n] == glm::vec3(1, 0, 0));
  CHECK(r.uvs[n].x == doctest::Approx(0.2f));
  CHECK(r.uvs[n].y == doctest::Approx(0.5f));
  CHECK(r.matchDistance[n] == doctest::Approx(0.125f));
  CHECK(r.sourceVertex[n] == UINT32_MAX);
  CHECK(r.normals[n] == glm::vec3(0, 0, 1));
  // The lower triangle is now two, fanned from c, in its winding; the upper ones as they were.
  const std::vector<uint32_t> want = {1, n, 2, n, 0, 2, 6, 3, 4, 5, 7, 4};
  std::vector<std::array<uint32_t, 3>> got, expected;
  for (size_t t = 0; t < 12; t += 3) {
    got.push_back({r.indices[t], r.indices[t + 1], r.indices[t + 2]});
    expected.push_back({want[t], want[t + 1], want[t + 2]});
  }
  for (auto* list : {&got, &expected})
    for (auto& tri : *list) std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
  std::sort(got.begin(), got.end());
  std::sort(expected.begin(), expected.end());
  CHECK(got == expected);
  for (size_t t = 0; t < 12; t += 3) {  // all counter-clockwise seen from +z
    const glm::vec3 a = r.positions[r.indices[t]], b = r.positions[r.indices[t + 1]], c = r.positions[r.indices[t + 2]];
    CHECK(glm::cross(b - a, c - a).z > 0);
  }
  // Group and region follow the triangles: the two lower pieces keep the lower triangle's.
  REQUIRE(r.group.size() == 4);
  REQUIRE(region.size() == 4);
  for (size_t t = 0; t < 4; ++t) {
    const bool lower = r.indices[3 * t] == 2 || r.indices[3 * t + 1] == 2 || r.indices[3 * t + 2] == 2;
    CHECK(r.group[t] == (lower ? 0 : 1));
    CHECK((region[t] == 10) == lower);
  }
  CHECK(openEdges(r.positions, r.indices) == 4);  // the outline alone: a-c, c-b, b-d, d-a

  // When the vertex already at the T point carries the lower triangle's own UVs there, the split
  // reuses it.
  TransferResult same = r;
  same.indices = {0, 2, 1, 6, 3, 4, 3, 7, 4};
  same.group = {0, 1, 1};
  same.positions.resize(8);
  same.uvs.resize(8);
  same.normals.resize(8);
  same.sourceVertex.resize(8);
  same.matchDistance.resize(8);
  same.uvs[3] = {0.2f, 0.5f};
  std::vector<uint32_t> none;
  const detail::ConformStats reused = detail::closeCracks(same, none);
  CHECK(reused.trianglesSplit == 1);
  CHECK(reused.verticesAdded == 0);
  CHECK(same.positions.size() == 8);
  CHECK(openEdges(same.positions, same.indices) == 4);
  CHECK(none.empty());
}

TEST_CASE("conform: with watertight, closed remeshes come out closed and draw the same UVs") {
  struct Pair {
    std::string name;
    SourceSurface source;
    TargetMesh target;
  };
  std::vector<Pair> pairs;
  {
    const ts::Surface cube = ts::cube(8);
    const ts::Target remesh = ts::cubeRemesh(5);
    pairs.push_back({"cube", SourceSurface{cube.positions, cube.uvs, cube.indices, {}}, TargetMesh{remesh.positions, remesh.indices, {}}});
  }
  {
    const ts::Surface cylinder = ts::cylinder(48, 8);
    const ts::Target remesh = ts::cylinderRemesh(13, 5);
    pairs.push_back({"cylinder", SourceSurface{cylinder.positions, cylinder.uvs, cylinder.indices, {}},
                     TargetMesh{remesh.positions, remesh.indices, {}}});
  }
  for (const Pair& pair : pairs) {
    CAPTURE(pair.name);
    const size_t remeshOpen = openEdges(pair.target.positions, pair.target.indices);
    TransferOptions options;
    options.groupTextureSize = {glm::dvec2(1024.0)};
    options.threads = 1;
    TransferResult plain, closed;
    REQUIRE(transferUVs(pair.source, pair.target, options, plain).ok());
    options.watertight = true;
    REQUIRE(transferUVs(pair.source, pair.target, options, closed).ok());
    const size_t before = openEdges(plain.positions, plain.indices), after = openEdges(closed.positions, closed.indices);
    MESSAGE(pair.name << ": open edges remesh " << remeshOpen << ", output " << before << ", watertight " << after
                      << "; triangles " << plain.indices.size() / 3 << " -> " << closed.indices.size() / 3);
    // Open edges only where the remesh is open: none on the cube; on the open cylinder (its
    // rims at z = 0 and z = 1), only along the rims, which the cut and the refinement split.
    if (remeshOpen == 0) CHECK(after == 0);
    for (const glm::vec3& e : openEdgeEnds(closed.positions, closed.indices))
      CHECK((std::abs(e.z) < 1e-6f || std::abs(e.z - 1.0f) < 1e-6f));
    if (pair.name == "cylinder") CHECK(before > after);
    CHECK(closed.indices.size() >= plain.indices.size());
    CHECK(worstDrawnDifference(plain.positions, plain.uvs, plain.indices, closed.positions, closed.uvs, closed.indices) <= 1e-5);
    // The same for any thread count.
    options.threads = 2;
    TransferResult again;
    REQUIRE(transferUVs(pair.source, pair.target, options, again).ok());
    CHECK(again.indices == closed.indices);
    CHECK(again.positions == closed.positions);
    CHECK(again.uvs == closed.uvs);
  }

  // Real voxel remeshes (closed) of scanned figures: their cut and refined outputs have open edges
  // (T-junctions where a seam ends inside a triangle or a point was rounded on each side); with
  // watertight none, and the triangles still draw the UVs of the plain output.
  for (const std::string name : {"sydney_vox2500", "mrfixit_vox2500"}) {
    const fs::path dir = fs::path(UVP_SHARED_DIR) / "cases" / name;
    if (!fs::exists(dir / "scene.glb")) {
      MESSAGE("no shared case " << name << ": skipped");
      continue;
    }
    CAPTURE(name);
    ConvertOptions options;
    options.measureQuality = false;
    ConvertResult plain, closed;
    REQUIRE(convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), options, plain).ok());
    options.transfer.watertight = true;
    REQUIRE(convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), options, closed).ok());
    REQUIRE(plain.primitives.size() == closed.primitives.size());
    size_t remeshOpen = 0;
    for (const MeshPrimitive& p : plain.remesh.primitives) remeshOpen += openEdges(p.positions, p.indices);
    // The output primitives split the remesh by material: their open edges are counted together.
    auto joined = [](const std::vector<OutputPrimitive>& list, std::vector<glm::vec3>& positions, std::vector<glm::vec2>& uvs,
                     std::vector<uint32_t>& indices) {
      for (const OutputPrimitive& p : list) {
        const uint32_t base = uint32_t(positions.size());
        positions.insert(positions.end(), p.positions.begin(), p.positions.end());
        uvs.insert(uvs.end(), p.uvs.begin(), p.uvs.end());
        for (uint32_t i : p.indices) indices.push_back(base + i);
      }
    };
    std::vector<glm::vec3> pa, pb;
    std::vector<glm::vec2> ua, ub;
    std::vector<uint32_t> ia, ib;
    joined(plain.primitives, pa, ua, ia);
    joined(closed.primitives, pb, ub, ib);
    const size_t before = openEdges(pa, ia), after = openEdges(pb, ib);
    const double worst = worstDrawnDifference(pa, ua, ia, pb, ub, ib);
    MESSAGE(name << ": open edges " << before << " -> " << after << "; triangles " << ia.size() / 3 << " -> " << ib.size() / 3
                 << "; worst UV difference " << worst);
    CHECK(before > 0);
    // sydney_vox2500 closes completely; mrfixit_vox2500 keeps one triangle-shaped gap at its
    // mirror plane, where the two halves' copies of a point lie 3e-5 apart (more than the few
    // float steps the pass joins): 4,423 open edges -> 3.
    CHECK(after * 1000 <= before);
    if (name == "sydney_vox2500") CHECK(after == 0);
    CHECK(worst <= 1e-5);
    CHECK(remeshOpen == 0);
  }
}
