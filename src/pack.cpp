// Quantization and meshopt compression helpers (pack.h).
#include "pack.h"

#include <meshoptimizer.h>
#include <stb/stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace uvp {
namespace detail {

PositionQuantization positionQuantization(const glm::dvec3& lo, const glm::dvec3& hi, int bits) {
  PositionQuantization q;
  q.bits = bits;
  q.offset = lo;
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  const double levels = double((1u << bits) - 1u);
  q.scale = extent > 0.0 && std::isfinite(extent) ? extent / levels : 1.0;
  // The float the node transform stores is what a renderer multiplies by.
  q.scale = double(float(q.scale));
  if (q.scale <= 0.0) q.scale = 1.0;
  return q;
}

uint16_t quantizePosition(double value, double offset, const PositionQuantization& q) {
  const double levels = double((1u << q.bits) - 1u);
  const double v = std::round((value - offset) / q.scale);
  return uint16_t(std::clamp(v, 0.0, levels));
}

void quantizeNormal(const glm::dvec3& nIn, int bits, int16_t out[3]) {
  glm::dvec3 n = nIn;
  const double len = glm::length(n);
  n = (std::isfinite(len) && len > 1e-300) ? n / len : glm::dvec3(0.0, 0.0, 1.0);
  const int levels = (1 << (bits - 1)) - 1;  // 127 for 8 bits
  const int storage = bits <= 8 ? 127 : 32767;
  // Search the lattice around n * levels for the closest direction whose stored length is unit
  // within the validator's tolerance (the plain rounding can be 0.7% off at 8 bits).
  const glm::dvec3 base = glm::floor(n * double(levels));
  // Each component's stored code and decoded value depend on its own offset only: computed once
  // per axis and offset (4 x 3) instead of per candidate (64 x 3).
  int code[3][4];
  double value[3][4], square[3][4];
  // The offsets whose q is in range are contiguous (q grows with d): [first[k], last[k]], empty
  // when first > last. The search below walks those only, in the same order.
  int first[3], last[3];
  for (int k = 0; k < 3; ++k) {
    first[k] = 4, last[k] = -1;
    for (int d = 0; d < 4; ++d) {
      const double q = base[k] + double(d - 1);
      if (!(std::abs(q) > double(levels))) first[k] = std::min(first[k], d), last[k] = d;
      // q storage / levels is exactly the integer q when the two are equal (8 and 16 bits):
      // q storage is exact, and so is its quotient by levels. lround was a library call.
      code[k][d] = levels == storage ? int(q) : int(std::lround(q * storage / levels));
      value[k][d] = std::max(double(code[k][d]) / storage, -1.0);
      square[k][d] = value[k][d] * value[k][d];
    }
  }
  // A candidate off unit length by more than the tolerance scores 1 + its error above its angle
  // (and an angle is never below 0 by more than rounding): once any candidate of unit length
  // scores below 1, no such one can win, and neither its angle nor its exact length is needed.
  // Most of the 64 are such, and the writer spent most of its time scoring them. The rounded
  // lattice point, usually of unit length, gives that bound before the search (the search still
  // picks the first best candidate in its own order).
  // glm::length's own sum, (x x + y y) + z z, from the squares computed once:
  auto lengthOf = [&](int dx, int dy, int dz) { return std::sqrt((square[0][dx] + square[1][dy]) + square[2][dz]); };
  bool unitBelowOne = false;
  {
    int d[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      d[k] = int(std::round(n[k] * double(levels)) - base[k]) + 1;
      ok = ok && d[k] >= first[k] && d[k] <= last[k];
    }
    if (ok) {
      const double dl = lengthOf(d[0], d[1], d[2]);
      if (dl > 0.0 && !(std::abs(dl - 1.0) > 0.004)) {
        const glm::dvec3 decoded(value[0][d[0]], value[1][d[1]], value[2][d[2]]);
        unitBelowOne = 1.0 - glm::dot(decoded / dl, n) < 1.0;
      }
    }
  }
  double best = std::numeric_limits<double>::max();
  int bestC[3] = {0, 0, storage};
  for (int dx = first[0]; dx <= last[0]; ++dx)
    for (int dy = first[1]; dy <= last[1]; ++dy) {
      const double xy = square[0][dx] + square[1][dy];
      for (int dz = first[2]; dz <= last[2]; ++dz) {
        const double d2 = xy + square[2][dz];  // lengthOf's sum, (x x + y y) + z z
        const bool pruning = unitBelowOne || best < 1.0;
        // Clearly off unit length by the squared length alone (margins far above rounding).
        if (pruning && (d2 < 0.996 * 0.996 - 1e-9 || d2 > 1.004 * 1.004 + 1e-9)) continue;
        const double dl = std::sqrt(d2);
        if (dl <= 0.0) continue;
        const double lenErr = std::abs(dl - 1.0);
        if (lenErr > 0.004 && pruning) continue;
        const int c[3] = {code[0][dx], code[1][dy], code[2][dz]};
        const glm::dvec3 decoded(value[0][dx], value[1][dy], value[2][dz]);
        const double angle = 1.0 - glm::dot(decoded / dl, n);
        const double score = angle + (lenErr > 0.004 ? 1.0 + lenErr : 0.0);
        if (score < best) {
          best = score;
          std::copy(c, c + 3, bestC);
        }
      }
    }
  for (int k = 0; k < 3; ++k) out[k] = int16_t(bestC[k]);
}

int octahedralBitsFor(int normalBits) {
  if (normalBits < 1 || normalBits >= 15) return 0;
  return normalBits <= 8 ? normalBits + 1 : normalBits + 2;
}

template <typename T>
static void encodeOctahedral(const std::vector<glm::dvec3>& normals, int bits, T* filtered) {
  const size_t stride = 4 * sizeof(T);
  const double storage = double(std::numeric_limits<T>::max());
  const int limit = (1 << (bits - 1)) - 1;
  for (size_t v = 0; v < normals.size(); ++v) {
    glm::dvec3 n = normals[v];
    const double len = glm::length(n);
    n = (std::isfinite(len) && len > 1e-300) ? n / len : glm::dvec3(0.0, 0.0, 1.0);
    const float in[4] = {float(n.x), float(n.y), float(n.z), 0.0f};
    T code[4];
    meshopt_encodeFilterOct(code, 1, stride, bits, in);
    // The encoder rounds each octahedral coordinate on its own; a neighbouring code can decode
    // closer (the largest error at 8 bits drops from 1.2 to 0.73 degrees).
    T best[4] = {code[0], code[1], code[2], code[3]};
    double bestDot = -2.0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = int(code[0]) + dx, y = int(code[1]) + dy;
        if (x < -limit || x > limit || y < -limit || y > limit) continue;
        T candidate[4] = {T(x), T(y), code[2], code[3]};
        meshopt_decodeFilterOct(candidate, 1, stride);
        const glm::dvec3 d(candidate[0] / storage, candidate[1] / storage, candidate[2] / storage);
        const double dl = glm::length(d);
        if (!(dl > 0.0)) continue;
        const double dot = glm::dot(d / dl, n);
        if (dot > bestDot) {
          bestDot = dot;
          best[0] = T(x);
          best[1] = T(y);
        }
      }
    std::memcpy(filtered + 4 * v, best, sizeof(best));
  }
}

