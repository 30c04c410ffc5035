// Reading glTF into world-space triangle lists.
//
// The order matters for safety: the container (GLB header or JSON text) is checked first, then a
// pre-check on our own parse of the JSON (required extensions, URIs, buffer and bufferView sizes)
// runs before tinygltf allocates buffers or opens files, because tinygltf 2.7 trusts several of
// those values (it reads images through unchecked bufferView ranges, falls back to the current
// directory for files, and its GLB chunk check is off by the chunk header). tinygltf then loads
// with guarded file callbacks and an image callback that keeps the encoded bytes. After that every
// index the rest of the pipeline follows is validated, and accessors are decoded by one reader.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <tuple>
#include <type_traits>

#include <stb/stb_image.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "accessor.h"
#include "document.h"
#include "draco_read.h"
#include "mesh_files.h"
#include "pack.h"
#include "release.h"
#include "uvpreserve/gltf.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace uvp {

// ------------------------------------------------------------------------------------------------
// Messages

// tinygltf joins its errors with newlines; a Status message is one line.
static std::string oneLine(const std::string& text) {
  std::string out;
  bool pendingBreak = false;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      pendingBreak = true;
      continue;
    }
    if (pendingBreak && !out.empty()) out += "; ";
    pendingBreak = false;
    out += c;
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';' || out.back() == '.'))
    out.pop_back();
  return out;
}

static Status invalid(const std::string& file, const std::string& reason) {
  return Status::error(ErrorKind::InvalidInput, file + ": " + oneLine(reason));
}

// URIs can be megabytes long (data URIs) or hostile; messages quote at most a short prefix.
static std::string shortQuote(const std::string& text) {
  const size_t kMax = 120;
  if (text.size() <= kMax) return "'" + text + "'";
  return "'" + text.substr(0, kMax) + "...'";
}

std::string MeshPrimitive::label() const {
  std::string out;
  auto part = [&out](const char* what, const std::string& name, int index) {
    if (name.empty() && index < 0) return;
    if (!out.empty()) out += ' ';
    out += what;
    out += name.empty() ? " " + std::to_string(index) : " '" + name + "'";
  };
  part("node", nodeName, node);
  if (gpuInstance >= 0) part("instance", "", gpuInstance);
  part("mesh", meshName, mesh);
  if (primitive >= 0) part("primitive", "", primitive);
  return out.empty() ? "primitive" : out;
}

// ------------------------------------------------------------------------------------------------
// The accessor reader

namespace {
// Byte layout of one accessor element. Matrix columns start on 4-byte boundaries, so MAT2/MAT3
// of 1- and 2-byte components carry padding inside each element.
struct ElementLayout {
  int rows = 0;     // values per column (the vector size for SCALAR/VECn)
  int columns = 1;  // > 1 for matrices
  size_t componentSize = 0;
  size_t columnStride = 0;  // bytes from one column to the next
  size_t size = 0;          // bytes per element
  int components() const { return rows * columns; }
};
}  // namespace

size_t accessorComponentSize(int componentType) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;  // INT and DOUBLE are not glTF 2.0 accessor component types
  }
}

static const char* typeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "unknown";
  }
}

static bool elementLayout(int type, int componentType, ElementLayout& layout) {
  layout.componentSize = accessorComponentSize(componentType);
  if (layout.componentSize == 0) return false;
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: layout.rows = 1; break;
    case TINYGLTF_TYPE_VEC2: layout.rows = 2; break;
    case TINYGLTF_TYPE_VEC3: layout.rows = 3; break;
    case TINYGLTF_TYPE_VEC4: layout.rows = 4; break;
    case TINYGLTF_TYPE_MAT2: layout.rows = layout.columns = 2; break;
    case TINYGLTF_TYPE_MAT3: layout.rows = layout.columns = 3; break;
    case TINYGLTF_TYPE_MAT4: layout.rows = layout.columns = 4; break;
    default: return false;
  }
  const size_t columnBytes = size_t(layout.rows) * layout.componentSize;
  layout.columnStride = layout.columns > 1 ? (columnBytes + 3) & ~size_t(3) : columnBytes;
  layout.size = layout.columnStride * size_t(layout.columns);
  return true;
}

// [offset, offset + size) inside [0, limit), without overflow.
static bool rangeFits(uint64_t offset, uint64_t size, uint64_t limit) {
  return offset <= limit && size <= limit - offset;
}

// Bytes spanned by `count` elements of `elementSize` bytes placed `stride` bytes apart.
static bool spannedBytes(uint64_t count, uint64_t stride, uint64_t elementSize, uint64_t& span) {
  if (count == 0) {
    span = 0;
    return true;
  }
  if (count - 1 > (std::numeric_limits<uint64_t>::max() - elementSize) / stride) return false;
  span = (count - 1) * stride + elementSize;
  return true;
}

template <typename T>
static T decodeComponent(const unsigned char* p, int componentType, bool normalized) {
  // memcpy: glTF data is little-endian but not necessarily aligned for the host.
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? T(std::max(v / 127.0f, -1.0f)) : T(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      uint8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? T(v / 255.0f) : T(v);
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? T(std::max(v / 32767.0f, -1.0f)) : T(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? T(v / 65535.0f) : T(v);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return T(v);
    }
    default: {  // FLOAT; readAccessor only lets FLOAT reach here for T = float
      float v;
      std::memcpy(&v, p, 4);
      return T(v);
    }
  }
}

template <typename T>
static void decodeElement(const unsigned char* src, const ElementLayout& layout, int componentType,
                          bool normalized, T* dst) {
  for (int c = 0; c < layout.columns; ++c)
    for (int r = 0; r < layout.rows; ++r)
      dst[c * layout.rows + r] = decodeComponent<T>(
          src + size_t(c) * layout.columnStride + size_t(r) * layout.componentSize, componentType,
          normalized);
}

// The bytes of bufferView `index`, after checking the view lies inside its buffer.
static bool viewBytes(const tinygltf::Model& model, int index, const unsigned char*& data,
                      uint64_t& length, std::string& why) {
  if (index < 0 || size_t(index) >= model.bufferViews.size()) {
    why = "bufferView " + std::to_string(index) + " does not exist";
    return false;
  }
  const tinygltf::BufferView& view = model.bufferViews[size_t(index)];
  if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size()) {
    why = "bufferView " + std::to_string(index) + " refers to missing buffer " +
          std::to_string(view.buffer);
    return false;
  }
  const std::vector<unsigned char>& buffer = model.buffers[size_t(view.buffer)].data;
  if (!rangeFits(view.byteOffset, view.byteLength, buffer.size())) {
    why = "bufferView " + std::to_string(index) + " (offset " + std::to_string(view.byteOffset) +
          ", length " + std::to_string(view.byteLength) + ") exceeds buffer " +
          std::to_string(view.buffer) + " (" + std::to_string(buffer.size()) + " bytes)";
    return false;
  }
  data = buffer.data() + view.byteOffset;
  length = view.byteLength;
  return true;
}

template <typename T>
bool readAccessor(const tinygltf::Model& model, int accessorIndex, int expectedType,
                  std::vector<T>& out, std::string& error) {
  static_assert(std::is_same<T, float>::value || std::is_same<T, uint32_t>::value,
                "readAccessor reads float or uint32_t");
  const std::string name = "accessor " + std::to_string(accessorIndex);
  auto fail = [&](const std::string& why) {
    error = name + ": " + why;
    return false;
  };
  out.clear();
  if (accessorIndex < 0 || size_t(accessorIndex) >= model.accessors.size()) {
    error = name + " does not exist";
    return false;
  }
  const tinygltf::Accessor& a = model.accessors[size_t(accessorIndex)];
  if (a.type != expectedType)
    return fail(std::string("type is ") + typeName(a.type) + ", expected " +
                typeName(expectedType));
  ElementLayout layout;
  if (!elementLayout(a.type, a.componentType, layout))
    return fail("invalid componentType " + std::to_string(a.componentType));
  const bool smallInteger = layout.componentSize < 4;
  if (a.normalized && !smallInteger)
    return fail("normalized is only valid for 8- and 16-bit components");
  if (std::is_same<T, uint32_t>::value &&
      (a.normalized || a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
       a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE ||
       a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT))
    return fail("componentType " + std::to_string(a.componentType) +
                (a.normalized ? " (normalized)" : "") + " is not an unsigned integer type");

  const uint64_t count = a.count;
  const size_t components = size_t(layout.components());

  if (a.bufferView != -1) {
    const unsigned char* data = nullptr;
    uint64_t viewLength = 0;
    std::string why;
    if (!viewBytes(model, a.bufferView, data, viewLength, why)) return fail(why);
    const size_t declaredStride = model.bufferViews[size_t(a.bufferView)].byteStride;
    if (declaredStride != 0 && declaredStride < layout.size)
      return fail("byteStride " + std::to_string(declaredStride) +
                  " is smaller than the element size " + std::to_string(layout.size));
    const uint64_t stride = declaredStride != 0 ? declaredStride : layout.size;
    uint64_t span = 0;
    if (!spannedBytes(count, stride, layout.size, span) ||
        !rangeFits(a.byteOffset, span, viewLength))
      return fail("offset " + std::to_string(a.byteOffset) + " + " + std::to_string(count) +
                  " elements of stride " + std::to_string(stride) + " exceed bufferView " +
                  std::to_string(a.bufferView) + " (" + std::to_string(viewLength) + " bytes)");
    // count <= viewLength here, so this allocation is backed by real data.
    out.resize(size_t(count) * components);
    const unsigned char* first = data + a.byteOffset;
    bool packedFloats = false;
    if constexpr (std::is_same<T, float>::value)
      packedFloats = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT && stride == layout.size;
    if (packedFloats) {
      if (!out.empty()) std::memcpy(out.data(), first, out.size() * sizeof(float));
    } else {
      for (uint64_t i = 0; i < count; ++i)
        decodeElement(first + i * stride, layout, a.componentType, a.normalized,
                      out.data() + i * components);
    }
  } else {
    // No bufferView: zeros (then sparse). Nothing bounds `count` here, so refuse counts far
    // beyond anything the file's buffers could describe before allocating them.
    uint64_t bufferBytes = 0;
    for (const tinygltf::Buffer& b : model.buffers) bufferBytes += b.data.size();
    const uint64_t limit = std::max<uint64_t>(uint64_t(64) << 20, bufferBytes * 8);
    if (count > limit / (components * sizeof(T)))
      return fail("count " + std::to_string(count) + " without a bufferView is implausibly large");
    out.assign(size_t(count) * components, T(0));
  }

  if (!a.sparse.isSparse) return true;

  const auto& sparse = a.sparse;
  if (sparse.count < 1 || uint64_t(sparse.count) > count)
    return fail("sparse count " + std::to_string(sparse.count) + " is not in 1.." +
                std::to_string(count));
  if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0)
    return fail("sparse byteOffset is negative");
  const int indexType = sparse.indices.componentType;
  if (indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    return fail("sparse indices componentType " + std::to_string(indexType) +
                " is not an unsigned integer type");
  const uint64_t sparseCount = uint64_t(sparse.count);
  const uint64_t indexSize = accessorComponentSize(indexType);

  const unsigned char* indexData = nullptr;
  uint64_t indexViewLength = 0;
  std::string why;
  if (!viewBytes(model, sparse.indices.bufferView, indexData, indexViewLength, why))
    return fail("sparse indices: " + why);
  if (!rangeFits(uint64_t(sparse.indices.byteOffset), sparseCount * indexSize, indexViewLength))
    return fail("sparse indices exceed bufferView " + std::to_string(sparse.indices.bufferView));

  const unsigned char* valueData = nullptr;
  uint64_t valueViewLength = 0;
  if (!viewBytes(model, sparse.values.bufferView, valueData, valueViewLength, why))
    return fail("sparse values: " + why);
  // Sparse values are tightly packed: the spec forbids byteStride on their bufferView.
  if (!rangeFits(uint64_t(sparse.values.byteOffset), sparseCount * layout.size, valueViewLength))
    return fail("sparse values exceed bufferView " + std::to_string(sparse.values.bufferView));

  indexData += sparse.indices.byteOffset;
  valueData += sparse.values.byteOffset;
  for (uint64_t k = 0; k < sparseCount; ++k) {
    const uint32_t target = decodeComponent<uint32_t>(indexData + k * indexSize, indexType, false);
    if (target >= count)
      return fail("sparse index " + std::to_string(target) + " is out of range (count " +
                  std::to_string(count) + ")");
    decodeElement(valueData + k * layout.size, layout, a.componentType, a.normalized,
                  out.data() + size_t(target) * components);
  }
  return true;
}

template bool readAccessor<float>(const tinygltf::Model&, int, int, std::vector<float>&,
                                  std::string&);
template bool readAccessor<uint32_t>(const tinygltf::Model&, int, int, std::vector<uint32_t>&,
                                     std::string&);

// ------------------------------------------------------------------------------------------------
// Container: GLB header and chunks, or JSON text

namespace {
struct Container {
  bool glb = false;
  const char* json = nullptr;
  size_t jsonSize = 0;
  bool hasBin = false;
  uint64_t binSize = 0;
  uint32_t glbLength = 0;  // bytes of the GLB proper (the header's length)
};
}  // namespace

