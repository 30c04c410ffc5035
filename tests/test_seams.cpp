// Seam handling and fold awareness on generated surfaces with known answers: a cube with six
// charts, a cylinder with one wrap-around cut, a thin shell and a fold. Each test shows the
// per-vertex transfer (the paper's behaviour) failing where the seam-aware one succeeds.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "test_surfaces.h"
#include "transfer_internal.h"
#include "uvpreserve/quality.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"

using namespace uvp;
namespace ts = uvp::testsurf;

namespace {

SourceSurface toSource(const ts::Surface& s) { return SourceSurface{s.positions, s.uvs, s.indices, {}}; }
TargetMesh toTarget(const ts::Target& t) { return TargetMesh{t.positions, t.indices, {}}; }

TransferResult run(const SourceSurface& s, const TargetMesh& t, Seams seams, Fit fit, Method method = Method::Exact) {
  TransferOptions o;
  o.seams = seams;
  o.fit = fit;
  o.method = method;
  o.groupTextureSize = {glm::dvec2(1024.0)};
  TransferResult r;
  REQUIRE(transferUVs(s, t, o, r).ok());
  REQUIRE(r.uvs.size() == r.positions.size());
  return r;
}

TexelErrorStats texelError(const SourceSurface& s, const TransferResult& r) {
  TextureSpace space;
  space.width = space.height = 1024;
  space.repeatU = space.repeatV = false;
  return summarizeTexelErrors(sampleTexelErrors(s, {space}, r.positions, r.uvs, r.indices, 1));
}

glm::dvec3 centroid(const TransferResult& r, size_t t) {
  return (glm::dvec3(r.positions[r.indices[3 * t]]) + glm::dvec3(r.positions[r.indices[3 * t + 1]]) +
          glm::dvec3(r.positions[r.indices[3 * t + 2]])) / 3.0;
}

}  // namespace

TEST_CASE("seams: cube with six charts, no output triangle spans a chart") {
  const SourceSurface s = toSource(ts::cube(8));
  const TargetMesh t = toTarget(ts::cubeRemesh(5));
  // Per vertex: a vertex on a cube edge belongs to two charts but gets one UV.
  TransferResult off = run(s, t, Seams::Off, Fit::Point);
  CHECK(texelError(s, off).shareOver1 > 0.05);
  for (Fit fit : {Fit::Point, Fit::L2}) {
    TransferResult cut = run(s, t, Seams::Cut, fit);
    TexelErrorStats q = texelError(s, cut);
    CHECK(q.max < 0.01);
    // Every corner UV lies in the chart (atlas cell) of the face its triangle is on.
    size_t spanning = 0;
    for (size_t tri = 0; tri < cut.indices.size() / 3; ++tri) {
      glm::vec2 c = ts::cubeUV(glm::vec3(centroid(cut, tri)));
      const float x0 = std::floor(c.x * 3) / 3, y0 = std::floor(c.y * 3) / 3;
      for (int k = 0; k < 3; ++k) {
        glm::vec2 uv = cut.uvs[cut.indices[3 * tri + k]];
        if (uv.x < x0 - 1e-5f || uv.x > x0 + 1 / 3.f + 1e-5f || uv.y < y0 - 1e-5f || uv.y > y0 + 1 / 3.f + 1e-5f) ++spanning;
      }
    }
    CHECK(spanning == 0);
    // The remesh's shape does not change: every output vertex lies on the cube.
    for (const glm::vec3& p : cut.positions) {
      float m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
      CHECK(m == doctest::Approx(0.5f).epsilon(1e-5));
    }
  }
}

TEST_CASE("seams: cylinder with a wrap-around cut is split along the cut") {
  const SourceSurface s = toSource(ts::cylinder(24, 6));
  TargetMesh t = toTarget(ts::cylinderRemesh(67, 4));
  // Put the remesh's vertices on the original (a 24-gon prism), as a remesher following it would.
  const SurfaceIndex index(s.positions, s.indices);
  for (glm::vec3& p : t.positions) p = glm::vec3(index.closest(glm::dvec3(p)).point);
  TransferResult off = run(s, t, Seams::Off, Fit::Point);
  auto maxJump = [](const TransferResult& r) {
    double worst = 0;
    for (size_t tri = 0; tri < r.indices.size() / 3; ++tri)
      for (int k = 0; k < 3; ++k)
        worst = std::max(worst, double(std::abs(r.uvs[r.indices[3 * tri + k]].x - r.uvs[r.indices[3 * tri + (k + 1) % 3]].x)));
    return worst;
  };
  CHECK(maxJump(off) > 0.5);  // triangles across the cut interpolate u from ~1 back to ~0
  CHECK(texelError(s, off).shareOver10 > 0.01);
  TransferResult cut = run(s, t, Seams::Cut, Fit::L2);
  CHECK(maxJump(cut) < 0.1);
  // Texel error at the samples that lie on the original (remesh triangles inside one facet).
  TextureSpace space;
  space.width = space.height = 1024;
  space.repeatU = space.repeatV = false;
  std::vector<double> errors = sampleTexelErrors(s, {space}, cut.positions, cut.uvs, cut.indices, 1);
  const glm::dvec3 kSample[4] = {{1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2}, {0.2, 0.2, 0.6}};
  double worstOn = 0, worstAll = 0;
  size_t on = 0;
  for (size_t tri = 0; tri < cut.indices.size() / 3; ++tri)
    for (int k = 0; k < 4; ++k) {
      glm::dvec3 p(0.0);
      for (int c = 0; c < 3; ++c) p += kSample[k][c] * glm::dvec3(cut.positions[cut.indices[3 * tri + c]]);
      worstAll = std::max(worstAll, errors[4 * tri + k]);
      if (std::sqrt(index.closest(p).distanceSquared) > 1e-6) continue;
      worstOn = std::max(worstOn, errors[4 * tri + k]);
      ++on;
    }
  MESSAGE("cylinder cut: " << on << " samples on the original, worst " << worstOn << " texels; worst anywhere "
                           << worstAll << "; vertices " << t.positions.size() << " -> " << cut.positions.size());
  CHECK(on > 50);
  CHECK(worstOn < 0.01);
  CHECK(worstAll < 0.5);
  CHECK(cut.stats.verticesAddedBySeams > 0);
  // New vertices lie on the remesh's own triangles, chords of the 24-gon: never outside it.
  for (const glm::vec3& p : cut.positions) {
    double r = std::hypot(double(p.x), double(p.y));
    CHECK(r <= ts::kCylinderRadius * (1 + 1e-5));
    CHECK(r >= ts::kCylinderRadius * std::cos(ts::kPi / 24) * 0.99);
  }
}

