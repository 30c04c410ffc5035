// Writing the result: the remesh's scene (node tree, cameras, lights, extras) with its meshes
// rebuilt from the output primitives, and the original's materials, textures, samplers and images.
//
// tinygltf serializes the model, but its writer has habits we cannot use as is: for .gltf it
// always embeds buffers as data URIs when writing to a stream, its default image writer re-encodes
// images, and it drops sampler extensions and writes perspective "zfar": 0. So we serialize a model
// WITHOUT buffers, parse the JSON back with nlohmann (tinygltf's own JSON library), patch it, and
// assemble the .glb container or the .gltf text ourselves.
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>
#include <sstream>
#include <string>
#include <vector>

#ifdef _WIN32
#include <process.h>
#define UVP_GETPID _getpid
#else
#include <unistd.h>
#define UVP_GETPID getpid
#endif

#include "document.h"
#include "draco_write.h"
#include "optimize.h"
#include "pack.h"
#include "release.h"
#include "transfer_internal.h"
#include "uvpreserve/gltf.h"
#include "uvpreserve/quality.h"

namespace uvp {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Bytes = std::vector<unsigned char>;

namespace {

// An image of the original, as the bytes that go into the output unchanged.
struct ImageData {
  Bytes bytes;
  std::string mimeType;  // may be "" for .gltf output when the format is unknown
  std::string uri;       // the original's uri ("" when it was embedded)
};

// The output model before serialization. model.buffers stays empty: the single buffer is added
// to the JSON afterwards (see the file comment); its bufferViews already point at buffer 0.
struct BuiltScene {
  tinygltf::Model model;
  Bytes bin;
  std::vector<ImageData> images;                // one per model.images entry
  std::vector<std::string> requiredCandidates;  // extensionsRequired of both inputs
  // KHR_mesh_quantization / EXT_meshopt_compression (WriteOptions::quantize, ::compress).
  std::vector<std::string> extraUsed;           // extensions no JSON object names (quantization)
  std::map<int, detail::UvQuantization> uvQuantization;  // per material: KHR_texture_transform
  Bytes fallback;                               // compress: the uncompressed views (buffer 1)
  struct CompressedView {
    int view = -1;
    size_t count = 0, stride = 0;
    bool triangles = false;
    std::vector<uint32_t> indices;  // triangles: the indices to encode
    size_t vertexCount = 0;
    std::vector<unsigned char> filtered;  // attributes through a filter: the bytes to encode
    std::string filter;                   // "OCTAHEDRAL" then
    size_t byteOffset = 0, byteLength = 0;  // of the encoded bytes in buffer 0
  };
  std::vector<CompressedView> compressed;
  // KHR_draco_mesh_compression (WriteOptions::draco) with quantization: the TEXCOORD_0 bits of
  // each output primitive (by its index; 0: lossless).
  std::map<size_t, int> dracoUvBits;
  WrittenGeometry written;  // what appendPrimitive stored
};

// What appendPrimitive needs besides the primitive: where views go, and the quantization.
struct GeometrySink {
  BuiltScene* built = nullptr;
  const WriteOptions* options = nullptr;
  const detail::PositionQuantization* positions = nullptr;  // this node's, when quantizing
  bool dracoQuantize = false;  // with WriteOptions::draco: the requested quantize, Draco's to do
};

// A file to be written: its final path and its contents.
}  // namespace

static size_t alignUp4(size_t n) { return (n + 3) & ~size_t(3); }

static std::string lowerAscii(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return s;
}

// Appends `size` bytes as a new bufferView of buffer 0, at a 4-byte aligned offset (every
// component type we write is at most 4 bytes, and GLB chunks are 4-aligned).
static int appendBufferView(tinygltf::Model& model, Bytes& bin, const void* data, size_t size,
                            int target) {
  bin.resize(alignUp4(bin.size()), 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = bin.size();
  view.byteLength = size;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  bin.insert(bin.end(), p, p + size);
  model.bufferViews.push_back(view);
  return int(model.bufferViews.size() - 1);
}

static bool allFinite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// A vertex attribute or index bufferView: into buffer 0, or with compression into the fallback
// buffer 1, recorded for encoding once the whole buffer is known. `stride` is the element size.
static int appendGeometryView(GeometrySink& sink, const void* data, size_t size, size_t count,
                              size_t stride, int target, const std::vector<uint32_t>* triangles,
                              size_t vertexCount) {
  BuiltScene& b = *sink.built;
  tinygltf::Model& model = b.model;
  int view = -1;
  if (!sink.options->compress) {
    view = appendBufferView(model, b.bin, data, size, target);
  } else {
    b.fallback.resize(alignUp4(b.fallback.size()), 0);
    tinygltf::BufferView v;
    v.buffer = 1;
    v.byteOffset = b.fallback.size();
    v.byteLength = size;
    v.target = target;
    const auto* bytes = static_cast<const unsigned char*>(data);
    b.fallback.insert(b.fallback.end(), bytes, bytes + size);
    model.bufferViews.push_back(v);
    view = int(model.bufferViews.size() - 1);
    BuiltScene::CompressedView c;
    c.view = view;
    c.count = count;
    c.stride = stride;
    c.triangles = triangles != nullptr;
    if (triangles) c.indices = *triangles;
    c.vertexCount = vertexCount;
    b.compressed.push_back(std::move(c));
  }
  // Attribute elements are 4-byte aligned; a padded element (quantized VEC3) needs the stride.
  if (target == TINYGLTF_TARGET_ARRAY_BUFFER && (sink.options->compress || sink.options->quantize))
    model.bufferViews[size_t(view)].byteStride = stride;
  return view;
}

template <typename T>
static int appendGeometryAccessor(GeometrySink& sink, const std::vector<T>& values, size_t count,
                                  size_t components, int componentType, int type, bool normalized,
                                  int target, const std::vector<uint32_t>* triangles = nullptr,
                                  size_t vertexCount = 0) {
  tinygltf::Model& model = sink.built->model;
  tinygltf::Accessor accessor;
  accessor.bufferView = appendGeometryView(sink, values.data(), values.size() * sizeof(T), count,
                                           components * sizeof(T), target, triangles, vertexCount);
  accessor.componentType = componentType;
  accessor.count = count;
  accessor.type = type;
  accessor.normalized = normalized;
  model.accessors.push_back(std::move(accessor));
  return int(model.accessors.size() - 1);
}

// One vertex attribute exactly as it will be stored: `size` bytes per vertex.
struct StoredAttribute {
  std::string name;
  std::vector<unsigned char> bytes;
  size_t size = 0;        // bytes per vertex (a multiple of 4 when quantized or compressed)
  size_t components = 0;  // of the accessor type
  int componentType = 0, type = 0;
  bool normalized = false;
  // Compressed through a meshopt filter: what the file stores (`bytes` is what a reader decodes).
  std::vector<unsigned char> filtered;
  std::string filter;
};

template <typename T>
static StoredAttribute storedAttribute(const char* name, const std::vector<T>& values, size_t components,
                                       size_t perVertex, int componentType, int type, bool normalized) {
  StoredAttribute a;
  a.name = name;
  const auto* bytes = reinterpret_cast<const unsigned char*>(values.data());
  a.bytes.assign(bytes, bytes + values.size() * sizeof(T));
  a.size = perVertex * sizeof(T);
  a.components = components;
  a.componentType = componentType;
  a.type = type;
  a.normalized = normalized;
  return a;
}

// Merges vertices whose stored attributes are byte-for-byte equal. Quantization makes vertices
// that differed by less than a step identical in the file, and a renderer would transform each
// copy; merging them keeps the output exactly as it draws. Triangles that collapse to a line or a
// point (two corners now one vertex) draw nothing and go too, unless nothing would be left. When
// anything merged, or always with `orderAlways` (WriteOptions::orderStored), the draw order is
// optimized on the merged vertices (the vertex cache sees the shared vertices only now; `local`
// gives the overdraw order its positions).
static void weldStoredVertices(std::vector<StoredAttribute>& attributes, const std::vector<glm::dvec3>& local,
                               std::vector<uint32_t>& indices, size_t& vertexCount, double overdrawThreshold,
                               bool orderAlways) {
  if (attributes.empty() || indices.empty() || vertexCount == 0) return;
  std::vector<glm::vec3> positions;
  auto remapAll = [&](const std::vector<unsigned int>& remap, size_t count) {
    for (StoredAttribute& a : attributes) {
      std::vector<unsigned char> out(count * a.size);
      meshopt_remapVertexBuffer(out.data(), a.bytes.data(), vertexCount, a.size, remap.data());
      a.bytes.swap(out);
      if (!a.filtered.empty()) {
        meshopt_remapVertexBuffer(out.data(), a.filtered.data(), vertexCount, a.size, remap.data());
        a.filtered.swap(out);
      }
    }
    std::vector<glm::vec3> moved(count);
    meshopt_remapVertexBuffer(moved.data(), positions.data(), vertexCount, sizeof(glm::vec3), remap.data());
    positions.swap(moved);
    vertexCount = count;
  };
  std::vector<detail::VertexStream> streams;
  for (const StoredAttribute& a : attributes) streams.push_back({a.bytes.data(), a.size, a.size});
  std::vector<unsigned int> remap(vertexCount);
  const size_t unique = detail::generateVertexRemap(remap.data(), indices.data(), indices.size(), vertexCount, streams);
  // Nothing merged (the optimizer already dropped unused vertices): its order stands, unless the
  // caller left the ordering to this.
  if (unique == vertexCount && !orderAlways) return;
  positions.assign(local.begin(), local.end());
  std::vector<uint32_t> welded(indices.size());
  meshopt_remapIndexBuffer(welded.data(), indices.data(), indices.size(), remap.data());
  std::vector<uint32_t> kept;
  kept.reserve(welded.size());
  for (size_t t = 0; t + 2 < welded.size(); t += 3) {
    const uint32_t a = welded[t], b = welded[t + 1], c = welded[t + 2];
    if (a != b && b != c && a != c) kept.insert(kept.end(), {a, b, c});
  }
  if (kept.empty()) kept = welded;
  remapAll(remap, unique);
  const size_t used =
      detail::optimizeDrawOrder(kept, &positions[0].x, sizeof(glm::vec3), vertexCount, remap, overdrawThreshold);
  remapAll(remap, used);
  indices.swap(kept);
}

// Per-component min and max of an attribute's stored values (POSITION needs them).
template <typename T>
static void storedBounds(const StoredAttribute& a, size_t vertexCount, std::vector<double>& lo, std::vector<double>& hi) {
  lo.assign(a.components, 0.0);
  hi.assign(a.components, 0.0);
  for (size_t v = 0; v < vertexCount; ++v)
    for (size_t k = 0; k < a.components; ++k) {
      T value;
      std::memcpy(&value, a.bytes.data() + v * a.size + k * sizeof(T), sizeof(T));
      lo[k] = v == 0 ? double(value) : std::min(lo[k], double(value));
      hi[k] = v == 0 ? double(value) : std::max(hi[k], double(value));
    }
}

static void finishPrimitive(const OutputPrimitive& p, tinygltf::Primitive& out);

// The indices' component type for a primitive of `vertices` vertices: 16 bits where they fit
// (65535 is the primitive-restart value, so at most 65535 vertices, 0..65534), else 32.
static int indexComponentType(size_t vertices) {
  return vertices <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

// Names `accessor` in the primitive: a stored attribute, or "TARGETt:NAME" of morph target t.
static void attachAccessor(const std::string& stored, int accessor, tinygltf::Primitive& out) {
  if (stored.rfind("TARGET", 0) == 0) {
    const size_t colon = stored.find(':');
    const size_t t = size_t(std::stoul(stored.substr(6, colon - 6)));
    if (out.targets.size() <= t) out.targets.resize(t + 1);
    out.targets[t][stored.substr(colon + 1)] = accessor;
  } else {
    out.attributes[stored] = accessor;
  }
}

// What output primitive `index` stored, for WrittenGeometry.
static void recordWritten(WrittenGeometry& written, size_t index, size_t vertices, size_t triangles) {
  written.vertices += vertices;
  written.triangles += triangles;
  if (written.primitiveVertices.size() <= index) {
    written.primitiveVertices.resize(index + 1, 0);
    written.primitiveTriangles.resize(index + 1, 0);
  }
  written.primitiveVertices[index] = vertices;
  written.primitiveTriangles[index] = triangles;
}

// Draco's speed options for the writer's meshes: 0 is the smallest output, 10 the fastest to
// encode and decode. 3 is the compression level 7 of Draco's own encoder and of gltf-pipeline.
constexpr int kDracoEncodeSpeed = 3, kDracoDecodeSpeed = 3;

// Step 3 of appendPrimitive under WriteOptions::draco: the stored attributes (floats, or the
// integer types of joints) become one Draco mesh in one bufferView, which the extension names;
// the accessors hold no data, only what the decoder will produce (count, type, POSITION bounds).
// Morph targets are not in Draco's data: they stay plain accessors, in the vertex order that
// sequential encoding keeps.
static bool appendDracoPrimitive(const OutputPrimitive& p, size_t index, GeometrySink& sink,
                                 std::vector<StoredAttribute>& attributes, const std::vector<uint32_t>& indices,
                                 size_t vertexCount, tinygltf::Primitive& out, std::string& err) {
  tinygltf::Model& model = sink.built->model;
  const WriteOptions& options = *sink.options;
  std::vector<detail::DracoAttributeInput> inputs;
  bool morphTargets = false;
  for (const StoredAttribute& a : attributes) {
    if (a.name.rfind("TARGET", 0) == 0) {
      morphTargets = true;
      continue;
    }
    detail::DracoAttributeInput in;
    in.name = a.name;
    in.bytes = a.bytes.data();
    in.stride = a.size;
    in.components = int(a.components);
    in.componentType = a.componentType;
    in.normalized = a.normalized;
    if (sink.dracoQuantize) {
      // TEXCOORD_1 and up, tangents and weights stay lossless: no texture size to set their
      // precision by, and weights must keep their sum.
      if (a.name == "POSITION") in.quantizationBits = options.positionBits;
      else if (a.name == "NORMAL") in.quantizationBits = detail::octahedralBitsFor(options.normalBits);
      else if (a.name == "TEXCOORD_0") in.quantizationBits = sink.built->dracoUvBits[index];
      else if (a.name.rfind("COLOR_", 0) == 0) in.quantizationBits = 10;  // finer than 8-bit colours
    }
    inputs.push_back(in);
  }
  detail::DracoPrimitive encoded;
  if (std::string e = detail::encodeDracoPrimitive(inputs, indices, vertexCount, morphTargets, kDracoEncodeSpeed,
                                                   kDracoDecodeSpeed, encoded);
      !e.empty()) {
    err = "output primitive " + std::to_string(index) + ": " + e;
    return false;
  }
  tinygltf::Value::Object ids;
  for (const StoredAttribute& a : attributes) {
    const bool target = a.name.rfind("TARGET", 0) == 0;
    int accessor = -1;
    if (target) {  // in the vertex order the Draco data keeps (checked by the encoder)
      accessor = appendGeometryAccessor(sink, a.bytes, vertexCount, a.size, a.componentType, a.type, a.normalized,
                                        TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      tinygltf::Accessor empty;  // no bufferView: the decoder fills it
      empty.componentType = a.componentType;
      empty.count = encoded.points;
      empty.type = a.type;
      empty.normalized = a.normalized;
      model.accessors.push_back(std::move(empty));
      accessor = int(model.accessors.size() - 1);
      ids[a.name] = tinygltf::Value(encoded.ids.at(a.name));
    }
    const std::string name = target ? a.name.substr(a.name.find(':') + 1) : a.name;
    if (name == "POSITION") {
      std::vector<double> lo, hi;
      if (target) {
        storedBounds<float>(a, vertexCount, lo, hi);
      } else {
        lo.assign(encoded.positionMin, encoded.positionMin + 3);
        hi.assign(encoded.positionMax, encoded.positionMax + 3);
      }
      model.accessors[size_t(accessor)].minValues = lo;
      model.accessors[size_t(accessor)].maxValues = hi;
    }
    attachAccessor(a.name, accessor, out);
  }
  tinygltf::Accessor triangles;
  triangles.componentType = indexComponentType(encoded.points);
  triangles.count = encoded.triangles * 3;
  triangles.type = TINYGLTF_TYPE_SCALAR;
  model.accessors.push_back(std::move(triangles));
  out.indices = int(model.accessors.size() - 1);

  tinygltf::Value::Object ext;
  ext["bufferView"] =
      tinygltf::Value(appendBufferView(model, sink.built->bin, encoded.bytes.data(), encoded.bytes.size(), 0));
  ext["attributes"] = tinygltf::Value(std::move(ids));
  out.extensions["KHR_draco_mesh_compression"] = tinygltf::Value(std::move(ext));

  recordWritten(sink.built->written, index, encoded.points, encoded.triangles);
  finishPrimitive(p, out);
  return true;
}

// Moves one output primitive back into its node's local space and appends its accessors.
static bool appendPrimitive(const OutputPrimitive& p, size_t index, GeometrySink& sink,
                            tinygltf::Primitive& out, std::string& err) {
  tinygltf::Model& model = sink.built->model;
  const WriteOptions& options = *sink.options;
  const std::string label = "output primitive " + std::to_string(index);
  size_t vertexCount = p.positions.size();
  if (!p.normals.empty() && p.normals.size() != vertexCount) {
    err = label + ": " + std::to_string(p.normals.size()) + " normals for " +
          std::to_string(vertexCount) + " positions";
    return false;
  }
  if (!p.uvs.empty() && p.uvs.size() != vertexCount) {
    err = label + ": " + std::to_string(p.uvs.size()) + " UVs for " + std::to_string(vertexCount) +
          " positions";
    return false;
  }
  if (p.indices.size() % 3 != 0) {
    err = label + ": index count " + std::to_string(p.indices.size()) + " is not a multiple of 3";
    return false;
  }
  for (uint32_t i : p.indices) {
    if (i >= vertexCount) {
      err = label + ": index " + std::to_string(i) + " out of range (" +
            std::to_string(vertexCount) + " vertices)";
      return false;
    }
  }

  const glm::dmat3 linear(p.worldFromLocal);
  const double det = glm::determinant(linear);
  if (!std::isfinite(det) || det == 0.0) {
    err = label + ": the world transform of node " + std::to_string(p.remeshNode) +
          " is not invertible";
    return false;
  }
  const glm::dmat4 localFromWorld = glm::inverse(p.worldFromLocal);
  // Normals transform with the inverse transpose; going back to local space that is the transpose.
  const glm::dmat3 normalToLocal = glm::transpose(linear);

  // 1. Every attribute as it will be stored.
  std::vector<StoredAttribute> attributes;
  std::vector<glm::dvec3> local(vertexCount);
  for (size_t v = 0; v < vertexCount; ++v) {
    local[v] = glm::dvec3(localFromWorld * glm::dvec4(glm::dvec3(p.positions[v]), 1.0));
    if (!allFinite(local[v])) {
      err = label + ": non-finite position at vertex " + std::to_string(v);
      return false;
    }
  }
  if (sink.positions) {  // KHR_mesh_quantization: u16 x 4 (padded), the node dequantizes
    const detail::PositionQuantization& q = *sink.positions;
    std::vector<uint16_t> quantized(vertexCount * 4, 0);
    for (size_t v = 0; v < vertexCount; ++v)
      for (int k = 0; k < 3; ++k) quantized[4 * v + size_t(k)] = detail::quantizePosition(local[v][k], q.offset[k], q);
    attributes.push_back(storedAttribute("POSITION", quantized, 3, 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                         TINYGLTF_TYPE_VEC3, false));
  } else {
    std::vector<float> positions(vertexCount * 3);
    for (size_t v = 0; v < vertexCount; ++v)
      for (int k = 0; k < 3; ++k) positions[3 * v + size_t(k)] = float(local[v][k]);
    attributes.push_back(storedAttribute("POSITION", positions, 3, 3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                         TINYGLTF_TYPE_VEC3, false));
  }

  const int octahedralBits = options.quantize && options.compress ? detail::octahedralBitsFor(options.normalBits) : 0;
  if (!p.normals.empty() && octahedralBits > 0) {
    // Compressed: through the octahedral filter, at bits as precise as x/y/z at normalBits; the
    // reader decodes normalized i8 x 4 or i16 x 4, the weld below compares those.
    std::vector<glm::dvec3> localNormals(vertexCount);
    for (size_t v = 0; v < vertexCount; ++v) localNormals[v] = normalToLocal * glm::dvec3(p.normals[v]);
    StoredAttribute a;
    a.name = "NORMAL";
    a.size = detail::encodeOctahedralNormals(localNormals, octahedralBits, a.filtered, a.bytes);
    a.filter = "OCTAHEDRAL";
    a.components = 3;
    a.componentType = a.size == 4 ? TINYGLTF_COMPONENT_TYPE_BYTE : TINYGLTF_COMPONENT_TYPE_SHORT;
    a.type = TINYGLTF_TYPE_VEC3;
    a.normalized = true;
    attributes.push_back(std::move(a));
  } else if (!p.normals.empty() && options.quantize) {  // normalized i8 x 4 or i16 x 4 (padded)
    std::vector<int16_t> q(vertexCount * 4, 0);
    detail::parallelFor(vertexCount, options.threads, [&](size_t v) {
      detail::quantizeNormal(normalToLocal * glm::dvec3(p.normals[v]), options.normalBits, &q[4 * v]);
    }, 1024);
    if (options.normalBits <= 8) {
      std::vector<int8_t> small(q.begin(), q.end());
      attributes.push_back(storedAttribute("NORMAL", small, 3, 4, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_TYPE_VEC3, true));
    } else {
      attributes.push_back(storedAttribute("NORMAL", q, 3, 4, TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_TYPE_VEC3, true));
    }
  } else if (!p.normals.empty()) {
    std::vector<float> normals(vertexCount * 3);
    for (size_t v = 0; v < vertexCount; ++v) {
      glm::dvec3 n = normalToLocal * glm::dvec3(p.normals[v]);
      const double len = glm::length(n);
      // A zero or broken normal has no direction to keep; NORMAL must be unit length to be valid.
      n = (std::isfinite(len) && len > 1e-300) ? n / len : glm::dvec3(0.0, 0.0, 1.0);
      normals[3 * v + 0] = float(n.x);
      normals[3 * v + 1] = float(n.y);
      normals[3 * v + 2] = float(n.z);
    }
    attributes.push_back(storedAttribute("NORMAL", normals, 3, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, false));
  }

  if (!p.uvs.empty()) {
    std::vector<float> uvs(vertexCount * 2);
    for (size_t v = 0; v < vertexCount; ++v) {
      if (!std::isfinite(p.uvs[v].x) || !std::isfinite(p.uvs[v].y)) {
        err = label + ": non-finite UV at vertex " + std::to_string(v);
        return false;
      }
      uvs[2 * v + 0] = p.uvs[v].x;
      uvs[2 * v + 1] = p.uvs[v].y;
    }
    auto quant = sink.built->uvQuantization.find(p.material);
    if (options.quantize && quant != sink.built->uvQuantization.end() && quant->second.quantized) {
      // Normalized u16; the material's KHR_texture_transform maps them back (serializeJson).
      std::vector<uint16_t> q(vertexCount * 2);
      for (size_t v = 0; v < vertexCount; ++v)
        for (int k = 0; k < 2; ++k) q[2 * v + size_t(k)] = detail::quantizeUv(uvs[2 * v + size_t(k)], k, quant->second);
      attributes.push_back(storedAttribute("TEXCOORD_0", q, 2, 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                           TINYGLTF_TYPE_VEC2, true));
    } else {
      attributes.push_back(storedAttribute("TEXCOORD_0", uvs, 2, 2, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, false));
    }
    // Further sets (after TEXCOORD_0 only: glTF numbers the sets without gaps), as floats: the
    // material's dequantization transform serves TEXCOORD_0 alone.
    for (size_t k = 0; k < p.uvSets.size(); ++k) {
      const std::string name = "TEXCOORD_" + std::to_string(k + 1);
      const std::vector<glm::vec2>& set = p.uvSets[k];
      if (set.size() != vertexCount) {
        err = label + ": " + std::to_string(set.size()) + " " + name + " values for " + std::to_string(vertexCount) +
              " positions";
        return false;
      }
      std::vector<float> values(vertexCount * 2);
      for (size_t v = 0; v < vertexCount; ++v) {
        if (!std::isfinite(set[v].x) || !std::isfinite(set[v].y)) {
          err = label + ": non-finite " + name + " at vertex " + std::to_string(v);
          return false;
        }
        values[2 * v + 0] = set[v].x;
        values[2 * v + 1] = set[v].y;
      }
      attributes.push_back(storedAttribute(name.c_str(), values, 2, 2, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, false));
    }
  }
  if (!p.colors.empty()) {
    if (p.colors.size() != vertexCount) {
      err = label + ": " + std::to_string(p.colors.size()) + " colours for " + std::to_string(vertexCount) + " positions";
      return false;
    }
    // Floats in [0, 1] (an interpolation of colours in range stays in range; the clamp only
    // keeps an out-of-range original from making an invalid file).
    const size_t components = p.colorAlpha ? 4 : 3;
    std::vector<float> values(vertexCount * components);
    for (size_t v = 0; v < vertexCount; ++v)
      for (size_t k = 0; k < components; ++k) {
        const float c = p.colors[v][int(k)];
        if (!std::isfinite(c)) {
          err = label + ": non-finite COLOR_0 at vertex " + std::to_string(v);
          return false;
        }
        values[components * v + k] = std::clamp(c, 0.0f, 1.0f);
      }
    attributes.push_back(storedAttribute("COLOR_0", values, components, components, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                         p.colorAlpha ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, false));
  }

  if (!p.tangents.empty()) {
    if (p.tangents.size() != vertexCount) {
      err = label + ": " + std::to_string(p.tangents.size()) + " tangents for " + std::to_string(vertexCount) + " positions";
      return false;
    }
    // Directions: back through the inverse of the transform, renormalized; a mirroring one flips
    // the handedness back (as the reader did). Floats, unit xyz, w exactly +-1.
    const glm::dmat3 tangentToLocal = glm::inverse(linear);
    std::vector<float> values(vertexCount * 4);
    for (size_t v = 0; v < vertexCount; ++v) {
      const glm::vec4& t = p.tangents[v];
      glm::dvec3 d = tangentToLocal * glm::dvec3(t);
      const double len = glm::length(d);
      if (!allFinite(d) || !std::isfinite(t.w)) {
        err = label + ": non-finite TANGENT at vertex " + std::to_string(v);
        return false;
      }
      d = len > 1e-300 ? d / len : glm::dvec3(1.0, 0.0, 0.0);
      for (int k = 0; k < 3; ++k) values[4 * v + size_t(k)] = float(d[k]);
      values[4 * v + 3] = (t.w < 0.0f) != (det < 0.0) ? -1.0f : 1.0f;
    }
    attributes.push_back(storedAttribute("TANGENT", values, 4, 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, false));
  }

  // Skinning: u8 joints where they fit, float weights; the second set where there is one.
  for (int set = 0; set < 2; ++set) {
    const std::vector<glm::u16vec4>& joints = set == 0 ? p.joints : p.joints1;
    const std::vector<glm::vec4>& weightSet = set == 0 ? p.weights : p.weights1;
    const std::string J = "JOINTS_" + std::to_string(set), W = "WEIGHTS_" + std::to_string(set);
    if (joints.empty() && weightSet.empty()) break;
    if (joints.size() != vertexCount || weightSet.size() != vertexCount || (set == 1 && p.joints.size() != vertexCount)) {
      err = label + ": " + std::to_string(joints.size()) + " " + J + " and " + std::to_string(weightSet.size()) + " " + W +
            " for " + std::to_string(vertexCount) + " positions" + (set == 1 ? " (and a first set)" : "");
      return false;
    }
    uint16_t largest = 0;
    for (const glm::u16vec4& j : joints) largest = std::max({largest, j.x, j.y, j.z, j.w});
    if (largest < 256) {
      std::vector<uint8_t> small(vertexCount * 4);
      for (size_t v = 0; v < vertexCount; ++v)
        for (int k = 0; k < 4; ++k) small[4 * v + size_t(k)] = uint8_t(joints[v][k]);
      attributes.push_back(storedAttribute(J.c_str(), small, 4, 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, false));
    } else {
      std::vector<uint16_t> wide(vertexCount * 4);
      for (size_t v = 0; v < vertexCount; ++v)
        for (int k = 0; k < 4; ++k) wide[4 * v + size_t(k)] = joints[v][k];
      attributes.push_back(storedAttribute(J.c_str(), wide, 4, 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, false));
    }
    std::vector<float> weights(vertexCount * 4);
    for (size_t v = 0; v < vertexCount; ++v)
      for (int k = 0; k < 4; ++k) {
        if (!std::isfinite(weightSet[v][k])) {
          err = label + ": non-finite " + W + " at vertex " + std::to_string(v);
          return false;
        }
        weights[4 * v + size_t(k)] = weightSet[v][k];
      }
    attributes.push_back(storedAttribute(W.c_str(), weights, 4, 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, false));
  }

  // Morph targets: displacements back through the transform, as floats; stored beside the
  // attributes (so the weld compares them too) and written into the primitive's targets.
  for (const auto* targets : {&p.morphPositions, &p.morphNormals}) {
    const bool isPosition = targets == &p.morphPositions;
    for (size_t t = 0; t < targets->size(); ++t) {
      const std::vector<glm::vec3>& d = (*targets)[t];
      if (d.size() != vertexCount) {
        err = label + ": morph target " + std::to_string(t) + " has " + std::to_string(d.size()) + " values for " +
              std::to_string(vertexCount) + " positions";
        return false;
      }
      // Quantized positions are dequantized by the node's scale, which applies to their
      // displacements too: those are stored in the grid's units.
      const double unit = isPosition && sink.positions ? sink.positions->scale : 1.0;
      std::vector<float> values(vertexCount * 3);
      for (size_t v = 0; v < vertexCount; ++v) {
        const glm::dvec3 local3 =
            isPosition ? glm::inverse(linear) * glm::dvec3(d[v]) / unit : normalToLocal * glm::dvec3(d[v]);
        if (!allFinite(local3)) {
          err = label + ": non-finite morph target displacement at vertex " + std::to_string(v);
          return false;
        }
        for (int k = 0; k < 3; ++k) values[3 * v + size_t(k)] = float(local3[k]);
      }
      const std::string name = "TARGET" + std::to_string(t) + (isPosition ? ":POSITION" : ":NORMAL");
      attributes.push_back(storedAttribute(name.c_str(), values, 3, 3, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, false));
    }
  }

  // The reader reversed the winding of mirrored instances so world space is CCW; in local space
  // the original order is the correct one again.
  std::vector<uint32_t> indices = p.indices;
  if (det < 0.0)
    for (size_t t = 0; t + 2 < indices.size(); t += 3) std::swap(indices[t + 1], indices[t + 2]);

  // 2. Vertices that are the same in the file become one.
  if (options.weldStored)
    weldStoredVertices(attributes, local, indices, vertexCount, options.overdrawThreshold, options.orderStored);

  // 3. The accessors, in the order POSITION, NORMAL, TEXCOORD_0, TEXCOORD_1..., COLOR_0, TANGENT,
  // indices.
  if (options.draco) return appendDracoPrimitive(p, index, sink, attributes, indices, vertexCount, out, err);
  for (StoredAttribute& a : attributes) {
    // The bytes go in as they are: `a.size` bytes per vertex is the view's stride.
    const int accessor = appendGeometryAccessor(sink, a.bytes, vertexCount, a.size, a.componentType, a.type,
                                                a.normalized, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (!a.filtered.empty()) {
      // Filtered (compression only): the view just recorded is encoded from the filter's bytes.
      BuiltScene::CompressedView& c = sink.built->compressed.back();
      c.filtered = std::move(a.filtered);
      c.filter = a.filter;
    }
    const bool target = a.name.rfind("TARGET", 0) == 0;
    const std::string name = target ? a.name.substr(a.name.find(':') + 1) : a.name;
    if (name == "POSITION") {
      // min/max must match the stored values exactly (validators compare them).
      std::vector<double> lo, hi;
      if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) storedBounds<float>(a, vertexCount, lo, hi);
      else storedBounds<uint16_t>(a, vertexCount, lo, hi);
      model.accessors[size_t(accessor)].minValues = lo;
      model.accessors[size_t(accessor)].maxValues = hi;
    }
    attachAccessor(a.name, accessor, out);
  }

  recordWritten(sink.built->written, index, vertexCount, indices.size() / 3);
  if (indexComponentType(vertexCount) == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
    std::vector<uint16_t> small(indices.begin(), indices.end());
    out.indices =
        appendGeometryAccessor(sink, small, small.size(), 1, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                               TINYGLTF_TYPE_SCALAR, false, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                               &indices, vertexCount);
  } else {
    out.indices =
        appendGeometryAccessor(sink, indices, indices.size(), 1, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                               TINYGLTF_TYPE_SCALAR, false, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                               &indices, vertexCount);
  }
  finishPrimitive(p, out);
  return true;
}

// The material of an appended primitive, and its KHR_materials_variants mappings.
static void finishPrimitive(const OutputPrimitive& p, tinygltf::Primitive& out) {
  out.mode = TINYGLTF_MODE_TRIANGLES;
  out.material = p.material;
  if (!p.variants.empty()) {  // KHR_materials_variants (the original's root list is copied)
    tinygltf::Value::Array mappings;
    for (const VariantMapping& mapping : p.variants) {
      tinygltf::Value::Array variants;
      for (int v : mapping.variants) variants.push_back(tinygltf::Value(v));
      tinygltf::Value::Object entry;
      entry["material"] = tinygltf::Value(mapping.material);
      entry["variants"] = tinygltf::Value(std::move(variants));
      mappings.push_back(tinygltf::Value(std::move(entry)));
    }
    tinygltf::Value::Object ext;
    ext["mappings"] = tinygltf::Value(std::move(mappings));
    out.extensions["KHR_materials_variants"] = tinygltf::Value(std::move(ext));
  }
}

static bool startsWith(const Bytes& b, const char* magic, size_t offset = 0) {
  const size_t n = std::strlen(magic);
  return b.size() >= offset + n && std::memcmp(b.data() + offset, magic, n) == 0;
}

// Only for images whose mimeType the reader did not record: recognise the format by its signature.
static std::string sniffMimeType(const Bytes& b) {
  if (startsWith(b, "\x89PNG\r\n\x1a\n")) return "image/png";
  if (startsWith(b, "\xff\xd8\xff")) return "image/jpeg";
  if (startsWith(b, "RIFF") && startsWith(b, "WEBP", 8)) return "image/webp";
  if (startsWith(b, "\xabKTX 20\xbb\r\n\x1a\n")) return "image/ktx2";
  if (startsWith(b, "GIF8")) return "image/gif";
  if (startsWith(b, "BM")) return "image/bmp";
  return "";
}

static std::string mimeTypeFromUri(const std::string& uri) {
  const std::string ext = lowerAscii(fs::path(uri).extension().string());
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  if (ext == ".ktx2") return "image/ktx2";
  return "";
}

static std::string extensionForMimeType(const std::string& mime) {
  if (mime == "image/png") return "png";
  if (mime == "image/jpeg") return "jpg";
  if (mime == "image/webp") return "webp";
  if (mime == "image/ktx2") return "ktx2";
  if (mime == "image/gif") return "gif";
  if (mime == "image/bmp") return "bmp";
  return "img";
}

// The encoded bytes of image `index`: kept as-is by the reader, or still in a bufferView.
static bool collectImage(const tinygltf::Model& original, size_t index, ImageData& out,
                         std::string& err) {
  const tinygltf::Image& image = original.images[index];
  const std::string label =
      "image " + std::to_string(index) + (image.name.empty() ? "" : " '" + image.name + "'");
  if (image.as_is && !image.image.empty()) {
    out.bytes = image.image;
  } else if (image.bufferView >= 0) {
    if (size_t(image.bufferView) >= original.bufferViews.size()) {
      err = label + ": bufferView " + std::to_string(image.bufferView) + " out of range";
      return false;
    }
    const tinygltf::BufferView& view = original.bufferViews[size_t(image.bufferView)];
    if (view.buffer < 0 || size_t(view.buffer) >= original.buffers.size() ||
        view.byteOffset + view.byteLength > original.buffers[size_t(view.buffer)].data.size()) {
      err = label + ": bufferView " + std::to_string(image.bufferView) + " out of its buffer";
      return false;
    }
    const Bytes& data = original.buffers[size_t(view.buffer)].data;
    out.bytes.assign(data.begin() + std::ptrdiff_t(view.byteOffset),
                     data.begin() + std::ptrdiff_t(view.byteOffset + view.byteLength));
  } else {
    // Decoded pixels would have to be re-encoded, which we never do.
    err = label + ": its encoded bytes were not loaded";
    return false;
  }
  out.uri = image.uri;
  out.mimeType = image.mimeType;
  if (out.mimeType.empty()) out.mimeType = sniffMimeType(out.bytes);
  if (out.mimeType.empty()) out.mimeType = mimeTypeFromUri(image.uri);
  return true;
}

// ---- quantization (KHR_mesh_quantization) --------------------------------------------------------

// Bounds of a primitive's positions in its node's local space, merged into lo/hi.
static void localBounds(const OutputPrimitive& p, glm::dvec3& lo, glm::dvec3& hi, bool& any) {
  const double det = glm::determinant(glm::dmat3(p.worldFromLocal));
  if (!std::isfinite(det) || det == 0.0) return;  // appendPrimitive reports it
  const glm::dmat4 localFromWorld = glm::inverse(p.worldFromLocal);
  for (const glm::vec3& w : p.positions) {
    const glm::dvec3 l = glm::dvec3(localFromWorld * glm::dvec4(glm::dvec3(w), 1.0));
    if (!allFinite(l)) continue;
    lo = any ? glm::min(lo, l) : l;
    hi = any ? glm::max(hi, l) : l;
    any = true;
  }
}

// Every textureInfo in a material's extensions (keys ending in "Texture"): its texture index and
// its KHR_texture_transform object (nullptr: none).
static void extensionTextures(const tinygltf::Value& v, const std::string& key,
                              std::vector<std::pair<int, const tinygltf::Value*>>& out) {
  if (v.IsObject()) {
    const bool isTextureInfo = key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0;
    if (isTextureInfo && v.Has("index") && v.Get("index").IsNumber()) {
      const tinygltf::Value* transform = nullptr;
      if (v.Has("extensions") && v.Get("extensions").Has("KHR_texture_transform"))
        transform = &v.Get("extensions").Get("KHR_texture_transform");
      out.push_back({int(v.Get("index").GetNumberAsDouble()), transform});
    }
    for (const std::string& k : v.Keys()) extensionTextures(v.Get(k), k, out);
  } else if (v.IsArray()) {
    for (size_t i = 0; i < v.ArrayLen(); ++i) extensionTextures(v.Get(int(i)), key, out);
  }
}

// Texels per unit of stored UV of the textures material `mi` samples, the most along each axis
// (0 x 0: none known): each image's size through its textureInfo's KHR_texture_transform. An
// original whose UVs gltfpack quantized keeps them 16 times smaller under a transform scaling
// them back: a stored unit is 16 times as many texels, and quantizing under it needs 4 bits more.
static glm::dvec2 largestTexels(const tinygltf::Model& om, int mi, std::map<int, glm::dvec2>& imageSizes,
                                int& textureCount) {
  const tinygltf::Material& mat = om.materials[size_t(mi)];
  auto transformOf = [](const tinygltf::ExtensionMap& extensions) -> const tinygltf::Value* {
    const auto it = extensions.find("KHR_texture_transform");
    return it == extensions.end() ? nullptr : &it->second;
  };
  std::vector<std::pair<int, const tinygltf::Value*>> textures = {
      {mat.pbrMetallicRoughness.baseColorTexture.index, transformOf(mat.pbrMetallicRoughness.baseColorTexture.extensions)},
      {mat.pbrMetallicRoughness.metallicRoughnessTexture.index,
       transformOf(mat.pbrMetallicRoughness.metallicRoughnessTexture.extensions)},
      {mat.normalTexture.index, transformOf(mat.normalTexture.extensions)},
      {mat.occlusionTexture.index, transformOf(mat.occlusionTexture.extensions)},
      {mat.emissiveTexture.index, transformOf(mat.emissiveTexture.extensions)}};
  for (const auto& [name, ext] : mat.extensions) extensionTextures(ext, name, textures);
  glm::dvec2 most(0.0);
  textureCount = 0;
  for (const auto& [t, transform] : textures) {
    if (t < 0 || size_t(t) >= om.textures.size()) continue;
    ++textureCount;
    std::vector<int> sources = {om.textures[size_t(t)].source};
    for (const auto& [name, ext] : om.textures[size_t(t)].extensions)  // KHR_texture_basisu, EXT_texture_webp
      if (ext.Has("source") && ext.Get("source").IsNumber()) sources.push_back(int(ext.Get("source").GetNumberAsDouble()));
    for (int image : sources) {
      if (image < 0 || size_t(image) >= om.images.size()) continue;
      auto it = imageSizes.find(image);
      if (it == imageSizes.end()) {
        ImageData data;
        std::string ignored;
        int w = 0, h = 0;
        if (collectImage(om, size_t(image), data, ignored)) detail::encodedImageSize(data.bytes, w, h);
        it = imageSizes.emplace(image, glm::dvec2(w, h)).first;
      }
      TextureSpace space;
      space.width = it->second.x;
      space.height = it->second.y;
      if (transform && transform->IsObject()) {
        space.hasTransform = true;
        space.transform = detail::textureTransformMatrix(*transform);
      }
      most = glm::max(most, texelsPerUV(space));
    }
  }
  return most;
}

// Per material: the UV range of every primitive that uses it, and the bits (WriteOptions::uvBits,
// or the fewest for 1/8 texel of its largest texture). Materials whose UVs would need more than
// 16 bits keep float UVs.
//
// A primitive with KHR_materials_variants is drawn with any of its materials, and the
// dequantization lives in each material (its KHR_texture_transform): so the materials that share
// a primitive this way, and through it every other primitive any of them draws, form one group
// with one quantization (the union of the group's UV ranges, the most bits any of its textured
// materials needs), written into each textured material of the group. A material without
// textures needs none: its primitives' UVs are not sampled while it is drawn. A group whose
// UVs one of its materials cannot carry in 16 bits keeps float UVs throughout.
static void chooseUvQuantization(const tinygltf::Model& om, const std::vector<OutputPrimitive>& primitives,
                                 const WriteOptions& options, std::map<int, detail::UvQuantization>& out) {
  auto valid = [&](int m) { return m >= 0 && size_t(m) < om.materials.size(); };
  // Groups: union-find over material indices, joined by each primitive's variant mappings.
  std::map<int, int> parent;
  auto find = [&](int m) {
    int r = m;
    while (parent.count(r) && parent[r] != r) r = parent[r];
    parent[m] = r;
    return r;
  };
  auto join = [&](int a, int b) {
    const int ra = find(a), rb = find(b);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);  // the lowest index leads: no dependence on order
  };
  for (const OutputPrimitive& p : primitives) {
    if (!valid(p.material) || p.uvs.empty()) continue;
    find(p.material);
    for (const VariantMapping& mapping : p.variants)
      if (valid(mapping.material)) join(p.material, mapping.material);
  }
  std::map<int, std::pair<glm::dvec2, glm::dvec2>> ranges;  // per group
  for (const OutputPrimitive& p : primitives) {
    if (!valid(p.material) || p.uvs.empty()) continue;
    auto [it, fresh] = ranges.emplace(find(p.material), std::make_pair(glm::dvec2(p.uvs[0]), glm::dvec2(p.uvs[0])));
    for (const glm::vec2& uv : p.uvs) {
      it->second.first = glm::min(it->second.first, glm::dvec2(uv));
      it->second.second = glm::max(it->second.second, glm::dvec2(uv));
    }
    (void)fresh;
  }
  std::map<int, std::vector<int>> members;
  for (const auto& entry : parent) members[find(entry.first)].push_back(entry.first);
  std::map<int, glm::dvec2> imageSizes;
  for (const auto& [group, range] : ranges) {
    const glm::dvec2 extent = range.second - range.first;
    if (!std::isfinite(extent.x) || !std::isfinite(extent.y)) continue;
    int bits = 0;
    bool floats = false;
    std::vector<int> textured;
    for (int material : members[group]) {
      int textures = 0;
      const glm::dvec2 texels = largestTexels(om, material, imageSizes, textures);
      if (textures == 0) continue;  // no textureInfo could carry the dequantization, nor needs it
      textured.push_back(material);
      int need = options.uvBits;
      if (need <= 0) {
        need = texels.x > 0 && texels.y > 0 ? detail::uvBitsFor(extent, texels) : 12;
        if (need > 16) floats = true;  // 16 bits would be coarser than 1/8 texel
      }
      bits = std::max(bits, need);
    }
    if (floats || textured.empty()) continue;
    const detail::UvQuantization q = detail::uvQuantization(range.first, range.second, std::clamp(bits, 1, 16));
    for (int material : members[group]) out[material] = q;
  }
}

// The mesh on node `n` stores quantized positions q: local = offset + scale * q. The node's own
// transform takes the dequantization when it has no children (T' = T + R S offset, S' = S scale;
// a matrix becomes M * D); otherwise (or when an animation moves the node) a child node carries
// the mesh and the dequantization, so the children's transforms and the animation are untouched.
// Returns the node that holds the mesh.
static int addDequantization(tinygltf::Model& m, int n, const detail::PositionQuantization& q, bool animated) {
  tinygltf::Node& node = m.nodes[size_t(n)];
  if (!node.children.empty() || animated) {  // (an animation replaces the node's own transform)
    tinygltf::Node child;
    child.name = node.name;
    child.mesh = node.mesh;
    child.translation = {q.offset.x, q.offset.y, q.offset.z};
    child.scale = {q.scale, q.scale, q.scale};
    node.mesh = -1;
    m.nodes.push_back(std::move(child));
    m.nodes[size_t(n)].children.push_back(int(m.nodes.size() - 1));
    return int(m.nodes.size() - 1);
  }
  if (node.matrix.size() == 16) {
    glm::dmat4 mat(1.0);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) mat[c][r] = node.matrix[size_t(4 * c + r)];
    mat = mat * glm::translate(glm::dmat4(1.0), q.offset) * glm::scale(glm::dmat4(1.0), glm::dvec3(q.scale));
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) node.matrix[size_t(4 * c + r)] = mat[c][r];
    return n;
  }
  glm::dvec3 t(0.0), s(1.0);
  glm::dquat r(1.0, 0.0, 0.0, 0.0);
  if (node.translation.size() == 3) t = glm::dvec3(node.translation[0], node.translation[1], node.translation[2]);
  if (node.scale.size() == 3) s = glm::dvec3(node.scale[0], node.scale[1], node.scale[2]);
  if (node.rotation.size() == 4) r = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
  t += r * (s * q.offset);
  s *= q.scale;
  node.translation = {t.x, t.y, t.z};
  node.scale = {s.x, s.y, s.z};
  return n;
}

// The original's nodes a skin needs: its joints, its skeleton root, and every ancestor of them
// (so that their world transforms come out as in the original).
static std::set<int> skeletonNodes(const tinygltf::Model& om, const SkinInfo& skin) {
  std::vector<int> parent(om.nodes.size(), -1);
  for (size_t n = 0; n < om.nodes.size(); ++n)
    for (int c : om.nodes[n].children)
      if (c >= 0 && size_t(c) < parent.size() && parent[size_t(c)] < 0) parent[size_t(c)] = int(n);
  std::set<int> out;
  std::vector<int> start = skin.joints;
  if (skin.skeleton >= 0) start.push_back(skin.skeleton);
  for (int n : start)
    // (checkReferences refused cycles; the bound guards against one all the same)
    for (size_t steps = 0; n >= 0 && size_t(n) < om.nodes.size() && steps <= om.nodes.size(); ++steps) {
      if (!out.insert(n).second) break;
      n = parent[size_t(n)];
    }
  return out;
}

// Copies the nodes of the original's skeletons that `skins` names (those from the original)
// into m after its own: names, transforms, extras, children among themselves; no meshes,
// cameras or extensions. Their roots join every scene. Returns original node -> our node.
static std::map<int, int> graftSkeletons(const LoadedScene& original, const std::map<std::pair<bool, int>, int>& skins,
                                         tinygltf::Model& m) {
  std::map<int, int> grafted;
  if (!original.document) return grafted;
  const tinygltf::Model& om = original.document->model;
  std::set<int> nodes;
  for (const auto& [key, to] : skins)
    if (key.first && key.second >= 0 && size_t(key.second) < original.skins.size()) {
      const std::set<int> these = skeletonNodes(om, original.skins[size_t(key.second)]);
      nodes.insert(these.begin(), these.end());
    }
  for (int n : nodes) grafted[n] = int(m.nodes.size() + grafted.size());
  std::set<int> children;
  for (int n : nodes) {
    const tinygltf::Node& src = om.nodes[size_t(n)];
    tinygltf::Node node;
    node.name = src.name;
    node.translation = src.translation;
    node.rotation = src.rotation;
    node.scale = src.scale;
    node.matrix = src.matrix;
    node.extras = src.extras;
    for (int c : src.children)
      if (auto it = grafted.find(c); it != grafted.end()) {
        node.children.push_back(it->second);
        children.insert(c);
      }
    m.nodes.push_back(std::move(node));
  }
  for (tinygltf::Scene& scene : m.scenes)
    for (int n : nodes)
      if (!children.count(n)) scene.nodes.push_back(grafted[n]);
  return grafted;
}

// The node's EXT_mesh_gpu_instancing instances as the reader decoded them, or null where it
// has none that could be read (the writer carries these; notCarried names the others).
static const GpuInstances* readableGpuInstances(const LoadedScene& scene, int node) {
  for (const GpuInstances& g : scene.gpuInstances)
    if (g.node == node && !g.translation.empty()) return &g;
  return nullptr;
}

// Draco's TEXCOORD_0 bits for each output primitive (WriteOptions::draco with quantize), into
// `out` by primitive index: WriteOptions::uvBits, or the fewest whose step is at most 1/8 texel of
// the largest texture any of its materials samples. Draco quantizes a primitive over its own
// range, one step for both axes: the largest extent. 0 (lossless) above Draco's 30 bits.
static void chooseDracoUvBits(const tinygltf::Model& om, const std::vector<OutputPrimitive>& primitives,
                              const WriteOptions& options, std::map<size_t, int>& out) {
  std::map<int, glm::dvec2> imageSizes;
  for (size_t i = 0; i < primitives.size(); ++i) {
    const OutputPrimitive& p = primitives[i];
    if (p.uvs.empty()) continue;
    if (options.uvBits > 0) {
      out[i] = options.uvBits;
      continue;
    }
    glm::dvec2 lo(p.uvs[0]), hi(p.uvs[0]);
    for (const glm::vec2& uv : p.uvs) lo = glm::min(lo, glm::dvec2(uv)), hi = glm::max(hi, glm::dvec2(uv));
    const double extent = std::max(hi.x - lo.x, hi.y - lo.y);
    std::vector<int> materials = {p.material};
    for (const VariantMapping& mapping : p.variants) materials.push_back(mapping.material);
    int bits = 0;
    for (int material : materials) {
      if (material < 0 || size_t(material) >= om.materials.size()) continue;
      int textures = 0;
      const glm::dvec2 texels = largestTexels(om, material, imageSizes, textures);
      if (textures > 0 && texels.x > 0 && texels.y > 0)
        bits = std::max(bits, detail::uvBitsFor(glm::dvec2(extent), texels));
    }
    if (bits == 0) bits = 12;  // no texture to go by (as for KHR_mesh_quantization)
    out[i] = std::isfinite(extent) && bits <= 30 ? bits : 0;
  }
}

// The storage the writer's per-attribute code sees: Draco takes float attributes (it quantizes
// them itself) and excludes the other two encodings.
static WriteOptions storageOptions(const WriteOptions& requested) {
  WriteOptions options = requested;
  if (options.draco) options.quantize = options.compress = false;
  return options;
}

static bool buildScene(const LoadedScene& original, const LoadedScene& remesh,
                       const std::vector<OutputPrimitive>& primitives, const WriteOptions& requested,
                       bool embedImages, BuiltScene& built, std::string& err) {
  const WriteOptions options = storageOptions(requested);
  if (!original.document || !remesh.document) {
    err = std::string("no parsed document for the ") + (original.document ? "remesh" : "original");
    return false;
  }
  const tinygltf::Model& om = original.document->model;
  const tinygltf::Model& rm = remesh.document->model;
  tinygltf::Model& m = built.model;

  m.asset = rm.asset;
  m.asset.version = "2.0";
  m.asset.generator = options.generator;
  if (m.asset.copyright.empty()) m.asset.copyright = om.asset.copyright;

  m.scenes = rm.scenes;
  m.defaultScene = rm.defaultScene;
  m.nodes = rm.nodes;
  m.cameras = rm.cameras;
  m.lights = rm.lights;
  m.extensions = rm.extensions;
  m.extras = rm.extras;
  // Skins and morph targets reference the remesh's accessors, which are not copied (its node
  // animations are written below, from what the reader decoded).
  for (tinygltf::Node& node : m.nodes) {
    node.mesh = -1;
    node.skin = -1;
    node.weights.clear();
    // Its per-instance transforms are accessors of the remesh, which are not copied either.
    node.extensions.erase("EXT_mesh_gpu_instancing");
  }

  m.materials = om.materials;
  m.textures = om.textures;
  m.samplers = om.samplers;
  // The original's KHR_materials_variants list, which the primitives' mappings index.
  for (const OutputPrimitive& p : primitives)
    if (!p.variants.empty()) {
      if (auto it = om.extensions.find("KHR_materials_variants"); it != om.extensions.end())
        m.extensions["KHR_materials_variants"] = it->second;
      break;
    }

  // One output mesh per node (instances may receive different UVs). std::map keeps the output
  // ordered by node index, independent of the order primitives arrive in.
  std::map<int, std::vector<size_t>> byNode;
  for (size_t i = 0; i < primitives.size(); ++i) {
    const OutputPrimitive& p = primitives[i];
    if (p.remeshNode < 0 || size_t(p.remeshNode) >= m.nodes.size()) {
      err = "output primitive " + std::to_string(i) + ": remesh node " +
            std::to_string(p.remeshNode) + " out of range";
      return false;
    }
    if (p.material < -1 || (p.material >= 0 && size_t(p.material) >= om.materials.size())) {
      err = "output primitive " + std::to_string(i) + ": material " + std::to_string(p.material) +
            " out of range (the original has " + std::to_string(om.materials.size()) + ")";
      return false;
    }
    for (const VariantMapping& mapping : p.variants)
      if (mapping.material < 0 || size_t(mapping.material) >= om.materials.size()) {
        err = "output primitive " + std::to_string(i) + ": KHR_materials_variants material " +
              std::to_string(mapping.material) + " out of range (the original has " +
              std::to_string(om.materials.size()) + ")";
        return false;
      }
    // Accessors need count >= 1: a primitive without triangles cannot be written at all.
    if (p.positions.empty() || p.indices.empty()) continue;
    byNode[p.remeshNode].push_back(i);
  }
  if (options.quantize) chooseUvQuantization(om, primitives, options, built.uvQuantization);
  std::map<std::pair<bool, int>, int> skinOut;  // (from the original, LoadedScene::skins index) -> output skin
  std::map<int, int> meshHolder;  // remesh node -> the child node holding its mesh (dequantization)
  std::map<int, std::vector<int>> morphTakers;  // original node -> our nodes whose meshes carry its morph targets
  std::set<int> animatedNodes;  // those whose transform an animation replaces (not only their morph weights)
  for (const NodeAnimation& a : remesh.animations)
    for (const NodeAnimation::Channel& c : a.channels)
      if (c.path != "weights") animatedNodes.insert(c.node);
  GeometrySink sink;
  sink.built = &built;
  sink.options = &options;
  sink.dracoQuantize = requested.draco && requested.quantize;
  if (sink.dracoQuantize) chooseDracoUvBits(om, primitives, requested, built.dracoUvBits);
  // The skin of each node's mesh: (from the original, LoadedScene::skins index), skin -1 for none.
  auto skinOf = [&](const std::vector<size_t>& list, std::pair<bool, int>& key) {
    key = {false, -1};
    for (size_t i : list)
      if (!primitives[i].joints.empty()) key = {primitives[i].skinFromOriginal, primitives[i].skin};
    const size_t skinCount = key.first ? original.skins.size() : remesh.skins.size();
    return key.second < 0 || (size_t(key.second) < skinCount && std::none_of(list.begin(), list.end(), [&](size_t i) {
                                return primitives[i].joints.empty() || primitives[i].skin != key.second ||
                                       primitives[i].skinFromOriginal != key.first;
                              }));
  };
  auto skinInfo = [&](const std::pair<bool, int>& key) -> const SkinInfo& {
    return key.first ? original.skins[size_t(key.second)] : remesh.skins[size_t(key.second)];
  };
  // A renderer ignores a skinned node's transform, where the positions' dequantization would go:
  // it goes into the skin's inverse bind matrices instead (as gltfpack does), so every mesh bound
  // to one skin shares one grid, over all of their bounds in the skin's bind space. A skin whose
  // joints are posed away from their bind matrices (the reader placed its meshes by their nodes)
  // keeps float positions.
  std::map<std::pair<bool, int>, detail::PositionQuantization> skinGrid;
  if (options.quantize) {
    std::map<std::pair<bool, int>, std::pair<glm::dvec3, glm::dvec3>> bounds;
    std::map<std::pair<bool, int>, bool> seen;
    for (const auto& [nodeIndex, list] : byNode) {
      std::pair<bool, int> key;
      if (!skinOf(list, key) || key.second < 0 || !skinInfo(key).restUniform) continue;
      auto& [lo, hi] = bounds[key];
      bool& any = seen[key];
      for (size_t i : list) localBounds(primitives[i], lo, hi, any);
    }
    for (const auto& [key, box] : bounds)
      skinGrid[key] = detail::positionQuantization(box.first, box.second, options.positionBits);
  }
  for (auto& [nodeIndex, list] : byNode) {
    std::stable_sort(list.begin(), list.end(), [&](size_t a, size_t b) {
      return primitives[a].remeshPrimitive < primitives[b].remeshPrimitive;
    });
    std::pair<bool, int> skinKey;
    if (!skinOf(list, skinKey)) {
      err = "node " + std::to_string(nodeIndex) + ": its output primitives disagree on their skin";
      return false;
    }
    const int skin = skinKey.second;
    const bool fromOriginal = skinKey.first;
    sink.positions = nullptr;
    // One position grid per mesh (= per node): its bounds in the node's local space; a skinned
    // mesh's is its skin's.
    const bool quantizePositions = options.quantize && skin < 0;
    detail::PositionQuantization positionGrid;
    if (quantizePositions) {
      glm::dvec3 lo(0.0), hi(0.0);
      bool any = false;
      for (size_t i : list) localBounds(primitives[i], lo, hi, any);
      positionGrid = detail::positionQuantization(lo, hi, options.positionBits);
      sink.positions = &positionGrid;
    } else if (skin >= 0 && skinGrid.count(skinKey)) {
      sink.positions = &skinGrid.at(skinKey);
    }
    tinygltf::Mesh mesh;
    const int source = primitives[list.front()].remeshMesh;
    if (source >= 0 && size_t(source) < rm.meshes.size()) {
      mesh.name = rm.meshes[size_t(source)].name;
      mesh.extras = rm.meshes[size_t(source)].extras;
    }
    size_t targets = 0;
    int morphSource = -1;  // the original node whose targets these are (-1: the remesh's)
    for (size_t i : list) {
      targets = std::max(targets, primitives[i].morphPositions.size());
      if (!primitives[i].morphPositions.empty()) morphSource = primitives[i].morphFromOriginalNode;
    }
    for (size_t i : list)
      if (!primitives[i].morphPositions.empty() && primitives[i].morphFromOriginalNode != morphSource) {
        err = "node " + std::to_string(nodeIndex) + ": its output primitives carry morph targets of different meshes";
        return false;
      }
    if (morphSource >= 0 && size_t(morphSource) >= om.nodes.size()) {
      err = "node " + std::to_string(nodeIndex) + ": morph targets of original node " + std::to_string(morphSource) +
            ", which the original does not have";
      return false;
    }
    for (size_t i : list) {
      tinygltf::Primitive prim;
      const OutputPrimitive* p = &primitives[i];
      OutputPrimitive padded;
      if (p->morphPositions.size() != targets) {  // (a primitive without the others' targets: zero displacements)
        if (!p->morphPositions.empty()) {
          err = "node " + std::to_string(nodeIndex) + ": its output primitives have different morph target counts";
          return false;
        }
        padded = *p;
        padded.morphPositions.assign(targets, std::vector<glm::vec3>(p->positions.size(), glm::vec3(0.0f)));
        padded.morphNormals.clear();
        p = &padded;
      }
      if (!appendPrimitive(*p, i, sink, prim, err)) return false;
      mesh.primitives.push_back(std::move(prim));
    }
    if (targets > 0) {
      // The default weights of the targets' mesh and node (the remesh's, or the original's
      // whose targets these are), where they name every target.
      const tinygltf::Model& from = morphSource >= 0 ? om : rm;
      const int fromNode = morphSource >= 0 ? morphSource : nodeIndex;
      const int fromMesh = morphSource >= 0 ? om.nodes[size_t(morphSource)].mesh : source;
      if (fromMesh >= 0 && size_t(fromMesh) < from.meshes.size() && from.meshes[size_t(fromMesh)].weights.size() == targets)
        mesh.weights = from.meshes[size_t(fromMesh)].weights;
      if (from.nodes[size_t(fromNode)].weights.size() == targets) m.nodes[size_t(nodeIndex)].weights = from.nodes[size_t(fromNode)].weights;
      if (morphSource >= 0) morphTakers[morphSource].push_back(nodeIndex);
      // The normal displacements only where every primitive has them (the targets must agree).
      for (const tinygltf::Primitive& prim : mesh.primitives)
        for (const auto& t : prim.targets)
          if (!t.count("NORMAL")) {
            for (tinygltf::Primitive& q : mesh.primitives)
              for (auto& u : q.targets) u.erase("NORMAL");
            break;
          }
    }
    m.nodes[size_t(nodeIndex)].mesh = int(m.meshes.size());
    m.meshes.push_back(std::move(mesh));
    if (skin >= 0) {
      auto [it, fresh] = skinOut.emplace(std::make_pair(fromOriginal, skin), int(skinOut.size()));
      m.nodes[size_t(nodeIndex)].skin = it->second;
      (void)fresh;
      // The original's skin on a remesh node with a transform or a parent (which a renderer
      // ignores for a skinned mesh, and glTF advises against): the mesh moves to a root node of
      // its own, named as the remesh's, which stays in place without it.
      tinygltf::Node& node = m.nodes[size_t(nodeIndex)];
      const bool transformed = !node.translation.empty() || !node.rotation.empty() || !node.scale.empty() || !node.matrix.empty();
      const int self = nodeIndex;  // (a structured binding cannot be captured before C++20)
      const bool child = std::any_of(rm.nodes.begin(), rm.nodes.end(), [self](const tinygltf::Node& n) {
        return std::find(n.children.begin(), n.children.end(), self) != n.children.end();
      });
      if (fromOriginal && (transformed || child)) {
        tinygltf::Node holder;
        holder.name = node.name;
        holder.mesh = node.mesh;
        holder.skin = node.skin;
        holder.weights = std::move(node.weights);  // (the morph weights go with the mesh, as do their channels)
        node.mesh = -1;
        node.skin = -1;
        node.weights.clear();
        m.nodes.push_back(std::move(holder));
        meshHolder[nodeIndex] = int(m.nodes.size() - 1);
        for (tinygltf::Scene& scene : m.scenes) scene.nodes.push_back(int(m.nodes.size() - 1));
      }
    }
    if (quantizePositions) {
      const int holder = addDequantization(m, nodeIndex, positionGrid, animatedNodes.count(nodeIndex) > 0);
      if (holder != nodeIndex) {
        meshHolder[nodeIndex] = holder;
        // The morph weights go with the mesh.
        m.nodes[size_t(holder)].weights = m.nodes[size_t(nodeIndex)].weights;
        m.nodes[size_t(nodeIndex)].weights.clear();
      }
    }
    // The remesh node's EXT_mesh_gpu_instancing instances, on the node holding the mesh (not for
    // a skinned mesh, for which glTF defines none). That node's transform ends with the
    // positions' dequantization D = translate(o) * scale(s), which the instances must come
    // after: each instance T R S becomes D^-1 T R S D, that is translation (t - o + R S o) / s,
    // the same rotation and scale (s is uniform).
    if (const GpuInstances* instanced = readableGpuInstances(remesh, nodeIndex); skin < 0 && instanced) {
      const GpuInstances& g = *instanced;
      const auto holderIt = meshHolder.find(nodeIndex);
      const int holder = holderIt == meshHolder.end() ? nodeIndex : holderIt->second;
      const glm::dvec3 offset = quantizePositions ? positionGrid.offset : glm::dvec3(0.0);
      const double scale = quantizePositions ? positionGrid.scale : 1.0;
      std::vector<float> t, r, sc;
      for (size_t i = 0; i < g.translation.size(); ++i) {
        const glm::dvec4 q(g.rotation[i]);
        const glm::dquat rotation(q.w, q.x, q.y, q.z);
        const glm::dvec3 moved = (glm::dvec3(g.translation[i]) - offset + rotation * (glm::dvec3(g.scale[i]) * offset)) / scale;
        for (int k = 0; k < 3; ++k) t.push_back(float(moved[k])), sc.push_back(g.scale[i][k]);
        for (int k = 0; k < 4; ++k) r.push_back(g.rotation[i][k]);
      }
      tinygltf::Value::Object attributes;
      for (const auto& [name, values, type] : {std::make_tuple("TRANSLATION", &t, TINYGLTF_TYPE_VEC3),
                                               std::make_tuple("ROTATION", &r, TINYGLTF_TYPE_VEC4),
                                               std::make_tuple("SCALE", &sc, TINYGLTF_TYPE_VEC3)}) {
        tinygltf::Accessor accessor;
        accessor.bufferView = appendBufferView(m, built.bin, values->data(), values->size() * sizeof(float), 0);
        accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        accessor.count = g.translation.size();
        accessor.type = type;
        m.accessors.push_back(std::move(accessor));
        attributes[name] = tinygltf::Value(int(m.accessors.size() - 1));
      }
      tinygltf::Value::Object ext;
      ext["attributes"] = tinygltf::Value(std::move(attributes));
      m.nodes[size_t(holder)].extensions["EXT_mesh_gpu_instancing"] = tinygltf::Value(std::move(ext));
    }
  }
  // The original's skeletons the skinned output meshes use: their nodes (the joints, skeleton
  // roots and every ancestor, so their transforms hold) copied into our scene, after the
  // remesh's nodes, their roots added to every scene.
  const std::map<int, int> grafted = graftSkeletons(original, skinOut, m);
  // The skins the skinned output meshes use, in order of first use: the remesh's (its joints are
  // our nodes, indices unchanged) or the original's (joints moved to the grafted nodes), the
  // inverse bind matrices as read.
  m.skins.resize(skinOut.size());
  for (const auto& [from, to] : skinOut) {
    const SkinInfo& info = from.first ? original.skins[size_t(from.second)] : remesh.skins[size_t(from.second)];
    const tinygltf::Model& source = from.first ? om : rm;
    tinygltf::Skin& skin = m.skins[size_t(to)];
    skin.name = info.name;
    skin.joints = info.joints;
    skin.skeleton = info.skeleton;
    if (from.first) {
      for (int& j : skin.joints) j = grafted.count(j) ? grafted.at(j) : -1;
      if (skin.skeleton >= 0) skin.skeleton = grafted.count(skin.skeleton) ? grafted.at(skin.skeleton) : -1;
    }
    if (info.fileIndex < source.skins.size()) skin.extras = source.skins[info.fileIndex].extras;
    for (int j : skin.joints)
      if (j < 0 || size_t(j) >= m.nodes.size()) {
        err = "skin " + std::to_string(info.fileIndex) + ": joint " + std::to_string(j) + " out of range";
        return false;
      }
    const auto grid = skinGrid.find(from);
    if (!info.inverseBind.empty() || grid != skinGrid.end()) {
      // With quantized positions each matrix takes the grid's dequantization on its right.
      const glm::dmat4 dequantize = grid == skinGrid.end() ? glm::dmat4(1.0)
                                                           : glm::translate(glm::dmat4(1.0), grid->second.offset) *
                                                                 glm::scale(glm::dmat4(1.0), glm::dvec3(grid->second.scale));
      std::vector<float> matrices;
      for (size_t j = 0; j < skin.joints.size(); ++j) {
        const glm::dmat4 mat = (j < info.inverseBind.size() ? glm::dmat4(info.inverseBind[j]) : glm::dmat4(1.0)) * dequantize;
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) matrices.push_back(float(mat[c][r]));
      }
      tinygltf::Accessor accessor;
      accessor.bufferView = appendBufferView(m, built.bin, matrices.data(), matrices.size() * sizeof(float), 0);
      accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      accessor.count = skin.joints.size();
      accessor.type = TINYGLTF_TYPE_MAT4;
      m.accessors.push_back(std::move(accessor));
      skin.inverseBindMatrices = int(m.accessors.size() - 1);
    }
  }
  if (options.quantize && !m.meshes.empty()) built.extraUsed.push_back("KHR_mesh_quantization");

