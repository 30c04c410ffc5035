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
#include "uvpreserve/preview.h"
#include "uvpreserve/report.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <unistd.h>

#if defined(__GLIBC__) && defined(__linux__)
#include <malloc.h>
#include <sys/mman.h>
#define UVP_TUNE_MALLOC 1
#endif

#ifndef UVP_VERSION
#define UVP_VERSION "0.0.0"
#endif

namespace {

namespace fs = std::filesystem;
constexpr const char* kProgram = "gltf-uvpreserve";

const char* kHelp = R"(Usage: gltf-uvpreserve SCENE REMESH -o OUT [options]

Transfers the texture coordinates (TEXCOORD_0) and materials of a textured glTF scene onto a
remeshed copy of it that has no UVs, and writes the result. Inputs and output are .glb or
.gltf (the output format follows the extension of OUT), Draco- or meshopt-compressed inputs
included; an input may also be a Wavefront .obj (with its MTL colours and textures: a scan's
OBJ + MTL + JPEG) or a .ply, as remeshers write (polygons triangulated).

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
                           (default: 0.25; 0 keeps the triangle count near the remesh's),
                           plus the rounding of an original whose UVs were quantized
  --watertight           with --seams cut: split triangles at the T-junctions the cut and the
                           refinement leave, so a closed remesh stays closed (no cracks for a
                           rasterizer, booleans or 3D printing); the same UVs are drawn, with
                           a few percent more triangles (default: off)
  --align                when the remesh lies off the original (another up axis, unit,
                           mirror or placement), lay it on the original first: quarter turns,
                           mirrors, scale and move, refined by ICP; the output stays where the
                           remesh lies
                           (default: off; a remesh lying on the original is left as it is)
  --report FILE          write a JSON report (pairing, seam statistics, texel error per
                           output primitive, timings; schema in README.md), atomically
  --depfile FILE         write a Make dependency file, "OUT: SCENE REMESH ..." naming every
                           file read (inputs, external buffers and images), atomically
  --preview FILE.png     write a PNG of the first material's base-colour texture with the
                           output's UV triangles over it, green (0) to red (1 texel or more)
                           by texel error, chart boundaries dark, the original's UVs faint
  --max-distance D       largest accepted distance from a remesh vertex to the original, in
                           world units, finite and >= 0 (default: 5% of the original's
                           bounding-box diagonal)
  --threads N            worker threads, an integer from 0 to 4096 (default: 0 = all
                           hardware threads)
  --pair A=B             pair the remesh node or mesh named A with the original node or mesh
                           named B (repeatable; default: pair by name, order, then geometry)
  --allow-external-uris  allow absolute URIs and URIs outside the input's folder (default: off)
  --no-optimize          skip meshoptimizer vertex welding, cache / overdraw / fetch ordering
                           (default: optimize)
  --overdraw T           overdraw ordering may cost at most this factor of vertex-cache
                           efficiency: 0 (off: the vertex-cache order, smallest -c output) or
                           a number from 1 to 3 (default: 1.05)
  --normals M            keep | compute (default: keep): keep the remesh's normals (smooth
                           area-weighted normals are computed when it has none), or always
                           compute them
  -noq                   no quantization: float positions, normals and UVs (default: quantize
                           with KHR_mesh_quantization, like gltfpack)
  -vp N                  position bits, an integer from 1 to 16 (default: 14)
  -vt N                  UV bits, an integer from 1 to 16 (default: the fewest whose step is
                           at most 1/8 texel of the material's largest texture; floats when
                           that needs more than 16)
  -vn N                  normal bits, an integer from 1 to 16 (default: 8)
  -c                     compress vertex and index buffers (EXT_meshopt_compression;
                           normals through its octahedral filter, as precise as -vn)
  --draco                compress geometry with Draco (KHR_draco_mesh_compression) instead,
                           for viewers without EXT_meshopt_compression (Android Scene
                           Viewer, some engine importers); Draco quantizes as -vp, -vt and
                           -vn say (colours 10 bits), losslessly with -noq; float accessors
  -v, --verbose          also print the pairing, stage timings and seam statistics
  -q, --quiet            print nothing but errors (no warnings, no summary, no progress);
                           the texel error is then measured only for --report or --preview
  -h, --help             print this help and exit
  --version              print the version and exit

A progress bar is drawn on stderr when stderr is a terminal and the work takes more than
a second.

Exit codes:
  0  success
  1  usage error (bad or missing options)
  2  an input cannot be read or is invalid
  3  an input uses a feature or required extension that is not supported
  4  the output cannot be written
)";