TEST_CASE("seams: split takes no triangle across a cut inside one chart (a cylinder's wrap-around)") {
  // The cylinder's chart is one region: its faces either side of the wrap-around edge are
  // connected the long way round, so region ids alone cannot tell a triangle across the cut.
  const SourceSurface s = toSource(ts::cylinder(24, 6));
  const TargetMesh t = toTarget(ts::cylinderRemesh(67, 4));
  const detail::Regions regions = detail::computeRegions(s);
  REQUIRE(regions.count == 1);
  for (Fit fit : {Fit::Point, Fit::L2}) {
    CAPTURE(int(fit));
    const TransferResult split = run(s, t, Seams::Split, fit);
    // No triangle is cut, only vertices are split: the corners of the triangles across the cut
    // take the UVs of the centre's side, extended past it.
    CHECK(split.indices.size() == t.indices.size());
    CHECK(split.stats.verticesAddedBySeams > 0);
    size_t across = 0;
    for (size_t tri = 0; tri < split.indices.size() / 3; ++tri) {
      double spread = 0;
      for (int k = 0; k < 3; ++k)
        spread = std::max(spread, double(std::abs(split.uvs[split.indices[3 * tri + k]].x -
                                                  split.uvs[split.indices[3 * tri + (k + 1) % 3]].x)));
      // One remesh triangle spans under a tenth of the way round: its u spread is under 0.1.
      CHECK(spread < 0.1);
      across += spread >= 0.1;
    }
    CHECK(across == 0);
    // A sample on the far side of the cut inside a triangle across it would be a period off (the
    // corners' UVs are the centre's side's); here every sample lies on its triangle's centre side.
    // (Before: 1.5% of the samples over 10 texels, the worst 614, the triangles across the cut
    // interpolating u from 1 back to 0.)
    const TexelErrorStats q = texelError(s, split);
    MESSAGE("cylinder split: " << 100 * q.shareOver10 << "% of samples over 10 texels, max " << q.max
                               << "; vertices " << t.positions.size() << " -> " << split.positions.size());
    CHECK(q.shareOver10 == 0);
    CHECK(q.max < 1.0);
  }
}

TEST_CASE("folds: thin shell, each remesh sheet takes its UVs from its own sheet") {
  const double gap = 0.005;
  const SourceSurface s = toSource(ts::thinShell(10, gap));
  ts::Target shell = ts::thinShellRemesh(7, gap);
  // Each remesh sheet floats 0.6 gap towards the other original sheet: its nearest point is on
  // the wrong sheet, but the wrong sheet faces the other way.
  const size_t perSheet = shell.positions.size() / 2;
  for (size_t v = 0; v < shell.positions.size(); ++v) shell.positions[v].z += float(v < perSheet ? -0.6 * gap : 0.6 * gap);
  const TargetMesh t = toTarget(shell);
  auto wrongSheet = [&](const TransferResult& r) {
    size_t wrong = 0;
    for (size_t tri = 0; tri < r.indices.size() / 3; ++tri) {
      glm::dvec3 a(r.positions[r.indices[3 * tri]]), b(r.positions[r.indices[3 * tri + 1]]), c(r.positions[r.indices[3 * tri + 2]]);
      bool sheetA = glm::cross(b - a, c - a).z > 0;  // sheet A faces +z
      for (int k = 0; k < 3; ++k) {
        float u = r.uvs[r.indices[3 * tri + k]].x;
        if (sheetA ? u > 0.5f + 1e-4f : u < 0.5f - 1e-4f) ++wrong;
      }
    }
    return wrong;
  };
  CHECK(wrongSheet(run(s, t, Seams::Off, Fit::Point, Method::Paper)) > 0);  // the paper's nearest vertex
  TransferResult r = run(s, t, Seams::Cut, Fit::L2);
  CHECK(wrongSheet(r) == 0);
  // And each vertex gets its own sheet's analytic UV.
  for (size_t v = 0; v < r.positions.size(); ++v) {
    if (r.sourceVertex[v] == UINT32_MAX) continue;
    const glm::vec3& p = r.positions[v];
    glm::vec2 expect = ts::thinShellSheetUV(r.sourceVertex[v] < perSheet ? 0 : 1, p.x, p.y);
    CHECK(glm::length(r.uvs[v] - expect) < 1e-4f);
  }
}