  // Every image is copied, in order, so the textures' (and texture extensions') indices hold.
  for (size_t i = 0; i < om.images.size(); ++i) {
    ImageData data;
    if (!collectImage(om, i, data, err)) return false;
    const tinygltf::Image& src = om.images[i];
    tinygltf::Image image;
    image.name = src.name;
    image.extras = src.extras;
    image.extensions = src.extensions;
    if (embedImages) {
      if (data.mimeType.empty()) {
        err = "image " + std::to_string(i) + ": unknown format, cannot set its mimeType";
        return false;
      }
      // A bufferView image is written by tinygltf as is: no image callback, no re-encoding.
      image.bufferView = appendBufferView(m, built.bin, data.bytes.data(), data.bytes.size(), 0);
      image.mimeType = data.mimeType;
    }
    m.images.push_back(std::move(image));
    built.images.push_back(std::move(data));
  }
  // The node animations: the remesh's (its node hierarchy is ours, indices unchanged), then the
  // original's channels that move a grafted skeleton node (moved to it) or the morph weights of
  // a node whose targets an output mesh carries (moved to that mesh's node). Float keys and values
  // in buffer 0, as read.
  std::vector<NodeAnimation> animations = remesh.animations;
  std::vector<const tinygltf::Model*> animationSource(animations.size(), &rm);
  if (!grafted.empty() || !morphTakers.empty())
    for (const NodeAnimation& a : original.animations) {
      NodeAnimation moved = a;
      moved.channels.clear();
      for (NodeAnimation::Channel c : a.channels)
        if (auto it = grafted.find(c.node); it != grafted.end() && c.path != "weights") {
          c.node = it->second;
          moved.channels.push_back(c);
        } else if (auto taker = morphTakers.find(c.node); taker != morphTakers.end() && c.path == "weights") {
          for (int node : taker->second) {
            c.node = node;
            moved.channels.push_back(c);
          }
        }
      if (moved.channels.empty()) continue;
      animations.push_back(std::move(moved));
      animationSource.push_back(&om);
    }
  for (size_t ai = 0; ai < animations.size(); ++ai) {
    const NodeAnimation& a = animations[ai];
    tinygltf::Animation anim;
    anim.name = a.name;
    if (a.fileIndex < animationSource[ai]->animations.size()) anim.extras = animationSource[ai]->animations[a.fileIndex].extras;
    for (const NodeAnimation::Sampler& s : a.samplers) {
      tinygltf::Accessor input;
      input.bufferView = appendBufferView(m, built.bin, s.input.data(), s.input.size() * sizeof(float), 0);
      input.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      input.count = s.input.size();
      input.type = TINYGLTF_TYPE_SCALAR;
      input.minValues = {double(s.input.front())};  // (the times are non-decreasing: the reader checks)
      input.maxValues = {double(s.input.back())};
      m.accessors.push_back(std::move(input));
      tinygltf::Accessor output;
      output.bufferView = appendBufferView(m, built.bin, s.output.data(), s.output.size() * sizeof(float), 0);
      output.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      const bool scalar = std::any_of(a.channels.begin(), a.channels.end(), [&](const NodeAnimation::Channel& c) {
        return c.path == "weights" && &a.samplers[size_t(c.sampler)] == &s;
      });
      output.count = scalar ? s.output.size() : s.output.size() / size_t(s.components);
      output.type = scalar ? TINYGLTF_TYPE_SCALAR : s.components == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3;
      m.accessors.push_back(std::move(output));
      tinygltf::AnimationSampler sampler;
      sampler.input = int(m.accessors.size() - 2);
      sampler.output = int(m.accessors.size() - 1);
      sampler.interpolation = s.interpolation;
      anim.samplers.push_back(std::move(sampler));
    }
    for (const NodeAnimation::Channel& c : a.channels) {
      if (c.node < 0 || size_t(c.node) >= m.nodes.size() || c.sampler < 0 || size_t(c.sampler) >= a.samplers.size()) {
        err = "animation " + std::to_string(a.fileIndex) + ": a channel out of range";
        return false;
      }
      int node = c.node;
      if (c.path == "weights") {  // onto the node holding the mesh, with as many targets as the keys have weights
        // (not the remesh's own channels onto the original's targets: they name other targets)
        if (animationSource[ai] == &rm && std::any_of(morphTakers.begin(), morphTakers.end(), [&](const auto& t) {
              return std::find(t.second.begin(), t.second.end(), c.node) != t.second.end();
            }))
          continue;
        if (auto it = meshHolder.find(node); it != meshHolder.end()) node = it->second;
        const int mesh = m.nodes[size_t(node)].mesh;
        if (mesh < 0 || size_t(mesh) >= m.meshes.size() || m.meshes[size_t(mesh)].primitives.empty() ||
            m.meshes[size_t(mesh)].primitives[0].targets.size() != size_t(a.samplers[size_t(c.sampler)].components))
          continue;
      }
      tinygltf::AnimationChannel channel;
      channel.sampler = c.sampler;
      channel.target_node = node;
      channel.target_path = c.path;
      anim.channels.push_back(std::move(channel));
    }
    if (!anim.channels.empty()) m.animations.push_back(std::move(anim));
  }
  // EXT_meshopt_compression: the encoded views go after everything else in buffer 0.
  for (BuiltScene::CompressedView& c : built.compressed) {
    const tinygltf::BufferView& view = m.bufferViews[size_t(c.view)];
    const Bytes encoded =
        c.triangles          ? detail::encodeTriangles(c.indices, c.vertexCount)
        : c.filtered.empty() ? detail::encodeAttributes(built.fallback.data() + view.byteOffset, c.count, c.stride)
                             : detail::encodeAttributes(c.filtered.data(), c.count, c.stride);
    built.bin.resize(alignUp4(built.bin.size()), 0);
    c.byteOffset = built.bin.size();
    c.byteLength = encoded.size();
    built.bin.insert(built.bin.end(), encoded.begin(), encoded.end());
    detail::release(c.indices);
    detail::release(c.filtered);
  }
  built.bin.resize(alignUp4(built.bin.size()), 0);
  built.fallback.resize(alignUp4(built.fallback.size()), 0);

