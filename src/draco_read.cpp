// KHR_draco_mesh_compression: Draco-compressed primitives decoded into plain accessors.
//
// Web exports carry Draco more often than any other compression (Blender's glTF exporter,
// gltf-pipeline, gltf-transform). The extension's bufferView holds one Draco mesh per primitive;
// its `attributes` name, for each glTF attribute, the unique id of the Draco attribute holding
// it. The primitive's accessors keep their count, type and component type, but (when only the
// compressed data is stored) have no bufferView: this fills them, so that the reader's one
// accessor path, with its checks, reads Draco files as it reads every other.
#include "draco_read.h"

#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "accessor.h"
#include "document.h"

namespace uvp {
namespace detail {

static const char* const kDraco = "KHR_draco_mesh_compression";

static int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;  // matrices are not vertex attributes
  }
}

static bool isIntegerType(draco::DataType t) {
  return t != draco::DT_FLOAT32 && t != draco::DT_FLOAT64 && t != draco::DT_INVALID && t != draco::DT_BOOL;
}

// A non-negative integer member of a JSON object value.
static bool memberIndex(const tinygltf::Value& object, const char* key, int& out) {
  if (!object.Has(key)) return false;
  const tinygltf::Value& v = object.Get(key);
  if (!v.IsNumber()) return false;
  const double d = v.GetNumberAsDouble();
  if (!(d >= 0 && d <= double(std::numeric_limits<int>::max())) || double(int(d)) != d) return false;
  out = int(d);
  return true;
}

// Each point's `components` values, read from the attribute as Raw and stored as Out by
// store(raw, component), appended to `bytes` (packed). ConvertValue refuses values Raw cannot
// hold (a float to an integer type out of range).
template <typename Raw, typename Out, typename Store>
static bool appendPoints(const draco::PointAttribute& att, uint32_t points, int components,
                         std::vector<unsigned char>& bytes, const Store& store) {
  Raw value[4] = {};
  const size_t before = bytes.size();
  bytes.resize(before + size_t(points) * size_t(components) * sizeof(Out));
  unsigned char* out = bytes.data() + before;
  for (uint32_t p = 0; p < points; ++p) {
    if (!att.ConvertValue<Raw>(att.mapped_index(draco::PointIndex(p)), int8_t(components), value)) return false;
    for (int c = 0; c < components; ++c, out += sizeof(Out)) {
      const Out v = store(value[c], c);
      std::memcpy(out, &v, sizeof v);
    }
  }
  return true;
}

// A quantized float attribute the decoder left quantized (SetSkipAttributeTransform), dequantized
// as Draco's own AttributeQuantizationTransform does (value = q * (range / (2^bits - 1)) + min, in
// float), so the values are the decoder's; `step` is that spacing.
static bool appendDequantized(const draco::PointAttribute& att, const draco::AttributeQuantizationTransform& q,
                              uint32_t points, int components, std::vector<unsigned char>& bytes, float& step) {
  const int bits = q.quantization_bits();
  if (bits < 1 || bits > 30 || int(q.min_values().size()) < components) return false;
  step = q.range() / float((uint32_t(1) << uint32_t(bits)) - 1);
  const float spacing = step;
  return appendPoints<int32_t, float>(att, points, components, bytes,
                                      [&](int32_t v, int c) { return float(v) * spacing + q.min_value(c); });
}

// Each point's value converted to the accessor's component type.
static bool appendConverted(const draco::PointAttribute& att, uint32_t points, int components, int componentType,
                            std::vector<unsigned char>& bytes) {
  const auto same = [](auto v, int) { return v; };
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return appendPoints<float, float>(att, points, components, bytes, same);
    case TINYGLTF_COMPONENT_TYPE_BYTE: return appendPoints<int8_t, int8_t>(att, points, components, bytes, same);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return appendPoints<uint8_t, uint8_t>(att, points, components, bytes, same);
    case TINYGLTF_COMPONENT_TYPE_SHORT: return appendPoints<int16_t, int16_t>(att, points, components, bytes, same);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return appendPoints<uint16_t, uint16_t>(att, points, components, bytes, same);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return appendPoints<uint32_t, uint32_t>(att, points, components, bytes, same);
    default: return false;
  }
}

namespace {
// Where a decoded accessor's data came from: one Draco attribute of one compressed bufferView
// (-1: the indices). Two primitives may share an accessor only if they decode it from the same.
struct Source {
  int bufferView = -1;
  int uniqueId = -1;
  bool operator==(const Source& o) const { return bufferView == o.bufferView && uniqueId == o.uniqueId; }
};
}  // namespace

