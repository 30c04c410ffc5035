// --align (align.h). A remesh exported in other units, with another up axis or moved converts,
// with no error, into UVs that mean nothing; the placement warning says so. This lays such a
// remesh on its original: the placement is a similarity (unit factors, quarter turns between up
// axes and moves are all similarities), found in steps because ICP alone only finds the nearest
// local fit:
//   1. starting placements at the scale of the two surfaces' second moments, centroid on
//      centroid: the 24 quarter turns and the 4 that put principal axes on principal axes, each
//      scored by the mean distance of a few hundred remesh vertices to the original;
//   2. the best six turned and moved by ICP (each sampled vertex paired with its closest point
//      on the original, pairs beyond three times the median distance left out: geometry the
//      original lacks, a hole the remesher closed; the fit in closed form); then the same
//      starts mirrored (an exporter negating an axis, or swapping two: a left shoe made a right
//      one), the best three of them refined too, a mirror taken only when no turn comes near it;
//   3. the best one's scale fitted as well;
//   4. snapped to the exact quarter turn and unit factor it lands near, when that fits as well.
// The transform found is applied to the remesh as loaded and composed into its placements, so the
// transfer runs on the original and the writer puts the output back where the remesh lay.
#include "align.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "transfer_internal.h"
#include "uvpreserve/surface_index.h"

namespace uvp {
namespace detail {

bool liesOff(double meanDistance, double medianEdge, double diagonal) {
  return meanDistance >= 0.005 * diagonal && (meanDistance >= 0.5 * medianEdge || meanDistance >= 0.02 * diagonal);
}

std::string shortNumber(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*g", digits, std::abs(v) < 1e-12 ? 0.0 : v);
  return text;
}

double medianEdgeLength(const std::vector<const MeshPrimitive*>& primitives) {
  size_t triangles = 0;
  for (const MeshPrimitive* p : primitives) triangles += p->indices.size() / 3;
  if (triangles == 0) return 0.0;
  const size_t stride = std::max<size_t>(1, triangles / 16384);
  std::vector<double> edges;
  size_t seen = 0;
  for (const MeshPrimitive* p : primitives)
    for (size_t t = 0; t + 2 < p->indices.size(); t += 3, ++seen) {
      if (seen % stride != 0) continue;
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = p->indices[t + size_t(k)], b = p->indices[t + size_t((k + 1) % 3)];
        if (a >= p->positions.size() || b >= p->positions.size()) continue;
        const double e = glm::length(glm::dvec3(p->positions[a]) - glm::dvec3(p->positions[b]));
        if (std::isfinite(e)) edges.push_back(e);
      }
    }
  if (edges.empty()) return 0.0;
  std::nth_element(edges.begin(), edges.begin() + long(edges.size() / 2), edges.end());
  return edges[edges.size() / 2];
}

namespace {

// Eigenvalues and eigenvectors of a symmetric N x N matrix by cyclic Jacobi rotations (a[i][j],
// row-major; on return the diagonal holds the eigenvalues, column k of v the k-th eigenvector).
template <int N>
void jacobiEigen(double (&a)[N][N], double (&v)[N][N]) {
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) v[i][j] = i == j ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 64; ++sweep) {
    double off = 0.0, all = 0.0;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) (i == j ? all : off) += a[i][j] * a[i][j];
    if (off <= 1e-30 * (all + off)) return;
    for (int p = 0; p + 1 < N; ++p)
      for (int q = p + 1; q < N; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < N; ++k) {  // columns p and q
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < N; ++k) {  // rows p and q
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < N; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
  }
}

glm::dmat4 similarity(double scale, const glm::dmat3& rotation, const glm::dvec3& translation) {
  glm::dmat4 m(glm::dmat3(rotation * scale));
  m[3] = glm::dvec4(translation, 1.0);
  return m;
}

// A candidate placement and how well it lays the samples on the original.
struct Placement {
  int order = 0;  // its starting rotation's place in the enumeration (identity first)
  double scale = 1.0;
  glm::dmat3 rotation{1.0};  // orthogonal: a rotation, or a mirror (determinant -1)
  glm::dvec3 translation{0.0};
  double meanDistance = 0.0;
};

double meanOf(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;  // in order: the same sum for any thread count
  return values.empty() ? 0.0 : sum / double(values.size());
}

