// gltf.h -- reading glTF scenes into world-space primitives (mesh.h), and writing the result.
// The only stage that knows glTF; tinygltf stays behind src/gltf_*.cpp, so including this pulls
// in no glTF library. Every function returns a Status (status.h): InvalidInput for unreadable or
// invalid files, Unsupported for required extensions it cannot handle, OutputFailed for writes;
// the message is one line naming the file. Nothing is printed; input files are never modified.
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
  // EXT_mesh_gpu_instancing: read each instance of a node as a primitive instance of its own
  // (MeshPrimitive::gpuInstance), as for the original, whose instances a remesh may hold as
  // realized geometry; otherwise (the default) the node alone, at its own transform.
  bool expandGpuInstances = false;
  // Where world space is measured from: the primitives' positions, their worldFromLocal and the
  // skins' worldFromBind are the file's world coordinates less this point (LoadedScene::origin).
  // Float positions are as precise as the model is far from (0, 0, 0): a scan geo-referenced by
  // its root node at 5,000,000 would be read on a 0.5 grid. Two scenes compared with each other
  // (an original and its remesh) must be read at one origin.
  glm::dvec3 origin{0.0};
  // Instead of `origin`: near the scene itself, where it lies far from (0, 0, 0) (its bounds'
  // centre more than 16 times their diagonal away), else (0, 0, 0). convertScenes reads the
  // original this way and the remesh at the original's origin.
  bool originNearScene = false;
};

// A node animation of a file: its channels that move nodes (translation, rotation, scale) or
// their meshes' morph target weights, decoded when the file is read (the buffers are freed
// after loading). The output carries the remesh's (its node hierarchy is the output's).
struct NodeAnimation {
  struct Sampler {
    std::vector<float> input;   // key times in seconds, non-decreasing
    std::vector<float> output;  // per key `components` values (3x with CUBICSPLINE: in-tangent, value, out-tangent)
    int components = 3;         // 3: translation, scale; 4: rotation (x, y, z, w); weights: the target count
    std::string interpolation = "LINEAR";  // LINEAR, STEP or CUBICSPLINE
  };
  struct Channel {
    int sampler = -1;  // into samplers
    int node = -1;     // node index in the file
    std::string path;  // "translation", "rotation", "scale" or "weights" (of the node's mesh's morph targets)
  };
  std::string name;
  std::vector<Sampler> samplers;
  std::vector<Channel> channels;
  size_t fileIndex = 0;  // the animation's index in the file
};

// A skin of a file, decoded when it is read: its joints (node indices), skeleton root and
// inverse bind matrices (one per joint; empty: identities, as glTF defines).
struct SkinInfo {
  std::string name;
  std::vector<int> joints;
  int skeleton = -1;
  std::vector<glm::mat4> inverseBind;
  size_t fileIndex = 0;  // the skin's index in the file
  // At rest a renderer draws a skinned vertex at sum_j weight_j * joint_j's world transform *
  // inverseBind_j * position, and ignores the mesh node's own transform. When that product is
  // one matrix for every joint the meshes weight (a file exported in its bind pose, or one whose
  // inverse bind matrices hold a position dequantization, as gltfpack's and ours do), the mesh's
  // world placement is that matrix: restUniform, worldFromBind. Otherwise (a posed file) the
  // reader places the mesh by its node transform, and the writer keeps its positions as floats.
  bool restUniform = false;
  glm::dmat4 worldFromBind{1.0};
};

// A node's EXT_mesh_gpu_instancing instances, decoded: one translation, rotation (x, y, z, w)
// and scale per instance (identity where the file leaves one out), applied before the node's
// own transform.
struct GpuInstances {
  int node = -1;  // node index in the file
  std::vector<glm::vec3> translation, scale;
  std::vector<glm::vec4> rotation;
};

