// The transfer core: paper method equals barycentric interpolation inside faces; exact method
// reproduces analytic UVs; paper and exact agree where the 1-ring holds the closest face.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "test_surfaces.h"
#include "transfer_internal.h"
#include "uvpreserve/closest_point.h"
#include "uvpreserve/quality.h"
#include "uvpreserve/transfer.h"

using namespace uvp;

namespace {
struct Lcg {
  uint64_t s;
  double next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / double(1ull << 53);
  }
};

double height(double x, double y) { return 0.2 * std::sin(3 * x) * std::cos(2 * y); }

// A height-field patch over [0,1]^2 with UV = (x, y): on every triangle of the tessellation the
// UV is an affine function of position, so any point on the tessellation has UV = (x, y).
SourceSurface patch(int n) {
  SourceSurface s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = double(i) / n, y = double(j) / n;
      s.positions.push_back(glm::vec3(float(x), float(y), float(height(x, y))));
      s.uvs.push_back(glm::vec2(float(x), float(y)));
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      s.indices.insert(s.indices.end(), {a, b, d, a, d, c});
    }
  return s;
}

// The point of the tessellation above (x, y).
glm::vec3 onPatch(const SourceSurface& s, int n, double x, double y) {
  int i = std::min(n - 1, int(x * n)), j = std::min(n - 1, int(y * n));
  double fx = x * n - i, fy = y * n - j;
  auto z = [&](int ii, int jj) { return double(s.positions[size_t(jj * (n + 1) + ii)].z); };
  double h = fx >= fy ? z(i, j) + fx * (z(i + 1, j) - z(i, j)) + fy * (z(i + 1, j + 1) - z(i + 1, j))
                      : z(i, j) + fy * (z(i, j + 1) - z(i, j)) + fx * (z(i + 1, j + 1) - z(i, j + 1));
  return glm::vec3(float(x), float(y), float(h));
}

// A remesh of the patch: another grid, jittered inside the square, vertices on the tessellation.
TargetMesh remeshPatch(const SourceSurface& s, int n, int m, uint64_t seed) {
  TargetMesh t;
  Lcg rng{seed};
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i) {
      double x = double(i) / m, y = double(j) / m;
      if (i > 0 && i < m) x += (rng.next() - 0.5) * 0.4 / m;
      if (j > 0 && j < m) y += (rng.next() - 0.5) * 0.4 / m;
      t.positions.push_back(onPatch(s, n, x, y));
    }
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m) + 1, d = c + 1;
      t.indices.insert(t.indices.end(), {a, b, c, b, d, c});
    }
  return t;
}
}  // namespace

TEST_CASE("paper percentages equal barycentric interpolation inside faces") {
  Lcg rng{7};
  for (int k = 0; k < 1000; ++k) {
    glm::dvec3 a(rng.next(), rng.next(), rng.next()), b(rng.next(), rng.next(), rng.next()),
        c(rng.next(), rng.next(), rng.next());
    double u = rng.next(), v = rng.next() * (1 - u);
    glm::dvec3 n = glm::normalize(glm::cross(b - a, c - a));
    glm::dvec3 p = a + u * (b - a) + v * (c - a) + n * (rng.next() - 0.5);  // off the plane too
    glm::dvec2 ua(rng.next(), rng.next()), ub(rng.next(), rng.next()), uc(rng.next(), rng.next());
    glm::dvec2 pct = detail::paperPercentages(p, a, b, c);
    CHECK(pct.x == doctest::Approx(u).epsilon(1e-6));
    CHECK(pct.y == doctest::Approx(v).epsilon(1e-6));
    glm::dvec2 uv = detail::paperUV(pct, ua, ub, uc);
    glm::dvec2 bary = ua * (1 - u - v) + ub * u + uc * v;
    CHECK(glm::length(uv - bary) < 1e-9);
  }
}

TEST_CASE("exact method reproduces analytic UVs within 1e-5 (all seam and fit levels)") {
  // The remesh's vertices lie on the tessellation, where UV = (x, y). Its triangles are chords
  // of the curved surface: with --seams cut, refinement splits those whose UVs miss the closest
  // points' by more than its tolerance, and its new vertices (off the surface, on the chords)
  // take the UV of their closest point, which is not their own (x, y); those on the edges of
  // unrefined neighbours keep the neighbour's interpolated UV, within the tolerance of it.
  const int n = 40;
  SourceSurface s = patch(n);
  const SurfaceIndex index(s.positions, s.indices);
  TargetMesh t = remeshPatch(s, n, 23, 99);
  for (Seams seams : {Seams::Off, Seams::Split, Seams::Cut})
    for (Fit fit : {Fit::Point, Fit::L2})
      for (double refine : {0.0, 0.25}) {
        TransferOptions o;
        o.seams = seams;
        o.fit = fit;
        o.refineTexels = refine;
        TransferResult r;
        REQUIRE(transferUVs(s, t, o, r).ok());
        REQUIRE(r.uvs.size() == r.positions.size());
        REQUIRE(r.sourceVertex.size() == r.positions.size());
        double worst = 0, worstAdded = 0;
        size_t added = 0;
        for (size_t v = 0; v < r.positions.size(); ++v) {
          const glm::dvec2 uv(r.uvs[v]);
          if (r.sourceVertex[v] != UINT32_MAX) {
            worst = std::max(worst, glm::length(uv - glm::dvec2(r.positions[v].x, r.positions[v].y)));
          } else {
            ++added;
            const SurfaceHit h = index.closest(glm::dvec3(r.positions[v]));
            worstAdded = std::max(worstAdded, glm::length(uv - detail::interpolateUV(s, h.triangle, h.barycentric)));
          }
        }
        CHECK(worst < 1e-5);
        // (Texels of the default 1024 where no texture size is given.)
        CHECK(worstAdded * 1024 <= 1.5 * refine + 1e-3);
        // No seam: nothing added but refinement's points.
        if (seams != Seams::Cut || refine == 0.0) {
          CHECK(added == 0);
          CHECK(r.stats.verticesAddedBySeams == 0);
        }
        CHECK(r.stats.unmatchedCorners == 0);
      }
}