// The pairs ICP fits: each sampled remesh vertex (in its own frame) with its closest point on
// the original under placement p, and their distances at p; returns their mean. (Pairs the other
// way as well, each sampled original vertex with its closest point on the remesh, placed the
// shared pairs' remeshes worse: up to 0.012 of a translation that one way finds within 0.002,
// the original's thin parts pairing with remesh surface that does not cover them.)
double correspondences(const SurfaceIndex& original, const std::vector<glm::dvec3>& samples, const Placement& p,
                       int threads, std::vector<glm::dvec3>& to, std::vector<double>& distance) {
  to.resize(samples.size()), distance.resize(samples.size());
  parallelFor(samples.size(), threads, [&](size_t i) {
    const glm::dvec3 moved = p.scale * (p.rotation * samples[i]) + p.translation;
    const SurfaceHit h = original.closest(moved);
    to[i] = h.valid() ? h.point : moved;
    distance[i] = h.valid() ? std::sqrt(h.distanceSquared) : std::numeric_limits<double>::infinity();
  }, 16);
  return meanOf(distance);
}

// Weight 1 for the pairs within three times the median distance, 0 for the others.
void trimmedWeights(const std::vector<double>& distance, std::vector<double>& weights) {
  std::vector<double> sorted = distance;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  const double keep = 3.0 * sorted[sorted.size() / 2];
  weights.resize(distance.size());
  for (size_t i = 0; i < distance.size(); ++i) weights[i] = distance[i] <= keep ? 1.0 : 0.0;
}

// What ICP fits: the whole similarity, its rotation and translation at the scale it has, or the
// translation alone.
enum class Fit { Similarity, Rigid, ScaleAndTranslation, Translation };

// The mirror ICP keeps fixed in a mirrored placement (x negated): its rotation is then a turn
// after it, which Horn's closed form fits.
const glm::dmat3 kMirrorX(glm::dvec3(-1.0, 0.0, 0.0), glm::dvec3(0.0, 1.0, 0.0), glm::dvec3(0.0, 0.0, 1.0));
bool mirrors(const glm::dmat3& m) { return glm::determinant(m) < 0.0; }

// ICP from p: until the mean distance stops falling (by a millionth), at most 60 rounds, or from
// the fifth round on while it stays above `giveUpAbove` (a start another one already beat by far);
// the placement of the least mean distance measured.
Placement refine(const SurfaceIndex& original, const std::vector<glm::dvec3>& samples, Placement p, int threads, Fit fit,
                 double giveUpAbove = std::numeric_limits<double>::infinity()) {
  std::vector<glm::dvec3> to;
  std::vector<double> distance, weights;
  // A mirrored placement's turn is fitted to the mirrored samples (rotation = turn * kMirrorX).
  const bool mirrored = mirrors(p.rotation);
  std::vector<glm::dvec3> from;
  if (mirrored)
    for (const glm::dvec3& x : samples) from.push_back(kMirrorX * x);
  Placement best;
  best.meanDistance = std::numeric_limits<double>::infinity();
  for (int round = 0; round < 60; ++round) {
    p.meanDistance = correspondences(original, samples, p, threads, to, distance);
    const bool improved = p.meanDistance < best.meanDistance * (1.0 - 1e-6);
    if (p.meanDistance < best.meanDistance) best = p;
    if (!improved || (round >= 4 && best.meanDistance > giveUpAbove)) break;
    trimmedWeights(distance, weights);
    Placement next = p;
    const bool holdScale = fit == Fit::Rigid || fit == Fit::Translation;
    const bool holdRotation = fit == Fit::Translation || fit == Fit::ScaleAndTranslation;
    glm::dmat3 turn = mirrored ? p.rotation * kMirrorX : p.rotation;
    if (!fitSimilarity(mirrored ? from : samples, to, weights, next.scale, turn, next.translation, holdScale,
                       holdRotation) ||
        !(next.scale > 0.0))
      break;
    next.rotation = mirrored ? turn * kMirrorX : turn;
    p = next;
  }
  return best;
}