static uint32_t readU32(const unsigned char* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

static bool hasExtension(const std::string& name, const char* lowerCaseExtension) {
  std::string ext = fs::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext == lowerCaseExtension;
}
static bool hasGlbExtension(const std::string& name) { return hasExtension(name, ".glb"); }

// Returns "" or the reason the bytes are not a usable GLB / glTF container.
static std::string parseContainer(const unsigned char* data, size_t size, bool expectGlb,
                                  Container& c) {
  const bool magic = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (!magic) {
    if (expectGlb) return size < 4 ? "file is too short to be a GLB" : "not a GLB file (bad magic)";
    if (size > std::numeric_limits<unsigned int>::max()) return "file is larger than 4 GiB";
    c.json = reinterpret_cast<const char*>(data);
    c.jsonSize = size;
    return "";
  }
  c.glb = true;
  if (size < 20) return "GLB is too short for its header";
  const uint32_t version = readU32(data + 4);
  if (version != 2)
    return "unsupported GLB version " + std::to_string(version) + " (only 2 is supported)";
  const uint32_t length = readU32(data + 8);
  if (length > size)
    return "GLB header declares " + std::to_string(length) + " bytes but the data has " +
           std::to_string(size);
  if (length < 20) return "GLB header length " + std::to_string(length) + " is too short";
  const uint32_t jsonLength = readU32(data + 12);
  if (readU32(data + 16) != 0x4E4F534Au) return "the first GLB chunk is not JSON";
  if (jsonLength == 0) return "the GLB JSON chunk is empty";
  if (uint64_t(20) + jsonLength > length)
    return "GLB JSON chunk length " + std::to_string(jsonLength) + " exceeds the file";
  c.json = reinterpret_cast<const char*>(data + 20);
  c.jsonSize = jsonLength;
  c.glbLength = length;
  const uint64_t next = uint64_t(20) + jsonLength;
  if (next < length) {
    if (length - next < 8) return "truncated GLB chunk header after the JSON chunk";
    const uint32_t binLength = readU32(data + next);
    if (readU32(data + next + 4) != 0x004E4942u) return "the second GLB chunk is not BIN";
    if (next + 8 + binLength > length)
      return "GLB BIN chunk length " + std::to_string(binLength) + " exceeds the file";
    c.hasBin = true;
    c.binSize = binLength;
  }
  return "";
}

// tinygltf converts JSON extras into its Value type recursively: bound the nesting first.
static bool nestingWithin(const char* text, size_t size, int maxDepth) {
  int depth = 0;
  bool inString = false, escaped = false;
  for (size_t i = 0; i < size; ++i) {
    const char ch = text[i];
    if (inString) {
      if (escaped)
        escaped = false;
      else if (ch == '\\')
        escaped = true;
      else if (ch == '"')
        inString = false;
    } else if (ch == '"') {
      inString = true;
    } else if (ch == '[' || ch == '{') {
      if (++depth > maxDepth) return false;
    } else if (ch == ']' || ch == '}') {
      --depth;
    }
  }
  return true;
}

// ------------------------------------------------------------------------------------------------
// URIs

// Must decode exactly as tinygltf's dlib::urldecode does, '+' included: the result is the file
// name tinygltf asks our callbacks for.
static std::string urlDecode(const std::string& in) {
  auto hex = [](unsigned char ch) -> unsigned char {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return 0;
  };
  std::string out;
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '+') {
      out += ' ';
    } else if (in[i] == '%' && in.size() > i + 2) {
      out += char((hex(static_cast<unsigned char>(in[i + 1])) << 4) |
                  hex(static_cast<unsigned char>(in[i + 2])));
      i += 2;
    } else {
      out += in[i];
    }
  }
  return out;
}

// tinygltf's JoinPath: the key under which it will ask for a file.
static std::string tinygltfJoin(const std::string& base, const std::string& file) {
  if (base.empty()) return file;
  return base.back() == '/' ? base + file : base + "/" + file;
}

static bool isDataUri(const std::string& uri) { return uri.compare(0, 5, "data:") == 0; }

namespace {
struct DataUri {
  std::string mediaType;    // "" when the URI has none
  size_t payloadStart = 0;  // index of the first base64 character
  uint64_t decodedSize = 0;
};
}  // namespace

