// Tests for src/gltf_read.cpp: the accessor reader on hand-made tinygltf models, the loader on
// glTF / GLB documents built in memory, and the real files shipped with the project and Debian.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <doctest/doctest.h>
#include <stb/stb_image_write.h>
#include <nlohmann/json.hpp>

#include "accessor.h"
#include "document.h"
#include "uvpreserve/gltf.h"
#include "uvpreserve/quality.h"

namespace fs = std::filesystem;
using nlohmann::json;
using uvp::ErrorKind;
using uvp::LoadedScene;
using uvp::LoadOptions;
using uvp::Status;

namespace {

// ---- building documents -------------------------------------------------------------------------

std::string base64(const std::vector<unsigned char>& in) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(in[i]) << 16 | uint32_t(in[i + 1]) << 8 | in[i + 2];
    for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(in[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = uint32_t(in[i]) << 16 | uint32_t(in[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

template <typename T>
std::vector<unsigned char> bytesOf(const std::vector<T>& values) {
  std::vector<unsigned char> out(values.size() * sizeof(T));
  if (!out.empty()) std::memcpy(out.data(), values.data(), out.size());
  return out;
}

// A glTF document under construction: JSON plus one binary buffer.
struct Builder {
  json doc = {{"asset", {{"version", "2.0"}}}};
  std::vector<unsigned char> bin;

  int push(const char* key, json item) {
    doc[key].push_back(std::move(item));
    return int(doc[key].size()) - 1;
  }
  int view(const std::vector<unsigned char>& bytes, size_t stride = 0) {
    while (bin.size() % 4) bin.push_back(0);
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes.size()}};
    if (stride) v["byteStride"] = stride;
    bin.insert(bin.end(), bytes.begin(), bytes.end());
    return push("bufferViews", v);
  }
  int accessor(int view, int componentType, size_t count, const char* type, size_t offset = 0,
               bool normalized = false) {
    json a = {{"componentType", componentType}, {"count", count}, {"type", type}};
    if (view >= 0) a["bufferView"] = view;
    if (offset) a["byteOffset"] = offset;
    if (normalized) a["normalized"] = true;
    return push("accessors", a);
  }
  int floats(const std::vector<float>& values, const char* type, int per) {
    return accessor(view(bytesOf(values)), 5126, values.size() / size_t(per), type);
  }
  int positions(const std::vector<float>& xyz) { return floats(xyz, "VEC3", 3); }
  int indices(const std::vector<uint32_t>& idx) {
    return accessor(view(bytesOf(idx)), 5125, idx.size(), "SCALAR");
  }
  int mesh(json primitive, const std::string& name = "") {
    json m = {{"primitives", json::array({primitive})}};
    if (!name.empty()) m["name"] = name;
    return push("meshes", m);
  }
  int node(json n) { return push("nodes", std::move(n)); }
  void scene(const std::vector<int>& nodes) { push("scenes", {{"nodes", nodes}}); }

  json finalDoc(bool embedded) const {
    json d = doc;
    if (!bin.empty()) {
      json b = {{"byteLength", bin.size()}};
      if (embedded) b["uri"] = "data:application/octet-stream;base64," + base64(bin);
      d["buffers"] = json::array({b});
    }
    return d;
  }
  std::string gltf() const { return finalDoc(true).dump(); }
  std::vector<unsigned char> glb() const { return makeGlb(finalDoc(false).dump(), bin); }

  static std::vector<unsigned char> makeGlb(std::string text, std::vector<unsigned char> data) {
    while (text.size() % 4) text += ' ';
    while (data.size() % 4) data.push_back(0);
    // (The magic as the vector's first elements: GCC 12 took an insert into the empty vector
    // for an overflow, -Wstringop-overflow.)
    std::vector<unsigned char> out = {'g', 'l', 'T', 'F'};
    auto u32 = [&out](uint32_t v) {
      for (int k = 0; k < 4; ++k) out.push_back((v >> (8 * k)) & 0xFF);
    };
    const uint32_t total =
        12 + 8 + uint32_t(text.size()) + (data.empty() ? 0 : 8 + uint32_t(data.size()));
    u32(2);
    u32(total);
    u32(uint32_t(text.size()));
    u32(0x4E4F534A);
    out.insert(out.end(), text.begin(), text.end());
    if (!data.empty()) {
      u32(uint32_t(data.size()));
      u32(0x004E4942);
      out.insert(out.end(), data.begin(), data.end());
    }
    return out;
  }
};

// One triangle in the z = 0 plane, counter-clockwise seen from +z, as mesh 0 of node 0.
Builder triangle(json nodeExtra = json::object()) {
  Builder b;
  const int pos = b.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int idx = b.indices({0, 1, 2});
  b.mesh({{"attributes", {{"POSITION", pos}}}, {"indices", idx}}, "Tri");
  json n = {{"mesh", 0}, {"name", "Body"}};
  n.update(nodeExtra);
  b.node(n);
  b.scene({0});
  return b;
}

Status loadText(const std::string& text, LoadedScene& out, const LoadOptions& options = {},
                const std::string& baseDir = "", const std::string& name = "test.gltf") {
  return uvp::loadSceneFromMemory(reinterpret_cast<const unsigned char*>(text.data()), text.size(),
                                  baseDir, name, options, out);
}

Status loadBytes(const std::vector<unsigned char>& bytes, LoadedScene& out,
                 const std::string& name = "test.glb") {
  return uvp::loadSceneFromMemory(bytes.data(), bytes.size(), "", name, {}, out);
}

// The error contract: one line, starting with the file's name.
void checkCleanError(const Status& s, const std::string& name) {
  CHECK_FALSE(s.ok());
  CHECK(s.message.rfind(name + ": ", 0) == 0);
  CHECK(s.message.find('\n') == std::string::npos);
}

Status expectInvalid(const std::string& text, const std::string& needle) {
  LoadedScene scene;
  Status s = loadText(text, scene);
  CHECK(s.kind == ErrorKind::InvalidInput);
  checkCleanError(s, "test.gltf");
  INFO(s.message);
  CHECK(s.message.find(needle) != std::string::npos);
  return s;
}

std::vector<unsigned char> pngBytes(int w, int h) {
  std::vector<unsigned char> pixels(size_t(w) * size_t(h) * 3, 128), out;
  stbi_write_png_to_func(
      [](void* ctx, void* data, int size) {
        auto* v = static_cast<std::vector<unsigned char>*>(ctx);
        v->insert(v->end(), static_cast<unsigned char*>(data),
                  static_cast<unsigned char*>(data) + size);
      },
      &out, w, h, 3, pixels.data(), w * 3);
  return out;
}

std::vector<unsigned char> ktx2Header(uint32_t w, uint32_t h) {
  std::vector<unsigned char> out = {0xAB, 'K',  'T',  'X',  ' ',  '2',
                                    '0',  0xBB, '\r', '\n', 0x1A, '\n'};
  for (uint32_t v : {0u, 1u, w, h, 0u, 0u, 1u, 1u})
    for (int k = 0; k < 4; ++k) out.push_back((v >> (8 * k)) & 0xFF);
  return out;
}

// A fresh folder under the system temp dir, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    static int serial = 0;
    path = fs::temp_directory_path() /
           ("uvp-read-test-" + std::to_string(::getpid()) + "-" + std::to_string(serial++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    fs::create_directories((path / name).parent_path());
    std::ofstream(path / name, std::ios::binary) << text;
    return (path / name).string();
  }
  std::string write(const std::string& name, const std::vector<unsigned char>& bytes) const {
    return write(name, std::string(bytes.begin(), bytes.end()));
  }
};

// The same triangle as a .gltf whose buffer lives at `uri`.
std::string triangleWithBufferUri(const std::string& uri, size_t byteLength) {
  json d = triangle().finalDoc(false);
  d["buffers"][0]["uri"] = uri;
  d["buffers"][0]["byteLength"] = byteLength;
  return d.dump();
}

// ---- accessor reader fixtures -------------------------------------------------------------------

tinygltf::Model modelWithBytes(const std::vector<unsigned char>& bytes, size_t stride = 0) {
  tinygltf::Model m;
  tinygltf::Buffer buffer;
  buffer.data = bytes;
  m.buffers.push_back(buffer);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = 0;
  view.byteLength = bytes.size();
  view.byteStride = stride;
  m.bufferViews.push_back(view);
  return m;
}

int addAccessor(tinygltf::Model& m, int view, int componentType, size_t count, int type,
                size_t offset = 0, bool normalized = false) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = componentType;
  a.count = count;
  a.type = type;
  a.byteOffset = offset;
  a.normalized = normalized;
  m.accessors.push_back(a);
  return int(m.accessors.size()) - 1;
}

int addView(tinygltf::Model& m, size_t offset, size_t length, size_t stride = 0) {
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = length;
  view.byteStride = stride;
  m.bufferViews.push_back(view);
  return int(m.bufferViews.size()) - 1;
}

std::vector<float> readFloats(const tinygltf::Model& m, int accessor, int type) {
  std::vector<float> out;
  std::string error;
  const bool ok = uvp::readAccessor(m, accessor, type, out, error);
  INFO(error);
  CHECK(ok);
  return out;
}

std::string readError(const tinygltf::Model& m, int accessor, int type, bool asIndices = false) {
  std::string error;
  bool ok;
  if (asIndices) {
    std::vector<uint32_t> out;
    ok = uvp::readAccessor(m, accessor, type, out, error);
  } else {
    std::vector<float> out;
    ok = uvp::readAccessor(m, accessor, type, out, error);
  }
  CHECK_FALSE(ok);
  return error;
}

}  // namespace

// ================================================================================================
// The accessor reader

TEST_CASE("accessor: tightly packed and strided floats") {
  const std::vector<float> xyz = {1, 2, 3, 4, 5, 6};
  tinygltf::Model m = modelWithBytes(bytesOf(xyz));
  const int a = addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_VEC3);
  CHECK(readFloats(m, a, TINYGLTF_TYPE_VEC3) == xyz);