// The quarter-turn rotation nearest to r (entries rounded), when r is within `degrees` of it; of
// a mirror, the mirrored quarter turn (axes swapped or negated, determinant -1).
bool nearestQuarterTurn(const glm::dmat3& r, double degrees, glm::dmat3& snapped) {
  glm::dmat3 q(0.0);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) q[c][k] = std::round(r[c][k]);
  for (int c = 0; c < 3; ++c)
    if (std::abs(glm::dot(q[c], q[c]) - 1.0) > 0.0) return false;
  if (std::abs(glm::determinant(q) - (mirrors(r) ? -1.0 : 1.0)) > 1e-12) return false;
  const glm::dmat3 rel = glm::transpose(q) * r;
  const double cosine = std::clamp((rel[0][0] + rel[1][1] + rel[2][2] - 1.0) / 2.0, -1.0, 1.0);
  if (std::acos(cosine) * 180.0 / 3.14159265358979323846 > degrees) return false;
  snapped = q;
  return true;
}

// The unit factor nearest to s (a power of ten, or one between millimetres, centimetres, metres,
// inches and feet, or its inverse), when s is within `share` of it.
bool nearestUnitFactor(double s, double share, double& snapped) {
  // (times powers of ten: 2.54 cm and 25.4 mm to the inch, 39.37 inches and 3.281 feet to the
  // metre, 12 inches, 30.48 cm and 304.8 mm to the foot)
  static const double kFactors[] = {1.0, 2.54, 39.37007874015748, 3.280839895013123, 12.0, 3.048};
  double best = 0.0, bestError = share;
  for (int power = -6; power <= 6; ++power)
    for (double f : kFactors)
      for (double candidate : {f * std::pow(10.0, power), std::pow(10.0, power) / f}) {
        const double error = std::abs(std::log(s / candidate));
        if (error < bestError) best = candidate, bestError = error;
      }
  if (best == 0.0) return false;
  snapped = best;
  return true;
}

