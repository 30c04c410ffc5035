// meshoptimizer's vertex cache and vertex fetch optimisations on each output primitive.
// One remap table from meshopt_optimizeVertexFetchRemap reorders every vertex stream, so the
// streams stay in step (the pattern gltfpack uses).
#include "optimize.h"

#include <meshoptimizer.h>

#include <vector>

namespace uvp {
namespace detail {

namespace {
template <typename T>
void remapStream(std::vector<T>& stream, size_t vertexCount, size_t newCount, const std::vector<unsigned int>& remap) {
  if (stream.size() != vertexCount) return;  // absent (empty) stream
  std::vector<T> out(newCount);
  meshopt_remapVertexBuffer(out.data(), stream.data(), vertexCount, sizeof(T), remap.data());
  stream.swap(out);
}
}  // namespace

void optimizePrimitive(OutputPrimitive& p) {
  const size_t vertexCount = p.positions.size();
  if (p.indices.empty() || vertexCount == 0) return;
  for (uint32_t i : p.indices)
    if (i >= vertexCount) return;  // not ours to fix; the writer reports it
  static_assert(sizeof(unsigned int) == sizeof(uint32_t), "index type");

  std::vector<unsigned int> indices(p.indices.size());
  meshopt_optimizeVertexCache(indices.data(), p.indices.data(), p.indices.size(), vertexCount);

  std::vector<unsigned int> remap(vertexCount);
  const size_t newCount = meshopt_optimizeVertexFetchRemap(remap.data(), indices.data(), indices.size(), vertexCount);
  meshopt_remapIndexBuffer(p.indices.data(), indices.data(), indices.size(), remap.data());
  remapStream(p.positions, vertexCount, newCount, remap);
  remapStream(p.normals, vertexCount, newCount, remap);
  remapStream(p.uvs, vertexCount, newCount, remap);
}

}  // namespace detail
}  // namespace uvp