  built.requiredCandidates = rm.extensionsRequired;
  built.requiredCandidates.insert(built.requiredCandidates.end(), om.extensionsRequired.begin(),
                                  om.extensionsRequired.end());
  // Without these a renderer would draw the quantized or compressed data wrongly.
  built.requiredCandidates.push_back("KHR_mesh_quantization");
  built.requiredCandidates.push_back("EXT_meshopt_compression");
  built.requiredCandidates.push_back("KHR_draco_mesh_compression");  // written without a fallback
  for (const auto& [material, q] : built.uvQuantization)
    if (q.quantized) built.requiredCandidates.push_back("KHR_texture_transform");
  return true;
}

// Image writer for tinygltf: write nothing and keep image.uri (which we set to the file we write
// ourselves). Without it tinygltf's default writer re-encodes the pixels into a data URI.
static bool keepImageUri(const std::string*, const std::string*, const tinygltf::Image*, bool,
                         std::string*, void*) {
  return false;
}

static Json valueToJson(const tinygltf::Value& v) {
  switch (v.Type()) {
    case tinygltf::BOOL_TYPE:
      return v.Get<bool>();
    case tinygltf::INT_TYPE:
      return v.Get<int>();
    case tinygltf::REAL_TYPE:
      return v.Get<double>();
    case tinygltf::STRING_TYPE:
      return v.Get<std::string>();
    case tinygltf::ARRAY_TYPE: {
      Json a = Json::array();
      for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(valueToJson(v.Get(int(i))));
      return a;
    }
    case tinygltf::OBJECT_TYPE: {
      Json o = Json::object();
      for (const std::string& key : v.Keys()) o[key] = valueToJson(v.Get(key));
      return o;
    }
    default:
      return nullptr;
  }
}