  // Interleaved position + 1 padding float: stride 16, second attribute at offset 12.
  const std::vector<float> interleaved = {1, 2, 3, 9, 4, 5, 6, 8};
  tinygltf::Model s = modelWithBytes(bytesOf(interleaved), 16);
  CHECK(readFloats(s, addAccessor(s, 0, 5126, 2, TINYGLTF_TYPE_VEC3), TINYGLTF_TYPE_VEC3) == xyz);
  CHECK(readFloats(s, addAccessor(s, 0, 5126, 2, TINYGLTF_TYPE_SCALAR, 12), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{9, 8});
}

TEST_CASE("accessor: normalized integers follow the glTF formulas") {
  SUBCASE("signed byte") {
    tinygltf::Model m = modelWithBytes(bytesOf(std::vector<int8_t>{-128, -127, 0, 127}));
    const auto v = readFloats(m, addAccessor(m, 0, 5120, 4, TINYGLTF_TYPE_SCALAR, 0, true),
                              TINYGLTF_TYPE_SCALAR);
    CHECK(v == std::vector<float>{-1.0f, -1.0f, 0.0f, 1.0f});
  }
  SUBCASE("unsigned byte") {
    tinygltf::Model m = modelWithBytes({0, 51, 255, 0});
    const auto v = readFloats(m, addAccessor(m, 0, 5121, 3, TINYGLTF_TYPE_SCALAR, 0, true),
                              TINYGLTF_TYPE_SCALAR);
    CHECK(v[0] == 0.0f);
    CHECK(v[1] == doctest::Approx(0.2));
    CHECK(v[2] == 1.0f);
  }
  SUBCASE("signed short") {
    tinygltf::Model m = modelWithBytes(bytesOf(std::vector<int16_t>{-32768, -32767, 16384, 32767}));
    const auto v =
        readFloats(m, addAccessor(m, 0, 5122, 2, TINYGLTF_TYPE_VEC2, 0, true), TINYGLTF_TYPE_VEC2);
    CHECK(v[0] == -1.0f);
    CHECK(v[1] == -1.0f);
    CHECK(v[2] == doctest::Approx(16384.0 / 32767.0));
    CHECK(v[3] == 1.0f);
  }
  SUBCASE("unsigned short") {
    tinygltf::Model m = modelWithBytes(bytesOf(std::vector<uint16_t>{0, 65535, 13107, 0}));
    const auto v = readFloats(m, addAccessor(m, 0, 5123, 3, TINYGLTF_TYPE_SCALAR, 0, true),
                              TINYGLTF_TYPE_SCALAR);
    CHECK(v[0] == 0.0f);
    CHECK(v[1] == 1.0f);
    CHECK(v[2] == doctest::Approx(0.2));
  }
}

TEST_CASE("accessor: unnormalized integers are converted unchanged") {
  tinygltf::Model m = modelWithBytes(bytesOf(std::vector<int8_t>{-5, 7, 0, 0}));
  CHECK(readFloats(m, addAccessor(m, 0, 5120, 1, TINYGLTF_TYPE_VEC2), TINYGLTF_TYPE_VEC2) ==
        std::vector<float>{-5, 7});
  tinygltf::Model s = modelWithBytes(bytesOf(std::vector<uint16_t>{1000, 2}));
  CHECK(readFloats(s, addAccessor(s, 0, 5123, 2, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{1000, 2});
  tinygltf::Model t = modelWithBytes(bytesOf(std::vector<int16_t>{-300}));
  CHECK(readFloats(t, addAccessor(t, 0, 5122, 1, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{-300});
  tinygltf::Model u = modelWithBytes(bytesOf(std::vector<uint32_t>{70000}));
  CHECK(readFloats(u, addAccessor(u, 0, 5125, 1, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{70000});
}

TEST_CASE("accessor: indices as uint32 from u8, u16 and u32") {
  std::string error;
  std::vector<uint32_t> out;
  tinygltf::Model m8 = modelWithBytes({0, 1, 2, 200});
  CHECK(uvp::readAccessor(m8, addAccessor(m8, 0, 5121, 4, TINYGLTF_TYPE_SCALAR),
                          TINYGLTF_TYPE_SCALAR, out, error));
  CHECK(out == std::vector<uint32_t>{0, 1, 2, 200});
  tinygltf::Model m16 = modelWithBytes(bytesOf(std::vector<uint16_t>{3, 65535}));
  CHECK(uvp::readAccessor(m16, addAccessor(m16, 0, 5123, 2, TINYGLTF_TYPE_SCALAR),
                          TINYGLTF_TYPE_SCALAR, out, error));
  CHECK(out == std::vector<uint32_t>{3, 65535});
  tinygltf::Model m32 = modelWithBytes(bytesOf(std::vector<uint32_t>{7, 4000000000u}));
  CHECK(uvp::readAccessor(m32, addAccessor(m32, 0, 5125, 2, TINYGLTF_TYPE_SCALAR),
                          TINYGLTF_TYPE_SCALAR, out, error));
  CHECK(out == std::vector<uint32_t>{7, 4000000000u});
  // Strided indices are unusual but legal for the reader.
  tinygltf::Model st = modelWithBytes(bytesOf(std::vector<uint16_t>{5, 0, 6, 0}), 4);
  CHECK(uvp::readAccessor(st, addAccessor(st, 0, 5123, 2, TINYGLTF_TYPE_SCALAR),
                          TINYGLTF_TYPE_SCALAR, out, error));
  CHECK(out == std::vector<uint32_t>{5, 6});
}

TEST_CASE("accessor: component types that cannot be read as asked are refused") {
  tinygltf::Model m = modelWithBytes(std::vector<unsigned char>(16, 0));
  CHECK(readError(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR, true)
            .find("not an unsigned integer") != std::string::npos);
  CHECK(readError(m, addAccessor(m, 0, 5122, 2, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR, true)
            .find("not an unsigned integer") != std::string::npos);
  CHECK(readError(m, addAccessor(m, 0, 5121, 2, TINYGLTF_TYPE_SCALAR, 0, true),
                  TINYGLTF_TYPE_SCALAR, true)
            .find("normalized") != std::string::npos);
  CHECK(
      readError(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_SCALAR, 0, true), TINYGLTF_TYPE_SCALAR)
          .find("normalized") != std::string::npos);
  CHECK(readError(m, addAccessor(m, 0, 5124, 2, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR)
            .find("componentType 5124") != std::string::npos);
  CHECK(readError(m, addAccessor(m, 0, 5126, 1, TINYGLTF_TYPE_VEC2), TINYGLTF_TYPE_VEC3)
            .find("type is VEC2, expected VEC3") != std::string::npos);
  CHECK(readError(m, 99, TINYGLTF_TYPE_VEC3) == "accessor 99 does not exist");
  CHECK(readError(m, -1, TINYGLTF_TYPE_VEC3) == "accessor -1 does not exist");
}

TEST_CASE("accessor: matrix columns of small components are padded to 4 bytes") {
  // MAT2 of bytes: column 0 = (1, 2), two padding bytes, column 1 = (3, 4), two padding bytes.
  tinygltf::Model m = modelWithBytes({1, 2, 99, 99, 3, 4, 99, 99});
  CHECK(readFloats(m, addAccessor(m, 0, 5121, 1, TINYGLTF_TYPE_MAT2), TINYGLTF_TYPE_MAT2) ==
        std::vector<float>{1, 2, 3, 4});
  // MAT3 of shorts: 3 columns of 6 bytes + 2 padding.
  std::vector<uint16_t> shorts = {1, 2, 3, 0, 4, 5, 6, 0, 7, 8, 9, 0};
  tinygltf::Model s = modelWithBytes(bytesOf(shorts));
  CHECK(readFloats(s, addAccessor(s, 0, 5123, 1, TINYGLTF_TYPE_MAT3), TINYGLTF_TYPE_MAT3) ==
        std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9});
}

TEST_CASE("accessor: sparse substitution on data and on zeros") {
  // Base: 4 scalars 10, 11, 12, 13. Sparse: indices (u16) 1, 3 -> values 21, 23.
  std::vector<unsigned char> bytes = bytesOf(std::vector<float>{10, 11, 12, 13});
  const auto idx = bytesOf(std::vector<uint16_t>{1, 3});
  const auto val = bytesOf(std::vector<float>{21, 23});
  bytes.insert(bytes.end(), idx.begin(), idx.end());
  bytes.insert(bytes.end(), val.begin(), val.end());
  tinygltf::Model m = modelWithBytes(bytes);
  m.bufferViews[0].byteLength = 16;
  const int idxView = addView(m, 16, 4);
  const int valView = addView(m, 20, 8);
  auto makeSparse = [&](int bufferView, size_t count) {
    const int a = addAccessor(m, bufferView, 5126, count, TINYGLTF_TYPE_SCALAR);
    auto& s = m.accessors[size_t(a)].sparse;
    s.isSparse = true;
    s.count = 2;
    s.indices.bufferView = idxView;
    s.indices.byteOffset = 0;
    s.indices.componentType = 5123;
    s.values.bufferView = valView;
    s.values.byteOffset = 0;
    return a;
  };
  CHECK(readFloats(m, makeSparse(0, 4), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{10, 21, 12, 23});
  CHECK(readFloats(m, makeSparse(-1, 5), TINYGLTF_TYPE_SCALAR) ==
        std::vector<float>{0, 21, 0, 23, 0});

  SUBCASE("sparse index out of range") {
    CHECK(readError(m, makeSparse(-1, 3), TINYGLTF_TYPE_SCALAR)
              .find("sparse index 3 is out of range") != std::string::npos);
  }
  SUBCASE("sparse views out of bounds") {
    int a = makeSparse(0, 4);
    m.accessors[size_t(a)].sparse.values.byteOffset = 4;
    CHECK(readError(m, a, TINYGLTF_TYPE_SCALAR).find("sparse values exceed") != std::string::npos);
    a = makeSparse(0, 4);
    m.accessors[size_t(a)].sparse.indices.componentType = 5125;  // 2 x 4 bytes > 4-byte view
    CHECK(readError(m, a, TINYGLTF_TYPE_SCALAR).find("sparse indices exceed") != std::string::npos);
    a = makeSparse(0, 4);
    m.accessors[size_t(a)].sparse.indices.bufferView = 42;
    CHECK(readError(m, a, TINYGLTF_TYPE_SCALAR).find("bufferView 42 does not exist") !=
          std::string::npos);
    a = makeSparse(0, 4);
    m.accessors[size_t(a)].sparse.count = 5;
    CHECK(readError(m, a, TINYGLTF_TYPE_SCALAR).find("sparse count") != std::string::npos);
  }
}

TEST_CASE("accessor: every range is bounds-checked") {
  tinygltf::Model m = modelWithBytes(std::vector<unsigned char>(24, 0));
  // 24 bytes hold 2 VEC3 floats; a third does not fit.
  CHECK(readFloats(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_VEC3), TINYGLTF_TYPE_VEC3).size() ==
        6);
  std::string e = readError(m, addAccessor(m, 0, 5126, 3, TINYGLTF_TYPE_VEC3), TINYGLTF_TYPE_VEC3);
  CHECK(e.rfind("accessor 1: ", 0) == 0);
  CHECK(e.find("exceed bufferView 0") != std::string::npos);
  // Offset pushes the last element past the end.
  CHECK_FALSE(
      readError(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_VEC3, 4), TINYGLTF_TYPE_VEC3).empty());
  // A count whose span overflows 64 bits.
  CHECK_FALSE(
      readError(m, addAccessor(m, 0, 5126, size_t(1) << 62, TINYGLTF_TYPE_VEC3), TINYGLTF_TYPE_VEC3)
          .empty());
  // Stride: the last element starts at (count - 1) * stride.
  m.bufferViews[0].byteStride = 16;
  CHECK(readFloats(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR)
            .size() == 2);
  CHECK_FALSE(
      readError(m, addAccessor(m, 0, 5126, 2, TINYGLTF_TYPE_VEC3, 12), TINYGLTF_TYPE_VEC3).empty());
  m.bufferViews[0].byteStride = 8;  // smaller than a VEC3 of floats
  CHECK(readError(m, addAccessor(m, 0, 5126, 1, TINYGLTF_TYPE_VEC3), TINYGLTF_TYPE_VEC3)
            .find("byteStride 8") != std::string::npos);
  m.bufferViews[0].byteStride = 0;
  // A bufferView reaching past its buffer.
  const int longView = addView(m, 8, 24);
  CHECK(readError(m, addAccessor(m, longView, 5126, 1, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR)
            .find("exceeds buffer 0") != std::string::npos);
  const int badBuffer = addView(m, 0, 4);
  m.bufferViews[size_t(badBuffer)].buffer = 3;
  CHECK(readError(m, addAccessor(m, badBuffer, 5126, 1, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR)
            .find("missing buffer 3") != std::string::npos);
  CHECK(readError(m, addAccessor(m, 17, 5126, 1, TINYGLTF_TYPE_SCALAR), TINYGLTF_TYPE_SCALAR)
            .find("bufferView 17 does not exist") != std::string::npos);
  // Without a bufferView nothing backs the count: absurd counts are refused before allocating.
  CHECK(readError(m, addAccessor(m, -1, 5126, size_t(1) << 40, TINYGLTF_TYPE_VEC3),
                  TINYGLTF_TYPE_VEC3)
            .find("implausibly large") != std::string::npos);
  CHECK(readFloats(m, addAccessor(m, -1, 5126, 3, TINYGLTF_TYPE_VEC2), TINYGLTF_TYPE_VEC2) ==
        std::vector<float>(6, 0.0f));
}

// ================================================================================================
// Loading documents

TEST_CASE("gltf read: MeshPrimitive::label") {
  uvp::MeshPrimitive p;
  p.nodeName = "Body";
  p.meshName = "Mesh_0";
  p.node = 3;
  p.mesh = 0;
  p.primitive = 1;
  CHECK(p.label() == "node 'Body' mesh 'Mesh_0' primitive 1");
  p.nodeName.clear();
  p.meshName.clear();
  CHECK(p.label() == "node 3 mesh 0 primitive 1");
  p.node = -1;
  CHECK(p.label() == "mesh 0 primitive 1");
}

TEST_CASE("gltf read: a triangle from .gltf text and from GLB bytes") {
  const Builder b = triangle();
  for (bool glb : {false, true}) {
    CAPTURE(glb);
    LoadedScene scene;
    const Status s = glb ? loadBytes(b.glb(), scene) : loadText(b.gltf(), scene);
    INFO(s.message);
    REQUIRE(s.ok());
    CHECK(scene.path == (glb ? "test.glb" : "test.gltf"));
    REQUIRE(scene.primitives.size() == 1);
    const uvp::MeshPrimitive& p = scene.primitives[0];
    CHECK(p.label() == "node 'Body' mesh 'Tri' primitive 0");
    CHECK(p.node == 0);
    CHECK(p.mesh == 0);
    CHECK(p.primitive == 0);
    CHECK(p.material == -1);
    CHECK(p.positions == std::vector<glm::vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
    CHECK(p.indices == std::vector<uint32_t>{0, 1, 2});
    CHECK(p.normals.empty());
    CHECK(p.uvs.empty());
    CHECK_FALSE(p.windingFlipped);
    CHECK(p.worldFromLocal == glm::dmat4(1.0));
    CHECK(scene.warnings.empty());
    CHECK(scene.filesRead.empty());  // from memory, nothing external
    REQUIRE(scene.document);
    CHECK(scene.document->model.meshes.size() == 1);
    CHECK(scene.document->path.empty());
    // The geometry is decoded: the buffers' bytes (a second copy of the file) are freed.
    REQUIRE(scene.document->model.buffers.size() == 1);
    CHECK(scene.document->model.buffers[0].data.empty());
  }
}

TEST_CASE("gltf read: attributes: normals, uvs (float and normalized), non-indexed") {
  Builder b;
  const int pos = b.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int nrm = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  const int uv = b.accessor(b.view(bytesOf(std::vector<uint16_t>{0, 0, 65535, 0, 0, 65535})), 5123,
                            3, "VEC2", 0, true);
  b.mesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}}});
  b.node({{"mesh", 0}});
  b.scene({0});
  LoadedScene scene;
  REQUIRE(loadText(b.gltf(), scene).ok());
  REQUIRE(scene.primitives.size() == 1);
  const auto& p = scene.primitives[0];
  CHECK(p.indices == std::vector<uint32_t>{0, 1, 2});
  CHECK(p.uvs == std::vector<glm::vec2>{{0, 0}, {1, 0}, {0, 1}});
  CHECK(p.normals == std::vector<glm::vec3>(3, glm::vec3(0, 0, 1)));
  CHECK(p.label() == "node 0 mesh 0 primitive 0");
}

TEST_CASE("gltf read: further UV sets, TEXCOORD_1 on, as far as they run without a gap, and COLOR_0") {
  Builder b;
  const int pos = b.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int uv0 = b.floats({0, 0, 1, 0, 0, 1}, "VEC2", 2);
  const int uv1 = b.accessor(b.view(bytesOf(std::vector<uint16_t>{0, 65535, 65535, 65535, 0, 0})), 5123, 3, "VEC2", 0, true);
  const int uv2 = b.floats({0.5f, 0.5f, 0.25f, 0.75f, 2, 3}, "VEC2", 2);
  const int uv4 = b.floats({9, 9, 9, 9, 9, 9}, "VEC2", 2);
  b.mesh({{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv0}, {"TEXCOORD_1", uv1}, {"TEXCOORD_2", uv2}, {"TEXCOORD_4", uv4}}}});
  b.node({{"mesh", 0}});
  b.scene({0});
  LoadedScene scene;
  REQUIRE(loadText(b.gltf(), scene).ok());
  REQUIRE(scene.primitives.size() == 1);
  const auto& p = scene.primitives[0];
  REQUIRE(p.uvSets.size() == 2);  // TEXCOORD_4 comes after a gap: not a set glTF has
  CHECK(p.uvSets[0] == std::vector<glm::vec2>{{0, 1}, {1, 1}, {0, 0}});
  CHECK(p.uvSets[1] == std::vector<glm::vec2>{{0.5f, 0.5f}, {0.25f, 0.75f}, {2, 3}});
  SUBCASE("COLOR_0 as RGB (normalized u8): alpha 1") {
    b.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] =
        b.accessor(b.view(bytesOf(std::vector<uint8_t>{255, 0, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0})), 5121, 3, "VEC3", 0, true);
    LoadedScene colored;
    REQUIRE(loadText(b.gltf(), colored).ok());
    CHECK(colored.primitives[0].colors == std::vector<glm::vec4>{{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}});
    CHECK(!colored.primitives[0].colorAlpha);
  }
  SUBCASE("COLOR_0 as RGBA floats") {
    b.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] =
        b.floats({0.5f, 0.5f, 0.5f, 0.25f, 1, 1, 1, 1, 0, 0, 0, 0}, "VEC4", 4);
    LoadedScene colored;
    REQUIRE(loadText(b.gltf(), colored).ok());
    CHECK(colored.primitives[0].colors == std::vector<glm::vec4>{{0.5f, 0.5f, 0.5f, 0.25f}, {1, 1, 1, 1}, {0, 0, 0, 0}});
    CHECK(colored.primitives[0].colorAlpha);
  }
  SUBCASE("COLOR_0 of another type is invalid") {
    b.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = uv0;
    expectInvalid(b.gltf(), "COLOR_0: accessor");
  }
  SUBCASE("a count that disagrees names the set") {
    b.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_2"] = b.floats({0, 0, 1, 0}, "VEC2", 2);
    expectInvalid(b.gltf(), "TEXCOORD_2 has 2 elements, POSITION 3");
  }
  SUBCASE("a value that is not finite names the set and the vertex") {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    b.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = b.floats({0, 0, 1, 0, nan, 1}, "VEC2", 2);
    expectInvalid(b.gltf(), "TEXCOORD_1 of vertex 2 is not finite");
  }
}

TEST_CASE("gltf read: strips, fans and unsupported modes") {
  // Five vertices on a zig-zag in the z = 0 plane: every strip triangle must face +z.
  const std::vector<float> zigzag = {0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0};
  auto build = [&](int mode, bool indexed) {
    Builder b;
    json prim = {{"attributes", {{"POSITION", b.positions(zigzag)}}}, {"mode", mode}};
    if (indexed) prim["indices"] = b.indices({0, 1, 2, 3, 4});
    b.mesh(prim);
    b.node({{"mesh", 0}});
    b.scene({0});
    return b.gltf();
  };
  // The zig-zag's first triangle (0,0)-(0,1)-(1,0) is clockwise seen from +z: a correct strip
  // keeps every later triangle clockwise too.
  auto allClockwise = [](const uvp::MeshPrimitive& p) {
    for (size_t t = 0; t < p.triangleCount(); ++t) {
      const glm::vec3 a = p.positions[p.indices[3 * t]], b = p.positions[p.indices[3 * t + 1]],
                      c = p.positions[p.indices[3 * t + 2]];
      if (glm::cross(b - a, c - a).z >= 0) return false;
    }
    return true;
  };
  SUBCASE("strip, indexed and not") {
    for (bool indexed : {true, false}) {
      LoadedScene scene;
      REQUIRE(loadText(build(5, indexed), scene).ok());
      REQUIRE(scene.primitives.size() == 1);
      const auto& p = scene.primitives[0];
      CHECK(p.indices == std::vector<uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4});
      CHECK(allClockwise(p));
    }
  }
  SUBCASE("fan") {
    LoadedScene scene;
    REQUIRE(loadText(build(6, true), scene).ok());
    REQUIRE(scene.primitives.size() == 1);
    CHECK(scene.primitives[0].indices == std::vector<uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0});
  }
  SUBCASE("points and lines are skipped with a warning") {
    for (int mode : {0, 1, 2, 3}) {
      LoadedScene scene;
      REQUIRE(loadText(build(mode, true), scene).ok());
      CHECK(scene.primitives.empty());
      REQUIRE(scene.warnings.size() == 1);
      CHECK(scene.warnings[0].rfind("test.gltf: mesh 0 primitive 0: mode is ", 0) == 0);
    }
  }
}

