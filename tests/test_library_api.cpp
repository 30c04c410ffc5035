// The glTF-level library calls engines use: convertBuffers, the progress callback, the preview.
#include <doctest/doctest.h>
#include <stb/stb_image.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "uvpreserve/convert.h"
#include "uvpreserve/preview.h"
#include "optimize.h"

namespace fs = std::filesystem;

namespace {

std::vector<unsigned char> readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const fs::path kScene = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
const fs::path kRemesh = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";

fs::path freshDir(const std::string& name) {
  fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

struct ProgressLog {
  std::vector<std::string> stages;
  std::vector<double> fractions;
  void attach(uvp::ConvertOptions& o) {
    o.progress = [this](const char* stage, double f) {
      stages.emplace_back(stage);
      fractions.push_back(f);
    };
  }
  void checkComplete() const {
    REQUIRE(!fractions.empty());
    CHECK(stages.front() == "load");
    CHECK(fractions.front() == 0.0);
    CHECK(stages.back() == "done");
    CHECK(fractions.back() == 1.0);
    for (size_t i = 1; i < fractions.size(); ++i) CHECK(fractions[i] >= fractions[i - 1]);
    for (const char* s : {"pair", "transfer", "optimize", "quality"})
      CHECK_MESSAGE(std::find(stages.begin(), stages.end(), s) != stages.end(), s);
  }
};

}  // namespace

TEST_CASE("library: convertBuffers gives the same GLB bytes as convertFiles") {
  const std::vector<unsigned char> scene = readBytes(kScene), remesh = readBytes(kRemesh);
  REQUIRE(!scene.empty());
  uvp::ConvertOptions options;
  options.transfer.threads = 2;
  ProgressLog log;
  log.attach(options);
  std::vector<unsigned char> glb;
  uvp::ConvertReport report;
  const uvp::Status s = uvp::convertBuffers(scene.data(), scene.size(), remesh.data(), remesh.size(), options, glb, report);
  REQUIRE_MESSAGE(s.ok(), s.message);
  log.checkComplete();
  CHECK(report.filesRead.empty());
  CHECK(report.outputPrimitives == 1);
  CHECK(report.qualityMeasured);
  CHECK(report.quality.median < 0.1);
  REQUIRE(glb.size() > 12);
  CHECK(std::string(glb.begin(), glb.begin() + 4) == "glTF");

  const fs::path dir = freshDir("library-buffers");
  uvp::ConvertOptions fileOptions;
  fileOptions.transfer.threads = 2;
  ProgressLog fileLog;
  fileLog.attach(fileOptions);
  uvp::ConvertResult result;
  const uvp::Status f = uvp::convertFiles(kScene.string(), kRemesh.string(), (dir / "out.glb").string(), fileOptions, result);
  REQUIRE_MESSAGE(f.ok(), f.message);
  fileLog.checkComplete();
  CHECK(readBytes(dir / "out.glb") == glb);
  CHECK(result.report.filesRead.size() == 2);
  REQUIRE(result.sampleErrors.size() == result.primitives.size());
  for (size_t i = 0; i < result.primitives.size(); ++i)
    CHECK(result.sampleErrors[i].size() == result.primitives[i].indices.size() / 3 * 4);
}

TEST_CASE("library: at 2 threads the texel error, measured beside the write, is the 1-thread run's") {
  // convertFiles and convertBuffers measure while they write when they have a second thread;
  // the figures, the samples and the bytes must not depend on it.
  const fs::path dir = freshDir("library-quality-beside");
  const std::vector<unsigned char> scene = readBytes(kScene), remesh = readBytes(kRemesh);
  std::vector<std::vector<unsigned char>> files;
  std::vector<uvp::ConvertResult> results;
  std::vector<std::vector<unsigned char>> buffers;
  for (int threads : {1, 2}) {
    uvp::ConvertOptions options;
    options.transfer.threads = threads;
    results.emplace_back();
    const fs::path out = dir / ("out" + std::to_string(threads) + ".glb");
    const uvp::Status s = uvp::convertFiles(kScene.string(), kRemesh.string(), out.string(), options, results.back());
    REQUIRE_MESSAGE(s.ok(), s.message);
    files.push_back(readBytes(out));
    REQUIRE(!files.back().empty());
    uvp::ConvertReport report;
    buffers.emplace_back();
    const uvp::Status b = uvp::convertBuffers(scene.data(), scene.size(), remesh.data(), remesh.size(), options, buffers.back(), report);
    REQUIRE_MESSAGE(b.ok(), b.message);
    CHECK(report.qualityMeasured);
    CHECK(report.quality.p99 == results.back().report.quality.p99);
    CHECK(report.quality.max == results.back().report.quality.max);
  }
  const uvp::ConvertReport &one = results[0].report, &two = results[1].report;
  CHECK(files[0] == files[1]);
  CHECK(buffers[0] == buffers[1]);
  REQUIRE(one.qualityMeasured);
  REQUIRE(two.qualityMeasured);
  CHECK(one.times.quality > 0);
  CHECK(two.times.quality > 0);
  CHECK(two.quality.median == one.quality.median);
  CHECK(two.quality.p99 == one.quality.p99);
  CHECK(two.quality.max == one.quality.max);
  CHECK(two.quality.samples == one.quality.samples);
  REQUIRE(one.primitives.size() == two.primitives.size());
  for (size_t i = 0; i < one.primitives.size(); ++i) {
    REQUIRE(one.primitives[i].outputs.size() == two.primitives[i].outputs.size());
    for (size_t k = 0; k < one.primitives[i].outputs.size(); ++k) {
      CHECK(two.primitives[i].outputs[k].quality.p99 == one.primitives[i].outputs[k].quality.p99);
      CHECK(two.primitives[i].outputs[k].vertices == one.primitives[i].outputs[k].vertices);
    }
  }
  CHECK(results[1].sampleErrors == results[0].sampleErrors);
  REQUIRE(!results[1].sampleErrors.empty());
}

TEST_CASE("library: convertBuffers reports bad input and refuses external URIs") {
  const std::vector<unsigned char> remesh = readBytes(kRemesh);
  std::vector<unsigned char> glb{1, 2, 3};
  uvp::ConvertReport report;
  const std::string garbage = "not a glTF file at all";
  uvp::Status s = uvp::convertBuffers(reinterpret_cast<const unsigned char*>(garbage.data()), garbage.size(),
                                      remesh.data(), remesh.size(), {}, glb, report);
  CHECK(s.kind == uvp::ErrorKind::InvalidInput);
  CHECK(s.message.find("scene buffer") != std::string::npos);
  CHECK(glb.empty());

  const std::string external =
      R"({"asset":{"version":"2.0"},"buffers":[{"uri":"scene.bin","byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],)"
      R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],)"
      R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]})";
  s = uvp::convertBuffers(reinterpret_cast<const unsigned char*>(external.data()), external.size(), remesh.data(),
                          remesh.size(), {}, glb, report);
  CHECK(s.kind == uvp::ErrorKind::InvalidInput);
  CHECK(glb.empty());
}

