// Procedural test surfaces with analytic UVs, for unit tests. Header-only.
//
// Each surface comes in two forms:
//   - an "original" (Surface): positions + per-vertex UVs + triangles, with UV
//     seams as duplicated vertices (same position, different UV), like glTF;
//   - a "remesh" (Target, the *Remesh functions): a DIFFERENT tessellation of the
//     same surface, welded, without UVs, every vertex exactly on the surface (up
//     to float rounding), for use as the transfer target.
// All triangles are counter-clockwise seen from the front/outside, and every
// chart has the same UV orientation: front-facing triangles are also
// counter-clockwise in (u,v) (u right, v up; no chart is mirrored).
// Where the UV is a function of position, an analytic xxxUV(p) is provided that
// agrees with the stored UVs on the surface.
//
// Shapes (sizes in scene units):
//   parametricPatch  z = 0.2 sin(pi x) cos(pi y) over [0,1]^2, UV = (x,y)
//   cube             [-0.5,0.5]^3, six charts in a 3x2 atlas of square cells
//   cylinder         radius 1/(2 pi), height 1, open, one chart cut at angle 0
//   thinShell        two sheets over [0,1]^2 at z = +-gap/2 facing apart
//   fold             a hairpin sheet whose legs converge to a 0.01 gap
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace uvp::testsurf {

constexpr double kPi = 3.14159265358979323846;

// An original: UVs per vertex, seams as duplicated vertices.
struct Surface {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec2> uvs;
  std::vector<uint32_t> indices;  // 3 per triangle, CCW from the front
  size_t triangleCount() const { return indices.size() / 3; }
};

// A remesh: welded, no UVs.
struct Target {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;  // 3 per triangle, CCW from the front
  size_t triangleCount() const { return indices.size() / 3; }
};

namespace detail {

// Triangulates an (nu+1) x (nv+1) vertex grid stored row by row (index
// base + j*(nu+1) + i), CCW in (i,j). alternate: checkerboard diagonals.
inline void gridTriangles(std::vector<uint32_t> &out, uint32_t base, int nu, int nv, bool alternate) {
  const uint32_t row = uint32_t(nu + 1);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const uint32_t a = base + uint32_t(j) * row + uint32_t(i), b = a + 1, c = a + row, d = c + 1;
      if (alternate && ((i + j) & 1)) {
        out.insert(out.end(), {a, b, c, b, d, c});
      } else {
        out.insert(out.end(), {a, b, d, a, d, c});
      }
    }
}

inline void flipWinding(std::vector<uint32_t> &idx, size_t firstIndex) {
  for (size_t t = firstIndex; t + 2 < idx.size(); t += 3) std::swap(idx[t + 1], idx[t + 2]);
}

// Monotone warp of [0,1] onto itself (fixes 0 and 1), used to make the remesh
// grids non-uniform so their vertices do not coincide with the original's.
inline double warp(double s, double amount) { return s - amount * std::sin(2.0 * kPi * s) / (2.0 * kPi); }

inline glm::vec3 v3(double x, double y, double z) { return glm::vec3(float(x), float(y), float(z)); }

}  // namespace detail

// ---------------------------------------------------------------------------
// Curved patch: z = 0.2 sin(pi x) cos(pi y) over [0,1]^2, UV = (x, y) exactly.
// Faces +z.
// ---------------------------------------------------------------------------
inline double patchHeight(double x, double y) { return 0.2 * std::sin(kPi * x) * std::cos(kPi * y); }
inline glm::vec3 patchPoint(double x, double y) { return detail::v3(x, y, patchHeight(x, y)); }
inline glm::vec2 patchUV(const glm::vec3 &p) { return glm::vec2(p.x, p.y); }

inline Surface parametricPatch(int n) {
  Surface s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = double(i) / n, y = double(j) / n;
      s.positions.push_back(patchPoint(x, y));
      s.uvs.push_back(glm::vec2(float(x), float(y)));
    }
  detail::gridTriangles(s.indices, 0, n, n, false);
  return s;
}