TEST_CASE("gltf read: primitive problems") {
  SUBCASE("index out of range") {
    Builder b;
    b.mesh({{"attributes", {{"POSITION", b.positions({0, 0, 0, 1, 0, 0, 0, 1, 0})}}},
            {"indices", b.indices({0, 1, 5})}});
    b.node({{"mesh", 0}});
    b.scene({0});
    expectInvalid(b.gltf(), "index 5 at position 2 is out of range");
  }
  SUBCASE("non-finite position") {
    Builder b;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    b.mesh({{"attributes", {{"POSITION", b.positions({0, 0, 0, 1, nan, 0, 0, 1, 0})}}}}, "Broken");
    b.node({{"mesh", 0}});
    b.scene({0});
    expectInvalid(b.gltf(), "mesh 'Broken' primitive 0: POSITION of vertex 1 is not finite");
  }
  SUBCASE("attribute accessor out of bounds names the accessor") {
    Builder b = triangle();
    b.doc["accessors"][0]["count"] = 4;
    expectInvalid(b.gltf(), "POSITION: accessor 0: offset 0 + 4 elements");
  }
  SUBCASE("attribute counts disagree") {
    Builder b = triangle();
    const int uv = b.floats({0, 0, 1, 0}, "VEC2", 2);
    b.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = uv;
    expectInvalid(b.gltf(), "TEXCOORD_0 has 2 elements, POSITION 3");
  }
  SUBCASE("no POSITION: warning and skipped") {
    Builder b = triangle();
    const int other = b.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    b.doc["meshes"][0]["primitives"][0]["attributes"] = {{"NORMAL", other}};
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    CHECK(scene.primitives.empty());
    REQUIRE(scene.warnings.size() == 1);
    CHECK(scene.warnings[0] == "test.gltf: mesh 'Tri' primitive 0: no POSITION attribute; skipped");
  }
  SUBCASE("degenerate triangles are kept") {
    Builder b;
    b.mesh({{"attributes", {{"POSITION", b.positions({0, 0, 0, 1, 0, 0, 0, 1, 0})}}},
            {"indices", b.indices({0, 1, 2, 1, 1, 1})}});
    b.node({{"mesh", 0}});
    b.scene({0});
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    CHECK(scene.primitives[0].triangleCount() == 2);
  }
}

