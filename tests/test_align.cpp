// --align (ConvertOptions::align, src/align.cpp): a remesh exported with another up axis, unit or
// placement is laid on its original before the transfer, and written where it lay.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <glm/gtc/matrix_transform.hpp>

#include "align.h"
#include "test_util.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/surface_index.h"

using namespace uvp;
namespace fs = std::filesystem;

namespace {

fs::path alignDir(const std::string& name) {
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "align" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A copy of `remesh` whose scene hangs under one more root node with `matrix`: its world
// positions are matrix times the given ones.
void writeMoved(const fs::path& remesh, const glm::dmat4& matrix, const fs::path& out) {
  uvp_test::Glb g = uvp_test::parseGlb(uvp_test::readFileBytes(remesh));
  nlohmann::json& doc = g.doc;
  const size_t sceneIndex = doc.contains("scene") ? doc["scene"].get<size_t>() : 0;
  nlohmann::json& scene = doc["scenes"][sceneIndex];
  nlohmann::json node;
  node["name"] = "moved_root";
  node["children"] = scene["nodes"];
  std::vector<double> m;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m.push_back(matrix[c][r]);
  node["matrix"] = m;
  doc["nodes"].push_back(node);
  scene["nodes"] = nlohmann::json::array({doc["nodes"].size() - 1});
  const std::vector<unsigned char> bytes = uvp_test::makeGlb(doc, g.bin);
  std::ofstream(out, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), long(bytes.size()));
}

glm::dmat4 turn(double degrees, const glm::dvec3& axis) {
  return glm::rotate(glm::dmat4(1.0), glm::radians(degrees), axis);
}

// A similarity: scale, rotation about an axis, translation (x -> t + s R x).
glm::dmat4 move(const glm::dvec3& t, double degrees, const glm::dvec3& axis, double scale) {
  return glm::translate(glm::dmat4(1.0), t) * turn(degrees, axis) * glm::scale(glm::dmat4(1.0), glm::dvec3(scale));
}

int runCli(const std::string& args, const fs::path& dir) {
  const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + args + " > " + uvp_test::shellQuote((dir / "cli.txt").string()) +
                          " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A move of a shared remesh: its matrix, whether its turn is a quarter turn (or a mirrored one),
// the scale the placement must find (1 / the move's), and how --align must start saying it.
struct Move {
  const char* name;
  glm::dmat4 matrix;
  bool quarterTurn;
  double scale;
  const char* said = "";
};

double diagonalOf(const LoadedScene& scene) {
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const MeshPrimitive& p : scene.primitives)
    for (const glm::vec3& v : p.positions) lo = glm::min(lo, glm::dvec3(v)), hi = glm::max(hi, glm::dvec3(v));
  return glm::length(hi - lo);
}

// A shared pair's remesh moved by m (written to `moved`), converted with --align.
ConvertResult convertMovedAligned(const fs::path& shared, const Move& m, const fs::path& moved) {
  writeMoved(shared / "remesh.glb", m.matrix, moved);
  ConvertOptions options;
  options.align = true;
  ConvertResult result;
  const Status s = convertScenes((shared / "scene.glb").string(), moved.string(), options, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  return result;
}

// The placement found undoes the move: a quarter turn (mirrored or not) entry for entry, another
// turn within 0.5 degrees, the unit factor exactly, and every vertex of the moved remesh within
// 0.25% of the original's diagonal of where the move's inverse puts it (the translation alone
// says little: a remesh far from its own origin trades a small turn for a large translation).
void checkUndoes(const RemeshAlignment& a, const Move& m, const fs::path& moved, double diagonal) {
  const glm::dmat4 expected = glm::inverse(m.matrix);
  const glm::dmat3 expectedRotation = glm::dmat3(expected) / m.scale;
  if (m.quarterTurn) {
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) CHECK(a.rotation[c][k] == std::round(expectedRotation[c][k]));
  } else {
    const glm::dmat3 rel = glm::transpose(expectedRotation) * a.rotation;  // (a turn, also when both mirror)
    CHECK(std::acos(std::min(1.0, (rel[0][0] + rel[1][1] + rel[2][2] - 1.0) / 2.0)) < glm::radians(0.5));
  }
  CHECK(std::abs(a.scale / m.scale - 1.0) < 1e-12);  // the unit factor exactly
  LoadedScene movedScene;
  REQUIRE(loadScene(moved.string(), LoadOptions{}, movedScene).ok());
  double displaced = 0.0;
  for (const MeshPrimitive& p : movedScene.primitives)
    for (const glm::vec3& v : p.positions) {
      const glm::dvec4 x(glm::dvec3(v), 1.0);
      displaced = std::max(displaced, glm::length(glm::dvec3(a.originalFromRemesh * x) - glm::dvec3(expected * x)));
    }
  CHECK(displaced < 2.5e-3 * diagonal);
}

}  // namespace

