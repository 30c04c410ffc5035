// KHR_draco_mesh_compression for the reader. Internal.
#pragma once
#include <map>
#include <string>

namespace tinygltf {
class Model;
}

namespace uvp {
namespace detail {

// Decodes every primitive of `model` that carries KHR_draco_mesh_compression, in place: the
// accessors its extension names (and its indices) get the decoded data in a new buffer, as if
// the file had been written uncompressed, and the extension is removed from the primitive and
// from the model's extension lists. Everything after this reads the model as usual. Returns ""
// or the reason, naming the mesh and primitive.
// uvQuantum: for each accessor filled from a quantized Draco texture-coordinate attribute, the
// spacing of the grid its values lie on (Draco's range / (2^bits - 1)), in the accessor's units.
std::string decodeDracoPrimitives(tinygltf::Model& model, std::map<int, float>& uvQuantum);

}  // namespace detail
}  // namespace uvp
