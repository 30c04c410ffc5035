// Plain, glTF-free geometry structs shared by every stage.
#pragma once
#include <glm/glm.hpp>
#include <glm/gtc/type_precision.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace uvp {

// One glTF primitive instance, flattened into world space: a triangle list. (World space as the
// scene was read: the file's world coordinates less LoadedScene::origin, which is (0, 0, 0)
// unless the scene was read near itself, gltf.h's LoadOptions.)
// The loader fills it; nothing downstream knows about glTF types.
// KHR_materials_variants: the material a primitive is drawn with under some of the document's
// variants (indices into its root "variants" list).
struct VariantMapping {
  int material = -1;
  std::vector<int> variants;
  bool operator==(const VariantMapping& o) const { return material == o.material && variants == o.variants; }
};

struct MeshPrimitive {
  std::string nodeName;   // name of the node that instances the mesh ("" if unnamed)
  std::string meshName;   // name of the glTF mesh ("" if unnamed)
  int node = -1;          // node index in the source document
  int mesh = -1;          // mesh index in the source document
  int primitive = -1;     // primitive index inside that mesh
  int gpuInstance = -1;   // its EXT_mesh_gpu_instancing instance (LoadOptions::expandGpuInstances), -1 for none
  std::vector<glm::vec3> positions;  // world space
  std::vector<glm::vec3> normals;    // world space, unit length; empty when absent
  std::vector<glm::vec2> uvs;        // TEXCOORD_0 as stored (raw); empty when absent
  // The spacing of the grid TEXCOORD_0 was stored on, in the units of `uvs`: a quantized file's
  // (KHR_mesh_quantization integers: 1 / 65535 for normalized 16-bit ones; Draco's quantization:
  // its range / (2^bits - 1)); 0 for floats. The refinement does not chase differences finer
  // than one step of it (TransferOptions::groupUVQuantum).
  float uvQuantum = 0;
  // TEXCOORD_1, TEXCOORD_2, ... as stored (uvSets[k] is TEXCOORD_(k + 1), one per position): the
  // sets a material may sample besides the first (lightmaps, ambient occlusion).
  std::vector<std::vector<glm::vec2>> uvSets;
  // COLOR_0 as RGBA (alpha 1 where it is stored as RGB), one per position; empty when absent.
  std::vector<glm::vec4> colors;
  bool colorAlpha = false;  // COLOR_0 is stored with alpha (VEC4)
  // TANGENT, world space: xyz unit length, w = +1 or -1 (the bitangent is w * cross(normal,
  // xyz), the sign taking a mirroring node transform into account); empty when absent.
  std::vector<glm::vec4> tangents;
  // Skinning: JOINTS_0 (indices into the skin's joints) and WEIGHTS_0, one per position, as
  // stored (the first set: up to 4 influences); empty when absent. joints1 / weights1: JOINTS_1
  // and WEIGHTS_1 (influences 5 to 8), empty when absent. `skin` is the instancing node's skin
  // (an index into LoadedScene::skins), -1 for none.
  std::vector<glm::u16vec4> joints, joints1;
  std::vector<glm::vec4> weights, weights1;
  int skin = -1;
  // Morph targets: per target, the POSITION displacement of each vertex (world space: through the
  // node's linear transform), and the NORMAL displacement when every target has one (empty
  // otherwise; through the inverse transpose of that transform, as normals are, but not made unit
  // length: a node's scale s divides them by s, so compare two files' through the transposes of
  // their transforms, which give back the values stored). Empty when the primitive has no targets.
  std::vector<std::vector<glm::vec3>> morphPositions, morphNormals;
  std::vector<uint32_t> indices;     // 3 per triangle, counter-clockwise in world space
  int material = -1;                 // material index in the source document, -1 for none
  std::vector<VariantMapping> variants;  // KHR_materials_variants mappings; empty when none
  glm::dmat4 worldFromLocal{1.0};    // the node's world transform (skinned: its skin's worldFromBind)
  bool windingFlipped = false;       // true when det(worldFromLocal) < 0 and the loader swapped winding

  size_t triangleCount() const { return indices.size() / 3; }
  // "node 'Foo' mesh 'Bar' primitive 0" for messages.
  std::string label() const;
};

// What a renderer needs to know about a material to measure texel error.
struct MaterialInfo {
  std::string name;
  int baseColorWidth = 0;   // 0 when the material has no decodable base-colour texture
  int baseColorHeight = 0;
  bool repeatU = true;      // sampler wrapS == REPEAT (also true for MIRRORED_REPEAT? no: only REPEAT)
  bool repeatV = true;
  // KHR_texture_transform on the base-colour texture, as a 3x3 matrix applied to UVs.
  bool hasTextureTransform = false;
  glm::dmat3 textureTransform{1.0};
  // Some texture of the material (any slot, extensions included) samples TEXCOORD_0: a primitive
  // drawn with it needs TEXCOORD_0.
  bool samplesTexCoord0 = false;
};

}  // namespace uvp