// Every extension name attached to some object of the document. "extras" is free-form user data
// whose keys mean nothing to glTF, so it is skipped.
static void collectExtensionNames(const Json& j, std::set<std::string>& names) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "extras") continue;
      if (it.key() == "extensions" && it->is_object())
        for (auto e = it->begin(); e != it->end(); ++e) names.insert(e.key());
      collectExtensionNames(*it, names);
    }
  } else if (j.is_array()) {
    for (const Json& v : j) collectExtensionNames(v, names);
  }
}

// Walks a material's JSON: every textureInfo (a key ending in "Texture" whose object has an
// "index") that samples TEXCOORD_0 gets KHR_texture_transform = its own transform * dequantization.
static void addTextureDequantization(Json& j, const std::string& key, const detail::UvQuantization& q) {
  if (j.is_array()) {
    for (Json& v : j) addTextureDequantization(v, key, q);
    return;
  }
  if (!j.is_object()) return;
  const bool isTextureInfo = key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0 &&
                             j.contains("index") && j["index"].is_number_integer();
  if (isTextureInfo) {
    const Json* existing = nullptr;
    if (j.contains("extensions") && j["extensions"].is_object() && j["extensions"].contains("KHR_texture_transform"))
      existing = &j["extensions"]["KHR_texture_transform"];
    int set = j.contains("texCoord") && j["texCoord"].is_number_integer() ? j["texCoord"].get<int>() : 0;
    if (existing && existing->contains("texCoord") && (*existing)["texCoord"].is_number_integer())
      set = (*existing)["texCoord"].get<int>();
    if (set == 0) {
      Json transform = detail::composeTextureTransform(existing, q);
      j["extensions"]["KHR_texture_transform"] = std::move(transform);
    }
    return;
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "extras") addTextureDequantization(*it, it.key(), q);
}

