// uvp-make-sample OUTDIR [--verbose]
//
// Deterministic generator of the sample pair used by the README, the CLI smoke
// tests and the benchmarks:
//
//   OUTDIR/sample_scene.glb   the ORIGINAL: a shoe-last-like closed surface with
//                             TEXCOORD_0 in seven charts (seams, one cylindrical
//                             cut, two polar caps; ARAP-flattened, checked
//                             injective and overlap-free), smooth normals,
//                             material "leather" with a generated 512x512 PNG.
//   OUTDIR/sample_remesh.glb  the REMESH: the same surface re-tessellated with a
//                             different topology, welded, jittered, no UVs, no
//                             material, under a different node hierarchy whose
//                             world placement matches the original.
//
// Self-contained on purpose: it uses only tinygltf (shared library, no
// TINYGLTF_IMPLEMENTATION here), glm, stb_image_write (implementation in libstb) and
// support/glb_builder.h (the glTF assembly it shares with the benchmark). No std::random: the only randomness is a fixed-seed 64-bit LCG, so the
// output is byte-identical across runs.
//
// Standalone build:
//   g++ -std=c++17 -O2 assets/make_sample.cpp -Isupport -I/usr/include/stb -ltinygltf -lstb -o /tmp/make_sample

#include <tiny_gltf.h>
#include "glb_builder.h"
#include <stb/stb_image_write.h>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;
bool gVerbose = false;

[[noreturn]] void fail(const std::string &msg) {
  std::fprintf(stderr, "uvp-make-sample: %s\n", msg.c_str());
  std::exit(1);
}

double sq(double x) { return x * x; }

// Fixed-seed 64-bit LCG (Knuth's MMIX constants); 53 high bits -> [0,1).
struct Lcg {
  uint64_t state;
  explicit Lcg(uint64_t seed) : state(seed) {}
  double next() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(state >> 11) * (1.0 / 9007199254740992.0);
  }
  double symmetric() { return 2.0 * next() - 1.0; }  // [-1,1)
};

