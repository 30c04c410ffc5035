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
#include <atomic>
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

// Symmetric sparse matrix in CSR form.
struct Sparse {
  std::vector<uint32_t> start;
  std::unique_ptr<uint32_t[]> col;
  std::unique_ptr<double[]> val;
};

// A barrier for a fixed team of threads. It spins briefly, then yields: the machine may be
// shared, and a waiting thread must not hold a core another one needs.
class SpinBarrier {
 public:
  explicit SpinBarrier(unsigned count) : count_(count) {}
  void wait() {
    const unsigned generation = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == count_) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_acq_rel);
      return;
    }
    for (int spin = 0; generation_.load(std::memory_order_acquire) == generation; ++spin)
      if (spin > 2000) std::this_thread::yield();
  }

 private:
  const unsigned count_;
  std::atomic<unsigned> arrived_{0}, generation_{0};
};

// Jacobi-preconditioned conjugate gradient on an SPD system, for the u and the v right-hand
// side at once: one pass over the matrix serves both. The rows are split between the threads in
// fixed blocks, and every dot product is the sum of per-block partial sums taken in block order,
// so the result is the same for any thread count. Each component stops on its own (squared
// residual below 1e-24 of its right-hand side's, or a breakdown), as one solve per component
// would.
void solveCG(const Sparse& A, const std::vector<double>& diag, const std::vector<double>* const b[2],
             std::vector<double>* const x[2], unsigned threads) {
  constexpr size_t kBlock = 1024;
  const size_t n = diag.size();
  if (n == 0) return;
  const size_t blocks = (n + kBlock - 1) / kBlock;
  // Small systems on one thread: the barriers would cost more than the rows.
  const unsigned team = n < 4 * kBlock ? 1u : unsigned(std::min<size_t>(std::max(1u, threads), blocks));
  // Written first by the thread owning their rows (fresh memory is expensive when one thread
  // touches it all; see uninitializedArray).
  std::unique_ptr<double[]> r[2], z[2], p[2], q[2];
  for (int c = 0; c < 2; ++c) {
    r[c] = uninitializedArray<double>(n);
    z[c] = uninitializedArray<double>(n);
    p[c] = uninitializedArray<double>(n);
    q[c] = uninitializedArray<double>(n);
  }
  // Per block and component: p.q, r.z, r.r and b.b (separate arrays: one phase's sums are still
  // being read while the next phase's are written).
  std::vector<double> pq(2 * blocks), rz(2 * blocks), rr(2 * blocks), bb(2 * blocks);
  auto total = [&](const std::vector<double>& part, int c) {
    double s = 0;
    for (size_t k = 0; k < blocks; ++k) s += part[2 * k + size_t(c)];
    return s;
  };
  auto rowsOf = [&](size_t block) { return std::make_pair(block * kBlock, std::min(n, (block + 1) * kBlock)); };
  SpinBarrier barrier(team);

  auto run = [&](unsigned self) {
    const size_t firstBlock = blocks * self / team, lastBlock = blocks * (self + 1) / team;
    // r = b - A x, z = r / diag, p = z.
    for (size_t k = firstBlock; k < lastBlock; ++k) {
      const auto [begin, end] = rowsOf(k);
      for (int c = 0; c < 2; ++c) {
        const std::vector<double>& bc = *b[c];
        const std::vector<double>& xc = *x[c];
        double sbb = 0, srz = 0, srr = 0;
        for (size_t i = begin; i < end; ++i) {
          double ax = 0;
          for (uint32_t e = A.start[i]; e < A.start[i + 1]; ++e) ax += A.val[e] * xc[A.col[e]];
          const double ri = bc[i] - ax, zi = ri / diag[i];
          r[c][i] = ri;
          z[c][i] = zi;
          p[c][i] = zi;
          sbb += bc[i] * bc[i];
          srz += ri * zi;
          srr += ri * ri;
        }
        bb[2 * k + size_t(c)] = sbb;
        rz[2 * k + size_t(c)] = srz;
        rr[2 * k + size_t(c)] = srr;
      }
    }
    barrier.wait();
    // Every thread takes the same decisions from the same sums.
    double tolerance[2], rzOld[2], rrNow[2];
    bool running[2];
    for (int c = 0; c < 2; ++c) {
      const double bnorm = total(bb, c);
      tolerance[c] = 1e-24 * (bnorm == 0 ? 1.0 : bnorm);
      rzOld[c] = total(rz, c);
      rrNow[c] = total(rr, c);
      running[c] = true;
    }
    for (int it = 0; it < 500; ++it) {
      bool active[2];
      for (int c = 0; c < 2; ++c) active[c] = running[c] = running[c] && !(rrNow[c] <= tolerance[c]);
      if (!active[0] && !active[1]) break;
      // q = A p (both components in one pass over the matrix), p.q.
      for (size_t k = firstBlock; k < lastBlock; ++k) {
        const auto [begin, end] = rowsOf(k);
        double spq[2] = {0, 0};
        for (size_t i = begin; i < end; ++i) {
          double s0 = 0, s1 = 0;
          for (uint32_t e = A.start[i]; e < A.start[i + 1]; ++e) {
            const double v = A.val[e];
            const uint32_t j = A.col[e];
            s0 += v * p[0][j];
            s1 += v * p[1][j];
          }
          q[0][i] = s0;
          q[1][i] = s1;
          spq[0] += p[0][i] * s0;
          spq[1] += p[1][i] * s1;
        }
        pq[2 * k] = spq[0];
        pq[2 * k + 1] = spq[1];
      }
      barrier.wait();
      double alpha[2] = {0, 0};
      for (int c = 0; c < 2; ++c) {
        if (!active[c]) continue;
        const double d = total(pq, c);
        if (!(d > 0)) active[c] = running[c] = false;  // breakdown: x stays as it is
        else alpha[c] = rzOld[c] / d;
      }
      // x += alpha p, r -= alpha q, z = r / diag; r.z and r.r. (A stopped component's vectors
      // are left alone: its p and q are computed above but never used.)
      for (size_t k = firstBlock; k < lastBlock; ++k) {
        const auto [begin, end] = rowsOf(k);
        for (int c = 0; c < 2; ++c) {
          if (!active[c]) continue;
          std::vector<double>& xc = *x[c];
          double srz = 0, srr = 0;
          for (size_t i = begin; i < end; ++i) {
            xc[i] += alpha[c] * p[c][i];
            r[c][i] -= alpha[c] * q[c][i];
            z[c][i] = r[c][i] / diag[i];
            srz += r[c][i] * z[c][i];
            srr += r[c][i] * r[c][i];
          }
          rz[2 * k + size_t(c)] = srz;
          rr[2 * k + size_t(c)] = srr;
        }
      }
      barrier.wait();
      double beta[2] = {0, 0};
      for (int c = 0; c < 2; ++c) {
        if (!active[c]) continue;
        const double rzNew = total(rz, c);
        beta[c] = rzNew / rzOld[c];
        rzOld[c] = rzNew;
        rrNow[c] = total(rr, c);
      }
      // p = z + beta p.
      for (size_t k = firstBlock; k < lastBlock; ++k) {
        const auto [begin, end] = rowsOf(k);
        for (int c = 0; c < 2; ++c)
          if (active[c])
            for (size_t i = begin; i < end; ++i) p[c][i] = z[c][i] + beta[c] * p[c][i];
      }
      barrier.wait();
    }
  };
  std::vector<std::thread> helpers;
  for (unsigned k = 1; k < team; ++k) helpers.emplace_back(run, k);
  run(0);
  for (std::thread& t : helpers) t.join();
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
    const std::vector<double>* const rhs[2] = {&bu, &bv};
    std::vector<double>* const solution[2] = {&xu, &xv};
    solveCG(A, diagonal, rhs, solution, threadCount(ctx.options.threads));
    for (size_t v = 0; v < nv; ++v)
      if (unknown[v] >= 0 && std::isfinite(xu[unknown[v]]) && std::isfinite(xv[unknown[v]]))
        out.uvs[v] = glm::vec2(float(xu[unknown[v]]), float(xv[unknown[v]]));
  }
}

}  // namespace detail
}  // namespace uvp
