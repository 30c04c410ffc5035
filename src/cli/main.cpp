// gltf-uvpreserve: the command line. Arguments, messages and exit codes; the work is
// uvp::convertFiles. Everything it prints goes to stderr, one line per message.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <system_error>
#include <vector>

#include "uvpreserve/convert.h"
#include "uvpreserve/report.h"

#include <fstream>
#include <unistd.h>

#ifndef UVP_VERSION
#define UVP_VERSION "0.0.0"
#endif

namespace {

namespace fs = std::filesystem;
constexpr const char* kProgram = "gltf-uvpreserve";

const char* kHelp = R"(Usage: gltf-uvpreserve SCENE REMESH -o OUT [options]

Transfers the texture coordinates (TEXCOORD_0) and materials of a textured glTF scene onto a
remeshed copy of it that has no UVs, and writes the result. Inputs and output are .glb or
.gltf (the output format follows the extension of OUT).

  SCENE                  the original textured scene
  REMESH                 the remeshed scene (its UVs, if any, are replaced)
  -o, --output OUT       the file to write (required); written atomically, never half-written

Options:
  --method M             exact | paper | paper-scan (default: exact)
                           exact: closest point on the original + barycentric interpolation
                           paper: the paper's Algorithm 1 (nearest vertex, 1-ring, percentages)
                           paper-scan: Algorithm 1 with its linear nearest-vertex scan (slow)
  --seams S              cut | split | off (default: cut); how remesh triangles that straddle
                           an original UV seam are handled (exact method only)
  --fit F                l2 | point (default: l2); least-squares UV fit per region, or the
                           UV of each vertex's closest point
  --refine T             with --seams cut: split triangles whose sampled error exceeds T
                           texels along the original's surface cells, a number >= 0
                           (default: 0.5; 0 keeps the triangle count near the remesh's)
  --report FILE          write a JSON report (pairing, seam statistics, texel error per
                           output primitive, timings; schema in README.md), atomically
  --max-distance D       largest accepted distance from a remesh vertex to the original, in
                           world units, finite and >= 0 (default: 5% of the original's
                           bounding-box diagonal)
  --threads N            worker threads, an integer from 0 to 4096 (default: 0 = all
                           hardware threads)
  --pair A=B             pair the remesh node or mesh named A with the original node or mesh
                           named B (repeatable; default: pair by name, order, then geometry)
  --allow-external-uris  allow absolute URIs and URIs outside the input's folder (default: off)
  --no-optimize          skip meshoptimizer vertex cache / fetch ordering (default: optimize)
  -v, --verbose          also print the pairing, stage timings and seam statistics
  -q, --quiet            print nothing but errors (no warnings, no summary)
  -h, --help             print this help and exit
  --version              print the version and exit

Exit codes:
  0  success
  1  usage error (bad or missing options)
  2  an input cannot be read or is invalid
  3  an input uses a feature or required extension that is not supported
  4  the output cannot be written
)";

struct Args {
  std::string scene, remesh, output, report;
  uvp::ConvertOptions options;
  bool verbose = false, quiet = false, help = false, version = false;
};

int fail(uvp::ErrorKind kind, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", kProgram, message.c_str());
  return int(kind);
}

int usage(const std::string& message) {
  return fail(uvp::ErrorKind::Usage, message + " (see --help)");
}

bool parseInt(const std::string& s, long& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtol(s.c_str(), &end, 10);
  return errno == 0 && end && *end == '\0';
}

bool parseDouble(const std::string& s, double& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return errno == 0 && end && *end == '\0';
}

// Returns an empty string on success, else the usage message.
std::string parseArgs(int argc, char** argv, Args& a) {
  std::vector<std::string> positional;
  bool endOfOptions = false;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (endOfOptions || arg.size() < 2 || arg[0] != '-') {
      positional.push_back(arg);
      continue;
    }
    if (arg == "--") { endOfOptions = true; continue; }
    // --name=value is the same as --name value.
    std::string name = arg, inlineValue;
    bool hasInline = false;
    if (arg.rfind("--", 0) == 0) {
      size_t eq = arg.find('=');
      if (eq != std::string::npos) {
        name = arg.substr(0, eq);
        inlineValue = arg.substr(eq + 1);
        hasInline = true;
      }
    }
    auto value = [&](std::string& out) -> bool {
      if (hasInline) { out = inlineValue; return true; }
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    auto flag = [&]() { return !hasInline; };
    std::string v;
    if (name == "-h" || name == "--help") {
      if (!flag()) return name + " takes no value";
      a.help = true;
    } else if (name == "--version") {
      if (!flag()) return name + " takes no value";
      a.version = true;
    } else if (name == "-v" || name == "--verbose") {
      if (!flag()) return name + " takes no value";
      a.verbose = true;
    } else if (name == "-q" || name == "--quiet") {
      if (!flag()) return name + " takes no value";
      a.quiet = true;
    } else if (name == "--no-optimize") {
      if (!flag()) return name + " takes no value";
      a.options.optimize = false;
    } else if (name == "--allow-external-uris") {
      if (!flag()) return name + " takes no value";
      a.options.load.allowExternalUris = true;
    } else if (name == "-o" || name == "--output") {
      if (!value(v) || v.empty()) return name + " needs a file name";
      if (!a.output.empty()) return "only one output (-o) may be given";
      a.output = v;
    } else if (name == "--method") {
      if (!value(v)) return name + " needs a value: exact, paper or paper-scan";
      if (v == "exact") a.options.transfer.method = uvp::Method::Exact;
      else if (v == "paper") a.options.transfer.method = uvp::Method::Paper;
      else if (v == "paper-scan") a.options.transfer.method = uvp::Method::PaperLinearScan;
      else return "--method '" + v + "': expected exact, paper or paper-scan";
    } else if (name == "--seams") {
      if (!value(v)) return name + " needs a value: cut, split or off";
      if (v == "cut") a.options.transfer.seams = uvp::Seams::Cut;
      else if (v == "split") a.options.transfer.seams = uvp::Seams::Split;
      else if (v == "off") a.options.transfer.seams = uvp::Seams::Off;
      else return "--seams '" + v + "': expected cut, split or off";
    } else if (name == "--fit") {
      if (!value(v)) return name + " needs a value: l2 or point";
      if (v == "l2") a.options.transfer.fit = uvp::Fit::L2;
      else if (v == "point") a.options.transfer.fit = uvp::Fit::Point;
      else return "--fit '" + v + "': expected l2 or point";
    } else if (name == "--refine") {
      double d = 0;
      if (!value(v)) return name + " needs a tolerance in texels";
      if (!parseDouble(v, d) || !std::isfinite(d) || d < 0) return "--refine '" + v + "': expected a finite number >= 0";
      a.options.transfer.refineTexels = d;
    } else if (name == "--report") {
      if (!value(v) || v.empty()) return name + " needs a file name";
      a.report = v;
    } else if (name == "--max-distance") {
      double d = 0;
      if (!value(v)) return name + " needs a distance";
      if (!parseDouble(v, d) || !std::isfinite(d) || d < 0)
        return "--max-distance '" + v + "': expected a finite number >= 0";
      a.options.transfer.maxDistance = d;
    } else if (name == "--threads") {
      long n = 0;
      if (!value(v)) return name + " needs a count";
      if (!parseInt(v, n) || n < 0 || n > 4096) return "--threads '" + v + "': expected an integer from 0 to 4096";
      a.options.transfer.threads = int(n);
    } else if (name == "--pair") {
      if (!value(v)) return name + " needs REMESH_NAME=ORIGINAL_NAME";
      size_t eq = v.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == v.size())
        return "--pair '" + v + "': expected REMESH_NAME=ORIGINAL_NAME";
      a.options.pairing.explicitPairs.emplace_back(v.substr(0, eq), v.substr(eq + 1));
    } else {
      return "unknown option '" + arg + "'";
    }
  }
  if (a.help || a.version) return "";
  if (a.verbose && a.quiet) return "-v and -q cannot be combined";
  if (positional.size() < 2) return "expected SCENE and REMESH";
  if (positional.size() > 2) return "unexpected argument '" + positional[2] + "'";
  a.scene = positional[0];
  a.remesh = positional[1];
  if (a.output.empty()) return "missing -o OUT";
  return "";
}