TEST_CASE("gltf read: world transforms") {
  SUBCASE("nested translation and scale") {
    Builder b = triangle({{"scale", {2, 2, 2}}});
    b.doc["nodes"].push_back({{"children", {0}}, {"translation", {1, 0, 0}}});
    b.doc["scenes"][0]["nodes"] = {1};
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    REQUIRE(scene.primitives.size() == 1);
    CHECK(scene.primitives[0].positions == std::vector<glm::vec3>{{1, 0, 0}, {3, 0, 0}, {1, 2, 0}});
    CHECK(scene.primitives[0].worldFromLocal[3][0] == 1.0);
  }
  SUBCASE("rotation quaternion (x, y, z, w): 90 degrees about z") {
    const double h = std::sqrt(0.5);
    LoadedScene scene;
    REQUIRE(loadText(triangle({{"rotation", {0, 0, h, h}}}).gltf(), scene).ok());
    const auto& p = scene.primitives[0].positions;
    CHECK(p[1].x == doctest::Approx(0.0).epsilon(1e-6));
    CHECK(p[1].y == doctest::Approx(1.0));
    CHECK(p[2].x == doctest::Approx(-1.0));
  }
  SUBCASE("matrix") {
    LoadedScene scene;
    REQUIRE(
        loadText(triangle({{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 6, 7, 1}}}).gltf(),
                 scene)
            .ok());
    CHECK(scene.primitives[0].positions[1] == glm::vec3(6, 6, 7));
  }
  SUBCASE("instancing gives one primitive per node") {
    Builder b = triangle();
    b.doc["nodes"].push_back({{"mesh", 0}, {"name", "Copy"}, {"translation", {0, 0, 3}}});
    b.doc["scenes"][0]["nodes"] = {0, 1};
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    REQUIRE(scene.primitives.size() == 2);
    CHECK(scene.primitives[0].node == 0);
    CHECK(scene.primitives[1].node == 1);
    CHECK(scene.primitives[1].mesh == 0);
    CHECK(scene.primitives[1].nodeName == "Copy");
    CHECK(scene.primitives[1].positions[0] == glm::vec3(0, 0, 3));
  }
  SUBCASE("mirroring flips the winding back; normals use the inverse-transpose") {
    Builder b = triangle({{"scale", {-2, 1, 1}}});
    const int nrm = b.floats({std::sqrt(0.5f), std::sqrt(0.5f), 0, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = nrm;
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    const auto& p = scene.primitives[0];
    CHECK(p.windingFlipped);
    CHECK(p.indices == std::vector<uint32_t>{0, 2, 1});
    // World triangle (0,0,0), (-2,0,0), (0,1,0) with corners 0, 2, 1: counter-clockwise from +z.
    const glm::vec3 n = glm::cross(p.positions[p.indices[1]] - p.positions[p.indices[0]],
                                   p.positions[p.indices[2]] - p.positions[p.indices[0]]);
    CHECK(n.z > 0);
    // (1, 1, 0) under inverse-transpose diag(-1/2, 1, 1) -> (-0.5, 1, 0), normalized.
    CHECK(p.normals[0].x == doctest::Approx(-0.5 / std::sqrt(1.25)));
    CHECK(p.normals[0].y == doctest::Approx(1.0 / std::sqrt(1.25)));
    CHECK(glm::length(p.normals[0]) == doctest::Approx(1.0));
    CHECK(p.normals[1] == glm::vec3(0, 0, 1));
  }
  SUBCASE("zero normals are rebuilt from faces") {
    Builder b = triangle();
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] =
        b.floats({0, 0, 0, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    CHECK(scene.primitives[0].normals[0] == glm::vec3(0, 0, 1));
    CHECK(scene.warnings.size() == 1);
  }
  SUBCASE("a long chain of nodes does not recurse") {
    Builder b = triangle();
    const int depth = 20000;
    for (int i = 1; i <= depth; ++i)
      b.doc["nodes"].push_back({{"children", {i - 1}}, {"translation", {0, 0, 1}}});
    b.doc["scenes"][0]["nodes"] = {depth};
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    CHECK(scene.primitives[0].positions[0].z == doctest::Approx(depth));
  }
}

TEST_CASE("gltf read: scene selection") {
  Builder b = triangle();
  b.doc["nodes"].push_back({{"mesh", 0}, {"translation", {10, 0, 0}}});
  SUBCASE("default scene") {
    b.doc["scenes"].push_back({{"nodes", {1}}});
    b.doc["scene"] = 1;
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    REQUIRE(scene.primitives.size() == 1);
    CHECK(scene.primitives[0].node == 1);
  }
  SUBCASE("scene 0 when none is the default") {
    b.doc["scenes"].push_back({{"nodes", {1}}});
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    REQUIRE(scene.primitives.size() == 1);
    CHECK(scene.primitives[0].node == 0);
  }
  SUBCASE("every root node when there are no scenes") {
    b.doc.erase("scenes");
    b.doc["nodes"].push_back({{"children", {1}}});
    LoadedScene scene;
    REQUIRE(loadText(b.gltf(), scene).ok());
    REQUIRE(scene.primitives.size() == 2);
    CHECK(scene.primitives[0].node == 0);
    CHECK(scene.primitives[1].node == 1);
  }
  SUBCASE("default scene out of range") {
    b.doc["scene"] = 4;
    expectInvalid(b.gltf(), "scene 4 does not exist");
  }
}

TEST_CASE("gltf read: broken node graphs") {
  SUBCASE("cycle") {
    Builder b = triangle();
    b.doc["nodes"].push_back({{"children", {2}}});
    b.doc["nodes"].push_back({{"children", {1}}});
    expectInvalid(b.gltf(), "cycle through node 1");
  }
  SUBCASE("own child") {
    Builder b = triangle({{"children", {0}}});
    expectInvalid(b.gltf(), "node 0 is its own child");
  }
  SUBCASE("two parents") {
    Builder b = triangle();
    b.doc["nodes"].push_back({{"children", {0}}});
    b.doc["nodes"].push_back({{"children", {0}}});
    b.doc["scenes"][0]["nodes"] = {1, 2};
    expectInvalid(b.gltf(), "node 0 has two parents");
  }
  SUBCASE("scene lists a child node") {
    Builder b = triangle();
    b.doc["nodes"].push_back({{"children", {0}}});
    b.doc["scenes"][0]["nodes"] = {0};
    expectInvalid(b.gltf(), "which is a child of node 1");
  }
  SUBCASE("bad transforms") {
    expectInvalid(triangle({{"rotation", {0, 0, 0, 0}}}).gltf(),
                  "node 0: rotation is not a valid quaternion");
    expectInvalid(triangle({{"matrix", {1, 0, 0}}}).gltf(), "node 0: matrix must have 16 numbers");
    expectInvalid(
        triangle({{"scale", {1e300, 1e300, 1e300}}, {"translation", {1e300, 0, 0}}}).gltf(),
        "world-space POSITION");
  }
}

TEST_CASE("gltf read: references out of range are refused") {
  auto withBadIndex = [](const std::function<void(Builder&)>& edit) {
    Builder b = triangle();
    edit(b);
    return b.gltf();
  };
  expectInvalid(
      withBadIndex([](Builder& b) { b.doc["meshes"][0]["primitives"][0]["material"] = 5; }),
      "material 5 does not exist");
  expectInvalid(withBadIndex([](Builder& b) { b.doc["nodes"][0]["mesh"] = 3; }),
                "node 0: mesh 3 does not exist");
  expectInvalid(withBadIndex([](Builder& b) { b.doc["nodes"][0]["children"] = {9}; }),
                "child node 9 does not exist");
  expectInvalid(withBadIndex([](Builder& b) { b.doc["scenes"][0]["nodes"] = {7}; }),
                "node 7 does not exist");
  expectInvalid(
      withBadIndex([](Builder& b) {
        b.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 2}}}}}}};
      }),
      "material 0: baseColorTexture 2 does not exist");
  expectInvalid(withBadIndex([](Builder& b) {
                  b.doc["textures"] = {{{"source", 4}}};
                }),
                "texture 0: source image 4 does not exist");
  expectInvalid(withBadIndex([](Builder& b) {
                  b.doc["textures"] = {{{"sampler", 2}}};
                }),
                "texture 0: sampler 2 does not exist");
  expectInvalid(withBadIndex([](Builder& b) {
                  b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 40;
                }),
                "NORMAL accessor 40 does not exist");
}