// "turned 90 degrees about x, scaled by 0.001, moved by (1, 2, 3)", the parts that are not
// identity; `diagonal` sets what counts as no move. A mirror is told as one axis negated, then a
// turn: the axis that leaves the smallest turn (x, y, z on a tie).
std::string describe(double scale, glm::dmat3 r, const glm::dvec3& t, double diagonal) {
  std::vector<std::string> parts;
  // Two axes swapped (a Z-up file read as Y-up without the sign change): told as such.
  int swapped = -1;
  for (int k = 0; k < 3 && mirrors(r); ++k) {
    glm::dmat3 swap(1.0);
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    swap[i][i] = swap[j][j] = 0.0, swap[i][j] = swap[j][i] = 1.0;
    double off = 0.0;
    for (int c = 0; c < 3; ++c) off += glm::dot(r[c] - swap[c], r[c] - swap[c]);
    if (off < 1e-18) swapped = k;
  }
  if (swapped >= 0) {
    const int i = (swapped + 1) % 3, j = (swapped + 2) % 3;
    parts.push_back(std::string(1, "xyz"[std::min(i, j)]) + " and " + "xyz"[std::max(i, j)] + " swapped");
    r = glm::dmat3(1.0);
  } else if (mirrors(r)) {
    int axis = 0;
    glm::dmat3 widestTurn(0.0);
    double widest = -4.0;
    for (int k = 0; k < 3; ++k) {
      glm::dmat3 negated(1.0);
      negated[k][k] = -1.0;
      const glm::dmat3 turn = r * negated;
      const double trace = turn[0][0] + turn[1][1] + turn[2][2];
      if (trace > widest + 1e-9) widest = trace, axis = k, widestTurn = turn;
    }
    r = widestTurn;
    parts.push_back(std::string("mirrored (") + "xyz"[axis] + " negated)");
  }
  const double cosine = std::clamp((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0, -1.0, 1.0);
  const double angle = std::acos(cosine) * 180.0 / 3.14159265358979323846;
  if (angle > 0.01) {
    // Axis from the skew part (glm is column-major: r[c][r]); near a half turn it vanishes, and
    // the axis is the largest column of r + I.
    glm::dvec3 axis(r[1][2] - r[2][1], r[2][0] - r[0][2], r[0][1] - r[1][0]);
    if (glm::length(axis) < 1e-6) {
      glm::dvec3 best(0.0);
      for (int c = 0; c < 3; ++c) {
        glm::dvec3 column = r[c];
        column[c] += 1.0;
        if (glm::length(column) > glm::length(best)) best = column;
      }
      axis = best;
    }
    axis = glm::normalize(axis);
    std::string about = "(" + shortNumber(axis.x) + ", " + shortNumber(axis.y) + ", " + shortNumber(axis.z) + ")";
    for (int k = 0; k < 3; ++k)
      if (std::abs(std::abs(axis[k]) - 1.0) < 1e-4) about = std::string(axis[k] < 0 ? "-" : "") + "xyz"[k];
    parts.push_back("turned " + shortNumber(angle) + " degrees about " + about);
  }
  if (std::abs(scale - 1.0) > 1e-4) parts.push_back("scaled by " + shortNumber(scale));
  if (glm::length(t) > 1e-6 * diagonal)
    parts.push_back("moved by (" + shortNumber(t.x) + ", " + shortNumber(t.y) + ", " + shortNumber(t.z) + ")");
  std::string text;
  const bool mirrorFirst = !parts.empty() && (parts[0].rfind("mirrored", 0) == 0 || swapped >= 0);
  for (size_t i = 0; i < parts.size(); ++i)
    text += (i == 0                    ? ""
             : i == 1 && mirrorFirst   ? ", then "  // "mirrored (x negated), then turned ... and moved ..."
             : i + 1 == parts.size()   ? " and "
                                       : ", ") +
            parts[i];
  return text.empty() ? "left as it was" : text;
}

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Horn (1987): the rotation R maximizing sum w (to - ct) . R (from - cf), from S[a][b] = sum w
// (from - cf)_a (to - ct)_b; NaN when it is not determined.
glm::dmat3 hornRotation(const double (&S)[3][3]) {
  const double sxx = S[0][0], sxy = S[0][1], sxz = S[0][2], syx = S[1][0], syy = S[1][1], syz = S[1][2], szx = S[2][0],
               szy = S[2][1], szz = S[2][2];
  // The unit quaternion of R is the eigenvector of the largest eigenvalue of N.
  double N[4][4] = {{sxx + syy + szz, syz - szy, szx - sxz, sxy - syx},
                    {syz - szy, sxx - syy - szz, sxy + syx, szx + sxz},
                    {szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy},
                    {sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz}};
  double V[4][4];
  jacobiEigen<4>(N, V);
  int top = 0;
  for (int k = 1; k < 4; ++k)
    if (N[k][k] > N[top][top]) top = k;
  // Distinct top eigenvalues are what determines the rotation: a sample along one line leaves
  // the turn about it free (the two largest then tie).
  double second = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k)
    if (k != top) second = std::max(second, N[k][k]);
  const double magnitude = std::abs(N[0][0]) + std::abs(N[1][1]) + std::abs(N[2][2]) + std::abs(N[3][3]);
  if (!(N[top][top] - second > 1e-12 * magnitude)) return glm::dmat3(std::numeric_limits<double>::quiet_NaN());
  const glm::dquat q = glm::normalize(glm::dquat(V[0][top], V[1][top], V[2][top], V[3][top]));
  return glm::mat3_cast(q);
}

}  // namespace

bool fitSimilarity(const std::vector<glm::dvec3>& from, const std::vector<glm::dvec3>& to,
                   const std::vector<double>& weights, double& scale, glm::dmat3& rotation, glm::dvec3& translation,
                   bool fixedScale, bool fixedRotation) {
  const size_t n = std::min({from.size(), to.size(), weights.size()});
  double total = 0.0;
  glm::dvec3 cf(0.0), ct(0.0);
  for (size_t i = 0; i < n; ++i) {
    total += weights[i];
    cf += weights[i] * from[i];
    ct += weights[i] * to[i];
  }
  if (!(total > 0.0)) return false;
  cf /= total;
  ct /= total;
  // S[a][b] = sum w (from - cf)_a (to - ct)_b (the rotation's), and the spread of `from`.
  double S[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, spread = 0.0;
  for (size_t i = 0; i < n; ++i) {
    if (weights[i] == 0.0) continue;
    const glm::dvec3 a = from[i] - cf, b = to[i] - ct;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) S[r][c] += weights[i] * a[r] * b[c];
    spread += weights[i] * glm::dot(a, a);
  }
  if (!fixedRotation) {
    if (!(spread > 0.0)) return false;
    const glm::dmat3 fitted = hornRotation(S);
    if (std::isnan(fitted[0][0])) return false;
    rotation = fitted;
  }
  double along = 0.0;
  for (size_t i = 0; i < n; ++i)
    if (weights[i] != 0.0) along += weights[i] * glm::dot(to[i] - ct, rotation * (from[i] - cf));
  if (!fixedScale) {
    if (!(spread > 0.0) || !(along > 0.0)) return false;
    scale = along / spread;
  }
  translation = ct - scale * (rotation * cf);
  return std::isfinite(scale) && finite(translation);
}

