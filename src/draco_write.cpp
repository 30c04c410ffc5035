// KHR_draco_mesh_compression output: one output primitive as one Draco mesh.
//
// Draco is the geometry compression every glTF viewer decodes (Android's Scene Viewer, Unity's
// and Unreal's importers among them, which do not read EXT_meshopt_compression). The writer hands
// over the attributes it would store uncompressed; this builds a Draco mesh of them, encodes it,
// and decodes the result again: the accessors must state the decoder's counts and the POSITION
// bounds of the decoded (quantized) values, which only the decode knows exactly.
#include "draco_write.h"

#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>

#include <tiny_gltf.h>

#include <algorithm>
#include <memory>

namespace uvp {
namespace detail {

static draco::DataType dracoType(int componentType) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return draco::DT_FLOAT32;
    case TINYGLTF_COMPONENT_TYPE_BYTE: return draco::DT_INT8;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return draco::DT_UINT8;
    case TINYGLTF_COMPONENT_TYPE_SHORT: return draco::DT_INT16;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return draco::DT_UINT16;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return draco::DT_UINT32;
    default: return draco::DT_INVALID;
  }
}

// Draco's attribute kinds pick its prediction schemes (parallelogram for positions and texture
// coordinates, octahedral for normals); everything else is GENERIC.
static draco::GeometryAttribute::Type dracoKind(const std::string& name) {
  if (name == "POSITION") return draco::GeometryAttribute::POSITION;
  if (name == "NORMAL") return draco::GeometryAttribute::NORMAL;
  if (name.rfind("TEXCOORD_", 0) == 0) return draco::GeometryAttribute::TEX_COORD;
  if (name.rfind("COLOR_", 0) == 0) return draco::GeometryAttribute::COLOR;
  return draco::GeometryAttribute::GENERIC;
}

std::string encodeDracoPrimitive(const std::vector<DracoAttributeInput>& attributes,
                                 const std::vector<uint32_t>& indices, size_t vertexCount, bool keepOrder,
                                 int encodeSpeed, int decodeSpeed, DracoPrimitive& out) {
  out = DracoPrimitive();
  if (indices.empty() || indices.size() % 3 != 0) return "Draco: the primitive has no triangle list";
  if (vertexCount == 0 || vertexCount > size_t(INT32_MAX)) return "Draco: vertex count out of range";

  // The mesh and the encoder's structures go before the decode below makes another copy of the
  // primitive. (The encoder's own structures are the writer's peak: 24 MB over -c's on a
  // 245,000-triangle output.)
  {
    draco::Mesh mesh;
    mesh.set_num_points(uint32_t(vertexCount));
    mesh.SetNumFaces(indices.size() / 3);
    for (size_t t = 0; t < indices.size() / 3; ++t) {
      draco::Mesh::Face face;
      for (int k = 0; k < 3; ++k) {
        if (indices[3 * t + size_t(k)] >= vertexCount) return "Draco: index out of range";
        face[k] = draco::PointIndex(indices[3 * t + size_t(k)]);
      }
      mesh.SetFace(draco::FaceIndex(uint32_t(t)), face);
    }

    std::vector<std::pair<int, int>> quantized;  // (attribute id, bits)
    for (const DracoAttributeInput& a : attributes) {
      const draco::DataType type = dracoType(a.componentType);
      if (type == draco::DT_INVALID || a.components < 1 || a.components > 4 || !a.bytes)
        return "Draco: attribute " + a.name + " cannot be stored";
      auto attribute = std::make_unique<draco::PointAttribute>();
      attribute->Init(dracoKind(a.name), int8_t(a.components), type, a.normalized, vertexCount);
      for (size_t v = 0; v < vertexCount; ++v)
        attribute->SetAttributeValue(draco::AttributeValueIndex(uint32_t(v)), a.bytes + v * a.stride);
      const int id = mesh.AddAttribute(std::move(attribute));
      if (id < 0) return "Draco: attribute " + a.name + " was refused";
      mesh.attribute(id)->set_unique_id(uint32_t(id));
      out.ids[a.name] = id;
      if (a.quantizationBits > 0 && type == draco::DT_FLOAT32) quantized.push_back({id, a.quantizationBits});
    }
    if (!out.ids.count("POSITION")) return "Draco: no POSITION attribute";
    // Equal values become one entry of each attribute (points are left alone: the writer welded
    // them already, and with keepOrder they must stay as they are). Edgebreaker's connectivity is
    // that of the positions, so without this every UV seam would cut the mesh apart.
    if (!mesh.DeduplicateAttributeValues()) return "Draco: the attribute values could not be deduplicated";

    draco::ExpertEncoder encoder(mesh);
    encoder.SetSpeedOptions(encodeSpeed, decodeSpeed);
    encoder.SetEncodingMethod(keepOrder ? draco::MESH_SEQUENTIAL_ENCODING : draco::MESH_EDGEBREAKER_ENCODING);
    for (const auto& [id, bits] : quantized) encoder.SetAttributeQuantization(id, bits);
    draco::EncoderBuffer buffer;
    if (const draco::Status s = encoder.EncodeToBuffer(&buffer); !s.ok())
      return "Draco: encoding failed (" + s.error_msg_string() + ")";
    out.bytes.assign(buffer.data(), buffer.data() + buffer.size());
  }
  // What every decoder will make of it.
  draco::DecoderBuffer input;
  input.Init(reinterpret_cast<const char*>(out.bytes.data()), out.bytes.size());
  draco::Decoder decoder;
  auto result = decoder.DecodeMeshFromBuffer(&input);
  if (!result.ok()) return "Draco: the encoded data does not decode (" + result.status().error_msg_string() + ")";
  const std::unique_ptr<draco::Mesh> decoded = std::move(result).value();
  out.points = decoded->num_points();
  out.triangles = decoded->num_faces();
  if (out.points == 0 || out.triangles == 0) return "Draco: the encoded mesh decodes empty";
  if (keepOrder) {
    bool same = out.points == vertexCount && out.triangles * 3 == indices.size();
    for (size_t t = 0; same && t < out.triangles; ++t) {
      const draco::Mesh::Face& face = decoded->face(draco::FaceIndex(uint32_t(t)));
      for (int k = 0; k < 3; ++k) same = same && face[k].value() == indices[3 * t + size_t(k)];
    }
    if (!same) return "Draco: sequential encoding did not keep the vertex order the morph targets need";
  }
  const draco::PointAttribute* position =
      decoded->GetAttributeByUniqueId(uint32_t(out.ids["POSITION"]));
  if (!position || position->num_components() != 3) return "Draco: the decoded mesh lost its positions";
  for (uint32_t p = 0; p < decoded->num_points(); ++p) {
    float value[3];
    if (!position->ConvertValue<float>(position->mapped_index(draco::PointIndex(p)), 3, value))
      return "Draco: the decoded positions cannot be read";
    for (int k = 0; k < 3; ++k) {
      out.positionMin[k] = p == 0 ? value[k] : std::min(out.positionMin[k], double(value[k]));
      out.positionMax[k] = p == 0 ? value[k] : std::max(out.positionMax[k], double(value[k]));
    }
  }
  return "";
}

}  // namespace detail
}  // namespace uvp