TEST_CASE("gltf read: materials: texture size, wrap modes, KHR_texture_transform") {
  Builder b = triangle();
  const int png = b.view(pngBytes(64, 32));
  const int ktx = b.view(ktx2Header(256, 128));
  b.doc["images"] = {{{"bufferView", png}, {"mimeType", "image/png"}}, {{"bufferView", ktx}}};
  b.doc["samplers"] = {{{"wrapS", 33071}, {"wrapT", 10497}}, {{"wrapS", 10497}, {"wrapT", 33648}}};
  b.doc["textures"] = {{{"source", 0}, {"sampler", 0}},
                       {{"source", 0}},
                       {{"sampler", 1}, {"extensions", {{"KHR_texture_basisu", {{"source", 1}}}}}}};
  auto material = [](const char* name, json baseColor) {
    json m = {{"name", name}};
    if (!baseColor.is_null()) m["pbrMetallicRoughness"] = {{"baseColorTexture", baseColor}};
    return m;
  };
  const json transform = {{"offset", {0, 1}}, {"rotation", std::acos(0.0)}, {"scale", {0.5, 0.5}}};
  b.doc["materials"] = {
      material("Clamped", {{"index", 0}}),
      material("Atlas", {{"index", 1}, {"extensions", {{"KHR_texture_transform", transform}}}}),
      material("Basis", {{"index", 2}}), material("Plain", nullptr)};
  b.doc["extensionsUsed"] = {"KHR_texture_transform", "KHR_texture_basisu"};
  b.doc["extensionsRequired"] = {"KHR_texture_basisu"};
  LoadedScene scene;
  const Status s = loadBytes(b.glb(), scene);
  INFO(s.message);
  REQUIRE(s.ok());
  REQUIRE(scene.materials.size() == 4);  // one per document material, used or not

  const uvp::MaterialInfo& clamped = scene.materials[0];
  CHECK(clamped.name == "Clamped");
  CHECK(clamped.baseColorWidth == 64);
  CHECK(clamped.baseColorHeight == 32);
  CHECK_FALSE(clamped.repeatU);
  CHECK(clamped.repeatV);
  CHECK_FALSE(clamped.hasTextureTransform);

  // The spec's example: offset (0, 1), rotation 90 degrees, scale 0.5 uses the lower-left quadrant.
  const uvp::MaterialInfo& atlas = scene.materials[1];
  CHECK(atlas.repeatU);
  CHECK(atlas.repeatV);
  REQUIRE(atlas.hasTextureTransform);
  auto apply = [&](double u, double v) {
    return glm::dvec2(atlas.textureTransform * glm::dvec3(u, v, 1.0));
  };
  const glm::dvec2 corners[4] = {apply(0, 0), apply(1, 0), apply(0, 1), apply(1, 1)};
  const glm::dvec2 expected[4] = {{0, 1}, {0, 0.5}, {0.5, 1}, {0.5, 0.5}};
  for (int k = 0; k < 4; ++k) {
    CHECK(corners[k].x == doctest::Approx(expected[k].x).epsilon(1e-9));
    CHECK(corners[k].y == doctest::Approx(expected[k].y).epsilon(1e-9));
  }
  // Texels per unit of stored UV (what the transfer and the UV bits weigh): u runs along the
  // texture's height (32 texels) at half scale, v along its width (64) at half scale.
  const glm::dvec2 atlasTexels = uvp::texelsPerUV(uvp::textureSpaceOf(atlas));
  CHECK(atlasTexels.x == doctest::Approx(16).epsilon(1e-12));
  CHECK(atlasTexels.y == doctest::Approx(32).epsilon(1e-12));
  CHECK(uvp::texelsPerUV(uvp::textureSpaceOf(clamped)) == glm::dvec2(64, 32));
  CHECK(uvp::texelsPerUV(uvp::textureSpaceOf(scene.materials[3])) == glm::dvec2(2048, 2048));  // none: the default

  const uvp::MaterialInfo& basis = scene.materials[2];
  CHECK(basis.baseColorWidth == 256);  // read from the KTX2 header, never decoded
  CHECK(basis.baseColorHeight == 128);
  CHECK(basis.repeatU);
  CHECK_FALSE(basis.repeatV);  // MIRRORED_REPEAT is not REPEAT

  CHECK(scene.materials[3].baseColorWidth == 0);
  CHECK(scene.materials[3].repeatU);

  // Images keep their encoded bytes and a mime type.
  const auto& images = scene.document->model.images;
  REQUIRE(images.size() == 2);
  CHECK(images[0].image == pngBytes(64, 32));
  CHECK(images[0].as_is);
  CHECK(images[0].mimeType == "image/png");
  CHECK(images[1].image == ktx2Header(256, 128));
  CHECK(images[1].mimeType == "image/ktx2");  // guessed from the magic bytes
  // Their bytes were copied out of the buffer, which is then freed with the geometry's.
  for (const auto& buffer : scene.document->model.buffers) CHECK(buffer.data.empty());
}

