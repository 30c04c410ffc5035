// Writes the small generated part of fuzz_convert's seed corpus into the folder given: tiny
// .gltf (data URI) and .glb scenes with and without UVs, strips, sparse, quantized and node
// graphs, OBJ and PLY grids, and Draco-compressed grids (libdraco's encoder). Each file starts with fuzz_convert's control byte (see fuzz_convert.cpp).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

using nlohmann::json;

namespace {

std::string base64(const std::vector<unsigned char>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = uint32_t(in[i]) << 16 | uint32_t(in[i + 1]) << 8 | in[i + 2];
    for (int s = 18; s >= 0; s -= 6) out += k[(v >> s) & 63];
  }
  if (i + 1 == in.size()) {
    uint32_t v = uint32_t(in[i]) << 16;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    uint32_t v = uint32_t(in[i]) << 16 | uint32_t(in[i + 1]) << 8;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

template <typename T>
void append(std::vector<unsigned char>& out, const std::vector<T>& v) {
  const size_t at = out.size();
  out.resize(at + v.size() * sizeof(T));
  std::memcpy(out.data() + at, v.data(), v.size() * sizeof(T));
  while (out.size() % 4) out.push_back(0);
}

// A grid of n x n quads in the XY plane (z = height * x), with UVs when asked.
json grid(int n, bool uvs, int mode, std::vector<unsigned char>& bin) {
  std::vector<float> pos, uv;
  std::vector<uint16_t> idx;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      pos.insert(pos.end(), {float(x) / n, float(y) / n, 0.1f * float(x * y) / (n * n)});
      uv.insert(uv.end(), {float(x) / n, float(y) / n});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint16_t a = uint16_t(y * (n + 1) + x), b = uint16_t(a + 1), c = uint16_t(a + n + 1), d = uint16_t(c + 1);
      idx.insert(idx.end(), {a, b, d, a, d, c});
    }
  json j;
  j["asset"] = {{"version", "2.0"}};
  const size_t posAt = bin.size();
  append(bin, pos);
  const size_t uvAt = bin.size();
  append(bin, uv);
  const size_t idxAt = bin.size();
  append(bin, idx);
  const size_t verts = pos.size() / 3;
  j["bufferViews"] = json::array({{{"buffer", 0}, {"byteOffset", posAt}, {"byteLength", pos.size() * 4}},
                                  {{"buffer", 0}, {"byteOffset", uvAt}, {"byteLength", uv.size() * 4}},
                                  {{"buffer", 0}, {"byteOffset", idxAt}, {"byteLength", idx.size() * 2}}});
  j["accessors"] = json::array(
      {{{"bufferView", 0}, {"componentType", 5126}, {"count", verts}, {"type", "VEC3"},
        {"min", {0, 0, 0}}, {"max", {1, 1, 0.1}}},
       {{"bufferView", 1}, {"componentType", 5126}, {"count", verts}, {"type", "VEC2"}},
       {{"bufferView", 2}, {"componentType", 5123}, {"count", idx.size()}, {"type", "SCALAR"}}});
  json attributes = {{"POSITION", 0}};
  if (uvs) attributes["TEXCOORD_0"] = 1;
  json prim = {{"attributes", attributes}, {"indices", 2}, {"mode", mode}};
  if (uvs) prim["material"] = 0;
  j["meshes"] = json::array({{{"name", "grid"}, {"primitives", json::array({prim})}}});
  j["nodes"] = json::array({{{"name", "root"}, {"children", {1}}, {"translation", {0, 0, 0}}},
                            {{"name", "grid"}, {"mesh", 0}, {"scale", {1, 1, 1}}}});
  j["scenes"] = json::array({{{"nodes", {0}}}});
  j["scene"] = 0;
  if (uvs) {
    j["materials"] = json::array({{{"name", "m"},
                                   {"pbrMetallicRoughness",
                                    {{"baseColorTexture",
                                      {{"index", 0},
                                       {"extensions", {{"KHR_texture_transform", {{"scale", {2, 2}}}}}}}}}}}});
    j["textures"] = json::array({{{"source", 0}, {"sampler", 0}}});
    j["samplers"] = json::array({{{"wrapS", 10497}, {"wrapT", 33071}}});
    // A 1x1 PNG-looking header is enough: images are passed through, never decoded.
    j["images"] = json::array({{{"uri", "data:image/png;base64," + base64({0x89, 'P', 'N', 'G', 13, 10, 26, 10})}}});
  }
  return j;
}

// The same grid as one KHR_draco_mesh_compression primitive (Draco required, its accessors
// without bufferViews), with UVs, by libdraco's sequential or edgebreaker coder, quantized or not.
json dracoGrid(int n, int method, bool quantize, std::vector<unsigned char>& bin) {
  draco::Mesh mesh;
  const int points = (n + 1) * (n + 1);
  mesh.set_num_points(uint32_t(points));
  draco::GeometryAttribute position, uv;
  position.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  uv.Init(draco::GeometryAttribute::TEX_COORD, nullptr, 2, draco::DT_FLOAT32, false, 8, 0);
  const int p = mesh.AddAttribute(position, true, uint32_t(points)), t = mesh.AddAttribute(uv, true, uint32_t(points));
  for (int y = 0, v = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x, ++v) {
      const float xyz[3] = {float(x) / n, float(y) / n, 0.1f * float(x * y) / (n * n)}, st[2] = {float(x) / n, float(y) / n};
      mesh.attribute(p)->SetAttributeValue(draco::AttributeValueIndex(v), xyz);
      mesh.attribute(t)->SetAttributeValue(draco::AttributeValueIndex(v), st);
    }
  size_t corners = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = uint32_t(y * (n + 1) + x), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      mesh.AddFace({draco::PointIndex(a), draco::PointIndex(b), draco::PointIndex(d)});
      mesh.AddFace({draco::PointIndex(a), draco::PointIndex(d), draco::PointIndex(c)});
      corners += 6;
    }
  draco::Encoder encoder;
  encoder.SetEncodingMethod(method);
  if (quantize) {
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 11);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 10);
  }
  draco::EncoderBuffer encoded;
  if (!encoder.EncodeMeshToBuffer(mesh, &encoded).ok()) std::abort();
  bin.insert(bin.end(), encoded.data(), encoded.data() + encoded.size());
  while (bin.size() % 4) bin.push_back(0);
  json j;
  j["asset"] = {{"version", "2.0"}};
  j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  j["bufferViews"] = json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", encoded.size()}}});
  j["accessors"] = json::array({{{"componentType", 5126}, {"count", points}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0.1}}},
                                {{"componentType", 5126}, {"count", points}, {"type", "VEC2"}},
                                {{"componentType", 5123}, {"count", corners}, {"type", "SCALAR"}}});
  j["meshes"] = json::array({{{"name", "grid"},
                              {"primitives",
                               json::array({{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}},
                                             {"indices", 2},
                                             {"extensions",
                                              {{"KHR_draco_mesh_compression",
                                                {{"bufferView", 0}, {"attributes", {{"POSITION", p}, {"TEXCOORD_0", t}}}}}}}}})}}});
  j["nodes"] = json::array({{{"name", "grid"}, {"mesh", 0}}});
  j["scenes"] = json::array({{{"nodes", {0}}}});
  j["scene"] = 0;
  return j;
}

