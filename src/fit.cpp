// --fit l2: least-squares corner UVs. Taking each corner's UV at its own closest point is exact
// only where the remesh lies on the original; where it floats off the surface or its triangles
// are large, linear interpolation of the corner UVs drifts from the texture underneath. We choose
// the corner UVs that minimise the squared UV error at sample points inside every output
// triangle against the original's UV at their closest points (restricted to the triangle's own
// region, so no sample pulls across a seam). Each vertex's own closest-point UV enters as one
// more, lightly weighted sample (kOwnUVWeight), which keeps the system well posed; vertices
// lying on the original stay fixed.
// Vertices are already split per region, so the system falls apart into independent connected
// components, each built and solved on its own (side by side on the threads).
#include <algorithm>
#include <cmath>
#include <limits>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

// The sample points are kTriangleSamples (shared with refinement); the interior ones weigh 1,
// the edge midpoints (each shared by two triangles) 0.5.
constexpr int kSampleCount = kTriangleSampleCount;
const double kSampleWeight[kSampleCount] = {1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5};
// The weight of each vertex's own closest-point UV, the one more sample that keeps the system
// well posed where a vertex's triangles give it no weight. Off the surface that UV is not what
// the triangles around the vertex need (their samples are), so it should only break ties: at
// 0.25 it pulled floating vertices off their triangles' best fit, and on the shared cases 0.03
// gives 0.04-0.43 points fewer samples over 1 texel on all 15 (0.01 and 0.05 about the same,
// 0.1 and up worse), with the same p99 or lower and the same solve time.
constexpr double kOwnUVWeight = 0.03;

// One connected component of the normal equations, in its own numbering: row i is the
// component's i-th unknown, and its columns are all in the component. Symmetric, CSR.
struct ComponentSystem {
  std::vector<uint32_t> start, col, diagonalSlot;
  std::vector<double> val, diag, b[2], x[2];
  std::vector<double> work;  // the solver's vectors, 6 per row
};

// Jacobi-preconditioned conjugate gradient for the u and the v right-hand side at once (one
// pass over the matrix serves both); each stops on its own (squared residual below 1e-18 of its
// right-hand side's, or a breakdown). A residual of 1e-9 of the right-hand side leaves the UVs
// within float rounding of the exact solution (the output's UVs are floats): on the shared
// cases the tighter 1e-24 moved no UV by more than 5e-4 texel at 4096 (a float step or two),
// for 5% more instructions in the whole transfer (mrfixit_vox10000). Serial: the components
// are independent and are solved side by side, each on one thread, so the result does not
// depend on the thread count. (One solve over all rows split between threads, with barriers,
// scaled 1.0-1.2x on two cores here: it shares every vector between the threads each
// iteration.)
void solveComponent(ComponentSystem& A) {
  const size_t m = A.diag.size();
  // z = r / diag lives in q's storage: q = A p is read only by the update of r, and z is written
  // there right after, row by row (a quarter less memory for the largest arrays of the fit).
  A.work.resize(6 * m);
  double* const work = A.work.data();
  double* r[2] = {work, work + m};
  double* p[2] = {work + 2 * m, work + 3 * m};
  double* q[2] = {work + 4 * m, work + 5 * m};
  double* const* z = q;
  double tolerance[2], rzOld[2], rrNow[2];
  bool running[2];
  // r = b - A x, z = r / diag, p = z.
  for (int c = 0; c < 2; ++c) {
    const std::vector<double>& bc = A.b[c];
    const std::vector<double>& xc = A.x[c];
    double bb = 0, rz = 0, rr = 0;
    for (size_t i = 0; i < m; ++i) {
      double ax = 0;
      for (uint32_t e = A.start[i]; e < A.start[i + 1]; ++e) ax += A.val[e] * xc[A.col[e]];
      const double ri = bc[i] - ax, zi = ri / A.diag[i];
      r[c][i] = ri;
      z[c][i] = zi;
      p[c][i] = zi;
      bb += bc[i] * bc[i];
      rz += ri * zi;
      rr += ri * ri;
    }
    tolerance[c] = 1e-18 * (bb == 0 ? 1.0 : bb);
    rzOld[c] = rz;
    rrNow[c] = rr;
    running[c] = true;
  }
  for (int it = 0; it < 500; ++it) {
    for (int c = 0; c < 2; ++c) running[c] = running[c] && !(rrNow[c] <= tolerance[c]);
    if (!running[0] && !running[1]) break;
    // q = A p (both components in one pass over the matrix), p.q.
    double pq[2] = {0, 0};
    for (size_t i = 0; i < m; ++i) {
      double s0 = 0, s1 = 0;
      for (uint32_t e = A.start[i]; e < A.start[i + 1]; ++e) {
        const double v = A.val[e];
        const size_t j = A.col[e];
        s0 += v * p[0][j];
        s1 += v * p[1][j];
      }
      q[0][i] = s0;
      q[1][i] = s1;
      pq[0] += p[0][i] * s0;
      pq[1] += p[1][i] * s1;
    }
    for (int c = 0; c < 2; ++c) {
      if (!running[c]) continue;
      if (!(pq[c] > 0)) { running[c] = false; continue; }  // breakdown: x stays as it is
      const double alpha = rzOld[c] / pq[c];
      // x += alpha p, r -= alpha q, z = r / diag; then p = z + beta p.
      std::vector<double>& xc = A.x[c];
      double rz = 0, rr = 0;
      for (size_t i = 0; i < m; ++i) {
        xc[i] += alpha * p[c][i];
        r[c][i] -= alpha * q[c][i];
        z[c][i] = r[c][i] / A.diag[i];
        rz += r[c][i] * z[c][i];
        rr += r[c][i] * r[c][i];
      }
      const double beta = rz / rzOld[c];
      rzOld[c] = rz;
      rrNow[c] = rr;
      for (size_t i = 0; i < m; ++i) p[c][i] = z[c][i] + beta * p[c][i];
    }
  }
}

}  // namespace