struct LoadedScene {
  std::string path;                                  // the file it came from (for messages)
  std::shared_ptr<const Document> document;
  std::vector<MeshPrimitive> primitives;             // every triangle primitive instance, world space (less origin)
  glm::dvec3 origin{0.0};                            // the world point (0, 0, 0) stands for (LoadOptions::origin)
  std::vector<MaterialInfo> materials;               // one per document material
  std::vector<std::string> warnings;                 // skipped primitives, unsupported modes, ...
  std::vector<std::string> filesRead;                // the file itself, external buffers and images
  std::vector<NodeAnimation> animations;             // with at least one node channel each
  std::vector<SkinInfo> skins;                       // the usable ones (MeshPrimitive::skin indexes these)
  std::vector<GpuInstances> gpuInstances;            // every mesh node's readable EXT_mesh_gpu_instancing
};

// loadScene: reads a .glb or .gltf file, its external buffers and images (resolved against its
// folder; absolute URIs and URIs leaving it only with options.allowExternalUris), checks it and
// flattens every triangle primitive instance into world space (strips and fans as triangles).
// Compressed geometry is decoded first: EXT_meshopt_compression bufferViews and
// KHR_draco_mesh_compression primitives (the Draco data fills the accessors it names).
// A file named .obj (Wavefront OBJ, with its MTL libraries and textures) or .ply is read as the
// glTF document it stands for (one node per OBJ object or per PLY file, polygons triangulated),
// and the document the output is written from is that one.
// Returns: success with `out` filled (out.filesRead: the file, then buffers, MTL libraries and
// images read); on failure a Status naming the file and the reason (a file of another format,
// an STL or FBX, is named as such).
Status loadScene(const std::string& path, const LoadOptions& options, LoadedScene& out);

// loadSceneFromMemory: the same from bytes in memory (a .glb, .gltf JSON, or OBJ or PLY text when
// `name` ends in .obj or .ply). baseDir resolves external URIs ("" refuses them: InvalidInput;
// an OBJ's MTL libraries are then left out with a warning); name stands for the file in messages
// and in out.path. The bytes are only read during the call.
Status loadSceneFromMemory(const unsigned char* data, size_t size, const std::string& baseDir,
                           const std::string& name, const LoadOptions& options, LoadedScene& out);

// One primitive of the output, in world space; the writer moves it back into the local space
// of the remesh node it belongs to.
struct OutputPrimitive {
  int remeshNode = -1;                // node index in the remesh document
  int remeshMesh = -1;                // mesh index in the remesh document
  int remeshPrimitive = -1;           // primitive index in that mesh
  glm::dmat4 worldFromLocal{1.0};     // that node's world transform (skinned: the skin's worldFromBind)
  std::vector<glm::vec3> positions;   // world space
  std::vector<glm::vec3> normals;     // world space; empty to omit
  std::vector<glm::vec2> uvs;         // TEXCOORD_0; empty when none could be transferred
  std::vector<std::vector<glm::vec2>> uvSets;  // TEXCOORD_1, ...: each one per position
  std::vector<glm::vec4> colors;      // COLOR_0 (RGBA), one per position; empty to omit
  bool colorAlpha = false;            // write COLOR_0 with its alpha (VEC4), else as RGB
  std::vector<glm::vec4> tangents;    // TANGENT, world space (as MeshPrimitive's); empty to omit
  // JOINTS_0 / WEIGHTS_0, one per position (weights summing to 1, joints distinct where weighted),
  // and the skin (LoadedScene::skins of the remesh, or of the original with skinFromOriginal)
  // the node is bound to; empty / -1 when not skinned. A renderer ignores a skinned node's
  // transform, so quantized positions take their dequantization from the skin's inverse bind
  // matrices (one grid per skin); a skin that is not SkinInfo::restUniform keeps float positions.
  // joints1 / weights1: JOINTS_1 / WEIGHTS_1, influences 5 to 8 (the weights of both sets sum to
  // 1), empty when no vertex has more than 4.
  std::vector<glm::u16vec4> joints, joints1;
  std::vector<glm::vec4> weights, weights1;
  int skin = -1;
  // The skin is the ORIGINAL's (LoadedScene::skins of the original; the writer brings its
  // skeleton, the joints and their ancestors, into the output's scene with the animations that
  // move it); worldFromLocal is then the original mesh's placement (its worldFromLocal), the skin's bind space.
  bool skinFromOriginal = false;
  // The morph targets, carried (MeshPrimitive's, one per position each, world space); empty
  // when none. They are the remesh's, or, with morphFromOriginalNode >= 0, those of the mesh of
  // that ORIGINAL node (the writer then takes its default weights and the original's
  // animations of them).
  std::vector<std::vector<glm::vec3>> morphPositions, morphNormals;
  int morphFromOriginalNode = -1;
  std::vector<uint32_t> indices;      // 3 per triangle, counter-clockwise in world space
  int material = -1;                  // material index in the ORIGINAL document, -1 for none
  // KHR_materials_variants mappings, materials and variants of the ORIGINAL document (whose root
  // variants list the writer then copies); empty when none.
  std::vector<VariantMapping> variants;
};

