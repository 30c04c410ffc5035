// Per-primitive mesh optimisation of output primitives (meshoptimizer 0.18). Internal.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "uvpreserve/gltf.h"

namespace uvp {
namespace detail {

// Smooth, area-weighted vertex normals: every vertex gets the normalized sum of the (unnormalized,
// i.e. area-weighted) face normals of all triangles that touch ANY vertex at the same position,
// so vertices split along UV seams share one normal and the shading shows no seam. World space,
// counter-clockwise winding. Replaces p.normals.
void computeSmoothNormals(OutputPrimitive& p);
// Each tangent made unit length and orthogonal to its vertex's normal (Gram-Schmidt), w kept at
// +-1: carried tangents are blends of the original's, and the normals may be the remesh's or
// computed. A tangent along its normal takes any direction orthogonal to it. Nothing without
// tangents, or without normals.
void orthonormalizeTangents(OutputPrimitive& p);

// Welds identical vertices (every attribute bit-equal: meshopt_generateVertexRemapMulti), then
// meshopt_optimizeVertexCache, meshopt_optimizeOverdraw (threshold 1.05) and the vertex fetch
// order (meshopt_optimizeVertexFetchRemap), with one remap applied to the indices and every
// vertex stream (positions, normals, UVs). Vertices no triangle uses are dropped. The triangles
// and their attributes are unchanged, only their order and vertex sharing.
// `overdrawThreshold` 0 skips the overdraw pass.
void optimizePrimitive(OutputPrimitive& primitive, double overdrawThreshold = 1.05);
// Its weld alone (when the writer orders the triangles: WriteOptions::orderStored).
void weldPrimitive(OutputPrimitive& primitive);
// optimizePrimitive, with `beside` run on a thread of its own while the triangle order is found
// (the vertex-cache and overdraw passes are serial): beside(p) sees the welded primitive before
// its triangles are reordered, and may read it only. Returns, per triangle of the optimized
// primitive, the index of the welded primitive's triangle it is (with the same corners in the
// same order); empty when it cannot tell (a primitive the optimization leaves alone, where
// beside ran on p as it is, or an order that rotated a triangle's corners).
std::vector<uint32_t> optimizePrimitiveBeside(OutputPrimitive& primitive, double overdrawThreshold,
                                              const std::function<void(const OutputPrimitive&)>& beside);

// The ordering part of optimizePrimitive on any vertex data: meshopt_optimizeVertexCache, then
// meshopt_optimizeOverdraw (threshold 1.05) on `positions` (3 floats at `stride` bytes), then the
// order of first use. Rewrites `indices` and fills `remap` (old vertex -> new, ~0u when unused);
// returns the number of vertices used. The writer calls it again after its stored weld.
// One vertex attribute stream for generateVertexRemap: `size` bytes of each vertex, `stride` apart.
struct VertexStream {
  const void* data;
  size_t size, stride;
};

// meshopt_generateVertexRemapMulti's remap (vertices equal in every stream's bytes become one,
// numbered in order of first use by `indices`; unused ones get ~0u) without its limits of 16
// streams of at most 256 bytes (morph targets: two streams each): beyond them the streams are
// packed into one record per vertex and deduplicated by hashing, the same numbering.
size_t generateVertexRemap(unsigned int* remap, const uint32_t* indices, size_t indexCount, size_t vertexCount,
                           const std::vector<VertexStream>& streams);

size_t optimizeDrawOrder(std::vector<uint32_t>& indices, const float* positions, size_t stride, size_t vertexCount,
                         std::vector<unsigned int>& remap, double overdrawThreshold = 1.05);

// GPU-efficiency figures of one triangle list (meshopt_analyzeVertexCache with a 16-entry FIFO,
// meshopt_analyzeOverdraw).
struct MeshEfficiency {
  size_t vertices = 0, triangles = 0;
  size_t transformed = 0;  // vertices the 16-entry FIFO transforms (acmr x triangles)
  double acmr = 0;      // transformed vertices per triangle (lower is better, >= 0.5)
  double atvr = 0;      // transformed vertices per vertex (1 is ideal)
  double overdraw = 0;  // shaded pixels per covered pixel (1 is ideal)
};
MeshEfficiency analyzeEfficiency(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices);

// A warning line when p's TEXCOORD_0 spans more than 16 texture periods on an axis (quantized
// UVs then need many bits or lose precision), else "". periodsPerUV: texture periods per unit of
// stored UV along each axis (its material's KHR_texture_transform scales them; 1 without one).
std::string uvRangeWarning(const OutputPrimitive& p, const glm::dvec2& periodsPerUV = glm::dvec2(1.0));

}  // namespace detail
}  // namespace uvp