// A triangle's corners and sample points, in double.
static void triangleCorners(const TransferResult& out, size_t t, glm::dvec3 P[3]) {
  const uint32_t* v = &out.indices[3 * t];
  for (int k = 0; k < 3; ++k) P[k] = glm::dvec3(out.positions[v[k]]);
}
static glm::dvec3 samplePoint(const glm::dvec3 P[3], int s) {
  const glm::dvec3& b = kTriangleSamples[s];
  return P[0] * b.x + P[1] * b.y + P[2] * b.z;
}

void findTargetRow(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion, const TransferResult& out,
                   size_t t, glm::vec2* target) {
  std::fill(target, target + kSampleCount, glm::vec2(std::numeric_limits<float>::quiet_NaN()));
  const uint32_t region = triangleRegion[t];
  if (region == UINT32_MAX) return;
  glm::dvec3 P[3];
  triangleCorners(out, t, P);
  const glm::dvec3 n = triangleNormal(P[0], P[1], P[2]);
  glm::dvec3 points[kSampleCount];
  Match nearest[kSampleCount];
  for (int s = 0; s < kSampleCount; ++s) points[s] = samplePoint(P, s);
  ctx.matcher.matchBatch(points, kSampleCount, n, nearest);
  const auto& regionOf = ctx.regions.ofTriangle;
  for (int s = 0; s < kSampleCount; ++s) {
    const Match& m = nearest[s];
    if (!m.valid()) continue;
    target[s] = regionOf[m.triangle] == region ? glm::vec2(interpolateUV(ctx.source, m.triangle, m.barycentric))
                                               : otherRegionTarget(regionOf[m.triangle]);
  }
}

