// --fit l2: least-squares corner UVs. Taking each corner's UV at its own closest point is exact
// only where the remesh lies on the original; where it floats off the surface or its triangles
// are large, linear interpolation of the corner UVs drifts from the texture underneath. We choose
// the corner UVs that minimise the squared UV error at sample points inside every output
// triangle against the original's UV at their closest points (restricted to the triangle's own
// region, so no sample pulls across a seam). Each vertex's own closest-point UV enters as one
// more sample, which keeps the system well posed; vertices lying on the original stay fixed.
// Vertices are already split per region, so the system decouples per region; one conjugate
// gradient solve over all of them is the same thing.
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

// Interior and edge sample points (barycentric) with their weights.
struct Sample { glm::dvec3 b; double w; };
const Sample kSamples[] = {
    {{1.0 / 3, 1.0 / 3, 1.0 / 3}, 1.0}, {{0.6, 0.2, 0.2}, 1.0}, {{0.2, 0.6, 0.2}, 1.0},
    {{0.2, 0.2, 0.6}, 1.0},             {{0.5, 0.5, 0.0}, 0.5}, {{0.0, 0.5, 0.5}, 0.5},
    {{0.5, 0.0, 0.5}, 0.5},
};
constexpr int kSampleCount = sizeof(kSamples) / sizeof(kSamples[0]);

// Symmetric sparse matrix in CSR form built from (row, col, value) contributions.
struct Sparse {
  std::vector<uint32_t> start;
  std::unique_ptr<uint32_t[]> col;
  std::unique_ptr<double[]> val;
  void multiply(const std::vector<double>& x, std::vector<double>& y) const {
    y.assign(x.size(), 0.0);
    for (size_t r = 0; r + 1 < start.size(); ++r) {
      double s = 0;
      for (uint32_t k = start[r]; k < start[r + 1]; ++k) s += val[k] * x[col[k]];
      y[r] = s;
    }
  }
};

// Jacobi-preconditioned conjugate gradient on an SPD system.
void solveCG(const Sparse& A, const std::vector<double>& diag, const std::vector<double>& b,
             std::vector<double>& x) {
  const size_t n = b.size();
  std::vector<double> r(n), z(n), p(n), q(n);
  A.multiply(x, q);
  double bnorm = 0;
  for (size_t i = 0; i < n; ++i) { r[i] = b[i] - q[i]; bnorm += b[i] * b[i]; }
  if (bnorm == 0) bnorm = 1;
  for (size_t i = 0; i < n; ++i) z[i] = r[i] / diag[i];
  p = z;
  double rz = 0;
  for (size_t i = 0; i < n; ++i) rz += r[i] * z[i];
  for (int it = 0; it < 500; ++it) {
    double rr = 0;
    for (size_t i = 0; i < n; ++i) rr += r[i] * r[i];
    if (rr <= 1e-24 * bnorm) break;
    A.multiply(p, q);
    double pq = 0;
    for (size_t i = 0; i < n; ++i) pq += p[i] * q[i];
    if (!(pq > 0)) break;
    double alpha = rz / pq;
    for (size_t i = 0; i < n; ++i) { x[i] += alpha * p[i]; r[i] -= alpha * q[i]; }
    for (size_t i = 0; i < n; ++i) z[i] = r[i] / diag[i];
    double rzNew = 0;
    for (size_t i = 0; i < n; ++i) rzNew += r[i] * z[i];
    double beta = rzNew / rz;
    rz = rzNew;
    for (size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
  }
}

}  // namespace