TEST_CASE("gltf read: image data URIs of any media type pass through") {
  Builder b = triangle();
  const auto ktx = ktx2Header(8, 4);
  const auto png = pngBytes(3, 5);
  b.doc["images"] = {{{"uri", "data:image/ktx2;base64," + base64(ktx)}},
                     {{"uri", "data:application/octet-stream;base64," + base64(png)}}};
  b.doc["textures"] = {{{"source", 1}}};
  b.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  LoadedScene scene;
  const Status s = loadText(b.gltf(), scene);
  INFO(s.message);
  REQUIRE(s.ok());
  const auto& images = scene.document->model.images;
  CHECK(images[0].image == ktx);
  CHECK(images[0].mimeType == "image/ktx2");
  CHECK(images[0].uri.empty());
  CHECK(images[1].image == png);
  CHECK(images[1].mimeType == "image/png");
  CHECK(scene.materials[0].baseColorWidth == 3);
  CHECK(scene.materials[0].baseColorHeight == 5);
}

TEST_CASE("gltf read: required extensions") {
  {
    Builder b = triangle();
    b.doc["extensionsRequired"] = {"EXT_unknown"};
    LoadedScene scene;
    const Status s = loadText(b.gltf(), scene);
    CHECK(s.kind == ErrorKind::Unsupported);
    CHECK(s.message == "test.gltf: requires unsupported extension EXT_unknown");
  }
  Builder b = triangle();
  b.doc["extensionsRequired"] = {"KHR_texture_transform", "KHR_mesh_quantization",
                                 "KHR_materials_unlit",   "KHR_lights_punctual",
                                 "EXT_texture_webp",      "KHR_texture_basisu",
                                 "KHR_draco_mesh_compression"};
  LoadedScene scene;
  CHECK(loadText(b.gltf(), scene).ok());
}