void sampleTargets(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion, const TransferResult& out,
                   FitTargets& targets) {
  const size_t nt = out.indices.size() / 3;
  // Fresh rows go to `extra`, which only this fills: once it has, every triangle has a row (the
  // vote renews the rows of the triangles it moves in place), and the fit's call after the
  // vote's finds nothing to do. Rows for another output, or a second fill, start over.
  // Targets are stored as float UVs (the original's UVs are float: at 4096 texels the rounding
  // is 1e-4 texel): 8 bytes a sample instead of 17, and these are the largest arrays of the
  // transfer.
  std::vector<uint32_t> fresh;
  const bool sameOutput = targets.rowOf.size() == nt;
  if (sameOutput)
    for (size_t t = 0; t < nt; ++t)
      if (targets.rowOf[t] == UINT32_MAX) fresh.push_back(uint32_t(t));
  if (sameOutput && fresh.empty()) return;
  if (!sameOutput || targets.extraCount != 0) {
    targets = FitTargets{};
    targets.rowOf.assign(nt, UINT32_MAX);
    fresh.resize(nt);
    std::iota(fresh.begin(), fresh.end(), 0u);
  }
  targets.extra = uninitializedArray<glm::vec2>(fresh.size() * kSampleCount);
  targets.extraCount = fresh.size();
  for (size_t i = 0; i < fresh.size(); ++i) targets.rowOf[fresh[i]] = uint32_t(targets.rowCount + i);
  // In a loop of their own: they are the costly ones and lie together (refined triangles come
  // first), so in one loop over all triangles they would fall in the first few chunks and keep
  // one thread busy while the other ran out of work.
  parallelFor(fresh.size(), ctx.options.threads, [&](size_t i) {
    findTargetRow(ctx, triangleRegion, out, fresh[i], targets.row(targets.rowOf[fresh[i]]));
  });
}

