// Quantization (KHR_mesh_quantization) and compression (EXT_meshopt_compression) helpers for the
// writer, and the decoding for the reader. Internal; glTF-JSON-level only where it must be.
#pragma once
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace uvp {
namespace detail {

// Positions of one mesh in its node's local space become unsigned 16-bit integers q with
// local = offset + scale * q (a uniform scale, so normals need no correction).
struct PositionQuantization {
  glm::dvec3 offset{0.0};
  double scale = 1.0;
  int bits = 14;
};
PositionQuantization positionQuantization(const glm::dvec3& lo, const glm::dvec3& hi, int bits);
uint16_t quantizePosition(double value, double offset, const PositionQuantization& q);

// A unit normal as normalized signed integers of `bits` bits, stored in int8 (bits <= 8) or
// int16 components, the stored vector's length kept within the validator's unit tolerance.
void quantizeNormal(const glm::dvec3& n, int bits, int16_t out[3]);

// EXT_meshopt_compression's octahedral filter, for the normals of a compressed quantized output:
// two varying components per normal instead of three, which the attribute codec packs much tighter.
// octahedralBitsFor gives the filter's bits whose largest angular error is no larger than that of
// `normalBits`-bit x/y/z normals (quantizeNormal): normalBits + 1 up to 8 bits, + 2 above (the
// x/y/z lattice gains from 16-bit storage there); 0 when no filter bits are that precise (15, 16).
int octahedralBitsFor(int normalBits);
// Unit normals through the filter at `bits` (1..16; stride 4 up to 8 bits, else 8): for each one the
// code, among the encoder's and its 8 neighbours, whose decoded direction is closest. `filtered` is
// what the file stores, `decoded` what a reader gets back (meshopt_decodeFilterOct of it): signed
// normalized 8-bit (stride 4) or 16-bit (stride 8) x, y, z, then 0. Returns the stride.
size_t encodeOctahedralNormals(const std::vector<glm::dvec3>& normals, int bits, std::vector<unsigned char>& filtered,
                               std::vector<unsigned char>& decoded);

// UVs of one material become normalized unsigned 16-bit integers: uv = offset + scale * (q / 65535).
struct UvQuantization {
  bool quantized = false;
  glm::dvec2 offset{0.0}, scale{1.0};
  int bits = 12;
};
// Fewest bits whose step is <= 1/8 texel of a texture of `texels` (width, height) over `range`
// (per axis, in UV units); may exceed 16.
int uvBitsFor(const glm::dvec2& range, const glm::dvec2& texels);
UvQuantization uvQuantization(const glm::dvec2& lo, const glm::dvec2& hi, int bits);
uint16_t quantizeUv(double value, int axis, const UvQuantization& q);

// KHR_texture_transform of a textureInfo after UVs are dequantized by `q`: the existing transform
// T (may be null) composed with the dequantization D, T * D, as offset / rotation / scale.
nlohmann::json composeTextureTransform(const nlohmann::json* existing, const UvQuantization& q);

// Pixel size of encoded image bytes (PNG, JPEG, KTX2, WebP, and what stb reads); 0 x 0 when unknown.
void encodedImageSize(const std::vector<unsigned char>& bytes, int& width, int& height);

// EXT_meshopt_compression: the encoded bytes of one bufferView.
std::vector<unsigned char> encodeAttributes(const unsigned char* data, size_t count, size_t stride);
std::vector<unsigned char> encodeTriangles(const std::vector<uint32_t>& indices, size_t vertexCount);

// Decodes one compressed bufferView into `out` (count * stride bytes). mode: "ATTRIBUTES",
// "TRIANGLES" or "INDICES"; filter: "NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL".
// Returns "" or the reason.
std::string decodeMeshopt(const unsigned char* data, size_t size, size_t count, size_t stride,
                          const std::string& mode, const std::string& filter, unsigned char* out);

}  // namespace detail
}  // namespace uvp
