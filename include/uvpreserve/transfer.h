// transfer.h -- the core, glTF-free: transfer UVs from an original surface onto a target
// (remeshed) mesh. Engines that hold their own meshes call this directly with plain arrays (glm
// vectors); no file, no glTF, no printing. Depends only on glm (public) and status.h.
// Link: gltf_uvpreserve::uvpreserve (CMake) or `pkg-config --libs uvpreserve`.
#pragma once
#include <glm/glm.hpp>
#include <cstdint>
#include <vector>

#include "uvpreserve/status.h"
#include "uvpreserve/surface_index.h"

namespace uvp {

enum class Method {
  Exact,            // true closest point on the original surface + barycentric interpolation
  Paper,            // Algorithm 1 of the paper: nearest vertex (kd-tree), its 1-ring, percentages
  PaperLinearScan,  // Algorithm 1 with the paper's O(n*m) linear nearest-vertex scan (benchmarks)
};
enum class Seams { Cut, Split, Off };
enum class Fit { L2, Point };

// The original surface. Several glTF primitives may be merged into one surface: `group` says,
// per triangle, which one each came from (the caller maps groups back to materials).
struct SourceSurface {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec2> uvs;        // one per position
  std::vector<uint32_t> indices;     // 3 per triangle
  std::vector<int> group;            // one per triangle; empty means all 0
  // Further UV sets (TEXCOORD_1, ...), each one per position: their seams bound the regions
  // like TEXCOORD_0's (Seams::Cut and Split follow them too), and each output vertex takes them
  // at its closest point on its own region's faces, on the side of a seam its TEXCOORD_0 is on.
  std::vector<std::vector<glm::vec2>> uvSets;
  std::vector<glm::vec4> colors;     // vertex colours (COLOR_0), carried like uvSets; empty when none
  std::vector<glm::vec4> tangents;   // TANGENT (xyz, w = +-1), carried like uvSets; empty when none
};

// The remeshed mesh that receives UVs.
struct TargetMesh {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;     // 3 per triangle
  std::vector<glm::vec3> normals;    // per vertex, optional (empty)
};

struct TransferOptions {
  Method method = Method::Exact;
  Seams seams = Seams::Cut;
  Fit fit = Fit::L2;
  double maxDistance = -1.0;  // bound on a match; < 0: 5% of the original's bounding-box diagonal
  int threads = 0;            // 0: all hardware threads
  // With Seams::Cut: triangles whose sampled error exceeds this many texels are split along the
  // original's edges under them (0 disables the refinement). A quarter texel: against half a
  // texel, 0.02-0.26 points fewer samples over 1 texel on the shared cases (14 of 15 at a tenth
  // of Blender's share, 13 at half a texel) for 5-17% more triangles.
  double refineTexels = 0.25;
  // With Seams::Cut, after refinement: an output triangle most of whose sample points lie closest
  // to another region of the original than the one its UVs come from moves onto that region
  // (src/region_vote.cpp). Off only to measure the stages apart (bench/perf.cpp).
  bool regionVote = true;
  // With Seams::Cut: close the cracks the cut and the refinement leave in a surface that had
  // none (src/conform.cpp): T-junctions, where one triangle's edge runs past a vertex its
  // neighbour has (a rasterizer can show the background through them; booleans and 3D printing
  // see holes), and copies of one point a few float steps apart. The triangles are split there,
  // on their own interpolated UVs, so what is drawn does not change; the output has a few
  // percent more triangles. Off by default: the cases README's texel measure takes 4 samples per
  // triangle, so the extra triangles along seams weigh the seams' errors more (sydney_vox2500:
  // 1,406 open edges -> 0, samples over 1 texel 1.49% -> 1.88%, with the same UVs drawn).
  bool watertight = false;
  // Texture size (width, height) per source group, so the fit can weigh errors in texels.
  // Missing groups count as 1024 x 1024.
  std::vector<glm::dvec2> groupTextureSize;
  // Per source group, the spacing of the grid its UVs were stored on (MeshPrimitive::uvQuantum;
  // missing or 0: floats). Where one step of it is more texels than refineTexels, the
  // refinement's tolerance is that step: a quantized original's UVs are only good to its grid,
  // and splitting the remesh finer only reproduces its rounding (a 1,000,000-triangle original
  // with 12-bit Draco UVs, 0.5 texel at 2048, took its 89,400-triangle remesh's output from 88,000
  // vertices to 620,000 at a quarter texel).
  std::vector<double> groupUVQuantum;
};

struct TransferStats {
  size_t targetVertices = 0, targetTriangles = 0;
  size_t outputVertices = 0, outputTriangles = 0;
  size_t verticesAddedBySeams = 0;     // new vertices from seam cutting and vertex splitting
  size_t trianglesAddedBySeams = 0;
  size_t straddlingTriangles = 0;      // target triangles whose corners lie in different regions
  size_t trianglesMovedByRegionVote = 0;  // output triangles moved onto the region under most of them
  size_t unmatchedCorners = 0;         // corners without an acceptable match (filled from neighbours)
  double meanDistance = 0.0, maxDistance = 0.0;  // target vertex -> original surface
  // The target faced the original inside out (Method::Exact): its winding, or its normals, mostly
  // against the original's faces under it, in all or some of its connected parts. It was
  // transferred as if it faced outward; the result keeps the target's own winding and normals.
  bool windingReversed = false, normalsReversed = false;
  // When it did: its connected parts (triangles joined by shared vertices), and how many of them
  // were inside out by their winding, by their normals.
  size_t remeshParts = 0, partsWindingReversed = 0, partsNormalsReversed = 0;
};

struct TransferResult {
  std::vector<glm::vec3> positions;     // output vertices: the target's, plus any seam handling adds
  std::vector<glm::vec3> normals;       // when the target had normals
  std::vector<glm::vec2> uvs;           // one per output vertex
  std::vector<uint32_t> indices;        // 3 per output triangle
  std::vector<int> group;               // per output triangle: the source group it lies on
  std::vector<uint32_t> sourceVertex;   // per output vertex: target vertex it copies, or UINT32_MAX if new
  std::vector<float> matchDistance;     // per output vertex: distance to the original surface
  std::vector<std::vector<glm::vec2>> uvSets;  // the source's further UV sets, one per output vertex each
  std::vector<glm::vec4> colors;        // the source's vertex colours, one per output vertex (when it has them)
  // The source's tangents at each vertex's closest point (when it has them): blended, so not
  // unit length nor orthogonal to the vertex's normal; w the sign of the blend's w.
  std::vector<glm::vec4> tangents;
  TransferStats stats;
};

// transferUVs: gives every vertex of `target` the UV of the original surface at its closest
// point (or the paper's construction, options.method), cuts or splits the triangles that
// straddle a UV seam (options.seams), refines and fits (options.refineTexels, options.fit).
// Needs: source.uvs.size() == source.positions.size(); indices in range and a multiple of 3 in
// both; source.group empty or one per source triangle; target.normals empty or one per vertex.
// Returns: success with `result` replaced: output vertices (the target's first, in order, then
// the ones seam handling added; `sourceVertex` says which target vertex each copies), one UV,
// match distance and (with target normals) normal per vertex, triangles with their source
// group, and statistics. InvalidInput for inconsistent arrays or an empty source.
// Deterministic: the same inputs give the same result for any thread count.
Status transferUVs(const SourceSurface& source, const TargetMesh& target,
                   const TransferOptions& options, TransferResult& result);

// The same, over an index the caller already built over the source's triangles (a converter that
// also measures quality, or pairs by distance, needs it more than once): the same result as the
// overload above. InvalidInput when sourceIndex.sameTriangles(source.positions, source.indices)
// is false.
Status transferUVs(const SourceSurface& source, const SurfaceIndex& sourceIndex, const TargetMesh& target,
                   const TransferOptions& options, TransferResult& result);

}  // namespace uvp
