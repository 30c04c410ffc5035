// The --report JSON: its schema (README.md, "Report") and that its figures are the run's.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace fs = std::filesystem;

TEST_CASE("report: the JSON report follows the documented schema") {
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  REQUIRE(fs::exists(assets / "sample_scene.glb"));
  const fs::path dir = fs::current_path() / "test-tmp" / "report";
  fs::create_directories(dir);
  const fs::path out = dir / "out.glb", report = dir / "report.json";
  fs::remove(report);
  std::string cmd = std::string("\"") + UVP_CLI + "\" \"" + (assets / "sample_scene.glb").string() + "\" \"" +
                    (assets / "sample_remesh.glb").string() + "\" -o \"" + out.string() + "\" -q --report \"" +
                    report.string() + "\"";
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::ifstream in(report);
  nlohmann::json j = nlohmann::json::parse(in);
  CHECK(j["schema"] == "gltf-uvpreserve-report/1");
  for (const char* f : {"scene", "remesh", "output"}) {
    CHECK(j[f]["path"].is_string());
    CHECK(j[f]["bytes"].get<uint64_t>() > 0);
  }
  CHECK(j["output"]["bytes"].get<uint64_t>() == fs::file_size(out));
  CHECK(j["input_vertices"] == 2402);
  auto checkQuality = [](const nlohmann::json& q) {
    for (const char* k : {"samples", "median", "p90", "p99", "max", "share_over_1", "share_over_10"}) CHECK(q.contains(k));
    CHECK(q["median"].get<double>() <= q["p90"].get<double>());
    CHECK(q["p90"].get<double>() <= q["p99"].get<double>());
    CHECK(q["p99"].get<double>() <= q["max"].get<double>());
    CHECK(q["share_over_10"].get<double>() <= q["share_over_1"].get<double>());
  };
  checkQuality(j["quality"]);
  REQUIRE(j["primitives"].size() == 1);
  const auto& p = j["primitives"][0];
  CHECK(p["pairing"] == "name");
  CHECK(p["originals_joined"] == 0);  // (a merged scene joined under one name: test_convert.cpp)
  CHECK(p["vertices_in"] == 2402);
  CHECK(p["triangles_in"] == 4800);
  CHECK(p["vertices_out"].get<size_t>() == p["vertices_in"].get<size_t>() + p["vertices_added_by_seams"].get<size_t>());
  CHECK(p["straddling_share"].get<double>() > 0.0);
  CHECK(p["straddling_share"].get<double>() < 1.0);
  CHECK(p["unmatched_corners"] == 0);
  REQUIRE(p.contains("triangles_moved_by_region_vote"));
  CHECK(p["triangles_moved_by_region_vote"].get<size_t>() <= p["triangles_out"].get<size_t>());
  CHECK(p["distance"]["max"].get<double>() >= p["distance"]["mean"].get<double>());
  CHECK(p["winding_reversed"] == false);  // (the sample faces outward; an inside-out one: test_bad_input.cpp)
  CHECK(p["normals_reversed"] == false);
  checkQuality(p["quality"]);
  REQUIRE(p["outputs"].size() == 1);
  CHECK(p["outputs"][0]["material_name"] == "leather");
  CHECK(p["outputs"][0]["quality"]["samples"].get<size_t>() == 4 * p["outputs"][0]["measured_triangles"].get<size_t>());
  // The file holds at most the measured triangles: the stored weld only drops collapsed ones.
  CHECK(p["outputs"][0]["triangles"].get<size_t>() <= p["outputs"][0]["measured_triangles"].get<size_t>());
  CHECK(p["outputs"][0]["triangles"].get<size_t>() * 100 >= p["outputs"][0]["measured_triangles"].get<size_t>() * 95);
  CHECK(j["output_vertices"] == p["outputs"][0]["vertices"]);
  for (const char* k : {"load", "pair", "transfer", "optimize", "quality", "write", "total"})
    CHECK(j["seconds"][k].get<double>() >= 0.0);
  CHECK(j["files_read"].size() == 2);
}

TEST_CASE("cli: -q (where the texel error is not measured) writes the same bytes as a run that reports it") {
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  const fs::path dir = fs::current_path() / "test-tmp" / "quiet";
  fs::create_directories(dir);
  auto run = [&](const fs::path& out, const std::string& flags) {
    const std::string cmd = std::string("\"") + UVP_CLI + "\" \"" + (assets / "sample_scene.glb").string() + "\" \"" +
                            (assets / "sample_remesh.glb").string() + "\" -o \"" + out.string() + "\" " + flags +
                            " 2> \"" + (dir / "stderr.txt").string() + "\"";
    return std::system(cmd.c_str());
  };
  REQUIRE(run(dir / "quiet.glb", "-q") == 0);
  REQUIRE(run(dir / "reported.glb", "-v") == 0);
  std::ifstream a(dir / "quiet.glb", std::ios::binary), b(dir / "reported.glb", std::ios::binary);
  const std::string quiet((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string reported((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  CHECK(quiet.size() > 1000);
  CHECK(quiet == reported);
  // The -v run did measure it (its summary line carries the p99).
  std::ifstream err(dir / "stderr.txt");
  const std::string log((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  CHECK(log.find("p99") != std::string::npos);
}