TEST_CASE("align: fitSimilarity recovers a known similarity, leaves out pairs of weight 0, refuses points on a line") {
  // Points spread in a box by a fixed congruential sequence, moved by a known similarity.
  uint32_t state = 12345u;
  auto next = [&state] {
    state = state * 1664525u + 1013904223u;
    return double(state >> 8) / double(1u << 24) * 2.0 - 1.0;
  };
  const double scale = 2.5;
  const glm::dmat3 rotation = glm::dmat3(turn(63.0, glm::normalize(glm::dvec3(0.3, 0.8, 0.5))));
  const glm::dvec3 translation(1.0, -2.0, 3.0);
  std::vector<glm::dvec3> from, to;
  for (int i = 0; i < 200; ++i) {
    from.emplace_back(next(), 2.0 * next(), 0.5 * next());
    to.push_back(scale * (rotation * from.back()) + translation);
  }
  std::vector<double> weights(from.size(), 1.0);
  // Outliers, given weight 0, change nothing.
  for (int i = 0; i < 20; ++i) {
    from.emplace_back(next(), next(), next());
    to.emplace_back(100.0 * next(), 100.0 * next(), 100.0 * next());
    weights.push_back(0.0);
  }
  double s = 0.0;
  glm::dmat3 r(0.0);
  glm::dvec3 t(0.0);
  REQUIRE(detail::fitSimilarity(from, to, weights, s, r, t));
  CHECK(std::abs(s - scale) < 1e-12);
  for (int c = 0; c < 3; ++c) CHECK(glm::length(r[c] - rotation[c]) < 1e-12);
  CHECK(glm::length(t - translation) < 1e-11);
  // The scale held: the rotation and translation for it.
  double held = scale;
  REQUIRE(detail::fitSimilarity(from, to, weights, held, r, t, true));
  CHECK(held == scale);
  for (int c = 0; c < 3; ++c) CHECK(glm::length(r[c] - rotation[c]) < 1e-12);
  // Points on one line leave the turn about it free: no fit.
  std::vector<glm::dvec3> line, image;
  for (int i = 0; i < 10; ++i) {
    line.emplace_back(double(i), 2.0 * double(i), 0.0);
    image.push_back(rotation * line.back());
  }
  CHECK_FALSE(detail::fitSimilarity(line, image, std::vector<double>(10, 1.0), s, r, t));
  // All weights 0: no fit.
  CHECK_FALSE(detail::fitSimilarity(from, to, std::vector<double>(from.size(), 0.0), s, r, t));
}

TEST_CASE("align: liesOff is the placement warning's test") {
  // Diagonal 100, median edge 2: off from 0.5 (0.5%) when that is half an edge (1) or 2% (2).
  CHECK_FALSE(detail::liesOff(0.4, 2.0, 100.0));  // under 0.5% of the diagonal
  CHECK_FALSE(detail::liesOff(0.9, 2.0, 100.0));  // under half an edge
  CHECK(detail::liesOff(1.0, 2.0, 100.0));
  CHECK(detail::liesOff(2.0, 10.0, 100.0));       // 2% of the diagonal, whatever the edge
  CHECK_FALSE(detail::liesOff(1.9, 10.0, 100.0));
}

TEST_CASE("align: misplaced remeshes of shared pairs are laid on their originals, turns and units exact, UVs as good") {
  // Each remesh hung under a root node that moves it three ways: a quarter turn with a unit factor
  // (centimetres against metres) and a move; 30 degrees with inches against metres; 45 degrees
  // alone. The placement found must undo it (quarter turns and unit factors exactly, every remesh
  // vertex within 0.25% of the original's diagonal of where the move's inverse puts it (0.12%
  // at most measured over all 15 pairs), its vertices as near the original as the unmoved
  // remesh's), and the output's texel error be the unmoved remesh's within 0.25 points of the
  // share over 1 texel. Without --align each is refused or warned about.
  const Move moves[] = {{"quarter", move({0.05, 0.1, -0.02}, 90.0, {0, 1, 0}, 0.01), true, 100.0},
                        {"inches", move({1.0, 2.0, 3.0}, 30.0, {0, 1, 0}, 0.0254), false, 1.0 / 0.0254},
                        {"turned", move({0.3, 0.0, 0.0}, 45.0, {0, 0, 1}, 1.0), false, 1.0}};
  for (const std::string name : {"sydney_vox2500", "mrfixit_qflow", "jeep_vox10000"}) {
    CAPTURE(name);
    const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / name, dir = alignDir(name);
    const std::string scene = (shared / "scene.glb").string();
    ConvertOptions plainOptions;
    ConvertResult plain;
    REQUIRE(convertScenes(scene, (shared / "remesh.glb").string(), plainOptions, plain).ok());
    const double diagonal = diagonalOf(plain.original);
    // The unmoved remesh's mean distance to the original, as the search measures it.
    const double onOriginal = detail::findAlignment(plain.original, plain.remesh, 0).meanDistanceBefore;
    for (const Move& m : moves) {
      const std::string moveName = m.name;
      CAPTURE(moveName);
      const fs::path moved = dir / (moveName + ".glb");
      const ConvertResult result = convertMovedAligned(shared, m, moved);
      const RemeshAlignment& a = result.report.alignment;
      CHECK(a.requested);
      CHECK(a.searched);
      REQUIRE(a.applied);
      CHECK(a.equallyGoodPlacements == 1);
      checkUndoes(a, m, moved, diagonal);
      CHECK(a.meanDistanceAfter < 1.05 * onOriginal);
      CHECK(result.report.qualityMeasured);
      CHECK(std::abs(result.report.quality.shareOver1 - plain.report.quality.shareOver1) < 0.0025);
      // No placement warning is left: it lies on the original.
      for (const std::string& w : result.report.warnings) CHECK(w.find("lies off") == std::string::npos);
      // Without --align: refused (nothing within --max-distance) or warned (lies off).
      ConvertResult unaligned;
      const Status s = convertScenes(scene, moved.string(), ConvertOptions{}, unaligned);
      bool warned = false;
      for (const std::string& w : unaligned.report.warnings) warned = warned || w.find("lies off the original surface") != std::string::npos;
      const bool refused = !s.ok() && s.message.find("no remesh triangle lies within --max-distance") != std::string::npos;
      CHECK((refused || warned));
    }
  }
}