static int base64Value(unsigned char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Parses "data:[<media type>][;params];base64,<payload>". Returns "" or the reason.
static std::string parseDataUri(const std::string& uri, DataUri& out) {
  const size_t comma = uri.find(',');
  if (comma == std::string::npos) return "malformed data URI (no ',')";
  const std::string header = uri.substr(5, comma - 5);
  const std::string suffix = ";base64";
  if (header.size() < suffix.size() ||
      header.compare(header.size() - suffix.size(), suffix.size(), suffix) != 0)
    return "data URI is not base64-encoded";
  out.mediaType = header.substr(0, header.find(';'));
  out.payloadStart = comma + 1;
  size_t n = uri.size() - out.payloadStart;
  size_t padding = 0;
  while (padding < 2 && n > 0 && uri[out.payloadStart + n - 1] == '=') {
    --n;
    ++padding;
  }
  for (size_t i = 0; i < n; ++i)
    if (base64Value(static_cast<unsigned char>(uri[out.payloadStart + i])) < 0)
      return "malformed data URI (invalid base64 character at offset " + std::to_string(i) + ")";
  if (n % 4 == 1 || (padding > 0 && (n + padding) % 4 != 0))
    return "malformed data URI (bad base64 length)";
  out.decodedSize = uint64_t(n) / 4 * 3 + (n % 4 == 0 ? 0 : n % 4 - 1);
  return "";
}

static std::vector<unsigned char> decodeBase64(const std::string& uri, const DataUri& d) {
  std::vector<unsigned char> out;
  out.reserve(size_t(d.decodedSize));
  uint32_t bits = 0;
  int held = 0;
  for (size_t i = d.payloadStart; i < uri.size() && uri[i] != '='; ++i) {
    bits = (bits << 6) | uint32_t(base64Value(static_cast<unsigned char>(uri[i])));
    held += 6;
    if (held >= 8) {
      held -= 8;
      out.push_back(static_cast<unsigned char>(bits >> held));
    }
  }
  return out;
}

// The data URI prefixes tinygltf 2.7 decodes itself (IsDataURI); any other data URI it would
// treat as a file name.
static bool tinygltfDecodesDataUri(const std::string& uri) {
  static const char* const kPrefixes[] = {"data:application/octet-stream;base64,",
                                          "data:image/jpeg;base64,",
                                          "data:image/png;base64,",
                                          "data:image/bmp;base64,",
                                          "data:image/gif;base64,",
                                          "data:text/plain;base64,",
                                          "data:application/gltf-buffer;base64,"};
  for (const char* prefix : kPrefixes)
    if (uri.compare(0, std::strlen(prefix), prefix) == 0) return true;
  return false;
}

static bool hasScheme(const std::string& uri) {
  // RFC 3986: ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":"; a single letter is a drive letter,
  // which is just as absolute.
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (size_t i = 1; i < uri.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(uri[i]);
    if (c == ':') return true;
    if (!std::isalnum(c) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

static bool isUnder(const fs::path& base, const fs::path& target) {
  auto b = base.begin(), t = target.begin();
  for (; b != base.end(); ++b, ++t) {
    if (b->empty()) continue;  // trailing separator of the base
    if (t == target.end() || *b != *t) return false;
  }
  return true;
}

namespace {
// What the pre-check allows tinygltf to read, consulted by the file callbacks.
struct FileAccess {
  std::map<std::string, std::string> expand;    // name tinygltf asks for -> path to open
  std::set<std::string> allowed;                // paths that may be opened
  std::map<std::string, uint64_t> bufferBytes;  // buffer file -> declared byteLength
  std::vector<std::string> read;                // files actually read, in order
};
}  // namespace

// Applies the URI policy to an external (non-data) URI and registers it with `access`.
// Returns "" or the reason it is refused.
static std::string allowExternalUri(const std::string& uri, const std::string& baseDir,
                                    const LoadOptions& options, FileAccess& access,
                                    std::string& resolved) {
  const std::string decoded = urlDecode(uri);
  if (decoded.empty()) return "empty URI";
  if (decoded.find('\0') != std::string::npos)
    return "URI " + shortQuote(uri) + " contains a NUL byte";
  const bool absolute = decoded[0] == '/' || decoded[0] == '\\' || hasScheme(decoded);
  bool dotDot = false;
  for (size_t start = 0; start <= decoded.size();) {
    size_t end = decoded.find_first_of("/\\", start);
    if (end == std::string::npos) end = decoded.size();
    if (decoded.compare(start, end - start, "..") == 0 && end - start == 2) dotDot = true;
    start = end + 1;
  }
  if (baseDir.empty())
    return "external URI " + shortQuote(uri) + " cannot be resolved without a base folder";
  if (!options.allowExternalUris) {
    if (absolute)
      return "absolute URI " + shortQuote(uri) + " is refused (allowExternalUris is off)";
    if (dotDot)
      return "URI " + shortQuote(uri) + " leaves the input's folder (allowExternalUris is off)";
  }
  const fs::path target = absolute ? fs::path(decoded).lexically_normal()
                                   : (fs::path(baseDir) / decoded).lexically_normal();
  if (!options.allowExternalUris) {
    // Symbolic links can still lead out of the folder: compare the resolved paths.
    std::error_code ec1, ec2;
    const fs::path base = fs::weakly_canonical(fs::absolute(baseDir), ec1);
    const fs::path real = fs::weakly_canonical(fs::absolute(target), ec2);
    if (ec1 || ec2 || !isUnder(base, real))
      return "URI " + shortQuote(uri) +
             " resolves outside the input's folder (allowExternalUris is off)";
  }
  resolved = target.string();
  access.expand[tinygltfJoin(baseDir, decoded)] = resolved;
  access.allowed.insert(resolved);
  return "";
}

// ------------------------------------------------------------------------------------------------
// The JSON pre-check

// glTF integers may arrive as JSON integers or as integral floats ("12.0").
static bool jsonUnsigned(const json& v, uint64_t& out) {
  if (v.is_number_unsigned()) {
    out = v.get<uint64_t>();
    return true;
  }
  if (v.is_number_integer()) {
    const int64_t s = v.get<int64_t>();
    if (s < 0) return false;
    out = uint64_t(s);
    return true;
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!(d >= 0.0) || d != std::floor(d) || d >= 18446744073709551616.0) return false;
    out = uint64_t(d);
    return true;
  }
  return false;
}

// Optional member `key` of `obj` as an unsigned integer; `out` keeps its value when absent.
static bool optionalUnsigned(const json& obj, const char* key, uint64_t& out) {
  auto it = obj.find(key);
  return it == obj.end() || jsonUnsigned(*it, out);
}

// Member `key` of the root as an array of objects (absent = empty). Returns "" or the reason.
static std::string objectArray(const json& root, const char* key, const json*& out) {
  static const json kEmpty = json::array();
  auto it = root.find(key);
  out = &kEmpty;
  if (it == root.end()) return "";
  if (!it->is_array()) return std::string("'") + key + "' is not an array";
  for (const json& item : *it)
    if (!item.is_object()) return std::string("'") + key + "' contains a non-object";
  out = &*it;
  return "";
}

static bool supportedRequiredExtension(const std::string& name) {
  return name.rfind("KHR_materials_", 0) == 0 || name == "KHR_texture_transform" ||
         name == "KHR_mesh_quantization" || name == "KHR_texture_basisu" ||
         name == "EXT_texture_webp" || name == "KHR_lights_punctual" ||
         name == "EXT_meshopt_compression" || name == "EXT_mesh_gpu_instancing" ||
         name == "KHR_draco_mesh_compression";
}

// An EXT_meshopt_compression fallback buffer without data: its views are decoded from
// their compressed bytes after loading.
static bool isMeshoptFallback(const json& buffer) {
  auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  auto m = ext->find("EXT_meshopt_compression");
  return m != ext->end() && m->is_object() && m->value("fallback", false) == true && !buffer.contains("uri");
}

// tinygltf insists on loading every buffer: data-less fallback buffers get a one-byte data URI
// for it. Returns the indices and real byte lengths of those buffers.
static std::vector<std::pair<size_t, uint64_t>> stubMeshoptFallbacks(json& root) {
  std::vector<std::pair<size_t, uint64_t>> out;
  auto buffers = root.find("buffers");
  if (buffers == root.end() || !buffers->is_array()) return out;
  for (size_t i = 0; i < buffers->size(); ++i) {
    json& b = (*buffers)[i];
    if (!isMeshoptFallback(b)) continue;
    out.emplace_back(i, b["byteLength"].get<uint64_t>());
    b["byteLength"] = 1;
    b["uri"] = "data:application/octet-stream;base64,AA==";
  }
  return out;
}

// Decodes every EXT_meshopt_compression bufferView whose buffer is a data-less fallback
// (meshopt_decodeVertexBuffer / IndexBuffer / IndexSequence, then the filter).
static std::string decodeMeshoptViews(tinygltf::Model& model,
                                      const std::vector<std::pair<size_t, uint64_t>>& fallbacks) {
  std::set<size_t> stubbed;
  for (const auto& [index, length] : fallbacks) {
    if (index >= model.buffers.size()) return "buffer " + std::to_string(index) + " is missing";
    model.buffers[index].data.assign(size_t(length), 0);
    model.buffers[index].uri.clear();
    stubbed.insert(index);
  }
  for (size_t i = 0; i < model.bufferViews.size(); ++i) {
    const tinygltf::BufferView& view = model.bufferViews[i];
    auto it = view.extensions.find("EXT_meshopt_compression");
    const std::string name = "bufferView " + std::to_string(i) + ": EXT_meshopt_compression";
    if (it == view.extensions.end()) {
      if (view.buffer >= 0 && stubbed.count(size_t(view.buffer)))
        return "bufferView " + std::to_string(i) + " lies in a fallback buffer but is not compressed";
      continue;
    }
    if (view.buffer < 0 || !stubbed.count(size_t(view.buffer))) continue;  // real fallback data
    const tinygltf::Value& e = it->second;
    auto number = [&](const char* key, uint64_t& out, bool required) {
      if (!e.Has(key)) return !required;
      const tinygltf::Value& v = e.Get(key);
      if (!v.IsNumber() || v.GetNumberAsDouble() < 0 || v.GetNumberAsDouble() > 9.0e15) return false;
      out = uint64_t(v.GetNumberAsDouble());
      return double(out) == v.GetNumberAsDouble();
    };
    uint64_t buffer = 0, offset = 0, length = 0, stride = 0, count = 0;
    if (!e.IsObject() || !number("buffer", buffer, true) || !number("byteOffset", offset, false) ||
        !number("byteLength", length, true) || !number("byteStride", stride, true) || !number("count", count, true))
      return name + ": buffer, byteLength, byteStride and count must be non-negative integers";
    const std::string mode = e.Has("mode") && e.Get("mode").IsString() ? e.Get("mode").Get<std::string>() : "";
    const std::string filter = e.Has("filter") && e.Get("filter").IsString() ? e.Get("filter").Get<std::string>() : "NONE";
    if (buffer >= model.buffers.size() || stubbed.count(size_t(buffer)))
      return name + ": buffer " + std::to_string(buffer) + " is missing or has no data";
    const std::vector<unsigned char>& source = model.buffers[size_t(buffer)].data;
    std::vector<unsigned char>& target = model.buffers[size_t(view.buffer)].data;
    if (!rangeFits(offset, length, source.size()))
      return name + ": its compressed bytes exceed buffer " + std::to_string(buffer);
    if (count > (uint64_t(1) << 32) || stride > 256 || !rangeFits(0, count * stride, view.byteLength) ||
        !rangeFits(view.byteOffset, view.byteLength, target.size()))
      return name + ": count * byteStride exceeds the bufferView or its buffer";
    if (std::string why = detail::decodeMeshopt(source.data() + offset, size_t(length), size_t(count), size_t(stride),
                                                mode, filter, target.data() + view.byteOffset);
        !why.empty())
      return name + ": " + why;
  }
  return "";
}

// tinygltf 2.7 refuses a primitive whose indices accessor has no bufferView, which is how a
// Draco-compressed primitive's indices come: such an accessor is pointed at the primitive's
// compressed bufferView for tinygltf's sake (decodeDracoPrimitives then fills it). Returns "" or
// why the file cannot be read; `changed` tells whether `root` was edited.
static std::string stubDracoIndices(json& root, bool& changed) {
  changed = false;
  auto meshes = root.find("meshes");
  auto accessors = root.find("accessors");
  auto views = root.find("bufferViews");
  if (meshes == root.end() || !meshes->is_array() || accessors == root.end() || !accessors->is_array())
    return "";
  const uint64_t viewCount = views != root.end() && views->is_array() ? views->size() : 0;
  for (size_t m = 0; m < meshes->size(); ++m) {
    json& mesh = (*meshes)[m];
    if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
    for (size_t p = 0; p < mesh["primitives"].size(); ++p) {
      json& prim = mesh["primitives"][p];
      if (!prim.is_object() || !prim.contains("extensions") || !prim["extensions"].is_object()) continue;
      auto ext = prim["extensions"].find("KHR_draco_mesh_compression");
      uint64_t indices = 0, view = 0;
      if (ext == prim["extensions"].end() || !prim.contains("indices") || !jsonUnsigned(prim["indices"], indices) ||
          indices >= accessors->size() || !(*accessors)[indices].is_object() ||
          (*accessors)[indices].contains("bufferView"))
        continue;
      if (!ext->is_object() || !ext->contains("bufferView") || !jsonUnsigned((*ext)["bufferView"], view) ||
          view >= viewCount)
        return "mesh " + std::to_string(m) + " primitive " + std::to_string(p) +
               ": KHR_draco_mesh_compression: bufferView must name one of the file's bufferViews";
      (*accessors)[indices]["bufferView"] = view;
      changed = true;
    }
  }
  return "";
}

namespace {
struct PreCheck {
  FileAccess access;
  std::vector<std::string> imageMimeTypes;  // the JSON's images[i].mimeType ("" if absent)
};
}  // namespace

static Status preCheck(const json& root, const Container& container, const std::string& baseDir,
                       const LoadOptions& options, const std::string& file, PreCheck& out) {
  if (!root.is_object()) return invalid(file, "the JSON root is not an object");

  auto asset = root.find("asset");
  if (asset == root.end() || !asset->is_object() || !asset->contains("version") ||
      !(*asset)["version"].is_string())
    return invalid(file, "missing asset.version");
  const std::string version = (*asset)["version"].get<std::string>();
  if (version.rfind("2.", 0) != 0 && version != "2")
    return Status::error(ErrorKind::Unsupported, file + ": glTF version " + shortQuote(version) +
                                                     " is not supported (only 2.x)");

  if (auto it = root.find("extensionsRequired"); it != root.end()) {
    if (!it->is_array()) return invalid(file, "'extensionsRequired' is not an array");
    for (const json& ext : *it) {
      if (!ext.is_string()) return invalid(file, "'extensionsRequired' contains a non-string");
      const std::string name = ext.get<std::string>();
      if (!supportedRequiredExtension(name))
        return Status::error(ErrorKind::Unsupported, file + ": requires unsupported extension " + name);
    }
  }

  const json *buffers = nullptr, *views = nullptr, *images = nullptr, *accessors = nullptr;
  const std::pair<const char*, const json**> arrays[] = {
      {"buffers", &buffers}, {"bufferViews", &views}, {"images", &images}, {"accessors", &accessors}};
  for (const auto& a : arrays)
    if (std::string why = objectArray(root, a.first, *a.second); !why.empty())
      return invalid(file, why);
  // tinygltf 2.7 quietly reads a negative or fractional byteOffset or count as 0.
  for (size_t i = 0; i < accessors->size(); ++i) {
    const json& a = (*accessors)[i];
    uint64_t value = 0;
    if (!a.contains("count") || !jsonUnsigned(a["count"], value) || !optionalUnsigned(a, "byteOffset", value))
      return invalid(file, "accessor " + std::to_string(i) +
                               ": count and byteOffset must be non-negative integers");
  }

  std::vector<uint64_t> bufferLengths;
  for (size_t i = 0; i < buffers->size(); ++i) {
    const json& b = (*buffers)[i];
    const std::string name = "buffer " + std::to_string(i);
    uint64_t byteLength = 0;
    if (!b.contains("byteLength") || !jsonUnsigned(b["byteLength"], byteLength) || byteLength == 0)
      return invalid(file, name + ": byteLength must be a positive integer");
    bufferLengths.push_back(byteLength);
    auto uriIt = b.find("uri");
    if (uriIt == b.end() && isMeshoptFallback(b)) continue;  // filled by decodeMeshoptViews
    if (uriIt == b.end()) {
      if (!container.glb || i != 0 || !container.hasBin)
        return invalid(file, name + " has no uri" +
                                 (container.glb && i == 0 ? " and the GLB has no BIN chunk" : ""));
      if (byteLength > container.binSize)
        return invalid(file, name + " declares " + std::to_string(byteLength) +
                                 " bytes but the GLB BIN chunk holds " +
                                 std::to_string(container.binSize));
      continue;
    }
    if (!uriIt->is_string()) return invalid(file, name + ": uri is not a string");
    const std::string uri = uriIt->get<std::string>();
    if (isDataUri(uri)) {
      DataUri d;
      if (std::string why = parseDataUri(uri, d); !why.empty())
        return invalid(file, name + ": " + why);
      if (!tinygltfDecodesDataUri(uri))
        return invalid(file, name + ": unsupported data URI media type " + shortQuote(d.mediaType) +
                                 " (use application/octet-stream)");
      if (d.decodedSize != byteLength)
        return invalid(file, name + " declares " + std::to_string(byteLength) +
                                 " bytes but its data URI holds " + std::to_string(d.decodedSize));
      continue;
    }
    std::string path;
    if (std::string why = allowExternalUri(uri, baseDir, options, out.access, path); !why.empty())
      return invalid(file, name + ": " + why);
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
      return invalid(file, name + ": cannot find " + shortQuote(uri));
    const uint64_t actual = fs::file_size(path, ec);
    if (ec) return invalid(file, name + ": cannot read " + shortQuote(uri));
    if (actual < byteLength)
      return invalid(file, name + " declares " + std::to_string(byteLength) + " bytes but " +
                               shortQuote(uri) + " holds " + std::to_string(actual));
    // Extra bytes after the declared length are harmless; the read callback drops them because
    // tinygltf insists on an exact size.
    out.access.bufferBytes[path] = byteLength;
  }

  std::vector<uint64_t> viewLengths;
  for (size_t i = 0; i < views->size(); ++i) {
    const json& v = (*views)[i];
    const std::string name = "bufferView " + std::to_string(i);
    uint64_t buffer = 0, offset = 0, length = 0;
    if (!v.contains("buffer") || !jsonUnsigned(v["buffer"], buffer) ||
        buffer >= bufferLengths.size())
      return invalid(file, name + " refers to a missing buffer");
    if (!optionalUnsigned(v, "byteOffset", offset) || !v.contains("byteLength") ||
        !jsonUnsigned(v["byteLength"], length))
      return invalid(file, name + ": byteOffset and byteLength must be non-negative integers");
    if (!rangeFits(offset, length, bufferLengths[buffer]))
      return invalid(file, name + " (offset " + std::to_string(offset) + ", length " +
                               std::to_string(length) + ") exceeds buffer " +
                               std::to_string(buffer) + " (" +
                               std::to_string(bufferLengths[buffer]) + " bytes)");
    viewLengths.push_back(length);
  }

  for (size_t i = 0; i < images->size(); ++i) {
    const json& img = (*images)[i];
    const std::string name = "image " + std::to_string(i);
    auto mime = img.find("mimeType");
    out.imageMimeTypes.push_back(mime != img.end() && mime->is_string() ? mime->get<std::string>()
                                                                        : "");
    if (auto uriIt = img.find("uri"); uriIt != img.end()) {
      if (!uriIt->is_string()) return invalid(file, name + ": uri is not a string");
      const std::string uri = uriIt->get<std::string>();
      std::string path;
      DataUri d;
      std::string why = isDataUri(uri) ? parseDataUri(uri, d)
                                       : allowExternalUri(uri, baseDir, options, out.access, path);
      if (!why.empty()) return invalid(file, name + ": " + why);
    }
    if (auto viewIt = img.find("bufferView"); viewIt != img.end()) {
      uint64_t view = 0;
      // tinygltf hands the view's bytes to the image callback without checking them.
      if (!jsonUnsigned(*viewIt, view) || view >= viewLengths.size())
        return invalid(file, name + " refers to a missing bufferView");
      if (viewLengths[view] == 0)
        return invalid(file, name + ": bufferView " + std::to_string(view) + " is empty");
    }
  }
  return Status::success();
}

// ------------------------------------------------------------------------------------------------
// tinygltf callbacks

static bool fsFileExists(const std::string& path, void* user) {
  const FileAccess& access = *static_cast<const FileAccess*>(user);
  std::error_code ec;
  return access.allowed.count(path) != 0 && fs::is_regular_file(path, ec);
}

static std::string fsExpandFilePath(const std::string& path, void* user) {
  const FileAccess& access = *static_cast<const FileAccess*>(user);
  auto it = access.expand.find(path);
  return it != access.expand.end() ? it->second : path;
}

static bool fsReadWholeFile(std::vector<unsigned char>* out, std::string* err,
                            const std::string& path, void* user) {
  FileAccess& access = *static_cast<FileAccess*>(user);
  auto fail = [err](const std::string& why) {
    if (err) *err = why;
    return false;
  };
  if (access.allowed.count(path) == 0) return fail("refused");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return fail(std::strerror(errno));
  const std::streamoff end = in.tellg();
  if (end < 0) return fail("cannot determine the file size");
  uint64_t size = uint64_t(end);
  if (auto it = access.bufferBytes.find(path); it != access.bufferBytes.end())
    size = std::min(size, it->second);
  out->resize(size_t(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size)))
    return fail("read error");
  if (std::find(access.read.begin(), access.read.end(), path) == access.read.end())
    access.read.push_back(path);
  return true;
}

static bool fsWriteWholeFile(std::string* err, const std::string&,
                             const std::vector<unsigned char>&, void*) {
  if (err) *err = "the reader does not write files";
  return false;
}

static std::string guessMimeType(const unsigned char* p, size_t n) {
  static const unsigned char kKtx2[12] = {0xAB, 'K',  'T',  'X',  ' ',  '2',
                                          '0',  0xBB, '\r', '\n', 0x1A, '\n'};
  if (n >= 8 && std::memcmp(p, "\x89PNG\r\n\x1a\n", 8) == 0) return "image/png";
  if (n >= 3 && p[0] == 0xFF && p[1] == 0xD8 && p[2] == 0xFF) return "image/jpeg";
  if (n >= 12 && std::memcmp(p, kKtx2, 12) == 0) return "image/ktx2";
  if (n >= 12 && std::memcmp(p, "RIFF", 4) == 0 && std::memcmp(p + 8, "WEBP", 4) == 0)
    return "image/webp";
  if (n >= 6 && (std::memcmp(p, "GIF87a", 6) == 0 || std::memcmp(p, "GIF89a", 6) == 0))
    return "image/gif";
  if (n >= 2 && p[0] == 'B' && p[1] == 'M') return "image/bmp";
  return "";
}

// Images pass through untouched: keep the encoded bytes, never decode (KTX2 and WebP included).
static bool keepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                           const unsigned char* bytes, int size, void*) {
  if (bytes == nullptr || size <= 0) return false;
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  if (image->mimeType.empty()) image->mimeType = guessMimeType(bytes, size_t(size));
  return true;
}

// ------------------------------------------------------------------------------------------------
// After tinygltf: images, references, materials

// Pixel size of encoded image bytes; 0 x 0 when unknown. stb covers PNG/JPEG/BMP/GIF/...; KTX2 and
// WebP headers are read directly since stb cannot.
static void encodedImageSize(const std::vector<unsigned char>& bytes, int& width, int& height) {
  width = height = 0;
  const unsigned char* p = bytes.data();
  const size_t n = bytes.size();
  if (n == 0) return;
  int w = 0, h = 0, comp = 0;
  if (n <= size_t(std::numeric_limits<int>::max()) &&
      stbi_info_from_memory(p, int(n), &w, &h, &comp)) {
    width = w;
    height = h;
    return;
  }
  const std::string mime = guessMimeType(p, n);
  uint64_t w64 = 0, h64 = 0;
  if (mime == "image/ktx2" && n >= 28) {
    w64 = readU32(p + 20);  // header: identifier[12], vkFormat, typeSize, pixelWidth, pixelHeight
    h64 = readU32(p + 24);
  } else if (mime == "image/webp" && n >= 30) {
    const unsigned char* d = p + 20;  // payload of the first chunk
    if (std::memcmp(p + 12, "VP8 ", 4) == 0 && d[3] == 0x9D && d[4] == 0x01 && d[5] == 0x2A) {
      w64 = (d[6] | d[7] << 8) & 0x3FFF;
      h64 = (d[8] | d[9] << 8) & 0x3FFF;
    } else if (std::memcmp(p + 12, "VP8L", 4) == 0 && d[0] == 0x2F) {
      const uint32_t bits = readU32(d + 1);
      w64 = (bits & 0x3FFF) + 1;
      h64 = ((bits >> 14) & 0x3FFF) + 1;
    } else if (std::memcmp(p + 12, "VP8X", 4) == 0) {
      w64 = (d[4] | d[5] << 8 | d[6] << 16) + 1;
      h64 = (d[7] | d[8] << 8 | d[9] << 16) + 1;
    }
  }
  if (w64 > 0 && h64 > 0 && w64 <= uint64_t(std::numeric_limits<int>::max()) &&
      h64 <= uint64_t(std::numeric_limits<int>::max())) {
    width = int(w64);
    height = int(h64);
  }
}

static std::string mimeFromExtension(const std::string& uri) {
  std::string ext = fs::path(urlDecode(uri)).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ktx2") return "image/ktx2";
  if (ext == ".webp") return "image/webp";
  return "";
}

// Fills in what tinygltf leaves out: data URIs of media types it does not know (image/ktx2,
// image/webp, ...) and missing mime types. An unreadable external image is only a warning: its
// texel size is unknown, but the geometry is still usable.
static void finishImages(tinygltf::Model& model, const PreCheck& pre, const std::string& file,
                         std::vector<std::string>& warnings) {
  for (size_t i = 0; i < model.images.size(); ++i) {
    tinygltf::Image& image = model.images[i];
    if (image.image.empty() && isDataUri(image.uri)) {
      DataUri d;
      if (parseDataUri(image.uri, d).empty()) {  // validated by the pre-check already
        image.image = decodeBase64(image.uri, d);
        image.as_is = true;
        if (image.mimeType.empty() && d.mediaType != "application/octet-stream")
          image.mimeType = d.mediaType;
        image.uri.clear();  // now embedded bytes, like every other data URI
      }
    } else if (image.image.empty() && !image.uri.empty()) {
      warnings.push_back(file + ": image " + std::to_string(i) + ": cannot read " +
                         shortQuote(image.uri) + "; its texture size is unknown");
    }
    if (image.mimeType.empty())
      image.mimeType = guessMimeType(image.image.data(), image.image.size());
    if (image.mimeType.empty() && i < pre.imageMimeTypes.size())
      image.mimeType = pre.imageMimeTypes[i];
    if (image.mimeType.empty()) image.mimeType = mimeFromExtension(image.uri);
  }
}

// An index stored in a tinygltf Value (extension objects): a non-negative integral number.
static bool valueIndex(const tinygltf::Value& v, int& out) {
  if (!v.IsNumber()) return false;
  const double d = v.GetNumberAsDouble();
  if (!(d >= 0.0) || d > double(std::numeric_limits<int>::max()) || d != std::floor(d))
    return false;
  out = int(d);
  return true;
}

// Every index the reader and the writer follow must point at something. Returns "" or the reason.
static std::string checkReferences(const tinygltf::Model& m) {
  auto bad = [](int index, size_t size) {
    return index < -1 || (index >= 0 && size_t(index) >= size);
  };
  auto missing = [](const std::string& owner, const char* what, int index) {
    return owner + ": " + what + " " + std::to_string(index) + " does not exist";
  };
  if (bad(m.defaultScene, m.scenes.size()))
    return "the default scene " + std::to_string(m.defaultScene) + " does not exist";
  for (size_t s = 0; s < m.scenes.size(); ++s)
    for (int n : m.scenes[s].nodes)
      if (n < 0 || bad(n, m.nodes.size())) return missing("scene " + std::to_string(s), "node", n);
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& node = m.nodes[i];
    const std::string owner = "node " + std::to_string(i);
    if (bad(node.mesh, m.meshes.size())) return missing(owner, "mesh", node.mesh);
    if (bad(node.camera, m.cameras.size())) return missing(owner, "camera", node.camera);
    if (bad(node.skin, m.skins.size())) return missing(owner, "skin", node.skin);
    for (int c : node.children)
      if (c < 0 || bad(c, m.nodes.size())) return missing(owner, "child node", c);
  }
  for (size_t i = 0; i < m.skins.size(); ++i) {
    const std::string owner = "skin " + std::to_string(i);
    if (bad(m.skins[i].skeleton, m.nodes.size()))
      return missing(owner, "skeleton node", m.skins[i].skeleton);
    if (bad(m.skins[i].inverseBindMatrices, m.accessors.size()))
      return missing(owner, "inverseBindMatrices accessor", m.skins[i].inverseBindMatrices);
    for (int j : m.skins[i].joints)
      if (j < 0 || bad(j, m.nodes.size())) return missing(owner, "joint node", j);
  }
  for (size_t i = 0; i < m.meshes.size(); ++i)
    for (size_t p = 0; p < m.meshes[i].primitives.size(); ++p) {
      const tinygltf::Primitive& prim = m.meshes[i].primitives[p];
      const std::string owner = "mesh " + std::to_string(i) + " primitive " + std::to_string(p);
      if (bad(prim.material, m.materials.size())) return missing(owner, "material", prim.material);
      if (bad(prim.indices, m.accessors.size()))
        return missing(owner, "indices accessor", prim.indices);
      for (const auto& attribute : prim.attributes)
        if (attribute.second < 0 || bad(attribute.second, m.accessors.size()))
          return missing(owner, (attribute.first + " accessor").c_str(), attribute.second);
    }
  for (size_t i = 0; i < m.materials.size(); ++i) {
    const tinygltf::Material& mat = m.materials[i];
    const std::string owner = "material " + std::to_string(i);
    const std::pair<const char*, int> textures[] = {
        {"baseColorTexture", mat.pbrMetallicRoughness.baseColorTexture.index},
        {"metallicRoughnessTexture", mat.pbrMetallicRoughness.metallicRoughnessTexture.index},
        {"normalTexture", mat.normalTexture.index},
        {"occlusionTexture", mat.occlusionTexture.index},
        {"emissiveTexture", mat.emissiveTexture.index}};
    for (const auto& t : textures)
      if (bad(t.second, m.textures.size())) return missing(owner, t.first, t.second);
  }
  for (size_t i = 0; i < m.textures.size(); ++i) {
    const tinygltf::Texture& tex = m.textures[i];
    const std::string owner = "texture " + std::to_string(i);
    if (bad(tex.source, m.images.size())) return missing(owner, "source image", tex.source);
    if (bad(tex.sampler, m.samplers.size())) return missing(owner, "sampler", tex.sampler);
    for (const char* ext : {"KHR_texture_basisu", "EXT_texture_webp"}) {
      auto it = tex.extensions.find(ext);
      if (it == tex.extensions.end() || !it->second.IsObject() || !it->second.Has("source"))
        continue;
      int source = -1;
      if (!valueIndex(it->second.Get("source"), source) || size_t(source) >= m.images.size())
        return owner + ": " + ext + " source does not exist";
    }
  }
  return "";
}