// m x m grid, warped spacing, checkerboard diagonals.
inline Target patchRemesh(int m) {
  Target t;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i)
      t.positions.push_back(patchPoint(detail::warp(double(i) / m, 0.3), detail::warp(double(j) / m, -0.3)));
  detail::gridTriangles(t.indices, 0, m, m, true);
  return t;
}

// ---------------------------------------------------------------------------
// Cube [-0.5,0.5]^3. Face f (0:+X 1:-X 2:+Y 3:-Y 4:+Z 5:-Z) has outward normal N
// and in-face axes U, V with U x V = N; face coordinates (s,t) in [0,1]^2 map to
// 0.5 N + (s-0.5) U + (t-0.5) V. Each face is its own chart, placed in a 3x2
// atlas of square cells of side 1/3: cell (f % 3, f / 3), inset by kCubeInset of
// a cell on every side. The charts cover [0,1] x [0,2/3].
// ---------------------------------------------------------------------------
constexpr double kCubeInset = 1.0 / 32.0;

struct CubeFace {
  glm::ivec3 n, u, v;
};
inline CubeFace cubeFaceFrame(int f) {
  static const CubeFace faces[6] = {
      {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}},   {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
      {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}},   {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
      {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}},   {{0, 0, -1}, {0, 1, 0}, {1, 0, 0}},
  };
  return faces[f];
}
inline glm::vec3 cubePoint(int f, double s, double t) {
  const CubeFace F = cubeFaceFrame(f);
  const glm::dvec3 p = 0.5 * glm::dvec3(F.n) + (s - 0.5) * glm::dvec3(F.u) + (t - 0.5) * glm::dvec3(F.v);
  return detail::v3(p.x, p.y, p.z);
}
inline glm::vec2 cubeFaceUV(int f, double s, double t) {
  const double c = f % 3, r = f / 3, k = 1.0 - 2.0 * kCubeInset;
  return glm::vec2(float((c + kCubeInset + s * k) / 3.0), float((r + kCubeInset + t * k) / 3.0));
}
// Face a point belongs to: largest |coordinate| (ties, i.e. edges: lowest index).
inline int cubeFace(const glm::vec3 &p) {
  const float a[3] = {std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)};
  const int axis = (a[0] >= a[1] && a[0] >= a[2]) ? 0 : (a[1] >= a[2] ? 1 : 2);
  return 2 * axis + (p[axis] < 0.0f ? 1 : 0);
}
inline glm::vec2 cubeUV(const glm::vec3 &p) {
  const int f = cubeFace(p);
  const CubeFace F = cubeFaceFrame(f);
  const glm::dvec3 q(p);
  return cubeFaceUV(f, glm::dot(q, glm::dvec3(F.u)) + 0.5, glm::dot(q, glm::dvec3(F.v)) + 0.5);
}

// n x n quads per face: 6 (n+1)^2 vertices, 12 n^2 triangles, 6 charts.
inline Surface cube(int n) {
  Surface s;
  for (int f = 0; f < 6; ++f) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double a = double(i) / n, b = double(j) / n;
        s.positions.push_back(cubePoint(f, a, b));
        s.uvs.push_back(cubeFaceUV(f, a, b));
      }
    detail::gridTriangles(s.indices, base, n, n, false);
  }
  return s;
}