TEST_CASE("gltf read: KHR_mesh_quantization attributes") {
  Builder b;
  const int pos =
      b.accessor(b.view(bytesOf(std::vector<int16_t>{0, 0, 0, 0, 100, 0, 0, 0, 0, 100, 0, 0}), 8),
                 5122, 3, "VEC3");
  const int nrm =
      b.accessor(b.view(bytesOf(std::vector<int8_t>{0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0}), 4),
                 5120, 3, "VEC3", 0, true);
  const int uv = b.accessor(b.view(bytesOf(std::vector<uint8_t>{0, 0, 255, 0, 0, 255})), 5121, 3,
                            "VEC2", 0, true);
  b.mesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}}});
  b.node({{"mesh", 0}, {"scale", {0.01, 0.01, 0.01}}});
  b.scene({0});
  b.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  LoadedScene scene;
  const Status s = loadBytes(b.glb(), scene);
  INFO(s.message);
  REQUIRE(s.ok());
  const auto& p = scene.primitives[0];
  CHECK(p.positions[1].x == doctest::Approx(1.0));
  CHECK(p.positions[2].y == doctest::Approx(1.0));
  CHECK(p.normals[2] == glm::vec3(0, 0, 1));
  CHECK(p.uvs[1] == glm::vec2(1, 0));
  CHECK(p.uvQuantum == 1.0f / 255.0f);  // normalized 8-bit UVs: the grid they lie on
}

TEST_CASE("gltf read: malformed containers and JSON") {
  const std::vector<unsigned char> good = triangle().glb();
  auto glbError = [](std::vector<unsigned char> bytes, const std::string& needle) {
    LoadedScene scene;
    const Status s = loadBytes(bytes, scene);
    CHECK(s.kind == ErrorKind::InvalidInput);
    checkCleanError(s, "test.glb");
    INFO(s.message);
    CHECK(s.message.find(needle) != std::string::npos);
    CHECK(scene.primitives.empty());
    CHECK(scene.path == "test.glb");
  };
  auto patched = [&](size_t at, uint32_t value) {
    std::vector<unsigned char> b = good;
    for (int k = 0; k < 4; ++k) b.at(at + size_t(k)) = (value >> (8 * k)) & 0xFF;  // (at: GCC 12's -Wstringop-overflow)
    return b;
  };
  {
    std::vector<unsigned char> bad = good;
    bad[3] = 'X';
    glbError(bad, "bad magic");
  }
  glbError(patched(4, 1), "unsupported GLB version 1");
  glbError(patched(8, uint32_t(good.size() + 4)), "GLB header declares");
  glbError(patched(12, uint32_t(good.size())), "JSON chunk length");
  glbError(patched(16, 0x12345678), "not JSON");
  const uint32_t jsonLength = good[12] | good[13] << 8 | good[14] << 16 | uint32_t(good[15]) << 24;
  glbError(patched(20 + jsonLength, 4096), "BIN chunk length");
  glbError(std::vector<unsigned char>(good.begin(), good.begin() + 10), "too short");

  expectInvalid("{\"asset\": {\"version\": \"2.0\"", "invalid JSON");
  expectInvalid("[1, 2, 3]", "not an object");
  expectInvalid("{}", "asset.version");
  expectInvalid(std::string(1000, '[') + std::string(1000, ']'), "nested too deeply");
  LoadedScene scene;
  const Status v1 = loadText("{\"asset\": {\"version\": \"1.0\"}}", scene);
  CHECK(v1.kind == ErrorKind::Unsupported);
  // tinygltf's own (multi-line) errors arrive as one line.
  Builder b = triangle();
  b.doc["accessors"][0].erase("componentType");
  b.doc["accessors"][0].erase("type");
  expectInvalid(b.gltf(), "test.gltf: ");
}

TEST_CASE("gltf read: buffer and bufferView sizes are checked before loading") {
  SUBCASE("data URI shorter than byteLength") {
    Builder b = triangle();
    json d = b.finalDoc(true);
    d["buffers"][0]["byteLength"] = 1000000000;
    expectInvalid(d.dump(), "buffer 0 declares 1000000000 bytes but its data URI holds 48");
  }
  SUBCASE("GLB BIN chunk shorter than byteLength") {
    Builder b = triangle();
    json d = b.finalDoc(false);
    d["buffers"][0]["byteLength"] = 4000000000u;
    LoadedScene scene;
    const Status s = loadBytes(Builder::makeGlb(d.dump(), b.bin), scene);
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK(s.message.find("GLB BIN chunk holds 48") != std::string::npos);
  }
  SUBCASE("bufferView past its buffer, even when only an image uses it") {
    Builder b = triangle();
    b.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 40}, {"byteLength", 4000}});
    b.doc["images"] = {{{"bufferView", 2}, {"mimeType", "image/png"}}};
    expectInvalid(b.gltf(), "bufferView 2 (offset 40, length 4000) exceeds buffer 0 (48 bytes)");
  }
  SUBCASE("image bufferView out of range") {
    Builder b = triangle();
    b.doc["images"] = {{{"bufferView", 9}, {"mimeType", "image/png"}}};
    expectInvalid(b.gltf(), "image 0 refers to a missing bufferView");
  }
  SUBCASE("malformed data URIs") {
    expectInvalid(triangleWithBufferUri("data:application/octet-stream;base64", 48), "no ','");
    expectInvalid(triangleWithBufferUri("data:application/octet-stream,abcd", 48), "not base64");
    expectInvalid(triangleWithBufferUri("data:application/octet-stream;base64,ab$d", 48),
                  "invalid base64");
    expectInvalid(triangleWithBufferUri("data:application/octet-stream;base64,abcde", 48),
                  "bad base64 length");
    Builder b = triangle();
    b.doc["images"] = {{{"uri", "data:image/png;base64,***"}}};
    expectInvalid(b.gltf(), "image 0: malformed data URI");
  }
  SUBCASE("buffer without uri in a .gltf") {
    Builder b = triangle();
    expectInvalid(b.finalDoc(false).dump(), "buffer 0 has no uri");
  }
}