// KHR_texture_transform as the 3x3 matrix T * R * S applied to (u, v, 1). R has rows
// [cos sin; -sin cos]: the rotation the extension's prose, example and sample model describe
// (KhronosGroup/glTF#1563: its GLSL listing, read column-major, turns the other way).
glm::dmat3 detail::textureTransformMatrix(const tinygltf::Value& ext) {
  double offset[2] = {0.0, 0.0}, scale[2] = {1.0, 1.0}, rotation = 0.0;
  auto pair = [&ext](const char* key, double* out) {
    if (!ext.Has(key)) return;
    const tinygltf::Value& v = ext.Get(key);
    if (!v.IsArray() || v.ArrayLen() != 2 || !v.Get(0).IsNumber() || !v.Get(1).IsNumber()) return;
    out[0] = v.Get(0).GetNumberAsDouble();
    out[1] = v.Get(1).GetNumberAsDouble();
  };
  pair("offset", offset);
  pair("scale", scale);
  if (ext.Has("rotation") && ext.Get("rotation").IsNumber())
    rotation = ext.Get("rotation").GetNumberAsDouble();
  const double c = std::cos(rotation), s = std::sin(rotation);
  glm::dmat3 t(1.0), r(1.0), sc(1.0);  // glm is column-major: m[column][row]
  t[2][0] = offset[0];
  t[2][1] = offset[1];
  r[0][0] = c;
  r[1][0] = s;
  r[0][1] = -s;
  r[1][1] = c;
  sc[0][0] = scale[0];
  sc[1][1] = scale[1];
  return t * r * sc;
}

// The UV set a textureInfo samples: its texCoord, or KHR_texture_transform's when that has one.
static int sampledSet(int texCoord, const tinygltf::ExtensionMap& extensions) {
  int set = texCoord;
  if (auto it = extensions.find("KHR_texture_transform"); it != extensions.end() && it->second.Has("texCoord"))
    valueIndex(it->second.Get("texCoord"), set);
  return set;
}

// Whether a material extension's JSON holds a textureInfo (a key ending in "Texture" whose object
// has an "index") sampling TEXCOORD_0.
static bool extensionSamplesSet0(const tinygltf::Value& v, const std::string& key) {
  if (v.IsArray()) {
    for (size_t i = 0; i < v.ArrayLen(); ++i)
      if (extensionSamplesSet0(v.Get(int(i)), key)) return true;
    return false;
  }
  if (!v.IsObject()) return false;
  if (key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0 && v.Has("index")) {
    int set = 0;
    if (v.Has("texCoord")) valueIndex(v.Get("texCoord"), set);
    if (v.Has("extensions") && v.Get("extensions").Has("KHR_texture_transform") &&
        v.Get("extensions").Get("KHR_texture_transform").Has("texCoord"))
      valueIndex(v.Get("extensions").Get("KHR_texture_transform").Get("texCoord"), set);
    return set == 0;
  }
  for (const std::string& k : v.Keys())
    if (k != "extras" && extensionSamplesSet0(v.Get(k), k)) return true;
  return false;
}

static bool samplesTexCoord0(const tinygltf::Material& mat) {
  const auto& pbr = mat.pbrMetallicRoughness;
  if (pbr.baseColorTexture.index >= 0 && sampledSet(pbr.baseColorTexture.texCoord, pbr.baseColorTexture.extensions) == 0) return true;
  if (pbr.metallicRoughnessTexture.index >= 0 &&
      sampledSet(pbr.metallicRoughnessTexture.texCoord, pbr.metallicRoughnessTexture.extensions) == 0)
    return true;
  if (mat.normalTexture.index >= 0 && sampledSet(mat.normalTexture.texCoord, mat.normalTexture.extensions) == 0) return true;
  if (mat.occlusionTexture.index >= 0 && sampledSet(mat.occlusionTexture.texCoord, mat.occlusionTexture.extensions) == 0)
    return true;
  if (mat.emissiveTexture.index >= 0 && sampledSet(mat.emissiveTexture.texCoord, mat.emissiveTexture.extensions) == 0)
    return true;
  for (const auto& [name, value] : mat.extensions)
    if (extensionSamplesSet0(value, name)) return true;
  return false;
}

static MaterialInfo materialInfo(const tinygltf::Model& m, const tinygltf::Material& mat) {
  MaterialInfo info;
  info.name = mat.name;
  info.samplesTexCoord0 = samplesTexCoord0(mat);
  int texture = mat.pbrMetallicRoughness.baseColorTexture.index;
  const tinygltf::Value* transform = nullptr;
  if (texture >= 0) {
    const auto& exts = mat.pbrMetallicRoughness.baseColorTexture.extensions;
    if (auto it = exts.find("KHR_texture_transform"); it != exts.end()) transform = &it->second;
  } else if (auto sg = mat.extensions.find("KHR_materials_pbrSpecularGlossiness");
             sg != mat.extensions.end() && sg->second.Has("diffuseTexture")) {
    // The archived specular-glossiness workflow keeps its colour texture here.
    const tinygltf::Value& diffuse = sg->second.Get("diffuseTexture");
    if (diffuse.Has("index") && valueIndex(diffuse.Get("index"), texture)) {
      if (diffuse.Has("extensions") && diffuse.Get("extensions").Has("KHR_texture_transform"))
        transform = &diffuse.Get("extensions").Get("KHR_texture_transform");
    }
  }
  if (texture < 0 || size_t(texture) >= m.textures.size()) return info;
  const tinygltf::Texture& tex = m.textures[size_t(texture)];

  // The first candidate image whose size can be read: the core source, then the KTX2 / WebP one.
  std::vector<int> sources{tex.source};
  for (const char* ext : {"KHR_texture_basisu", "EXT_texture_webp"}) {
    int source = -1;
    if (auto it = tex.extensions.find(ext); it != tex.extensions.end() &&
                                            it->second.Has("source") &&
                                            valueIndex(it->second.Get("source"), source))
      sources.push_back(source);
  }
  for (int source : sources) {
    if (source < 0 || size_t(source) >= m.images.size()) continue;
    encodedImageSize(m.images[size_t(source)].image, info.baseColorWidth, info.baseColorHeight);
    if (info.baseColorWidth > 0) break;
  }
  if (tex.sampler >= 0) {
    const tinygltf::Sampler& sampler = m.samplers[size_t(tex.sampler)];
    info.repeatU = sampler.wrapS == TINYGLTF_TEXTURE_WRAP_REPEAT;
    info.repeatV = sampler.wrapT == TINYGLTF_TEXTURE_WRAP_REPEAT;
  }
  if (transform != nullptr && transform->IsObject()) {
    info.hasTextureTransform = true;
    info.textureTransform = detail::textureTransformMatrix(*transform);
  }
  return info;
}

// ------------------------------------------------------------------------------------------------
// The scene graph

namespace {
struct Instance {
  int node = -1;
  glm::dmat4 world{1.0};
  int gpuInstance = -1;  // EXT_mesh_gpu_instancing instance, expanded (-1: the node itself)
};
}  // namespace

