// Pairing: which original primitive(s) each remeshed primitive came from.
#pragma once
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "uvpreserve/mesh.h"
#include "uvpreserve/surface_index.h"

namespace uvp {

enum class PairingRule { Explicit, ByName, ByOrder, ByGeometry, None };

struct Pairing {
  size_t remesh = 0;                 // index into the remesh's primitives
  std::vector<size_t> originals;     // indices into the original's primitives (empty: unmatched)
  PairingRule rule = PairingRule::None;
  double meanDistance = 0.0;         // mean sample distance to the chosen surface
  // Of `originals`, how many no rule paired with any remesh primitive and were joined to this one
  // because its vertices lie on them (a merged scene, an object joined under one part's name).
  size_t joined = 0;
};

struct PairingOptions {
  // --pair REMESH_NAME=ORIGINAL_NAME: names are node or mesh names.
  std::vector<std::pair<std::string, std::string>> explicitPairs;
  size_t geometrySamples = 256;      // remesh vertices sampled for ByGeometry
  int threads = 1;                   // for building the originals' spatial indices; 0: all hardware threads
};

// Rules, in order: explicit pairs; same node or mesh name; same order when the primitive counts
// match; else by geometry. A remeshed primitive whose samples lie over several original
// primitives (a remesher that merged the scene) is paired with all of them: the transfer then
// gives each triangle the material of the surface it lies on. Then an original that no rule
// paired with any remesh primitive joins each non-explicit pairing whose remesh vertices lie on
// it, clearly closer to it than to the surface already paired (Pairing::joined): so a scene of
// many parts merged into one remesh, or joined under one part's name, keeps every part.
std::vector<Pairing> pairPrimitives(const std::vector<MeshPrimitive>& originals,
                                    const std::vector<MeshPrimitive>& remeshed,
                                    const PairingOptions& options);

// The same, also handing over the spatial index it built over each original primitive's
// triangles (indices[i] for originals[i]; null where it needed none), for later stages over
// the same triangles (SurfaceIndex::sameTriangles) to reuse.
std::vector<Pairing> pairPrimitives(const std::vector<MeshPrimitive>& originals,
                                    const std::vector<MeshPrimitive>& remeshed, const PairingOptions& options,
                                    std::vector<std::shared_ptr<const SurfaceIndex>>& indices);

const char* pairingRuleName(PairingRule rule);

}  // namespace uvp