// The document's JSON, with the single buffer (uri `binUri`, or none for GLB) and everything
// tinygltf's serializer gets wrong or cannot know patched in.
static bool serializeJson(const BuiltScene& built, const std::string& binUri, Json& j,
                          std::string& err) {
  tinygltf::TinyGLTF gltf;
  gltf.SetImageWriter(&keepImageUri, nullptr);
  std::ostringstream stream;
  try {
    if (!gltf.WriteGltfSceneToStream(&built.model, stream, false, false)) {
      err = "tinygltf failed to serialize the scene";
      return false;
    }
    j = Json::parse(stream.str());
  } catch (const std::exception& e) {
    err = std::string("cannot serialize the scene: ") + e.what();
    return false;
  }

  // A buffer needs byteLength >= 1, so an empty one is left out entirely.
  if (!built.bin.empty()) {
    Json buffer = Json::object();
    buffer["byteLength"] = built.bin.size();
    if (!binUri.empty()) buffer["uri"] = binUri;
    j["buffers"] = Json::array({buffer});
  }
  // EXT_meshopt_compression: buffer 1 is the fallback (no data); each compressed view points at
  // its encoded bytes in buffer 0.
  if (!built.compressed.empty()) {
    Json fallback = Json::object();
    fallback["byteLength"] = built.fallback.size();
    fallback["extensions"]["EXT_meshopt_compression"] = {{"fallback", true}};
    j["buffers"].push_back(fallback);
    for (const BuiltScene::CompressedView& c : built.compressed) {
      Json ext = Json::object();
      ext["buffer"] = 0;
      ext["byteOffset"] = c.byteOffset;
      ext["byteLength"] = c.byteLength;
      ext["byteStride"] = c.stride;
      ext["count"] = c.count;
      ext["mode"] = c.triangles ? "TRIANGLES" : "ATTRIBUTES";
      if (!c.filter.empty()) ext["filter"] = c.filter;
      j["bufferViews"][size_t(c.view)]["extensions"]["EXT_meshopt_compression"] = ext;
    }
  }
  // Quantized UVs: every textureInfo of the material that samples TEXCOORD_0 dequantizes them.
  for (const auto& [material, q] : built.uvQuantization)
    if (q.quantized && j.contains("materials") && size_t(material) < j["materials"].size())
      addTextureDequantization(j["materials"][size_t(material)], "", q);

  // tinygltf serializes an object whose properties all have default values (a node that lost its
  // mesh, a scene without nodes, ...) as null, which is invalid: it must be an empty object.
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it->is_array())
      for (Json& element : *it)
        if (element.is_null()) element = Json::object();

  // tinygltf 2.7 serializes neither sampler extensions nor sampler names.
  const auto& samplers = built.model.samplers;
  for (size_t i = 0; i < samplers.size(); ++i) {
    if (!j.contains("samplers")) break;
    if (!samplers[i].name.empty()) j["samplers"][i]["name"] = samplers[i].name;
    if (samplers[i].extensions.empty()) continue;
    Json& ext = j["samplers"][i]["extensions"];
    for (const auto& [name, value] : samplers[i].extensions) {
      Json v = valueToJson(value);
      ext[name] = v.is_null() ? Json::object() : v;
    }
  }

  // tinygltf writes "zfar": 0 for an infinite perspective projection; the schema wants it absent.
  if (j.contains("cameras")) {
    for (Json& camera : j["cameras"]) {
      if (!camera.contains("perspective")) continue;
      Json& persp = camera["perspective"];
      if (persp.contains("zfar") && persp["zfar"].is_number() && persp["zfar"].get<double>() <= 0.0)
        persp.erase("zfar");
    }
  }

  // List exactly the extensions that survive in the output: copied materials and textures bring
  // theirs, while extensions on the remesh's dropped geometry (Draco, quantization, ...) go away.
  j.erase("extensionsUsed");
  j.erase("extensionsRequired");
  std::set<std::string> used(built.extraUsed.begin(), built.extraUsed.end());
  collectExtensionNames(j, used);
  std::set<std::string> required;
  for (const std::string& name : built.requiredCandidates)
    if (used.count(name)) required.insert(name);
  if (!used.empty()) j["extensionsUsed"] = Json(std::vector<std::string>(used.begin(), used.end()));
  if (!required.empty())
    j["extensionsRequired"] = Json(std::vector<std::string>(required.begin(), required.end()));
  return true;
}