TEST_CASE("gltf read: external files and the URI policy") {
  TempDir dir;
  const Builder tri = triangle();
  dir.write("scene.bin", tri.bin);
  const std::string gltf =
      dir.write("scene.gltf", triangleWithBufferUri("scene.bin", tri.bin.size()));
  // A file beside the test folder, i.e. outside the input's folder.
  const std::string outside =
      (dir.path.parent_path() / ("uvp-read-outside-" + std::to_string(::getpid()) + ".bin"))
          .string();
  std::ofstream(outside, std::ios::binary)
      .write(reinterpret_cast<const char*>(tri.bin.data()), std::streamsize(tri.bin.size()));
  struct Cleanup {
    std::string path;
    ~Cleanup() { fs::remove(path); }
  } cleanup{outside};

  SUBCASE("buffer next to the file") {
    LoadedScene scene;
    const Status s = uvp::loadScene(gltf, {}, scene);
    INFO(s.message);
    REQUIRE(s.ok());
    CHECK(scene.primitives.size() == 1);
    CHECK(scene.filesRead == std::vector<std::string>{gltf, (dir.path / "scene.bin").string()});
    CHECK(scene.document->path == gltf);
    CHECK(scene.document->baseDir == dir.path.string());
  }
  SUBCASE("percent-encoded names and a larger-than-declared file") {
    std::vector<unsigned char> padded = tri.bin;
    padded.resize(padded.size() + 7, 0xEE);
    dir.write("my data.bin", padded);
    const std::string path =
        dir.write("spaces.gltf", triangleWithBufferUri("my%20data.bin", tri.bin.size()));
    LoadedScene scene;
    const Status s = uvp::loadScene(path, {}, scene);
    INFO(s.message);
    REQUIRE(s.ok());
    CHECK(scene.filesRead.size() == 2);
  }
  SUBCASE("refused URIs") {
    const std::string absolute = fs::absolute(outside).string();
    const std::pair<std::string, std::string> cases[] = {
        {absolute, "absolute URI"},
        {"file://" + absolute, "absolute URI"},
        {"../" + fs::path(outside).filename().string(), "leaves the input's folder"},
        {"%2E%2E/" + fs::path(outside).filename().string(), "leaves the input's folder"},
        {"sub/../scene.bin", "leaves the input's folder"},
        {"missing.bin", "cannot find 'missing.bin'"},
    };
    for (const auto& c : cases) {
      CAPTURE(c.first);
      const std::string path =
          dir.write("refused.gltf", triangleWithBufferUri(c.first, tri.bin.size()));
      LoadedScene scene;
      const Status s = uvp::loadScene(path, {}, scene);
      CHECK(s.kind == ErrorKind::InvalidInput);
      checkCleanError(s, path);
      CHECK(s.message.find(c.second) != std::string::npos);
    }
    std::error_code ec;
    fs::create_symlink(outside, dir.path / "link.bin", ec);
    if (!ec) {
      const std::string path =
          dir.write("link.gltf", triangleWithBufferUri("link.bin", tri.bin.size()));
      LoadedScene scene;
      const Status s = uvp::loadScene(path, {}, scene);
      CHECK(s.message.find("resolves outside the input's folder") != std::string::npos);
    }
  }
  SUBCASE("allowExternalUris lets absolute and parent paths through") {
    LoadOptions allow;
    allow.allowExternalUris = true;
    for (const std::string& uri :
         {fs::absolute(outside).string(), "../" + fs::path(outside).filename().string()}) {
      CAPTURE(uri);
      const std::string path =
          dir.write("allowed.gltf", triangleWithBufferUri(uri, tri.bin.size()));
      LoadedScene scene;
      const Status s = uvp::loadScene(path, allow, scene);
      INFO(s.message);
      CHECK(s.ok());
      REQUIRE(scene.filesRead.size() == 2);
      CHECK(fs::equivalent(scene.filesRead[1], outside));
    }
  }
  SUBCASE("external file shorter than byteLength") {
    const std::string path =
        dir.write("short.gltf", triangleWithBufferUri("scene.bin", tri.bin.size() + 100));
    LoadedScene scene;
    const Status s = uvp::loadScene(path, {}, scene);
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK(s.message.find("buffer 0 declares 148 bytes but 'scene.bin' holds 48") !=
          std::string::npos);
  }
  SUBCASE("from memory without a base folder, external URIs are refused") {
    LoadedScene scene;
    const Status s = loadText(triangleWithBufferUri("scene.bin", tri.bin.size()), scene);
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK(s.message.find("without a base folder") != std::string::npos);
    // ... and resolved against it when given.
    CHECK(loadText(triangleWithBufferUri("scene.bin", tri.bin.size()), scene, {}, dir.path.string())
              .ok());
    CHECK(scene.filesRead == std::vector<std::string>{(dir.path / "scene.bin").string()});
  }
  SUBCASE("external images: read, sized, and a missing one is only a warning") {
    const auto png = pngBytes(16, 8);
    dir.write("tex/albedo.png", png);
    json d = triangle().finalDoc(true);
    d["images"] = {{{"uri", "tex/albedo.png"}}, {{"uri", "gone.png"}}};
    d["textures"] = {{{"source", 0}}, {{"source", 1}}};
    d["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}},
                      {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 1}}}}}}};
    const std::string path = dir.write("textured.gltf", d.dump());
    LoadedScene scene;
    const Status s = uvp::loadScene(path, {}, scene);
    INFO(s.message);
    REQUIRE(s.ok());
    CHECK(scene.filesRead ==
          std::vector<std::string>{path, (dir.path / "tex/albedo.png").string()});
    CHECK(scene.materials[0].baseColorWidth == 16);
    CHECK(scene.materials[0].baseColorHeight == 8);
    CHECK(scene.materials[1].baseColorWidth == 0);
    const auto& images = scene.document->model.images;
    CHECK(images[0].image == png);
    CHECK(images[0].mimeType == "image/png");
    CHECK(images[0].uri == "tex/albedo.png");
    CHECK(images[1].mimeType == "image/png");  // from the file name
    REQUIRE(scene.warnings.size() == 1);
    CHECK(scene.warnings[0].find("image 1: cannot read 'gone.png'") != std::string::npos);
  }
  SUBCASE("missing input file") {
    LoadedScene scene;
    const Status s = uvp::loadScene((dir.path / "nope.glb").string(), {}, scene);
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK(s.message.find("no such file") != std::string::npos);
  }
}

TEST_CASE("gltf read: mutated GLB bytes never crash") {
  Builder b = triangle();
  const int nrm = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = nrm;
  b.doc["images"] = {{{"bufferView", b.view(pngBytes(4, 4))}, {"mimeType", "image/png"}}};
  b.doc["textures"] = {{{"source", 0}}};
  b.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.doc["meshes"][0]["primitives"][0]["material"] = 0;
  const std::vector<unsigned char> good = b.glb();
  LoadedScene scene;
  REQUIRE(loadBytes(good, scene).ok());
  std::mt19937 rng(1234);
  int failures = 0;
  for (int round = 0; round < 3000; ++round) {
    std::vector<unsigned char> bytes = good;
    const int edits = 1 + int(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % bytes.size();
      switch (rng() % 3) {
        case 0: bytes[at] = static_cast<unsigned char>(rng()); break;
        case 1:
          bytes[at] = static_cast<unsigned char>('0' + rng() % 10);
          break;  // numbers in the JSON
        default: bytes.resize(at); break;
      }
      if (bytes.empty()) break;
    }
    const Status s = loadBytes(bytes, scene);
    if (!s.ok()) {
      ++failures;
      CHECK(s.message.find('\n') == std::string::npos);
    }
  }
  CHECK(failures > 0);
}

// ================================================================================================
// Real files

TEST_CASE("gltf read: the shared real cases load") {
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases";
  if (!fs::is_directory(cases)) {
    MESSAGE("skipped: " << cases.string() << " is absent");
    return;
  }
  {
    const std::string path = (cases / "mrfixit_qflow" / "scene.glb").string();
    LoadedScene scene;
    const Status s = uvp::loadScene(path, {}, scene);
    INFO(s.message);
    REQUIRE(s.ok());
    CHECK(scene.primitives.size() == 2);
    REQUIRE(scene.materials.size() == 2);
    std::vector<int> sizes;
    for (const auto& m : scene.materials) {
      CHECK(m.baseColorWidth == m.baseColorHeight);
      sizes.push_back(m.baseColorWidth);
    }
    std::sort(sizes.begin(), sizes.end());
    CHECK(sizes == std::vector<int>{512, 1024});
    size_t triangles = 0;
    for (const auto& p : scene.primitives) {
      CHECK_FALSE(p.uvs.empty());
      CHECK(p.uvs.size() == p.positions.size());
      CHECK(p.material >= 0);
      CHECK(p.worldFromLocal != glm::dmat4(1.0));  // its node carries a rotation
      triangles += p.triangleCount();
    }
    CHECK(triangles == 2988);
    CHECK(scene.filesRead == std::vector<std::string>{path});
  }
  int pairs = 0;
  for (const auto& entry : fs::directory_iterator(cases)) {
    if (!entry.is_directory()) continue;
    for (const char* file : {"scene.glb", "remesh.glb"}) {
      const fs::path path = entry.path() / file;
      if (!fs::exists(path)) continue;
      CAPTURE(path.string());
      LoadedScene scene;
      const Status s = uvp::loadScene(path.string(), {}, scene);
      INFO(s.message);
      CHECK(s.ok());
      CHECK_FALSE(scene.primitives.empty());
      for (const auto& p : scene.primitives) CHECK(p.triangleCount() > 0);
    }
    ++pairs;
  }
  CHECK(pairs >= 15);
}

TEST_CASE("gltf read: Debian's assimp glTF2 test models load or fail cleanly") {
  const fs::path root = "/usr/share/assimp/models/glTF2";
  if (!fs::is_directory(root)) {
    MESSAGE("skipped: " << root.string() << " is absent");
    return;
  }
  int loaded = 0, refused = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    CAPTURE(entry.path().string());
    LoadedScene scene;
    const Status s = uvp::loadScene(entry.path().string(), {}, scene);
    if (s.ok()) {
      ++loaded;
      CHECK(scene.document);
    } else {
      ++refused;
      checkCleanError(s, entry.path().string());
    }
  }
  CHECK(loaded > 20);
  MESSAGE("assimp glTF2 models: " << loaded << " loaded, " << refused << " refused");

  // One with a known answer: the KHR_texture_transform sample (the Draco-compressed
  // 2CylinderEngine is test_draco.cpp's).
  const fs::path transform = root / "textureTransform" / "TextureTransformTest.gltf";
  if (fs::exists(transform)) {
    LoadedScene scene;
    REQUIRE(uvp::loadScene(transform.string(), {}, scene).ok());
    bool any = false;
    for (const auto& m : scene.materials) any = any || m.hasTextureTransform;
    CHECK(any);
  }
}