void write(const std::string& path, unsigned char control, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.put(char(control));
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

std::vector<unsigned char> glb(json j, const std::vector<unsigned char>& bin) {
  j["buffers"] = json::array({{{"byteLength", bin.size()}}});
  std::string text = j.dump();
  while (text.size() % 4) text += ' ';
  std::vector<unsigned char> out;
  auto u32 = [&out](uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back((v >> (8 * k)) & 0xFF);
  };
  out.insert(out.end(), {'g', 'l', 'T', 'F'});
  u32(2);
  u32(uint32_t(12 + 8 + text.size() + 8 + bin.size()));
  u32(uint32_t(text.size()));
  u32(0x4E4F534Au);
  out.insert(out.end(), text.begin(), text.end());
  u32(uint32_t(bin.size()));
  u32(0x004E4942u);
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

std::vector<unsigned char> gltf(json j, const std::vector<unsigned char>& bin) {
  j["buffers"] = json::array(
      {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
  const std::string text = j.dump();
  return std::vector<unsigned char>(text.begin(), text.end());
}

// A (size + 1)^2 grid as Wavefront OBJ text, its cells quads or triangle pairs, with texture
// coordinates and normals when asked, and the statements a real file has (objects, comments,
// materials, relative indices, a continued line).
std::vector<unsigned char> objGrid(int size, bool uvs, bool normals, bool quads) {
  std::string t = "# fuzz seed\nmtllib seed.mtl\no grid\n";
  for (int y = 0; y <= size; ++y)
    for (int x = 0; x <= size; ++x) {
      t += "v " + std::to_string(0.1 * x) + " " + std::to_string(0.1 * y) + " 0\n";
      if (uvs) t += "vt " + std::to_string(double(x) / size) + " " + std::to_string(double(y) / size) + "\n";
    }
  if (normals) t += "vn 0 0 1\n";
  t += "usemtl seed\ns 1\n";
  auto corner = [&](int x, int y) {
    const std::string v = std::to_string(y * (size + 1) + x + 1);
    return " " + v + (uvs ? "/" + v : normals ? "/" : "") + (normals ? "/1" : "");
  };
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      if (quads)
        t += "f" + corner(x, y) + corner(x + 1, y) + corner(x + 1, y + 1) + corner(x, y + 1) + "\n";
      else
        t += "f" + corner(x, y) + corner(x + 1, y) + " \\\n" + corner(x + 1, y + 1) + "\nf" + corner(x, y) +
             corner(x + 1, y + 1) + corner(x, y + 1) + "\n";
    }
  t += "v 1 1 1\nv 2 1 1\nv 1 2 1\nf -3 -2 -1\nl 1 2\n";
  return std::vector<unsigned char>(t.begin(), t.end());
}

// The same grid as PLY (ASCII or binary little-endian), with normals and a colour.
std::vector<unsigned char> plyGrid(int size, bool ascii) {
  const int n = (size + 1) * (size + 1);
  std::string t = "ply\nformat " + std::string(ascii ? "ascii" : "binary_little_endian") + " 1.0\nelement vertex " +
                  std::to_string(n) + "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n"
                  "property float ny\nproperty float nz\nproperty uchar red\nelement face " + std::to_string(size * size) +
                  "\nproperty list uchar int vertex_indices\nend_header\n";
  auto put = [&](const void* p, size_t bytes) { t.append(static_cast<const char*>(p), bytes); };
  for (int y = 0; y <= size; ++y)
    for (int x = 0; x <= size; ++x) {
      const float v[6] = {0.1f * x, 0.1f * y, 0.0f, 0.0f, 0.0f, 1.0f};
      if (ascii) {
        for (float f : v) t += std::to_string(f) + " ";
        t += "7\n";
      } else {
        put(v, sizeof v);
        t.push_back(7);
      }
    }
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int32_t q[4] = {y * (size + 1) + x, y * (size + 1) + x + 1, (y + 1) * (size + 1) + x + 1, (y + 1) * (size + 1) + x};
      if (ascii) {
        t += "4";
        for (int32_t i : q) t += " " + std::to_string(i);
        t += "\n";
      } else {
        t.push_back(4);
        put(q, sizeof q);
      }
    }
  return std::vector<unsigned char>(t.begin(), t.end());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds DIR\n");
    return 1;
  }
  const std::string dir = argv[1];
  int n = 0;
  for (int size : {1, 3}) {
    for (bool uvs : {true, false}) {
      for (int mode : {4, 5, 6}) {
        std::vector<unsigned char> bin;
        const json j = grid(size, uvs, mode, bin);
        // Control byte: bit 0 = the fuzzed file is the scene, bit 1 = named .glb.
        const unsigned char role = uvs ? 1 : 0;
        write(dir + "/gen" + std::to_string(n++) + ".glb", role | 2, glb(j, bin));
        write(dir + "/gen" + std::to_string(n++) + ".gltf", role, gltf(j, bin));
        // The same .glb under 0x9A: the exact method's third setting (watertight, Draco output),
        // seams cut, refinement on.
        write(dir + "/gen" + std::to_string(n++) + ".glb", role | 0x9A, glb(j, bin));
        // And under 0x06: the paper's method, whose setting also searches a placement of the
        // remesh on the scene (--align): a grid lies off the sample, so the search runs in full.
        write(dir + "/gen" + std::to_string(n++) + ".glb", role | 0x06, glb(j, bin));
      }
    }
  }
  // The bundled sample's remesh mirrored (x negated), turned and moved under a new root node,
  // under 0x06: the placement search's mirrored starts lay it back (run from the source tree, as
  // fuzz/run.sh does; skipped elsewhere).
  if (std::ifstream in{"assets/sample_remesh.glb", std::ios::binary}) {
    const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto u32 = [&bytes](size_t at) {
      return at + 4 <= bytes.size() ? uint32_t(bytes[at]) | uint32_t(bytes[at + 1]) << 8 | uint32_t(bytes[at + 2]) << 16 |
                                          uint32_t(bytes[at + 3]) << 24
                                    : 0u;
    };
    const size_t jsonLength = u32(12), binAt = 20 + jsonLength + 8;
    if (bytes.size() >= binAt && binAt + u32(20 + jsonLength) <= bytes.size()) {
      json j = json::parse(bytes.begin() + 20, bytes.begin() + 20 + long(jsonLength));
      const std::vector<unsigned char> bin(bytes.begin() + long(binAt), bytes.begin() + long(binAt + u32(20 + jsonLength)));
      // x -> R_y(90 degrees) * (-x, y, z) + (0.3, 0.1, -0.2), column-major
      j["nodes"].push_back({{"name", "mirrored_root"},
                            {"matrix", {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0.3, 0.1, -0.2, 1}},
                            {"children", j["scenes"][j.value("scene", 0)]["nodes"]}});
      j["scenes"][j.value("scene", 0)]["nodes"] = json::array({j["nodes"].size() - 1});
      write(dir + "/gen" + std::to_string(n++) + "_mirrored.glb", 0x06, glb(j, bin));
    }
  }
  // OBJ: named .glb without the GLB magic is read as OBJ (fuzz_pipeline.h).
  for (bool uvs : {true, false})
    for (bool normals : {true, false})
      for (bool quads : {true, false}) write(dir + "/gen" + std::to_string(n++) + ".obj", (uvs ? 1 : 0) | 2, objGrid(3, uvs, normals, quads));
  for (bool ascii : {true, false}) write(dir + "/gen" + std::to_string(n++) + ".ply", 2, plyGrid(3, ascii));
  for (int method : {draco::MESH_SEQUENTIAL_ENCODING, draco::MESH_EDGEBREAKER_ENCODING})
    for (bool quantize : {false, true})
      for (unsigned char role : {1, 0}) {
        std::vector<unsigned char> bin;
        const json j = dracoGrid(3, method, quantize, bin);
        write(dir + "/gen" + std::to_string(n++) + ".draco.glb", role | 2, glb(j, bin));
      }
  std::printf("%d seeds written to %s\n", n, dir.c_str());
  return 0;
}