static bool dumpJson(const Json& j, int indent, std::string& out, std::string& err) {
  try {
    out = j.dump(indent);
  } catch (const std::exception& e) {
    err = std::string("cannot serialize the scene: ") + e.what();
    return false;
  }
  return true;
}

static void putU32(Bytes& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
}

// The GLB container: header, JSON chunk padded with spaces, BIN chunk padded with zeros.
// The GLB around `bin`, built in bin's own buffer (the header and JSON chunk moved in ahead of
// it, in place where its capacity allows): the binary chunk, the output's bulk, is not held twice.
static bool makeGlb(const std::string& json, Bytes&& bin, Bytes& out, std::string& err) {
  const size_t jsonLength = alignUp4(json.size());
  const size_t binLength = alignUp4(bin.size());
  const size_t total = 12 + 8 + jsonLength + (bin.empty() ? 0 : 8 + binLength);
  if (total > 0xffffffffu) {
    err = "the scene is too large for a GLB file (" + std::to_string(total) + " bytes)";
    return false;
  }
  Bytes head;
  head.reserve(12 + 8 + jsonLength + 8);
  putU32(head, 0x46546C67);  // "glTF"
  putU32(head, 2);
  putU32(head, uint32_t(total));
  putU32(head, uint32_t(jsonLength));
  putU32(head, 0x4E4F534A);  // "JSON"
  head.insert(head.end(), json.begin(), json.end());
  head.resize(12 + 8 + jsonLength, ' ');
  if (bin.empty()) {
    out = std::move(head);
    return true;
  }
  putU32(head, uint32_t(binLength));
  putU32(head, 0x004E4942);  // "BIN\0"
  bin.resize(binLength, 0);
  bin.insert(bin.begin(), head.begin(), head.end());
  out = std::move(bin);
  return true;
}