TEST_CASE("align: the output is written where the remesh lies, valid, the same at 1 and 2 threads") {
  const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / "sydney_vox2500", dir = alignDir("cli");
  const fs::path moved = dir / "remesh_inches.glb";
  writeMoved(shared / "remesh.glb", move({1.0, 2.0, 3.0}, 30.0, {0, 1, 0}, 0.0254), moved);
  const std::string inputs = uvp_test::shellQuote((shared / "scene.glb").string()) + " " + uvp_test::shellQuote(moved.string());
  const fs::path out1 = dir / "out1.glb", out2 = dir / "out2.glb", report = dir / "report.json";
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote(out1.string()) + " --align --threads 1 --report " +
                     uvp_test::shellQuote(report.string()), dir) == 0);
  const std::string said = readText(dir / "cli.txt");
  CHECK(said.find("remesh_inches.glb: --align: laid on the original (turned 29.") != std::string::npos);
  CHECK(said.find(" degrees about -y, scaled by 39.37 and moved by (") != std::string::npos);
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote(out2.string()) + " --align --threads 2 -q", dir) == 0);
  CHECK(readText(dir / "cli.txt").empty());
  CHECK(uvp_test::readFileBytes(out1) == uvp_test::readFileBytes(out2));
  // The report says what was done.
  const nlohmann::json j = nlohmann::json::parse(readText(report));
  REQUIRE(j.contains("alignment"));
  CHECK(j["alignment"]["applied"] == true);
  CHECK(j["alignment"]["matrix"].size() == 16);
  CHECK(std::abs(j["alignment"]["scale"].get<double>() - 1.0 / 0.0254) < 1e-9);
  // Every output vertex lies on the moved remesh (where a renderer draws it), not on the original.
  LoadedScene remesh, output;
  REQUIRE(loadScene(moved.string(), LoadOptions{}, remesh).ok());
  REQUIRE(loadScene(out1.string(), LoadOptions{}, output).ok());
  REQUIRE(remesh.primitives.size() == 1);
  const SurfaceIndex surface(remesh.primitives[0].positions, remesh.primitives[0].indices);
  const double size = glm::length(surface.boundsMax() - surface.boundsMin());
  double farthest = 0.0;
  size_t vertices = 0;
  for (const MeshPrimitive& p : output.primitives)
    for (const glm::vec3& v : p.positions) {
      farthest = std::max(farthest, std::sqrt(surface.closest(glm::dvec3(v)).distanceSquared));
      ++vertices;
    }
  CHECK(vertices > 10000);
  CHECK(farthest < 1e-3 * size);  // 14-bit positions: a step is 1/16383 of the extent
  uvp_test::checkOutputsValid({out1.string()}, dir);
}

