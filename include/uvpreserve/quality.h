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

// The texture space of a material's base-colour texture (the defaults above where it has none).
TextureSpace textureSpaceOf(const MaterialInfo& material);

// Texels per unit of stored UV, along u and along v: the texture's size through the linear part
// of its KHR_texture_transform (the length of the image of each UV axis in texels). A transform
// that scales UVs up, as gltfpack's dequantization of 12-bit UVs does (by about 16), makes a
// stored unit that many times as many texels.
glm::dvec2 texelsPerUV(const TextureSpace& space);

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
  // Not the definition, checks on it: the same error at other points of each triangle, given by
  // their barycentric coordinates; barycentric.size() errors per triangle, in triangle order.
  std::vector<double> errorsAt(const OutputPrimitive& output, const std::vector<glm::dvec3>& barycentric,
                               int threads = 0) const;

 private:
  struct Impl;
  Impl* impl_;
};

// Check points for TexelErrorMeter::errorsAt.
// interiorCheckPoints: 24 points of the zone the definition samples (every barycentric >= 0.2;
// the lattice of step 1/15 there, less the definition's 4). A method that did better at the
// definition's points than around them (by sampling or fitting exactly there) would show a
// share over 1 texel here well above the measure's; otherwise the two agree.
const std::vector<glm::dvec3>& interiorCheckPoints();
// subTriangleCheckPoints: the definition's points of each of the four midpoint sub-triangles
// (16, down to 0.1 from an edge in barycentrics; the middle one's centre is the triangle's):
// the error nearer the triangle's edges, which the definition does not sample.
const std::vector<glm::dvec3>& subTriangleCheckPoints();

// The output primitives against every original primitive that has TEXCOORD_0.
TexelErrorStats measureTexelError(const LoadedScene& original, const std::vector<OutputPrimitive>& output,
                                  int threads = 0);

// Seam-straddling share as defined in the cases README: remesh triangles whose corners are
// closest to different UV islands (charts) of the original.
double straddlingShare(const SourceSurface& source, const std::vector<glm::vec3>& positions,
                       const std::vector<uint32_t>& indices);

}  // namespace uvp