// ---------------------------------------------------------------------------
// The surface. Design frame: x = heel->toe (length), y = left side, z = up.
// P(phi, theta): phi in [0,pi] runs from the heel pole (0) to the toe pole (pi),
// theta is the angle around the long axis in the (y,z) plane (theta=0 -> +y,
// theta=pi/2 -> top, theta=-pi/2 -> sole). Every cross-section is star-shaped and
// x is strictly monotone in phi, so the surface is embedded; d/dtheta x d/dphi
// points outward.
// ---------------------------------------------------------------------------
namespace last {

constexpr double kLength = 0.27;  // metres, heel to toe

double smoother(double e0, double e1, double x) {
  const double t = std::min(1.0, std::max(0.0, (x - e0) / (e1 - e0)));
  return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

glm::dvec3 eval(double phi, double theta) {
  const double cp = std::cos(phi), sp = std::sin(phi);
  const double t = 0.5 * (1.0 - cp);                   // 0 heel .. 1 toe
  const double env = 2.0 * sp / (1.0 + sp * sp);      // blunt closing envelope
  const double halfW = 0.034 + 0.016 * std::exp(-sq((t - 0.70) / 0.20));  // widest at the ball
  const double top = 0.030 + 0.058 * std::exp(-sq((t - 0.25) / 0.35));    // high instep, low toe
  const double bottom = 0.018 * (1.0 - smoother(0.25, 0.60, t))            // heel seat raised
                        + 0.010 * smoother(0.80, 1.00, t);                 // toe spring
  const double zc = 0.5 * (top + bottom), halfH = 0.5 * (top - bottom);
  const double yc = 0.010 * smoother(0.40, 1.00, t);  // toe swings to one side
  const double c = std::cos(theta), s = std::sin(theta);
  const double squircle = std::pow(c * c * c * c + s * s * s * s, -0.25);
  // Boxier (flatter) towards the sole, rounder on top and towards both poles.
  const double k = (0.30 + 0.60 * 0.5 * (1.0 - s)) * (1.0 - cp * cp * cp * cp);
  const double rho = 1.0 + k * (squircle - 1.0);
  return {-0.5 * kLength * cp, yc + env * halfW * rho * c, zc + env * halfH * rho * s};
}

glm::dvec3 normal(double phi, double theta) {
  if (phi < 1e-4) return {-1.0, 0.0, 0.0};
  if (phi > kPi - 1e-4) return {1.0, 0.0, 0.0};
  const double h = 1e-6;
  const glm::dvec3 dt = eval(phi, theta + h) - eval(phi, theta - h);
  const glm::dvec3 dp = eval(phi + h, theta) - eval(phi - h, theta);
  return glm::normalize(glm::cross(dt, dp));
}

// Arc-length reparameterisation of phi: sigma in [0,1] is the normalised mean
// meridian length from the heel pole, so rows at uniform sigma are evenly spaced.
struct PhiTable {
  static constexpr int kSteps = 8192;
  std::vector<double> cum;
  PhiTable() : cum(kSteps + 1, 0.0) {
    for (int m = 0; m < kSteps; ++m) {
      const double pa = kPi * m / kSteps, pb = kPi * (m + 1) / kSteps;
      double sum = 0.0;
      for (int q = 0; q < 16; ++q) {
        const double th = 2.0 * kPi * q / 16.0;
        sum += glm::length(eval(pb, th) - eval(pa, th));
      }
      cum[m + 1] = cum[m] + sum / 16.0;
    }
  }
  double phi(double sigma) const {
    if (sigma <= 0.0) return 0.0;
    if (sigma >= 1.0) return kPi;
    const double target = sigma * cum[kSteps];
    const auto it = std::upper_bound(cum.begin(), cum.end(), target);
    const int m = int(it - cum.begin()) - 1;
    const double f = (target - cum[m]) / (cum[m + 1] - cum[m]);
    return kPi * (m + f) / kSteps;
  }
};

// Arc length along the row phi=const from theta0 to theta1 (signed).
double arcTheta(double phi, double theta0, double theta1) {
  const int n = std::max(8, int(std::ceil(std::fabs(theta1 - theta0) / (2.0 * kPi / 4096.0))));
  double len = 0.0;
  glm::dvec3 prev = eval(phi, theta0);
  for (int i = 1; i <= n; ++i) {
    const glm::dvec3 cur = eval(phi, theta0 + (theta1 - theta0) * i / n);
    len += glm::length(cur - prev);
    prev = cur;
  }
  return theta1 >= theta0 ? len : -len;
}

// Arc length along the meridian theta=const from phi0 to phi1 (signed).
double arcPhi(double theta, double phi0, double phi1) {
  const int n = std::max(8, int(std::ceil(std::fabs(phi1 - phi0) / (kPi / 4096.0))));
  double len = 0.0;
  glm::dvec3 prev = eval(phi0, theta);
  for (int i = 1; i <= n; ++i) {
    const glm::dvec3 cur = eval(phi0 + (phi1 - phi0) * i / n, theta);
    len += glm::length(cur - prev);
    prev = cur;
  }
  return phi1 >= phi0 ? len : -len;
}

}  // namespace last

// ---------------------------------------------------------------------------
// Placement. The original's node "last" maps the design frame (z up) to glTF's
// y-up world with a rotation and a translation. The remesh reaches the same world
// placement through "root" (TRS with a 1/100 scale: its geometry is in cm) and a
// child "last" (TR); its vertices are compensated with inverse(root * last).
// ---------------------------------------------------------------------------
struct Trs {
  glm::dvec3 t{0.0};
  glm::dquat r{1.0, 0.0, 0.0, 0.0};
  double s = 1.0;
  glm::dmat4 matrix() const {
    return glm::translate(glm::dmat4(1.0), t) * glm::mat4_cast(r) * glm::scale(glm::dmat4(1.0), glm::dvec3(s));
  }
};

Trs originalLastNode() {
  Trs n;
  n.t = {0.12, 0.0, -0.035};
  n.r = glm::normalize(glm::angleAxis(glm::radians(30.0), glm::dvec3(0, 1, 0)) *
                       glm::angleAxis(glm::radians(-90.0), glm::dvec3(1, 0, 0)));
  return n;
}
Trs remeshRootNode() {
  Trs n;
  n.t = {-0.25, 0.04, 0.3};
  n.r = glm::normalize(glm::angleAxis(glm::radians(50.0), glm::normalize(glm::dvec3(0.3, 1.0, -0.2))));
  n.s = 0.01;
  return n;
}
Trs remeshLastNode() {
  Trs n;
  n.t = {14.0, -3.0, -21.0};
  n.r = glm::normalize(glm::angleAxis(glm::radians(-35.0), glm::normalize(glm::dvec3(1.0, 0.2, 0.5))));
  return n;
}

// ---------------------------------------------------------------------------
// Plain mesh
// ---------------------------------------------------------------------------
struct Mesh {
  std::vector<glm::dvec3> pos;
  std::vector<glm::dvec3> nrm;
  std::vector<glm::dvec2> uv;  // empty for the remesh
  std::vector<uint32_t> idx;
  std::vector<int> triChart;   // chart per triangle (original only)
};

glm::dvec3 faceNormalRaw(const Mesh &m, size_t t) {
  const glm::dvec3 &a = m.pos[m.idx[3 * t]], &b = m.pos[m.idx[3 * t + 1]], &c = m.pos[m.idx[3 * t + 2]];
  return glm::cross(b - a, c - a);
}

// ---------------------------------------------------------------------------
// The original: (phi,theta) rows, seven charts.
// ---------------------------------------------------------------------------
enum Chart { kSole, kLeft, kRight, kTop, kBack, kHeel, kToe, kChartCount };
const char *const kChartNames[kChartCount] = {"SOLE", "LEFT", "RIGHT", "TOP", "BACK", "HEEL", "TOE"};
const unsigned char kChartColours[kChartCount][3] = {
    {176, 126, 84},   // SOLE  tan
    {84, 140, 222},   // LEFT  blue
    {222, 88, 76},    // RIGHT red
    {96, 186, 96},    // TOP   green
    {232, 196, 64},   // BACK  yellow
    {240, 144, 48},   // HEEL  orange
    {72, 196, 200},   // TOE   cyan
};

constexpr int kTheta = 64;     // columns around the long axis
constexpr int kRows = 76;      // rows heel pole .. toe pole
constexpr int kHeelCapEnd = 6; // rows [0,6]: heel cap (polar)
constexpr int kBandEnd = 20;   // rows [6,20]: BACK band (full wrap, cut on top)
constexpr int kMidEnd = 70;    // rows [20,70]: SOLE/LEFT/TOP/RIGHT; [70,76]: toe cap
// Column ranges of the mid charts (column 0 is the sole centre line, theta=-pi/2).
constexpr int kSoleHalf = 8;    // SOLE  [-8, 8)
constexpr int kLeftEnd = 26;    // LEFT  [8, 26)
constexpr int kTopEnd = 38;     // TOP   [26, 38)
                                // RIGHT [38, 56)

double thetaOf(int jw, int m) { return -0.5 * kPi + 2.0 * kPi * double(jw) / double(m); }

int ringCount(int row) {
  if (row == 0 || row == kRows) return 1;
  if (row < kHeelCapEnd) return int(std::lround(double(kTheta) * row / kHeelCapEnd));
  if (row > kMidEnd) return int(std::lround(double(kTheta) * (kRows - row) / (kRows - kMidEnd)));
  return kTheta;
}

struct OVert {
  int chart, row, j, m;  // j unwrapped column on a ring of m points
  double phi, thetaEval, thetaUnwrapped;
};

struct Original {
  Mesh mesh;
  std::vector<OVert> verts;
  std::vector<glm::dvec2> local;  // chart-local (a,b) in metres, right-handed seen from outside
};

// As-rigid-as-possible refinement of one chart's 2D map (local/global method of
// Liu et al. 2008, cotangent weights), started from an injective map. The result
// is rotated/translated back onto the start map so chart "up" stays up.
// Fixed iteration counts: deterministic.
void arapRefine(const Mesh &m, int chart, std::vector<glm::dvec2> &local) {
  std::vector<int> li(m.pos.size(), -1);
  std::vector<uint32_t> verts;
  std::vector<size_t> tris;
  for (size_t t = 0; t < m.idx.size() / 3; ++t) {
    if (m.triChart[t] != chart) continue;
    tris.push_back(t);
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = m.idx[3 * t + k];
      if (li[v] < 0) {
        li[v] = int(verts.size());
        verts.push_back(v);
      }
    }
  }
  const size_t n = verts.size();
  struct Tri {
    int v[3];
    glm::dvec2 x[3];  // isometric 2D copy of the 3D triangle
    double w[3];      // w[k]: half the cotangent of the angle at k (weight of edge k+1,k+2)
  };
  std::vector<Tri> T(tris.size());
  std::vector<std::map<int, double>> rows(n);
  for (size_t q = 0; q < tris.size(); ++q) {
    Tri &tr = T[q];
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) {
      tr.v[k] = li[m.idx[3 * tris[q] + k]];
      p[k] = m.pos[m.idx[3 * tris[q] + k]];
    }
    const glm::dvec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
    const glm::dvec3 X = glm::normalize(e1), Y = glm::normalize(glm::cross(glm::cross(e1, e2), e1));
    tr.x[0] = {0.0, 0.0};
    tr.x[1] = {glm::length(e1), 0.0};
    tr.x[2] = {glm::dot(e2, X), glm::dot(e2, Y)};
    for (int k = 0; k < 3; ++k) {
      const glm::dvec2 a = tr.x[(k + 1) % 3] - tr.x[k], b = tr.x[(k + 2) % 3] - tr.x[k];
      tr.w[k] = 0.5 * glm::dot(a, b) / std::fabs(a.x * b.y - a.y * b.x);
      const int i = tr.v[(k + 1) % 3], j = tr.v[(k + 2) % 3];
      rows[i][i] += tr.w[k];
      rows[j][j] += tr.w[k];
      rows[i][j] -= tr.w[k];
      rows[j][i] -= tr.w[k];
    }
  }
  const int pin = 0;  // fixes the translation
  std::vector<std::vector<std::pair<int, double>>> L(n);
  for (size_t i = 0; i < n; ++i)
    for (const auto &e : rows[i]) L[i].push_back(e);
  auto apply = [&](const std::vector<double> &x, std::vector<double> &y) {
    for (size_t i = 0; i < n; ++i) {
      if (int(i) == pin) {
        y[i] = x[i];
        continue;
      }
      double s = 0.0;
      for (const auto &e : L[i])
        if (e.first != pin) s += e.second * x[e.first];
      y[i] = s;
    }
  };
  auto solve = [&](std::vector<double> &x, std::vector<double> b) {  // CG, warm start
    const double pinned = x[pin];
    for (size_t i = 0; i < n; ++i)
      for (const auto &e : L[i])
        if (e.first == pin && int(i) != pin) b[i] -= e.second * pinned;
    b[pin] = pinned;
    std::vector<double> r(n), p(n), Ap(n);
    apply(x, Ap);
    double bb = 0.0, rr = 0.0;
    for (size_t i = 0; i < n; ++i) {
      r[i] = b[i] - Ap[i];
      p[i] = r[i];
      rr += r[i] * r[i];
      bb += b[i] * b[i];
    }
    for (int it = 0; it < 4000 && rr > 1e-26 * bb; ++it) {
      apply(p, Ap);
      double pAp = 0.0;
      for (size_t i = 0; i < n; ++i) pAp += p[i] * Ap[i];
      const double alpha = rr / pAp;
      double rr2 = 0.0;
      for (size_t i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * Ap[i];
        rr2 += r[i] * r[i];
      }
      for (size_t i = 0; i < n; ++i) p[i] = r[i] + (rr2 / rr) * p[i];
      rr = rr2;
    }
  };
  std::vector<glm::dvec2> start(n);
  for (size_t i = 0; i < n; ++i) start[i] = local[verts[i]];
  std::vector<double> u(n), v(n);
  for (size_t i = 0; i < n; ++i) u[i] = start[i].x, v[i] = start[i].y;
  for (int iter = 0; iter < 40; ++iter) {
    std::vector<double> bu(n, 0.0), bv(n, 0.0);
    for (const Tri &tr : T) {
      double a = 0, b = 0, c = 0, d = 0;  // S = sum w (u_i-u_j)(x_i-x_j)^T
      for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        const glm::dvec2 du(u[tr.v[i]] - u[tr.v[j]], v[tr.v[i]] - v[tr.v[j]]), dx = tr.x[i] - tr.x[j];
        a += tr.w[k] * du.x * dx.x, b += tr.w[k] * du.x * dx.y;
        c += tr.w[k] * du.y * dx.x, d += tr.w[k] * du.y * dx.y;
      }
      const double ang = std::atan2(c - b, a + d), cs = std::cos(ang), sn = std::sin(ang);
      for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        const glm::dvec2 dx = tr.x[i] - tr.x[j];
        const glm::dvec2 rdx(cs * dx.x - sn * dx.y, sn * dx.x + cs * dx.y);
        bu[tr.v[i]] += tr.w[k] * rdx.x, bv[tr.v[i]] += tr.w[k] * rdx.y;
        bu[tr.v[j]] -= tr.w[k] * rdx.x, bv[tr.v[j]] -= tr.w[k] * rdx.y;
      }
    }
    solve(u, bu);
    solve(v, bv);
  }
  // Rigid alignment (2D Procrustes) back onto the start map.
  glm::dvec2 cs(0.0), cu(0.0);
  for (size_t i = 0; i < n; ++i) cs += start[i], cu += glm::dvec2(u[i], v[i]);
  cs /= double(n), cu /= double(n);
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    const glm::dvec2 p = glm::dvec2(u[i], v[i]) - cu, q = start[i] - cs;
    sxx += p.x * q.x + p.y * q.y;
    sxy += p.x * q.y - p.y * q.x;
  }
  const double ang = std::atan2(sxy, sxx), c = std::cos(ang), s = std::sin(ang);
  for (size_t i = 0; i < n; ++i) {
    const glm::dvec2 p = glm::dvec2(u[i], v[i]) - cu;
    local[verts[i]] = cs + glm::dvec2(c * p.x - s * p.y, s * p.x + c * p.y);
  }
}