TEST_CASE("folds: an inside-out remesh of a thin shell still takes each sheet's UVs, and keeps its orientation") {
  const double gap = 0.005;
  const SourceSurface s = toSource(ts::thinShell(10, gap));
  ts::Target shell = ts::thinShellRemesh(7, gap);
  const size_t perSheet = shell.positions.size() / 2;
  // Near x = 0 each remesh sheet floats 0.6 gap towards the other original sheet, as in the test
  // above (where its nearest point lies on the wrong sheet, which faces the other way); elsewhere
  // it lies on its own sheet, as most of a real remesh does (where the two sides are far apart).
  // Its outward orientation: sheet 0 (z > 0) faces +z, its vertex normals too.
  for (size_t v = 0; v < shell.positions.size(); ++v)
    if (shell.positions[v].x < 0.15f) shell.positions[v].z += float(v < perSheet ? -0.6 * gap : 0.6 * gap);
  const TargetMesh outward = toTarget(shell);
  auto faceZ = [](const std::vector<glm::vec3>& pos, const uint32_t* v) {
    const glm::dvec3 a(pos[v[0]]), b(pos[v[1]]), c(pos[v[2]]);
    return glm::cross(b - a, c - a).z;
  };
  std::vector<glm::vec3> outwardNormals(outward.positions.size());
  for (size_t v = 0; v < outwardNormals.size(); ++v) outwardNormals[v] = glm::vec3(0, 0, v < perSheet ? 1 : -1);
  // Which sheets (bit 0: sheet 0, bit 1: sheet 1; each sheet is a connected part of the remesh)
  // have their winding, and their normals, reversed.
  struct Variant {
    const char* name;
    int windingSheets;
    bool withNormals;
    int normalSheets;
  };
  for (const Variant& variant : {Variant{"winding reversed", 3, false, 0},
                                 Variant{"winding reversed, normals given outward", 3, true, 0},
                                 Variant{"normals reversed", 0, true, 3},
                                 Variant{"winding and normals reversed", 3, true, 3},
                                 Variant{"outward, with normals", 0, true, 0},
                                 Variant{"one sheet's winding reversed (one part of two)", 2, false, 0},
                                 Variant{"one sheet's normals reversed", 0, true, 1},
                                 Variant{"one sheet's winding, the other's normals reversed", 1, true, 2}}) {
    const std::string name = variant.name;
    CAPTURE(name);
    auto sheetOf = [&](uint32_t vertex) { return vertex < perSheet ? 0 : 1; };
    TargetMesh t = outward;
    for (size_t i = 0; i + 2 < t.indices.size(); i += 3)
      if (variant.windingSheets >> sheetOf(t.indices[i]) & 1) std::swap(t.indices[i + 1], t.indices[i + 2]);
    if (variant.withNormals) {
      t.normals = outwardNormals;
      for (size_t v = 0; v < t.normals.size(); ++v)
        if (variant.normalSheets >> sheetOf(uint32_t(v)) & 1) t.normals[v] = -t.normals[v];
    }
    // Without the orientation check, the fold tests turned around and took the other sheet
    // (the nearest one) where the remesh floats towards it.
    const TransferResult r = run(s, t, Seams::Cut, Fit::L2);
    auto bits = [](int mask) { return size_t(mask & 1) + size_t(mask >> 1 & 1); };
    CHECK(r.stats.windingReversed == (variant.windingSheets != 0));
    CHECK(r.stats.normalsReversed == (variant.normalSheets != 0));
    CHECK(r.stats.partsWindingReversed == bits(variant.windingSheets));
    CHECK(r.stats.partsNormalsReversed == bits(variant.normalSheets));
    if (variant.windingSheets || variant.normalSheets) CHECK(r.stats.remeshParts == 2);
    size_t checked = 0, wrong = 0;
    for (size_t v = 0; v < r.positions.size(); ++v) {
      if (r.sourceVertex[v] == UINT32_MAX) continue;
      const glm::vec3& p = r.positions[v];
      const glm::vec2 expect = ts::thinShellSheetUV(sheetOf(r.sourceVertex[v]), p.x, p.y);
      ++checked;
      wrong += glm::length(r.uvs[v] - expect) >= 1e-4f;
    }
    CHECK(checked == outward.positions.size());
    CHECK(wrong == 0);
    // The output keeps the remesh's orientation: every triangle faces as the target's triangles
    // of its sheet do (outward, sheet 0 faces +z and sheet 1 -z), and the normals are the
    // target's, new vertices' too.
    // (the sheet of an output triangle or vertex by its UVs, checked above: sheet 0's u is
    // below 0.5, sheet 1's above)
    auto up = [](int sheet, int reversedSheets) { return (sheet == 0) != bool(reversedSheets >> sheet & 1); };
    size_t turned = 0;
    for (size_t tri = 0; tri < r.indices.size() / 3; ++tri) {
      const uint32_t* v = &r.indices[3 * tri];
      const int sheet = r.uvs[v[0]].x + r.uvs[v[1]].x + r.uvs[v[2]].x < 1.5f ? 0 : 1;
      turned += (faceZ(r.positions, v) > 0) != up(sheet, variant.windingSheets);
    }
    CHECK(turned == 0);
    if (variant.withNormals) {
      REQUIRE(r.normals.size() == r.positions.size());
      size_t newTurned = 0;
      for (size_t v = 0; v < r.positions.size(); ++v) {
        if (r.sourceVertex[v] != UINT32_MAX) {
          CHECK(r.normals[v] == t.normals[r.sourceVertex[v]]);
        } else {
          const int sheet = r.uvs[v].x < 0.5f ? 0 : 1;
          newTurned += (r.normals[v].z > 0) != up(sheet, variant.normalSheets);
        }
      }
      CHECK(newTurned == 0);
    }
  }
}