namespace {
// A scene's triangles in one soup (for one index over all its primitives), its bounds, and a
// spread sample of at most `most` of its vertices, in double.
struct Soup {
  std::vector<const MeshPrimitive*> primitives;  // those with triangles
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  glm::dvec3 lo{std::numeric_limits<double>::infinity()}, hi{-std::numeric_limits<double>::infinity()};
  std::vector<glm::dvec3> samples;
  Soup(const LoadedScene& scene, size_t most) {
    size_t vertexCount = 0;
    for (const MeshPrimitive& p : scene.primitives)
      if (!p.indices.empty()) primitives.push_back(&p), vertexCount += p.positions.size();
    const size_t stride = std::max<size_t>(1, vertexCount / most);
    size_t seen = 0;
    for (const MeshPrimitive* p : primitives) {
      const uint32_t base = uint32_t(positions.size());
      for (const glm::vec3& v : p->positions) {
        positions.push_back(v);
        const glm::dvec3 d(v);
        if (!finite(d)) continue;
        lo = glm::min(lo, d), hi = glm::max(hi, d);
        if (seen++ % stride == 0) samples.push_back(d);
      }
      for (uint32_t i : p->indices) indices.push_back(base + i);  // (the reader checked them)
    }
    measure();
  }
  double diagonal() const { return samples.empty() ? 0.0 : glm::length(hi - lo); }

  // The surface's area, centroid and second moment about it (integrals over the triangles, so
  // the same for any triangulation of one surface, and turning with it: a remesh and its
  // original agree on them up to the remesher's deviations, whatever their vertex densities).
  double area = 0.0;
  glm::dvec3 centroid{0.0};
  glm::dmat3 moment{0.0};
  void measure() {
    const size_t n = indices.size() / 3;
    std::vector<double> areas(n, 0.0);
    glm::dvec3 weighted(0.0);
    for (size_t t = 0; t < n; ++t) {
      const glm::dvec3 a(positions[indices[3 * t]]), b(positions[indices[3 * t + 1]]), c(positions[indices[3 * t + 2]]);
      const double A = 0.5 * glm::length(glm::cross(b - a, c - a));
      if (!std::isfinite(A) || !finite(a) || !finite(b) || !finite(c)) continue;
      areas[t] = A;
      area += A;
      weighted += A * (a + b + c) / 3.0;
    }
    if (!(area > 0.0)) return;
    centroid = weighted / area;
    // Of a triangle (corners a, b, c about the centroid): A / 12 (a a' + b b' + c c' + s s'), s = a + b + c.
    for (size_t t = 0; t < n; ++t) {
      if (areas[t] == 0.0) continue;
      const glm::dvec3 a = glm::dvec3(positions[indices[3 * t]]) - centroid, b = glm::dvec3(positions[indices[3 * t + 1]]) - centroid,
                       c = glm::dvec3(positions[indices[3 * t + 2]]) - centroid, sum = a + b + c;
      moment += (areas[t] / 12.0) * (glm::outerProduct(a, a) + glm::outerProduct(b, b) + glm::outerProduct(c, c) +
                                     glm::outerProduct(sum, sum));
    }
  }
  // The root mean square distance of the surface from its centroid.
  double radius() const { return area > 0.0 ? std::sqrt((moment[0][0] + moment[1][1] + moment[2][2]) / area) : 0.0; }
  // The principal axes (columns, by falling moment).
  glm::dmat3 axes() const {
    double a[3][3], v[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) a[i][j] = moment[j][i];
    jacobiEigen<3>(a, v);
    int order[3] = {0, 1, 2};
    std::sort(order, order + 3, [&](int x, int y) { return a[x][x] > a[y][y]; });
    glm::dmat3 e;
    for (int k = 0; k < 3; ++k) e[k] = glm::dvec3(v[0][order[k]], v[1][order[k]], v[2][order[k]]);
    if (glm::determinant(e) < 0) e[2] = -e[2];
    return e;
  }
};
}  // namespace