TEST_CASE("align: a coarse remesh moved by less than half its edge is placed too, a rough one in place left as it is") {
  // jeep_qflow's remesh (median edge 3.8% of the diagonal) turned 5 degrees and moved by 1.7% of
  // the diagonal passes the placement warning's test (its vertices lie less than half an edge
  // from the original on average), but lies 1% of the diagonal from it: converted as it lies,
  // 5.2% of its samples are over 1 texel against 2.25% in place, without a warning; --align
  // places it.
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases", dir = alignDir("coarse");
  const fs::path shared = cases / "jeep_qflow";
  ConvertResult plain;
  REQUIRE(convertScenes((shared / "scene.glb").string(), (shared / "remesh.glb").string(), ConvertOptions{}, plain).ok());
  const Move m{"small", move({0.3, 0.2, 0.1}, 5.0, {0, 1, 0}, 1.0), false, 1.0};
  const ConvertResult result = convertMovedAligned(shared, m, dir / "small.glb");
  const RemeshAlignment& a = result.report.alignment;
  CHECK_FALSE(a.liesOffAsGiven);
  CHECK(a.searched);
  REQUIRE(a.applied);
  CHECK(a.meanDistanceAfter <= 0.5 * a.meanDistanceBefore);
  checkUndoes(a, m, dir / "small.glb", diagonalOf(plain.original));
  CHECK(std::abs(result.report.quality.shareOver1 - plain.report.quality.shareOver1) < 0.0025);
  ConvertResult unaligned;
  REQUIRE(convertScenes((shared / "scene.glb").string(), (dir / "small.glb").string(), ConvertOptions{}, unaligned).ok());
  for (const std::string& w : unaligned.report.warnings) CHECK(w.find("lies off") == std::string::npos);
  CHECK(unaligned.report.quality.shareOver1 > plain.report.quality.shareOver1 + 0.01);  // what --align saves

  // A rough remesh in place: jeep_dec35's with every vertex pushed 1.6% of the diagonal off in a
  // direction of its own. It lies over 0.5% of the diagonal from the original on average (the
  // pushes along the surface do not count), so the search runs,
  // but no placement halves the distance: left exactly as it is, without a warning.
  LoadedScene remesh;
  REQUIRE(loadScene((cases / "jeep_dec35" / "remesh.glb").string(), LoadOptions{}, remesh).ok());
  const double diagonal = diagonalOf(remesh);
  {
    std::ofstream obj(dir / "rough.obj");
    uint32_t state = 7u, base = 1;
    auto next = [&state] {
      state = state * 1664525u + 1013904223u;
      return double(state >> 8) / double(1u << 24) * 2.0 - 1.0;
    };
    for (const MeshPrimitive& p : remesh.primitives) {
      for (const glm::vec3& v : p.positions) {
        const glm::dvec3 off = glm::normalize(glm::dvec3(next(), next(), next()) + glm::dvec3(1e-9));
        const glm::dvec3 x = glm::dvec3(v) + 0.016 * diagonal * off;
        obj << "v " << x.x << " " << x.y << " " << x.z << "\n";
      }
      for (size_t t = 0; t + 2 < p.indices.size(); t += 3)
        obj << "f " << base + p.indices[t] << " " << base + p.indices[t + 1] << " " << base + p.indices[t + 2] << "\n";
      base += uint32_t(p.positions.size());
    }
  }
  const std::string inputs = uvp_test::shellQuote((cases / "jeep_dec35" / "scene.glb").string()) + " " +
                             uvp_test::shellQuote((dir / "rough.obj").string());
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote((dir / "plain.glb").string()) + " -q", dir) == 0);
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote((dir / "aligned.glb").string()) + " --align --report " +
                     uvp_test::shellQuote((dir / "report.json").string()), dir) == 0);
  CHECK(uvp_test::readFileBytes(dir / "plain.glb") == uvp_test::readFileBytes(dir / "aligned.glb"));
  CHECK(readText(dir / "cli.txt").find("--align") == std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(readText(dir / "report.json"));
  CHECK(j["alignment"]["lies_off_as_given"] == false);
  CHECK(j["alignment"]["searched"] == true);
  CHECK(j["alignment"]["applied"] == false);
  CHECK(j["alignment"]["mean_distance_before"].get<double>() > 0.005 * diagonal);
}

TEST_CASE("align: a remesh lying on its original is left as it is, and another model's is not forced onto it") {
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases", dir = alignDir("left");
  const std::string scene = uvp_test::shellQuote((cases / "sydney_vox2500" / "scene.glb").string()),
                    remesh = uvp_test::shellQuote((cases / "sydney_vox2500" / "remesh.glb").string());
  REQUIRE(runCli(scene + " " + remesh + " -o " + uvp_test::shellQuote((dir / "a.glb").string()) + " -q", dir) == 0);
  REQUIRE(runCli(scene + " " + remesh + " -o " + uvp_test::shellQuote((dir / "b.glb").string()) + " --align -q", dir) == 0);
  CHECK(uvp_test::readFileBytes(dir / "a.glb") == uvp_test::readFileBytes(dir / "b.glb"));
  ConvertOptions options;
  options.align = true;
  ConvertResult result;
  REQUIRE(convertScenes((cases / "sydney_vox2500" / "scene.glb").string(), (cases / "sydney_vox2500" / "remesh.glb").string(),
                        options, result).ok());
  CHECK(result.report.alignment.requested);
  CHECK_FALSE(result.report.alignment.searched);
  CHECK_FALSE(result.report.alignment.applied);
  CHECK(result.report.alignment.originalFromRemesh == glm::dmat4(1.0));
  // Sydney's remesh is no placement of the jeep: the best found still lies off; a warning, and
  // it is converted where it lies.
  REQUIRE(runCli(uvp_test::shellQuote((cases / "jeep_dec35" / "scene.glb").string()) + " " + remesh + " -o " +
                     uvp_test::shellQuote((dir / "c.glb").string()) + " --align", dir) == 0);
  const std::string said = readText(dir / "cli.txt");
  CHECK(said.find("--align found no placement that lays it on") != std::string::npos);
  CHECK(said.find("converted where it lies") != std::string::npos);
  CHECK(said.find("laid on the original") == std::string::npos);
  // A lone triangle far away: nothing lays it on the sample, and the refusal says --align tried.
  {
    std::ofstream(dir / "far.obj") << "v 100 100 100\nv 101 100 100\nv 100 101 100\nf 1 2 3\n";
  }
  REQUIRE(runCli(uvp_test::shellQuote((fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb").string()) + " " +
                     uvp_test::shellQuote((dir / "far.obj").string()) + " -o " + uvp_test::shellQuote((dir / "e.glb").string()) +
                     " --align", dir) == 2);
  CHECK(readText(dir / "cli.txt").find("; --align found no placement that lays it on the original;") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "e.glb"));
  // --align takes no value.
  CHECK(runCli(scene + " " + remesh + " -o " + uvp_test::shellQuote((dir / "d.glb").string()) + " --align=1", dir) == 1);
  CHECK(readText(dir / "cli.txt").find("--align takes no value") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "d.glb"));
}

