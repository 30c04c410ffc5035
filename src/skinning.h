// Skinning and morph targets carried onto the output (internal; see skinning.cpp).
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/mesh.h"

namespace uvp {
namespace detail {

// Gives outputs[first..] (the output primitives made from remesh primitive `remesh`) skinning:
//   * the remesh's own, when it has JOINTS_0 / WEIGHTS_0 and a skin: each output vertex blends
//     its remesh triangle's influences at its closest point (a decimated LOD keeps its rig);
//   * otherwise the original's, when every original primitive it was paired with is skinned,
//     with one skin, under one node transform: each output vertex blends the influences of the
//     original at its closest point (a voxel remesh, which loses the rig, gets it back), and the
//     outputs take the original's node transform (the skin's bind space) for their positions.
// Paired originals with different skins or transforms: no skinning, and a line in `warnings`.
void carrySkinning(const MeshPrimitive& remesh, const LoadedScene& original, const std::vector<size_t>& paired,
                   std::vector<OutputPrimitive>& outputs, size_t first, std::vector<std::string>& warnings);

// The remesh primitive's morph targets onto outputs[first..]: each vertex's displacements are
// the blend of its remesh triangle's at its closest point (exact at the remesh's vertices).
void carryMorphTargets(const MeshPrimitive& remesh, std::vector<OutputPrimitive>& outputs, size_t first);

}  // namespace detail
}  // namespace uvp