size_t encodeOctahedralNormals(const std::vector<glm::dvec3>& normals, int bits, std::vector<unsigned char>& filtered,
                               std::vector<unsigned char>& decoded) {
  bits = std::clamp(bits, 1, 16);
  const size_t stride = bits <= 8 ? 4 : 8;
  filtered.assign(normals.size() * stride, 0);
  if (stride == 4) encodeOctahedral(normals, bits, reinterpret_cast<int8_t*>(filtered.data()));
  else encodeOctahedral(normals, bits, reinterpret_cast<int16_t*>(filtered.data()));
  decoded = filtered;
  if (!normals.empty()) meshopt_decodeFilterOct(decoded.data(), normals.size(), stride);
  return stride;
}

int uvBitsFor(const glm::dvec2& range, const glm::dvec2& texels) {
  int bits = 1;
  for (int a = 0; a < 2; ++a) {
    const double steps = 8.0 * texels[a] * range[a];  // steps needed over the range
    if (!(steps > 1.0)) continue;
    bits = std::max(bits, int(std::ceil(std::log2(steps + 1.0) - 1e-12)));
  }
  return std::min(bits, 31);
}

UvQuantization uvQuantization(const glm::dvec2& lo, const glm::dvec2& hi, int bits) {
  UvQuantization q;
  q.quantized = true;
  q.bits = bits;
  q.offset = lo;
  const double levels = double((1u << bits) - 1u);
  for (int a = 0; a < 2; ++a) {
    const double range = hi[a] - lo[a];
    // q / 65535 spans [0, levels / 65535]: scale maps that back onto the range.
    q.scale[a] = range > 0.0 ? range * 65535.0 / levels : 1.0;
  }
  return q;
}