TEST_CASE("exact method matches the brute-force closest triangle on random meshes") {
  Lcg rng{4242};
  SourceSurface s;
  for (int tri = 0; tri < 300; ++tri) {
    glm::vec3 c(rng.next(), rng.next(), rng.next());
    for (int k = 0; k < 3; ++k) {
      s.positions.push_back(c + 0.15f * glm::vec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
      s.uvs.push_back(glm::vec2(rng.next(), rng.next()));
      s.indices.push_back(uint32_t(s.positions.size() - 1));
    }
  }
  TargetMesh t;
  for (int v = 0; v < 600; ++v) t.positions.push_back(glm::vec3(rng.next(), rng.next(), rng.next()));
  for (uint32_t v = 0; v + 2 < 600; v += 3) t.indices.insert(t.indices.end(), {v, v + 1, v + 2});
  TransferOptions o;
  o.seams = Seams::Off;
  o.fit = Fit::Point;
  o.maxDistance = 10;
  t.normals.assign(t.positions.size(), glm::vec3(0));  // no normal preference: plain closest point
  TransferResult r;
  REQUIRE(transferUVs(s, t, o, r).ok());
  for (size_t v = 0; v < t.positions.size(); ++v) {
    glm::dvec3 p(t.positions[v]);
    double best = 1e300;
    glm::dvec2 bestUV(0);
    for (size_t tri = 0; tri < s.indices.size() / 3; ++tri) {
      TrianglePoint cp = closestPointOnTriangle(p, glm::dvec3(s.positions[3 * tri]), glm::dvec3(s.positions[3 * tri + 1]),
                                                glm::dvec3(s.positions[3 * tri + 2]));
      if (cp.distanceSquared < best) {
        best = cp.distanceSquared;
        bestUV = detail::interpolateUV(s, uint32_t(tri), cp.barycentric);
      }
    }
    CHECK(double(r.matchDistance[v]) == doctest::Approx(std::sqrt(best)).epsilon(1e-5));
    CHECK(glm::length(glm::dvec2(r.uvs[v]) - bestUV) < 1e-4);
  }
}

TEST_CASE("paper method equals the exact method where the 1-ring holds the closest face") {
  const int n = 30;
  SourceSurface s = patch(n);
  TargetMesh t = remeshPatch(s, n, 17, 5);
  TransferOptions exact;
  exact.seams = Seams::Off;
  exact.fit = Fit::Point;
  TransferOptions paper = exact;
  paper.method = Method::Paper;
  TransferOptions scan = exact;
  scan.method = Method::PaperLinearScan;
  TransferResult re, rp, rs;
  REQUIRE(transferUVs(s, t, exact, re).ok());
  REQUIRE(transferUVs(s, t, paper, rp).ok());
  REQUIRE(transferUVs(s, t, scan, rs).ok());
  size_t agree = 0;
  for (size_t v = 0; v < t.positions.size(); ++v) {
    CHECK(rp.uvs[v] == rs.uvs[v]);  // the kd-tree and the scan find the same vertex
    if (glm::length(rp.uvs[v] - re.uvs[v]) < 1e-5) ++agree;
  }
  // Vertices exactly on the tessellation: the 1-ring of the nearest vertex nearly always holds
  // the face the point lies on.
  CHECK(double(agree) >= 0.95 * double(t.positions.size()));
}

TEST_CASE("transfer rejects malformed inputs with a clear status") {
  SourceSurface s = patch(4);
  TargetMesh t = remeshPatch(s, 4, 3, 1);
  TransferResult r;
  TargetMesh bad = t;
  bad.indices.push_back(9999);
  bad.indices.push_back(0);
  bad.indices.push_back(1);
  Status st = transferUVs(s, bad, TransferOptions{}, r);
  CHECK(st.kind == ErrorKind::InvalidInput);
  CHECK(st.message.find("out of range") != std::string::npos);
  SourceSurface noUV = s;
  noUV.uvs.clear();
  CHECK(transferUVs(noUV, t, TransferOptions{}, r).kind == ErrorKind::InvalidInput);
  TargetMesh nan = t;
  nan.positions[0].x = std::nanf("");
  CHECK(transferUVs(s, nan, TransferOptions{}, r).kind == ErrorKind::InvalidInput);
}

TEST_CASE("transfer without seam handling: each triangle takes the group its centre lies on, and a lone group is every triangle's") {
  SourceSurface s = patch(20);
  TargetMesh t = remeshPatch(s, 20, 13, 7);
  // Two groups: the original's triangles left of x = 0.5 and right of it.
  s.group.resize(s.indices.size() / 3);
  for (size_t f = 0; f < s.group.size(); ++f) {
    double cx = 0;
    for (int k = 0; k < 3; ++k) cx += s.positions[s.indices[3 * f + size_t(k)]].x / 3.0;
    s.group[f] = cx < 0.5 ? 4 : 9;
  }
  for (Method method : {Method::Exact, Method::Paper}) {
    TransferOptions o;
    o.method = method;
    o.seams = Seams::Off;
    o.fit = Fit::Point;
    TransferResult r;
    REQUIRE(transferUVs(s, t, o, r));
    REQUIRE(r.group.size() == t.indices.size() / 3);
    size_t left = 0, right = 0;
    for (size_t k = 0; k < r.group.size(); ++k) {
      double cx = 0;
      for (int c = 0; c < 3; ++c) cx += t.positions[t.indices[3 * k + size_t(c)]].x / 3.0;
      // The remesh's triangles lie on the patch: a centre away from the line is on its side's faces.
      if (cx < 0.45) {
        CHECK(r.group[k] == 4);
        ++left;
      }
      if (cx > 0.55) {
        CHECK(r.group[k] == 9);
        ++right;
      }
      CHECK((r.group[k] == 4 || r.group[k] == 9));
    }
    CHECK(left > 50);
    CHECK(right > 50);
    // One group, not group 0: every triangle is on it, including one far from the original.
    SourceSurface lone = s;
    std::fill(lone.group.begin(), lone.group.end(), 6);
    TargetMesh far = t;
    const uint32_t base = uint32_t(far.positions.size());
    far.positions.insert(far.positions.end(), {glm::vec3(0, 0, 50), glm::vec3(1, 0, 50), glm::vec3(0, 1, 50)});
    far.indices.insert(far.indices.end(), {base, base + 1, base + 2});
    REQUIRE(transferUVs(lone, far, o, r));
    REQUIRE(r.group.size() == far.indices.size() / 3);
    CHECK(std::all_of(r.group.begin(), r.group.end(), [](int g) { return g == 6; }));
  }
}

// Transfers with `o` onto one 1024 x 1024 texture and summarizes the result's texel error.
TexelErrorStats transferAndMeasure(const SourceSurface& s, const TargetMesh& t, TransferOptions o, TransferResult& r) {
  o.groupTextureSize = {glm::dvec2(1024.0)};
  REQUIRE(transferUVs(s, t, o, r));
  std::vector<TextureSpace> spaces(1);
  spaces[0].width = spaces[0].height = 1024;
  const std::vector<double> errors = sampleTexelErrors(s, spaces, r.positions, r.uvs, r.indices, 1);
  REQUIRE(!errors.empty());
  return summarizeTexelErrors(errors);
}

TEST_CASE("refinement: a coarse remesh over a fine original with a curved UV map follows the original's cells") {
  // A flat 12 x 12 grid whose UVs bend (u = x + 0.3 x^2): affine on each original triangle, not
  // across a coarse remesh triangle, which spans about five of them. The remesh lies on the
  // original, so every sample's true UV is the original's at the same point.
  const int n = 12;
  SourceSurface s = patch(n);
  for (size_t v = 0; v < s.positions.size(); ++v) {
    s.positions[v].z = 0.0f;
    const float x = s.positions[v].x;
    s.uvs[v].x = x + 0.3f * x * x;
  }
  TargetMesh t = remeshPatch(s, n, 4, 11);
  for (auto& p : t.positions) p.z = 0.0f;
  auto worst = [&](double refine) {
    TransferOptions o;
    o.fit = Fit::Point;
    o.refineTexels = refine;
    TransferResult r;
    const TexelErrorStats e = transferAndMeasure(s, t, o, r);
    return std::make_pair(e, r.indices.size() / 3);
  };
  const auto [coarse, coarseTriangles] = worst(0.0);
  const auto [refined, refinedTriangles] = worst(0.5);
  MESSAGE("max / p99 texels: without refinement ", coarse.max, " / ", coarse.p99, ", with ", refined.max, " / ",
          refined.p99, "; triangles ", coarseTriangles, " -> ", refinedTriangles);
  CHECK(coarse.max > 2.0);  // the bend across a remesh triangle: texels off without refinement
  CHECK(refinedTriangles > coarseTriangles);
  // Each piece maps through one original face; the pieces' own limits (a smallest area, 32 a
  // triangle) leave a few samples near the tolerance.
  CHECK(refined.p99 <= 0.5);
  CHECK(refined.max <= 1.0);
  CHECK(refined.max < coarse.max / 5);
}

TEST_CASE("refinement: over a concave crease a floating triangle is split on the bisector of the two sides") {
  // A shallow valley z = 0.2 |x - 0.5| (a 100 x 100 grid, the crease on a grid line) with
  // UV = (x, y): on each side the arc length from the crease, scaled; one affine map a side.
  // Points floating above the crease have their closest points on the side they are over, so
  // the UV under a floating triangle jumps (by 6 texels here) where it crosses the bisector of
  // the two sides' planes (x = 0.5). The jump is less than half a face, so the seam cut sees one
  // continuous region and leaves it to refinement; the faces whose cells meet there often share
  // one corner or none (the grid's diagonals), and the sides of their prisms miss the bisector.
  const int n = 100;
  const double slope = 0.2;
  SourceSurface s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = double(i) / n, y = double(j) / n;
      s.positions.push_back(glm::vec3(float(x), float(y), float(slope * std::abs(x - 0.5))));
      s.uvs.push_back(glm::vec2(float(x), float(y)));
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      s.indices.insert(s.indices.end(), {a, b, d, a, d, c});
    }
  REQUIRE(detail::computeRegions(s).count == 1);
  TargetMesh t;
  t.positions = {glm::vec3(0.453f, 0.17f, 0.015f), glm::vec3(0.546f, 0.29f, 0.0155f), glm::vec3(0.489f, 0.83f, 0.0145f)};
  t.indices = {0, 1, 2};
  for (Fit fit : {Fit::Point, Fit::L2}) {
    TransferOptions o;
    o.fit = fit;
    TransferResult r;
    const TexelErrorStats e = transferAndMeasure(s, t, o, r);
    const size_t triangles = r.indices.size() / 3;
    MESSAGE(std::string(fit == Fit::Point ? "point" : "l2"), " fit: ", triangles, " triangles, max ", e.max, " texels");
    // One cut along x = 0.5: a triangle and a quad, each on one side's map. Halving the pieces
    // towards the bisector instead left 59 triangles and samples 5-6 texels off.
    CHECK(triangles <= 4);
    for (size_t k = 0; k < triangles; ++k) {
      double cx = 0;
      for (int c = 0; c < 3; ++c) cx += r.positions[r.indices[3 * k + size_t(c)]].x / 3.0;
      CHECK(std::abs(cx - 0.5) > 0.005);  // on one side or the other
    }
    // The pieces' corners take their side's map: exact. The fit also weighs each corner's own
    // closest point, which on the bisector may lie on the other side: within the tolerance.
    CHECK(e.max < (fit == Fit::Point ? 0.01 : 0.5));
  }
}

