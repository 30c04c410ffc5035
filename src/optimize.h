// Vertex cache and vertex fetch ordering of output primitives (meshoptimizer). Internal.
#pragma once
#include "uvpreserve/gltf.h"

namespace uvp {
namespace detail {

// Reorders the triangles for the post-transform vertex cache, then the vertices in first-use
// order, with one remap applied to every vertex stream (positions, normals, UVs). Vertices no
// triangle uses are dropped. The geometry and its attributes are unchanged, only their order.
void optimizePrimitive(OutputPrimitive& primitive);

}  // namespace detail
}  // namespace uvp
