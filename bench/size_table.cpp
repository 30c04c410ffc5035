// Output size and GPU efficiency per shared case, next to gltfpack (issue 4).
//
//   build/uvp-size-table [CASES_DIR]      (default: ../shared/cases; needs node and
//                                          tools/node_modules/gltfpack: npm ci --prefix tools)
//
// For every case: our output with the default settings (quantized), -noq and -c; our
// unoptimized output (--no-optimize -noq) run through gltfpack (default, -noq, -c); sizes in
// bytes, and vertex-cache ACMR (meshopt_analyzeVertexCache, 16-entry FIFO) and overdraw
// (meshopt_analyzeOverdraw) of the geometry as our loader reads it back: before optimization
// (the --no-optimize output), after (ours) and gltfpack's. Triangle-weighted over every
// primitive of the scene. Prints two Markdown tables.
//
// Matching settings. Our default UV bits follow the texture (1/8 texel of the largest texture a
// material samples: 13 bits for the 2048 textures here), gltfpack's default is 12, and a bit per
// component is worth about 4% of the UV stream. So the -c comparison is made at equal settings
// both ways: ours -c -vt 12 against gltfpack -c (both 12), and our default -c against gltfpack
// -c -vt B, where B is the most bits our file uses for any material (read back from its UVs:
// the largest stored code is 2^bits - 1). The goals count those two. A last column shows ours
// with --overdraw 0 (the vertex-cache order alone, as gltfpack orders), to separate what the
// overdraw pass costs from the rest.
//
// Our -c stores normals through the octahedral filter at bits as precise as x/y/z normals at -vn
// (9 for 8); gltfpack does that only at -cc (at the -vn bits themselves, so coarser: 8-bit
// octahedral is off by up to 0.72 degrees, 8-bit x/y/z by 0.38, 9-bit octahedral by 0.31), where it
// also orders triangles for the index codec rather than the vertex cache. The last two columns
// set ours -c -vt 12 against gltfpack -cc (12): beyond the goal, which is -c against -c.
//
// A third table sets the vertex work beside the goal's ACMR: triangles, zero-area triangles and
// vertices transformed (ACMR x triangles) of both default outputs and of ours with --overdraw 0.
// Our writer drops the triangles quantization collapses; gltfpack keeps them (at zero area), so
// its ACMR divides by more triangles for the same work.
//
// A fourth table is Draco (--draco, KHR_draco_mesh_compression), next to gltf-transform's
// `draco` at its defaults (tools/draco.mjs: Google's encoder, edgebreaker at speed 5, positions
// 14 bits, UVs 12, normals 10) run on the same unoptimized output: ours at our defaults (UVs to
// 1/8 texel, normals 9-bit octahedral) and at -vt 12, with the vertex counts edgebreaker leaves.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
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
  // The vertex shader's work: the vertices the 16-entry FIFO transforms (ACMR x triangles,
  // summed over primitives), the triangles, and those of zero area (all corners on one line,
  // exactly, in the file's own precision: they draw nothing).
  double transforms = 0;
  size_t triangles = 0, zeroArea = 0;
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
    e.transforms += double(m.transformed);
    e.triangles += m.triangles;
    for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
      const glm::vec3 &a = p.positions[p.indices[t]], &b = p.positions[p.indices[t + 1]], &c = p.positions[p.indices[t + 2]];
      const glm::vec3 n = glm::cross(b - a, c - a);
      e.zeroArea += n.x == 0.0f && n.y == 0.0f && n.z == 0.0f;
    }
    triangles += double(m.triangles);
  }
  if (triangles > 0) {
    e.acmr /= triangles;
    e.overdraw /= triangles;
    e.ok = true;
  }
  return e;
}

// Vertices over every primitive of a file as our loader reads it (0 when it does not load).
size_t vertexCount(const std::string& path) {
  uvp::LoadedScene scene;
  if (!uvp::loadScene(path, {}, scene).ok()) return 0;
  size_t n = 0;
  for (const uvp::MeshPrimitive& p : scene.primitives) n += p.positions.size();
  return n;
}