TEST_CASE("transfer is identical for one and two threads") {
  SourceSurface s = patch(50);
  TargetMesh t = remeshPatch(s, 50, 41, 3);
  for (auto& p : t.positions) p.z += 0.003f * std::sin(40 * p.x);  // off the surface: fit works
  TransferOptions o1, o2;
  o1.threads = 1;
  o2.threads = 2;
  TransferResult a, b;
  REQUIRE(transferUVs(s, t, o1, a).ok());
  REQUIRE(transferUVs(s, t, o2, b).ok());
  CHECK(a.uvs == b.uvs);
  CHECK(a.indices == b.indices);
  CHECK(a.positions == b.positions);
}

// The height field cut into blocks x blocks UV charts, packed into an atlas: chart (bx, by)
// maps its square to the middle 80% of atlas cell (bx, by). Each chart has its own vertices,
// so the charts meet along seams (same positions, different UVs).
SourceSurface chartedPatch(int blocks, int perBlock) {
  SourceSurface s;
  const int n = blocks * perBlock;
  for (int by = 0; by < blocks; ++by)
    for (int bx = 0; bx < blocks; ++bx) {
      const uint32_t base = uint32_t(s.positions.size());
      for (int j = 0; j <= perBlock; ++j)
        for (int i = 0; i <= perBlock; ++i) {
          double x = double(bx * perBlock + i) / n, y = double(by * perBlock + j) / n;
          s.positions.push_back(glm::vec3(float(x), float(y), float(height(x, y))));
          s.uvs.push_back(glm::vec2(float((bx + 0.1 + 0.8 * i / perBlock) / blocks),
                                    float((by + 0.1 + 0.8 * j / perBlock) / blocks)));
        }
      for (int j = 0; j < perBlock; ++j)
        for (int i = 0; i < perBlock; ++i) {
          uint32_t a = base + uint32_t(j * (perBlock + 1) + i), b = a + 1, c = a + uint32_t(perBlock) + 1, d = c + 1;
          s.indices.insert(s.indices.end(), {a, b, d, a, d, c});
        }
    }
  return s;
}