// Welded m x m-per-face lattice (6 m^2 + 2 vertices, closed), checkerboard
// diagonals. Choose m != n for a different tessellation.
inline Target cubeRemesh(int m) {
  Target t;
  const int side = m + 1;
  std::vector<int32_t> id(size_t(side) * side * side, -1);
  for (int f = 0; f < 6; ++f) {
    const CubeFace F = cubeFaceFrame(f);
    auto vertex = [&](int a, int b) -> uint32_t {
      int L[3];
      for (int k = 0; k < 3; ++k) {
        if (F.n[k] != 0) L[k] = F.n[k] > 0 ? m : 0;
        else if (F.u[k] != 0) L[k] = F.u[k] > 0 ? a : m - a;
        else L[k] = F.v[k] > 0 ? b : m - b;
      }
      int32_t &slot = id[(size_t(L[0]) * side + L[1]) * side + L[2]];
      if (slot < 0) {
        slot = int32_t(t.positions.size());
        t.positions.push_back(detail::v3(double(L[0]) / m - 0.5, double(L[1]) / m - 0.5, double(L[2]) / m - 0.5));
      }
      return uint32_t(slot);
    };
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a) {
        const uint32_t v00 = vertex(a, b), v10 = vertex(a + 1, b), v01 = vertex(a, b + 1), v11 = vertex(a + 1, b + 1);
        if ((a + b) & 1) {
          t.indices.insert(t.indices.end(), {v00, v10, v01, v10, v11, v01});
        } else {
          t.indices.insert(t.indices.end(), {v00, v10, v11, v00, v11, v01});
        }
      }
  }
  return t;
}

// ---------------------------------------------------------------------------
// Open cylinder around +z: radius 1/(2 pi) (circumference 1), z in [0,1].
// One chart, u = angle / (2 pi) in [0,1], v = z: the UV map is an isometry. The
// cut at angle 0 duplicates the vertices at u = 0 and u = 1 (bit-identical
// positions). Faces outward.
// ---------------------------------------------------------------------------
constexpr double kCylinderRadius = 1.0 / (2.0 * kPi);

inline glm::vec3 cylinderPoint(double u, double v) {
  const double a = 2.0 * kPi * u;
  return detail::v3(kCylinderRadius * std::cos(a), kCylinderRadius * std::sin(a), v);
}
// u in [0,1): a point on the cut gets u = 0.
inline glm::vec2 cylinderUV(const glm::vec3 &p) {
  double u = std::atan2(double(p.y), double(p.x)) / (2.0 * kPi);
  if (u < 0.0) u += 1.0;
  if (u >= 1.0) u = 0.0;
  return glm::vec2(float(u), p.z);
}

inline Surface cylinder(int nAround, int nHeight) {
  Surface s;
  for (int j = 0; j <= nHeight; ++j)
    for (int i = 0; i <= nAround; ++i) {
      const double v = double(j) / nHeight;
      s.positions.push_back(cylinderPoint(double(i % nAround) / nAround, v));  // i = nAround: same bits as i = 0
      s.uvs.push_back(glm::vec2(float(double(i) / nAround), float(v)));
    }
  detail::gridTriangles(s.indices, 0, nAround, nHeight, false);
  return s;
}

// Welded: `around` vertices per ring (no cut), `rows` + 1 rings; rings are
// staggered by half a step and rotated a quarter step off the original's cut.
inline Target cylinderRemesh(int around, int rows) {
  Target t;
  for (int j = 0; j <= rows; ++j)
    for (int i = 0; i < around; ++i)
      t.positions.push_back(cylinderPoint((i + 0.25 + 0.5 * (j & 1)) / around, double(j) / rows));
  auto at = [&](int i, int j) { return uint32_t(j * around + ((i % around) + around) % around); };
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < around; ++i) {
      if ((j & 1) == 0) {  // upper ring shifted +1/2: (j+1,i) sits between (j,i) and (j,i+1)
        t.indices.insert(t.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
        t.indices.insert(t.indices.end(), {at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
      } else {  // lower ring shifted: (j+1,i+1) sits between (j,i) and (j,i+1)
        t.indices.insert(t.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1)});
        t.indices.insert(t.indices.end(), {at(i, j), at(i + 1, j + 1), at(i, j + 1)});
      }
    }
  return t;
}