TEST_CASE("preview: draws the output triangles over the decoded texture coloured by error") {
  uvp::ConvertOptions options;
  options.transfer.threads = 2;
  uvp::ConvertResult result;
  REQUIRE(uvp::convertScenes(kScene.string(), kRemesh.string(), options, result).ok());
  uvp::PreviewImage image;
  uvp::PreviewOptions po;
  po.maxSize = 512;  // the texture's own size: one pixel per texel
  REQUIRE(uvp::renderPreview(result.original, result.primitives, result.sampleErrors, po, image).ok());
  CHECK(image.width == 512);
  CHECK(image.height == 512);
  CHECK(image.textureDecoded);
  CHECK(image.material == 0);
  size_t triangles = 0;
  for (const auto& p : result.primitives) triangles += p.indices.size() / 3;
  CHECK(image.trianglesDrawn == triangles);

  // The pixel at the UV centroid of a well-transferred triangle is green over the texture; with
  // every error set to 100 texels it turns red. (Over all of them: a red ring drawn around a
  // sliver over 1 texel may cover a few.)
  const uvp::OutputPrimitive& p = result.primitives[0];
  std::vector<glm::vec2> centroids;
  for (size_t t = 0; t < p.indices.size() / 3; ++t) {
    double e = 0;
    for (int k = 0; k < 4; ++k) e = std::max(e, result.sampleErrors[0][4 * t + size_t(k)]);
    glm::vec2 a = p.uvs[p.indices[3 * t]], b = p.uvs[p.indices[3 * t + 1]], c = p.uvs[p.indices[3 * t + 2]];
    const double area = std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)) * 512 * 512 / 2;
    if (e < 0.05 && area > 12) centroids.push_back((a + b + c) / 3.0f);
  }
  REQUIRE(centroids.size() > 100);
  auto share = [&](const uvp::PreviewImage& im, bool green) {
    size_t n = 0;
    for (const glm::vec2& c : centroids) {
      const int x = int(c.x * float(im.width)), y = int(c.y * float(im.height));
      const unsigned char* px = &im.rgba[(size_t(y) * size_t(im.width) + size_t(x)) * 4];
      n += green ? int(px[1]) > int(px[0]) + 20 : int(px[0]) > int(px[1]) + 20;
    }
    return double(n) / double(centroids.size());
  };
  CHECK(share(image, true) > 0.95);
  CHECK(share(image, false) < 0.05);

  std::vector<std::vector<double>> bad = result.sampleErrors;
  for (auto& v : bad) std::fill(v.begin(), v.end(), 100.0);
  uvp::PreviewImage red;
  REQUIRE(uvp::renderPreview(result.original, result.primitives, bad, po, red).ok());
  CHECK(share(red, false) > 0.95);

  unsigned char rgb[3];
  uvp::previewErrorColour(0.0, 1.0, rgb);
  CHECK((rgb[1] > rgb[0] && rgb[1] > rgb[2]));
  uvp::previewErrorColour(1.0, 1.0, rgb);
  CHECK((rgb[0] > rgb[1] && rgb[0] > rgb[2]));
  uvp::previewErrorColour(INFINITY, 1.0, rgb);
  CHECK(rgb[0] > rgb[1]);

  // Mismatched errors and a material out of range are refused; the PNG round-trips.
  CHECK(uvp::renderPreview(result.original, result.primitives, {{1.0}}, po, red).kind == uvp::ErrorKind::InvalidInput);
  po.material = 7;
  CHECK(uvp::renderPreview(result.original, result.primitives, {}, po, red).kind == uvp::ErrorKind::InvalidInput);
  std::vector<unsigned char> png;
  REQUIRE(uvp::encodePreviewPng(image, png).ok());
  int w = 0, h = 0, comp = 0;
  REQUIRE(stbi_info_from_memory(png.data(), int(png.size()), &w, &h, &comp));
  CHECK(w == 512);
  CHECK(h == 512);
}