// An m x m grid over [0, width] x [0, 1] floating off the height field by a bump of the given
// amplitude and frequencies: its closest-point UVs are not linear over its triangles.
TargetMesh floatingGrid(int m, double width, double amplitude, double fx, double fy) {
  TargetMesh t;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i) {
      double x = width * i / m, y = double(j) / m;
      t.positions.push_back(glm::vec3(float(x), float(y),
                                      float(height(x, y) + amplitude * std::sin(fx * x) * std::cos(fy * y))));
    }
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m) + 1, d = c + 1;
      t.indices.insert(t.indices.end(), {a, b, c, b, d, c});
    }
  return t;
}

TEST_CASE("transfer: the L2 fit gives the same UVs on 1, 2, 3 and 4 threads when its system falls into many parts") {
  // 91 x 91 remesh vertices floating off a surface of 6 x 6 UV charts: the seams split the
  // system into dozens of components (solved side by side), over 8,000 unknowns in all.
  constexpr int kBlocks = 6;
  SourceSurface s = chartedPatch(kBlocks, 10);
  const TargetMesh t = floatingGrid(90, 1.0, 0.004, 37, 23);
  TransferResult r[4], point;
  for (int k = 0; k < 4; ++k) {
    TransferOptions o;
    o.threads = k + 1;
    REQUIRE(transferUVs(s, t, o, r[k]).ok());
  }
  REQUIRE(r[0].uvs.size() > 8000);
  CHECK(r[0].stats.verticesAddedBySeams > 500);  // the seams were cut
  // Cutting and refinement added thousands of triangles: refinement's rebuild ran in dozens of
  // blocks, whose vertex ids the threads resolve in block order as the blocks finish.
  CHECK(r[0].stats.trianglesAddedBySeams > 2000);
  CHECK(r[1].uvs == r[0].uvs);
  CHECK(r[2].uvs == r[0].uvs);
  CHECK(r[3].uvs == r[0].uvs);
  CHECK(r[1].indices == r[0].indices);
  CHECK(r[3].indices == r[0].indices);
  CHECK(r[3].positions == r[0].positions);
  // The fit did move the UVs (the solve ran): they are not the closest-point UVs.
  TransferOptions p;
  p.fit = Fit::Point;
  REQUIRE(transferUVs(s, t, p, point).ok());
  REQUIRE(point.uvs.size() == r[0].uvs.size());
  size_t moved = 0;
  for (size_t i = 0; i < point.uvs.size(); ++i) moved += point.uvs[i] != r[0].uvs[i];
  CHECK(moved > point.uvs.size() / 10);
  // Each component kept to its own chart: all corners of an output triangle lie in one chart's
  // atlas cell, at about the UV their position has in that chart (the remesh floats up to 0.004 off
  // a sloped surface, which moves closest points by a few thousandths).
  size_t mixed = 0, far = 0;
  for (size_t tri = 0; tri < r[0].indices.size() / 3; ++tri) {
    const uint32_t* v = &r[0].indices[3 * tri];
    const glm::ivec2 cell(glm::floor(glm::dvec2(r[0].uvs[v[0]]) * double(kBlocks)));
    for (int k = 0; k < 3; ++k) {
      const glm::dvec2 uv(r[0].uvs[v[k]]);
      const glm::dvec2 inCell = uv * double(kBlocks) - glm::dvec2(cell);
      // (A margin of 0.01 cell for extrapolation at the surface's border; the gap between two
      // charts is 0.2 cell.)
      mixed += !(inCell.x >= 0.09 && inCell.x <= 0.91 && inCell.y >= 0.09 && inCell.y <= 0.91);
      const glm::dvec2 local = glm::clamp(glm::dvec2(r[0].positions[v[k]]) * double(kBlocks) - glm::dvec2(cell), 0.0, 1.0);
      far += glm::length(uv - (glm::dvec2(cell) + 0.1 + 0.8 * local) / double(kBlocks)) > 5e-3;
    }
  }
  CHECK(mixed == 0);
  CHECK(far == 0);
}