void fitLeastSquares(const SeamContext& ctx, const std::vector<uint32_t>& triangleRegion,
                     TransferResult& out, FitTargets* known) {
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

  // Targets at every sample, computed in parallel (each independent): the rows found before
  // (refinement's, the vote's), fresh ones for the other triangles, then each sample whose
  // closest face lies in another region is searched again, within the triangle's region.
  FitTargets local;
  FitTargets& targets = known ? *known : local;
  sampleTargets(ctx, triangleRegion, out, targets);
  auto targetsOf = [&](size_t t) { return targets.row(targets.rowOf[t]); };
  parallelFor(nt, ctx.options.threads, [&](size_t t) {
    glm::vec2* target = targetsOf(t);
    const uint32_t region = triangleRegion[t];
    glm::dvec3 P[3];
    bool cornersRead = false;
    for (int s = 0; s < kSampleCount; ++s) {
      if (!std::isinf(target[s].x)) continue;
      if (!cornersRead) triangleCorners(out, t, P), cornersRead = true;
      const Match m = ctx.matcher.matchIf(samplePoint(P, s), [&](uint32_t tri) { return regionOf[tri] == region; });
      target[s] = m.valid() ? glm::vec2(interpolateUV(ctx.source, m.triangle, m.barycentric))
                            : glm::vec2(std::numeric_limits<float>::quiet_NaN());
    }
  });

  // Unknowns: vertices not lying on the original. Exact ones are constants. (32-bit row numbers:
  // the output's indices are 32-bit, and beyond 2^31 vertices, some 60 GB of output, the UVs are
  // left as matched.)
  if (nv >= (size_t(1) << 31)) return;
  std::vector<int32_t> unknown(nv, -1);
  size_t nu = 0;
  for (size_t v = 0; v < nv; ++v) {
    bool exact = out.matchDistance[v] >= 0 && out.matchDistance[v] <= exactDistance;
    if (!exact) unknown[v] = int32_t(nu++);
  }
  if (nu == 0) return;
  // The system falls apart into connected components (unknowns linked through triangles: the
  // vertices are split per region, and exact vertices cut it further), each solved on its own.
  // Unknowns are renumbered component by component (components by their first vertex, vertices
  // in order inside), so component k is the rows componentStart[k] .. componentStart[k + 1].
  std::vector<uint32_t> componentStart;
  {
    UnionFind sets(nu);  // a set's root is its first unknown
    for (size_t t = 0; t < nt; ++t) {
      int32_t first = -1;
      for (int i = 0; i < 3; ++i) {
        const int32_t u = unknown[out.indices[3 * t + size_t(i)]];
        if (u < 0) continue;
        if (first < 0) first = u;
        else sets.unite(uint32_t(first), uint32_t(u));
      }
    }
    std::vector<uint32_t> slot(nu, 0);  // per root: its component's next free row
    for (size_t i = 0; i < nu; ++i) slot[sets.find(uint32_t(i))]++;
    uint32_t next = 0;
    for (size_t i = 0; i < nu; ++i)
      if (sets.parent[i] == i) {
        componentStart.push_back(next);
        const uint32_t size = slot[i];
        slot[i] = next;
        next += size;
      }
    componentStart.push_back(next);
    for (size_t v = 0; v < nv; ++v)
      if (unknown[v] >= 0) unknown[v] = int32_t(slot[sets.find(uint32_t(unknown[v]))]++);
  }
  // Largest components first, so the threads run out of work together.
  std::vector<uint32_t> byCost(componentStart.size() - 1);
  for (uint32_t k = 0; k < byCost.size(); ++k) byCost[k] = k;
  auto sizeOf = [&](uint32_t k) { return componentStart[k + 1] - componentStart[k]; };
  std::stable_sort(byCost.begin(), byCost.end(), [&](uint32_t a, uint32_t b) { return sizeOf(a) > sizeOf(b); });

  // Row r of the normal equations couples unknown r with every unknown it shares a triangle
  // with. `incidence` lists, per row, the (triangle, corner) pairs that contribute to it, in
  // triangle order (deterministic).
  std::vector<uint32_t> incidenceStart(nu + 1, 0), incidence;
  for (size_t t = 0; t < nt; ++t)
    for (int i = 0; i < 3; ++i)
      if (int32_t u = unknown[out.indices[3 * t + size_t(i)]]; u >= 0) ++incidenceStart[size_t(u) + 1];
  for (size_t r = 0; r < nu; ++r) incidenceStart[r + 1] += incidenceStart[r];
  incidence.resize(incidenceStart[nu]);
  {
    std::vector<uint32_t> fill(incidenceStart.begin(), incidenceStart.end() - 1);
    for (size_t t = 0; t < nt; ++t)
      for (int i = 0; i < 3; ++i)
        if (int32_t u = unknown[out.indices[3 * t + size_t(i)]]; u >= 0) incidence[fill[size_t(u)]++] = uint32_t(3 * t + size_t(i));
  }
  std::vector<uint32_t> rowVertex(nu);
  for (size_t v = 0; v < nv; ++v)
    if (unknown[v] >= 0) rowVertex[size_t(unknown[v])] = uint32_t(v);

  // Each component is fitted from start to end by one thread, its system (sparsity, values,
  // solver vectors) held only while it is worked on: the whole mesh's system at once was the
  // largest allocation of the transfer, and a component's is small enough to stay in cache
  // through its reweightings. Its rows read the UVs of its own vertices and of exact vertices
  // (constants) only, so the components do not see each other's updates: the same numbers as
  // reweighting every component in step.
  // A triangle's place in its component's list (fitComponent), UINT32_MAX until listed: the
  // entries of one component are written by its thread only.
  std::vector<uint32_t> localOf(nt, UINT32_MAX);
  auto fitComponent = [&](size_t first, size_t last) {
    const size_t m = last - first;
    ComponentSystem A;
    A.start.assign(m + 1, 0);
    A.diagonalSlot.resize(m);
    // The component's triangles (every triangle with an unknown corner belongs to exactly one
    // component: the incidences of its rows), each once, ascending.
    std::vector<uint32_t> triangles;
    for (uint32_t k = incidenceStart[first]; k < incidenceStart[last]; ++k) {
      const uint32_t t = incidence[k] / 3;
      if (localOf[t] == UINT32_MAX) {
        localOf[t] = 0;
        triangles.push_back(t);
      }
    }
    std::sort(triangles.begin(), triangles.end());
    for (size_t k = 0; k < triangles.size(); ++k) localOf[triangles[k]] = uint32_t(k);
    // Triangle by triangle in ascending order (below), each row receives its (triangle, corner)
    // terms in the order its incidence list has them: the sums, term for term, of a row-by-row
    // assembly. Per triangle: the row of each corner (UINT32_MAX for an exact one) and where
    // corner c's row takes corner j's column, set as each row's columns are laid out, rather
    // than searched for once per reweighting.
    std::vector<uint32_t> cornerRow(3 * triangles.size(), UINT32_MAX);
    uint32_t mostIncidences = 0;  // (a row's incidences: the triangles its vertex lies in)
    for (size_t r = first; r < last; ++r) mostIncidences = std::max(mostIncidences, incidenceStart[r + 1] - incidenceStart[r]);
    CornerColumns cornerColumn;
    cornerColumn.reset(9 * triangles.size(), CornerColumns::needsWide(mostIncidences));
    // Row i's columns, ascending: i and every unknown it shares a triangle with; slotIn[c]:
    // column c's slot in the row being laid out.
    std::vector<uint32_t> cols, slotIn(m);
    for (size_t i = 0; i < m; ++i) {
      const size_t r = first + i;
      cols.assign(1, uint32_t(i));
      for (uint32_t k = incidenceStart[r]; k < incidenceStart[r + 1]; ++k) {
        const size_t t = incidence[k] / 3;
        for (int j = 0; j < 3; ++j)
          if (int32_t u = unknown[out.indices[3 * t + size_t(j)]]; u >= 0) cols.push_back(uint32_t(size_t(u) - first));
      }
      std::sort(cols.begin(), cols.end());
      cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
      for (size_t q = 0; q < cols.size(); ++q) slotIn[cols[q]] = A.start[i] + uint32_t(q);
      A.diagonalSlot[i] = slotIn[i];
      for (uint32_t k = incidenceStart[r]; k < incidenceStart[r + 1]; ++k) {
        const size_t t = incidence[k] / 3, c = incidence[k] % 3, local = localOf[t];
        cornerRow[3 * local + c] = uint32_t(i);
        for (int j = 0; j < 3; ++j)
          if (int32_t u = unknown[out.indices[3 * t + size_t(j)]]; u >= 0)
            cornerColumn.set(9 * local + 3 * c + size_t(j), slotIn[size_t(u) - first] - A.start[i]);
      }
      A.col.insert(A.col.end(), cols.begin(), cols.end());
      A.start[i + 1] = uint32_t(A.col.size());
    }
    A.val.resize(A.start[m]);
    A.diag.resize(m);
    for (int c = 0; c < 2; ++c) A.b[c].resize(m), A.x[c].resize(m);
    // The vertices' own closest-point UVs, before the reweightings move them.
    std::vector<glm::vec2> pointUVs(m);
    for (size_t i = 0; i < m; ++i) pointUVs[i] = out.uvs[rowVertex[first + i]];

    // Iteratively reweighted least squares. Plain least squares lets a few samples whose closest
    // point jumps to another part of the surface (a thin feature's far side) drag whole patches
    // off; Huber weights with a 1-texel knee keep the fit on the bulk of the samples, and samples
    // tens of texels off (another sheet, not a drift) are dropped.
    // A sample's Huber weight from the current UVs (0: no target, or dropped).
    auto sampleWeightOf = [&](const uint32_t* v, const glm::vec2* target, const glm::dvec2& scale, int s) {
      if (std::isnan(target[s].x)) return 0.0;
      const glm::dvec3& b = kTriangleSamples[s];
      // Residual of the current UVs, in texels, sets this sample's weight.
      const glm::dvec2 uv = glm::dvec2(out.uvs[v[0]]) * b.x + glm::dvec2(out.uvs[v[1]]) * b.y + glm::dvec2(out.uvs[v[2]]) * b.z;
      const double residual = glm::length((uv - glm::dvec2(target[s])) * scale);
      return residual > 32.0 ? 0.0 : (residual <= 1.0 ? 1.0 : 1.0 / residual);
    };
    // The reweightings stop once they would repeat themselves: where every sample's weight is
    // 0 or 1 (no residual between 1 and 32 texels) and each sample's weight is what the last
    // reweighting gave it, the system is the last one again (its targets and the exact corners'
    // UVs do not change), and solving it again only repeats that solve. Most components of a
    // remesh lying on the original (every residual under a texel) stop after one reweighting.
    // fullWeight[k]: bit s set when triangle k's sample s had weight 1; flat: no other weights.
    std::vector<uint8_t> fullWeight(triangles.size());
    bool lastFlat = false;
    for (int iteration = 0; iteration < 4; ++iteration) {
      if (lastFlat) {
        bool same = true;
        for (size_t k = 0; k < triangles.size() && same; ++k) {
          const size_t t = triangles[k];
          const uint32_t* v = &out.indices[3 * t];
          unsigned full = 0;
          for (int s = 0; s < kSampleCount && same; ++s) {
            const double w = sampleWeightOf(v, targetsOf(t), texels(t), s);
            same = w == 0.0 || w == 1.0;
            full |= unsigned(w == 1.0) << s;
          }
          same = same && full == fullWeight[k];
        }
        if (same) break;
      }
      // Triangle by triangle: its samples' weights (from this reweighting's UVs) and targets
      // less the exact corners' part are found once, then each unknown corner adds its
      // normal-equation terms to its row (a row-by-row assembly would visit a triangle once per
      // unknown corner and recompute its samples each time).
      bool flat = true;
      std::fill(A.val.begin(), A.val.end(), 0.0);
      // (The right-hand sides are summed in b itself, the own-UV term added last.)
      for (int c = 0; c < 2; ++c) std::fill(A.b[c].begin(), A.b[c].end(), 0.0);
      for (size_t k = 0; k < triangles.size(); ++k) {
        const size_t t = triangles[k];
        const glm::dvec2 scale = texels(t);
        const uint32_t* v = &out.indices[3 * t];
        const glm::vec2* target = targetsOf(t);
        const uint32_t* rows = &cornerRow[3 * k];
        unsigned full = 0;
        // Per sample s: weighted[s][c] = its weight times corner c's barycentric, and its
        // target less the exact corners' part. A sample without a target, or dropped by its
        // weight, has weight 0 and contributes exact zeros below (every term is a product with
        // it; the barycentrics are finite), so the sums need no branch per sample.
        double weighted[kSampleCount][3];
        glm::dvec2 rhs[kSampleCount];
        for (int s = 0; s < kSampleCount; ++s) {
          double weight = 0.0;
          rhs[s] = glm::dvec2(0.0);
          const glm::dvec3& b = kTriangleSamples[s];
          const double sampleWeight = sampleWeightOf(v, target, scale, s);
          flat = flat && (sampleWeight == 0.0 || sampleWeight == 1.0);
          full |= unsigned(sampleWeight == 1.0) << s;
          if (sampleWeight != 0.0) {
            weight = kSampleWeight[s] * sampleWeight;
            rhs[s] = glm::dvec2(target[s]);
            for (int a = 0; a < 3; ++a)
              if (rows[a] == UINT32_MAX) rhs[s] -= b[a] * glm::dvec2(out.uvs[v[a]]);
          }
          for (int c = 0; c < 3; ++c) weighted[s][c] = weight * b[c];
        }
        fullWeight[k] = uint8_t(full);
        for (int corner = 0; corner < 3; ++corner) {
          const uint32_t row = rows[corner];
          if (row == UINT32_MAX) continue;
          double mass[3] = {0.0, 0.0, 0.0};
          glm::dvec2 cornerRhs(0.0);
          for (int s = 0; s < kSampleCount; ++s) {
            const glm::dvec3& b = kTriangleSamples[s];
            cornerRhs += weighted[s][corner] * rhs[s];
            for (int j = 0; j < 3; ++j) mass[j] += weighted[s][corner] * b[j];
          }
          A.b[0][row] += cornerRhs.x;
          A.b[1][row] += cornerRhs.y;
          for (int j = 0; j < 3; ++j)
            if (const uint32_t column = cornerColumn.get(9 * k + size_t(3 * corner + j)); column != UINT32_MAX)
              A.val[A.start[row] + column] += mass[j];
        }
      }
      for (size_t i = 0; i < m; ++i) {
        // The vertex's own closest-point UV enters as one more (light) sample: it keeps the
        // system well posed where a vertex has no usable samples.
        A.val[A.diagonalSlot[i]] += kOwnUVWeight;
        A.b[0][i] += kOwnUVWeight * double(pointUVs[i].x);
        A.b[1][i] += kOwnUVWeight * double(pointUVs[i].y);
        A.diag[i] = A.val[A.diagonalSlot[i]];
      }
      for (size_t i = 0; i < m; ++i) {
        A.x[0][i] = out.uvs[rowVertex[first + i]].x;
        A.x[1][i] = out.uvs[rowVertex[first + i]].y;
      }
      solveComponent(A);
      for (size_t i = 0; i < m; ++i)
        if (std::isfinite(A.x[0][i]) && std::isfinite(A.x[1][i]))
          out.uvs[rowVertex[first + i]] = glm::vec2(float(A.x[0][i]), float(A.x[1][i]));
      lastFlat = flat;
    }
  };
  parallelFor(byCost.size(), ctx.options.threads, [&](size_t k) {
    fitComponent(componentStart[byCost[k]], componentStart[byCost[k] + 1]);
  }, 1);
}

}  // namespace detail
}  // namespace uvp