std::string decodeDracoPrimitives(tinygltf::Model& model, std::map<int, float>& uvQuantum) {
  bool any = false;
  for (const tinygltf::Mesh& mesh : model.meshes)
    for (const tinygltf::Primitive& prim : mesh.primitives) any = any || prim.extensions.count(kDraco) > 0;
  if (!any) return "";

  // All decoded data goes into one new buffer, one tightly packed bufferView per accessor.
  const int bufferIndex = int(model.buffers.size());
  std::vector<unsigned char> bytes;
  std::vector<tinygltf::BufferView> views;
  std::map<int, Source> decoded;  // accessor -> where it was decoded from

  // Points `accessor` at the bytes appended since `start`.
  auto attach = [&](int accessor, size_t start) {
    tinygltf::BufferView view;
    view.buffer = bufferIndex;
    view.byteOffset = start;
    view.byteLength = bytes.size() - start;
    while (bytes.size() % 4) bytes.push_back(0);  // the next view starts aligned for any component type
    tinygltf::Accessor& a = model.accessors[size_t(accessor)];
    a.bufferView = int(model.bufferViews.size() + views.size());
    a.byteOffset = 0;
    views.push_back(view);
  };

  for (size_t mi = 0; mi < model.meshes.size(); ++mi) {
    for (size_t pi = 0; pi < model.meshes[mi].primitives.size(); ++pi) {
      tinygltf::Primitive& prim = model.meshes[mi].primitives[pi];
      auto it = prim.extensions.find(kDraco);
      if (it == prim.extensions.end()) continue;
      const std::string where = "mesh " + std::to_string(mi) + " primitive " + std::to_string(pi) + ": " + kDraco;
      const tinygltf::Value& ext = it->second;
      int viewIndex = -1;
      if (!ext.IsObject() || !memberIndex(ext, "bufferView", viewIndex))
        return where + ": bufferView must be a non-negative integer";
      if (!ext.Has("attributes") || !ext.Get("attributes").IsObject())
        return where + ": attributes must be an object";
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP)
        return where + ": the primitive's mode is " + std::to_string(prim.mode) +
               "; Draco meshes are TRIANGLES (4) or TRIANGLE_STRIP (5)";
      if (size_t(viewIndex) >= model.bufferViews.size())
        return where + ": bufferView " + std::to_string(viewIndex) + " does not exist";
      const tinygltf::BufferView& view = model.bufferViews[size_t(viewIndex)];
      if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size() ||
          view.byteOffset > model.buffers[size_t(view.buffer)].data.size() ||
          view.byteLength > model.buffers[size_t(view.buffer)].data.size() - view.byteOffset)
        return where + ": bufferView " + std::to_string(viewIndex) + " lies outside its buffer";

      // The attributes to fill: glTF name -> (accessor, Draco unique id).
      std::vector<std::pair<std::string, std::pair<int, int>>> wanted;
      const tinygltf::Value& attributes = ext.Get("attributes");
      for (const std::string& name : attributes.Keys()) {
        int id = -1;
        if (!memberIndex(attributes, name.c_str(), id))
          return where + ": attribute " + name + " must name a non-negative Draco attribute id";
        auto a = prim.attributes.find(name);
        if (a == prim.attributes.end())
          return where + ": attribute " + name + " is not among the primitive's attributes";
        if (a->second < 0 || size_t(a->second) >= model.accessors.size())
          return where + ": attribute " + name + " refers to missing accessor " + std::to_string(a->second);
        wanted.push_back({name, {a->second, id}});
      }
      if (prim.indices >= 0 && size_t(prim.indices) >= model.accessors.size())
        return where + ": indices refers to missing accessor " + std::to_string(prim.indices);

      const std::vector<unsigned char>& source = model.buffers[size_t(view.buffer)].data;
      draco::DecoderBuffer input;
      input.Init(reinterpret_cast<const char*>(source.data() + view.byteOffset), view.byteLength);
      draco::Decoder decoder;
      // Texture coordinates come back quantized, with the grid they were quantized on: the
      // refinement does not chase differences finer than the original's own UVs can hold.
      decoder.SetSkipAttributeTransform(draco::GeometryAttribute::TEX_COORD);
      auto result = decoder.DecodeMeshFromBuffer(&input);
      if (!result.ok())
        return where + ": the Draco data of bufferView " + std::to_string(viewIndex) +
               " does not decode as a mesh (" + result.status().error_msg_string() + ")";
      const std::unique_ptr<draco::Mesh> dracoMesh = std::move(result).value();
      const uint32_t points = dracoMesh->num_points();
      const uint32_t faces = dracoMesh->num_faces();

      for (const auto& [name, target] : wanted) {
        const auto [accessor, id] = target;
        const std::string label = where + ": attribute " + name;
        const Source from{viewIndex, id};
        if (auto d = decoded.find(accessor); d != decoded.end()) {
          if (d->second == from) continue;  // shared with a primitive decoded before
          return label + ": accessor " + std::to_string(accessor) + " is filled by two different Draco attributes";
        }
        const draco::PointAttribute* att = dracoMesh->GetAttributeByUniqueId(uint32_t(id));
        if (att == nullptr) return label + ": the Draco mesh has no attribute with id " + std::to_string(id);
        tinygltf::Accessor& a = model.accessors[size_t(accessor)];
        const int components = componentCount(a.type);
        if (components == 0 || accessorComponentSize(a.componentType) == 0)
          return label + ": accessor " + std::to_string(accessor) + " has a type or component type no attribute has";
        if (a.sparse.isSparse) return label + ": accessor " + std::to_string(accessor) + " is sparse";
        if (uint64_t(a.count) != points)
          return label + ": accessor " + std::to_string(accessor) + " has count " + std::to_string(a.count) +
                 " but the Draco mesh has " + std::to_string(points) + " vertices";
        if (att->num_components() != components)
          return label + ": the Draco attribute has " + std::to_string(int(att->num_components())) +
                 " components, accessor " + std::to_string(accessor) + " " + std::to_string(components);
        draco::AttributeQuantizationTransform quantization;
        const bool quantized = att->GetAttributeTransformData() != nullptr && quantization.InitFromAttribute(*att);
        // A float attribute written into an integer accessor would be truncated, not normalized.
        if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && (quantized || !isIntegerType(att->data_type())))
          return label + ": the Draco attribute holds floating-point values, accessor " + std::to_string(accessor) +
                 " integers";
        const size_t start = bytes.size();
        float step = 0;
        if (quantized ? !appendDequantized(*att, quantization, points, components, bytes, step)
                      : !appendConverted(*att, points, components, a.componentType, bytes))
          return label + ": a value does not fit accessor " + std::to_string(accessor) + "'s component type";
        if (quantized) uvQuantum[accessor] = step;
        attach(accessor, start);
        decoded[accessor] = from;
      }

      // The indices, from the faces, in the indices accessor's component type (a new 32-bit
      // accessor if the primitive has none). A strip is decoded as the triangles it stands for.
      int indices = prim.indices;
      const bool created = indices < 0;
      if (created) {
        tinygltf::Accessor a;
        a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        a.type = TINYGLTF_TYPE_SCALAR;
        indices = int(model.accessors.size());
        model.accessors.push_back(a);
        prim.indices = indices;
      }
      const Source from{viewIndex, -1};
      if (auto d = decoded.find(indices); d != decoded.end()) {
        if (!(d->second == from))
          return where + ": indices accessor " + std::to_string(indices) + " is filled by two different Draco meshes";
      } else {
        tinygltf::Accessor& a = model.accessors[size_t(indices)];
        const size_t size = a.type == TINYGLTF_TYPE_SCALAR ? accessorComponentSize(a.componentType) : 0;
        if (size == 0 || a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
            a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE || a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT)
          return where + ": indices accessor " + std::to_string(indices) + " is not an unsigned integer scalar";
        if (a.sparse.isSparse) return where + ": indices accessor " + std::to_string(indices) + " is sparse";
        if (!created && prim.mode == TINYGLTF_MODE_TRIANGLES && uint64_t(a.count) != uint64_t(faces) * 3)
          return where + ": indices accessor " + std::to_string(indices) + " has count " + std::to_string(a.count) +
                 " but the Draco mesh has " + std::to_string(faces) + " triangles";
        const uint64_t limit = size == 1 ? 0xffu : size == 2 ? 0xffffu : 0xffffffffu;
        if (points > 0 && uint64_t(points - 1) > limit)
          return where + ": the Draco mesh has " + std::to_string(points) + " vertices, more than indices accessor " +
                 std::to_string(indices) + " can number";
        const size_t start = bytes.size();
        bytes.resize(start + size_t(faces) * 3 * size);
        unsigned char* out = bytes.data() + start;
        for (uint32_t f = 0; f < faces; ++f) {
          const draco::Mesh::Face& face = dracoMesh->face(draco::FaceIndex(f));
          for (int k = 0; k < 3; ++k, out += size) {
            const uint32_t v = face[k].value();
            if (v >= points) return where + ": a Draco triangle refers to vertex " + std::to_string(v) + " of " + std::to_string(points);
            std::memcpy(out, &v, size);  // little-endian: the low bytes
          }
        }
        a.count = size_t(faces) * 3;
        attach(indices, start);
        decoded[indices] = from;
      }
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      prim.extensions.erase(it);
    }
  }

  tinygltf::Buffer buffer;
  buffer.data = std::move(bytes);
  if (buffer.data.empty()) buffer.data.push_back(0);  // a buffer is never empty in glTF
  model.buffers.push_back(std::move(buffer));
  model.bufferViews.insert(model.bufferViews.end(), views.begin(), views.end());
  for (std::vector<std::string>* list : {&model.extensionsUsed, &model.extensionsRequired}) {
    std::vector<std::string> kept;
    for (const std::string& name : *list)
      if (name != kDraco) kept.push_back(name);
    *list = std::move(kept);
  }
  return "";
}

}  // namespace detail
}  // namespace uvp