// ---------------------------------------------------------------------------
// Thin shell: two parallel sheets over [0,1]^2, `gap` apart (e.g. 0.005).
// Sheet A: z = +gap/2, faces +z, uv = (0.5 x, y) in [0,0.5] x [0,1].
// Sheet B: z = -gap/2, faces -z, uv = (1 - 0.5 x, y) in [0.5,1] x [0,1]
// (mirrored in u so B's UVs are also CCW seen from its front).
// ---------------------------------------------------------------------------
inline glm::vec3 thinShellPoint(int sheet, double x, double y, double gap) {
  return detail::v3(x, y, sheet == 0 ? 0.5 * gap : -0.5 * gap);
}
inline glm::vec2 thinShellSheetUV(int sheet, double x, double y) {
  return glm::vec2(float(sheet == 0 ? 0.5 * x : 1.0 - 0.5 * x), float(y));
}
// Sheet by the side of z = 0 the point is on.
inline glm::vec2 thinShellUV(const glm::vec3 &p) { return thinShellSheetUV(p.z >= 0.0f ? 0 : 1, p.x, p.y); }

inline Surface thinShell(int n, double gap) {
  Surface s;
  for (int sheet = 0; sheet < 2; ++sheet) {
    const uint32_t base = uint32_t(s.positions.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = double(i) / n, y = double(j) / n;
        s.positions.push_back(thinShellPoint(sheet, x, y, gap));
        s.uvs.push_back(thinShellSheetUV(sheet, x, y));
      }
    const size_t first = s.indices.size();
    detail::gridTriangles(s.indices, base, n, n, false);
    if (sheet == 1) detail::flipWinding(s.indices, first);
  }
  return s;
}

// Two welded m x m sheets (warped spacing, checkerboard diagonals), same sides.
inline Target thinShellRemesh(int m, double gap) {
  Target t;
  for (int sheet = 0; sheet < 2; ++sheet) {
    const uint32_t base = uint32_t(t.positions.size());
    for (int j = 0; j <= m; ++j)
      for (int i = 0; i <= m; ++i)
        t.positions.push_back(thinShellPoint(sheet, detail::warp(double(i) / m, 0.25), detail::warp(double(j) / m, -0.2), gap));
    const size_t first = t.indices.size();
    detail::gridTriangles(t.indices, base, m, m, true);
    if (sheet == 1) detail::flipWinding(t.indices, first);
  }
  return t;
}

// ---------------------------------------------------------------------------
// Fold: a hairpin. The profile in the (x,z) plane, extruded along y in
// [0, kFoldWidth]: a circular bend of radius kFoldRadius around the origin, with
// two straight legs tangent to it running out to x = 1, where they are only
// 2 kFoldHalfGap = 0.01 apart (~1% of the size). The profile is traversed from
// the lower leg's open end (1, -h) along the lower leg, around the bend, and
// back along the upper leg to (1, +h). UV: u = arc length / total length,
// v = y / total length, so the UV map is an isometry up to one scale and is
// continuous over the whole sheet. The front faces out of the hairpin (lower leg
// -z, bend -x, upper leg +z); u < 0.5 is the lower half.
// ---------------------------------------------------------------------------
constexpr double kFoldRadius = 0.1;
constexpr double kFoldHalfGap = 0.005;
constexpr double kFoldWidth = 0.5;

struct FoldProfile {
  double psiA;          // polar angle of the upper tangent point
  double leg, arc, total;
  glm::dvec2 qA, qB, tA, tB;  // open ends and tangent points, (x,z)
};
inline const FoldProfile &foldProfile() {
  static const FoldProfile f = [] {
    FoldProfile p;
    const double h = kFoldHalfGap, r = kFoldRadius, d = std::sqrt(1.0 + h * h);
    p.psiA = std::atan2(h, 1.0) + std::acos(r / d);
    p.leg = std::sqrt(d * d - r * r);
    p.arc = r * (2.0 * kPi - 2.0 * p.psiA);
    p.total = 2.0 * p.leg + p.arc;
    p.qA = {1.0, h};
    p.qB = {1.0, -h};
    p.tA = {r * std::cos(p.psiA), r * std::sin(p.psiA)};
    p.tB = {p.tA.x, -p.tA.y};
    return p;
  }();
  return f;
}
inline double foldLength() { return foldProfile().total; }  // total arc length of the profile
inline double foldMinGap() { return 2.0 * kFoldHalfGap; }  // distance between the two open ends

