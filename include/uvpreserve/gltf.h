// Reading glTF scenes into world-space primitives, and writing the result.
// The only stage that knows glTF; tinygltf stays behind src/gltf_*.cpp.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "uvpreserve/mesh.h"
#include "uvpreserve/status.h"

namespace uvp {

// The parsed document, kept so the writer can carry materials, images, nodes and
// everything else over. Opaque outside src/ (it wraps a tinygltf::Model).
struct Document;

struct LoadOptions {
  bool allowExternalUris = false;  // allow absolute URIs and URIs leaving the input's folder
};

struct LoadedScene {
  std::string path;                                  // the file it came from (for messages)
  std::shared_ptr<const Document> document;
  std::vector<MeshPrimitive> primitives;             // every triangle primitive instance, world space
  std::vector<MaterialInfo> materials;               // one per document material
  std::vector<std::string> warnings;                 // skipped primitives, unsupported modes, ...
  std::vector<std::string> filesRead;                // the file itself, external buffers and images
};

// Loads a .glb or .gltf file. On failure returns a Status naming the file and the reason.
Status loadScene(const std::string& path, const LoadOptions& options, LoadedScene& out);

// Loads from memory. baseDir resolves external URIs ("" refuses them); name is used in messages.
Status loadSceneFromMemory(const unsigned char* data, size_t size, const std::string& baseDir,
                           const std::string& name, const LoadOptions& options, LoadedScene& out);

// One primitive of the output, in world space; the writer moves it back into the local space
// of the remesh node it belongs to.
struct OutputPrimitive {
  int remeshNode = -1;                // node index in the remesh document
  int remeshMesh = -1;                // mesh index in the remesh document
  int remeshPrimitive = -1;           // primitive index in that mesh
  glm::dmat4 worldFromLocal{1.0};     // that node's world transform
  std::vector<glm::vec3> positions;   // world space
  std::vector<glm::vec3> normals;     // world space; empty to omit
  std::vector<glm::vec2> uvs;         // TEXCOORD_0; empty when none could be transferred
  std::vector<uint32_t> indices;      // 3 per triangle, counter-clockwise in world space
  int material = -1;                  // material index in the ORIGINAL document, -1 for none
};

struct WriteOptions {
  std::string generator = "gltf-uvpreserve";
};

// Writes the remesh's scene (nodes, names, extras, cameras) with its mesh primitives replaced by
// `primitives`, and the original's materials, textures, samplers and images (bytes unchanged).
// .glb or .gltf (+ .bin and image files beside it) by the extension of `path`.
// Written to a temporary file in the same folder and renamed: never a half-written output.
Status writeScene(const std::string& path, const LoadedScene& original, const LoadedScene& remesh,
                  const std::vector<OutputPrimitive>& primitives, const WriteOptions& options);

// Same, into memory (GLB bytes).
Status writeSceneGlbToMemory(const LoadedScene& original, const LoadedScene& remesh,
                             const std::vector<OutputPrimitive>& primitives,
                             const WriteOptions& options, std::vector<unsigned char>& out);

}  // namespace uvp