struct WriteOptions {
  std::string generator = "gltf-uvpreserve";
  // KHR_mesh_quantization (the CLI's default; -noq turns it off): positions as 16-bit integers
  // dequantized by the mesh node's transform, normals as normalized 8/16-bit integers, UVs as
  // normalized 16-bit integers dequantized by KHR_texture_transform on the material's textures.
  bool quantize = false;
  int positionBits = 14;  // 1..16
  int normalBits = 8;     // 1..16
  int uvBits = 0;         // 1..16; 0: the fewest bits whose step is <= 1/8 texel of the largest
                          // texture the material samples (at least 12 without a texture)
  // EXT_meshopt_compression of vertex and index buffers (the CLI's -c), with a fallback buffer.
  // With quantize, normals go through its OCTAHEDRAL filter at bits whose largest angular error
  // is no larger than normalBits-bit x/y/z normals' (normalBits + 1 up to 8, + 2 above; x/y/z
  // at 15 and 16), read back as normalized 8-bit (up to 8 filter bits) or 16-bit integers.
  bool compress = false;
  // KHR_draco_mesh_compression (the CLI's --draco), for viewers that decode Draco but not
  // EXT_meshopt_compression (Android's Scene Viewer, several engines' importers): each
  // primitive's attributes and triangles as one Draco mesh (edgebreaker, which renumbers its
  // vertices and triangles), required, without a fallback. Its accessors are floats (joints stay
  // integers) and KHR_mesh_quantization is not used: with quantize, Draco quantizes positions to
  // positionBits over the primitive's bounds, normals octahedrally as precisely as normalBits
  // x/y/z, TEXCOORD_0 to uvBits (0: the fewest for 1/8 texel of the largest texture over the
  // primitive's UV range) and colours to 10 bits; TEXCOORD_1 and up, tangents and weights stay
  // lossless; without quantize everything is lossless. Morph targets stay plain accessors (their
  // primitives are encoded sequentially, which keeps the vertex order). Excludes compress.
  bool draco = false;
  // Vertices whose stored attributes are byte-for-byte equal (after quantization) become one, and
  // triangles that collapse with them are dropped; the ConvertOptions::optimize switch (the CLI's
  // --no-optimize) turns this off with the rest of the optimization.
  bool weldStored = true;
  // With weldStored: order every primitive's triangles and vertices (meshoptimizer's vertex
  // cache, overdraw and fetch order) on the stored vertices, even where nothing merged. For a
  // caller that welded but did not order them (convertFiles and convertBuffers with quantize:
  // quantization always merges some, and the order made before it would be made again).
  bool orderStored = false;
  // meshoptimizer's overdraw ordering after the vertex-cache order: the cache efficiency may
  // degrade by at most this factor (meshopt_optimizeOverdraw's threshold); 0 turns it off. Used by
  // the optimization (ConvertOptions::optimize) and by the writer's re-order after weldStored.
  double overdrawThreshold = 1.05;
  // Threads for the per-vertex work (the normals' quantization: a search of the nearest
  // lattice directions); 0: all hardware threads. The file is the same for any count.
  int threads = 1;
};