Original buildOriginal(const last::PhiTable &table) {
  Original o;
  std::vector<double> phiRow(kRows + 1);
  for (int i = 0; i <= kRows; ++i) phiRow[i] = table.phi(double(i) / kRows);

  std::map<std::tuple<int, int, int>, uint32_t> keys;
  auto vid = [&](int chart, int row, int j) -> uint32_t {
    const int m = ringCount(row);
    if (m == 1) j = 0;
    const auto key = std::make_tuple(chart, row, j);
    const auto it = keys.find(key);
    if (it != keys.end()) return it->second;
    const int jw = ((j % m) + m) % m;
    OVert v{chart, row, j, m, phiRow[row], thetaOf(jw, m), -0.5 * kPi + 2.0 * kPi * double(j) / double(m)};
    const uint32_t id = uint32_t(o.verts.size());
    o.verts.push_back(v);
    keys.emplace(key, id);
    return id;
  };
  auto tri = [&](int chart, uint32_t a, uint32_t b, uint32_t c) {
    o.mesh.idx.insert(o.mesh.idx.end(), {a, b, c});
    o.mesh.triChart.push_back(chart);
  };
  // Stitch two consecutive rings (rowA has the smaller phi). Ring points start at
  // theta=-pi/2 and are evenly spaced; a ring of one point is a pole.
  auto zipper = [&](int chart, int rowA, int rowB) {
    const int mA = ringCount(rowA), mB = ringCount(rowB);
    int ka = 0, kb = 0;
    while (ka < mA || kb < mB) {
      const bool advanceA = kb == mB || (ka < mA && int64_t(ka + 1) * mB <= int64_t(kb + 1) * mA);
      if (advanceA) {
        if (mA > 1) tri(chart, vid(chart, rowA, ka), vid(chart, rowA, (ka + 1) % mA), vid(chart, rowB, kb % mB));
        ++ka;
      } else {
        if (mB > 1) tri(chart, vid(chart, rowA, ka % mA), vid(chart, rowB, (kb + 1) % mB), vid(chart, rowB, kb));
        ++kb;
      }
    }
  };
  auto quad = [&](int chart, int row, int j0, int j1) {  // columns j0 -> j1 (unwrapped), row -> row+1
    const uint32_t a = vid(chart, row, j0), b = vid(chart, row, j1);
    const uint32_t c = vid(chart, row + 1, j0), d = vid(chart, row + 1, j1);
    tri(chart, a, b, c);
    tri(chart, b, d, c);
  };

  // Chart by chart, so each chart's triangles are contiguous.
  for (int i = 0; i < kHeelCapEnd; ++i) zipper(kHeel, i, i + 1);
  for (int i = kHeelCapEnd; i < kBandEnd; ++i)
    for (int j = -kTheta / 2; j < kTheta / 2; ++j) quad(kBack, i, j, j + 1);
  for (int i = kBandEnd; i < kMidEnd; ++i)
    for (int j = -kSoleHalf; j < kSoleHalf; ++j) quad(kSole, i, j, j + 1);
  for (int i = kBandEnd; i < kMidEnd; ++i)
    for (int j = kSoleHalf; j < kLeftEnd; ++j) quad(kLeft, i, j, j + 1);
  for (int i = kBandEnd; i < kMidEnd; ++i)
    for (int j = kLeftEnd; j < kTopEnd; ++j) quad(kTop, i, j, j + 1);
  for (int i = kBandEnd; i < kMidEnd; ++i)
    for (int j = kTopEnd; j < kTheta - kSoleHalf; ++j) quad(kRight, i, j, j + 1);
  for (int i = kMidEnd; i < kRows; ++i) zipper(kToe, i, i + 1);

  // Positions and analytic normals: a function of (phi, thetaEval) only, so seam
  // duplicates are bit-identical.
  for (const OVert &v : o.verts) {
    o.mesh.pos.push_back(last::eval(v.phi, v.thetaEval));
    o.mesh.nrm.push_back(last::normal(v.phi, v.thetaEval));
  }

  // Chart-local coordinates (a,b) in metres, right-handed seen from outside.
  // SOLE is a planar projection onto the ground plane and stays that way. The
  // others start from an injective map ((theta arc, phi arc) "ruler" unrolling for
  // strips, azimuthal-equidistant for the caps) that ARAP then makes as isometric
  // as possible.
  auto centreTheta = [](int chart) {
    switch (chart) {
      case kBack: return thetaOf(0, kTheta);
      case kLeft: return thetaOf((kSoleHalf + kLeftEnd) / 2, kTheta);
      case kTop: return thetaOf((kLeftEnd + kTopEnd) / 2, kTheta);
      case kRight: return thetaOf((kTopEnd + kTheta - kSoleHalf) / 2, kTheta);
      default: return 0.0;
    }
  };
  const glm::dvec3 heelPole = last::eval(0.0, 0.0), toePole = last::eval(kPi, 0.0);
  std::map<std::pair<int, int>, double> bCache;  // (chart,row) -> arc length on the chart's centre column
  o.local.resize(o.verts.size());
  for (size_t i = 0; i < o.verts.size(); ++i) {
    const OVert &v = o.verts[i];
    const glm::dvec3 &p = o.mesh.pos[i];
    glm::dvec2 ab(0.0);
    if (v.chart == kSole) {
      ab = {p.y, p.x};
    } else if (v.chart == kHeel || v.chart == kToe) {
      const bool heel = v.chart == kHeel;
      const glm::dvec3 &pole = heel ? heelPole : toePole;
      const glm::dvec3 d = p - pole;
      const double rho = std::hypot(d.y, d.z);
      if (v.m > 1 && rho > 0.0) {
        // azimuthal-equidistant: true meridian distance from the pole
        const double r = heel ? last::arcPhi(v.thetaEval, 0.0, v.phi) : last::arcPhi(v.thetaEval, v.phi, kPi);
        ab = glm::dvec2(heel ? -d.y : d.y, d.z) * (r / rho);
      }
    } else {
      // "Ruler" start map, injective by construction: b = arc length along the
      // centre column (depends on the row only), a = signed arc length along the
      // row from the centre column (monotone in theta). ARAP refines it.
      const double tc = centreTheta(v.chart);
      const int row0 = v.chart == kBack ? kHeelCapEnd : kBandEnd;
      const auto key = std::make_pair(v.chart, v.row);
      auto it = bCache.find(key);
      if (it == bCache.end()) it = bCache.emplace(key, last::arcPhi(tc, phiRow[row0], v.phi)).first;
      const double a0 = last::arcTheta(v.phi, tc, v.thetaUnwrapped), b0 = it->second;
      switch (v.chart) {
        case kLeft: ab = {-b0, a0}; break;   // seen from +y: heel to the right, up is up
        case kRight: ab = {b0, -a0}; break;  // seen from -y: toe to the right, up is up
        default: ab = {a0, b0}; break;       // TOP/BACK: toe is up
      }
    }
    o.local[i] = ab;
  }
  for (int c = 0; c < kChartCount; ++c)
    if (c != kSole) arapRefine(o.mesh, c, o.local);
  return o;
}