TEST_CASE("folds: a hairpin fold, each remesh vertex takes its UV from its own leg") {
  const SourceSurface s = toSource(ts::fold(80));
  ts::Target f = ts::foldRemesh(57);
  std::vector<float> ownU(f.positions.size());
  for (size_t v = 0; v < f.positions.size(); ++v) ownU[v] = ts::foldUV(f.positions[v]).x;
  // Push every vertex 0.006 towards the inside of the fold: where the legs are 0.01 apart the
  // other leg is then nearer than its own.
  std::vector<glm::dvec3> normals(f.positions.size(), glm::dvec3(0.0));
  for (size_t i = 0; i < f.indices.size(); i += 3) {
    glm::dvec3 a(f.positions[f.indices[i]]), b(f.positions[f.indices[i + 1]]), c(f.positions[f.indices[i + 2]]);
    glm::dvec3 n = glm::cross(b - a, c - a);
    for (int k = 0; k < 3; ++k) normals[f.indices[i + k]] += n;
  }
  for (size_t v = 0; v < f.positions.size(); ++v) f.positions[v] -= glm::vec3(0.006 * glm::normalize(normals[v]));
  const TargetMesh t = toTarget(f);
  auto wrongLeg = [&](const TransferResult& r) {
    size_t wrong = 0;
    for (size_t v = 0; v < r.positions.size(); ++v)
      if (r.sourceVertex[v] != UINT32_MAX && std::abs(r.uvs[v].x - ownU[r.sourceVertex[v]]) > 0.05f) ++wrong;
    return wrong;
  };
  TransferResult paper = run(s, t, Seams::Off, Fit::Point, Method::Paper);
  CHECK(wrongLeg(paper) > 0);
  TransferResult r = run(s, t, Seams::Cut, Fit::L2);
  CHECK(wrongLeg(r) == 0);
}

TEST_CASE("folds: a double-sided sheet (each face twice, once each way) gives each side of a thin remesh that side's UVs") {
  // Leaves, cloth, paper: a sheet modelled with both sides, the back a reversed copy of the front
  // at the same positions, its UVs in the other half of the atlas (front u in [0.05, 0.45], back
  // u in [0.55, 0.95]). A voxel remesher wraps it in a thin shell: a top facing +z just above, a
  // bottom facing -z just below. Every point's closest points on both sides coincide, so the
  // side facing the point is its side (before: both sides took the front's UVs, and the bottom
  // was reported inside out).
  SourceSurface s;
  const int n = 8;
  for (int side = 0; side < 2; ++side) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const float x = float(i) / n, y = float(j) / n;
        s.positions.push_back(glm::vec3(x, y, 0.0f));
        s.uvs.push_back(glm::vec2(0.05f + 0.4f * x + 0.5f * float(side), 0.05f + 0.9f * y));
      }
    const size_t first = s.indices.size();
    // The back's cells split along the other diagonal every other cell (its own triangulation),
    // and wound the other way.
    ts::detail::gridTriangles(s.indices, base, n, n, side == 1);
    if (side == 1)
      for (size_t k = first; k < s.indices.size(); k += 3) std::swap(s.indices[k + 1], s.indices[k + 2]);
  }
  const glm::dvec3 front = detail::triangleNormal(glm::dvec3(s.positions[s.indices[0]]), glm::dvec3(s.positions[s.indices[1]]),
                                          glm::dvec3(s.positions[s.indices[2]]));
  REQUIRE(front.z > 0.99);
  const size_t half = s.indices.size() / 2;
  REQUIRE(detail::triangleNormal(glm::dvec3(s.positions[s.indices[half]]), glm::dvec3(s.positions[s.indices[half + 1]]),
                         glm::dvec3(s.positions[s.indices[half + 2]])).z < -0.99);
  TargetMesh t;
  const int m = 5;
  for (int side = 0; side < 2; ++side) {
    const uint32_t base = uint32_t(t.positions.size());
    for (int j = 0; j <= m; ++j)
      for (int i = 0; i <= m; ++i)
        t.positions.push_back(glm::vec3(float(i) / m * 0.98f + 0.01f, float(j) / m * 0.98f + 0.01f, side == 0 ? 0.004f : -0.004f));
    const size_t first = t.indices.size();
    ts::detail::gridTriangles(t.indices, base, m, m, false);
    if (side == 1)
      for (size_t k = first; k < t.indices.size(); k += 3) std::swap(t.indices[k + 1], t.indices[k + 2]);
  }
  for (Seams seams : {Seams::Cut, Seams::Off})
    for (Fit fit : {Fit::Point, Fit::L2}) {
      CAPTURE(int(seams));
      CAPTURE(int(fit));
      const TransferResult r = run(s, t, seams, fit);
      CHECK_FALSE(r.stats.windingReversed);
      for (size_t v = 0; v < r.positions.size(); ++v) {
        CAPTURE(v);
        const double x = r.positions[v].x, z = r.positions[v].z;
        const double expected = 0.05 + 0.4 * x + (z < 0 ? 0.5 : 0.0);
        CHECK(r.uvs[v].x == doctest::Approx(expected).epsilon(1e-4));
      }
    }
}