uint16_t quantizeUv(double value, int axis, const UvQuantization& q) {
  const double levels = double((1u << q.bits) - 1u);
  const double range = q.scale[axis] * levels / 65535.0;
  const double t = range > 0.0 ? (value - q.offset[axis]) / range : 0.0;
  const double step = std::round(std::clamp(t, 0.0, 1.0) * levels);
  // Stored so that stored / 65535 * scale = step / levels * range.
  return uint16_t(step);
}

nlohmann::json composeTextureTransform(const nlohmann::json* existing, const UvQuantization& q) {
  // T_e = Translate(o) * Rotate(r) * Scale(s); D = Translate(od) * Scale(sd).
  // T_e * D = Translate(o + R(s * od)) * Rotate(r) * Scale(s * sd)  (diagonal scales commute).
  double o[2] = {0.0, 0.0}, s[2] = {1.0, 1.0}, r = 0.0;
  nlohmann::json out = nlohmann::json::object();
  if (existing && existing->is_object()) {
    out = *existing;
    auto pair = [&](const char* key, double* v) {
      auto it = existing->find(key);
      if (it == existing->end() || !it->is_array() || it->size() != 2 || !(*it)[0].is_number() || !(*it)[1].is_number())
        return;
      v[0] = (*it)[0].get<double>();
      v[1] = (*it)[1].get<double>();
    };
    pair("offset", o);
    pair("scale", s);
    if (auto it = existing->find("rotation"); it != existing->end() && it->is_number()) r = it->get<double>();
  }
  // The rotation as the reader applies it (rows [cos sin; -sin cos], KhronosGroup/glTF#1563).
  const double c = std::cos(r), sn = std::sin(r);
  const double x = s[0] * q.offset.x, y = s[1] * q.offset.y;
  out["offset"] = {o[0] + c * x + sn * y, o[1] - sn * x + c * y};
  out["scale"] = {s[0] * q.scale.x, s[1] * q.scale.y};
  return out;
}