static bool buildGlb(const LoadedScene& original, const LoadedScene& remesh,
                     const std::vector<OutputPrimitive>& primitives, const WriteOptions& options,
                     Bytes& out, WrittenGeometry& written, std::string& err) {
  BuiltScene built;
  Json j;
  std::string json;
  const bool ok = buildScene(original, remesh, primitives, options, true, built, err) &&
                  serializeJson(built, "", j, err) && dumpJson(j, -1, json, err) &&
                  makeGlb(json, std::move(built.bin), out, err);
  written = built.written;
  return ok;
}

// ---- files -------------------------------------------------------------------------------------

// Files the inputs were read from; the output must never replace one of them.
static std::vector<fs::path> inputFiles(const LoadedScene& original, const LoadedScene& remesh) {
  std::vector<fs::path> files;
  for (const LoadedScene* scene : {&original, &remesh}) {
    files.emplace_back(scene->path);
    if (scene->document) files.emplace_back(scene->document->path);
    for (const std::string& f : scene->filesRead) files.emplace_back(f);
  }
  files.erase(
      std::remove_if(files.begin(), files.end(), [](const fs::path& p) { return p.empty(); }),
      files.end());
  return files;
}

static const fs::path* inputAt(const fs::path& target, const std::vector<fs::path>& inputs) {
  std::error_code ec;
  if (!fs::exists(target, ec)) return nullptr;
  for (const fs::path& input : inputs)
    if (fs::equivalent(target, input, ec) && !ec) return &input;
  return nullptr;
}