struct Args {
  std::string scene, remesh, output, report, depfile, preview;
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
    } else if (name == "--overdraw") {
      double d = 0;
      if (!value(v)) return name + " needs a threshold: 0 (off) or a number from 1 to 3";
      if (!parseDouble(v, d) || !std::isfinite(d) || !(d == 0.0 || (d >= 1.0 && d <= 3.0)))
        return "--overdraw '" + v + "': expected 0 (off) or a number from 1 to 3";
      a.options.write.overdrawThreshold = d;
    } else if (name == "--normals") {
      if (!value(v)) return name + " needs a value: keep or compute";
      if (v == "keep") a.options.computeNormals = false;
      else if (v == "compute") a.options.computeNormals = true;
      else return "--normals '" + v + "': expected keep or compute";
    } else if (name == "-noq") {
      a.options.write.quantize = false;
    } else if (name == "-c") {
      a.options.write.compress = true;
    } else if (name == "--watertight") {
      if (!flag()) return name + " takes no value";
      a.options.transfer.watertight = true;
    } else if (name == "--align") {
      if (!flag()) return name + " takes no value";
      a.options.align = true;
    } else if (name == "--draco") {
      if (!flag()) return name + " takes no value";
      a.options.write.draco = true;
    } else if (name == "-vp" || name == "-vt" || name == "-vn") {
      long n = 0;
      if (!value(v)) return name + " needs a number of bits";
      if (!parseInt(v, n) || n < 1 || n > 16) return name + " '" + v + "': expected an integer from 1 to 16";
      (name == "-vp" ? a.options.write.positionBits : name == "-vt" ? a.options.write.uvBits : a.options.write.normalBits) = int(n);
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
    } else if (name == "--depfile") {
      if (!value(v) || v.empty()) return name + " needs a file name";
      a.depfile = v;
    } else if (name == "--preview") {
      if (!value(v) || v.empty()) return name + " needs a file name";
      a.preview = v;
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
  if (a.options.write.compress && a.options.write.draco)
    return "-c and --draco are two compressions of the same data: give one";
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
    // A merged scene can pair with hundreds of originals: the first few name it.
    const size_t shown = p.originals.size() <= 8 ? p.originals.size() : 6;
    for (size_t i = 0; i < shown; ++i) line += (i ? ", " : "") + p.originals[i];
    if (shown < p.originals.size()) line += " and " + std::to_string(p.originals.size() - shown) + " more";
    line += std::string(" (") + uvp::pairingRuleName(p.rule);
    if (p.originalsJoined)
      line += ", " + std::to_string(p.originalsJoined) + " of them joined: no rule paired them, and the remesh lies on them";
    line += ")";
    if (p.outputPrimitives != 1) line += ", " + plural(p.outputPrimitives, "output primitive");
    std::fprintf(stderr, "%s\n", line.c_str());
    const auto& s = p.stats;
    std::fprintf(stderr,
                 "  %zu -> %zu vertices, %zu -> %zu triangles; seams added %zu vertices, %zu triangles; "
                 "%zu straddling triangles, %zu moved by the region vote, %zu unmatched corners; distance mean "
                 "%.6g, max %.6g\n",
                 s.targetVertices, s.outputVertices, s.targetTriangles, s.outputTriangles,
                 s.verticesAddedBySeams, s.trianglesAddedBySeams, s.straddlingTriangles, s.trianglesMovedByRegionVote,
                 s.unmatchedCorners, s.meanDistance, s.maxDistance);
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

// A file name as a Make rule word: spaces and '#' escaped with a backslash (and the backslashes
// right before them doubled), '$' as '$$'.
std::string makeEscape(const std::string& path) {
  std::string out;
  size_t backslashes = 0;
  for (char c : path) {
    if (c == ' ' || c == '\t' || c == '#') {
      out.append(backslashes, '\\');
      out += '\\';
    }
    backslashes = c == '\\' ? backslashes + 1 : 0;
    if (c == '$') out += '$';
    out += c;
  }
  return out;
}

// "OUT: IN1 IN2 ..." and an empty rule per input (like gcc -MP), so that a deleted or renamed
// input makes the output out of date instead of stopping make.
std::string depfileText(const std::string& output, const std::vector<std::string>& filesRead) {
  std::vector<std::string> inputs;
  for (const std::string& f : filesRead)
    if (std::find(inputs.begin(), inputs.end(), f) == inputs.end()) inputs.push_back(f);
  std::string text = makeEscape(output) + ":";
  for (const std::string& f : inputs) text += " \\\n " + makeEscape(f);
  text += "\n";
  for (const std::string& f : inputs) text += "\n" + makeEscape(f) + ":\n";
  return text;
}

// The progress bar: drawn on stderr (a terminal) from a ticker thread, first after one second.
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled), start_(Clock::now()) {
    if (enabled_) ticker_ = std::thread([this] { tick(); });
  }
  ~ProgressBar() { stop(); }
  void update(const char* stage, double fraction) {
    std::lock_guard<std::mutex> lock(mutex_);
    stage_ = stage;
    fraction_ = fraction;
  }
  // Clears the bar; call before printing anything else.
  void stop() {
    if (!enabled_) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    wake_.notify_all();
    if (ticker_.joinable()) ticker_.join();
    if (shown_) std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
    enabled_ = false;
  }

 private:
  using Clock = std::chrono::steady_clock;
  void tick() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!done_) {
      wake_.wait_for(lock, std::chrono::milliseconds(100));
      if (done_) break;
      const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
      if (elapsed < 1.0) continue;
      constexpr int kWidth = 30;
      const int filled = int(std::clamp(fraction_, 0.0, 1.0) * kWidth + 0.5);
      std::string bar(size_t(filled), '#');
      bar.append(size_t(kWidth - filled), '-');
      std::fprintf(stderr, "\r%s [%s] %3d%% %-8s %.1f s\033[K", kProgram, bar.c_str(), int(fraction_ * 100 + 0.5),
                   stage_.c_str(), elapsed);
      std::fflush(stderr);
      shown_ = true;
    }
  }
  bool enabled_;
  Clock::time_point start_;
  std::thread ticker_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::string stage_ = "load";
  double fraction_ = 0;
  bool done_ = false, shown_ = false;
};