RemeshAlignment findAlignment(const LoadedScene& original, const LoadedScene& remesh, int threads) {
  RemeshAlignment result;
  constexpr size_t kSamples = 2048;
  const Soup o(original, kSamples), r(remesh, kSamples);
  const double diagonal = o.diagonal(), remeshDiagonal = r.diagonal();
  if (r.samples.size() < 3 || o.indices.empty() || r.indices.empty() || !(diagonal > 0.0) || !(remeshDiagonal > 0.0) ||
      !std::isfinite(diagonal) || !std::isfinite(remeshDiagonal))
    return result;
  const SurfaceIndex index(o.positions, o.indices, threads);
  const std::vector<glm::dvec3>& samples = r.samples;
  const double medianEdge = medianEdgeLength(r.primitives);

  std::vector<glm::dvec3> closest;
  std::vector<double> distance;
  result.meanDistanceBefore = result.meanDistanceAfter = correspondences(index, samples, Placement{}, threads, closest, distance);
  result.medianEdge = medianEdge;
  // It lies on the original, by the placement warning's test; a coarse remesh (edges a few
  // percent of the size) moved by less than half its edge passes that test, but lies 0.5% of the
  // diagonal or more from it on average (the shared pairs' remeshes, in place, at most 0.35%):
  // searched too, and placed only where that lays it at half the distance or less.
  result.liesOffAsGiven = liesOff(result.meanDistanceBefore, medianEdge, diagonal);
  if (!result.liesOffAsGiven && !(result.meanDistanceBefore >= 0.005 * diagonal)) return result;
  result.searched = true;

  // 1. Starting placements at the scale of the surfaces' moments (the ratio of their radii about
  // their centroids), centroid on centroid: the 24 rotations by quarter turns (axis j to +-axis
  // perm[j], determinant +1; identity first), then the four that put the remesh's principal
  // axes on the original's (any turn, where the axes are distinct).
  result.description = "none: a surface without area, or no distance that is a number";
  if (!(o.radius() > 0.0) || !(r.radius() > 0.0)) return result;
  const double momentScale = o.radius() / r.radius();
  // (The mirrored ones, each of these after a mirror, are a second list, searched after it.)
  std::vector<Placement> starts, mirroredStarts;
  auto start = [&](const glm::dmat3& rotation) {
    std::vector<Placement>& list = mirrors(rotation) ? mirroredStarts : starts;
    Placement p;
    p.order = int(list.size());
    p.rotation = rotation;
    p.scale = momentScale;
    p.translation = o.centroid - p.scale * (rotation * r.centroid);
    list.push_back(p);
  };
  const int permutations[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& perm : permutations)
    for (int signs = 0; signs < 8; ++signs) {
      glm::dmat3 turn(0.0);
      for (int j = 0; j < 3; ++j) turn[j][perm[j]] = (signs >> j) & 1 ? -1.0 : 1.0;
      start(turn);
    }
  const glm::dmat3 originalAxes = o.axes(), remeshAxes = r.axes();
  for (int signs = 0; signs < 8; ++signs) {  // (the four turns, then the four mirrors)
    glm::dmat3 flip(1.0);
    flip[0][0] = signs & 1 ? -1.0 : 1.0;
    flip[1][1] = signs & 2 ? -1.0 : 1.0;
    flip[2][2] = flip[0][0] * flip[1][1] * (signs & 4 ? -1.0 : 1.0);
    start(originalAxes * flip * glm::transpose(remeshAxes));
  }
  std::vector<glm::dvec3> coarse;
  for (size_t i = 0; i < samples.size(); i += 8) coarse.push_back(samples[i]);
  for (std::vector<Placement>* list : {&starts, &mirroredStarts}) {
    for (Placement& p : *list) p.meanDistance = correspondences(index, coarse, p, threads, closest, distance);
    std::stable_sort(list->begin(), list->end(),
                     [](const Placement& a, const Placement& b) { return a.meanDistance < b.meanDistance; });
  }
  // 2. The best six turned and moved by ICP at that scale (ICP fitting the scale as well, on
  // one-way pairs, can shrink the remesh onto a patch of the original: every distance small),
  // then the best three mirrored ones.
  std::vector<Placement> refined;
  double best = std::numeric_limits<double>::infinity();
  const size_t turns = std::min<size_t>(6, starts.size()), mirrorings = std::min<size_t>(3, mirroredStarts.size());
  for (size_t k = 0; k < turns + mirrorings; ++k) {
    // (One still 4 times farther than the best so far after a few rounds is no contender: ICP's
    // mean falls slowly, but it does not fall that far.)
    const Placement& from = k < turns ? starts[k] : mirroredStarts[k - turns];
    refined.push_back(refine(index, samples, from, threads, Fit::Rigid, 4.0 * best));
    best = std::min(best, refined.back().meanDistance);
  }
  if (!std::isfinite(best)) return result;
  // A mirror is taken only when it lays the remesh on the original clearly closer, by a tenth,
  // than any turn: a shape symmetric under one (a car's or a face's halves) lies on its original
  // turned about as well as mirrored whichever it is, and then the turn gives the output the
  // original's own look (its lettering reading as on the original) at the cost of the halves'
  // differences; a remesh not mirrored never fitted a mirror closer on the shared pairs (turned
  // three ways, the best mirror at 1.000-54 times the best turn's distance; mirrored three
  // ways, 0.02-0.11 of it on the asymmetric ones, 0.61-1.00 on the symmetric ones).
  double bestTurn = std::numeric_limits<double>::infinity(), bestMirror = bestTurn;
  for (const Placement& p : refined) {
    double& bestOfItsKind = mirrors(p.rotation) ? bestMirror : bestTurn;
    bestOfItsKind = std::min(bestOfItsKind, p.meanDistance);
  }
  const bool mirror = bestMirror < 0.9 * bestTurn;
  // About as good: within 1.5 times the best (a wrong quarter turn of an asymmetric shape stays
  // several times farther). Among those, the smallest turn (largest trace; of a mirror, of the
  // turn after negating x), then the first.
  const double band = 1.5 * (mirror ? bestMirror : bestTurn) + 1e-9 * diagonal;
  const Placement* chosen = nullptr;
  auto turnTrace = [](const glm::dmat3& m) {
    const glm::dmat3 turn = mirrors(m) ? m * kMirrorX : m;
    return turn[0][0] + turn[1][1] + turn[2][2];
  };
  for (const Placement& p : refined) {
    if (p.meanDistance > band || mirrors(p.rotation) != mirror) continue;
    const double tp = turnTrace(p.rotation), tc = chosen ? turnTrace(chosen->rotation) : 0.0;
    if (!chosen || tp > tc + 1e-9 || (std::abs(tp - tc) <= 1e-9 && p.order < chosen->order)) chosen = &p;
  }
  std::vector<glm::dmat3> distinct;
  for (const Placement& p : refined) {
    if (p.meanDistance > band || mirrors(p.rotation) != mirror) continue;
    bool known = false;
    for (const glm::dmat3& m : distinct) {
      double d = 0.0;
      for (int c = 0; c < 3; ++c) d += glm::dot(m[c] - p.rotation[c], m[c] - p.rotation[c]);
      known = known || d < 0.04;  // (0.2 in the Frobenius norm: about 8 degrees)
    }
    if (!known) distinct.push_back(p.rotation);
  }
  result.equallyGoodPlacements = int(distinct.size());
  // 3. The scale, fitted from there (kept only within 10% of the moments': their ratio is off by
  // up to 4% on the shared pairs, where a remesh closes or drops parts of the original).
  Placement free = refine(index, samples, *chosen, threads, Fit::Similarity);
  if (!(std::abs(std::log(free.scale / momentScale)) <= std::log(1.1)) || !(free.meanDistance < chosen->meanDistance))
    free = *chosen;
  // 4. Real misplacements are unit factors and quarter turns, and the fit lands near them (within
  // a fraction of a percent and of a degree on the shared pairs: the remesher's deviations from
  // the original); the exact ones, the rest refitted, serve the transfer better when they lay
  // the remesh on the original as well (within 5%).
  Placement snapped = free;
  const bool turned = nearestQuarterTurn(free.rotation, 1.0, snapped.rotation);
  const bool unit = nearestUnitFactor(free.scale, 0.02, snapped.scale);
  chosen = &free;
  if (turned || unit) {
    // Started where it keeps the samples' centre where the fit put it (the fit's translation
    // goes with its own scale and turn: far from the snapped ones' when the remesh lies far from
    // its own origin).
    glm::dvec3 centre(0.0);
    for (const glm::dvec3& x : samples) centre += x;
    centre /= double(samples.size());
    snapped.translation = free.scale * (free.rotation * centre) + free.translation - snapped.scale * (snapped.rotation * centre);
    snapped = refine(index, samples, snapped, threads,
                     turned && unit ? Fit::Translation : turned ? Fit::ScaleAndTranslation : Fit::Rigid);
    const bool scaleKept = std::abs(std::log(snapped.scale / momentScale)) <= std::log(1.1);  // (as in 3.)
    // (A remesh that is its original, moved, fits both to the floats' rounding, a millionth of
    // the size, where 5% of the free fit's distance is noise.)
    if (scaleKept && snapped.meanDistance <= std::max(1.05 * free.meanDistance, 1e-6 * diagonal)) chosen = &snapped;
  }
  result.scale = chosen->scale;
  result.rotation = chosen->rotation;
  result.mirrored = mirrors(chosen->rotation);
  result.translation = chosen->translation;
  result.meanDistanceAfter = chosen->meanDistance;
  result.medianEdge = chosen->scale * medianEdge;
  result.description = describe(chosen->scale, chosen->rotation, chosen->translation, diagonal);
  result.applied = !liesOff(result.meanDistanceAfter, result.medianEdge, diagonal) &&
                   (result.liesOffAsGiven || result.meanDistanceAfter <= 0.5 * result.meanDistanceBefore);
  if (result.applied) result.originalFromRemesh = similarity(chosen->scale, chosen->rotation, chosen->translation);
  return result;
}