// ---------------------------------------------------------------------------
// Atlas: one texel density for all charts, shelf packing, padding in texels.
// UV = offset + scale * (a - amin, bmax - b): v grows downwards in the image, so
// chart "up" (+b) is image up and labels read correctly from outside.
// ---------------------------------------------------------------------------
constexpr int kTexSize = 512;
constexpr double kPadTexels = 8.0;

struct ChartBox {
  glm::dvec2 lo{1e30}, hi{-1e30};
  glm::dvec2 offset{0.0};  // UV of (amin, bmax)
};

bool shelfPack(std::vector<ChartBox> &boxes, double scale, bool apply) {
  const double pad = kPadTexels / kTexSize;
  std::vector<int> order(boxes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return boxes[a].hi.y - boxes[a].lo.y > boxes[b].hi.y - boxes[b].lo.y;
  });
  double x = pad, y = pad, shelfH = 0.0;
  for (int c : order) {
    const double w = scale * (boxes[c].hi.x - boxes[c].lo.x), h = scale * (boxes[c].hi.y - boxes[c].lo.y);
    if (x + w + pad > 1.0 && x > pad) {
      x = pad;
      y += shelfH + pad;
      shelfH = 0.0;
    }
    if (x + w + pad > 1.0 || y + h + pad > 1.0) return false;
    if (apply) boxes[c].offset = {x, y};
    x += w + pad;
    shelfH = std::max(shelfH, h);
  }
  return true;
}

double packAtlas(Original &o, std::vector<ChartBox> &boxes) {
  boxes.assign(kChartCount, ChartBox{});
  for (size_t i = 0; i < o.verts.size(); ++i) {
    ChartBox &b = boxes[o.verts[i].chart];
    b.lo = glm::min(b.lo, o.local[i]);
    b.hi = glm::max(b.hi, o.local[i]);
  }
  double lo = 0.1, hi = 100.0;  // UV units per metre
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (shelfPack(boxes, mid, false) ? lo : hi) = mid;
  }
  // Round the density down to a whole number of texels per centimetre.
  const double scale = std::floor(lo * kTexSize / 100.0) * 100.0 / kTexSize;
  if (!shelfPack(boxes, scale, true)) fail("atlas packing failed");
  o.mesh.uv.resize(o.verts.size());
  for (size_t i = 0; i < o.verts.size(); ++i) {
    const ChartBox &b = boxes[o.verts[i].chart];
    o.mesh.uv[i] = b.offset + scale * glm::dvec2(o.local[i].x - b.lo.x, b.hi.y - o.local[i].y);
  }
  return scale;
}