namespace {

glm::dmat4 negated(int axis) {
  glm::dmat4 m(1.0);
  m[axis][axis] = -1.0;
  return m;
}

glm::dmat4 swapYZ() {
  glm::dmat4 m(0.0);
  m[0][0] = m[1][2] = m[2][1] = m[3][3] = 1.0;
  return m;
}

// The signed volume a scene's triangles enclose, in world space (positive for a closed surface
// wound counter-clockwise seen from outside, as a renderer's front faces are).
double signedVolume(const LoadedScene& scene) {
  double volume = 0.0;
  for (const MeshPrimitive& p : scene.primitives)
    for (size_t t = 0; t + 2 < p.indices.size(); t += 3)
      volume += glm::dot(glm::dvec3(p.positions[p.indices[t]]),
                         glm::cross(glm::dvec3(p.positions[p.indices[t + 1]]), glm::dvec3(p.positions[p.indices[t + 2]]))) /
                6.0;
  return volume;
}

}  // namespace

TEST_CASE("align: mirrored remeshes are laid on their originals mirrored, a symmetric shape turned") {
  // An exporter that negates an axis or swaps two mirrors the remesh (a left shoe made a right
  // one). Sydney (a posed figure) and mrfixit's decimation (a head whose remesh fits mirrored by
  // a quarter closer than turned: 0.73 of the distance) are mirrored three ways: x negated with
  // a 20-degree turn and a move; y and z swapped at 1/100 and moved (a Z-up file read as Y-up
  // without the sign change); z negated, 30 degrees and inches. The placement must be the
  // mirror, the swap exactly, the other turns within 0.5 degrees, every vertex within 0.25% of
  // the diagonal, the share over 1 texel within 0.25 points of the unmoved remesh's (0.16 at
  // most measured on all 15 pairs' asymmetric ones).
  const Move moves[] = {
      {"mirrored", move({0.1, 0.05, 0.02}, 20.0, {0, 0, 1}, 1.0) * negated(0), false, 1.0, "mirrored (x negated), then turned "},
      {"swapped", move({0.05, 0.1, -0.02}, 0.0, {0, 1, 0}, 0.01) * swapYZ(), true, 100.0, "y and z swapped, then scaled by 100"},
      {"inches", move({1.0, 2.0, 3.0}, 30.0, {0, 1, 0}, 0.0254) * negated(2), false, 1.0 / 0.0254,
       "mirrored (z negated), then turned "}};
  for (const std::string name : {"sydney_vox2500", "mrfixit_dec35"}) {
    CAPTURE(name);
    const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / name, dir = alignDir("mirror_" + name);
    const std::string scene = (shared / "scene.glb").string();
    ConvertResult plain;
    REQUIRE(convertScenes(scene, (shared / "remesh.glb").string(), ConvertOptions{}, plain).ok());
    const double diagonal = diagonalOf(plain.original);
    for (const Move& m : moves) {
      const std::string moveName = m.name;
      CAPTURE(moveName);
      const fs::path moved = dir / (moveName + ".glb");
      const ConvertResult result = convertMovedAligned(shared, m, moved);
      const RemeshAlignment& a = result.report.alignment;
      CHECK(a.searched);
      REQUIRE(a.applied);
      CHECK(a.mirrored);
      CHECK(glm::determinant(a.rotation) < 0.0);
      CHECK(a.equallyGoodPlacements == 1);
      CAPTURE(a.description);
      CHECK(a.description.find(m.said) == 0);
      checkUndoes(a, m, moved, diagonal);
      CHECK(std::abs(result.report.quality.shareOver1 - plain.report.quality.shareOver1) < 0.0025);
    }
  }
  // The jeep is symmetric under a mirror: its remesh with y and z swapped lies on the original
  // turned as well (by a half turn about the diagonal of y and z, x negated as the mirror leaves
  // it), and the turn is taken, the output drawn with the original's own look; the UVs as good.
  const fs::path jeep = fs::path(UVP_SHARED_DIR) / "cases" / "jeep_vox10000", dir = alignDir("mirror_jeep");
  ConvertResult plain, result;
  REQUIRE(convertScenes((jeep / "scene.glb").string(), (jeep / "remesh.glb").string(), ConvertOptions{}, plain).ok());
  writeMoved(jeep / "remesh.glb", move({0.05, 0.1, -0.02}, 0.0, {0, 1, 0}, 0.01) * swapYZ(), dir / "swapped.glb");
  ConvertOptions options;
  options.align = true;
  REQUIRE(convertScenes((jeep / "scene.glb").string(), (dir / "swapped.glb").string(), options, result).ok());
  REQUIRE(result.report.alignment.applied);
  CHECK_FALSE(result.report.alignment.mirrored);
  CHECK(glm::determinant(result.report.alignment.rotation) > 0.0);
  CHECK(std::abs(result.report.alignment.scale - 100.0) < 1e-12);
  CHECK(std::abs(result.report.quality.shareOver1 - plain.report.quality.shareOver1) < 0.0025);
}

