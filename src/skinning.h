// The remesh's skinning carried onto the output (internal; see skinning.cpp).
#pragma once
#include <cstddef>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/mesh.h"

namespace uvp {
namespace detail {

// The remesh primitive's skinning (when it has JOINTS_0 / WEIGHTS_0 and a skin) onto
// outputs[first..], the output primitives made from it: each vertex blends its remesh
// triangle's influences at its closest point; sets their skin. Nothing when it has none.
void carrySkinning(const MeshPrimitive& remesh, std::vector<OutputPrimitive>& outputs, size_t first);

}  // namespace detail
}  // namespace uvp