#ifdef UVP_TUNE_MALLOC
// A conversion touches its whole peak memory, and on virtual machines every first touch of a
// 4 KB page is a fault of some 10 microseconds (25,700 of them on shoe 100k -> 120k, a sixth
// of the run). The process is ours, so its malloc is set up once here (the library never does
// this): memory freed by one stage stays in the heap for the next instead of going back to the
// kernel and faulting in again (no mmap'd blocks, no trimming), and the heap is reserved up
// front as one region that may use 2 MB pages (transparent huge pages in "madvise" mode: one
// fault per 2 MB). Untouched reserved pages cost nothing. The huge pages are asked for only when
// the inputs are not tiny (256 KB together): below that, 2 MB pages would add a quarter to the
// few MB a conversion touches, to save a few milliseconds. A GLIBC_TUNABLES of the caller's own
// means they chose their malloc settings: then nothing is changed.
//
// The arenas: one per thread the conversion runs (the caller and the kept pool threads), so
// those never contend for one; the short-lived threads (a stage run beside another, such as
// the quality measurement beside the write) share theirs instead of opening fresh arenas
// that cannot reuse what the transfer freed. Default run of shoe 100k -> 120k at 2 threads:
// peak RSS 92 -> 78 MB, 0.64 -> 0.61 s; one arena for all threads was 6-8% slower on small pairs.
void tuneMalloc(bool hugePages, int threads) {
  if (std::getenv("GLIBC_TUNABLES")) return;
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest: only blocks beyond 32 MB are mapped
  mallopt(M_TRIM_THRESHOLD, -1);  // never (its largest value)
  mallopt(M_ARENA_MAX, threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency())));
  constexpr size_t kReserve = size_t(1) << 30;
  mallopt(M_TOP_PAD, int(kReserve));
  void* before = sbrk(0);
  if (void* probe = std::malloc(1 << 20)) std::free(probe);  // grows the heap by the pad, once
  void* after = sbrk(0);
  mallopt(M_TOP_PAD, 0);
  const uintptr_t page = uintptr_t(2) << 20;
  const uintptr_t lo = (uintptr_t(before) + page - 1) & ~(page - 1), hi = uintptr_t(after) & ~(page - 1);
  if (hugePages && before != (void*)-1 && after != (void*)-1 && hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}
