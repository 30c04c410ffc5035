// Transfer quality on the real remesh pairs in ../shared/cases, for each seam/fit level, beside
// Blender's Data Transfer figures read from the cases README. Prints a Markdown table, with the
// default's share over 1 texel also at other points than the definition's (quality.h): the
// interior check (the same zone: the figure should not depend on the exact points) and the
// sub-triangle points (nearer the edges, which the definition does not sample).
//   uvp-quality-table [--refine T] [CASES_DIR]   (default: ../shared/cases next to the source tree)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cases_readme.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/quality.h"

namespace fs = std::filesystem;
using namespace uvp;

namespace {

struct Config {
  const char* name;
  Method method;
  Seams seams;
  Fit fit;
};

}  // namespace

int main(int argc, char** argv) {
  double refine = -1;
  int arg = 1;
  if (argc > 2 && std::string(argv[1]) == "--refine") {
    refine = std::atof(argv[2]);
    arg = 3;
  }
  if (argc > arg && (std::string(argv[arg]) == "--help" || std::string(argv[arg]) == "-h")) {
    std::printf("usage: uvp-quality-table [--refine TEXELS] [CASES_DIR]   (default: ../shared/cases)\n");
    return 0;
  }
  fs::path cases = argc > arg ? fs::path(argv[arg]) : fs::path(UVP_SOURCE_DIR) / ".." / "shared" / "cases";
  if (!fs::is_directory(cases)) {
    std::fprintf(stderr, "uvp-quality-table: %s: not a folder\n", cases.string().c_str());
    return 2;
  }
  const auto blender = uvp_support::readBlenderFigures(cases / "README.md");
  const Config configs[] = {
      {"paper (method paper)", Method::Paper, Seams::Off, Fit::Point},
      {"off+point", Method::Exact, Seams::Off, Fit::Point},
      {"split+point", Method::Exact, Seams::Split, Fit::Point},
      {"cut+point", Method::Exact, Seams::Cut, Fit::Point},
      {"cut+l2 (default)", Method::Exact, Seams::Cut, Fit::L2},
  };
  std::vector<fs::path> dirs;
  for (auto& e : fs::directory_iterator(cases))
    if (e.is_directory() && fs::exists(e.path() / "scene.glb")) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());

  std::printf("| case | straddling |");
  for (const Config& c : configs) std::printf(" %s >1 / p99 |", c.name);
  std::printf(" default >1 interior check / sub-triangle points | added verts / tris (default) | Blender >1 / p99 | default vs Blender |\n|---|---|");
  for (size_t i = 0; i < sizeof configs / sizeof configs[0]; ++i) std::printf("---|");
  std::printf("---|---|---|---|\n");
  int failures = 0;
  for (const fs::path& dir : dirs) {
    std::string name = dir.filename().string();
    std::printf("| %s |", name.c_str());
    bool first = true;
    double defaultShare = 0;
    std::string added, atCheckPoints;
    for (const Config& c : configs) {
      ConvertOptions o;
      o.transfer.method = c.method;
      o.transfer.seams = c.seams;
      o.transfer.fit = c.fit;
      if (refine >= 0) o.transfer.refineTexels = refine;
      ConvertResult r;
      Status st = convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), o, r);
      if (!st.ok()) {
        std::printf(" error: %s |", st.message.c_str());
        ++failures;
        continue;
      }
      if (first) {
        size_t straddling = 0, tris = 0;
        for (auto& p : r.report.primitives) {
          straddling += p.stats.straddlingTriangles;
          tris += p.stats.targetTriangles;
        }
        std::printf(" %.1f%% |", tris ? 100.0 * double(straddling) / double(tris) : 0.0);
        first = false;
      }
      TexelErrorStats q = measureTexelError(r.original, r.primitives);
      std::printf(" %.1f%% / %.1f |", 100 * q.shareOver1, q.p99);
      if (c.fit == Fit::L2) {
        defaultShare = 100 * q.shareOver1;
        size_t av = 0, at = 0;
        for (auto& p : r.report.primitives) {
          av += p.stats.verticesAddedBySeams;
          at += p.stats.trianglesAddedBySeams;
        }
        added = std::to_string(av) + " / " + std::to_string(at);
        const TexelErrorMeter meter(r.original);
        std::vector<double> interior, sub;
        for (const OutputPrimitive& p : r.primitives) {
          const std::vector<double> a = meter.errorsAt(p, interiorCheckPoints()), b = meter.errorsAt(p, subTriangleCheckPoints());
          interior.insert(interior.end(), a.begin(), a.end());
          sub.insert(sub.end(), b.begin(), b.end());
        }
        char text[64];
        std::snprintf(text, sizeof text, "%.1f%% / %.1f%%", 100 * summarizeTexelErrors(std::move(interior)).shareOver1,
                      100 * summarizeTexelErrors(std::move(sub)).shareOver1);
        atCheckPoints = text;
      }
    }
    auto it = blender.find(name);
    std::string b = it != blender.end() ? it->second.over1 + " / " + it->second.p99 : "?";
    double bShare = it != blender.end() ? 100.0 * it->second.over1Share() : 0;
    std::printf(" %s | %s | %s | %.2fx |\n", atCheckPoints.c_str(), added.c_str(), b.c_str(), bShare > 0 ? defaultShare / bShare : 0.0);
    std::fflush(stdout);
  }
  return failures ? 1 : 0;
}
