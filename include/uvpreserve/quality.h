// Transfer quality, measured the same way everywhere (../shared/cases/README.md):
// for every output triangle, 4 interior samples at barycentric (1/3,1/3,1/3), (0.6,0.2,0.2),
// (0.2,0.6,0.2), (0.2,0.2,0.6); the output's TEXCOORD_0 interpolated there is compared with the
// original's UV at the point of the original closest to the sample. Error in texels:
// sqrt((du*W)^2 + (dv*H)^2), W x H the base-colour texture of the closest original triangle's
// material (2048 x 2048 when it has none); on REPEAT axes whole periods count as zero; with
// KHR_texture_transform the transformed UVs are compared. A sample in an output primitive
// without TEXCOORD_0 has infinite error.
#pragma once
#include <glm/glm.hpp>
#include <memory>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"

namespace uvp {

struct TexelErrorStats {
  size_t samples = 0;
  double median = 0, p90 = 0, p99 = 0, max = 0;
  double shareOver1 = 0, shareOver10 = 0;  // fractions in [0, 1]
};

// How a group's UVs map to texels.
struct TextureSpace {
  double width = 2048, height = 2048;
  bool repeatU = true, repeatV = true;
  bool hasTransform = false;
  glm::dmat3 transform{1.0};
};

// Texel error of every sample of a mesh (positions/uvs/indices; uvs may be empty = no UVs)
// against `source`. groupSpaces[g] is the texture space of source group g (missing: default).
std::vector<double> sampleTexelErrors(const SourceSurface& source, const std::vector<TextureSpace>& groupSpaces,
                                      const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                                      const std::vector<uint32_t>& indices, int threads = 0);

// Percentiles (nearest rank) and shares over 1 and 10 texels.
TexelErrorStats summarizeTexelErrors(std::vector<double> errors);

// Scene level: measures output primitives against every original primitive that has
// TEXCOORD_0 (merged once, with one spatial index, for any number of measurements).
class TexelErrorMeter {
 public:
  // threads: for building its spatial index (0 = all hardware threads; the index is the same).
  explicit TexelErrorMeter(const LoadedScene& original, int threads = 0);
  // The same, taking the first of `reusable` built over exactly the triangles it measures against
  // (SurfaceIndex::sameTriangles) instead of building its own: the same measurements.
  TexelErrorMeter(const LoadedScene& original, int threads,
                  const std::vector<std::shared_ptr<const SurfaceIndex>>& reusable);
  ~TexelErrorMeter();
  TexelErrorMeter(const TexelErrorMeter&) = delete;
  TexelErrorMeter& operator=(const TexelErrorMeter&) = delete;
  // 4 errors per triangle of `output`, in triangle order.
  std::vector<double> sampleErrors(const OutputPrimitive& output, int threads = 0) const;
  // Not the definition, a check on it: 16 errors per triangle, at the standard points of each of
  // its four midpoint sub-triangles (none of them a standard point). A method that samples where
  // the measure samples can do better there than anywhere else; its share over 1 texel here is
  // then well above the measure's (methods that do not: about the same or below).
  std::vector<double> checkPointErrors(const OutputPrimitive& output, int threads = 0) const;

 private:
  struct Impl;
  Impl* impl_;
};

// The output primitives against every original primitive that has TEXCOORD_0.
TexelErrorStats measureTexelError(const LoadedScene& original, const std::vector<OutputPrimitive>& output,
                                  int threads = 0);

// Seam-straddling share as defined in the cases README: remesh triangles whose corners are
// closest to different UV islands (charts) of the original.
double straddlingShare(const SourceSurface& source, const std::vector<glm::vec3>& positions,
                       const std::vector<uint32_t>& indices);

}  // namespace uvp
