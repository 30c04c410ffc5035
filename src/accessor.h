// The one glTF accessor reader (internal). Every vertex attribute and index buffer goes through
// it, so strides, normalized integers, sparse substitution and bounds checks live in one place.
// Implemented in gltf_read.cpp; only src/gltf_*.cpp, src/draco_read.cpp and the tests include this.
#pragma once
#include <tiny_gltf.h>

#include <cstdint>
#include <string>
#include <vector>

namespace uvp {

// Reads accessor `accessor` of `model` into `out`: count * components values, element after
// element (components = 1 for SCALAR, 2 for VEC2, ..., 16 for MAT4; matrix column padding is
// removed).
//
// `expectedType` is the accessor type the caller needs (TINYGLTF_TYPE_SCALAR, _VEC2, ...);
// another type is an error.
//
// T = float: FLOAT as stored; BYTE / UNSIGNED_BYTE / SHORT / UNSIGNED_SHORT either normalized
//   per the glTF spec (u8 c/255, u16 c/65535, s8 max(c/127, -1), s16 max(c/32767, -1)) or, when
//   not normalized, converted to float unchanged; UNSIGNED_INT converted to float.
// T = uint32_t: UNSIGNED_BYTE / UNSIGNED_SHORT / UNSIGNED_INT, not normalized (indices).
//
// Handles bufferView.byteStride (0 = tightly packed), accessors without a bufferView (zeros) and
// sparse accessors (applied on top). Every offset is bounds-checked against its bufferView and
// buffer; sparse indices must be < count.
//
// Returns false and sets `error` to a one-line reason naming the accessor ("accessor 3: ...",
// no file name) on invalid input; `out` is then unspecified.
// Bytes of one component of a glTF 2.0 accessor component type (BYTE .. FLOAT); 0 for any other
// value (INT and DOUBLE are not accessor component types).
size_t accessorComponentSize(int componentType);

template <typename T>
bool readAccessor(const tinygltf::Model& model, int accessor, int expectedType, std::vector<T>& out,
                  std::string& error);

extern template bool readAccessor<float>(const tinygltf::Model&, int, int, std::vector<float>&,
                                         std::string&);
extern template bool readAccessor<uint32_t>(const tinygltf::Model&, int, int,
                                            std::vector<uint32_t>&, std::string&);

}  // namespace uvp