// True when the two paths name the same file (or would, once created).
bool samePath(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  fs::path pa = fs::weakly_canonical(a, ec);
  if (ec) return false;
  fs::path pb = fs::weakly_canonical(b, ec);
  return !ec && pa == pb;
}

std::string fileSize(const std::string& path) {
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  if (ec) return "?";
  char buf[32];
  if (bytes < 1000) std::snprintf(buf, sizeof buf, "%ju B", uintmax_t(bytes));
  else if (bytes < 1000 * 1000) std::snprintf(buf, sizeof buf, "%.1f KB", double(bytes) / 1e3);
  else std::snprintf(buf, sizeof buf, "%.1f MB", double(bytes) / 1e6);
  return buf;
}

std::string plural(size_t n, const char* word) {
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

void printVerbose(const Args& a, const uvp::ConvertReport& r) {
  for (const auto& p : r.primitives) {
    std::string line = "remesh " + p.remeshLabel + " <- ";
    if (p.originals.empty()) line += "nothing";
    for (size_t i = 0; i < p.originals.size(); ++i) line += (i ? ", " : "") + p.originals[i];
    line += std::string(" (") + uvp::pairingRuleName(p.rule) + ")";
    if (p.outputPrimitives != 1) line += ", " + plural(p.outputPrimitives, "output primitive");
    std::fprintf(stderr, "%s\n", line.c_str());
    const auto& s = p.stats;
    std::fprintf(stderr,
                 "  %zu -> %zu vertices, %zu -> %zu triangles; seams added %zu vertices, %zu triangles; "
                 "%zu straddling triangles, %zu unmatched corners; distance mean %.6g, max %.6g\n",
                 s.targetVertices, s.outputVertices, s.targetTriangles, s.outputTriangles,
                 s.verticesAddedBySeams, s.trianglesAddedBySeams, s.straddlingTriangles, s.unmatchedCorners,
                 s.meanDistance, s.maxDistance);
    if (r.qualityMeasured)
      std::fprintf(stderr, "  texel error: median %.3f, p90 %.3f, p99 %.3f, max %.3f; %.2f%% over 1, %.2f%% over 10\n",
                   p.quality.median, p.quality.p90, p.quality.p99, p.quality.max, 100 * p.quality.shareOver1,
                   100 * p.quality.shareOver10);
  }
  const auto& t = r.times;
  std::fprintf(stderr,
               "times: load %.3f s, pair %.3f s, transfer %.3f s, optimize %.3f s, quality %.3f s, write %.3f s, "
               "total %.3f s\n",
               t.load, t.pair, t.transfer, t.optimize, t.quality, t.write, t.total);
  for (const auto& f : r.filesRead) std::fprintf(stderr, "read %s\n", f.c_str());
  (void)a;
}

int run(int argc, char** argv) {
  Args a;
  if (std::string err = parseArgs(argc, argv, a); !err.empty()) return usage(err);
  if (a.help) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (a.version) {
    std::printf("%s %s\n", kProgram, UVP_VERSION);
    return 0;
  }
  if (samePath(a.output, a.scene) || samePath(a.output, a.remesh))
    return usage("the output '" + a.output + "' would overwrite an input");
  if (!a.report.empty() && (samePath(a.report, a.scene) || samePath(a.report, a.remesh) || samePath(a.report, a.output)))
    return usage("the report '" + a.report + "' would overwrite an input or the output");

  uvp::ConvertReport report;
  const uvp::Status status = uvp::convertFiles(a.scene, a.remesh, a.output, a.options, report);
  if (!a.quiet)
    for (const auto& w : report.warnings) std::fprintf(stderr, "%s: warning: %s\n", kProgram, w.c_str());
  if (!status) return fail(status.kind, status.message);
  if (!a.report.empty()) {
    // Written like the output: to a temporary file, then renamed.
    const std::string tmp = a.report + ".tmp-" + std::to_string(getpid());
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << uvp::reportToJson(report, {a.scene, a.remesh, a.output});
      out.close();
      if (!out) {
        std::remove(tmp.c_str());
        return fail(uvp::ErrorKind::OutputFailed, a.report + ": cannot write the report");
      }
    }
    if (std::rename(tmp.c_str(), a.report.c_str()) != 0) {
      std::remove(tmp.c_str());
      return fail(uvp::ErrorKind::OutputFailed, a.report + ": cannot write the report");
    }
  }
  if (a.quiet) return 0;

  if (a.verbose) printVerbose(a, report);
  std::string prims = report.primitives.size() == report.outputPrimitives
                          ? plural(report.outputPrimitives, "primitive")
                          : std::to_string(report.primitives.size()) + " -> " +
                                plural(report.outputPrimitives, "primitive");
  char quality[64] = "";
  if (report.qualityMeasured)
    std::snprintf(quality, sizeof quality, ", p99 %.2f texel", report.quality.p99);
  std::fprintf(stderr, "%s (%s) + %s (%s) -> %s (%s): %s, %zu -> %zu vertices%s, %.2f s\n",
               a.scene.c_str(), fileSize(a.scene).c_str(), a.remesh.c_str(), fileSize(a.remesh).c_str(),
               a.output.c_str(), fileSize(a.output).c_str(), prims.c_str(), report.inputVertices,
               report.outputVertices, quality, report.times.total);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: out of memory\n", kProgram);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", kProgram, e.what());
  }
  return int(uvp::ErrorKind::InvalidInput);
}