#endif

int run(int argc, char** argv) {
  Args a;
  a.options.write.quantize = true;  // like gltfpack; -noq turns it off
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
#ifdef UVP_TUNE_MALLOC
  {
    std::error_code e1, e2;
    const uintmax_t s1 = fs::file_size(a.scene, e1), s2 = fs::file_size(a.remesh, e2);
    tuneMalloc(!e1 && !e2 && s1 + s2 >= (uintmax_t(256) << 10), a.options.transfer.threads);
  }
#endif
  if (!a.report.empty() && (samePath(a.report, a.scene) || samePath(a.report, a.remesh) || samePath(a.report, a.output)))
    return usage("the report '" + a.report + "' would overwrite an input or the output");
  for (const std::string* extra : {&a.depfile, &a.preview})
    if (!extra->empty() && (samePath(*extra, a.scene) || samePath(*extra, a.remesh) || samePath(*extra, a.output) ||
                            (!a.report.empty() && samePath(*extra, a.report))))
      return usage("'" + *extra + "' would overwrite an input, the output or the report");
  if (!a.depfile.empty() && !a.preview.empty() && samePath(a.depfile, a.preview))
    return usage("--depfile and --preview name the same file");

  // The texel error is shown by the summary line, -v, the report and the preview; with -q and
  // neither file nothing would show it, and measuring it is a fifth of the job (a closest-point
  // search for 4 samples per output triangle): Makefile builds run quiet.
  a.options.measureQuality = !a.quiet || !a.report.empty() || !a.preview.empty();
  ProgressBar progress(!a.quiet && isatty(STDERR_FILENO) == 1);
  a.options.progress = [&progress](const char* stage, double fraction) { progress.update(stage, fraction); };
  // The report, the preview and the depfile are written with the output, all or nothing: a
  // failure of any of them (its folder missing, say) leaves no file changed, so make never finds
  // a fresh output after a failed run.
  auto sideFiles = [&a](const uvp::ConvertResult& result, const std::vector<uvp::OutputFile>& output,
                        std::vector<uvp::OutputFile>& side) -> uvp::Status {
    if (!a.report.empty()) {
      uvp::ReportFiles files{a.scene, a.remesh, a.output};
      files.outputBytes = static_cast<long long>(output.back().bytes.size());
      const std::string json = uvp::reportToJson(result.report, files);
      side.push_back({a.report, std::vector<unsigned char>(json.begin(), json.end())});
    }
    if (!a.preview.empty()) {
      uvp::PreviewImage image;
      if (uvp::Status s = uvp::renderPreview(result.original, result.primitives, result.sampleErrors, {}, image); !s)
        return uvp::Status::error(s.kind, a.preview + ": " + s.message);
      side.push_back({a.preview, {}});
      if (uvp::Status s = uvp::encodePreviewPng(image, side.back().bytes); !s)
        return uvp::Status::error(s.kind, a.preview + ": " + s.message);
    }
    if (!a.depfile.empty()) {
      const std::string dep = depfileText(a.output, result.report.filesRead);
      side.push_back({a.depfile, std::vector<unsigned char>(dep.begin(), dep.end())});
    }
    return uvp::Status::success();
  };
  uvp::ConvertResult result;
  const uvp::Status status = uvp::convertFiles(a.scene, a.remesh, a.output, a.options, result, sideFiles);
  progress.stop();
  const uvp::ConvertReport& report = result.report;
  // A failure is one line on stderr: the warnings gathered before it are not printed.
  if (!status) return fail(status.kind, status.message);
  if (!a.quiet)
    for (const auto& w : report.warnings) std::fprintf(stderr, "%s: warning: %s\n", kProgram, w.c_str());
  if (a.quiet) return 0;
  if (report.alignment.applied)
    std::fprintf(stderr, "%s: %s: --align: laid on the original (%s): its vertices lie %.3g from it on average, %.3g as given\n",
                 kProgram, a.remesh.c_str(), report.alignment.description.c_str(), report.alignment.meanDistanceAfter,
                 report.alignment.meanDistanceBefore);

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
