// Output size and GPU efficiency per shared case, next to gltfpack (issue 4).
//
//   build/uvp-size-table [CASES_DIR]      (default: ../shared/cases; needs node and
//                                          tools/node_modules/gltfpack: npm ci --prefix tools)
//
// For every case: our output with the default settings (quantized), -noq and -c; our
// unoptimized output (--no-optimize -noq) run through gltfpack with matching settings (default,
// -noq, -c); sizes in bytes, and vertex-cache ACMR (meshopt_analyzeVertexCache, 16-entry FIFO)
// and overdraw (meshopt_analyzeOverdraw) of the geometry as our loader reads it back: before
// optimization (the --no-optimize output), after (ours) and gltfpack's. Triangle-weighted over
// every primitive of the scene. Prints a Markdown table.
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "optimize.h"
#include "uvpreserve/gltf.h"

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool run(const std::string& cmd) {
  const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
  return rc != -1 && WIFEXITED(rc) && WEXITSTATUS(rc) == 0;
}

struct Efficiency {
  double acmr = 0, overdraw = 0;
  bool ok = false;
};

Efficiency measure(const std::string& path) {
  Efficiency e;
  uvp::LoadedScene scene;
  if (!uvp::loadScene(path, {}, scene).ok()) return e;
  double triangles = 0;
  for (const uvp::MeshPrimitive& p : scene.primitives) {
    const uvp::detail::MeshEfficiency m = uvp::detail::analyzeEfficiency(p.positions, p.indices);
    e.acmr += m.acmr * double(m.triangles);
    e.overdraw += m.overdraw * double(m.triangles);
    triangles += double(m.triangles);
  }
  if (triangles > 0) {
    e.acmr /= triangles;
    e.overdraw /= triangles;
    e.ok = true;
  }
  return e;
}

std::string size(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? "-" : std::to_string(n);
}

std::string fmt(double v, bool ok) {
  if (!ok) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path source(UVP_SOURCE_DIR);
  const fs::path cases = argc > 1 ? fs::path(argv[1]) : source / ".." / "shared" / "cases";
  const fs::path cli = fs::path(argv[0]).parent_path() / "gltf-uvpreserve";
  const fs::path gltfpack = source / "tools" / "node_modules" / "gltfpack" / "cli.js";
  if (!fs::exists(gltfpack)) {
    std::fprintf(stderr, "uvp-size-table: %s is missing: run `npm ci --prefix tools`\n", gltfpack.string().c_str());
    return 2;
  }
  const fs::path out = fs::temp_directory_path() / "uvp-size-table";
  fs::create_directories(out);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(cases))
    if (fs::exists(e.path() / "scene.glb") && fs::exists(e.path() / "remesh.glb")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());

  std::printf("| case | ours | ours -noq | ours -c | gltfpack | gltfpack -noq | gltfpack -c | ACMR before | ACMR ours | ACMR gltfpack | overdraw before | overdraw ours | overdraw gltfpack |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  size_t cNotLarger = 0, acmrNotWorse = 0, counted = 0;
  for (const std::string& name : names) {
    const fs::path dir = cases / name;
    const std::string in = quote((dir / "scene.glb").string()) + " " + quote((dir / "remesh.glb").string());
    auto ours = [&](const std::string& tag, const std::string& flags) {
      const fs::path o = out / (name + "_" + tag + ".glb");
      fs::remove(o);
      run(quote(cli.string()) + " " + in + " -o " + quote(o.string()) + " -q " + flags);
      return o;
    };
    const fs::path q = ours("q", ""), noq = ours("noq", "-noq"), c = ours("c", "-c"), raw = ours("raw", "--no-optimize -noq");
    auto pack = [&](const std::string& tag, const std::string& flags) {
      const fs::path o = out / (name + "_gltfpack_" + tag + ".glb");
      fs::remove(o);
      run("node " + quote(gltfpack.string()) + " -i " + quote(raw.string()) + " -o " + quote(o.string()) + " " + flags);
      return o;
    };
    const fs::path gq = pack("q", ""), gnoq = pack("noq", "-noq"), gc = pack("c", "-c");
    const Efficiency before = measure(raw.string()), after = measure(q.string()), theirs = measure(gq.string());
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", name.c_str(), size(q).c_str(),
                size(noq).c_str(), size(c).c_str(), size(gq).c_str(), size(gnoq).c_str(), size(gc).c_str(),
                fmt(before.acmr, before.ok).c_str(), fmt(after.acmr, after.ok).c_str(), fmt(theirs.acmr, theirs.ok).c_str(),
                fmt(before.overdraw, before.ok).c_str(), fmt(after.overdraw, after.ok).c_str(),
                fmt(theirs.overdraw, theirs.ok).c_str());
    std::fflush(stdout);
    std::error_code ec;
    if (fs::exists(c) && fs::exists(gc) && after.ok && theirs.ok) {
      ++counted;
      cNotLarger += fs::file_size(c, ec) <= fs::file_size(gc, ec);
      acmrNotWorse += after.acmr <= theirs.acmr + 1e-9;
    }
  }
  std::printf("\n-c no larger than gltfpack -c: %zu of %zu; ACMR no worse than gltfpack: %zu of %zu\n", cNotLarger, counted,
              acmrNotWorse, counted);
  return 0;
}