TEST_CASE("fit: CornerColumns keeps 16-bit offsets below 32,767 triangles at a vertex, 32-bit from there") {
  // A row holds its own column and at most two more per triangle its vertex lies in.
  CHECK_FALSE(detail::CornerColumns::needsWide(0));
  CHECK_FALSE(detail::CornerColumns::needsWide(32766));  // at most 65,533 columns: offsets up to 65,532
  CHECK(detail::CornerColumns::needsWide(32767));        // 65,535 columns would reach the marker 65,535
  CHECK(detail::CornerColumns::needsWide(UINT32_MAX));   // (no overflow)
  for (const bool wide : {false, true}) {
    CAPTURE(wide);
    detail::CornerColumns c;
    c.reset(4, true);
    c.set(0, 7);
    c.reset(5, wide);  // (a second component's: the first's entries are gone)
    CHECK(c.get(0) == UINT32_MAX);
    c.set(1, 0);
    c.set(2, 65534);
    if (wide) c.set(3, 1000000);
    CHECK(c.get(1) == 0);
    CHECK(c.get(2) == 65534);
    CHECK(c.get(3) == (wide ? 1000000u : UINT32_MAX));
    CHECK(c.get(4) == UINT32_MAX);
    CHECK(c.narrow.size() == (wide ? 0u : 5u));  // 2 bytes an entry where they fit
    CHECK(c.full.size() == (wide ? 5u : 0u));
  }
}

TEST_CASE("transfer: the L2 fit solves a fan whose centre lies in tens of thousands of triangles") {
  // The fit's column offsets are 16-bit unless a vertex of the component lies in 32,767
  // triangles or more (CornerColumns): a fan of 30,000 triangles takes the first, one of 33,000
  // the second, end to end. Floating 0.002 over a plane with UV = (x, y), every vertex is an
  // unknown and the plane's UVs are the exact answer. (The closest points already give it, so
  // this shows the two layouts run and keep it; the offsets themselves are checked above.)
  SourceSurface s;
  s.positions = {{-1, -1, 0}, {2, -1, 0}, {2, 2, 0}, {-1, 2, 0}};
  s.uvs = {{-1, -1}, {2, -1}, {2, 2}, {-1, 2}};
  s.indices = {0, 1, 2, 0, 2, 3};
  for (const int rim : {30000, 33000}) {
    CAPTURE(rim);
    TargetMesh t;
    t.positions.push_back(glm::vec3(0.5f, 0.5f, 0.002f));
    for (int i = 0; i < rim; ++i) {
      const double a = 2.0 * testsurf::kPi * i / rim;
      t.positions.push_back(testsurf::detail::v3(0.5 + 0.4 * std::cos(a), 0.5 + 0.4 * std::sin(a), 0.002));
    }
    for (int i = 0; i < rim; ++i) t.indices.insert(t.indices.end(), {0u, uint32_t(1 + i), uint32_t(1 + (i + 1) % rim)});
    TransferOptions o;
    o.threads = 2;
    TransferResult r;
    REQUIRE(transferUVs(s, t, o, r).ok());
    REQUIRE(r.positions.size() == t.positions.size());  // one chart: nothing cut or refined
    double worst = 0;
    for (size_t i = 0; i < r.positions.size(); ++i)
      worst = std::max(worst, double(glm::length(r.uvs[i] - glm::vec2(r.positions[i].x, r.positions[i].y))));
    CHECK(worst < 1e-5);
    // (The fit ran: every vertex floats, so every one is an unknown of it.)
    CHECK(r.stats.meanDistance > 0.0019);
  }
}