void fitLeastSquares(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion,
                     TransferResult& out) {
  const size_t nv = out.positions.size(), nt = out.indices.size() / 3;
  if (nv == 0 || nt == 0) return;
  const auto& regionOf = ctx.regions.ofTriangle;
  const double diag = glm::length(ctx.index.boundsMax() - ctx.index.boundsMin());
  const double exactDistance = 1e-6 * diag;
  auto texels = [&](size_t t) {
    int g = out.group.empty() ? 0 : out.group[t];
    const auto& sizes = ctx.options.groupTextureSize;
    return (g >= 0 && size_t(g) < sizes.size()) ? sizes[size_t(g)] : glm::dvec2(1024.0);
  };

  // Targets at every sample, computed in parallel (each independent). Stored as float UVs (the
  // original's UVs are float: at 4096 texels the rounding is 1e-4 texel), NaN where a sample has
  // none: 8 bytes a sample instead of 17, and this is the largest array of the transfer.
  const auto target = uninitializedArray<glm::vec2>(nt * kSampleCount);
  parallelFor(nt, ctx.options.threads, [&](size_t t) {
    std::fill(&target[t * kSampleCount], &target[t * kSampleCount] + kSampleCount,
              glm::vec2(std::numeric_limits<float>::quiet_NaN()));
    const uint32_t* v = &out.indices[3 * t];
    glm::dvec3 P[3] = {glm::dvec3(out.positions[v[0]]), glm::dvec3(out.positions[v[1]]),
                       glm::dvec3(out.positions[v[2]])};
    glm::dvec3 n = triangleNormal(P[0], P[1], P[2]);
    const uint32_t region = triangleRegion[t];
    if (region == UINT32_MAX) return;
    for (int s = 0; s < kSampleCount; ++s) {
      glm::dvec3 p = P[0] * kSamples[s].b.x + P[1] * kSamples[s].b.y + P[2] * kSamples[s].b.z;
      Match m = ctx.matcher.match(p, n);
      if (!m.valid()) continue;
      if (regionOf[m.triangle] != region)
        m = ctx.matcher.matchIf(p, [&](uint32_t tri) { return regionOf[tri] == region; });
      if (!m.valid()) continue;
      target[t * kSampleCount + s] = glm::vec2(interpolateUV(ctx.source, m.triangle, m.barycentric));
    }
  });

  // Unknowns: vertices not lying on the original. Exact ones are constants.
  std::vector<int64_t> unknown(nv, -1);
  size_t nu = 0;
  for (size_t v = 0; v < nv; ++v) {
    bool exact = out.matchDistance[v] >= 0 && out.matchDistance[v] <= exactDistance;
    if (!exact) unknown[v] = int64_t(nu++);
  }
  if (nu == 0) return;
  const std::vector<glm::vec2> pointUVs = out.uvs;

  // The normal equations' sparsity does not change between reweightings, so it is built once:
  // row r couples unknown r with every unknown it shares a triangle with. `incidence` lists, per
  // row, the (triangle, corner) pairs that contribute to it, in triangle order (deterministic).
  std::vector<uint32_t> incidenceStart(nu + 1, 0), incidence;
  for (size_t t = 0; t < nt; ++t)
    for (int i = 0; i < 3; ++i)
      if (int64_t u = unknown[out.indices[3 * t + size_t(i)]]; u >= 0) ++incidenceStart[size_t(u) + 1];
  for (size_t r = 0; r < nu; ++r) incidenceStart[r + 1] += incidenceStart[r];
  incidence.resize(incidenceStart[nu]);
  {
    std::vector<uint32_t> fill(incidenceStart.begin(), incidenceStart.end() - 1);
    for (size_t t = 0; t < nt; ++t)
      for (int i = 0; i < 3; ++i)
        if (int64_t u = unknown[out.indices[3 * t + size_t(i)]]; u >= 0) incidence[fill[size_t(u)]++] = uint32_t(3 * t + size_t(i));
  }
  Sparse A;
  A.start.assign(nu + 1, 0);
  std::vector<uint32_t> diagonalSlot(nu);
  // Row r's columns, ascending: r and every unknown it shares a triangle with. Counted, then
  // written, both in parallel (each row on its own).
  auto rowColumns = [&](size_t r, std::vector<uint32_t>& cols) {
    cols.assign(1, uint32_t(r));
    for (uint32_t k = incidenceStart[r]; k < incidenceStart[r + 1]; ++k) {
      const size_t t = incidence[k] / 3;
      for (int j = 0; j < 3; ++j)
        if (int64_t u = unknown[out.indices[3 * t + size_t(j)]]; u >= 0) cols.push_back(uint32_t(u));
    }
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
  };
  parallelFor(nu, ctx.options.threads, [&](size_t r) {
    thread_local std::vector<uint32_t> cols;
    rowColumns(r, cols);
    A.start[r + 1] = uint32_t(cols.size());
  });
  for (size_t r = 0; r < nu; ++r) A.start[r + 1] += A.start[r];
  A.col = uninitializedArray<uint32_t>(A.start[nu]);
  A.val = uninitializedArray<double>(A.start[nu]);  // each row is zeroed before it is summed
  parallelFor(nu, ctx.options.threads, [&](size_t r) {
    thread_local std::vector<uint32_t> cols;
    rowColumns(r, cols);
    std::copy(cols.begin(), cols.end(), &A.col[A.start[r]]);
    diagonalSlot[r] = A.start[r] + uint32_t(std::lower_bound(cols.begin(), cols.end(), uint32_t(r)) - cols.begin());
  });
  auto slotOf = [&](size_t row, uint32_t column) {
    const uint32_t* first = &A.col[0] + A.start[row];
    const uint32_t* last = &A.col[0] + A.start[row + 1];
    return uint32_t(std::lower_bound(first, last, column) - &A.col[0]);
  };

  // Iteratively reweighted least squares. Plain least squares lets a few samples whose closest
  // point jumps to another part of the surface (a thin feature's far side) drag whole patches
  // off; Huber weights with a 1-texel knee keep the fit on the bulk of the samples, and samples
  // tens of texels off (another sheet, not a drift) are dropped.
  // Per reweighting, row by row in parallel: each (triangle, corner) incident to the row adds its
  // samples' normal-equation terms. A triangle is visited once per unknown corner (its residuals
  // recomputed each time) rather than storing a 3x3 block per triangle between two passes: the
  // blocks were the largest allocation of the whole run, and memory traffic scales worse over
  // threads than arithmetic. The sums are taken in the same order either way.
  std::vector<uint32_t> rowVertex(nu);
  for (size_t v = 0; v < nv; ++v)
    if (unknown[v] >= 0) rowVertex[size_t(unknown[v])] = uint32_t(v);
  std::vector<double> bu(nu), bv(nu), diagonal(nu);
  for (int iteration = 0; iteration < 4; ++iteration) {
    parallelFor(nu, ctx.options.threads, [&](size_t r) {
      std::fill(&A.val[0] + A.start[r], &A.val[0] + A.start[r + 1], 0.0);
      glm::dvec2 rowRhs(0.0);
      for (uint32_t c = incidenceStart[r]; c < incidenceStart[r + 1]; ++c) {
        const size_t t = incidence[c] / 3, i = incidence[c] % 3;
        const glm::dvec2 scale = texels(t);
        const uint32_t* v = &out.indices[3 * t];
        double m[3] = {0.0, 0.0, 0.0};
        glm::dvec2 cornerRhs(0.0);
        for (int s = 0; s < kSampleCount; ++s) {
          const size_t k = t * kSampleCount + s;
          if (std::isnan(target[k].x)) continue;  // no target
          const glm::dvec3& b = kSamples[s].b;
          const double w[3] = {b.x, b.y, b.z};
          // Residual of the current UVs, in texels, sets this sample's weight.
          const glm::dvec2 uv = glm::dvec2(out.uvs[v[0]]) * w[0] + glm::dvec2(out.uvs[v[1]]) * w[1] + glm::dvec2(out.uvs[v[2]]) * w[2];
          const glm::dvec2 goal(target[k]);
          const double residual = glm::length((uv - goal) * scale);
          const double sampleWeight = residual > 32.0 ? 0.0 : (residual <= 1.0 ? 1.0 : 1.0 / residual);
          if (sampleWeight == 0.0) continue;
          const double weight = kSamples[s].w * sampleWeight;
          glm::dvec2 rhs = goal;
          for (int a = 0; a < 3; ++a)
            if (unknown[v[a]] < 0) rhs -= w[a] * glm::dvec2(out.uvs[v[a]]);
          cornerRhs += weight * w[i] * rhs;
          for (int j = 0; j < 3; ++j)
            if (unknown[v[j]] >= 0) m[j] += weight * w[i] * w[j];
        }
        rowRhs += cornerRhs;
        for (int j = 0; j < 3; ++j)
          if (int64_t u = unknown[v[j]]; u >= 0) A.val[slotOf(r, uint32_t(u))] += m[j];
      }
      // The vertex's own closest-point UV enters as one more (light) sample: it keeps the
      // system well posed where a vertex has no usable samples.
      const uint32_t vertex = rowVertex[r];
      A.val[diagonalSlot[r]] += 0.25;
      bu[r] = rowRhs.x + 0.25 * double(pointUVs[vertex].x);
      bv[r] = rowRhs.y + 0.25 * double(pointUVs[vertex].y);
      diagonal[r] = A.val[diagonalSlot[r]];
    });
    std::vector<double> xu(nu), xv(nu);
    for (size_t v = 0; v < nv; ++v)
      if (unknown[v] >= 0) { xu[unknown[v]] = out.uvs[v].x; xv[unknown[v]] = out.uvs[v].y; }
    // The two solves share the matrix and are independent: one thread each. Each solve is serial
    // code, so the result does not depend on the thread count.
    if (threadCount(ctx.options.threads) <= 1 || nu < 2048) {
      solveCG(A, diagonal, bu, xu);
      solveCG(A, diagonal, bv, xv);
    } else {
      std::thread second([&] { solveCG(A, diagonal, bv, xv); });
      solveCG(A, diagonal, bu, xu);
      second.join();
    }
    for (size_t v = 0; v < nv; ++v)
      if (unknown[v] >= 0 && std::isfinite(xu[unknown[v]]) && std::isfinite(xv[unknown[v]]))
        out.uvs[v] = glm::vec2(float(xu[unknown[v]]), float(xv[unknown[v]]));
  }
}

}  // namespace detail
}  // namespace uvp