TEST_CASE("folds: an opposing face under the point is kept when the agreeing one is no other sheet") {
  // A flat sheet (z = 0, facing +z) in two charts side by side, the seam at x = 0.5; the left
  // chart's column of cells along the seam has flipped winding (an export defect: those faces
  // face -z). Remesh points hover 1e-4 above that column, facing +z: their nearest face opposes
  // them, and the nearest agreeing faces are across the seam. Those are no second sheet a hair
  // behind the first (they touch the nearest face, and the point does not lie between them):
  // the closest point (the left chart) is the answer. Offsets from the seam: 5e-4 (five times
  // the nearest distance away: a reach of 1e-3 of the diagonal took the right chart there, half
  // the atlas away) and 0.5e-4 (within 1.5 times it: taking any agreeing face did).
  SourceSurface s;
  const int n = 5;  // cells per half along x, 2n along y
  for (int half = 0; half < 2; ++half) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int j = 0; j <= 2 * n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = 0.5 * half + 0.5 * double(i) / n, y = double(j) / (2 * n);
        s.positions.push_back(glm::vec3(float(x), float(y), 0.0f));
        s.uvs.push_back(glm::vec2(float(half == 0 ? 0.4 * x : 0.6 + 0.4 * (x - 0.5)), float(y)));
      }
    const size_t first = s.indices.size();
    ts::detail::gridTriangles(s.indices, base, n, 2 * n, false);
    if (half == 0)  // the column of cells next to the seam: i = n - 1
      for (size_t t = first; t < s.indices.size(); t += 3) {
        const float cx = (s.positions[s.indices[t]].x + s.positions[s.indices[t + 1]].x + s.positions[s.indices[t + 2]].x) / 3;
        if (cx > 0.4f) std::swap(s.indices[t + 1], s.indices[t + 2]);
      }
  }
  for (const float offset : {5e-4f, 0.5e-4f}) {
    TargetMesh t;
    for (int k = 0; k <= 4; ++k) t.positions.push_back(glm::vec3(0.5f - offset, 0.3f + 0.1f * float(k), 1e-4f));
    t.positions.push_back(glm::vec3(0.45f, 0.5f, 1e-4f));
    for (uint32_t k = 0; k < 4; ++k) t.indices.insert(t.indices.end(), {k, 5, k + 1});  // a fan, facing +z
    t.normals.assign(t.positions.size(), glm::vec3(0, 0, 1));
    for (Fit fit : {Fit::Point, Fit::L2}) {
      CAPTURE(offset);
      CAPTURE(int(fit));
      TransferOptions o;
      o.seams = Seams::Off;
      o.fit = fit;
      o.groupTextureSize = {glm::dvec2(1024.0)};
      TransferResult r;
      REQUIRE(transferUVs(s, t, o, r).ok());
      REQUIRE(r.uvs.size() == r.positions.size());
      for (size_t v = 0; v < r.positions.size(); ++v) {
        CAPTURE(v);
        CHECK(r.uvs[v].x == doctest::Approx(0.4 * double(r.positions[v].x)).epsilon(1e-4));
        CHECK(r.uvs[v].y == doctest::Approx(double(r.positions[v].y)).epsilon(1e-4));
      }
    }
  }
}

TEST_CASE("seams: a triangle lying mostly over another chart takes that chart's UVs (region vote)") {
  // One original triangle T cut into an island (T shrunk by `scale` about its centre, a chart of
  // its own) and the ring around it (another chart, on another part of the atlas). The remesh is
  // T itself: its edges and corners lie on the ring, so seam cutting sees no crossing, and
  // without refinement nothing else splits it. Of the 7 sample points of a triangle, the 4
  // inside lie on an island scaled by more than 0.4 (their barycentric coordinates are >= 0.2),
  // the 3 edge midpoints never do.
  const glm::vec3 corner[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const glm::vec3 centre = (corner[0] + corner[1] + corner[2]) / 3.0f;
  auto ringUV = [](const glm::vec3& p) { return glm::vec2(0.4f * p.x, 0.4f * p.y); };
  auto islandUV = [](const glm::vec3& p) { return glm::vec2(0.55f + 0.4f * p.x, 0.5f + 0.3f * p.x + 0.4f * p.y); };
  for (const float scale : {0.55f, 0.3f}) {
    CAPTURE(scale);
    SourceSurface s;
    for (int k = 0; k < 3; ++k) s.positions.push_back(corner[k]);                                 // 0..2 ring
    for (int k = 0; k < 3; ++k) s.positions.push_back(centre + (corner[k] - centre) * scale);    // 3..5 ring
    for (int k = 0; k < 3; ++k) s.positions.push_back(s.positions[3 + size_t(k)]);                 // 6..8 island
    for (size_t i = 0; i < 9; ++i) s.uvs.push_back(i < 6 ? ringUV(s.positions[i]) : islandUV(s.positions[i]));
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t k1 = (k + 1) % 3;
      s.indices.insert(s.indices.end(), {k, k1, 3 + k1, k, 3 + k1, 3 + k});  // the ring's quad on edge k
    }
    s.indices.insert(s.indices.end(), {6, 7, 8});
    TargetMesh t{{corner[0], corner[1], corner[2]}, {0, 1, 2}, {}};
    TransferOptions o;
    o.seams = Seams::Cut;
    o.fit = Fit::Point;
    o.refineTexels = 0;  // the vote alone
    o.groupTextureSize = {glm::dvec2(1024.0)};
    TransferResult r;
    REQUIRE(transferUVs(s, t, o, r).ok());
    REQUIRE(r.indices.size() == 3);
    REQUIRE(r.positions.size() == 3);  // the moved corners' first copies are not kept beside them
    const bool moves = scale > 0.4f;
    for (int k = 0; k < 3; ++k) {
      const glm::vec3& p = r.positions[r.indices[size_t(k)]];
      const glm::vec2 expect = moves ? islandUV(p) : ringUV(p);  // the island's map, carried over the corner
      CHECK(glm::length(r.uvs[r.indices[size_t(k)]] - expect) < 1e-5f);
    }
    CHECK(r.stats.verticesAddedBySeams == 0);
    CHECK(r.stats.trianglesMovedByRegionVote == (moves ? 1u : 0u));
    // Where it moved, its 4 inner samples (the texel-error measure's) are exact.
    if (moves) CHECK(texelError(s, r).max < 0.01);
    // Without the vote (TransferOptions::regionVote, for measuring stages apart) it stays.
    o.regionVote = false;
    TransferResult kept;
    REQUIRE(transferUVs(s, t, o, kept).ok());
    REQUIRE(kept.indices.size() == 3);
    CHECK(kept.stats.trianglesMovedByRegionVote == 0);
    for (int k = 0; k < 3; ++k)
      CHECK(glm::length(kept.uvs[kept.indices[size_t(k)]] - ringUV(kept.positions[kept.indices[size_t(k)]])) < 1e-5f);
  }
}