TEST_CASE("transfer: the fit reuses refinement's closest points on the triangles it leaves, and gets the UVs it gets without them") {
  // A remesh floating off a surface of 4 x 4 UV charts: refinement splits the triangles whose
  // linear UVs drift from the texture and leaves the others; the fit's sample points are
  // refinement's probes, so on the triangles left as they are it takes refinement's matches.
  // One more sheet lies beside the charts, a hair away, its UVs continuing theirs: a region of
  // its own with no UV seam in between, so remesh triangles across the gap stay uncut, and some
  // of their sample points find their closest face in the other region.
  SourceSurface s = chartedPatch(4, 8);
  {
    const uint32_t base = uint32_t(s.positions.size());
    const int n = 8;
    for (int j = 0; j <= 4 * n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = 1.0 + 1e-4 + 0.25 * i / n, y = double(j) / (4 * n);
        s.positions.push_back(glm::vec3(float(x), float(y), float(height(x, y))));
        // Chart (3, by) ends at U = (3.9) / 4 for x = 1, and its V is 0.1 + 0.8 of its cell.
        const int by = std::min(3, int(y * 4));
        s.uvs.push_back(glm::vec2(float((3.9 + 0.8 * (x - 1.0) * 4) / 4),
                                  float((by + 0.1 + 0.8 * (y * 4 - by)) / 4)));
      }
    for (int j = 0; j < 4 * n; ++j)
      for (int i = 0; i < n; ++i) {
        uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
        s.indices.insert(s.indices.end(), {a, b, d, a, d, c});
      }
  }
  const TargetMesh t = floatingGrid(37, 1.25, 0.01, 29, 17);
  // The transfer's own stages, by hand (as transferUVs runs them for --seams cut --fit l2).
  TransferOptions o;
  o.threads = 2;
  const SurfaceIndex index(s.positions, s.indices);
  const detail::Regions regions = detail::computeRegions(s);
  const std::vector<glm::dvec3> normals = detail::vertexNormals(t.positions, t.indices);
  const double maxDistance = 0.05 * glm::length(index.boundsMax() - index.boundsMin());
  const detail::Matcher matcher(index, maxDistance);
  const std::vector<glm::dvec3> points(t.positions.begin(), t.positions.end());
  std::vector<detail::Match> matches;
  detail::matchExact(s, index, points, normals, maxDistance, 1, matches);
  const std::vector<uint8_t> alone;
  const detail::SeamContext ctx{s, index, regions, t, normals, matches, o, matcher, alone};
  TransferResult cut;
  std::vector<uint32_t> cutRegion;
  detail::buildCut(ctx, cut, cutRegion);
  TransferResult kept = cut, afresh = cut;
  std::vector<uint32_t> keptRegion = cutRegion, afreshRegion = cutRegion;
  detail::FitTargets targets;
  detail::refineByOverlay(ctx, o.refineTexels, kept, keptRegion, &targets);
  detail::refineByOverlay(ctx, o.refineTexels, afresh, afreshRegion, nullptr);
  REQUIRE(kept.indices == afresh.indices);  // keeping them changes nothing in the refinement
  const size_t nt = kept.indices.size() / 3;
  REQUIRE(targets.rowOf.size() == nt);
  REQUIRE(nt > cut.indices.size() / 3);  // it refined
  // Every kept row holds what the fit looks up on its triangle: the UV at each sample point's
  // closest point, +infinity where that point lies in another region (searched again by the
  // fit), NaN where there is none.
  size_t reused = 0, otherRegion = 0, wrong = 0;
  for (size_t tri = 0; tri < nt; ++tri) {
    const uint32_t row = targets.rowOf[tri];
    if (row == UINT32_MAX) continue;
    ++reused;
    const uint32_t* v = &kept.indices[3 * tri];
    const glm::dvec3 P[3] = {glm::dvec3(kept.positions[v[0]]), glm::dvec3(kept.positions[v[1]]),
                             glm::dvec3(kept.positions[v[2]])};
    const glm::dvec3 n = detail::triangleNormal(P[0], P[1], P[2]);
    for (int k = 0; k < detail::kTriangleSampleCount; ++k) {
      const glm::dvec3& b = detail::kTriangleSamples[k];
      const detail::Match hit = matcher.match(P[0] * b.x + P[1] * b.y + P[2] * b.z, n);
      const glm::vec2 got = targets.rows[size_t(row) * detail::kTriangleSampleCount + size_t(k)];
      if (!hit.valid()) { wrong += !std::isnan(got.x); continue; }
      if (regions.ofTriangle[hit.triangle] != keptRegion[tri]) {
        ++otherRegion;
        wrong += !std::isinf(got.x);
        continue;
      }
      wrong += got != glm::vec2(detail::interpolateUV(s, hit.triangle, hit.barycentric));
    }
  }
  CHECK(wrong == 0);
  CHECK(reused > nt / 2);  // most triangles stay as they are
  CHECK(reused < nt);      // not all: the refined ones are new
  CHECK(otherRegion > 0);  // samples on a seam, whose closest face is across it
  // The fit with the kept rows gives bit for bit the UVs it gives finding every target itself,
  // and it did move them.
  const std::vector<glm::vec2> before = kept.uvs;
  detail::fitLeastSquares(ctx, keptRegion, kept, &targets);
  detail::fitLeastSquares(ctx, afreshRegion, afresh, nullptr);
  CHECK(kept.uvs == afresh.uvs);
  size_t moved = 0;
  for (size_t i = 0; i < before.size(); ++i) moved += before[i] != kept.uvs[i];
  CHECK(moved > before.size() / 10);
  // The region vote finds the rows refinement left out; the fit's own look after it then finds
  // every row there and leaves them (it once started over and searched all of them again).
  TransferResult voted = cut;
  std::vector<uint32_t> votedRegion = cutRegion;
  detail::FitTargets voteTargets;
  detail::refineByOverlay(ctx, o.refineTexels, voted, votedRegion, &voteTargets);
  detail::voteRegions(ctx, votedRegion, voted, voteTargets);
  REQUIRE(voteTargets.extraCount > 0);
  const size_t rowsBefore = voteTargets.rowCount, extraBefore = voteTargets.extraCount;
  const glm::vec2* extraArray = voteTargets.extra.get();
  const std::vector<uint32_t> rowOfBefore = voteTargets.rowOf;
  detail::sampleTargets(ctx, votedRegion, voted, voteTargets);
  CHECK(voteTargets.rowCount == rowsBefore);
  CHECK(voteTargets.extraCount == extraBefore);
  CHECK(voteTargets.extra.get() == extraArray);
  CHECK(voteTargets.rowOf == rowOfBefore);
}

TEST_CASE("release: a stage's large arrays are freed, not only emptied") {
  // `v = {}` empties v and, in libstdc++, keeps its capacity (the initializer_list assignment);
  // the stages free their large arrays with release before the next stage allocates.
  std::vector<double> released(100000, 1.0);
  uvp::detail::release(released);
  CHECK(released.empty());
  CHECK(released.capacity() == 0);
  std::vector<std::vector<int>> nested(3, std::vector<int>(10));
  uvp::detail::release(nested);
  CHECK(nested.capacity() == 0);
}

namespace {

// Two (n + 1) x (n + 1) grids over the unit square, z = height(x) and height(x) + gap, the upper
// one facing down (a thin shell or a fold); UVs = (x, y). The upper sheet's faces come second.
SourceSurface twoSheets(int n, double gap, double (*height)(double)) {
  SourceSurface s;
  for (int sheet = 0; sheet < 2; ++sheet) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = double(i) / n, y = double(j) / n;
        s.positions.push_back(glm::vec3(float(x), float(y), float(height(x) + (sheet ? gap : 0.0))));
        s.uvs.push_back(glm::vec2(float(x), float(y)));
      }
    const size_t firstIndex = s.indices.size();
    testsurf::detail::gridTriangles(s.indices, base, n, n, false);
    if (sheet) testsurf::detail::flipWinding(s.indices, firstIndex);
  }
  return s;
}

bool sameMatch(const detail::Match& a, const detail::Match& b) {
  return a.triangle == b.triangle && a.barycentric == b.barycentric && a.distance == b.distance;
}

}  // namespace