void applyAlignment(const glm::dmat4& originalFromRemesh, LoadedScene& remesh) {
  const glm::dmat3 linear(originalFromRemesh);
  // A similarity, scale times an orthogonal matrix: normals and tangents turn with the latter
  // (the linear part over its scale; also of a mirror, whose determinant is negative).
  const double det = glm::determinant(linear), scale = std::cbrt(std::abs(det));
  const glm::dmat3 orthogonal = linear / scale;
  const bool mirrored = det < 0.0;
  auto direction = [&](const glm::vec3& v) {
    const glm::dvec3 d = orthogonal * glm::dvec3(v);
    const double len = glm::length(d);
    return len > 0.0 && std::isfinite(len) ? glm::vec3(d / len) : v;
  };
  for (MeshPrimitive& p : remesh.primitives) {
    for (glm::vec3& v : p.positions) v = glm::vec3(originalFromRemesh * glm::dvec4(glm::dvec3(v), 1.0));
    for (glm::vec3& n : p.normals) n = direction(n);
    // (a mirror flips the handedness of the tangent frame: w keeps the bitangent's direction, as
    // the reader does under a mirroring node)
    for (glm::vec4& t : p.tangents) t = glm::vec4(direction(glm::vec3(t)), mirrored ? -t.w : t.w);
    for (auto& target : p.morphPositions)
      for (glm::vec3& d : target) d = glm::vec3(linear * glm::dvec3(d));
    // Normal displacements take the inverse transpose, orthogonal / scale, as the reader's do (the
    // writer takes them back through the transpose of the placement's linear part).
    for (auto& target : p.morphNormals)
      for (glm::vec3& d : target) d = glm::vec3(orthogonal * glm::dvec3(d) / scale);
    // The reader keeps triangles counter-clockwise in world space (a mirroring node's swapped);
    // a mirror turns them, so they are swapped (back) too, and the writer, seeing the placement
    // mirror, swaps them back into the file's order.
    if (mirrored) {
      for (size_t t = 0; t + 2 < p.indices.size(); t += 3) std::swap(p.indices[t + 1], p.indices[t + 2]);
      p.windingFlipped = !p.windingFlipped;
    }
    p.worldFromLocal = originalFromRemesh * p.worldFromLocal;
  }
  for (SkinInfo& skin : remesh.skins) skin.worldFromBind = originalFromRemesh * skin.worldFromBind;
}

}  // namespace detail
}  // namespace uvp