static uint32_t readU32(const unsigned char* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

void encodedImageSize(const std::vector<unsigned char>& bytes, int& width, int& height) {
  width = height = 0;
  const unsigned char* p = bytes.data();
  const size_t n = bytes.size();
  if (n == 0) return;
  int w = 0, h = 0, comp = 0;
  if (n <= size_t(std::numeric_limits<int>::max()) && stbi_info_from_memory(p, int(n), &w, &h, &comp)) {
    width = w;
    height = h;
    return;
  }
  static const unsigned char kKtx2[12] = {0xAB, 'K', 'T', 'X', ' ', '2', '0', 0xBB, '\r', '\n', 0x1A, '\n'};
  uint64_t w64 = 0, h64 = 0;
  if (n >= 28 && std::memcmp(p, kKtx2, 12) == 0) {
    w64 = readU32(p + 20);
    h64 = readU32(p + 24);
  } else if (n >= 30 && std::memcmp(p, "RIFF", 4) == 0 && std::memcmp(p + 8, "WEBP", 4) == 0) {
    const unsigned char* d = p + 20;
    if (std::memcmp(p + 12, "VP8 ", 4) == 0 && d[3] == 0x9D && d[4] == 0x01 && d[5] == 0x2A) {
      w64 = (d[6] | d[7] << 8) & 0x3FFF;
      h64 = (d[8] | d[9] << 8) & 0x3FFF;
    } else if (std::memcmp(p + 12, "VP8L", 4) == 0 && d[0] == 0x2F) {
      const uint32_t b = readU32(d + 1);
      w64 = (b & 0x3FFF) + 1;
      h64 = ((b >> 14) & 0x3FFF) + 1;
    } else if (std::memcmp(p + 12, "VP8X", 4) == 0) {
      w64 = (d[4] | d[5] << 8 | d[6] << 16) + 1;
      h64 = (d[7] | d[8] << 8 | d[9] << 16) + 1;
    }
  }
  if (w64 > 0 && h64 > 0 && w64 <= 1u << 30 && h64 <= 1u << 30) {
    width = int(w64);
    height = int(h64);
  }
}

// The formats EXT_meshopt_compression specifies: attributes version 0 (header byte 0xa0) and
// triangles version 1 (header byte 0xe1; version 0 streams decode too but the extension does not
// allow them). The library keeps the version in a global; setting it before each call keeps the
// output independent of what else in the process uses meshoptimizer.
std::vector<unsigned char> encodeAttributes(const unsigned char* data, size_t count, size_t stride) {
  meshopt_encodeVertexVersion(0);
  std::vector<unsigned char> out(meshopt_encodeVertexBufferBound(count, stride));
  out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), data, count, stride));
  return out;
}

std::vector<unsigned char> encodeTriangles(const std::vector<uint32_t>& indices, size_t vertexCount) {
  meshopt_encodeIndexVersion(1);
  std::vector<unsigned char> out(meshopt_encodeIndexBufferBound(indices.size(), vertexCount));
  out.resize(meshopt_encodeIndexBuffer(out.data(), out.size(), indices.data(), indices.size()));
  return out;
}

std::string decodeMeshopt(const unsigned char* data, size_t size, size_t count, size_t stride,
                          const std::string& mode, const std::string& filter, unsigned char* out) {
  int rc = 0;
  if (mode == "ATTRIBUTES") {
    if (stride == 0 || stride % 4 != 0 || stride > 256) return "ATTRIBUTES byteStride must be a multiple of 4 up to 256";
    rc = meshopt_decodeVertexBuffer(out, count, stride, data, size);
  } else if (mode == "TRIANGLES") {
    if (stride != 2 && stride != 4) return "TRIANGLES byteStride must be 2 or 4";
    if (count % 3 != 0) return "TRIANGLES count must be a multiple of 3";
    rc = meshopt_decodeIndexBuffer(out, count, stride, data, size);
  } else if (mode == "INDICES") {
    if (stride != 2 && stride != 4) return "INDICES byteStride must be 2 or 4";
    rc = meshopt_decodeIndexSequence(out, count, stride, data, size);
  } else {
    return "unknown mode '" + mode + "'";
  }
  if (rc != 0) return "the compressed data is malformed (meshoptimizer error " + std::to_string(rc) + ")";
  if (filter == "NONE" || filter.empty()) return "";
  if (mode != "ATTRIBUTES") return "filter " + filter + " needs mode ATTRIBUTES";
  if (filter == "OCTAHEDRAL") {
    if (stride != 4 && stride != 8) return "OCTAHEDRAL byteStride must be 4 or 8";
    meshopt_decodeFilterOct(out, count, stride);
  } else if (filter == "QUATERNION") {
    if (stride != 8) return "QUATERNION byteStride must be 8";
    meshopt_decodeFilterQuat(out, count, stride);
  } else if (filter == "EXPONENTIAL") {
    if (stride % 4 != 0) return "EXPONENTIAL byteStride must be a multiple of 4";
    meshopt_decodeFilterExp(out, count, stride);
  } else {
    return "unsupported filter '" + filter + "'";
  }
  return "";
}

}  // namespace detail
}  // namespace uvp
