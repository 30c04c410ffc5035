// KHR_draco_mesh_compression for the writer. Internal.
#pragma once
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace uvp {
namespace detail {

// One vertex attribute as the writer stores it (packed or strided values of one glTF
// component type), handed to the Draco encoder.
struct DracoAttributeInput {
  std::string name;  // the glTF semantic: POSITION, NORMAL, TEXCOORD_n, COLOR_n, TANGENT, JOINTS_n, ...
  const unsigned char* bytes = nullptr;
  size_t stride = 0;  // bytes from one vertex's values to the next
  int components = 0;
  int componentType = 0;  // TINYGLTF_COMPONENT_TYPE_*
  bool normalized = false;
  int quantizationBits = 0;  // Draco's quantization of a float attribute; 0: lossless
};

// One primitive as Draco data, and what its accessors must say: the decoder's point and
// triangle counts (Draco may split or drop vertices and drop degenerate triangles, so these are
// read back from the encoded data, as every viewer will decode it) and the decoded positions'
// bounds.
struct DracoPrimitive {
  std::vector<unsigned char> bytes;
  std::map<std::string, int> ids;  // semantic -> the Draco attribute's unique id
  size_t points = 0, triangles = 0;
  double positionMin[3] = {0, 0, 0}, positionMax[3] = {0, 0, 0};
};

// Encodes a triangle list with its attributes (one of them POSITION). By default with
// edgebreaker, which renumbers vertices and triangles; keepOrder (a primitive whose morph targets
// stay outside the Draco data, indexed like its vertices) encodes sequentially and checks that
// the decoded vertices and triangles are the input's, in the input's order.
// encodeSpeed / decodeSpeed: Draco's speed options, 0 (smallest) to 10. Returns "" or the reason.
std::string encodeDracoPrimitive(const std::vector<DracoAttributeInput>& attributes,
                                 const std::vector<uint32_t>& indices, size_t vertexCount, bool keepOrder,
                                 int encodeSpeed, int decodeSpeed, DracoPrimitive& out);

}  // namespace detail
}  // namespace uvp