// The UV bits of a quantized output: the most any primitive uses (its largest stored code is
// 2^bits - 1, the quantization maps the top of the UV range there); 0 when UVs are floats.
int uvBitsOf(const std::string& path) {
  uvp::LoadedScene scene;
  if (!uvp::loadScene(path, {}, scene).ok()) return 0;
  int bits = 0;
  for (const uvp::MeshPrimitive& p : scene.primitives) {
    double top = 0;
    for (const glm::vec2& uv : p.uvs) top = std::max({top, double(uv.x), double(uv.y)});
    const long code = std::lround(top * 65535.0);
    if (top > 1.0 || code <= 0) continue;  // floats, not normalized integers
    int b = 1;
    while (b < 16 && (1L << b) - 1 < code) ++b;
    bits = std::max(bits, b);
  }
  return bits;
}

std::string size(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? "-" : std::to_string(n);
}

// a / b of two sizes as printed ("-": missing).
std::string ratio(const std::string& a, const std::string& b) {
  if (a == "-" || b == "-") return std::string("-");
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", std::stod(a) / std::stod(b));
  return std::string(buf);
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
  if (argc > 2 || (argc == 2 && argv[1][0] == '-')) {
    std::fprintf(argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") ? stdout : stderr,
                 "usage: uvp-size-table [CASES_DIR]   (default: ../shared/cases; needs tools/node_modules/gltfpack)\n");
    return argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") ? 0 : 1;
  }
  const fs::path cases = argc > 1 ? fs::path(argv[1]) : source / ".." / "shared" / "cases";
  if (!fs::is_directory(cases)) {
    std::fprintf(stderr, "uvp-size-table: %s: not a folder\n", cases.string().c_str());
    return 2;
  }
  const fs::path cli = fs::path(argv[0]).parent_path() / "gltf-uvpreserve";
  const fs::path gltfpack = source / "tools" / "node_modules" / "gltfpack" / "cli.js";
  const fs::path dracoTool = source / "tools" / "draco.mjs";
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
  struct Matched {
    std::string name;
    int bits = 0;
    std::string ours12, theirs12, oursB, theirsB;
    Efficiency acmrOurs12, acmrTheirs12, acmrOursB, acmrTheirsB, acmrOff12;
    std::string off12;  // ours -c -vt 12 --overdraw 0
    std::string theirsCc12;  // gltfpack -cc
    Efficiency after, theirs, off;  // the default outputs (ours, gltfpack's) and ours with --overdraw 0
    bool smaller12 = false, smallerB = false;
    // Draco: ours (default, -vt 12), gltf-transform's on the unoptimized output; vertices read back.
    std::string draco, draco12, theirsDraco;
    size_t dracoVertices = 0, defaultVertices = 0;
  };
  std::vector<Matched> matched;
  size_t cNotLarger = 0, acmrNotWorse = 0, acmrMatched = 0, counted = 0, ccNotLarger = 0;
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
    const fs::path c12 = ours("c_vt12", "-c -vt 12");
    const fs::path c12off = ours("c_vt12_od0", "-c -vt 12 --overdraw 0");
    const fs::path od0 = ours("od0", "--overdraw 0");
    auto pack = [&](const std::string& tag, const std::string& flags) {
      const fs::path o = out / (name + "_gltfpack_" + tag + ".glb");
      fs::remove(o);
      run("node " + quote(gltfpack.string()) + " -i " + quote(raw.string()) + " -o " + quote(o.string()) + " " + flags);
      return o;
    };
    const fs::path gq = pack("q", ""), gnoq = pack("noq", "-noq"), gc = pack("c", "-c"), gcc = pack("cc", "-cc");
    const int bits = uvBitsOf(q.string());
    const fs::path gcB = bits > 0 ? pack("c_vt" + std::to_string(bits), "-c -vt " + std::to_string(bits)) : fs::path();
    const Efficiency before = measure(raw.string()), after = measure(q.string()), theirs = measure(gq.string());
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", name.c_str(), size(q).c_str(),
                size(noq).c_str(), size(c).c_str(), size(gq).c_str(), size(gnoq).c_str(), size(gc).c_str(),
                fmt(before.acmr, before.ok).c_str(), fmt(after.acmr, after.ok).c_str(), fmt(theirs.acmr, theirs.ok).c_str(),
                fmt(before.overdraw, before.ok).c_str(), fmt(after.overdraw, after.ok).c_str(),
                fmt(theirs.overdraw, theirs.ok).c_str());
    std::fflush(stdout);
    std::error_code ec;
    Matched m;
    m.name = name;
    m.bits = bits;
    m.ours12 = size(c12);
    m.theirs12 = size(gc);
    m.oursB = size(c);
    m.theirsB = bits > 0 ? size(gcB) : "-";
    m.acmrOurs12 = measure(c12.string());
    m.off12 = size(c12off);
    m.theirsCc12 = size(gcc);
    m.acmrOff12 = measure(c12off.string());
    m.after = after;
    m.theirs = theirs;
    m.off = measure(od0.string());
    m.acmrTheirs12 = measure(gc.string());
    m.acmrOursB = measure(c.string());
    if (bits > 0) m.acmrTheirsB = measure(gcB.string());
    if (fs::exists(c12) && fs::exists(gc) && (bits <= 0 || fs::exists(gcB)) && after.ok && theirs.ok) {
      ++counted;
      m.smaller12 = fs::file_size(c12, ec) <= fs::file_size(gc, ec);
      m.smallerB = bits > 0 && fs::file_size(c, ec) <= fs::file_size(gcB, ec);
      cNotLarger += m.smaller12 && m.smallerB;
      ccNotLarger += fs::exists(gcc) && fs::file_size(c12, ec) <= fs::file_size(gcc, ec);
      acmrNotWorse += after.acmr <= theirs.acmr + 1e-9;
      acmrMatched += m.acmrOurs12.acmr <= m.acmrTheirs12.acmr + 1e-9 && m.acmrOursB.acmr <= m.acmrTheirsB.acmr + 1e-9;
    }
    const fs::path d = ours("draco", "--draco"), d12 = ours("draco_vt12", "--draco -vt 12");
    const fs::path gd = out / (name + "_gltf-transform_draco.glb");
    fs::remove(gd);
    run("node " + quote(dracoTool.string()) + " " + quote(raw.string()) + " " + quote(gd.string()));
    m.draco = size(d);
    m.draco12 = size(d12);
    m.theirsDraco = size(gd);
    m.dracoVertices = vertexCount(d.string());
    m.defaultVertices = vertexCount(q.string());
    matched.push_back(m);
  }
  std::printf("\n| case | ours -c -vt 12 | gltfpack -c (12) | ours / gltfpack | ACMR ours / gltfpack (12) | our UV bits B | ours -c (B) | gltfpack -c -vt B | ours / gltfpack | ACMR ours / gltfpack (B) | ours -c -vt 12 --overdraw 0 | / gltfpack -c | its ACMR | gltfpack -cc (12) | ours -c -vt 12 / gltfpack -cc |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Matched& m : matched) {
    const std::string acmr12 = fmt(m.acmrOurs12.acmr, m.acmrOurs12.ok) + " / " + fmt(m.acmrTheirs12.acmr, m.acmrTheirs12.ok);
    const std::string acmrB = fmt(m.acmrOursB.acmr, m.acmrOursB.ok) + " / " + fmt(m.acmrTheirsB.acmr, m.acmrTheirsB.ok);
    std::printf("| %s | %s | %s | %s | %s | %d | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", m.name.c_str(), m.ours12.c_str(),
                m.theirs12.c_str(), ratio(m.ours12, m.theirs12).c_str(), acmr12.c_str(), m.bits, m.oursB.c_str(),
                m.theirsB.c_str(), ratio(m.oursB, m.theirsB).c_str(), acmrB.c_str(), m.off12.c_str(),
                ratio(m.off12, m.theirs12).c_str(), fmt(m.acmrOff12.acmr, m.acmrOff12.ok).c_str(), m.theirsCc12.c_str(),
                ratio(m.ours12, m.theirsCc12).c_str());
  }
  // Beside the goal (which is ACMR as defined): ACMR divides the transformed vertices by the
  // triangles, and our writer drops the triangles that quantization collapses (corners merged
  // into one vertex) where gltfpack keeps them, at zero area: fewer triangles raise our ACMR for
  // the same vertex work. The vertex work itself, and the triangle counts, side by side.
  std::printf("\n| case | triangles ours / gltfpack | zero-area triangles ours / gltfpack | vertices transformed: ours | "
              "ours --overdraw 0 | gltfpack | ours / gltfpack | ours --overdraw 0 / gltfpack |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  size_t workNotMore = 0, workOffNotMore = 0, workCounted = 0;
  for (const Matched& m : matched) {
    if (!m.after.ok || !m.theirs.ok || !m.off.ok) {
      std::printf("| %s | - | - | - | - | - | - | - |\n", m.name.c_str());
      continue;
    }
    ++workCounted;
    workNotMore += m.after.transforms <= m.theirs.transforms;
    workOffNotMore += m.off.transforms <= m.theirs.transforms;
    std::printf("| %s | %zu / %zu | %zu / %zu | %.0f | %.0f | %.0f | %.4f | %.4f |\n", m.name.c_str(), m.after.triangles,
                m.theirs.triangles, m.after.zeroArea, m.theirs.zeroArea, m.after.transforms, m.off.transforms,
                m.theirs.transforms, m.after.transforms / m.theirs.transforms, m.off.transforms / m.theirs.transforms);
  }
  std::printf("\nvertices transformed (ACMR x triangles, 16-entry FIFO) no more than gltfpack's: %zu of %zu as we "
              "write by default, %zu of %zu with --overdraw 0 (beside the goal, which compares ACMR)\n",
              workNotMore, workCounted, workOffNotMore, workCounted);
  std::printf("\n| case | ours --draco | ours --draco -vt 12 | gltf-transform draco (12) | ours / gltf-transform | ours -vt 12 / gltf-transform | ours -c | --draco / -c | vertices --draco / default |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  size_t dracoNotLarger = 0, draco12NotLarger = 0, dracoCounted = 0;
  for (const Matched& m : matched) {
    if (m.draco != "-" && m.draco12 != "-" && m.theirsDraco != "-") {
      ++dracoCounted;
      dracoNotLarger += std::stod(m.draco) <= std::stod(m.theirsDraco);
      draco12NotLarger += std::stod(m.draco12) <= std::stod(m.theirsDraco);
    }
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %zu / %zu |\n", m.name.c_str(), m.draco.c_str(), m.draco12.c_str(),
                m.theirsDraco.c_str(), ratio(m.draco, m.theirsDraco).c_str(), ratio(m.draco12, m.theirsDraco).c_str(),
                m.oursB.c_str(), ratio(m.draco, m.oursB).c_str(), m.dracoVertices, m.defaultVertices);
  }
  std::printf("\n--draco no larger than gltf-transform draco on our unoptimized output: %zu of %zu at our defaults, "
              "%zu of %zu at -vt 12 (its UV bits)\n",
              dracoNotLarger, dracoCounted, draco12NotLarger, dracoCounted);

  std::printf("\n-c no larger than gltfpack -c at matching UV bits (both ways): %zu of %zu; ACMR no worse than gltfpack: "
              "%zu of %zu at each one's defaults, %zu of %zu at matching UV bits (both ways); beyond the goal, "
              "-c -vt 12 no larger than gltfpack -cc: %zu of %zu\n",
              cNotLarger, counted, acmrNotWorse, counted, acmrMatched, counted, ccNotLarger, counted);
  return 0;
}