TEST_CASE("matcher: a batch of points sharing a normal is matched as one point at a time, folds included") {
  // A thin shell: a sheet facing +z and one 1e-3 above it facing -z, so a point's nearest face
  // often opposes its normal and the matcher looks again for an agreeing one; maxDistance cuts
  // off the points far above.
  const SourceSurface s = twoSheets(12, 1e-3, [](double) { return 0.0; });
  const SurfaceIndex index(s.positions, s.indices);
  const detail::Matcher matcher(index, 0.05);
  uint64_t state = 7;
  auto next = [&] { state = state * 6364136223846793005ull + 1442695040888963407ull; return double(state >> 11) / double(1ull << 53); };
  size_t compared = 0, unmatched = 0, upperSheet = 0;
  const size_t upperFirst = s.indices.size() / 6;
  for (int batch = 0; batch < 60; ++batch) {
    const size_t count = size_t(1 + batch % 19);
    const glm::dvec3 normal = batch % 3 == 0 ? glm::dvec3(0, 0, 1) : batch % 3 == 1 ? glm::dvec3(0, 0, -1) : glm::dvec3(0.0);
    const glm::dvec3 centre(next(), next(), 0.0);
    std::vector<glm::dvec3> points;
    for (size_t k = 0; k < count; ++k)
      points.push_back(centre + glm::dvec3(0.05 * (next() - 0.5), 0.05 * (next() - 0.5), 0.003 * (next() - 0.4) + (k % 7 == 6 ? 0.1 : 0.0)));
    std::vector<detail::Match> batched(count);
    matcher.matchBatch(points.data(), count, normal, batched.data());
    for (size_t k = 0; k < count; ++k) {
      const detail::Match one = matcher.match(points[k], normal);
      CHECK(sameMatch(batched[k], one));
      ++compared;
      unmatched += !one.valid();
      upperSheet += one.valid() && one.triangle >= upperFirst;
    }
  }
  CHECK(compared == 60 / 19 * 190 + (1 + 2 + 3));
  CHECK(unmatched > 0);  // the points 0.1 above are beyond maxDistance
  CHECK(upperSheet > compared / 5);  // both sheets were chosen
  CHECK(upperSheet < compared * 4 / 5);
}

TEST_CASE("matcher: points around a centre are matched as one point at a time, whatever the hint") {
  // A folded height field (sheets a few steps apart, faces both ways) with points just around
  // centres on its vertices, edges and faces, and above it beyond maxDistance; hints that are the
  // centre's nearest face, a face far away, a face of the other sheet, or none. Where the hint
  // cannot be shown to be every point's nearest face the matcher walks the index as usual; the
  // answers are the same either way.
  const int n = 10;
  const SourceSurface s = twoSheets(n, 2e-3, [](double x) { return 0.05 * std::sin(3 * x); });
  const SurfaceIndex index(s.positions, s.indices);
  const detail::Matcher matcher(index, 0.05);
  const uint32_t faces = uint32_t(s.indices.size() / 3);
  uint64_t state = 11;
  auto next = [&] { state = state * 6364136223846793005ull + 1442695040888963407ull; return double(state >> 11) / double(1ull << 53); };
  size_t compared = 0, unmatched = 0, aloneCentres = 0, crowdedCentres = 0, taken = 0;
  for (int round = 0; round < 200; ++round) {
    glm::dvec3 centre;
    const int kind = round % 5;
    const int i = int(next() * n), j = int(next() * n);
    const glm::dvec3 v(s.positions[size_t(j * (n + 1) + i)]), w(s.positions[size_t(j * (n + 1) + i + 1)]);
    const double radius = 1e-4 * (1 + 9 * next());
    if (kind == 0) centre = v;                              // on a vertex: many faces at distance 0
    else if (kind == 1) centre = v + (w - v) * next();      // on an edge
    else if (kind == 2) centre = glm::dvec3(next(), next(), 0.05 * std::sin(3 * next()) + 1e-3 * next());
    else if (kind == 3) centre = glm::dvec3(next(), next(), 0.2);  // beyond maxDistance
    // On a face, 0.6 radius from its edge along the surface (it is flat along y): some points
    // around lie across the edge, on the next face.
    else centre = v + (w - v) * (0.1 + 0.8 * next()) + glm::dvec3(0.0, 0.6 * radius, 0.0);
    std::vector<glm::dvec3> points, normals;
    for (int k = 0; k < 1 + round % 12; ++k) {
      const glm::dvec3 d(next() - 0.5, next() - 0.5, next() - 0.5);
      points.push_back(centre + radius * d / std::max(1e-9, glm::length(d)) * next());
      normals.push_back(k % 3 == 0 ? glm::dvec3(0, 0, 1) : k % 3 == 1 ? glm::dvec3(0, 0, -1) : glm::dvec3(0.0));
    }
    const SurfaceHit own = index.closest(centre);
    const uint32_t hints[] = {own.triangle, uint32_t(next() * faces), (own.triangle + faces / 2) % faces, UINT32_MAX};
    for (uint32_t hint : hints) {
      std::vector<detail::Match> around(points.size());
      matcher.matchAround(centre, radius, hint, points.data(), normals.data(), points.size(), around.data());
      for (size_t k = 0; k < points.size(); ++k) {
        const detail::Match one = matcher.match(points[k], normals[k]);
        CHECK(sameMatch(around[k], one));
        ++compared;
        unmatched += !one.valid();
      }
    }
    // The seam cut's way: the hint is the centre's own match, and the centre's walk tells
    // whether another face lies within a margin beyond it (matchWithRunnerUp), which stands in
    // for matchAround's search where it reaches far enough. Margins below and above what the
    // test needs (2 radius and a little), so the walk's answer is taken or not.
    const glm::dvec3 centreNormal = round % 2 ? glm::dvec3(0, 0, 1) : glm::dvec3(0.0);
    for (double margin : {0.5 * radius, 2.5 * radius, 100 * radius}) {
      SurfaceIndex::RunnerUp runnerUp;
      const detail::Match centreMatch = matcher.matchWithRunnerUp(centre, centreNormal, margin, runnerUp);
      CHECK(sameMatch(centreMatch, matcher.match(centre, centreNormal)));
      if (!centreMatch.valid()) continue;
      const bool alone = runnerUp.coveredSquared >= 0 && runnerUp.distanceSquared > runnerUp.coveredSquared;
      (alone ? aloneCentres : crowdedCentres) += 1;
      taken += alone && margin > 2 * radius;
      std::vector<detail::Match> around(points.size());
      matcher.matchAround(centre, radius, centreMatch.triangle, points.data(), normals.data(), points.size(), around.data(),
                          alone ? margin : -1.0);
      for (size_t k = 0; k < points.size(); ++k) {
        CHECK(sameMatch(around[k], matcher.match(points[k], normals[k])));
        ++compared;
      }
    }
  }
  CHECK(compared > 4000);
  CHECK(unmatched > compared / 10);  // the points above the surface
  CHECK(unmatched < compared / 2);
  CHECK(aloneCentres > 40);    // the walk found no other face near ...
  CHECK(taken > 20);           // ... reaching far enough for the test to take its word ...
  CHECK(crowdedCentres > 50);  // ... or, on vertices and edges, found one
}