static bool localTransform(const tinygltf::Node& node, glm::dmat4& out, std::string& why) {
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) {
      why = "matrix must have 16 numbers";
      return false;
    }
    out = glm::make_mat4(node.matrix.data());  // both column-major
  } else {
    if ((!node.translation.empty() && node.translation.size() != 3) ||
        (!node.rotation.empty() && node.rotation.size() != 4) ||
        (!node.scale.empty() && node.scale.size() != 3)) {
      why = "translation, rotation or scale has the wrong number of values";
      return false;
    }
    glm::dmat4 t(1.0), r(1.0), s(1.0);
    if (!node.translation.empty())
      t = glm::translate(glm::dmat4(1.0),
                         glm::dvec3(node.translation[0], node.translation[1], node.translation[2]));
    if (!node.rotation.empty()) {
      // glTF stores x, y, z, w; glm's constructor takes w first. Normalized because exporters
      // round: a slightly long quaternion would scale the mesh.
      glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
      const double length = glm::length(q);
      if (!(length > 0.0) || !std::isfinite(length)) {
        why = "rotation is not a valid quaternion";
        return false;
      }
      r = glm::mat4_cast(q / length);
    }
    if (!node.scale.empty())
      s = glm::scale(glm::dmat4(1.0), glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
    out = t * r * s;
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(out[c][r])) {
        why = "transform is not finite";
        return false;
      }
  return true;
}

static bool allFinite(const std::vector<float>& values, size_t& bad);

// A node's EXT_mesh_gpu_instancing instances (TRANSLATION, ROTATION, SCALE, each optional, one
// per instance); out.translation empty without the extension. Returns a reason when the
// extension is there but cannot be read.
static std::string decodeGpuInstances(const tinygltf::Model& m, int nodeIndex, GpuInstances& out) {
  out = GpuInstances{};
  out.node = nodeIndex;
  const tinygltf::Node& node = m.nodes[size_t(nodeIndex)];
  auto ext = node.extensions.find("EXT_mesh_gpu_instancing");
  if (ext == node.extensions.end()) return "";
  if (!ext->second.Has("attributes") || !ext->second.Get("attributes").IsObject()) return "no attributes";
  const tinygltf::Value& attributes = ext->second.Get("attributes");
  std::vector<float> t, r, s;
  size_t count = 0;
  bool any = false;
  for (const auto& [name, values, type, width] :
       {std::make_tuple("TRANSLATION", &t, TINYGLTF_TYPE_VEC3, 3), std::make_tuple("ROTATION", &r, TINYGLTF_TYPE_VEC4, 4),
        std::make_tuple("SCALE", &s, TINYGLTF_TYPE_VEC3, 3)}) {
    if (!attributes.Has(name)) continue;
    int accessor = -1;
    std::string why;
    if (!valueIndex(attributes.Get(name), accessor) || !readAccessor(m, accessor, type, *values, why))
      return std::string(name) + ": " + (why.empty() ? "not an accessor" : why);
    size_t bad = 0;
    if (!allFinite(*values, bad)) return std::string(name) + " is not finite";
    const size_t n = values->size() / size_t(width);
    if (any && n != count) return "its attributes have different counts";
    count = n;
    any = true;
  }
  if (!any || count == 0) return "no instances";
  out.translation.assign(count, glm::vec3(0.0f));
  out.rotation.assign(count, glm::vec4(0, 0, 0, 1));
  out.scale.assign(count, glm::vec3(1.0f));
  for (size_t i = 0; i < count; ++i) {
    if (!t.empty()) out.translation[i] = glm::vec3(t[3 * i], t[3 * i + 1], t[3 * i + 2]);
    if (!r.empty()) {
      const glm::dvec4 q(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
      const double length = glm::length(q);
      if (!(length > 0.0)) return "ROTATION " + std::to_string(i) + " is not a quaternion";
      out.rotation[i] = glm::vec4(q / length);
    }
    if (!s.empty()) out.scale[i] = glm::vec3(s[3 * i], s[3 * i + 1], s[3 * i + 2]);
  }
  return "";
}

// Instance i's transform, applied before its node's.
static glm::dmat4 gpuInstanceMatrix(const GpuInstances& g, size_t i) {
  const glm::dvec4 r(g.rotation[i]);
  return glm::translate(glm::dmat4(1.0), glm::dvec3(g.translation[i])) * glm::mat4_cast(glm::dquat(r.w, r.x, r.y, r.z)) *
         glm::scale(glm::dmat4(1.0), glm::dvec3(g.scale[i]));
}

// Mesh-carrying nodes of the scene to show, with world transforms, depth first in document order
// (with expandGpuInstances, each EXT_mesh_gpu_instancing instance of a node in its place).
static Status collectInstances(const tinygltf::Model& m, const std::string& file, bool expandGpuInstances,
                               std::vector<Instance>& out, std::vector<GpuInstances>& gpuInstances,
                               std::vector<std::string>& warnings) {
  const size_t n = m.nodes.size();
  std::vector<int> parent(n, -1);
  for (size_t p = 0; p < n; ++p)
    for (int c : m.nodes[p].children) {
      if (size_t(c) == p) return invalid(file, "node " + std::to_string(p) + " is its own child");
      if (parent[size_t(c)] != -1)
        return invalid(file, "node " + std::to_string(c) + " has two parents (nodes " +
                                 std::to_string(parent[size_t(c)]) + " and " + std::to_string(p) +
                                 ")");
      parent[size_t(c)] = int(p);
    }
  // With at most one parent each, a node not reachable from a parentless node sits on a cycle
  // (or below one). Found here, so no walk below can loop.
  std::vector<char> reached(n, 0);
  std::vector<int> stack;
  for (size_t i = 0; i < n; ++i)
    if (parent[i] == -1) stack.push_back(int(i));
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    reached[size_t(node)] = 1;
    for (int c : m.nodes[size_t(node)].children) stack.push_back(c);
  }
  for (size_t i = 0; i < n; ++i)
    if (!reached[i])
      return invalid(file, "the node graph has a cycle through node " + std::to_string(i));

  std::vector<int> roots;
  if (m.scenes.empty()) {
    for (size_t i = 0; i < n; ++i)
      if (parent[i] == -1) roots.push_back(int(i));
  } else {
    const size_t scene = m.defaultScene >= 0 ? size_t(m.defaultScene) : 0;
    std::set<int> seen;
    for (int r : m.scenes[scene].nodes) {
      if (parent[size_t(r)] != -1)
        return invalid(file, "scene " + std::to_string(scene) + " lists node " + std::to_string(r) +
                                 ", which is a child of node " + std::to_string(parent[size_t(r)]));
      if (!seen.insert(r).second)
        return invalid(
            file, "scene " + std::to_string(scene) + " lists node " + std::to_string(r) + " twice");
      roots.push_back(r);
    }
  }

  std::vector<Instance> work;
  for (auto it = roots.rbegin(); it != roots.rend(); ++it) work.push_back({*it, glm::dmat4(1.0)});
  while (!work.empty()) {
    Instance item = work.back();
    work.pop_back();
    const tinygltf::Node& node = m.nodes[size_t(item.node)];
    glm::dmat4 local;
    std::string why;
    if (!localTransform(node, local, why))
      return invalid(file, "node " + std::to_string(item.node) + ": " + why);
    item.world = item.world * local;
    GpuInstances gpu;
    if (node.mesh >= 0) {
      if (const std::string why = decodeGpuInstances(m, item.node, gpu); !why.empty()) {
        warnings.push_back(file + ": node " + std::to_string(item.node) + ": EXT_mesh_gpu_instancing: " + why +
                           "; read at the node's own transform only");
        gpu.translation.clear();
      }
      if (!gpu.translation.empty()) gpuInstances.push_back(gpu);
    }
    const bool expand = expandGpuInstances && !gpu.translation.empty();
    if (node.mesh >= 0 && !expand) out.push_back(item);
    for (size_t i = 0; expand && i < gpu.translation.size(); ++i)
      out.push_back({item.node, item.world * gpuInstanceMatrix(gpu, i), int(i)});
    for (auto c = node.children.rbegin(); c != node.children.rend(); ++c)
      work.push_back({*c, item.world});
  }
  return Status::success();
}

// Every node's world transform at rest (its own and its ancestors' transforms), whether or not a
// scene shows it: a skin's joints need not be in the scene. `ok[i]` is 0 where a transform on the
// way is malformed. Runs after collectInstances, which refuses cycles and nodes with two parents.
static void nodeWorldTransforms(const tinygltf::Model& m, std::vector<glm::dmat4>& world, std::vector<char>& ok) {
  const size_t n = m.nodes.size();
  std::vector<int> parent(n, -1);
  for (size_t p = 0; p < n; ++p)
    for (int c : m.nodes[p].children) parent[size_t(c)] = int(p);
  world.assign(n, glm::dmat4(1.0));
  ok.assign(n, 1);
  std::vector<int> stack;
  for (size_t i = 0; i < n; ++i)
    if (parent[i] == -1) stack.push_back(int(i));
  while (!stack.empty()) {
    const size_t node = size_t(stack.back());
    stack.pop_back();
    glm::dmat4 local;
    std::string why;
    const bool fine = localTransform(m.nodes[node], local, why);
    const glm::dmat4 above = parent[node] >= 0 ? world[size_t(parent[node])] : glm::dmat4(1.0);
    ok[node] = fine && (parent[node] < 0 || ok[size_t(parent[node])]);
    world[node] = fine ? above * local : above;
    for (int c : m.nodes[node].children) stack.push_back(c);
  }
}

// Whether every joint of `skin` its meshes weight (`used`; all of them when none is) draws the
// mesh with one matrix at rest (joint world transform x inverse bind matrix), and which
// (SkinInfo::restUniform, worldFromBind): a helper bone no vertex follows may sit anywhere. The
// products are compared within a few float roundings of the terms that make them.
static void restPlacement(SkinInfo& skin, const std::vector<char>& used, const std::vector<glm::dmat4>& world,
                          const std::vector<char>& ok) {
  skin.restUniform = false;
  skin.worldFromBind = glm::dmat4(1.0);
  const bool any = std::find(used.begin(), used.end(), char(1)) != used.end();
  std::vector<glm::dmat4> products, magnitudes;
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    if (any && (j >= used.size() || !used[j])) continue;
    const size_t node = size_t(skin.joints[j]);
    if (node >= world.size() || !ok[node]) return;
    const glm::dmat4 inverseBind = j < skin.inverseBind.size() ? glm::dmat4(skin.inverseBind[j]) : glm::dmat4(1.0);
    products.push_back(world[node] * inverseBind);
    glm::dmat4 a(0.0), b(0.0);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) a[c][r] = std::abs(world[node][c][r]), b[c][r] = std::abs(inverseBind[c][r]);
    magnitudes.push_back(a * b);
  }
  if (products.empty()) return;
  for (size_t j = 1; j < products.size(); ++j)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) {
        const double tolerance = 1e-5 * (magnitudes[0][c][r] + magnitudes[j][c][r]) + 1e-12;
        if (!(std::abs(products[j][c][r] - products[0][c][r]) <= tolerance)) return;
      }
  const glm::dmat4& b = products[0];
  if (!std::isfinite(glm::determinant(glm::dmat3(b))) || glm::determinant(glm::dmat3(b)) == 0.0) return;
  skin.restUniform = true;
  skin.worldFromBind = b;
}

// ------------------------------------------------------------------------------------------------
// Primitives

namespace {
// One mesh primitive decoded in its mesh's local space, shared by every node instancing it.
struct LocalPrimitive {
  bool usable = false;
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  float uvQuantum = 0;                          // MeshPrimitive::uvQuantum
  std::vector<std::vector<glm::vec2>> uvSets;  // TEXCOORD_1, ...
  std::vector<glm::vec4> colors;                // COLOR_0 as RGBA
  bool colorAlpha = false;
  std::vector<glm::vec4> tangents;              // TANGENT
  std::vector<glm::u16vec4> joints, joints1;    // JOINTS_0, JOINTS_1
  std::vector<glm::vec4> weights, weights1;     // WEIGHTS_0, WEIGHTS_1
  std::vector<std::vector<glm::vec3>> morphPositions, morphNormals;  // per morph target
  std::vector<uint32_t> indices;  // triangle list
};
}  // namespace

static bool allFinite(const std::vector<float>& values, size_t& bad) {
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i])) {
      bad = i;
      return false;
    }
  return true;
}

// A flat array of floats as glm vectors, `Vec::length()` floats each.
template <typename Vec>
static std::vector<Vec> toVectors(const std::vector<float>& values) {
  const size_t n = size_t(Vec::length());
  std::vector<Vec> out(values.size() / n);
  for (size_t i = 0; i < out.size(); ++i)
    for (size_t k = 0; k < n; ++k) out[i][typename Vec::length_type(k)] = values[i * n + k];
  return out;
}

// The spacing of the grid accessor `index`'s values lie on, in the units read: normalized
// integers 1 / (2^bits - 1) (signed: 2^(bits-1) - 1), other integers 1, floats 0 unless they were
// dequantized from Draco (dracoQuantum).
static float accessorQuantum(const tinygltf::Model& m, int index, const std::map<int, float>& dracoQuantum) {
  if (auto it = dracoQuantum.find(index); it != dracoQuantum.end()) return it->second;
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  if (!a.normalized) return a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ? 0.0f : 1.0f;
  switch (a.componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return 1.0f / 127.0f;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1.0f / 255.0f;
    case TINYGLTF_COMPONENT_TYPE_SHORT: return 1.0f / 32767.0f;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 1.0f / 65535.0f;
    default: return 0.0f;
  }
}