// What the writer stored: vertices and triangles summed over the output primitives (after
// WriteOptions::weldStored merged the vertices quantization made equal).
struct WrittenGeometry {
  size_t vertices = 0, triangles = 0;
  std::vector<size_t> primitiveVertices, primitiveTriangles;  // per output primitive, same order
};

// Writes the remesh's scene (nodes, names, extras, cameras, node animations, GPU instances)
// with its mesh primitives replaced by `primitives` (their skins and morph targets with them;
// an original's skin brings its skeleton and the animation channels that move it), and the
// original's materials, textures, samplers and images (bytes unchanged). What it leaves out:
// notCarried.
// .glb or .gltf (+ .bin and image files beside it) by the extension of `path`.
// Written to a temporary file in the same folder and renamed: never a half-written output.
Status writeScene(const std::string& path, const LoadedScene& original, const LoadedScene& remesh,
                  const std::vector<OutputPrimitive>& primitives, const WriteOptions& options,
                  WrittenGeometry* written = nullptr);

// notCarried: what of the two inputs the output `primitives` (as convertScenes makes them) will
// not hold once written, one message per file and kind, naming the file. writeScene writes the
// remesh's node hierarchy with its node animations, skins and morph targets, and the new
// geometry with the original's materials; where the output is bound to a skin of the original,
// that skin's skeleton comes along with the original's animation channels that move it, and
// where it carries the original's morph targets, the original's animations of their weights.
// Not carried: the original's other animations, skins and morph targets, the remesh's
// animation channels that target no node (KHR_animation_pointer), influences beyond 8
// (JOINTS_2 / WEIGHTS_2 and on) and the remesh's EXT_mesh_gpu_instancing instances that are
// unreadable or on a skinned mesh (each such node is written once, at its own transform); the
// others are written on the node holding the output mesh. Empty when there is nothing of the kind.
std::vector<std::string> notCarried(const LoadedScene& original, const LoadedScene& remesh,
                                    const std::vector<OutputPrimitive>& primitives);

// One file of an output, in memory: the path it goes to and its bytes.
struct OutputFile {
  std::string path;
  std::vector<unsigned char> bytes;
};

// buildSceneFiles: the files writeScene would write, in memory, nothing on disk: a .glb is one
// file; a .gltf is its .bin and images (named as writeScene names them), then the .gltf, last.
// Returns as writeScene, with `files` empty on failure.
Status buildSceneFiles(const std::string& path, const LoadedScene& original, const LoadedScene& remesh,
                       const std::vector<OutputPrimitive>& primitives, const WriteOptions& options,
                       std::vector<OutputFile>& files, WrittenGeometry* written = nullptr);

// writeFilesAtomically: writes every file to a temporary beside it ("PATH.tmp-PID"), and only
// once all of them are written renames them into place, in order (put the file that names the
// others last). A write failure (missing folder, no permission, full disk) removes the
// temporaries and leaves every target as it was; OutputFailed names the file.
Status writeFilesAtomically(const std::vector<OutputFile>& files);

// writeSceneGlbToMemory: the same, as GLB bytes in `out` (replaced); nothing touches the disk.
// Returns OutputFailed when the scene cannot be assembled (e.g. an image's bytes are missing).
Status writeSceneGlbToMemory(const LoadedScene& original, const LoadedScene& remesh,
                             const std::vector<OutputPrimitive>& primitives,
                             const WriteOptions& options, std::vector<unsigned char>& out,
                             WrittenGeometry* written = nullptr);

}  // namespace uvp