TEST_CASE("seams: split gives every triangle corners from one region") {
  const SourceSurface s = toSource(ts::cube(6));
  const TargetMesh t = toTarget(ts::cubeRemesh(4));
  TransferResult split = run(s, t, Seams::Split, Fit::Point);
  CHECK(split.stats.verticesAddedBySeams > 0);  // cube-edge vertices are split per chart
  CHECK(texelError(s, split).max < 0.01);
  CHECK(split.indices.size() == t.indices.size());  // split never adds triangles
}

namespace {
// Flat squares [0,1]^2 (z = 0) cut into charts along the 0.1 grid: each chart its own vertices
// (the seams duplicated, positions bit-identical) and its own place in the atlas, uvOf(k, p).
using ChartUV = glm::vec2 (*)(int, const glm::vec3&);
// Chart k over the cells [i0, i1) x [j0, j1) of 0.1.
void addChart(SourceSurface& s, ChartUV uvOf, int k, int i0, int i1, int j0, int j1) {
  const uint32_t base = uint32_t(s.positions.size());
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const glm::vec3 p(float(i) * 0.1f, float(j) * 0.1f, 0.0f);
      s.positions.push_back(p);
      s.uvs.push_back(uvOf(k, p));
    }
  ts::detail::gridTriangles(s.indices, base, i1 - i0, j1 - j0, false);
}

// Three charts at uv = offset + 0.3 p.
const glm::vec2 kChartOffset[3] = {{0.0f, 0.0f}, {0.35f, 0.0f}, {0.7f, 0.0f}};
glm::vec2 offsetUV(int k, const glm::vec3& p) { return kChartOffset[k] + 0.3f * glm::vec2(p); }

// Three charts that meet at one point J = (0.4, 0.5): A is x < 0.4, B is x > 0.4 and y > 0.5, C
// is x > 0.4 and y < 0.5.
int threeChartsOf(const glm::dvec3& p) { return p.x < 0.4 ? 0 : (p.y > 0.5 ? 1 : 2); }
SourceSurface threeCharts() {
  SourceSurface s;
  addChart(s, offsetUV, 0, 0, 4, 0, 10);
  addChart(s, offsetUV, 1, 4, 10, 5, 10);
  addChart(s, offsetUV, 2, 4, 10, 0, 5);
  return s;
}

// Three vertical strips: A is x < 0.4, B 0.4 < x < 0.6, C x > 0.6 (two parallel seams, no
// junction).
int stripsOf(const glm::dvec3& p) { return p.x < 0.4 ? 0 : (p.x < 0.6 ? 1 : 2); }
SourceSurface threeStrips() {
  SourceSurface s;
  addChart(s, offsetUV, 0, 0, 4, 0, 10);
  addChart(s, offsetUV, 1, 4, 6, 0, 10);
  addChart(s, offsetUV, 2, 6, 10, 0, 10);
  return s;
}

// Every output triangle in one chart (by its centroid), its corner UVs that chart's map: the
// worst corner's distance from it, in texels of a 1024 texture.
template <typename ChartOf>
double worstCornerTexels(const TransferResult& r, ChartOf chartOf, ChartUV uvOf = offsetUV) {
  double worst = 0;
  for (size_t tri = 0; tri < r.indices.size() / 3; ++tri) {
    const int k = chartOf(centroid(r, tri));
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = r.indices[3 * tri + size_t(c)];
      worst = std::max(worst, double(glm::length(r.uvs[v] - uvOf(k, r.positions[v]))) * 1024.0);
    }
  }
  return worst;
}

TransferResult cutWith(const SourceSurface& s, const TargetMesh& t, double refine, Fit fit) {
  TransferOptions o;
  o.fit = fit;
  o.refineTexels = refine;
  o.groupTextureSize = {glm::dvec2(1024.0)};
  TransferResult r;
  REQUIRE(transferUVs(s, t, o, r).ok());
  return r;
}
}  // namespace

TEST_CASE("seams: a remesh triangle that two seams cross side by side is cut along both") {
  const SourceSurface s = threeStrips();
  // Corners in A, A and C: the two edges to the C corner cross both seams (four crossings), and
  // the seams do not meet. The crossings' centroid lies in B, so fanning from it (the method for
  // seams that meet) gives A's and C's pieces triangles reaching into B.
  const TargetMesh t{{{0.15f, 0.2f, 0.0f}, {0.8f, 0.45f, 0.0f}, {0.2f, 0.85f, 0.0f}}, {0, 1, 2}, {}};
  for (double refine : {0.0, 0.5}) {
    for (Fit fit : {Fit::Point, Fit::L2}) {
      CAPTURE(refine);
      CAPTURE(int(fit));
      const TransferResult r = cutWith(s, t, refine, fit);
      CHECK(worstCornerTexels(r, stripsOf) < 0.01);
      CHECK(texelError(s, r).max < 0.01);
      if (refine == 0.0) CHECK(r.indices.size() / 3 <= 5);  // a piece of B and two of each side at most
    }
  }
}