static Status decodePrimitive(const tinygltf::Model& m, int meshIndex, int primIndex,
                              const std::string& file, const std::map<int, float>& dracoQuantum,
                              LocalPrimitive& out, std::vector<std::string>& warnings) {
  const tinygltf::Mesh& mesh = m.meshes[size_t(meshIndex)];
  const tinygltf::Primitive& prim = mesh.primitives[size_t(primIndex)];
  MeshPrimitive named;
  named.meshName = mesh.name;
  named.mesh = meshIndex;
  named.primitive = primIndex;
  const std::string where = file + ": " + named.label() + ": ";
  auto fail = [&](const std::string& why) {
    return Status::error(ErrorKind::InvalidInput, where + why);
  };

  const int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    static const char* const kNames[] = {"points", "lines", "line loop", "line strip"};
    const std::string what =
        mode >= 0 && mode <= 3 ? kNames[mode] : "unknown mode " + std::to_string(mode);
    warnings.push_back(where + "mode is " + what + ", not triangles; skipped");
    return Status::success();
  }
  auto position = prim.attributes.find("POSITION");
  if (position == prim.attributes.end()) {
    warnings.push_back(where + "no POSITION attribute; skipped");
    return Status::success();
  }

  std::string why;
  std::vector<float> values;
  if (!readAccessor(m, position->second, TINYGLTF_TYPE_VEC3, values, why))
    return fail("POSITION: " + why);
  size_t bad = 0;
  if (!allFinite(values, bad))
    return fail("POSITION of vertex " + std::to_string(bad / 3) + " is not finite");
  const size_t vertexCount = values.size() / 3;
  if (vertexCount > std::numeric_limits<uint32_t>::max()) return fail("too many vertices");
  out.positions = toVectors<glm::vec3>(values);

  if (auto normal = prim.attributes.find("NORMAL"); normal != prim.attributes.end()) {
    if (!readAccessor(m, normal->second, TINYGLTF_TYPE_VEC3, values, why))
      return fail("NORMAL: " + why);
    if (values.size() / 3 != vertexCount)
      return fail("NORMAL has " + std::to_string(values.size() / 3) + " elements, POSITION " +
                  std::to_string(vertexCount));
    out.normals = toVectors<glm::vec3>(values);
  }
  if (auto uv = prim.attributes.find("TEXCOORD_0"); uv != prim.attributes.end()) {
    if (!readAccessor(m, uv->second, TINYGLTF_TYPE_VEC2, values, why))
      return fail("TEXCOORD_0: " + why);
    if (values.size() / 2 != vertexCount)
      return fail("TEXCOORD_0 has " + std::to_string(values.size() / 2) + " elements, POSITION " +
                  std::to_string(vertexCount));
    if (!allFinite(values, bad))
      return fail("TEXCOORD_0 of vertex " + std::to_string(bad / 2) + " is not finite");
    out.uvs = toVectors<glm::vec2>(values);
    out.uvQuantum = accessorQuantum(m, uv->second, dracoQuantum);
  }
  // Further sets, TEXCOORD_1 on, as far as they run without a gap (glTF numbers them so).
  for (int set = 1; set < 64; ++set) {
    const std::string name = "TEXCOORD_" + std::to_string(set);
    auto uv = prim.attributes.find(name);
    if (uv == prim.attributes.end()) break;
    if (!readAccessor(m, uv->second, TINYGLTF_TYPE_VEC2, values, why)) return fail(name + ": " + why);
    if (values.size() / 2 != vertexCount)
      return fail(name + " has " + std::to_string(values.size() / 2) + " elements, POSITION " +
                  std::to_string(vertexCount));
    if (!allFinite(values, bad)) return fail(name + " of vertex " + std::to_string(bad / 2) + " is not finite");
    out.uvSets.push_back(toVectors<glm::vec2>(values));
  }
  if (auto color = prim.attributes.find("COLOR_0"); color != prim.attributes.end()) {
    const int a = color->second;
    const bool known = a >= 0 && size_t(a) < m.accessors.size();
    const int type = known ? m.accessors[size_t(a)].type : TINYGLTF_TYPE_VEC4;
    const int components = type == TINYGLTF_TYPE_VEC3 ? 3 : 4;
    if (!readAccessor(m, a, components == 3 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4, values, why))
      return fail("COLOR_0: " + why);
    if (values.size() / size_t(components) != vertexCount)
      return fail("COLOR_0 has " + std::to_string(values.size() / size_t(components)) + " elements, POSITION " +
                  std::to_string(vertexCount));
    if (!allFinite(values, bad))
      return fail("COLOR_0 of vertex " + std::to_string(bad / size_t(components)) + " is not finite");
    out.colors.resize(vertexCount);
    for (size_t v = 0; v < vertexCount; ++v)
      out.colors[v] = glm::vec4(values[components * v], values[components * v + 1], values[components * v + 2],
                                components == 4 ? values[4 * v + 3] : 1.0f);
    out.colorAlpha = components == 4;
  }
  if (auto tangent = prim.attributes.find("TANGENT"); tangent != prim.attributes.end()) {
    if (!readAccessor(m, tangent->second, TINYGLTF_TYPE_VEC4, values, why)) return fail("TANGENT: " + why);
    if (values.size() / 4 != vertexCount)
      return fail("TANGENT has " + std::to_string(values.size() / 4) + " elements, POSITION " + std::to_string(vertexCount));
    if (!allFinite(values, bad)) return fail("TANGENT of vertex " + std::to_string(bad / 4) + " is not finite");
    out.tangents = toVectors<glm::vec4>(values);
  }
  // Skinning: the first two sets (up to 8 influences; JOINTS_2 and on are not read, and the
  // weights read are scaled back to sum to 1). Broken skinning leaves the geometry usable: a
  // problem with the first set is a warning, and the primitive is read unskinned; with the
  // second, it is read with the first set alone.
  for (int set = 0; set < 2; ++set) {
    const std::string J = "JOINTS_" + std::to_string(set), W = "WEIGHTS_" + std::to_string(set);
    auto joints = prim.attributes.find(J), weights = prim.attributes.find(W);
    std::string problem;
    std::vector<uint32_t> ids;
    std::vector<float> w;
    if ((joints == prim.attributes.end()) != (weights == prim.attributes.end()))
      problem = joints == prim.attributes.end() ? W + " without " + J : J + " without " + W;
    else if (joints == prim.attributes.end())
      break;  // not skinned, or no more influences
    else if (!readAccessor(m, joints->second, TINYGLTF_TYPE_VEC4, ids, why))
      problem = J + ": " + why;
    else if (ids.size() / 4 != vertexCount)
      problem = J + " has " + std::to_string(ids.size() / 4) + " elements, POSITION " + std::to_string(vertexCount);
    else if (!readAccessor(m, weights->second, TINYGLTF_TYPE_VEC4, w, why))
      problem = W + ": " + why;
    else if (w.size() / 4 != vertexCount)
      problem = W + " has " + std::to_string(w.size() / 4) + " elements, POSITION " + std::to_string(vertexCount);
    else if (!allFinite(w, bad))
      problem = W + " of vertex " + std::to_string(bad / 4) + " is not finite";
    else
      for (size_t k = 0; k < ids.size() && problem.empty(); ++k)
        if (ids[k] > 0xFFFFu) problem = J + " of vertex " + std::to_string(k / 4) + " is over 65535";
    if (!problem.empty()) {
      warnings.push_back(where + problem + (set == 0 ? "; read unskinned" : "; read with the first 4 influences only"));
      break;
    }
    std::vector<glm::u16vec4>& outJoints = set == 0 ? out.joints : out.joints1;
    outJoints.resize(vertexCount);
    for (size_t v = 0; v < vertexCount; ++v)
      for (int k = 0; k < 4; ++k) outJoints[v][k] = uint16_t(ids[4 * v + size_t(k)]);
    (set == 0 ? out.weights : out.weights1) = toVectors<glm::vec4>(w);
  }
  // What was read sums to 1 again where influences were left out (a third set, or a broken second).
  if (!out.weights.empty() && (out.weights1.empty() || prim.attributes.count("JOINTS_2")))
    for (size_t v = 0; v < vertexCount; ++v) {
      double total = 0.0;
      for (int k = 0; k < 4; ++k) total += double(out.weights[v][k]) + (out.weights1.empty() ? 0.0 : double(out.weights1[v][k]));
      if (!(total > 0.0) || std::abs(total - 1.0) < 1e-6) continue;
      out.weights[v] = glm::vec4(glm::dvec4(out.weights[v]) / total);
      if (!out.weights1.empty()) out.weights1[v] = glm::vec4(glm::dvec4(out.weights1[v]) / total);
    }
  // Morph targets: POSITION displacements (zeros where a target has none), NORMAL ones when
  // every target has them. A broken target is a warning, and the primitive is read without
  // targets (its base shape is usable).
  if (!prim.targets.empty()) {
    std::string problem;
    bool normals = true;
    for (const auto& target : prim.targets) normals = normals && target.count("NORMAL") > 0;
    std::vector<std::vector<glm::vec3>> positions, normalDeltas;
    for (size_t t = 0; t < prim.targets.size() && problem.empty(); ++t) {
      for (const char* name : {"POSITION", "NORMAL"}) {
        const bool isPosition = std::string(name) == "POSITION";
        if (!isPosition && !normals) continue;
        std::vector<glm::vec3> deltas(vertexCount, glm::vec3(0.0f));
        if (auto it = prim.targets[t].find(name); it != prim.targets[t].end()) {
          if (!readAccessor(m, it->second, TINYGLTF_TYPE_VEC3, values, why)) {
            problem = "morph target " + std::to_string(t) + " " + name + ": " + why;
            break;
          }
          if (values.size() / 3 != vertexCount) {
            problem = "morph target " + std::to_string(t) + " " + name + " has " + std::to_string(values.size() / 3) +
                      " elements, POSITION " + std::to_string(vertexCount);
            break;
          }
          if (!allFinite(values, bad)) {
            problem = "morph target " + std::to_string(t) + " " + name + " is not finite";
            break;
          }
          deltas = toVectors<glm::vec3>(values);
        }
        (isPosition ? positions : normalDeltas).push_back(std::move(deltas));
      }
    }
    if (!problem.empty()) {
      warnings.push_back(where + problem + "; read without morph targets");
    } else {
      out.morphPositions = std::move(positions);
      out.morphNormals = std::move(normalDeltas);
    }
  }

  std::vector<uint32_t> list;
  if (prim.indices >= 0) {
    if (!readAccessor(m, prim.indices, TINYGLTF_TYPE_SCALAR, list, why))
      return fail("indices: " + why);
    for (size_t k = 0; k < list.size(); ++k)
      if (list[k] >= vertexCount)
        return fail("index " + std::to_string(list[k]) + " at position " + std::to_string(k) +
                    " is out of range (" + std::to_string(vertexCount) + " vertices)");
  } else {
    list.resize(vertexCount);
    std::iota(list.begin(), list.end(), 0u);
  }

  // Triangle lists from strips and fans, per the glTF spec's vertex orders: strip triangle i is
  // (i, i+1+i%2, i+2-i%2), which keeps odd triangles counter-clockwise; fan triangle i is
  // (i+1, i+2, 0).
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (list.size() % 3 != 0) {
      warnings.push_back(where + std::to_string(list.size() % 3) +
                         " trailing indices after the last whole triangle ignored");
      list.resize(list.size() - list.size() % 3);
    }
    out.indices = std::move(list);
  } else if (list.size() >= 3) {
    out.indices.reserve((list.size() - 2) * 3);
    for (size_t i = 0; i + 2 < list.size(); ++i) {
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        out.indices.insert(out.indices.end(), {list[i], list[i + 1 + i % 2], list[i + 2 - i % 2]});
      } else {
        out.indices.insert(out.indices.end(), {list[i + 1], list[i + 2], list[0]});
      }
    }
  }
  if (out.indices.empty()) {
    warnings.push_back(where + "no triangles; skipped");
    return Status::success();
  }
  out.usable = true;
  return Status::success();
}

// A primitive's KHR_materials_variants mappings, those that name a material and variants the
// document has (the others are dropped, with a warning).
static std::vector<VariantMapping> variantMappings(const tinygltf::Model& m, const tinygltf::Primitive& prim,
                                                   const std::string& where, std::vector<std::string>& warnings) {
  std::vector<VariantMapping> out;
  auto ext = prim.extensions.find("KHR_materials_variants");
  if (ext == prim.extensions.end() || !ext->second.Has("mappings") || !ext->second.Get("mappings").IsArray()) return out;
  size_t variantCount = 0;
  if (auto root = m.extensions.find("KHR_materials_variants");
      root != m.extensions.end() && root->second.Has("variants") && root->second.Get("variants").IsArray())
    variantCount = root->second.Get("variants").ArrayLen();
  const tinygltf::Value& mappings = ext->second.Get("mappings");
  size_t dropped = 0;
  for (size_t i = 0; i < mappings.ArrayLen(); ++i) {
    const tinygltf::Value& entry = mappings.Get(int(i));
    VariantMapping mapping;
    bool ok = entry.Has("material") && valueIndex(entry.Get("material"), mapping.material) &&
              size_t(mapping.material) < m.materials.size() && entry.Has("variants") && entry.Get("variants").IsArray();
    if (ok)
      for (size_t k = 0; k < entry.Get("variants").ArrayLen() && ok; ++k) {
        int variant = -1;
        ok = valueIndex(entry.Get("variants").Get(int(k)), variant) && size_t(variant) < variantCount;
        mapping.variants.push_back(variant);
      }
    if (ok) out.push_back(std::move(mapping));
    else ++dropped;
  }
  if (dropped)
    warnings.push_back(where + std::to_string(dropped) +
                       " KHR_materials_variants mapping(s) naming no material or variant of the file; ignored");
  return out;
}