static std::string percentDecode(const std::string& s) {
  auto hex = [](char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

// A file name as a relative URI reference: RFC 3986 unreserved characters stay, the rest
// (spaces, '#', '%', UTF-8 bytes, ...) are percent-encoded.
static std::string percentEncode(const std::string& name) {
  static const char* digits = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name) {
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
        c == '.' || c == '_' || c == '~') {
      out.push_back(char(c));
    } else {
      out.push_back('%');
      out.push_back(digits[c >> 4]);
      out.push_back(digits[c & 15]);
    }
  }
  return out;
}

// A relative reference to a file: not a data URI, no scheme, not an absolute path.
static bool isRelativeFileUri(const std::string& uri) {
  if (uri.empty() || uri[0] == '/' || uri[0] == '\\') return false;
  const size_t colon = uri.find(':');
  const size_t slash = uri.find_first_of("/\\");
  return colon == std::string::npos || (slash != std::string::npos && slash < colon);
}

// A plain file name we can create beside the output on any common file system.
static bool usableFileName(const std::string& name) {
  if (name.empty() || name[0] == '.' || name.size() > 200) return false;
  for (unsigned char c : name)
    if (c < 0x20 || std::strchr("/\\:*?\"<>|", c)) return false;
  return true;
}

// The file an image goes to beside a .gltf: the original's own file name when it had one,
// else <stem>_img<N>.<ext>. Names are unique (ignoring case, for case-insensitive file systems)
// and never one of the input files: an input image is never overwritten.
static std::string chooseImageName(const ImageData& image, size_t index, const std::string& stem,
                                   const fs::path& dir, const std::vector<fs::path>& inputs,
                                   std::set<std::string>& taken) {
  auto available = [&](const std::string& name) {
    return !taken.count(lowerAscii(name)) && !inputAt(dir / name, inputs);
  };
  std::string name;
  if (isRelativeFileUri(image.uri)) {
    const std::string decoded = percentDecode(image.uri);
    const size_t slash = decoded.find_last_of("/\\");
    name = slash == std::string::npos ? decoded : decoded.substr(slash + 1);
  }
  if (!usableFileName(name) || !available(name)) {
    const std::string base = stem + "_img" + std::to_string(index);
    const std::string ext = "." + extensionForMimeType(image.mimeType);
    name = base + ext;
    for (int k = 1; !available(name); ++k) name = base + "_" + std::to_string(k) + ext;
  }
  taken.insert(lowerAscii(name));
  return name;
}

static std::string errnoText() { return std::strerror(errno); }

static bool writeWholeFile(const fs::path& path, const Bytes& bytes, std::string& err) {
  std::FILE* f = std::fopen(path.string().c_str(), "wb");
  if (!f) {
    err = errnoText();
    return false;
  }
  const bool wrote = bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (!wrote) err = errnoText();
  // fclose flushes, so it reports delayed write errors (e.g. a full disk).
  if (std::fclose(f) != 0 && wrote) {
    err = errnoText();
    return false;
  }
  return wrote;
}

static fs::path tempPathFor(const fs::path& target) {
  return fs::path(target.string() + ".tmp-" + std::to_string(long(UVP_GETPID())));
}

static Status outputError(const std::string& path, const std::string& reason) {
  return Status::error(ErrorKind::OutputFailed, path + ": " + reason);
}

std::vector<std::string> notCarried(const LoadedScene& original, const LoadedScene& remesh,
                                    const std::vector<OutputPrimitive>& primitives) {
  std::vector<std::string> out;
  auto count = [](size_t n, const char* one, const char* many) {
    return std::to_string(n) + " " + (n == 1 ? one : many);
  };
  // The original's skins the output uses, and the skeleton nodes that brings along.
  std::set<int> usedSkins, skeleton;
  for (const OutputPrimitive& p : primitives)
    if (p.skinFromOriginal && p.skin >= 0 && size_t(p.skin) < original.skins.size()) usedSkins.insert(p.skin);
  if (original.document)
    for (int s : usedSkins) {
      const std::set<int> nodes = skeletonNodes(original.document->model, original.skins[size_t(s)]);
      skeleton.insert(nodes.begin(), nodes.end());
    }
  // The original's nodes whose morph targets the output carries, and their meshes.
  std::set<int> morphNodes, morphMeshes;
  for (const OutputPrimitive& p : primitives)
    if (p.morphFromOriginalNode >= 0 && !p.morphPositions.empty()) morphNodes.insert(p.morphFromOriginalNode);
  if (original.document)
    for (int n : morphNodes)
      if (size_t(n) < original.document->model.nodes.size()) morphMeshes.insert(original.document->model.nodes[size_t(n)].mesh);
  for (const LoadedScene* scene : {&original, &remesh}) {
    if (!scene->document) continue;
    const tinygltf::Model& m = scene->document->model;
    const std::string& file = scene->path;
    size_t skinned = 0, morphed = 0, instanced = 0, extraInfluences = 0, channels = 0, kept = 0;
    for (size_t mi = 0; mi < m.meshes.size(); ++mi)
      for (const tinygltf::Primitive& p : m.meshes[mi].primitives) {
        skinned += p.attributes.count("JOINTS_0") > 0 || p.attributes.count("WEIGHTS_0") > 0;
        extraInfluences += p.attributes.count("JOINTS_2") > 0 || p.attributes.count("WEIGHTS_2") > 0;
        morphed += !p.targets.empty() && !(scene == &original && morphMeshes.count(int(mi)));
      }
    for (size_t n = 0; n < m.nodes.size(); ++n) {
      if (!m.nodes[n].extensions.count("EXT_mesh_gpu_instancing")) continue;
      // Carried: the remesh's readable instances of a node with an unskinned output mesh.
      const bool carried =
          scene == &remesh &&
          readableGpuInstances(remesh, int(n)) &&
          std::any_of(primitives.begin(), primitives.end(), [&](const OutputPrimitive& p) {
            return p.remeshNode == int(n) && !p.positions.empty() && !p.indices.empty() && p.joints.empty();
          });
      instanced += !carried;
    }
    for (const tinygltf::Animation& a : m.animations) channels += a.channels.size();
    for (const NodeAnimation& a : scene->animations)
      for (const NodeAnimation::Channel& c : a.channels)
        kept += scene == &remesh || (c.path == "weights" ? morphNodes.count(c.node) > 0 : skeleton.count(c.node) > 0);
    if (scene == &original && !m.animations.empty() && kept == 0)
      out.push_back(file + ": " + count(m.animations.size(), "animation", "animations") +
                    " not carried: the output takes the remesh's scene");
    else if (scene == &original && channels > kept)
      out.push_back(file + ": " + count(channels - kept, "animation channel", "animation channels") +
                    " not carried (only those that move the skeleton the output is bound to, or the morph weights it carries, are)");
    if (scene == &remesh && channels > kept)
      out.push_back(file + ": " + count(channels - kept, "animation channel", "animation channels") +
                    " not carried (only channels that move nodes or their morph weights are)");
    if (scene == &original && (!m.skins.empty() || skinned > 0) && usedSkins.empty())
      out.push_back(file + ": " +
                    (m.skins.empty() ? std::string("skinning attributes") : count(m.skins.size(), "skin", "skins")) +
                    (skinned > 0 ? " (JOINTS_0 / WEIGHTS_0 on " + count(skinned, "primitive", "primitives") + ")" : "") +
                    " not carried: no remesh primitive lies on its skinned parts alone, or the remesh has its own");
    else if (scene == &original && m.skins.size() > usedSkins.size())
      out.push_back(file + ": " + count(m.skins.size() - usedSkins.size(), "skin", "skins") + " of " +
                    std::to_string(m.skins.size()) + " not carried (no output mesh is bound to them)");
    if (extraInfluences > 0 && (scene == &remesh || !usedSkins.empty()))
      out.push_back(file + ": JOINTS_2 / WEIGHTS_2 and on (influences beyond 8) of " +
                    count(extraInfluences, "primitive", "primitives") + " not carried");
    if (scene == &original && morphed > 0)
      out.push_back(file + ": morph targets of " + count(morphed, "primitive", "primitives") + " not carried");
    if (scene == &remesh && instanced > 0)
      out.push_back(file + ": EXT_mesh_gpu_instancing on " + count(instanced, "node", "nodes") +
                    " not carried (unreadable, or on a skinned mesh): each is written once, at its own transform");
  }
  return out;
}

Status writeFilesAtomically(const std::vector<OutputFile>& files) {
  std::vector<fs::path> temps;
  auto removeTemps = [&](size_t from) {
    std::error_code ec;
    for (size_t i = from; i < temps.size(); ++i) fs::remove(temps[i], ec);
  };
  for (const OutputFile& file : files) {
    temps.push_back(tempPathFor(fs::path(file.path)));
    std::string err;
    if (!writeWholeFile(temps.back(), file.bytes, err)) {
      removeTemps(0);
      return outputError(file.path, err);
    }
  }
  for (size_t i = 0; i < files.size(); ++i) {
    if (std::rename(temps[i].string().c_str(), files[i].path.c_str()) != 0) {
      const std::string err = errnoText();
      removeTemps(i);
      return outputError(files[i].path, err);
    }
  }
  return Status::success();
}

Status writeSceneGlbToMemory(const LoadedScene& original, const LoadedScene& remesh,
                             const std::vector<OutputPrimitive>& primitives,
                             const WriteOptions& options, std::vector<unsigned char>& out,
                             WrittenGeometry* written) {
  std::string err;
  WrittenGeometry stored;
  if (!buildGlb(original, remesh, primitives, options, out, stored, err)) {
    out.clear();
    return outputError("GLB output", err);
  }
  if (written) *written = stored;
  return Status::success();
}

Status buildSceneFiles(const std::string& path, const LoadedScene& original, const LoadedScene& remesh,
                       const std::vector<OutputPrimitive>& primitives, const WriteOptions& options,
                       std::vector<OutputFile>& files, WrittenGeometry* written) {
  files.clear();
  const fs::path out(path);
  const std::string ext = lowerAscii(out.extension().string());
  if (ext != ".glb" && ext != ".gltf")
    return outputError(path, "unsupported output extension '" + out.extension().string() +
                                 "' (expected .glb or .gltf)");
  const std::vector<fs::path> inputs = inputFiles(original, remesh);
  if (const fs::path* input = inputAt(out, inputs))
    return outputError(path, "refusing to overwrite the input file '" + input->string() + "'");

  std::string err;
  if (ext == ".glb") {
    Bytes glb;
    WrittenGeometry stored;
    if (!buildGlb(original, remesh, primitives, options, glb, stored, err)) return outputError(path, err);
    files.push_back({out.string(), std::move(glb)});
    if (written) *written = stored;
    return Status::success();
  }

  BuiltScene built;
  if (!buildScene(original, remesh, primitives, options, false, built, err))
    return outputError(path, err);
  const fs::path dir = out.parent_path();
  const std::string stem = out.stem().string();
  std::set<std::string> taken = {lowerAscii(out.filename().string())};

  std::string binUri;
  if (!built.bin.empty()) {
    const std::string binName = stem + ".bin";
    const fs::path binPath = dir / binName;
    if (const fs::path* input = inputAt(binPath, inputs))
      return outputError(binPath.string(),
                         "refusing to overwrite the input file '" + input->string() + "'");
    taken.insert(lowerAscii(binName));
    binUri = percentEncode(binName);
    files.push_back({binPath.string(), built.bin});
  }
  for (size_t i = 0; i < built.images.size(); ++i) {
    const std::string name = chooseImageName(built.images[i], i, stem, dir, inputs, taken);
    built.model.images[i].uri = percentEncode(name);
    files.push_back({(dir / name).string(), std::move(built.images[i].bytes)});
  }

  Json j;
  std::string text;
  if (!serializeJson(built, binUri, j, err) || !dumpJson(j, 2, text, err)) {
    files.clear();
    return outputError(path, err);
  }
  text += '\n';
  files.push_back({out.string(), Bytes(text.begin(), text.end())});
  if (written) *written = built.written;
  return Status::success();
}

Status writeScene(const std::string& path, const LoadedScene& original, const LoadedScene& remesh,
                  const std::vector<OutputPrimitive>& primitives, const WriteOptions& options,
                  WrittenGeometry* written) {
  std::vector<OutputFile> files;
  WrittenGeometry stored;
  if (Status s = buildSceneFiles(path, original, remesh, primitives, options, files, &stored); !s) return s;
  if (Status s = writeFilesAtomically(files); !s) return s;
  if (written) *written = stored;
  return Status::success();
}

}  // namespace uvp