TEST_CASE("seams: three seams side by side across one triangle are cut along all three") {
  // Four vertical strips split at x = 0.3, 0.5, 0.7, chart k at uv = (0.25 k, 0) + 0.2 p. The
  // triangle's two edges to its corner in the last strip cross all three seams (six crossings):
  // the reduction cuts off the last strip's piece, then the two middle strips', one at a time.
  SourceSurface s;
  const int bounds[5] = {0, 3, 5, 7, 10};
  auto stripOf = [](const glm::dvec3& p) { return p.x < 0.3 ? 0 : (p.x < 0.5 ? 1 : (p.x < 0.7 ? 2 : 3)); };
  const ChartUV uvOf = [](int k, const glm::vec3& p) { return glm::vec2(0.25f * float(k), 0.0f) + 0.2f * glm::vec2(p); };
  for (int k = 0; k < 4; ++k) addChart(s, uvOf, k, bounds[k], bounds[k + 1], 0, 10);
  const TargetMesh t{{{0.1f, 0.2f, 0.0f}, {0.9f, 0.45f, 0.0f}, {0.12f, 0.85f, 0.0f}}, {0, 1, 2}, {}};
  for (Fit fit : {Fit::Point, Fit::L2}) {
    CAPTURE(int(fit));
    const TransferResult r = cutWith(s, t, 0.0, fit);
    CHECK(worstCornerTexels(r, stripOf, uvOf) < 0.01);
    CHECK(texelError(s, r).max < 0.01);
    CHECK(r.indices.size() / 3 == 7);  // two triangles for each of the first three pieces, one for the last
  }
}

TEST_CASE("seams: a remesh triangle over the point where three charts meet is fanned from that point") {
  const SourceSurface s = threeCharts();
  // One triangle, a corner in each chart; its edges cross the three seams once each, and J lies
  // inside it. The crossings' centroid, (0.48, 0.46), lies in C.
  const TargetMesh t{{{0.2f, 0.3f, 0.0f}, {0.7f, 0.25f, 0.0f}, {0.55f, 0.8f, 0.0f}}, {0, 1, 2}, {}};
  for (double refine : {0.0, 0.5}) {
    for (Fit fit : {Fit::Point, Fit::L2}) {
      CAPTURE(refine);
      CAPTURE(int(fit));
      const TransferResult r = cutWith(s, t, refine, fit);
      // Every output triangle lies in one chart, and its UVs are that chart's map.
      CHECK(worstCornerTexels(r, threeChartsOf) < 0.01);
      CHECK(texelError(s, r).max < 0.01);
      // J is a vertex of the output (of every piece).
      size_t atJunction = 0;
      for (const glm::vec3& p : r.positions)
        if (glm::length(glm::dvec3(p) - glm::dvec3(0.4, 0.5, 0.0)) < 1e-6) ++atJunction;
      CHECK(atJunction >= 3);
    }
  }
}

TEST_CASE("seams: a remesh that is the original itself (its UVs stripped) comes out exact, no triangle cut along its seams") {
  // A UV-stripped copy, or a decimator that keeps the seam edges, puts remesh edges on the
  // original's seam edges: the faces of both sides lie at distance 0 along them. Such an edge must
  // not be seen crossing its seam wherever rounding picks the other side (slivers along every
  // seam, each with the other side's UVs), and a triangle with two or three edges on seams (a
  // cube face's corner cell) must not be fanned from a centre vertex.
  struct Named {
    const char* name;
    ts::Surface surface;
  };
  for (const Named& n : {Named{"cube", ts::cube(6)}, Named{"cylinder", ts::cylinder(24, 6)}}) {
    const SourceSurface s = toSource(n.surface);
    // As stored (vertices split along the seams), and welded by position (one vertex per point:
    // the seam edges then belong to a triangle on each side).
    TargetMesh split{s.positions, s.indices, {}}, welded;
    {
      size_t count = 0;
      const std::vector<uint32_t> id = detail::weldPositions(s.positions, count);
      welded.positions.resize(count);
      for (size_t v = 0; v < s.positions.size(); ++v) welded.positions[id[v]] = s.positions[v];
      for (uint32_t i : s.indices) welded.indices.push_back(id[i]);
    }
    REQUIRE(welded.positions.size() < split.positions.size());
    for (const TargetMesh* t : {&split, &welded}) {
      for (Fit fit : {Fit::Point, Fit::L2}) {
        const std::string name = n.name;
        CAPTURE(name);
        CAPTURE(t == &welded);
        CAPTURE(int(fit));
        const TransferResult r = run(s, *t, Seams::Cut, fit);
        CHECK(r.stats.trianglesAddedBySeams == 0);
        CHECK(r.indices.size() == t->indices.size());
        CHECK(texelError(s, r).max < 0.01);
        // Each output triangle is an original triangle (the same three corners), with its UVs.
        auto cornersOf = [](const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                            const std::vector<uint32_t>& indices, size_t tri) {
          std::vector<std::pair<std::array<float, 3>, glm::vec2>> c;
          for (int k = 0; k < 3; ++k) {
            const uint32_t v = indices[3 * tri + size_t(k)];
            c.push_back({{positions[v].x, positions[v].y, positions[v].z}, uvs[v]});
          }
          std::sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
          return c;
        };
        std::map<std::array<float, 9>, size_t> originalAt;
        for (size_t tri = 0; tri < s.indices.size() / 3; ++tri) {
          const auto c = cornersOf(s.positions, s.uvs, s.indices, tri);
          originalAt[{c[0].first[0], c[0].first[1], c[0].first[2], c[1].first[0], c[1].first[1], c[1].first[2],
                      c[2].first[0], c[2].first[1], c[2].first[2]}] = tri;
        }
        size_t unmatched = 0;
        double worst = 0;
        for (size_t tri = 0; tri < r.indices.size() / 3; ++tri) {
          const auto c = cornersOf(r.positions, r.uvs, r.indices, tri);
          const auto it = originalAt.find({c[0].first[0], c[0].first[1], c[0].first[2], c[1].first[0], c[1].first[1],
                                           c[1].first[2], c[2].first[0], c[2].first[1], c[2].first[2]});
          if (it == originalAt.end()) {
            ++unmatched;
            continue;
          }
          const auto o = cornersOf(s.positions, s.uvs, s.indices, it->second);
          for (int k = 0; k < 3; ++k) worst = std::max(worst, double(glm::length(c[k].second - o[k].second)));
        }
        CHECK(unmatched == 0);
        CHECK(worst < 1e-5);
      }
      // Split takes each triangle's region from its centre, not a vote of its corners (which lie
      // on seams, either side's): on the cube every triangle keeps its own face's UVs. (On the
      // cylinder the cut lies inside its one region, which split cannot tell apart.)
      if (n.name == std::string("cube")) {
        const TransferResult r = run(s, *t, Seams::Split, Fit::Point);
        CHECK(r.indices.size() == t->indices.size());
        CHECK(texelError(s, r).max < 0.01);
      }
    }
  }
}