// Profile point (x,z) at arc length s in [0, total].
inline glm::dvec2 foldProfilePoint(double s) {
  const FoldProfile &f = foldProfile();
  if (s <= f.leg) return f.qB + (s / f.leg) * (f.tB - f.qB);
  if (s <= f.leg + f.arc) {
    const double psi = (2.0 * kPi - f.psiA) - (s - f.leg) / kFoldRadius;  // clockwise through pi
    return kFoldRadius * glm::dvec2(std::cos(psi), std::sin(psi));
  }
  return f.tA + ((s - f.leg - f.arc) / f.leg) * (f.qA - f.tA);
}
inline glm::vec3 foldPoint(double u, double v) {
  const glm::dvec2 q = foldProfilePoint(u * foldLength());
  return detail::v3(q.x, v * foldLength(), q.y);
}
// UV of the nearest point of the surface (exact for points on it).
inline glm::vec2 foldUV(const glm::vec3 &p) {
  const FoldProfile &f = foldProfile();
  const glm::dvec2 q(p.x, p.z);
  auto onSegment = [&](const glm::dvec2 &a, const glm::dvec2 &b, double s0, double &best, double &bestS) {
    const glm::dvec2 ab = b - a;
    const double t = std::clamp(glm::dot(q - a, ab) / glm::dot(ab, ab), 0.0, 1.0);
    const double d = glm::length(q - (a + t * ab));
    if (d < best) best = d, bestS = s0 + t * f.leg;
  };
  double best = 1e300, bestS = 0.0;
  onSegment(f.qB, f.tB, 0.0, best, bestS);
  onSegment(f.tA, f.qA, f.leg + f.arc, best, bestS);
  double psi = std::atan2(q.y, q.x);  // (-pi, pi]
  if (psi < 0.0) psi += 2.0 * kPi;     // [0, 2 pi)
  if (psi >= f.psiA && psi <= 2.0 * kPi - f.psiA && glm::length(q) > 0.0) {
    const double d = std::fabs(glm::length(q) - kFoldRadius);
    if (d < best) best = d, bestS = f.leg + (2.0 * kPi - f.psiA - psi) * kFoldRadius;
  }
  return glm::vec2(float(bestS / f.total), float(p.y / f.total));
}

// n segments along the profile (uniform in arc length), round(n * width/length)
// across.
inline Surface fold(int n) {
  Surface s;
  const int ny = std::max(1, int(std::lround(n * kFoldWidth / foldLength())));
  const double vMax = kFoldWidth / foldLength();
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= n; ++i) {
      const double u = double(i) / n, v = vMax * j / ny;
      s.positions.push_back(foldPoint(u, v));
      s.uvs.push_back(glm::vec2(float(u), float(v)));
    }
  detail::gridTriangles(s.indices, 0, n, ny, false);
  return s;
}

// m segments along the profile with warped spacing, one more row across than
// fold(m) would have, checkerboard diagonals.
inline Target foldRemesh(int m) {
  Target t;
  const int ny = std::max(1, int(std::lround(m * kFoldWidth / foldLength()))) + 1;
  const double vMax = kFoldWidth / foldLength();
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= m; ++i) t.positions.push_back(foldPoint(detail::warp(double(i) / m, 0.25), vMax * j / ny));
  detail::gridTriangles(t.indices, 0, m, ny, true);
  return t;
}

}  // namespace uvp::testsurf