TEST_CASE("align: a mirrored remesh's output is written where it lies, wound as it was, valid") {
  const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / "sydney_vox2500", dir = alignDir("mirror_cli");
  const fs::path moved = dir / "remesh_mirrored.glb";
  writeMoved(shared / "remesh.glb", move({0.1, 0.05, 0.02}, 20.0, {0, 0, 1}, 1.0) * negated(0), moved);
  const std::string inputs = uvp_test::shellQuote((shared / "scene.glb").string()) + " " + uvp_test::shellQuote(moved.string());
  const fs::path out1 = dir / "out1.glb", out2 = dir / "out2.glb", report = dir / "report.json";
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote(out1.string()) + " --align --threads 1 --report " +
                     uvp_test::shellQuote(report.string()), dir) == 0);
  CHECK(readText(dir / "cli.txt").find("remesh_mirrored.glb: --align: laid on the original (mirrored (x negated), then turned ") !=
        std::string::npos);
  REQUIRE(runCli(inputs + " -o " + uvp_test::shellQuote(out2.string()) + " --align --threads 2 -q", dir) == 0);
  CHECK(uvp_test::readFileBytes(out1) == uvp_test::readFileBytes(out2));
  const nlohmann::json j = nlohmann::json::parse(readText(report));
  CHECK(j["alignment"]["mirrored"] == true);
  CHECK(j["warnings"].empty());
  LoadedScene remesh, output;
  REQUIRE(loadScene(moved.string(), LoadOptions{}, remesh).ok());
  REQUIRE(loadScene(out1.string(), LoadOptions{}, output).ok());
  REQUIRE(remesh.primitives.size() == 1);
  const SurfaceIndex surface(remesh.primitives[0].positions, remesh.primitives[0].indices);
  const double size = glm::length(surface.boundsMax() - surface.boundsMin());
  double farthest = 0.0;
  for (const MeshPrimitive& p : output.primitives)
    for (const glm::vec3& v : p.positions) farthest = std::max(farthest, std::sqrt(surface.closest(glm::dvec3(v)).distanceSquared));
  CHECK(farthest < 1e-3 * size);
  // Drawn with the remesh's front faces: the volume the output's triangles enclose, as a
  // renderer winds them, has the remesh's sign and size (the seam cut adds only slivers).
  const double before = signedVolume(remesh), after = signedVolume(output);
  CAPTURE(before);
  CAPTURE(after);
  CHECK(std::abs(after / before - 1.0) < 0.01);
  uvp_test::checkOutputsValid({out1.string()}, dir);
}