TEST_CASE("seams: a seam of TEXCOORD_1 alone (a lightmap's chart boundary) is cut too, TEXCOORD_0 staying continuous across it") {
  // A flat 8 x 8 grid over [0,1]^2: TEXCOORD_0 is one chart, (x, y); TEXCOORD_1 has two, split at
  // x = 1/2 (the right half moved by 1/4 in u), so the vertices on that line are duplicated with
  // one TEXCOORD_0 and two TEXCOORD_1 values. The remesh, a welded 5 x 5 grid, straddles the line.
  auto set1 = [](double x, bool right) { return glm::vec2(float(0.5 * x + (right ? 0.25 : 0.0)), 0.0f); };
  SourceSurface s;
  const int n = 8;
  std::vector<glm::vec2> uv1;
  std::vector<uint32_t> at(size_t(n + 1) * (n + 1) * 2, UINT32_MAX);  // (i, j, side) -> vertex
  auto vertex = [&](int i, int j, bool right) {
    const bool onLine = 2 * i == n;
    uint32_t& slot = at[(size_t(j) * (n + 1) + size_t(i)) * 2 + (onLine && right ? 1 : 0)];
    if (slot == UINT32_MAX) {
      slot = uint32_t(s.positions.size());
      const double x = double(i) / n, y = double(j) / n;
      s.positions.push_back(glm::vec3(float(x), float(y), 0.0f));
      s.uvs.push_back(glm::vec2(float(x), float(y)));
      uv1.push_back(set1(x, right) + glm::vec2(0.0f, float(y)));
    }
    return slot;
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const bool right = 2 * i >= n;
      const uint32_t a = vertex(i, j, right), b = vertex(i + 1, j, right), c = vertex(i + 1, j + 1, right),
                     d = vertex(i, j + 1, right);
      s.indices.insert(s.indices.end(), {a, b, c, a, c, d});
    }
  s.uvSets.push_back(uv1);
  TargetMesh t;
  const int m = 5;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i) t.positions.push_back(glm::vec3(float(i) / m, float(j) / m, 0.0f));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m + 2), d = a + uint32_t(m + 1);
      t.indices.insert(t.indices.end(), {a, b, c, a, c, d});
    }
  for (Fit fit : {Fit::Point, Fit::L2}) {
    CAPTURE(int(fit));
    const TransferResult r = run(s, t, Seams::Cut, fit);
    REQUIRE(r.uvSets.size() == 1);
    REQUIRE(r.uvSets[0].size() == r.positions.size());
    // The line x = 1/2 crosses the middle column of remesh triangles: they are cut along it.
    CHECK(r.stats.trianglesAddedBySeams > 0);
    // Each output triangle lies on one side of the line, and both its UV sets are that side's maps.
    double worst0 = 0, worst1 = 0;
    const glm::dvec3 kSample[4] = {{1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2}, {0.2, 0.2, 0.6}};
    for (size_t tri = 0; tri < r.indices.size() / 3; ++tri)
      for (const glm::dvec3& w : kSample) {
        glm::dvec3 p(0.0);
        glm::dvec2 u0(0.0), u1(0.0);
        for (int k = 0; k < 3; ++k) {
          const uint32_t v = r.indices[3 * tri + size_t(k)];
          p += w[k] * glm::dvec3(r.positions[v]);
          u0 += w[k] * glm::dvec2(r.uvs[v]);
          u1 += w[k] * glm::dvec2(r.uvSets[0][v]);
        }
        worst0 = std::max(worst0, glm::length(u0 - glm::dvec2(p.x, p.y)));
        worst1 = std::max(worst1, glm::length(u1 - glm::dvec2(glm::vec2(set1(p.x, p.x > 0.5)) + glm::vec2(0.0f, float(p.y)))));
      }
    CHECK(worst0 < 1e-5);
    CHECK(worst1 < 1e-5);
    // TEXCOORD_0 has no seam there: the copies the cut made on the line share their TEXCOORD_0.
    double jump = 0;
    for (size_t a = 0; a < r.positions.size(); ++a)
      for (size_t b = a + 1; b < r.positions.size(); ++b)
        if (r.positions[a] == r.positions[b]) jump = std::max(jump, double(glm::length(r.uvs[a] - r.uvs[b])));
    CHECK(jump < 1e-5);
  }
}