TEST_CASE("preview: the bundled sample's preview is committed and small") {
  const fs::path png = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_preview.png";
  REQUIRE(fs::exists(png));
  CHECK(fs::file_size(png) < 500 * 1000);
  const std::vector<unsigned char> bytes = readBytes(png);
  int w = 0, h = 0, comp = 0;
  REQUIRE(stbi_info_from_memory(bytes.data(), int(bytes.size()), &w, &h, &comp));
  CHECK(w == 1024);
  CHECK(h == 1024);
}

TEST_CASE("library: with quantization convertFiles orders the triangles once, in the writer: the file the two-pass order gives") {
  // convertScenes orders the result in memory; writing it with quantization orders it again after
  // the stored weld (the old two passes). convertFiles only welds, and the writer orders once.
  uvp::ConvertOptions options;
  options.write.quantize = true;
  options.measureQuality = false;
  uvp::ConvertResult inMemory;
  REQUIRE(uvp::convertScenes(kScene.string(), kRemesh.string(), options, inMemory).ok());
  uvp::WriteOptions twice = options.write;
  REQUIRE_FALSE(twice.orderStored);
  std::vector<unsigned char> twoPass;
  REQUIRE(uvp::writeSceneGlbToMemory(inMemory.original, inMemory.remesh, inMemory.primitives, twice, twoPass).ok());
  const fs::path dir = freshDir("library-order-once");
  uvp::ConvertResult written;
  REQUIRE(uvp::convertFiles(kScene.string(), kRemesh.string(), (dir / "out.glb").string(), options, written).ok());
  const std::vector<unsigned char> onePass = readBytes(dir / "out.glb");
  // The in-memory primitives of convertFiles are welded, not ordered: the same vertices.
  REQUIRE(written.primitives.size() == inMemory.primitives.size());
  CHECK(written.primitives[0].positions.size() == inMemory.primitives[0].positions.size());
  uvp::LoadedScene a, b;
  REQUIRE(uvp::loadSceneFromMemory(twoPass.data(), twoPass.size(), "", "two.glb", {}, a).ok());
  REQUIRE(uvp::loadSceneFromMemory(onePass.data(), onePass.size(), "", "one.glb", {}, b).ok());
  REQUIRE(a.primitives.size() == 1);
  REQUIRE(b.primitives.size() == 1);
  const uvp::MeshPrimitive &pa = a.primitives[0], &pb = b.primitives[0];
  // The same triangles (each as its three stored corners, rotated to a fixed first corner).
  using Corner = std::tuple<float, float, float, float, float>;
  auto drawn = [](const uvp::MeshPrimitive& m) {
    std::multiset<std::vector<Corner>> out;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      std::vector<Corner> tri;
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = m.indices[t + size_t(k)];
        tri.emplace_back(m.positions[v].x, m.positions[v].y, m.positions[v].z, m.uvs[v].x, m.uvs[v].y);
      }
      std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
      out.insert(tri);
    }
    return out;
  };
  CHECK(pa.positions.size() == pb.positions.size());
  CHECK(drawn(pa) == drawn(pb));
  // In cache order, as good as the two passes made it.
  const double twoAcmr = uvp::detail::analyzeEfficiency(pa.positions, pa.indices).acmr;
  const double oneAcmr = uvp::detail::analyzeEfficiency(pb.positions, pb.indices).acmr;
  MESSAGE("ACMR two passes " << twoAcmr << ", one " << oneAcmr);
  CHECK(oneAcmr <= twoAcmr * 1.02);
  CHECK(oneAcmr < 1.0);
}