TEST_CASE("align: applyAlignment moves every attribute by a mirrored similarity as the reader would") {
  // One triangle with a normal, a tangent and a morph target, moved by x -> 2 * M x + t, M a
  // mirror (x negated) then a quarter turn about z.
  LoadedScene scene;
  MeshPrimitive p;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  p.tangents = {{1, 0, 0, 1}, {1, 0, 0, 1}, {1, 0, 0, -1}};
  p.morphPositions = {{{0, 0, 1}, {0, 0, 0}, {1, 0, 0}}};
  p.morphNormals = {{{0.5, 0, 0}, {0, 0, 0}, {0, 0.25, 0}}};
  p.indices = {0, 1, 2};
  p.worldFromLocal = glm::translate(glm::dmat4(1.0), glm::dvec3(5, 0, 0));
  scene.primitives.push_back(p);
  const glm::dmat3 mirror = glm::dmat3(turn(90.0, {0, 0, 1})) * glm::dmat3(negated(0));
  glm::dmat4 similarity(2.0 * mirror);
  similarity[3] = glm::dvec4(1, 2, 3, 1);
  detail::applyAlignment(similarity, scene);
  const MeshPrimitive& q = scene.primitives[0];
  for (size_t i = 0; i < 3; ++i) {
    CHECK(glm::length(glm::dvec3(q.positions[i]) - glm::dvec3(similarity * glm::dvec4(glm::dvec3(p.positions[i]), 1.0))) < 1e-6);
    // Directions turn with the mirror (a mirror is its own inverse transpose), unit length.
    CHECK(glm::length(glm::dvec3(q.normals[i]) - mirror * glm::dvec3(p.normals[i])) < 1e-6);
    CHECK(glm::length(glm::dvec3(q.tangents[i]) - mirror * glm::dvec3(p.tangents[i])) < 1e-6);
    CHECK(q.tangents[i].w == -p.tangents[i].w);  // handedness flipped, as under a mirroring node
    CHECK(glm::length(glm::dvec3(q.morphPositions[0][i]) - 2.0 * mirror * glm::dvec3(p.morphPositions[0][i])) < 1e-6);
    // Normal displacements through the inverse transpose (mirror / 2): the writer's transpose
    // of the placement's linear part takes them back to the file's.
    CHECK(glm::length(glm::dvec3(q.morphNormals[0][i]) - mirror * glm::dvec3(p.morphNormals[0][i]) / 2.0) < 1e-6);
    CHECK(glm::length(glm::transpose(glm::dmat3(similarity)) * glm::dvec3(q.morphNormals[0][i]) -
                      glm::dvec3(p.morphNormals[0][i])) < 1e-6);
  }
  // Counter-clockwise in world space still: two corners swapped, and the placement mirrors.
  CHECK(q.indices == std::vector<uint32_t>{0, 2, 1});
  CHECK(q.windingFlipped);
  CHECK(glm::determinant(glm::dmat3(q.worldFromLocal)) < 0.0);
  const glm::dvec3 a(q.positions[q.indices[0]]), b(q.positions[q.indices[1]]), c(q.positions[q.indices[2]]);
  CHECK(glm::dot(glm::cross(b - a, c - a), glm::dvec3(q.normals[0])) > 0.0);
  for (int col = 0; col < 4; ++col)
    CHECK(glm::length(q.worldFromLocal[col] - (similarity * p.worldFromLocal)[col]) < 1e-12);
  // A similarity without a mirror leaves the winding; normal displacements still over the scale.
  LoadedScene plain;
  plain.primitives.push_back(p);
  glm::dmat4 scaled(3.0);
  scaled[3][3] = 1.0;
  detail::applyAlignment(scaled, plain);
  CHECK(plain.primitives[0].indices == p.indices);
  CHECK(plain.primitives[0].tangents[0].w == 1.0f);
  CHECK(glm::length(glm::dvec3(plain.primitives[0].morphNormals[0][0]) - glm::dvec3(0.5 / 3.0, 0, 0)) < 1e-6);
}