// Moves a decoded primitive into world space for one node instance.
static Status instantiate(const tinygltf::Model& m, const LocalPrimitive& local,
                          const Instance& inst, int primIndex, const std::string& file,
                          MeshPrimitive& out, std::vector<std::string>& warnings) {
  const tinygltf::Node& node = m.nodes[size_t(inst.node)];
  const tinygltf::Mesh& mesh = m.meshes[size_t(node.mesh)];
  out.nodeName = node.name;
  out.meshName = mesh.name;
  out.node = inst.node;
  out.mesh = node.mesh;
  out.primitive = primIndex;
  out.gpuInstance = inst.gpuInstance;
  out.material = mesh.primitives[size_t(primIndex)].material;
  out.variants = variantMappings(m, mesh.primitives[size_t(primIndex)], file + ": " + out.label() + ": ", warnings);
  out.worldFromLocal = inst.world;

  out.positions.resize(local.positions.size());
  for (size_t i = 0; i < local.positions.size(); ++i) {
    const glm::dvec4 p = inst.world * glm::dvec4(glm::dvec3(local.positions[i]), 1.0);
    out.positions[i] = glm::vec3(p);
    if (!std::isfinite(out.positions[i].x) || !std::isfinite(out.positions[i].y) ||
        !std::isfinite(out.positions[i].z))
      return invalid(file, out.label() + ": world-space POSITION of vertex " + std::to_string(i) +
                               " is not finite");
  }

  // A mirroring transform turns counter-clockwise triangles clockwise: swap two corners back.
  const glm::dmat3 linear(inst.world);
  const double det = glm::determinant(linear);
  out.indices = local.indices;
  if (det < 0.0) {
    for (size_t t = 0; t + 2 < out.indices.size(); t += 3)
      std::swap(out.indices[t + 1], out.indices[t + 2]);
    out.windingFlipped = true;
  }
  out.uvs = local.uvs;
  out.uvQuantum = local.uvQuantum;
  out.uvSets = local.uvSets;
  out.colors = local.colors;
  out.colorAlpha = local.colorAlpha;
  out.joints = local.joints;  // (the node's skin is set by the caller)
  out.weights = local.weights;
  out.joints1 = local.joints1;
  out.weights1 = local.weights1;
  // Morph displacements are vectors: positions' take the linear part of the transform, normals'
  // its inverse transpose (the writer takes both back the same way).
  {
    const glm::dmat3 lin(inst.world);
    const double d = glm::determinant(lin);
    const glm::dmat3 nrm = d != 0.0 && std::isfinite(d) ? glm::transpose(glm::inverse(lin)) : glm::dmat3(0.0);
    for (const auto& target : local.morphPositions) {
      out.morphPositions.emplace_back(target.size());
      for (size_t i = 0; i < target.size(); ++i) out.morphPositions.back()[i] = glm::vec3(lin * glm::dvec3(target[i]));
    }
    for (const auto& target : local.morphNormals) {
      out.morphNormals.emplace_back(target.size());
      for (size_t i = 0; i < target.size(); ++i) out.morphNormals.back()[i] = glm::vec3(nrm * glm::dvec3(target[i]));
    }
  }
  // Tangents are directions on the surface: they take the transform itself (renormalized), and
  // a mirroring one flips their handedness (w) so the bitangent keeps its direction. A singular
  // transform leaves none to keep.
  if (!local.tangents.empty() && det != 0.0 && std::isfinite(det)) {
    out.tangents.resize(local.tangents.size());
    for (size_t i = 0; i < local.tangents.size(); ++i) {
      const glm::vec4& t = local.tangents[i];
      glm::dvec3 d = linear * glm::dvec3(t);
      const double len = glm::length(d);
      d = std::isfinite(len) && len > 1e-300 ? d / len : glm::dvec3(1.0, 0.0, 0.0);
      const float w = (t.w < 0.0f) != (det < 0.0) ? -1.0f : 1.0f;
      out.tangents[i] = glm::vec4(glm::vec3(d), w);
    }
  }

  if (local.normals.empty()) return Status::success();
  // Normals take the inverse-transpose. A singular transform has none; those normals (and any
  // zero or broken input normal) are rebuilt from the surrounding world-space triangles below.
  const bool invertible = det != 0.0 && std::isfinite(det);
  const glm::dmat3 normalMatrix =
      invertible ? glm::transpose(glm::inverse(linear)) : glm::dmat3(0.0);
  out.normals.resize(local.normals.size());
  std::vector<size_t> broken;
  for (size_t i = 0; i < local.normals.size(); ++i) {
    const glm::dvec3 n = normalMatrix * glm::dvec3(local.normals[i]);
    const double length = glm::length(n);
    if (length > 0.0 && std::isfinite(length)) {
      out.normals[i] = glm::vec3(n / length);
    } else {
      broken.push_back(i);
    }
  }
  if (broken.empty()) return Status::success();
  std::vector<glm::dvec3> faceSum(out.positions.size(), glm::dvec3(0.0));
  for (size_t t = 0; t + 2 < out.indices.size(); t += 3) {
    const glm::dvec3 a(out.positions[out.indices[t]]), b(out.positions[out.indices[t + 1]]),
        c(out.positions[out.indices[t + 2]]);
    const glm::dvec3 area = glm::cross(b - a, c - a);  // length = twice the area: area weighting
    for (int k = 0; k < 3; ++k) faceSum[out.indices[t + k]] += area;
  }
  for (size_t i : broken) {
    const double length = glm::length(faceSum[i]);
    out.normals[i] = length > 0.0 ? glm::vec3(faceSum[i] / length) : glm::vec3(0.0f, 0.0f, 1.0f);
  }
  warnings.push_back(
      file + ": " + out.label() + ": " + std::to_string(broken.size()) +
      " normals are zero, not finite or under a singular transform; rebuilt from faces");
  return Status::success();
}

// Every skin, decoded: joints, skeleton, inverse bind matrices (MAT4, one per joint at least).
// A skin whose matrices cannot be read is dropped with a warning (its meshes are then read
// unskinned): skinning never blocks the transfer. skinIndex maps the file's skins to `out`'s.
static void decodeSkins(const tinygltf::Model& m, const std::string& file, std::vector<SkinInfo>& out,
                        std::vector<int>& skinIndex, std::vector<std::string>& warnings) {
  skinIndex.assign(m.skins.size(), -1);
  for (size_t i = 0; i < m.skins.size(); ++i) {
    const tinygltf::Skin& skin = m.skins[i];
    SkinInfo info;
    info.name = skin.name;
    info.joints = skin.joints;  // (checkReferences checked them against the nodes)
    info.skeleton = skin.skeleton;
    info.fileIndex = i;
    std::string why;
    if (info.joints.empty()) why = "no joints";
    if (why.empty() && skin.inverseBindMatrices >= 0) {
      std::vector<float> values;
      size_t bad = 0;
      if (!readAccessor(m, skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4, values, why))
        why = why.empty() ? "unreadable inverse bind matrices" : why;
      else if (values.size() / 16 < info.joints.size())
        why = std::to_string(values.size() / 16) + " inverse bind matrices for " + std::to_string(info.joints.size()) + " joints";
      else if (!allFinite(values, bad))
        why = "an inverse bind matrix is not finite";
      for (size_t j = 0; j < info.joints.size() && why.empty(); ++j)  // column-major, as glTF stores them
        info.inverseBind.push_back(glm::make_mat4(&values[16 * j]));
    }
    if (!why.empty()) {
      warnings.push_back(file + ": skin " + std::to_string(i) + ": " + why + "; its meshes are read unskinned");
      continue;
    }
    skinIndex[i] = int(out.size());
    out.push_back(std::move(info));
  }
}

// The node channels (translation, rotation, scale, and morph weights of the node's mesh) of every
// animation, decoded. Channels that target no node (KHR_animation_pointer) are not read
// (notCarried counts them);
// a channel whose sampler is malformed (a bad accessor, counts that disagree, times that go
// back, values that are not finite) is dropped with a warning: an animation never blocks the
// transfer.
static void decodeAnimations(const tinygltf::Model& m, const std::string& file, std::vector<NodeAnimation>& out,
                             std::vector<std::string>& warnings) {
  for (size_t a = 0; a < m.animations.size(); ++a) {
    const tinygltf::Animation& anim = m.animations[a];
    NodeAnimation decoded;
    decoded.name = anim.name;
    decoded.fileIndex = a;
    std::map<int, int> samplerOf;  // file sampler -> decoded.samplers index
    for (size_t c = 0; c < anim.channels.size(); ++c) {
      const tinygltf::AnimationChannel& ch = anim.channels[c];
      const std::string& path = ch.target_path;
      if (ch.target_node < 0 || size_t(ch.target_node) >= m.nodes.size()) continue;
      if (path != "translation" && path != "rotation" && path != "scale" && path != "weights") continue;
      int components = path == "rotation" ? 4 : 3;
      if (path == "weights") {  // one per morph target of the node's mesh
        const int mesh = m.nodes[size_t(ch.target_node)].mesh;
        components = mesh >= 0 && size_t(mesh) < m.meshes.size() && !m.meshes[size_t(mesh)].primitives.empty()
                         ? int(m.meshes[size_t(mesh)].primitives[0].targets.size())
                         : 0;
        if (components == 0) continue;
      }
      const std::string where = file + ": animation " + std::to_string(a) + " channel " + std::to_string(c) + ": ";
      auto it = samplerOf.find(ch.sampler);
      if (it == samplerOf.end()) {
        if (ch.sampler < 0 || size_t(ch.sampler) >= anim.samplers.size()) {
          warnings.push_back(where + "sampler " + std::to_string(ch.sampler) + " out of range; dropped");
          continue;
        }
        const tinygltf::AnimationSampler& src = anim.samplers[size_t(ch.sampler)];
        NodeAnimation::Sampler sampler;
        sampler.components = components;
        sampler.interpolation = src.interpolation.empty() ? "LINEAR" : src.interpolation;
        std::string why;
        const int valueType = path == "weights" ? TINYGLTF_TYPE_SCALAR : components == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3;
        if (sampler.interpolation != "LINEAR" && sampler.interpolation != "STEP" && sampler.interpolation != "CUBICSPLINE")
          why = "unknown interpolation " + shortQuote(sampler.interpolation);
        else if (!readAccessor(m, src.input, TINYGLTF_TYPE_SCALAR, sampler.input, why) ||
                 !readAccessor(m, src.output, valueType, sampler.output, why))
          why = why.empty() ? "unreadable accessor" : why;
        else if (sampler.input.empty())
          why = "no keys";
        else if (sampler.output.size() != sampler.input.size() * size_t(components) *
                                              (sampler.interpolation == "CUBICSPLINE" ? 3 : 1))
          why = std::to_string(sampler.output.size() / size_t(components)) + " values for " +
                std::to_string(sampler.input.size()) + " keys";
        else
          for (size_t k = 0; k < sampler.input.size() && why.empty(); ++k)
            if (!std::isfinite(sampler.input[k]) || (k > 0 && sampler.input[k] < sampler.input[k - 1]))
              why = "key times not finite and non-decreasing";
        for (float v : sampler.output)
          if (why.empty() && !std::isfinite(v)) why = "a value is not finite";
        if (!why.empty()) {
          warnings.push_back(where + why + "; dropped");
          continue;
        }
        it = samplerOf.emplace(ch.sampler, int(decoded.samplers.size())).first;
        decoded.samplers.push_back(std::move(sampler));
      } else if (decoded.samplers[size_t(it->second)].components != components) {
        warnings.push_back(where + "its sampler also animates another kind of property; dropped");
        continue;
      }
      decoded.channels.push_back({it->second, ch.target_node, path});
    }
    if (!decoded.channels.empty()) out.push_back(std::move(decoded));
  }
}

// ------------------------------------------------------------------------------------------------
// Entry points

// Once every primitive is decoded into world space, the buffers' bytes are only needed for
// images that kept no copy of their own (keepImageBytes copies every image tinygltf hands it, so
// normally none): freeing the rest drops a second copy of both input files for the whole
// transfer (6.5 MB of the 78 MB heap peak on the shoe last 100k -> 120k). The Buffer entries
// (names, URIs, byte lengths) stay; nothing after loading reads accessors again.
static void releaseDecodedBuffers(tinygltf::Model& model) {
  std::vector<bool> needed(model.buffers.size(), false);
  for (const tinygltf::Image& image : model.images)
    if (image.image.empty() && image.bufferView >= 0 && size_t(image.bufferView) < model.bufferViews.size()) {
      const int buffer = model.bufferViews[size_t(image.bufferView)].buffer;
      if (buffer >= 0 && size_t(buffer) < needed.size()) needed[size_t(buffer)] = true;
    }
  for (size_t b = 0; b < model.buffers.size(); ++b)
    if (!needed[b]) detail::release(model.buffers[b].data);
}

// LoadOptions::originNearScene: the centre of the scene's bounds [lo, hi], on a grid of the power
// of two at or above their diagonal (so a file moved a little keeps its origin), when it lies
// farther from (0, 0, 0) than kFarOrigin diagonals; else (0, 0, 0), and the scene is read as before.
// kFarOrigin diagonals away a float's step is 1e-6 of the model (a 4096 texture's 1/250 texel).
static constexpr double kFarOrigin = 16.0;
static glm::dvec3 farOrigin(const glm::dvec3& lo, const glm::dvec3& hi) {
  const double diagonal = glm::length(hi - lo);
  const glm::dvec3 centre = (lo + hi) * 0.5;
  if (!std::isfinite(diagonal) || !(glm::length(centre) > kFarOrigin * diagonal)) return glm::dvec3(0.0);
  const double step = diagonal > 0 ? std::exp2(std::ceil(std::log2(diagonal))) : 1.0;
  const glm::dvec3 origin = glm::round(centre / step) * step;
  return std::isfinite(origin.x) && std::isfinite(origin.y) && std::isfinite(origin.z) ? origin : glm::dvec3(0.0);
}

// The whole file, at most `most` bytes of it. Returns "" or why not.
static std::string readWholeFile(const std::string& path, uint64_t most, std::vector<unsigned char>& bytes) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return std::string("cannot open: ") + std::strerror(errno);
  const std::streamoff size = in.tellg();
  if (size < 0 || uint64_t(size) > most) return "too large";
  bytes.resize(size_t(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) return "read error";
  return "";
}

