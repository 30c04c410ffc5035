// Skinning and morph targets carried onto the output (internal; see deformation.cpp).
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/mesh.h"

namespace uvp {
namespace detail {

// Gives outputs[first..] (the output primitives made from remesh primitive `remesh`) morph
// targets: the remesh's, when it has them (each vertex's displacements blend its remesh
// triangle's at its closest point), otherwise those of the original parts it lies on when they
// are one node's (blended at the closest point on them; a voxel remesh drops blend shapes); and
// skinning:
//   * the remesh's own, when it has JOINTS_0 / WEIGHTS_0 and a skin: each output vertex blends
//     its remesh triangle's influences at its closest point (a decimated LOD keeps its rig);
//   * otherwise the original's, when every original primitive it was paired with is skinned,
//     with one skin, under one node transform: each output vertex blends the influences of the
//     original at its closest point (a voxel remesh, which loses the rig, gets it back), and the
//     outputs take the original's node transform (the skin's bind space) for their positions.
// Paired originals with different skins or transforms: no skinning, and a line in `warnings`.
void carryDeformation(const MeshPrimitive& remesh, const LoadedScene& original, const std::vector<size_t>& paired,
                      std::vector<OutputPrimitive>& outputs, size_t first, std::vector<std::string>& warnings);

// One remesh node's output primitives form one mesh, which has one set of morph targets: where
// they carry different ones (their own against an original's, or two originals' nodes), the
// first's are kept and the others' dropped, with one line in `warnings` per node.
void agreeOnMorphTargets(std::vector<OutputPrimitive>& outputs, const std::string& remeshPath,
                         std::vector<std::string>& warnings);

}  // namespace detail
}  // namespace uvp