TEST_CASE("align: an asymmetric rigged remesh with a morph target, mirrored, keeps its skin and displacements, valid") {
  // sydney_vox2500's remesh (no turn fits its mirror image) given a one-joint skin and a morph
  // target whose displacements vary from vertex to vertex, its joint hung under a root node
  // that negates x, turns 20 degrees about z and moves it (the skinned mesh's node stays a
  // root, as glTF asks). Laid on the original mirrored, written quantized and as floats: valid,
  // the skin kept, every output vertex on the moved remesh at rest, and each output vertex at a
  // remesh vertex with that vertex's displacements as stored in the file.
  const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / "sydney_vox2500", dir = alignDir("mirror_deforming");
  uvp_test::Glb g = uvp_test::parseGlb(uvp_test::readFileBytes(shared / "remesh.glb"));
  nlohmann::json& doc = g.doc;
  const nlohmann::json& positionAccessor = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<size_t>()];
  const nlohmann::json& positionView = doc["bufferViews"][positionAccessor["bufferView"].get<size_t>()];
  REQUIRE_FALSE(positionView.contains("byteStride"));
  const size_t n = positionAccessor["count"].get<size_t>();
  std::vector<glm::vec3> positions(n);
  std::memcpy(positions.data(), g.bin.data() + positionView.value("byteOffset", size_t(0)) + positionAccessor.value("byteOffset", size_t(0)),
              n * sizeof(glm::vec3));
  // Appends `values` to the BIN chunk as one bufferView and accessor; returns the accessor.
  auto append = [&](const void* values, size_t bytes, int componentType, const char* type, size_t count) {
    while (g.bin.size() % 4) g.bin.push_back(0);
    const size_t at = g.bin.size();
    g.bin.insert(g.bin.end(), static_cast<const unsigned char*>(values), static_cast<const unsigned char*>(values) + bytes);
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", bytes}});
    doc["accessors"].push_back(
        {{"bufferView", doc["bufferViews"].size() - 1}, {"componentType", componentType}, {"type", type}, {"count", count}});
    return doc["accessors"].size() - 1;
  };
  std::vector<uint8_t> joints(4 * n, 0);
  std::vector<glm::vec4> weights(n, glm::vec4(1, 0, 0, 0));
  std::vector<glm::vec3> moves(n), turns(n);
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (size_t v = 0; v < n; ++v) {
    const glm::vec3& p = positions[v];
    moves[v] = 0.02f * glm::vec3(p.y, -p.x, 0.5f * p.z);
    turns[v] = 0.1f * glm::vec3(std::sin(p.x), std::cos(p.y), std::sin(p.z));
    lo = glm::min(lo, moves[v]), hi = glm::max(hi, moves[v]);
  }
  const float identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  nlohmann::json& primitive = doc["meshes"][0]["primitives"][0];
  primitive["attributes"]["JOINTS_0"] = append(joints.data(), joints.size(), 5121, "VEC4", n);
  primitive["attributes"]["WEIGHTS_0"] = append(weights.data(), n * sizeof(glm::vec4), 5126, "VEC4", n);
  const size_t moveAccessor = append(moves.data(), n * sizeof(glm::vec3), 5126, "VEC3", n);
  doc["accessors"][moveAccessor]["min"] = {lo.x, lo.y, lo.z};
  doc["accessors"][moveAccessor]["max"] = {hi.x, hi.y, hi.z};
  primitive["targets"] = nlohmann::json::array({{{"POSITION", moveAccessor},
                                                  {"NORMAL", append(turns.data(), n * sizeof(glm::vec3), 5126, "VEC3", n)}}});
  doc["meshes"][0]["weights"] = {0.5};
  doc["skins"] = nlohmann::json::array({{{"inverseBindMatrices", append(identity, sizeof identity, 5126, "MAT4", 1)},
                                         {"joints", {doc["nodes"].size()}}}});
  doc["nodes"][0]["skin"] = 0;
  doc["nodes"].push_back({{"name", "joint"}});
  const glm::dmat4 matrix = move({0.1, 0.05, 0.02}, 20.0, {0, 0, 1}, 1.0) * negated(0);
  nlohmann::json root = {{"name", "moved_root"}, {"children", {doc["nodes"].size() - 1}}};
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) root["matrix"].push_back(matrix[c][r]);
  doc["nodes"].push_back(root);
  doc["scenes"][0]["nodes"] = {0, doc["nodes"].size() - 1};
  doc["buffers"][0]["byteLength"] = g.bin.size();
  const fs::path moved = dir / "rigged_mirrored.glb";
  {
    const std::vector<unsigned char> bytes = uvp_test::makeGlb(doc, g.bin);
    std::ofstream(moved, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), long(bytes.size()));
  }
  uvp_test::checkOutputsValid({moved.string()}, dir);  // (the input itself is valid glTF)

  LoadedScene remesh;
  REQUIRE(loadScene(moved.string(), LoadOptions{}, remesh).ok());
  REQUIRE(remesh.primitives.size() == 1);
  const MeshPrimitive& r = remesh.primitives[0];
  const SurfaceIndex surface(r.positions, r.indices);
  const double size = glm::length(surface.boundsMax() - surface.boundsMin());
  std::vector<std::string> outputs;
  for (const std::string flags : {"", " -noq"}) {
    CAPTURE(flags);
    const fs::path out = dir / (std::string("out") + (flags.empty() ? "" : "_noq") + ".glb");
    REQUIRE(runCli(uvp_test::shellQuote((shared / "scene.glb").string()) + " " + uvp_test::shellQuote(moved.string()) + " -o " +
                       uvp_test::shellQuote(out.string()) + " --align --report " + uvp_test::shellQuote((dir / "report.json").string()) +
                       flags,
                   dir) == 0);
    const nlohmann::json j = nlohmann::json::parse(readText(dir / "report.json"));
    CHECK(j["alignment"]["applied"] == true);
    CHECK(j["alignment"]["mirrored"] == true);
    CHECK(std::abs(j["quality"]["share_over_1"].get<double>() - 0.0149) < 0.0025);  // (in place: 1.49%)
    LoadedScene back;
    REQUIRE(loadScene(out.string(), LoadOptions{}, back).ok());
    CHECK(back.skins.size() == 1);
    REQUIRE(back.primitives.size() == 1);
    const MeshPrimitive& o = back.primitives[0];
    CHECK(o.joints.size() == o.positions.size());
    REQUIRE(o.morphPositions.size() == 1);
    REQUIRE(o.morphNormals.size() == 1);
    size_t atVertices = 0;
    double farthest = 0.0;
    for (size_t v = 0; v < o.positions.size(); ++v) {
      farthest = std::max(farthest, std::sqrt(surface.closest(glm::dvec3(o.positions[v])).distanceSquared));
      const SurfaceHit h = surface.closest(glm::dvec3(o.positions[v]));
      for (int k = 0; k < 3; ++k) {
        const uint32_t w = r.indices[3 * size_t(h.triangle) + size_t(k)];
        // (at it, or a quantization step away, or a point the seam cut added near it: the
        // displacements vary by at most 0.03 (positions) and 0.1 (normals) per unit)
        const double apart = glm::length(glm::dvec3(o.positions[v] - r.positions[w]));
        if (apart > 1e-4 * size) continue;
        ++atVertices;
        CHECK(glm::length(glm::dvec3(o.morphPositions[0][v] - r.morphPositions[0][w])) <= 1e-6 * size + 0.05 * apart);
        const glm::dvec3 stored = glm::transpose(glm::dmat3(o.worldFromLocal)) * glm::dvec3(o.morphNormals[0][v]),
                         given = glm::transpose(glm::dmat3(r.worldFromLocal)) * glm::dvec3(r.morphNormals[0][w]);
        CHECK(glm::length(stored - given) <= 1e-6 + 0.2 * apart);
        break;
      }
    }
    CHECK(farthest < 1e-3 * size);
    CHECK(atVertices > n / 2);
    outputs.push_back(out.string());
  }
  uvp_test::checkOutputsValid(outputs, dir);
}
