// --align: laying a misplaced remesh onto its original before the transfer (align.cpp).
#pragma once
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "uvpreserve/convert.h"

namespace uvp {
namespace detail {

// Whether a remesh whose vertices lie `meanDistance` from the original on average lies off it:
// 0.5% of the original's diagonal or more, and half the remesh's median edge (in the original's
// units) or more, or 2% of the diagonal (a coarse remesh's long edges). The placement warning's
// test (convert.cpp) and --align's: a remesh lies within a fraction of its edge of its original
// (on the shared pairs at most 0.14 of the median edge and 0.35% of the diagonal on average).
bool liesOff(double meanDistance, double medianEdge, double diagonal);

// A figure for a message: `digits` significant digits, 0 for magnitudes below 1e-12 (rounding
// noise). The placement warning's and --align's.
std::string shortNumber(double v, int digits = 4);

// The median edge length of a spread sample of a scene's triangles (at most 16,384 of them).
double medianEdgeLength(const std::vector<const MeshPrimitive*>& primitives);

// The similarity transform (uniform scale, rotation, translation) taking `from` onto `to` in the
// least-squares sense, with a weight per pair (Horn's closed form with quaternions: the rotation
// is the top eigenvector of a 4 x 4 symmetric matrix, found by Jacobi sweeps). False when the
// weighted points do not span a plane (no rotation is determined) or a weight sum is zero.
// fixedScale / fixedRotation: `scale` / `rotation` is given and held, the rest fitted (the
// least-squares scale then needs a positive spread and projection, else false).
bool fitSimilarity(const std::vector<glm::dvec3>& from, const std::vector<glm::dvec3>& to,
                   const std::vector<double>& weights, double& scale, glm::dmat3& rotation, glm::dvec3& translation,
                   bool fixedScale = false, bool fixedRotation = false);

// Searches the placement that lays `remesh` on `original` when it lies off it as given: the 24
// rotations by quarter turns (axes swapped and flipped: another up axis) and 4 onto the principal
// axes, and the same after a mirror, each at the scale and centroid of the surfaces' second
// moments, the best few refined by ICP (closest points on the original, the farthest pairs
// trimmed), a mirror taken only when it fits a tenth closer than any turn (align.cpp). Returns
// what was found; `applied` only when the result lies on the original by liesOff's test.
// Deterministic, and the same for any thread count.
RemeshAlignment findAlignment(const LoadedScene& original, const LoadedScene& remesh, int threads);

// Moves every primitive of `remesh` by `originalFromRemesh` (a similarity, perhaps mirrored:
// positions, normals, tangents, morph displacements; a mirror's triangles rewound to stay
// counter-clockwise), and composes it into the primitives' and skins' placements, so the writer
// puts the output back where the remesh lay, in the file's winding.
void applyAlignment(const glm::dmat4& originalFromRemesh, LoadedScene& remesh);

}  // namespace detail
}  // namespace uvp