TEST_CASE("library: convertFiles writes side files with the output, all or nothing") {
  const fs::path dir = freshDir("library-side-files");
  uvp::ConvertOptions options;
  const std::string out = (dir / "out.glb").string(), note = (dir / "note.txt").string();
  std::vector<unsigned char> seenOutput;
  size_t seenVertices = 0;
  auto addNote = [&](const std::string& path) {
    return [&, path](const uvp::ConvertResult& result, const std::vector<uvp::OutputFile>& output,
                     std::vector<uvp::OutputFile>& side) {
      REQUIRE(output.size() == 1);
      CHECK(output.back().path == out);
      CHECK((!fs::exists(out) || fs::file_size(out) == 8));  // called before anything is written
      seenOutput = output.back().bytes;
      seenVertices = result.report.outputVertices;
      side.push_back({path, {'o', 'k'}});
      return uvp::Status::success();
    };
  };
  // Written together: the output holds exactly the bytes the callback saw, and the note is there.
  uvp::ConvertResult result;
  REQUIRE(uvp::convertFiles(kScene.string(), kRemesh.string(), out, options, result, addNote(note)).ok());
  CHECK(readBytes(out) == seenOutput);
  CHECK(readBytes(note) == std::vector<unsigned char>{'o', 'k'});
  CHECK(seenVertices == result.report.outputVertices);
  CHECK(seenVertices > 0);
  // A side file that cannot be written: OutputFailed naming it, and neither file replaced.
  std::ofstream(out) << "previous";
  fs::remove(note);
  uvp::ConvertResult failed;
  const uvp::Status s =
      uvp::convertFiles(kScene.string(), kRemesh.string(), out, options, failed, addNote((dir / "no" / "x.txt").string()));
  CHECK(s.kind == uvp::ErrorKind::OutputFailed);
  CHECK(s.message.find("x.txt") != std::string::npos);
  CHECK(readBytes(out) == std::vector<unsigned char>{'p', 'r', 'e', 'v', 'i', 'o', 'u', 's'});
  // A callback that fails: its Status comes back, and nothing is written.
  const uvp::Status refused = uvp::convertFiles(
      kScene.string(), kRemesh.string(), out, options, failed,
      [](const uvp::ConvertResult&, const std::vector<uvp::OutputFile>&, std::vector<uvp::OutputFile>&) {
        return uvp::Status::error(uvp::ErrorKind::InvalidInput, "side: no");
      });
  CHECK(refused.message == "side: no");
  CHECK(readBytes(out) == std::vector<unsigned char>{'p', 'r', 'e', 'v', 'i', 'o', 'u', 's'});
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  CHECK(left == std::vector<std::string>{"out.glb"});
}