// ---------------------------------------------------------------------------
// Checks on the original: outward winding, UV orientation (local injectivity),
// atlas overlap by rasterisation (global injectivity), and distortion stats.
// ---------------------------------------------------------------------------
double uvArea2(const glm::dvec2 &a, const glm::dvec2 &b, const glm::dvec2 &c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

void checkOriginal(const Original &o, double scale) {
  const Mesh &m = o.mesh;
  const size_t nt = m.idx.size() / 3;
  for (size_t t = 0; t < nt; ++t) {
    const glm::dvec3 fn = faceNormalRaw(m, t);
    const glm::dvec3 an = m.nrm[m.idx[3 * t]] + m.nrm[m.idx[3 * t + 1]] + m.nrm[m.idx[3 * t + 2]];
    if (glm::length(fn) < 1e-12 || glm::dot(fn, an) <= 0.0)
      fail("original: triangle " + std::to_string(t) + " degenerate or not facing outward");
    // (u,v) with v down: outward CCW triangles must be clockwise in (u,v).
    const double a2 = uvArea2(m.uv[m.idx[3 * t]], m.uv[m.idx[3 * t + 1]], m.uv[m.idx[3 * t + 2]]);
    if (!(a2 < -1e-10))
      fail("original: UV triangle " + std::to_string(t) + " (chart " + kChartNames[m.triChart[t]] +
           ") flipped or degenerate");
  }
  for (const glm::dvec2 &uv : m.uv)
    if (uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0) fail("original: UV outside [0,1]");

  // Rasterise every UV triangle's strict interior at 2048^2: no sample may be hit twice.
  const int G = 2048;
  std::vector<int16_t> owner(size_t(G) * G, -1);
  for (size_t t = 0; t < nt; ++t) {
    const glm::dvec2 p[3] = {m.uv[m.idx[3 * t]] * double(G), m.uv[m.idx[3 * t + 1]] * double(G),
                             m.uv[m.idx[3 * t + 2]] * double(G)};
    const int x0 = std::max(0, int(std::floor(std::min({p[0].x, p[1].x, p[2].x}))));
    const int x1 = std::min(G - 1, int(std::ceil(std::max({p[0].x, p[1].x, p[2].x}))));
    const int y0 = std::max(0, int(std::floor(std::min({p[0].y, p[1].y, p[2].y}))));
    const int y1 = std::min(G - 1, int(std::ceil(std::max({p[0].y, p[1].y, p[2].y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const glm::dvec2 s(x + 0.5, y + 0.5);
        bool inside = true;
        for (int e = 0; e < 3 && inside; ++e) {
          const glm::dvec2 &a = p[e], &b = p[(e + 1) % 3];
          // clockwise triangles: interior has negative edge functions
          inside = uvArea2(a, b, s) < -1e-6 * glm::length(b - a);
        }
        if (!inside) continue;
        int16_t &w = owner[size_t(y) * G + x];
        if (w >= 0)
          fail(std::string("original: UV overlap between charts ") + kChartNames[w] + " and " +
               kChartNames[m.triChart[t]]);
        w = int16_t(m.triChart[t]);
      }
  }

  if (!gVerbose) return;
  {
    std::map<std::tuple<double, double, double>, int> copies;
    for (const glm::dvec3 &p : m.pos) ++copies[std::make_tuple(p.x, p.y, p.z)];
    size_t shared = 0;
    for (const auto &e : copies) shared += e.second > 1;
    std::fprintf(stderr, "%zu distinct positions, %zu of them on seams (duplicated with different UVs)\n",
                 copies.size(), shared);
  }
  // Distortion of the chart-local maps (metres -> metres): singular values of the
  // per-triangle Jacobian.
  std::fprintf(stderr, "atlas density: %.1f texels per cm\n", scale * kTexSize / 100.0);
  for (int c = 0; c < kChartCount; ++c) {
    double maxAniso = 0.0, sumAniso = 0.0, minArea = 1e9, maxArea = 0.0, a3 = 0.0, a2 = 0.0;
    size_t n = 0;
    for (size_t t = 0; t < nt; ++t) {
      if (m.triChart[t] != c) continue;
      const uint32_t i0 = m.idx[3 * t], i1 = m.idx[3 * t + 1], i2 = m.idx[3 * t + 2];
      const glm::dvec3 e1 = m.pos[i1] - m.pos[i0], e2 = m.pos[i2] - m.pos[i0];
      const glm::dvec3 X = glm::normalize(e1), Y = glm::normalize(glm::cross(glm::cross(e1, e2), e1));
      const glm::dmat2 P(glm::dvec2(glm::length(e1), 0.0), glm::dvec2(glm::dot(e2, X), glm::dot(e2, Y)));
      const glm::dmat2 F(o.local[i1] - o.local[i0], o.local[i2] - o.local[i0]);
      const glm::dmat2 J = F * glm::inverse(P);
      const double a = J[0][0], b = J[1][0], cc = J[0][1], d = J[1][1];
      const double s1 = std::sqrt(a * a + b * b + cc * cc + d * d);  // Frobenius
      const double det = std::fabs(a * d - b * cc);
      const double sMax = std::sqrt(0.5 * (s1 * s1 + std::sqrt(std::max(0.0, s1 * s1 * s1 * s1 - 4 * det * det))));
      const double sMin = det / sMax;
      maxAniso = std::max(maxAniso, sMax / sMin);
      sumAniso += sMax / sMin;
      minArea = std::min(minArea, det);
      maxArea = std::max(maxArea, det);
      a3 += 0.5 * glm::length(glm::cross(e1, e2));
      a2 += 0.5 * det * glm::length(glm::cross(e1, e2));
      ++n;
    }
    std::fprintf(stderr, "chart %-5s %5zu tris  area %.4f m2  anisotropy mean %.3f max %.3f  area ratio %.3f..%.3f (mean %.3f)\n",
                 kChartNames[c], n, a3, sumAniso / double(n), maxAniso, minArea, maxArea, a2 / a3);
  }
}

// ---------------------------------------------------------------------------
// Texture: chart colours, a grid every 32 texels, chart names in a 5x7 font,
// magenta outside the (dilated) charts.
// ---------------------------------------------------------------------------
const char *glyph(char ch) {
  // 5x7 font: 7 rows of 5 columns, '#' = ink. Returns the 35 cells row by row.
  struct Glyph {
    char c;
    const char *rows[7];
  };
  static const Glyph font[] = {
      {'A', {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
      {'B', {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
      {'C', {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
      {'D', {"####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."}},
      {'E', {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
      {'F', {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
      {'G', {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
      {'H', {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
      {'I', {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
      {'J', {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
      {'K', {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
      {'L', {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
      {'M', {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
      {'N', {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
      {'O', {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
      {'P', {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
      {'Q', {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
      {'R', {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
      {'S', {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
      {'T', {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
      {'U', {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
      {'V', {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
      {'W', {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
      {'X', {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
      {'Y', {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
      {'Z', {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
      {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
      {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
      {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
      {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
      {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
      {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
      {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
      {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
      {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
      {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
      {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
  };
  static std::map<char, std::string> cells;
  if (cells.empty())
    for (const Glyph &g : font) {
      std::string s;
      for (const char *row : g.rows) s += row;
      if (s.size() != 35) fail(std::string("bad glyph '") + g.c + "'");
      cells[g.c] = s;
    }
  const auto it = cells.find(ch);
  return it == cells.end() ? nullptr : it->second.c_str();
}

struct Image {
  int w = kTexSize, h = kTexSize;
  std::vector<unsigned char> rgb = std::vector<unsigned char>(size_t(kTexSize) * kTexSize * 3);
  void set(int x, int y, const unsigned char *c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    std::memcpy(&rgb[(size_t(y) * w + x) * 3], c, 3);
  }
};

std::vector<unsigned char> makeTexture(const Original &o, const std::vector<ChartBox> &boxes, double scale) {
  const int N = kTexSize;
  const Mesh &m = o.mesh;
  // Chart id per texel (texel centre inside a UV triangle, boundary inclusive).
  std::vector<int> id(size_t(N) * N, -1);
  for (size_t t = 0; t < m.idx.size() / 3; ++t) {
    const glm::dvec2 p[3] = {m.uv[m.idx[3 * t]] * double(N), m.uv[m.idx[3 * t + 1]] * double(N),
                             m.uv[m.idx[3 * t + 2]] * double(N)};
    const int x0 = std::max(0, int(std::floor(std::min({p[0].x, p[1].x, p[2].x}))));
    const int x1 = std::min(N - 1, int(std::ceil(std::max({p[0].x, p[1].x, p[2].x}))));
    const int y0 = std::max(0, int(std::floor(std::min({p[0].y, p[1].y, p[2].y}))));
    const int y1 = std::min(N - 1, int(std::ceil(std::max({p[0].y, p[1].y, p[2].y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const glm::dvec2 s(x + 0.5, y + 0.5);
        if (uvArea2(p[0], p[1], s) <= 1e-9 && uvArea2(p[1], p[2], s) <= 1e-9 && uvArea2(p[2], p[0], s) <= 1e-9)
          id[size_t(y) * N + x] = m.triChart[t];
      }
  }
  // Dilate by 3 texels (gutter against bilinear/mip bleeding); padding is 8.
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<int> next = id;
    for (int y = 0; y < N; ++y)
      for (int x = 0; x < N; ++x) {
        if (id[size_t(y) * N + x] >= 0) continue;
        for (int d = 0; d < 8; ++d) {
          static const int dx[8] = {1, -1, 0, 0, 1, -1, 1, -1}, dy[8] = {0, 0, 1, -1, 1, 1, -1, -1};
          const int xx = x + dx[d], yy = y + dy[d];
          if (xx < 0 || yy < 0 || xx >= N || yy >= N) continue;
          if (id[size_t(yy) * N + xx] >= 0) {
            next[size_t(y) * N + x] = id[size_t(yy) * N + xx];
            break;
          }
        }
      }
    id.swap(next);
  }
  Image img;
  static const unsigned char magenta[3] = {255, 0, 255};
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x) {
      const int c = id[size_t(y) * N + x];
      if (c < 0) {
        img.set(x, y, magenta);
        continue;
      }
      unsigned char col[3];
      const bool line = (x % 32 == 0) || (y % 32 == 0);
      const bool check = ((x / 32) + (y / 32)) % 2 == 0;  // faint checker inside the grid cells
      for (int k = 0; k < 3; ++k) {
        double v = kChartColours[c][k] * (check ? 1.0 : 0.88);
        if (line) v *= 0.35;
        col[k] = (unsigned char)std::lround(v);
      }
      img.set(x, y, col);
    }
  // Labels: chart name centred in its box, largest integer scale that fits.
  for (int c = 0; c < kChartCount; ++c) {
    const std::string name = kChartNames[c];
    const double wpx = scale * (boxes[c].hi.x - boxes[c].lo.x) * N, hpx = scale * (boxes[c].hi.y - boxes[c].lo.y) * N;
    const int textW = 6 * int(name.size()) - 1;
    const int s = std::max(1, std::min(5, int(std::min(0.75 * wpx / textW, 0.4 * hpx / 7.0))));
    if (gVerbose)
      std::fprintf(stderr, "chart %-5s box %3.0fx%3.0f texels at (%3.0f,%3.0f), label scale %d\n", kChartNames[c], wpx, hpx,
                   boxes[c].offset.x * N, boxes[c].offset.y * N, s);
    const double cx = (boxes[c].offset.x * N) + 0.5 * wpx, cy = (boxes[c].offset.y * N) + 0.5 * hpx;
    const int ox = int(std::lround(cx - 0.5 * textW * s)), oy = int(std::lround(cy - 3.5 * s));
    std::vector<unsigned char> ink(size_t(textW * s + 4) * (7 * s + 4), 0);
    const int iw = textW * s + 4;
    for (size_t k = 0; k < name.size(); ++k) {
      const char *g = glyph(name[k]);
      if (!g) continue;
      for (int gy = 0; gy < 7; ++gy)
        for (int gx = 0; gx < 5; ++gx)
          if (g[gy * 5 + gx] == '#')
            for (int yy = 0; yy < s; ++yy)
              for (int xx = 0; xx < s; ++xx)
                ink[size_t(2 + gy * s + yy) * iw + 2 + (int(k) * 6 + gx) * s + xx] = 1;
    }
    static const unsigned char black[3] = {16, 16, 16}, white[3] = {250, 250, 250};
    const int ih = 7 * s + 4;
    for (int y = 0; y < ih; ++y)
      for (int x = 0; x < iw; ++x) {
        if (ink[size_t(y) * iw + x]) {
          img.set(ox - 2 + x, oy - 2 + y, black);
          continue;
        }
        bool near = false;  // 1-texel white outline
        for (int dy = -1; dy <= 1 && !near; ++dy)
          for (int dx = -1; dx <= 1 && !near; ++dx) {
            const int xx = x + dx, yy = y + dy;
            near = xx >= 0 && yy >= 0 && xx < iw && yy < ih && ink[size_t(yy) * iw + xx];
          }
        if (near) img.set(ox - 2 + x, oy - 2 + y, white);
      }
  }
  std::vector<unsigned char> png;
  auto sink = [](void *ctx, void *data, int size) {
    auto *out = static_cast<std::vector<unsigned char> *>(ctx);
    const auto *bytes = static_cast<const unsigned char *>(data);
    out->insert(out->end(), bytes, bytes + size);
  };
  if (!stbi_write_png_to_func(sink, &png, N, N, 3, img.rgb.data(), N * 3)) fail("PNG encoding failed");
  return png;
}

// ---------------------------------------------------------------------------
// The remesh: a "box" tessellation. The tube between the caps is a twisted
// (sigma, theta) grid with 48 columns and checkerboard diagonals; each cap is a
// square lattice whose concentric square rings are mapped to polar rings, so the
// poles have valence 8 and no fans. Welded; vertices jittered along the surface
// in parameter space and pushed off it along the normal by at most 0.2 mm.
// ---------------------------------------------------------------------------
Mesh buildRemesh(const last::PhiTable &table) {
  constexpr int NT = 12, K = NT / 2, C = 4 * NT, NX = 44, NR = NX + 2 * K;
  constexpr double twist = 0.9, theta0 = 0.37;
  struct RV {
    double sigma, theta, dSigma, dTheta;
    bool pole;
  };
  std::vector<RV> rv;
  auto add = [&](double sigma, double theta, double dTheta, bool pole) {
    rv.push_back({sigma, theta, 1.0 / NR, dTheta, pole});
    return uint32_t(rv.size() - 1);
  };
  auto rowSigma = [&](int r) { return double(K + r) / NR; };
  std::vector<std::vector<uint32_t>> tube(NX + 1, std::vector<uint32_t>(C));
  std::vector<std::vector<uint32_t>> heelRing(K), toeRing(K);
  const uint32_t heelPole = add(0.0, 0.0, 2.0 * kPi, true);
  const double heelBase = theta0 + twist * rowSigma(0), toeBase = theta0 + twist * rowSigma(NX);
  for (int k = 1; k < K; ++k)
    for (int mIdx = 0; mIdx < 8 * k; ++mIdx)
      heelRing[k].push_back(add(double(k) / NR, heelBase + 2.0 * kPi * mIdx / (8 * k), 2.0 * kPi / (8 * k), false));
  for (int r = 0; r <= NX; ++r)
    for (int c = 0; c < C; ++c)
      tube[r][c] = add(rowSigma(r), theta0 + twist * rowSigma(r) + 2.0 * kPi * c / C, 2.0 * kPi / C, false);
  for (int k = K - 1; k >= 1; --k)
    for (int mIdx = 0; mIdx < 8 * k; ++mIdx)
      toeRing[k].push_back(add(1.0 - double(k) / NR, toeBase + 2.0 * kPi * mIdx / (8 * k), 2.0 * kPi / (8 * k), false));
  const uint32_t toePole = add(1.0, 0.0, 2.0 * kPi, true);

  Mesh m;
  std::vector<int> region;  // 0 heel cap, 1 tube, 2 toe cap
  auto quad = [&](int reg, bool parity, uint32_t v00, uint32_t v10, uint32_t v01, uint32_t v11) {
    if (!parity) {
      m.idx.insert(m.idx.end(), {v00, v10, v11, v00, v11, v01});
    } else {
      m.idx.insert(m.idx.end(), {v00, v10, v01, v10, v11, v01});
    }
    region.push_back(reg);
    region.push_back(reg);
  };
  auto capVertex = [&](bool heel, int a, int b) -> uint32_t {
    const int k = std::max(std::abs(a), std::abs(b));
    if (k == 0) return heel ? heelPole : toePole;
    int mIdx = (a == k) ? b : (b == k) ? 2 * k - a : (a == -k) ? 4 * k - b : 6 * k + a;
    mIdx = ((mIdx % (8 * k)) + 8 * k) % (8 * k);
    if (k == K) return tube[heel ? 0 : NX][mIdx];
    return heel ? heelRing[k][mIdx] : toeRing[k][mIdx];
  };
  for (int cap = 0; cap < 2; ++cap)
    for (int a = -K; a < K; ++a)
      for (int b = -K; b < K; ++b)
        quad(cap == 0 ? 0 : 2, ((a + b) & 1) != 0, capVertex(cap == 0, a, b), capVertex(cap == 0, a + 1, b),
             capVertex(cap == 0, a, b + 1), capVertex(cap == 0, a + 1, b + 1));
  for (int r = 0; r < NX; ++r)
    for (int c = 0; c < C; ++c)
      quad(1, ((r + c) & 1) != 0, tube[r][c], tube[r][(c + 1) % C], tube[r + 1][c], tube[r + 1][(c + 1) % C]);

  // Jitter (in vertex order, fixed seed), evaluate, offset along the normal.
  Lcg rng(0x5eed0f1a57ULL);
  std::vector<glm::dvec3> analyticN(rv.size());
  for (size_t i = 0; i < rv.size(); ++i) {
    const RV &v = rv[i];
    double sigma = v.sigma, theta = v.theta;
    const double j1 = rng.next(), j2 = rng.next(), j3 = rng.symmetric();
    if (v.pole) {
      const double off = 0.15 * j1 * v.dSigma;
      sigma = v.sigma == 0.0 ? off : 1.0 - off;
      theta = 2.0 * kPi * j2;
    } else {
      sigma += 0.35 * (j1 - 0.5) * v.dSigma;
      theta += 0.35 * (j2 - 0.5) * v.dTheta;
    }
    const double phi = table.phi(sigma);
    const glm::dvec3 n = last::normal(phi, theta);
    analyticN[i] = n;
    m.pos.push_back(last::eval(phi, theta) + n * (0.0002 * j3));
  }
  // Consistent outward winding per region (heel cap lattice is mirrored).
  const size_t nt = m.idx.size() / 3;
  for (int reg = 0; reg < 3; ++reg) {
    size_t pos = 0, neg = 0;
    for (size_t t = 0; t < nt; ++t) {
      if (region[t] != reg) continue;
      const glm::dvec3 an = analyticN[m.idx[3 * t]] + analyticN[m.idx[3 * t + 1]] + analyticN[m.idx[3 * t + 2]];
      (glm::dot(faceNormalRaw(m, t), an) > 0.0 ? pos : neg) += 1;
    }
    if (pos && neg) fail("remesh: region " + std::to_string(reg) + " has inconsistent winding");
    if (neg)
      for (size_t t = 0; t < nt; ++t)
        if (region[t] == reg) std::swap(m.idx[3 * t + 1], m.idx[3 * t + 2]);
  }
  for (size_t t = 0; t < nt; ++t) {
    const glm::dvec3 an = analyticN[m.idx[3 * t]] + analyticN[m.idx[3 * t + 1]] + analyticN[m.idx[3 * t + 2]];
    const glm::dvec3 fn = faceNormalRaw(m, t);
    if (glm::length(fn) < 1e-12 || glm::dot(glm::normalize(fn), glm::normalize(an)) < 0.5)
      fail("remesh: triangle " + std::to_string(t) + " degenerate or folded");
  }
  // Area-weighted vertex normals, as a remesher would compute them.
  m.nrm.assign(m.pos.size(), glm::dvec3(0.0));
  for (size_t t = 0; t < nt; ++t) {
    const glm::dvec3 fn = faceNormalRaw(m, t);
    for (int k = 0; k < 3; ++k) m.nrm[m.idx[3 * t + k]] += fn;
  }
  for (glm::dvec3 &n : m.nrm) n = glm::normalize(n);
  // Welded: no two vertices coincide.
  std::vector<glm::dvec3> sorted = m.pos;
  std::sort(sorted.begin(), sorted.end(), [](const glm::dvec3 &a, const glm::dvec3 &b) {
    return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
  });
  for (size_t i = 1; i < sorted.size(); ++i)
    if (glm::length(sorted[i] - sorted[i - 1]) < 1e-7) fail("remesh: duplicate vertices");
  return m;
}

// ---------------------------------------------------------------------------
// glTF assembly
// ---------------------------------------------------------------------------
// The shared builder (support/glb_builder.h), plus node transforms.
struct GltfBuilder : uvp_support::GlbBuilder {
  GltfBuilder() : GlbBuilder("uvp-make-sample (gltf-uvpreserve)") {}
  static void setTrs(tinygltf::Node &n, const Trs &trs) {
    n.translation = {trs.t.x, trs.t.y, trs.t.z};
    n.rotation = {trs.r.x, trs.r.y, trs.r.z, trs.r.w};  // glTF order: x, y, z, w
    if (trs.s != 1.0) n.scale = {trs.s, trs.s, trs.s};
  }
};

std::vector<float> flatten(const std::vector<glm::dvec3> &v) {
  std::vector<float> f;
  f.reserve(v.size() * 3);
  for (const glm::dvec3 &p : v) f.insert(f.end(), {float(p.x), float(p.y), float(p.z)});
  return f;
}
std::vector<float> flattenUnit(const std::vector<glm::dvec3> &v) {
  std::vector<float> f;
  f.reserve(v.size() * 3);
  for (const glm::dvec3 &p : v) {
    const glm::dvec3 n = glm::normalize(p);
    f.insert(f.end(), {float(n.x), float(n.y), float(n.z)});
  }
  return f;
}

size_t writeGlb(const tinygltf::Model &model, const std::string &path) {
  tinygltf::TinyGLTF ctx;
  std::ostringstream os;
  if (!ctx.WriteGltfSceneToStream(&model, os, false, true)) fail("tinygltf failed to serialise " + path);
  const std::string bytes = os.str();
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), std::streamsize(bytes.size()));
  f.close();
  if (!f) fail("cannot write " + path);
  return bytes.size();
}

}  // namespace

int main(int argc, char **argv) {
  std::string outDir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--verbose" || a == "-v") {
      gVerbose = true;
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: uvp-make-sample OUTDIR [--verbose]\n"
                  "writes OUTDIR/sample_scene.glb (textured original) and OUTDIR/sample_remesh.glb\n");
      return 0;
    } else if (outDir.empty()) {
      outDir = a;
    } else {
      fail("unexpected argument '" + a + "'");
    }
  }
  if (outDir.empty()) fail("usage: uvp-make-sample OUTDIR [--verbose]");
  std::error_code ec;
  std::filesystem::create_directories(outDir, ec);
  if (ec) fail("cannot create " + outDir + ": " + ec.message());

  const last::PhiTable table;
  {
    const glm::dvec3 p = last::eval(1.3, 0.4), c = last::eval(1.3, 0.4 + kPi);
    if (glm::dot(last::normal(1.3, 0.4), p - 0.5 * (p + c)) <= 0.0) fail("internal: normals face inward");
  }

  // ---- original
  Original orig = buildOriginal(table);
  std::vector<ChartBox> boxes;
  const double scale = packAtlas(orig, boxes);
  checkOriginal(orig, scale);
  const std::vector<unsigned char> png = makeTexture(orig, boxes, scale);
  if (orig.mesh.pos.size() >= 65535) fail("original needs 32-bit indices");
  {
    GltfBuilder g;
    const Mesh &m = orig.mesh;
    const int aPos = g.addFloats(flatten(m.pos), TINYGLTF_TYPE_VEC3, 3, true);
    const int aNrm = g.addFloats(flattenUnit(m.nrm), TINYGLTF_TYPE_VEC3, 3, false);
    std::vector<float> uv;
    for (const glm::dvec2 &t : m.uv) uv.insert(uv.end(), {float(t.x), float(t.y)});
    const int aUv = g.addFloats(uv, TINYGLTF_TYPE_VEC2, 2, false);
    const int aIdx = g.addIndices(m.idx, false);

    tinygltf::Sampler sampler;
    sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
    sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
    sampler.wrapS = TINYGLTF_TEXTURE_WRAP_REPEAT;
    sampler.wrapT = TINYGLTF_TEXTURE_WRAP_REPEAT;
    tinygltf::Material mat;
    mat.name = "leather";
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.8;
    g.addBaseColorMaterial(png, "leather_basecolor", sampler, mat);

    tinygltf::Primitive prim;
    prim.attributes = {{"POSITION", aPos}, {"NORMAL", aNrm}, {"TEXCOORD_0", aUv}};
    prim.indices = aIdx;
    prim.material = 0;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = "last";
    mesh.primitives.push_back(prim);
    g.model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = "last";
    node.mesh = 0;
    GltfBuilder::setTrs(node, originalLastNode());
    g.model.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.name = "sample_scene";
    scene.nodes = {0};
    g.model.scenes.push_back(scene);
    g.model.defaultScene = 0;

    const std::string path = (std::filesystem::path(outDir) / "sample_scene.glb").string();
    const size_t bytes = writeGlb(g.model, path);
    std::printf("%s: %zu triangles, %zu vertices, %d charts, %zu bytes\n", path.c_str(), m.idx.size() / 3,
                m.pos.size(), int(kChartCount), bytes);
  }

  // ---- remesh
  {
    Mesh m = buildRemesh(table);
    const Trs o = originalLastNode(), root = remeshRootNode(), lastNode = remeshLastNode();
    const glm::dmat4 worldFromDesign = o.matrix();
    const glm::dmat4 localFromWorld = glm::inverse(root.matrix() * lastNode.matrix());
    const glm::dmat3 rot = glm::mat3_cast(root.r * lastNode.r);
    for (glm::dvec3 &p : m.pos) p = glm::dvec3(localFromWorld * (worldFromDesign * glm::dvec4(p, 1.0)));
    for (glm::dvec3 &n : m.nrm) n = glm::normalize(glm::transpose(rot) * (glm::mat3_cast(o.r) * n));

    GltfBuilder g;
    const int aPos = g.addFloats(flatten(m.pos), TINYGLTF_TYPE_VEC3, 3, true);
    const int aNrm = g.addFloats(flattenUnit(m.nrm), TINYGLTF_TYPE_VEC3, 3, false);
    const int aIdx = g.addIndices(m.idx, true);
    tinygltf::Primitive prim;
    prim.attributes = {{"POSITION", aPos}, {"NORMAL", aNrm}};
    prim.indices = aIdx;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = "last_remesh";
    mesh.primitives.push_back(prim);
    g.model.meshes.push_back(mesh);
    tinygltf::Node rootNode;
    rootNode.name = "root";
    rootNode.children = {1};
    GltfBuilder::setTrs(rootNode, root);
    tinygltf::Node child;
    child.name = "last";
    child.mesh = 0;
    GltfBuilder::setTrs(child, lastNode);
    g.model.nodes.push_back(rootNode);
    g.model.nodes.push_back(child);
    tinygltf::Scene scene;
    scene.name = "sample_remesh";
    scene.nodes = {0};
    g.model.scenes.push_back(scene);
    g.model.defaultScene = 0;

    const std::string path = (std::filesystem::path(outDir) / "sample_remesh.glb").string();
    const size_t bytes = writeGlb(g.model, path);
    std::printf("%s: %zu triangles, %zu vertices, 0 charts (no TEXCOORD_0), %zu bytes\n", path.c_str(),
                m.idx.size() / 3, m.pos.size(), bytes);
  }
  return 0;
}