TEST_CASE("transfer over a prebuilt index gives the result of its own build, and refuses another surface's index") {
  SourceSurface s = chartedPatch(3, 12);
  TargetMesh t = floatingGrid(20, 1.0, 0.004, 9.0, 7.0);
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    TransferOptions o;
    o.threads = threads;
    TransferResult own, shared;
    REQUIRE(transferUVs(s, t, o, own).ok());
    const SurfaceIndex index(s.positions, s.indices, 2);
    REQUIRE(transferUVs(s, index, t, o, shared).ok());
    CHECK(own.uvs == shared.uvs);
    CHECK(own.positions == shared.positions);
    CHECK(own.indices == shared.indices);
    CHECK(own.group == shared.group);
    CHECK(own.matchDistance == shared.matchDistance);
    CHECK(own.stats.outputVertices == shared.stats.outputVertices);
    CHECK(own.stats.straddlingTriangles == shared.stats.straddlingTriangles);
  }
  // An index over other triangles (one corner moved) is refused, not used.
  SourceSurface other = s;
  other.positions[5].z += 0.01f;
  const SurfaceIndex wrong(other.positions, other.indices);
  TransferResult r;
  const Status st = transferUVs(s, wrong, t, TransferOptions{}, r);
  CHECK_FALSE(st.ok());
  CHECK(st.kind == ErrorKind::InvalidInput);
  CHECK(st.message.find("index") != std::string::npos);
}

TEST_CASE("regions: the junctions are the points where three or more charts meet") {
  // The cube's six charts meet in threes at its eight corners; along its edges only two meet.
  const testsurf::Surface cube = testsurf::cube(8);
  const detail::Regions cubeRegions = detail::computeRegions(SourceSurface{cube.positions, cube.uvs, cube.indices, {}});
  CHECK(cubeRegions.count == 6);
  REQUIRE(cubeRegions.junctions.size() == 8);
  std::vector<glm::dvec3> corners = cubeRegions.junctions;
  std::sort(corners.begin(), corners.end(), [](const glm::dvec3& a, const glm::dvec3& b) {
    return std::make_tuple(a.x, a.y, a.z) < std::make_tuple(b.x, b.y, b.z);
  });
  for (int i = 0; i < 8; ++i) {
    const glm::dvec3 expected((i & 4) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, (i & 1) ? 0.5 : -0.5);
    CHECK(glm::length(corners[size_t(i)] - expected) < 1e-6);
  }
  // The cylinder's cut has two sides all along, ends included; the patch has no seam at all.
  const testsurf::Surface cylinder = testsurf::cylinder(16, 8);
  CHECK(detail::computeRegions(SourceSurface{cylinder.positions, cylinder.uvs, cylinder.indices, {}}).junctions.empty());
  const testsurf::Surface patch = testsurf::parametricPatch(8);
  CHECK(detail::computeRegions(SourceSurface{patch.positions, patch.uvs, patch.indices, {}}).junctions.empty());
}

TEST_CASE("refinement: an original whose UVs were quantized is not refined to reproduce their rounding") {
  // A dense original (45,000 triangles) whose UVs lie on a 12-bit grid (Draco's and gltfpack's
  // default: half a texel a step at 2048), under a 20 x 20 remesh. The rounding puts a kink at
  // every original edge; held to a quarter texel of those UVs, the refinement splits the remesh
  // down towards the original's faces. Given the grid (groupUVQuantum), it allows the rounding
  // on top of the tolerance: the output stays near the remesh's size, and its UVs as close to
  // the original's true (unrounded) ones as the tolerance and the rounding together allow.
  const int n = 150;
  SourceSurface s = patch(n);
  const float step = 1.0f / 4095.0f;
  for (glm::vec2& uv : s.uvs) uv = glm::round(uv / step) * step;
  const TargetMesh t = remeshPatch(s, n, 20, 7);
  size_t triangles[2] = {0, 0};
  double worst[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    CAPTURE(k);
    TransferOptions o;
    o.groupTextureSize = {glm::dvec2(2048.0)};
    if (k == 1) o.groupUVQuantum = {double(step)};
    TransferResult r;
    REQUIRE(transferUVs(s, t, o, r).ok());
    triangles[k] = r.indices.size() / 3;
    // Against the true UV field (x, y) of the surface, at each output triangle's centre.
    for (size_t i = 0; i < r.indices.size(); i += 3) {
      glm::dvec3 p(0.0);
      glm::dvec2 uv(0.0);
      for (int c = 0; c < 3; ++c) {
        p += glm::dvec3(r.positions[r.indices[i + size_t(c)]]) / 3.0;
        uv += glm::dvec2(r.uvs[r.indices[i + size_t(c)]]) / 3.0;
      }
      worst[k] = std::max(worst[k], glm::length((uv - glm::dvec2(p.x, p.y)) * 2048.0));
    }
    MESSAGE(std::string(k == 0 ? "floats assumed: " : "12-bit grid given: ") << triangles[k]
            << " triangles, worst centre " << worst[k] << " texels from the true UVs");
  }
  // Measured: 54,637 triangles, 0.79 texel at worst, against 2,051 and 0.69: chasing the rounding
  // brings the output no closer to the true UVs.
  CHECK(triangles[0] > 10 * triangles[1]);
  CHECK(triangles[1] < 3 * t.indices.size() / 3);
  // The tolerance plus the rounding (half a step on each axis: 0.35 texel), plus the chords'
  // departure from the curved surface.
  CHECK(worst[1] < 0.25 + 0.36 + 0.15);
  CHECK(worst[1] <= worst[0]);
}