static Status loadImpl(const unsigned char* data, size_t size, const std::string& baseDir,
                       const std::string& name, const std::string& inputFile,
                       const LoadOptions& options, LoadedScene& out) {
  const bool glbMagic = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (!glbMagic && (hasExtension(name, ".obj") || hasExtension(name, ".ply"))) {
    // Read as the GLB it makes; the document and the messages keep the file's name.
    std::vector<unsigned char> glb;
    std::vector<std::string> notes;
    // An OBJ's MTL libraries and textures, a PLY's texture, beside it: read under the rules of
    // glTF URIs.
    std::vector<std::string> libraries;
    const detail::ReadBeside readBeside = [&](const std::string& relative, std::vector<unsigned char>* bytes) -> std::string {
      FileAccess scratch;
      std::string path;
      if (std::string why = allowExternalUri(detail::uriFromPath(relative), baseDir, options, scratch, path); !why.empty())
        return why;
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) return "no such file";
      if (!bytes) return "";
      if (!readWholeFile(path, uint64_t(1) << 30, *bytes).empty()) return "cannot read it";
      libraries.push_back(path);
      return "";
    };
    const std::string why = hasExtension(name, ".obj") ? detail::objToGlb(data, size, readBeside, glb, notes)
                                                       : detail::plyToGlb(data, size, readBeside, glb, notes);
    if (!why.empty()) return invalid(name, why);
    const Status status = loadImpl(glb.data(), glb.size(), baseDir, name, inputFile, options, out);
    for (const std::string& note : notes) out.warnings.push_back(name + ": " + note);
    // The libraries read count as read by the load (a Makefile's dependencies), after the file.
    out.filesRead.insert(out.filesRead.begin() + std::min<size_t>(out.filesRead.size(), 1), libraries.begin(), libraries.end());
    return status;
  }
  // Another format given by mistake (a remesher's PLY, an image) is named, instead of a JSON
  // parser's complaint about its first byte.
  if (!glbMagic) {
    size_t first = 0;
    if (size >= 3 && std::memcmp(data, "\xEF\xBB\xBF", 3) == 0) first = 3;  // a UTF-8 byte order mark
    while (first < size && std::isspace(data[first])) ++first;
    if (first >= size || data[first] != '{')
      if (const std::string what = detail::describeForeignFile(data, size); !what.empty())
        return invalid(name, "not a glTF file: it looks like " + what +
                                 "; this tool reads glTF 2.0 (.gltf, .glb), Wavefront OBJ (.obj) and PLY (.ply)");
  }
  Container container;
  if (std::string why = parseContainer(data, size, hasGlbExtension(name), container); !why.empty())
    return invalid(name, why);
  if (!nestingWithin(container.json, container.jsonSize, 128))
    return invalid(name, "JSON is nested too deeply");
  json root;
  try {
    root = json::parse(container.json, container.json + container.jsonSize);
  } catch (const json::exception& e) {
    return invalid(name, std::string("invalid JSON: ") + e.what());
  }
  PreCheck pre;
  if (Status s = preCheck(root, container, baseDir, options, name, pre); !s) return s;
  // EXT_meshopt_compression and KHR_draco_mesh_compression: tinygltf gets a copy whose data-less
  // fallback buffers and bufferView-less Draco indices are stubs.
  const auto fallbacks = stubMeshoptFallbacks(root);
  bool dracoStubbed = false;
  if (std::string why = stubDracoIndices(root, dracoStubbed); !why.empty()) return invalid(name, why);
  std::string stubbedJson;
  std::vector<unsigned char> stubbedGlb;
  const unsigned char* glbData = data;
  uint32_t glbLength = container.glbLength;
  const char* jsonText = container.json;
  size_t jsonSize = container.jsonSize;
  if (!fallbacks.empty() || dracoStubbed) {
    stubbedJson = root.dump();
    jsonText = stubbedJson.data();
    jsonSize = stubbedJson.size();
    if (container.glb) {
      while (stubbedJson.size() % 4) stubbedJson.push_back(' ');
      jsonText = stubbedJson.data();
      jsonSize = stubbedJson.size();
      const size_t binStart = 20 + container.jsonSize;  // the BIN chunk (header included), if any
      const size_t rest = container.glbLength > binStart ? container.glbLength - binStart : 0;
      const uint64_t total = 20 + uint64_t(stubbedJson.size()) + rest;
      if (total > 0xffffffffu) return invalid(name, "GLB too large");
      auto u32 = [&](uint32_t v) { for (int k = 0; k < 4; ++k) stubbedGlb.push_back((unsigned char)(v >> (8 * k))); };
      u32(0x46546C67);
      u32(2);
      u32(uint32_t(total));
      u32(uint32_t(stubbedJson.size()));
      u32(0x4E4F534A);
      stubbedGlb.insert(stubbedGlb.end(), stubbedJson.begin(), stubbedJson.end());
      stubbedGlb.insert(stubbedGlb.end(), data + binStart, data + binStart + rest);
      glbData = stubbedGlb.data();
      glbLength = uint32_t(total);
    }
  }
  root = json();  // tinygltf parses its own copy; free ours

  auto document = std::make_shared<Document>();
  document->path = inputFile;
  document->baseDir = baseDir;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keepImageBytes, nullptr);
  loader.SetFsCallbacks(
      {&fsFileExists, &fsExpandFilePath, &fsReadWholeFile, &fsWriteWholeFile, &pre.access});
  std::string err, warn;  // tinygltf's only warnings are about images, which finishImages reports
  const bool loaded =
      container.glb
          ? loader.LoadBinaryFromMemory(&document->model, &err, &warn, glbData, glbLength,
                                        baseDir)
          : loader.LoadASCIIFromString(&document->model, &err, &warn, jsonText,
                                       static_cast<unsigned int>(jsonSize), baseDir);
  if (!loaded) return invalid(name, err.empty() ? "tinygltf could not load the document" : err);
  tinygltf::Model& model = document->model;
  stubbedJson = std::string();
  stubbedGlb = std::vector<unsigned char>();
  if (!fallbacks.empty())
    if (std::string why = decodeMeshoptViews(model, fallbacks); !why.empty()) return invalid(name, why);
  // KHR_draco_mesh_compression (after meshopt: a Draco bufferView could lie in a decoded one).
  std::map<int, float> dracoQuantum;
  if (std::string why = detail::decodeDracoPrimitives(model, dracoQuantum); !why.empty()) return invalid(name, why);

  if (!inputFile.empty()) out.filesRead.push_back(inputFile);
  out.filesRead.insert(out.filesRead.end(), pre.access.read.begin(), pre.access.read.end());
  finishImages(model, pre, name, out.warnings);
  if (std::string why = checkReferences(model); !why.empty()) return invalid(name, why);

  for (const tinygltf::Material& mat : model.materials)
    out.materials.push_back(materialInfo(model, mat));

  std::vector<Instance> instances;
  if (Status s = collectInstances(model, name, options.expandGpuInstances, instances, out.gpuInstances, out.warnings); !s)
    return s;
  std::vector<int> skinIndex;
  decodeSkins(model, name, out.skins, skinIndex, out.warnings);
  std::vector<std::vector<LocalPrimitive>> decoded(model.meshes.size());
  for (const Instance& inst : instances) {
    const int meshIndex = model.nodes[size_t(inst.node)].mesh;
    const tinygltf::Mesh& mesh = model.meshes[size_t(meshIndex)];
    std::vector<LocalPrimitive>& locals = decoded[size_t(meshIndex)];
    if (locals.empty() && !mesh.primitives.empty()) {  // first instance of this mesh
      locals.resize(mesh.primitives.size());
      for (size_t p = 0; p < mesh.primitives.size(); ++p)
        if (Status s = decodePrimitive(model, meshIndex, int(p), name, dracoQuantum, locals[p], out.warnings); !s)
          return s;
    }
  }
  // Calls f(joint) for each influence of vertex v with a non-zero weight, of both sets read.
  auto forEachWeightedJoint = [](const LocalPrimitive& local, size_t v, const auto& f) {
    for (int k = 0; k < 4; ++k) {
      if (local.weights[v][k] != 0.0f) f(local.joints[v][k]);
      if (!local.joints1.empty() && local.weights1[v][k] != 0.0f) f(local.joints1[v][k]);
    }
  };
  // The skin (out.skins index, -1: none) a decoded primitive of a node is read with, and whether
  // its weighted influences name joints its skin lacks (then it is read unskinned).
  auto skinOf = [&](int node, const LocalPrimitive& local, bool& unfit) {
    unfit = false;
    if (local.joints.empty()) return -1;
    const int fileSkin = model.nodes[size_t(node)].skin;
    const int skin = fileSkin >= 0 && size_t(fileSkin) < skinIndex.size() ? skinIndex[size_t(fileSkin)] : -1;
    for (size_t v = 0; v < local.joints.size() && skin >= 0 && !unfit; ++v)
      forEachWeightedJoint(local, v, [&](uint16_t joint) { unfit = unfit || joint >= out.skins[size_t(skin)].joints.size(); });
    return skin;
  };
  {  // Each skin's placement at rest, over the joints its meshes weight.
    std::vector<std::vector<char>> used(out.skins.size());
    for (size_t s = 0; s < out.skins.size(); ++s) used[s].assign(out.skins[s].joints.size(), 0);
    for (const Instance& inst : instances)
      for (const LocalPrimitive& local : decoded[size_t(model.nodes[size_t(inst.node)].mesh)]) {
        bool unfit = false;
        const int skin = local.usable ? skinOf(inst.node, local, unfit) : -1;
        if (skin < 0 || unfit) continue;
        for (size_t v = 0; v < local.joints.size(); ++v)
          forEachWeightedJoint(local, v, [&](uint16_t joint) { used[size_t(skin)][joint] = 1; });
      }
    std::vector<glm::dmat4> world;
    std::vector<char> ok;
    nodeWorldTransforms(model, world, ok);
    for (size_t s = 0; s < out.skins.size(); ++s) restPlacement(out.skins[s], used[s], world, ok);
  }
  // A skinned mesh is placed where a renderer draws it at rest: by its skin, not its node.
  auto placement = [&](const Instance& inst, const LocalPrimitive& local) {
    bool unfit = false;
    const int skin = skinOf(inst.node, local, unfit);
    return skin >= 0 && !unfit && out.skins[size_t(skin)].restUniform ? out.skins[size_t(skin)].worldFromBind : inst.world;
  };
  // World space less out.origin (LoadOptions): floats hold the model's positions as precisely as
  // they would at (0, 0, 0), where the file places it far away (a float's step at 5,000,000 is 0.5).
  out.origin = options.origin;
  if (options.originNearScene) {
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (const Instance& inst : instances)
      for (const LocalPrimitive& local : decoded[size_t(model.nodes[size_t(inst.node)].mesh)]) {
        if (!local.usable || local.positions.empty()) continue;
        glm::dvec3 llo(local.positions[0]), lhi(local.positions[0]);
        for (const glm::vec3& q : local.positions) llo = glm::min(llo, glm::dvec3(q)), lhi = glm::max(lhi, glm::dvec3(q));
        const glm::dmat4 world = placement(inst, local);
        for (int c = 0; c < 8; ++c) {
          const glm::dvec3 corner(c & 1 ? lhi.x : llo.x, c & 2 ? lhi.y : llo.y, c & 4 ? lhi.z : llo.z);
          const glm::dvec3 w(world * glm::dvec4(corner, 1.0));
          lo = glm::min(lo, w), hi = glm::max(hi, w);
        }
      }
    out.origin = farOrigin(lo, hi);
  }
  const bool shifted = out.origin != glm::dvec3(0.0);
  const glm::dmat4 shift = glm::translate(glm::dmat4(1.0), -out.origin);
  std::vector<char> posedWarned(out.skins.size(), 0);
  for (const Instance& inst : instances) {
    const std::vector<LocalPrimitive>& locals = decoded[size_t(model.nodes[size_t(inst.node)].mesh)];
    for (size_t p = 0; p < locals.size(); ++p) {
      if (!locals[p].usable) continue;
      const LocalPrimitive& local = locals[p];
      bool unfit = false;
      const int skin = skinOf(inst.node, local, unfit);
      Instance placed = inst;
      placed.world = placement(inst, local);
      if (shifted) placed.world = shift * placed.world;
      if (skin >= 0 && !unfit && !out.skins[size_t(skin)].restUniform && !posedWarned[size_t(skin)]) {
        posedWarned[size_t(skin)] = 1;
        out.warnings.push_back(name + ": skin " + std::to_string(out.skins[size_t(skin)].fileIndex) +
                               ": its joints at rest do not all undo their inverse bind matrices the same way (a posed "
                               "file); its meshes are placed by their node transforms");
      }
      MeshPrimitive primitive;
      if (Status s = instantiate(model, local, placed, int(p), name, primitive, out.warnings); !s)
        return s;
      if (!primitive.joints.empty()) {
        primitive.skin = unfit ? -1 : skin;
        if (unfit)
          out.warnings.push_back(name + ": " + primitive.label() + ": JOINTS_0 names a joint its skin does not have; read unskinned");
        if (primitive.skin < 0) {
          primitive.joints.clear();
          primitive.weights.clear();
          primitive.joints1.clear();
          primitive.weights1.clear();
        }
      }
      out.primitives.push_back(std::move(primitive));
    }
  }
  // The skins' rest placement in the same world space (placement() above read them unshifted).
  if (shifted)
    for (SkinInfo& info : out.skins) info.worldFromBind = shift * info.worldFromBind;
  decodeAnimations(model, name, out.animations, out.warnings);
  releaseDecodedBuffers(model);
  out.document = std::move(document);
  return Status::success();
}

// Runs loadImpl with a clean `out`, and turns anything thrown (allocation failures, tinygltf
// internals) into an error instead of a crash; on failure `out` holds only the path.
static Status loadGuarded(const unsigned char* data, size_t size, const std::string& baseDir,
                          const std::string& name, const std::string& inputFile,
                          const LoadOptions& options, LoadedScene& out) {
  out = LoadedScene{};
  out.path = name;
  Status status;
  try {
    status = loadImpl(data, size, baseDir, name, inputFile, options, out);
  } catch (const std::bad_alloc&) {
    status = invalid(name, "out of memory");
  } catch (const std::exception& e) {
    status = invalid(name, e.what());
  }
  if (!status) {
    out = LoadedScene{};
    out.path = name;
  }
  return status;
}

Status loadScene(const std::string& path, const LoadOptions& options, LoadedScene& out) {
  out = LoadedScene{};
  out.path = path;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return invalid(path, fs::exists(path, ec) ? "not a regular file" : "no such file");
  std::vector<unsigned char> bytes;
  if (std::string why = readWholeFile(path, std::numeric_limits<uint32_t>::max(), bytes); !why.empty())
    return invalid(path, why == "too large" ? "file is larger than 4 GiB" : why);
  std::string baseDir = fs::path(path).parent_path().string();
  if (baseDir.empty()) baseDir = ".";
  return loadGuarded(bytes.data(), bytes.size(), baseDir, path, path, options, out);
}

Status loadSceneFromMemory(const unsigned char* data, size_t size, const std::string& baseDir,
                           const std::string& name, const LoadOptions& options, LoadedScene& out) {
  static const unsigned char kEmpty = 0;
  return loadGuarded(data != nullptr ? data : &kEmpty, data != nullptr ? size : 0, baseDir, name,
                     "", options, out);
}

}  // namespace uvp
