// Transfers UVs between two triangulations of the unit square with the plain-arrays core API
// (transfer.h) and checks them; calls the glTF-level convertBuffers once so the whole library
// (and its private dependencies) links. Prints "ok" and exits 0 on success.
#include <uvpreserve/convert.h>
#include <uvpreserve/transfer.h>

#include <cmath>
#include <cstdio>

int main() {
  // The original: a 4 x 4 grid over [0,1]^2 with UV = (0.25 + 0.5 x, 0.5 y).
  uvp::SourceSurface source;
  const int n = 4;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = float(i) / n, y = float(j) / n;
      source.positions.push_back({x, y, 0});
      source.uvs.push_back({0.25f + 0.5f * x, 0.5f * y});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      source.indices.insert(source.indices.end(), {a, b, d, a, d, c});
    }
  // The remesh: a 3 x 3 grid with the other diagonal, slightly off the plane.
  uvp::TargetMesh target;
  const int m = 3;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= m; ++i) target.positions.push_back({float(i) / m, float(j) / m, 0.001f});
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m + 1), d = c + 1;
      target.indices.insert(target.indices.end(), {a, b, c, b, d, c});
    }

  uvp::TransferOptions options;
  options.threads = 1;
  uvp::TransferResult result;
  const uvp::Status status = uvp::transferUVs(source, target, options, result);
  if (!status) {
    std::printf("transferUVs failed: %s\n", status.message.c_str());
    return 1;
  }
  if (result.uvs.size() != result.positions.size() || result.indices.size() < target.indices.size()) {
    std::printf("unexpected result sizes\n");
    return 1;
  }
  double worst = 0;
  for (size_t v = 0; v < result.positions.size(); ++v) {
    const glm::vec3 p = result.positions[v];
    worst = std::fmax(worst, std::fabs(result.uvs[v].x - (0.25 + 0.5 * p.x)));
    worst = std::fmax(worst, std::fabs(result.uvs[v].y - 0.5 * p.y));
  }
  if (worst > 1e-4) {
    std::printf("UV error %g\n", worst);
    return 1;
  }

  // The glTF level: empty buffers are invalid input, reported, not thrown.
  std::vector<unsigned char> glb;
  uvp::ConvertReport report;
  const uvp::Status bad = uvp::convertBuffers(nullptr, 0, nullptr, 0, uvp::ConvertOptions{}, glb, report);
  if (bad.ok() || bad.kind != uvp::ErrorKind::InvalidInput || !glb.empty()) {
    std::printf("convertBuffers accepted empty input\n");
    return 1;
  }
  std::printf("ok: %zu vertices, %zu triangles, max UV error %.2g\n", result.positions.size(),
              result.indices.size() / 3, worst);
  return 0;
}
