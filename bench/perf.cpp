// uvp-perf: speed and memory of the UV transfer, on the sizes of the paper's Table 2 (generated
// surfaces) and on the real remesh pairs in ../shared/cases. Prints Markdown tables to stdout,
// progress to stderr. Figures are medians of several repetitions inside one process; every case
// runs in its own child process (this program re-invoked with --case) so its peak RSS is its own.
//
//   uvp-perf [--quick] [--reps N] [--cases DIR] [--only SUBSTRING] [--cli PATH] [--keep-tmp]
//
// See bench/README.md for what each column means. This is a measuring tool, not a test: it never
// fails on a slow figure (the goals table says "missed"), only on errors.
#include <tiny_gltf.h>
#include "glb_builder.h"
#include <stb/stb_image_write.h>

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "uvpreserve/convert.h"
#include "uvpreserve/gltf.h"
#include "uvpreserve/surface_index.h"
#include "uvpreserve/transfer.h"
#include "transfer_internal.h"

#ifndef UVP_SOURCE_DIR
#define UVP_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;
using namespace uvp;

namespace {

constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "uvp-perf: %s\n", msg.c_str());
  std::exit(2);
}

long peakRssKb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;  // kilobytes on Linux
}

// ---------------------------------------------------------------------------------------------
// Options
// ---------------------------------------------------------------------------------------------
struct Options {
  bool quick = false;
  int reps = 5;
  std::string cases;     // folder of real cases
  std::string only;      // run only cases whose name contains this
  std::string cli;       // gltf-uvpreserve binary
  std::string tmp;       // scratch folder (child: given by the parent)
  std::string childCase; // child mode
  std::string profile;   // with childCase: run only this configuration, reps times (for profilers)
  bool keepTmp = false;
  std::string raw;       // also write every case's key=value record here
  std::string loopTrace; // with --profile: write the loop timeline here (a UVP_LOOP_TRACE build)
};

// ---------------------------------------------------------------------------------------------
// The generator: a closed, star-shaped, shoe-part-like surface. Both meshes are cube-sphere
// grids (6 faces of a cube projected onto the surface radially), so every count is a multiple
// of 6 and the surface is embedded for any resolution.
//   original: n x n cells per cube face, 2 triangles per cell; each face is its own UV chart
//             (6 charts in a 3 x 2 atlas); seams = the 12 cube edges, where vertices are
//             duplicated (bit-identical positions, different UVs).
//   remesh:   m x m quads per face of a ROTATED cube (its edges cross the original's seams),
//             welded, each quad 2 triangles, vertices jittered along the surface by 0.2 cell and
//             pushed off it radially by up to 2e-4 of the radius. No UVs, no normals.
// Deterministic: a fixed-seed 64-bit LCG, no std::random.
// ---------------------------------------------------------------------------------------------
struct Lcg {
  uint64_t state;
  explicit Lcg(uint64_t seed) : state(seed) {}
  double next() {  // [0, 1)
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(state >> 11) * (1.0 / 9007199254740992.0);
  }
  double symmetric() { return 2.0 * next() - 1.0; }
};

struct Shape {
  glm::dvec3 axes;  // ellipsoid half-axes, metres
  double taper;     // narrowing of the cross-section towards +x (the toe)
  double bumpA, bumpB;
};

// Radius function: the surface is { shapePoint(d) : |d| = 1 }, a positive multiple of d.
glm::dvec3 shapePoint(const Shape& s, const glm::dvec3& d) {
  const double q = (d.x / s.axes.x) * (d.x / s.axes.x) + (d.y / s.axes.y) * (d.y / s.axes.y) +
                   (d.z / s.axes.z) * (d.z / s.axes.z);
  double r = 1.0 / std::sqrt(q);
  const double toe = 0.5 * (1.0 + d.x);  // 0 at the heel, 1 at the toe
  r *= 1.0 - s.taper * toe * toe * (d.y * d.y + d.z * d.z);
  r *= 1.0 + s.bumpA * std::sin(3.0 * d.x + 1.0) * std::cos(4.0 * d.y) + s.bumpB * std::sin(5.0 * d.z + 2.0 * d.x);
  return r * d;
}

// Cube lattice coordinate index i in [0, n] -> [-1, 1], equal-angle warped, exactly +-1 at the
// ends and antisymmetric, so shared lattice points give bit-identical positions on every face.
double warp(int i, int n) {
  if (2 * i == n) return 0.0;
  if (2 * i > n) return -warp(n - i, n);
  if (i == 0) return -1.0;
  return std::tan((2.0 * i - n) / double(n) * (kPi / 4));
}

// Lattice point L (each coordinate in [0, n], at least one at 0 or n) -> unit direction.
glm::dvec3 latticeDir(const int L[3], int n) {
  glm::dvec3 c(warp(L[0], n), warp(L[1], n), warp(L[2], n));
  return glm::normalize(c);
}

// Face f (axis f/2, sign + for even f) cell corner (i, j) -> lattice point.
void faceLattice(int f, int i, int j, int n, int L[3]) {
  const int axis = f / 2, ua = (axis + 1) % 3, va = (axis + 2) % 3;
  L[axis] = (f % 2 == 0) ? n : 0;
  L[ua] = i;
  L[va] = j;
}

// Two triangles of cell (i, j) of face f, counter-clockwise seen from outside; vid(i, j) gives
// the vertex id of a cell corner. Diagonals alternate (checkerboard).
template <class VertexId>
void emitCell(int f, int i, int j, const VertexId& vid, std::vector<uint32_t>& idx) {
  const uint32_t a = vid(i, j), b = vid(i + 1, j), c = vid(i + 1, j + 1), d = vid(i, j + 1);
  // cross(e_ua, e_va) = e_axis: (a, b, c) is outward for the + faces.
  const bool outward = f % 2 == 0;
  auto tri = [&](uint32_t x, uint32_t y, uint32_t z) {
    if (outward) idx.insert(idx.end(), {x, y, z});
    else idx.insert(idx.end(), {x, z, y});
  };
  if ((i + j) % 2 == 0) { tri(a, b, c); tri(a, c, d); }
  else { tri(a, b, d); tri(b, c, d); }
}

SourceSurface makeOriginal(const Shape& shape, int n) {
  SourceSurface s;
  const int row = n + 1;
  for (int f = 0; f < 6; ++f) {
    const double tu = f % 3, tv = f / 3;  // atlas tile
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        int L[3];
        faceLattice(f, i, j, n, L);
        s.positions.push_back(glm::vec3(shapePoint(shape, latticeDir(L, n))));
        s.uvs.push_back(glm::vec2(float((tu + 0.03 + 0.94 * i / n) / 3.0), float((tv + 0.03 + 0.94 * j / n) / 2.0)));
      }
    const uint32_t base = uint32_t(f * row * row);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        emitCell(f, i, j, [&](int x, int y) { return base + uint32_t(y * row + x); }, s.indices);
  }
  s.group.assign(s.indices.size() / 3, 0);
  return s;
}

glm::dmat3 rotation(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  const double x = axis.x, y = axis.y, z = axis.z;
  // column-major
  return glm::dmat3(t * x * x + c, t * x * y + s * z, t * x * z - s * y,  //
                    t * x * y - s * z, t * y * y + c, t * y * z + s * x,  //
                    t * x * z + s * y, t * y * z - s * x, t * z * z + c);
}

TargetMesh makeRemesh(const Shape& shape, int m, uint64_t seed) {
  TargetMesh t;
  Lcg rng(seed);
  const glm::dmat3 rot = rotation({1.0, 2.0, 3.0}, 0.55);
  const double cell = (kPi / 2) / m;
  std::unordered_map<uint64_t, uint32_t> ids;
  const uint64_t side = uint64_t(m) + 1;
  for (int f = 0; f < 6; ++f) {
    std::vector<uint32_t> vid(size_t(side * side));
    for (int j = 0; j <= m; ++j)
      for (int i = 0; i <= m; ++i) {
        int L[3];
        faceLattice(f, i, j, m, L);
        const uint64_t key = (uint64_t(L[0]) * side + uint64_t(L[1])) * side + uint64_t(L[2]);
        auto it = ids.emplace(key, uint32_t(t.positions.size()));
        if (it.second) {
          glm::dvec3 d = rot * latticeDir(L, m);
          d = glm::normalize(d + 0.2 * cell * glm::dvec3(rng.symmetric(), rng.symmetric(), rng.symmetric()));
          const double offset = 1.0 + 2e-4 * rng.symmetric();
          t.positions.push_back(glm::vec3(shapePoint(shape, d) * offset));
        }
        vid[size_t(j) * side + i] = it.first->second;
      }
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i)
        emitCell(f, i, j, [&](int x, int y) { return vid[size_t(y) * side + x]; }, t.indices);
  }
  return t;
}

struct GenCase {
  std::string name, label;
  Shape shape;
  int n, m;  // original cells per cube-face side, remesh quads per side
};

int cellsForTriangles(double tris) { return std::max(1, int(std::lround(std::sqrt(tris / 12.0)))); }
int cellsForQuads(double quads) { return std::max(1, int(std::lround(std::sqrt(quads / 6.0)))); }

std::vector<GenCase> generatedCases() {
  const Shape last{{0.135, 0.045, 0.055}, 0.30, 0.05, 0.03};
  const Shape toe{{0.060, 0.050, 0.030}, 0.10, 0.04, 0.02};
  const Shape front{{0.090, 0.055, 0.040}, 0.20, 0.03, 0.05};
  const Shape buckle{{0.020, 0.015, 0.006}, 0.00, 0.06, 0.03};
  struct Row { const char* part; const char* tag; Shape shape; double tris; double quads; const char* q; };
  const Row rows[] = {
      {"last", "shoe last", last, 100e3, 120e3, "120k"}, {"last", "shoe last", last, 100e3, 45e3, "45k"},
      {"last", "shoe last", last, 100e3, 10e3, "10k"},   {"toe", "toe piece", toe, 14e3, 6e3, "6k"},
      {"toe", "toe piece", toe, 14e3, 3e3, "3k"},        {"toe", "toe piece", toe, 14e3, 350, "350"},
      {"front", "front piece", front, 40e3, 15e3, "15k"}, {"front", "front piece", front, 40e3, 7e3, "7k"},
      {"front", "front piece", front, 40e3, 1.4e3, "1.4k"}, {"buckle", "buckle", buckle, 10e3, 10e3, "10k"},
      {"buckle", "buckle", buckle, 10e3, 6e3, "6k"},     {"buckle", "buckle", buckle, 10e3, 1e3, "1k"},
  };
  std::vector<GenCase> out;
  for (const Row& r : rows) {
    char t[16];
    std::snprintf(t, sizeof t, "%gk", r.tris / 1e3);
    std::string q = r.q;
    for (char& c : q) if (c == '.') c = '_';
    out.push_back({std::string("gen_") + r.part + "_" + t + "_" + q, std::string(r.tag) + " " + t + " -> " + r.q,
                   r.shape, cellsForTriangles(r.tris), cellsForQuads(r.quads)});
  }
  // Scaling partner of buckle 10k -> 10k: the same surface with 4x the vertices on both sides.
  out.push_back({"gen_buckle4x_40k_40k", "buckle x4 40k -> 40k (scaling)", buckle, 2 * cellsForTriangles(10e3),
                 2 * cellsForQuads(10e3)});
  return out;
}

// A 1024 x 1024 procedural base-colour texture (checker + gradients), PNG.
std::vector<unsigned char> makeTexturePng() {
  const int N = 1024;
  std::vector<unsigned char> rgb(size_t(N) * N * 3);
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x) {
      unsigned char* p = &rgb[(size_t(y) * N + x) * 3];
      const bool check = ((x / 32) + (y / 32)) % 2 == 0;
      p[0] = (unsigned char)(check ? 200 : 60 + x / 8);
      p[1] = (unsigned char)(check ? 180 : 40 + y / 8);
      p[2] = (unsigned char)(check ? 150 : 90);
    }
  std::vector<unsigned char> png;
  auto sink = [](void* ctx, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(ctx);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  if (!stbi_write_png_to_func(sink, &png, N, N, 3, rgb.data(), N * 3)) die("PNG encoding failed");
  return png;
}

// The shared builder (support/glb_builder.h), plus the one-mesh scene around it.
struct GlbBuilder : uvp_support::GlbBuilder {
  GlbBuilder() : uvp_support::GlbBuilder("uvp-perf") {}
  void finish(const char* name, int material, const std::map<std::string, int>& attributes, int indices) {
    tinygltf::Primitive prim;
    prim.attributes = attributes;
    prim.indices = indices;
    prim.material = material;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = name;
    mesh.primitives.push_back(prim);
    model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = name;
    node.mesh = 0;
    model.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.nodes = {0};
    model.scenes.push_back(scene);
    model.defaultScene = 0;
  }
  void write(const std::string& path) {
    tinygltf::TinyGLTF ctx;
    if (!ctx.WriteGltfSceneToFile(&model, path, false, true, false, true)) die("cannot write " + path);
  }
};

void writeGeneratedGlbs(const SourceSurface& s, const TargetMesh& t, const std::string& scenePath,
                        const std::string& remeshPath) {
  {
    GlbBuilder g;
    const int pos = g.addFloats(&s.positions[0].x, s.positions.size(), TINYGLTF_TYPE_VEC3, 3, true);
    const int uv = g.addFloats(&s.uvs[0].x, s.uvs.size(), TINYGLTF_TYPE_VEC2, 2, false);
    const int idx = g.addIndices(s.indices, true);
    const std::vector<unsigned char> png = makeTexturePng();
    tinygltf::Sampler sampler;
    sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_REPEAT;
    tinygltf::Material mat;
    mat.name = "leather";
    const int material = g.addBaseColorMaterial(png, "basecolor", sampler, mat);
    g.finish("part", material, {{"POSITION", pos}, {"TEXCOORD_0", uv}}, idx);
    g.write(scenePath);
  }
  {
    GlbBuilder g;
    const int pos = g.addFloats(&t.positions[0].x, t.positions.size(), TINYGLTF_TYPE_VEC3, 3, true);
    const int idx = g.addIndices(t.indices, true);
    g.finish("part_remesh", -1, {{"POSITION", pos}}, idx);
    g.write(remeshPath);
  }
}

// ---------------------------------------------------------------------------------------------
// Real cases: every primitive of each scene merged into one surface / mesh, in world space.
// ---------------------------------------------------------------------------------------------
// groupTextureSize receives, per group, the base-colour texture size of its material (2048 x 2048
// without one), as convertScenes passes it to transferUVs.
void mergeScene(const LoadedScene& scene, SourceSurface& s, std::vector<glm::dvec2>& groupTextureSize) {
  std::vector<int> groupMaterial;
  for (const MeshPrimitive& p : scene.primitives) {
    if (p.uvs.size() != p.positions.size()) continue;
    auto found = std::find(groupMaterial.begin(), groupMaterial.end(), p.material);
    const int group = int(found - groupMaterial.begin());
    if (found == groupMaterial.end()) groupMaterial.push_back(p.material);
    const uint32_t base = uint32_t(s.positions.size());
    s.positions.insert(s.positions.end(), p.positions.begin(), p.positions.end());
    s.uvs.insert(s.uvs.end(), p.uvs.begin(), p.uvs.end());
    for (uint32_t i : p.indices) s.indices.push_back(base + i);
    s.group.insert(s.group.end(), p.indices.size() / 3, group);
  }
  groupTextureSize.clear();
  for (int m : groupMaterial) {
    glm::dvec2 size(2048.0);
    if (m >= 0 && size_t(m) < scene.materials.size() && scene.materials[size_t(m)].baseColorWidth > 0)
      size = glm::dvec2(scene.materials[size_t(m)].baseColorWidth, scene.materials[size_t(m)].baseColorHeight);
    groupTextureSize.push_back(size);
  }
}

void mergeScene(const LoadedScene& scene, TargetMesh& t) {
  bool normals = true;
  for (const MeshPrimitive& p : scene.primitives) normals = normals && p.normals.size() == p.positions.size();
  for (const MeshPrimitive& p : scene.primitives) {
    const uint32_t base = uint32_t(t.positions.size());
    t.positions.insert(t.positions.end(), p.positions.begin(), p.positions.end());
    if (normals) t.normals.insert(t.normals.end(), p.normals.begin(), p.normals.end());
    for (uint32_t i : p.indices) t.indices.push_back(base + i);
  }
}

// The remesh written back with its own geometry (zero UVs, the first original material): what
// any converter has to do at least, with no transfer.
std::vector<OutputPrimitive> passThrough(const LoadedScene& original, const LoadedScene& remesh) {
  std::vector<OutputPrimitive> out;
  for (const MeshPrimitive& r : remesh.primitives) {
    OutputPrimitive p;
    p.remeshNode = r.node;
    p.remeshMesh = r.mesh;
    p.remeshPrimitive = r.primitive;
    p.worldFromLocal = r.worldFromLocal;
    p.positions = r.positions;
    if (r.normals.size() == r.positions.size()) p.normals = r.normals;
    p.uvs.assign(r.positions.size(), glm::vec2(0.0f));
    p.indices = r.indices;
    p.material = original.materials.empty() ? -1 : 0;
    out.push_back(std::move(p));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Child processes
// ---------------------------------------------------------------------------------------------
struct ProcessResult {
  int status = -1;
  double wall = 0;
  long maxRssKb = 0;
  std::string out;
};

// Runs argv; captures stdout when `capture`, else sends it to /dev/null. stderr passes through
// unless quietErr.
ProcessResult runProcess(const std::vector<std::string>& argv, bool capture, bool quietErr) {
  ProcessResult r;
  int fds[2] = {-1, -1};
  if (capture && pipe(fds) != 0) die("pipe failed");
  const auto start = Clock::now();
  const pid_t pid = fork();
  if (pid < 0) die("fork failed");
  if (pid == 0) {
    if (capture) {
      dup2(fds[1], 1);
      close(fds[0]);
      close(fds[1]);
    } else {
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
    }
    if (quietErr) {
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 2);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  if (capture) {
    close(fds[1]);
    char buf[4096];
    ssize_t n;
    while ((n = read(fds[0], buf, sizeof buf)) > 0) r.out.append(buf, size_t(n));
    close(fds[0]);
  }
  int status = 0;
  rusage ru{};
  if (wait4(pid, &status, 0, &ru) < 0) die("wait4 failed");
  r.wall = seconds(start, Clock::now());
  r.maxRssKb = ru.ru_maxrss;
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return r;
}

std::string selfExe() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) die("cannot read /proc/self/exe");
  return p.string();
}

// ---------------------------------------------------------------------------------------------
// One case, measured in the child. Emits "key=value" lines on stdout.
// ---------------------------------------------------------------------------------------------
struct Emitter {
  void put(const std::string& k, double v) { std::printf("%s=%.9g\n", k.c_str(), v); }
  void put(const std::string& k, const std::string& v) { std::printf("%s=%s\n", k.c_str(), v.c_str()); }
};

double cpuSeconds() {  // user + system time of this process, all threads
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// Median wall time of f over reps runs (fewer when one run is long: at least 3 when reps >= 3).
// cpu (optional) receives the median process CPU time of the same runs.
double timeIt(int reps, const std::function<void()>& f, int* used = nullptr, double* cpu = nullptr) {
  std::vector<double> t, c;
  for (int r = 0; r < reps; ++r) {
    const double c0 = cpuSeconds();
    const auto a = Clock::now();
    f();
    t.push_back(seconds(a, Clock::now()));
    c.push_back(cpuSeconds() - c0);
    if (t.back() > 20.0 && int(t.size()) >= std::min(reps, 3)) break;
  }
  if (used) *used = int(t.size());
  if (cpu) *cpu = median(c);
  return median(t);
}

// The same for two functions run alternately (f1, f2, f1, f2, ...): their ratio is not skewed
// when the machine's speed drifts between the first runs and the last (a shared machine's
// neighbours come and go). Each gets `reps` runs (fewer when long, as above).
// The machine's steal time so far (/proc/stat, all CPUs, in clock ticks): time the hypervisor
// ran something else while this VM had work for its virtual CPUs. -1 where it is not reported.
long long stealTicks() {
  FILE* f = std::fopen("/proc/stat", "r");
  if (!f) return -1;
  unsigned long long v[8] = {};
  const int n = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5],
                            &v[6], &v[7]);
  std::fclose(f);
  return n == 8 ? (long long)v[7] : -1;
}

// Steal ticks over wall seconds as a share of the machine's capacity (every hardware thread
// for the whole time): 0 on an unshared machine; a 2-thread run that keeps losing one virtual
// CPU to the host shows up to 50%. NaN where /proc/stat has no steal field.
double stealShare(long long ticks, double wall) {
  const long hz = sysconf(_SC_CLK_TCK);
  const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
  if (ticks < 0 || hz <= 0 || wall <= 0) return std::nan("");
  return double(ticks) / (double(hz) * wall * cpus);
}

struct PairTimes { double wall1, wall2, cpu1, cpu2; int used; double steal1, steal2; };
PairTimes timeInterleaved(int reps, const std::function<void()>& f1, const std::function<void()>& f2) {
  std::vector<double> t1, t2, c1, c2;
  long long stolen[2] = {0, 0};
  double wall[2] = {0, 0};
  bool stealKnown = true;
  for (int r = 0; r < reps; ++r) {
    for (int which = 0; which < 2; ++which) {
      const double c0 = cpuSeconds();
      const long long s0 = stealTicks();
      const auto a = Clock::now();
      (which == 0 ? f1 : f2)();
      const double w = seconds(a, Clock::now());
      const long long s1 = stealTicks();
      (which == 0 ? t1 : t2).push_back(w);
      (which == 0 ? c1 : c2).push_back(cpuSeconds() - c0);
      stealKnown = stealKnown && s0 >= 0 && s1 >= 0;
      stolen[which] += s1 - s0;
      wall[which] += w;
    }
    if (t1.back() + t2.back() > 40.0 && int(t1.size()) >= std::min(reps, 3)) break;
  }
  // Steal over all repetitions together: one run is a few clock ticks long.
  return {median(t1), median(t2), median(c1), median(c2), int(t1.size()),
          stealShare(stealKnown ? stolen[0] : -1, wall[0]), stealShare(stealKnown ? stolen[1] : -1, wall[1])};
}

bool sameResult(const TransferResult& a, const TransferResult& b) {
  auto eq = [](const auto& x, const auto& y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
  };
  return eq(a.positions, b.positions) && eq(a.normals, b.normals) && eq(a.uvs, b.uvs) && eq(a.indices, b.indices) &&
         eq(a.group, b.group) && eq(a.sourceVertex, b.sourceVertex) && eq(a.matchDistance, b.matchDistance);
}

uintmax_t fileSize(const std::string& p) {
  std::error_code ec;
  uintmax_t s = fs::file_size(p, ec);
  return ec ? 0 : s;
}

std::string ms(double s);

// --loop-trace FILE: the library's record of its parallel loops and stage marks (see
// detail::LoopTraceEvent), one line each: "LOOP <call site, as an offset into this binary>
// <start ms> <end ms> <index count>" or "MARK <start ms> <name>". bench/loop_timeline.py reads it.
void writeLoopTrace(const std::string& path) {
  if (!detail::loopTraceEnabled()) die("--loop-trace: this build records no loops (configure with -DUVP_LOOP_TRACE=ON)");
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) die("--loop-trace: cannot write " + path);
  Dl_info self{};
  dladdr(reinterpret_cast<void*>(&writeLoopTrace), &self);
  for (const detail::LoopTraceEvent& e : detail::takeLoopTrace()) {
    if (e.mark) std::fprintf(f, "MARK %.3f %s\n", e.start, e.mark);
    else
      std::fprintf(f, "LOOP 0x%zx %.3f %.3f %zu\n",
                   size_t(static_cast<const char*>(e.caller) - static_cast<const char*>(self.dli_fbase)), e.start,
                   e.end, e.count);
  }
  if (std::fclose(f) != 0) die("--loop-trace: cannot write " + path);
}

// --profile: one configuration only, repeated, so a profiler sees nothing else (but the setup).
int runProfile(const Options& opt, const SourceSurface& source, const TargetMesh& target,
               const std::vector<glm::dvec2>& textureSizes, const std::string& scenePath,
               const std::string& remeshPath) {
  TransferOptions o;
  o.threads = 1;
  o.groupTextureSize = textureSizes;
  const std::string& c = opt.profile;
  if (c == "linear") o.method = Method::PaperLinearScan;
  else if (c == "paper") o.method = Method::Paper;
  else if (c == "offpoint") { o.seams = Seams::Off; o.fit = Fit::Point; }
  else if (c == "cutpoint0") { o.fit = Fit::Point; o.refineTexels = 0; o.regionVote = false; }
  else if (c == "cutpoint") { o.fit = Fit::Point; o.regionVote = false; }
  else if (c == "default1") {}
  else if (c == "default2") o.threads = 2;
  else if (c != "convert" && c != "bvh1" && c != "bvh2") die("--profile: unknown configuration " + c);
  std::vector<double> t;
  for (int r = 0; r < opt.reps; ++r) {
    const auto a = Clock::now();
    if (c == "convert") {
      ConvertReport rep;
      const std::string out = (fs::path(opt.tmp) / "profile_out.glb").string();
      if (Status s = convertFiles(scenePath, remeshPath, out, ConvertOptions{}, rep); !s) die(s.message);
    } else if (c == "bvh1" || c == "bvh2") {
      const SurfaceIndex index(source.positions, source.indices, c == "bvh1" ? 1 : 2);
    } else {
      TransferResult result;
      if (Status s = transferUVs(source, target, o, result); !s) die(s.message);
    }
    t.push_back(seconds(a, Clock::now()));
  }
  std::printf("%s %s: median %s ms over %d runs; peak RSS %.1f MB\n", opt.childCase.c_str(), c.c_str(),
              ms(median(t)).c_str(), opt.reps, peakRssKb() / 1024.0);
  if (!opt.loopTrace.empty()) writeLoopTrace(opt.loopTrace);
  return 0;
}

int runCase(const Options& opt) {
  Emitter e;
  const std::string name = opt.childCase;
  const int reps = opt.reps;
  std::string scenePath, remeshPath;
  SourceSurface source;
  TargetMesh target;
  std::vector<glm::dvec2> textureSizes = {glm::dvec2(1024.0)};  // the generated texture
  bool generated = name.rfind("gen_", 0) == 0;
  const auto t0 = Clock::now();
  if (generated) {
    const GenCase* gc = nullptr;
    static const std::vector<GenCase> all = generatedCases();
    for (const GenCase& c : all)
      if (c.name == name) gc = &c;
    if (!gc) die("unknown generated case " + name);
    source = makeOriginal(gc->shape, gc->n);
    target = makeRemesh(gc->shape, gc->m, 0x5eed0000ULL + uint64_t(gc->n) * 131 + uint64_t(gc->m));
    e.put("kind", "generated");
    e.put("label", gc->label);
    e.put("tgtQuads", double(target.indices.size() / 6));
    const fs::path dir = fs::path(opt.tmp) / name;
    fs::create_directories(dir);
    scenePath = (dir / "scene.glb").string();
    remeshPath = (dir / "remesh.glb").string();
    writeGeneratedGlbs(source, target, scenePath, remeshPath);
  } else {
    const fs::path dir = fs::path(opt.cases) / name;
    scenePath = (dir / "scene.glb").string();
    remeshPath = (dir / "remesh.glb").string();
    LoadedScene o, r;
    if (Status s = loadScene(scenePath, {}, o); !s) die(s.message);
    if (Status s = loadScene(remeshPath, {}, r); !s) die(s.message);
    mergeScene(o, source, textureSizes);
    mergeScene(r, target);
    e.put("kind", "real");
    e.put("label", name);
  }
  e.put("setup", seconds(t0, Clock::now()));
  e.put("srcTris", double(source.indices.size() / 3));
  e.put("srcVerts", double(source.positions.size()));
  e.put("tgtTris", double(target.indices.size() / 3));
  e.put("tgtVerts", double(target.positions.size()));
  e.put("rssAfterSetup", double(peakRssKb()));
  std::fflush(stdout);

  if (!opt.profile.empty()) return runProfile(opt, source, target, textureSizes, scenePath, remeshPath);

  auto progress = [&](const char* what) {
    std::fprintf(stderr, "  [%s] %s\n", name.c_str(), what);
  };

  // ---- core: index build and transfers, single-threaded unless said otherwise
  progress("bvh");
  {
    double cpu = 0;
    e.put("bvh", timeIt(reps, [&] { SurfaceIndex index(source.positions, source.indices); }, nullptr, &cpu));
    e.put("bvhCpu", cpu);
    e.put("bvh2", timeIt(reps, [&] { SurfaceIndex index(source.positions, source.indices, 2); }));
  }

  TransferResult result;
  auto transfer = [&](TransferOptions o, TransferResult& out) {
    if (Status s = transferUVs(source, target, o, out); !s) die(name + ": transferUVs: " + s.message);
  };
  TransferOptions base;
  base.threads = 1;
  base.groupTextureSize = textureSizes;  // as convertScenes sets it

  const double scanWork = double(source.positions.size()) * double(target.positions.size());
  const bool bigScan = name == "gen_last_100k_120k";
  if (opt.quick && bigScan) {
    e.put("linear", std::nan(""));
    e.put("linearReps", 0.0);
  } else {
    progress("paper linear scan");
    TransferOptions o = base;
    o.method = Method::PaperLinearScan;
    int used = 0;
    // The 100k -> 120k scan (and any scan over ~2e9 vertex pairs) runs once.
    const int r = (bigScan || scanWork > 2e9) ? 1 : reps;
    double cpu = 0;
    e.put("linear", timeIt(r, [&] { transfer(o, result); }, &used, &cpu));
    e.put("linearCpu", cpu);
    e.put("linearReps", double(used));
  }
  std::fflush(stdout);

  struct Config { const char* key; Method method; Seams seams; Fit fit; double refine; int threads; };
  const double refine = TransferOptions{}.refineTexels;  // the library's default tolerance
  const Config configs[] = {
      {"paper", Method::Paper, Seams::Off, Fit::Point, refine, 1},
      {"offpoint", Method::Exact, Seams::Off, Fit::Point, refine, 1},
      {"cutpoint0", Method::Exact, Seams::Cut, Fit::Point, 0.0, 1},
      {"cutpoint", Method::Exact, Seams::Cut, Fit::Point, refine, 1},
      {"default1", Method::Exact, Seams::Cut, Fit::L2, refine, 1},
      {"default2", Method::Exact, Seams::Cut, Fit::L2, refine, 2},
  };
  TransferResult single, dual;
  int defaultReps = 0;
  auto optionsOf = [&](const Config& c) {
    TransferOptions o = base;
    o.method = c.method;
    o.seams = c.seams;
    o.fit = c.fit;
    o.refineTexels = c.refine;
    o.threads = c.threads;
    // The stage probes run without the region vote, so each profile adds one stage to the last
    // (the vote then counts with the fit, whose samples it shares; bench/README.md).
    o.regionVote = c.fit == Fit::L2;
    return o;
  };
  for (const Config& c : configs) {
    const std::string key = c.key;
    if (key == "default2") continue;  // timed with default1
    if (key == "default1") {
      // 1 and 2 threads alternate, so the speed-up compares runs made side by side.
      progress("default1 / default2 (alternating)");
      const Config& two = *std::find_if(std::begin(configs), std::end(configs),
                                        [](const Config& x) { return std::string(x.key) == "default2"; });
      const TransferOptions o1 = optionsOf(c), o2 = optionsOf(two);
      const PairTimes p = timeInterleaved(reps, [&] { transfer(o1, single); }, [&] { transfer(o2, dual); });
      e.put("default1", p.wall1);
      e.put("default1Cpu", p.cpu1);
      e.put("default2", p.wall2);
      e.put("default2Cpu", p.cpu2);
      e.put("default1Steal", p.steal1);
      e.put("default2Steal", p.steal2);
      defaultReps = p.used;
      std::fflush(stdout);
      continue;
    }
    progress(c.key);
    const TransferOptions o = optionsOf(c);
    int used = 0;
    double cpu = 0;
    e.put(c.key, timeIt(reps, [&] { transfer(o, result); }, &used, &cpu));
    e.put(key + "Cpu", cpu);
    std::fflush(stdout);
  }
  e.put("reps", double(defaultReps));
  e.put("deterministic", sameResult(single, dual) ? 1.0 : 0.0);
  e.put("outVerts", double(single.positions.size()));
  e.put("outTris", double(single.indices.size() / 3));
  e.put("addedVerts", double(single.stats.verticesAddedBySeams));
  e.put("straddling", double(single.stats.straddlingTriangles));
  e.put("unmatched", double(single.stats.unmatchedCorners));
  e.put("meanDist", single.stats.meanDistance);
  e.put("maxDist", single.stats.maxDistance);
  {
    // Generator sanity: signed volumes (positive = outward winding).
    auto volume = [](const std::vector<glm::vec3>& p, const std::vector<uint32_t>& idx) {
      double v = 0;
      for (size_t t = 0; t + 2 < idx.size(); t += 3)
        v += glm::dot(glm::dvec3(p[idx[t]]), glm::cross(glm::dvec3(p[idx[t + 1]]), glm::dvec3(p[idx[t + 2]]))) / 6;
      return v;
    };
    e.put("srcVolume", volume(source.positions, source.indices));
    e.put("tgtVolume", volume(target.positions, target.indices));
  }
  e.put("rssAfterCore", double(peakRssKb()));
  std::fflush(stdout);

  // ---- files: load, write, the I/O floor, convertFiles, the CLI process
  const fs::path outDir = fs::path(opt.tmp) / (name + "_out");
  fs::create_directories(outDir);
  const std::string outFloor = (outDir / "floor.glb").string(), outWrite = (outDir / "write.glb").string(),
                    outConvert = (outDir / "convert.glb").string();
  progress("load / write / floor");
  {
    LoadedScene o, r;
    e.put("load", timeIt(reps, [&] {
            o = LoadedScene{};
            r = LoadedScene{};
            if (Status s = loadScene(scenePath, {}, o); !s) die(s.message);
            if (Status s = loadScene(remeshPath, {}, r); !s) die(s.message);
          }));
    std::set<std::string> files(o.filesRead.begin(), o.filesRead.end());
    files.insert(r.filesRead.begin(), r.filesRead.end());
    uintmax_t bytes = 0;
    for (const std::string& f : files) bytes += fileSize(f);
    e.put("inputBytes", double(bytes));
    e.put("inputFiles", double(files.size()));

    ConvertResult cr;
    ConvertOptions co;
    if (Status s = convertScenes(scenePath, remeshPath, co, cr); !s) die(s.message);
    std::vector<unsigned char> glb;
    e.put("writeMem", timeIt(reps, [&] {
            glb.clear();
            if (Status s = writeSceneGlbToMemory(cr.original, cr.remesh, cr.primitives, co.write, glb); !s)
              die(s.message);
          }));
    e.put("writeFile", timeIt(reps, [&] {
            if (Status s = writeScene(outWrite, cr.original, cr.remesh, cr.primitives, co.write); !s) die(s.message);
          }));
    e.put("outputBytes", double(fileSize(outWrite)));
  }
  e.put("ioFloor", timeIt(reps, [&] {
          LoadedScene o, r;
          if (Status s = loadScene(scenePath, {}, o); !s) die(s.message);
          if (Status s = loadScene(remeshPath, {}, r); !s) die(s.message);
          if (Status s = writeScene(outFloor, o, r, passThrough(o, r), {}); !s) die(s.message);
        }));
  e.put("floorBytes", double(fileSize(outFloor)));
  std::fflush(stdout);

  progress("convertFiles");
  {
    std::vector<double> load, pair, xfer, optimize, write, total;
    ConvertOptions co;
    e.put("convert", timeIt(reps, [&] {
            ConvertReport rep;
            if (Status s = convertFiles(scenePath, remeshPath, outConvert, co, rep); !s) die(s.message);
            load.push_back(rep.times.load);
            pair.push_back(rep.times.pair);
            xfer.push_back(rep.times.transfer);
            optimize.push_back(rep.times.optimize);
            write.push_back(rep.times.write);
            total.push_back(rep.times.total);
          }));
    e.put("cvLoad", median(load));
    e.put("cvPair", median(pair));
    e.put("cvTransfer", median(xfer));
    e.put("cvOptimize", median(optimize));
    e.put("cvWrite", median(write));
    e.put("cvTotal", median(total));
  }
  std::fflush(stdout);

  e.put("childRss", double(peakRssKb()));
  std::fflush(stdout);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Parent: runs the cases, prints the tables.
// ---------------------------------------------------------------------------------------------
using Record = std::map<std::string, std::string>;

// The CLI as its own process on one case, up to 3 times: median wall time, largest peak RSS.
// Run from the top-level process, which stays small: a forked child's ru_maxrss counts the
// pages of the process it was forked from (Linux keeps the high-water mark across exec), so
// spawned from a case's child, which holds the generated surfaces and results, the CLI's figure
// would be that child's size.
std::pair<double, long> measureCli(const std::string& cli, const std::string& scene, const std::string& remesh,
                                   const std::string& out, int reps) {
  std::vector<double> wall;
  long rss = 0;
  for (int r = 0; r < std::max(1, std::min(reps, 3)); ++r) {
    ProcessResult p = runProcess({cli, scene, remesh, "-o", out, "-q"}, false, false);
    if (p.status != 0) return {std::nan(""), 0};
    wall.push_back(p.wall);
    rss = std::max(rss, p.maxRssKb);
  }
  return {median(wall), rss};
}

// The CLI's own transfer stage (its --report's seconds.transfer: pairing's index and every
// transfer) at --threads 1 and at --threads 2, runs alternating, the median of each. The CLI is
// what users run, with the malloc settings it makes for itself (src/cli/main.cpp, tuneMalloc:
// nothing given back to the kernel mid-run); the library figures above run under glibc's
// defaults, which at 2 threads pay more for the memory refaulted between stages.
std::pair<double, double> measureCliThreads(const std::string& cli, const std::string& scene, const std::string& remesh,
                                            const std::string& outDir, int reps) {
  std::vector<double> t1, t2;
  auto transferSeconds = [](const std::string& report) {
    std::ifstream in(report);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("\"transfer\":");
    return at == std::string::npos ? std::nan("") : std::atof(text.c_str() + at + 11);
  };
  for (int r = 0; r < std::max(3, std::min(reps, 7)); ++r)
    for (int threads : {1, 2}) {
      const std::string report = outDir + "/threads" + std::to_string(threads) + ".json";
      ProcessResult p = runProcess({cli, scene, remesh, "-o", outDir + "/threads.glb", "-q", "--threads",
                                    std::to_string(threads), "--report", report},
                                   false, false);
      if (p.status != 0) return {std::nan(""), std::nan("")};
      (threads == 1 ? t1 : t2).push_back(transferSeconds(report));
    }
  return {median(t1), median(t2)};
}

struct CaseRun {
  std::string name;
  Record rec;
  long rssKb = 0;  // the child's peak RSS (wait4)
  double wall = 0;
  bool ok = false;
  double num(const std::string& k) const {
    auto it = rec.find(k);
    return it == rec.end() ? std::nan("") : std::atof(it->second.c_str());
  }
  std::string str(const std::string& k) const {
    auto it = rec.find(k);
    return it == rec.end() ? "" : it->second;
  }
};

std::string ms(double s) {
  if (!std::isfinite(s)) return "-";
  char b[32];
  const double v = s * 1e3;
  if (v >= 1000) std::snprintf(b, sizeof b, "%.0f", v);
  else if (v >= 100) std::snprintf(b, sizeof b, "%.0f", v);
  else if (v >= 10) std::snprintf(b, sizeof b, "%.1f", v);
  else std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}
std::string ratio(double x) {
  if (!std::isfinite(x)) return "-";
  char b[32];
  if (x >= 100) std::snprintf(b, sizeof b, "%.0fx", x);
  else if (x >= 10) std::snprintf(b, sizeof b, "%.1fx", x);
  else std::snprintf(b, sizeof b, "%.2fx", x);
  return b;
}
std::string count(double x) {
  if (!std::isfinite(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f", x);
  return b;
}
std::string mb(double bytes) {
  if (!std::isfinite(bytes)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", bytes / (1024.0 * 1024.0));
  return b;
}

std::string cpuWall(double cpu, double wall) {
  if (!std::isfinite(cpu) || !std::isfinite(wall) || wall <= 0) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", cpu / wall);
  return b;
}

// A share as a whole percent, "-" when unknown.
std::string percent(double share) {
  if (!std::isfinite(share)) return "-";
  return std::to_string(int(std::lround(100 * share))) + "%";
}

// "HEAD abc1234, 5 files modified under src/ include/" of the source tree, for the record.
std::string sourceState() {
  const std::string dir = UVP_SOURCE_DIR;
  std::string out;
  auto run = [](const std::string& cmd) {
    std::string r;
    if (FILE* p = popen(cmd.c_str(), "r")) {
      char b[256];
      while (std::fgets(b, sizeof b, p)) r += b;
      pclose(p);
    }
    while (!r.empty() && (r.back() == '\n' || r.back() == ' ')) r.pop_back();
    return r;
  };
  const std::string head = run("git -C '" + dir + "' rev-parse --short HEAD 2>/dev/null");
  if (head.empty()) return "unknown (no git)";
  const std::string dirty =
      run("git -C '" + dir + "' status --porcelain -- src include 2>/dev/null | wc -l");
  return "HEAD " + head + ", " + dirty + " uncommitted file(s) under src/ include/";
}

std::string loadAverage() {
  FILE* f = std::fopen("/proc/loadavg", "r");
  if (!f) return "?";
  char b[128] = {0};
  if (!std::fgets(b, sizeof b, f)) b[0] = 0;
  std::fclose(f);
  std::string s(b);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

struct Table {
  std::vector<std::string> head;
  std::vector<std::vector<std::string>> rows;
  void print() const {
    std::printf("|");
    for (auto& h : head) std::printf(" %s |", h.c_str());
    std::printf("\n|");
    for (size_t i = 0; i < head.size(); ++i) std::printf("---|");
    std::printf("\n");
    for (auto& r : rows) {
      std::printf("|");
      for (auto& c : r) std::printf(" %s |", c.c_str());
      std::printf("\n");
    }
    std::printf("\n");
  }
};

Record parseRecord(const std::string& text) {
  Record r;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    size_t eq = line.find('=');
    if (eq != std::string::npos) r[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return r;
}

struct Goal {
  std::string what, measured, verdict;
};

int runParent(const Options& opt) {
  std::vector<std::string> names;
  for (const GenCase& c : generatedCases()) names.push_back(c.name);
  std::vector<std::string> real;
  if (fs::is_directory(opt.cases)) {
    for (auto& e : fs::directory_iterator(opt.cases))
      if (e.is_directory() && fs::exists(e.path() / "scene.glb") && fs::exists(e.path() / "remesh.glb"))
        real.push_back(e.path().filename().string());
    std::sort(real.begin(), real.end());
  } else {
    std::fprintf(stderr, "uvp-perf: %s: not a folder; real cases skipped\n", opt.cases.c_str());
  }
  names.insert(names.end(), real.begin(), real.end());
  if (!opt.only.empty())
    names.erase(std::remove_if(names.begin(), names.end(),
                               [&](const std::string& n) { return n.find(opt.only) == std::string::npos; }),
                names.end());

  char tmpl[] = "/tmp/uvp-perf-XXXXXX";
  if (!mkdtemp(tmpl)) die("mkdtemp failed");
  const std::string tmp = tmpl;
  // Children run this very binary even if the file is rebuilt meanwhile.
  const std::string self = "/proc/self/exe";

  long baselineRss = 0;
  if (!opt.cli.empty()) {
    ProcessResult p = runProcess({opt.cli, "--version"}, false, true);
    baselineRss = p.maxRssKb;
  }

  std::vector<CaseRun> runs;
  const auto start = Clock::now();
  const std::string loadBefore = loadAverage();
  const std::string source = sourceState();
  for (const std::string& n : names) {
    std::fprintf(stderr, "uvp-perf: case %s (%.0f s so far)\n", n.c_str(), seconds(start, Clock::now()));
    std::vector<std::string> argv = {self, "--case", n, "--tmp", tmp, "--reps", std::to_string(opt.reps),
                                     "--cases", opt.cases, "--cli", "-"};  // the CLI runs from here, below
    if (opt.quick) argv.push_back("--quick");
    ProcessResult p = runProcess(argv, true, false);
    CaseRun run;
    run.name = n;
    run.rec = parseRecord(p.out);
    run.rssKb = p.maxRssKb;
    run.wall = p.wall;
    run.ok = p.status == 0;
    if (!run.ok) std::fprintf(stderr, "uvp-perf: case %s failed (exit %d)\n", n.c_str(), p.status);
    if (run.ok && !opt.cli.empty()) {
      std::fprintf(stderr, "  [%s] CLI process\n", n.c_str());
      const bool generated = n.rfind("gen_", 0) == 0;  // the child left its generated inputs in tmp/<case>
      const fs::path in = generated ? fs::path(tmp) / n : fs::path(opt.cases) / n;
      const auto [wall, rss] = measureCli(opt.cli, (in / "scene.glb").string(), (in / "remesh.glb").string(),
                                          (fs::path(tmp) / (n + "_out") / "cli.glb").string(), opt.reps);
      if (std::isnan(wall)) {
        std::fprintf(stderr, "uvp-perf: case %s: the CLI failed\n", n.c_str());
        run.ok = false;
      }
      const auto [cli1, cli2] = measureCliThreads(opt.cli, (in / "scene.glb").string(), (in / "remesh.glb").string(),
                                                  (fs::path(tmp) / (n + "_out")).string(), opt.reps);
      run.rec["cliTransfer1"] = std::to_string(cli1);
      run.rec["cliTransfer2"] = std::to_string(cli2);
      run.rec["cliWall"] = std::to_string(wall);
      run.rec["cliRss"] = std::to_string(rss);
      run.rec["cliOutputBytes"] = std::to_string(fileSize((fs::path(tmp) / (n + "_out") / "cli.glb").string()));
    }
    runs.push_back(std::move(run));
    if (!opt.keepTmp) {
      std::error_code ec;
      fs::remove_all(fs::path(tmp) / n, ec);  // generated inputs: can be large
      fs::remove_all(fs::path(tmp) / (n + "_out"), ec);
    }
  }
  if (!opt.keepTmp) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
  }
  if (!opt.raw.empty()) {
    if (FILE* f = std::fopen(opt.raw.c_str(), "w")) {
      std::fprintf(f, "baselineRssKb=%ld\n", baselineRss);
      for (const CaseRun& r : runs) {
        std::fprintf(f, "[%s]\nexit=%d\nchildRssKb=%ld\nchildWall=%.3f\n", r.name.c_str(), r.ok ? 0 : 1, r.rssKb, r.wall);
        for (const auto& [k, v] : r.rec) std::fprintf(f, "%s=%s\n", k.c_str(), v.c_str());
      }
      std::fclose(f);
    }
  }

  auto label = [](const CaseRun& r) {
    std::string l = r.str("label");
    return l.empty() ? r.name : l;
  };

  std::printf("# uvp-perf%s\n\n", opt.quick ? " (--quick)" : "");
  std::printf("Medians of up to %d repetitions per figure, in milliseconds (runs over 20 s are repeated "
              "3 times at most); hardware threads: %u. Core timings are single-threaded (threads = 1) unless "
              "the column says otherwise. Total bench time %.0f s. /proc/loadavg before: %s; after: %s (other "
              "processes on a shared machine inflate wall times and deflate the 2-thread speed-up; the CPU/wall "
              "columns show it: about 1.0 for an unstarved 1-thread run, up to 2.0 for 2 threads; host steal is the share of "
              "the machine's CPU time the hypervisor gave to others while the default transfer ran, from /proc/stat: a "
              "2-thread run with 2 threads' work shows up to 50%% when one virtual CPU keeps losing its core).\n\n",
              opt.reps, std::thread::hardware_concurrency(), seconds(start, Clock::now()), loadBefore.c_str(),
              loadAverage().c_str());
  std::printf("Source tree when the run started: %s. The library is linked in statically: the figures belong to the "
              "tree as it was when uvp-perf was last built.\n\n",
              source.c_str());

  // ---- sizes
  {
    std::printf("## Cases\n\n");
    Table t{{"case", "original tris", "original verts", "remesh quads", "remesh tris", "remesh verts", "output verts",
             "output tris", "verts added by seams", "straddling tris", "input MB (files+images)", "status"}};
    for (const CaseRun& r : runs)
      t.rows.push_back({label(r), count(r.num("srcTris")), count(r.num("srcVerts")),
                        r.str("kind") == "generated" ? count(r.num("tgtQuads")) : "-", count(r.num("tgtTris")),
                        count(r.num("tgtVerts")), count(r.num("outVerts")), count(r.num("outTris")),
                        count(r.num("addedVerts")), count(r.num("straddling")), mb(r.num("inputBytes")),
                        r.ok ? "ok" : "FAILED"});
    t.print();
  }
  // ---- core
  {
    std::printf("## Core: spatial index + transferUVs (ms, threads = 1)\n\n");
    std::printf("Every transferUVs call builds its own index; `BVH build` is the SurfaceIndex constructor alone. "
                "`paper scan` is Method::PaperLinearScan, run ONCE (not repeated) where marked `(1 run)`.\n\n");
    Table t{{"case", "BVH build", "BVH build, 2 threads", "paper scan", "paper kd-tree", "exact off+point", "exact cut+point (no refine, no vote)",
             "exact cut+refine+point (no vote)", "default (cut+refine+vote+l2)", "default, 2 threads", "reps",
             "CPU/wall 1 thread", "CPU/wall 2 threads", "host steal 1 / 2 threads", "threads 1 vs 2 identical"}};
    for (const CaseRun& r : runs) {
      std::string scan = ms(r.num("linear"));
      if (r.num("linearReps") == 1) scan += " (1 run)";
      if (std::isfinite(r.num("linearCpu")) && r.num("linear") > 1.0)
        scan += ", CPU/wall " + cpuWall(r.num("linearCpu"), r.num("linear"));
      if (r.num("linearReps") == 0) scan = "skipped (--quick)";
      t.rows.push_back({label(r), ms(r.num("bvh")), ms(r.num("bvh2")), scan, ms(r.num("paper")), ms(r.num("offpoint")),
                        ms(r.num("cutpoint0")), ms(r.num("cutpoint")), ms(r.num("default1")), ms(r.num("default2")),
                        count(r.num("reps")), cpuWall(r.num("default1Cpu"), r.num("default1")),
                        cpuWall(r.num("default2Cpu"), r.num("default2")),
                        percent(r.num("default1Steal")) + " / " + percent(r.num("default2Steal")),
                        r.rec.count("deterministic") ? (r.num("deterministic") == 1 ? "OK" : "FAIL") : "-"});
    }
    t.print();
  }
  // ---- derived stages
  {
    std::printf("## Core stages, derived by differences (ms, threads = 1)\n\n");
    std::printf("match+regions = off+point - BVH build; cut = cut+point(no refine) - off+point; refine = "
                "cut+refine+point - cut+point(no refine); vote+l2 fit = default - cut+refine+point (the stage probes run without the region vote); seams+fit = "
                "default - off+point. Differences of medians: small negative values are noise.\n\n");
    Table t{{"case", "BVH build", "match+regions", "seam cut", "refine", "vote+l2 fit", "seams+fit total", "default",
             "seams+fit share"}};
    for (const CaseRun& r : runs) {
      const double d = r.num("default1"), off = r.num("offpoint");
      t.rows.push_back({label(r), ms(r.num("bvh")), ms(off - r.num("bvh")), ms(r.num("cutpoint0") - off),
                        ms(r.num("cutpoint") - r.num("cutpoint0")), ms(d - r.num("cutpoint")), ms(d - off), ms(d),
                        std::isfinite(d) ? std::to_string(int(std::lround(100 * (d - off) / d))) + "%" : "-"});
    }
    t.print();
  }
  // ---- ratios
  {
    std::printf("## Ratios\n\n");
    std::printf("scan / default: paper linear scan time over the default transfer (both 1 thread; higher = default "
                "faster). exact / kd: exact off+point over paper kd-tree. default / kd: full default over paper "
                "kd-tree. CLI / floor: convertFiles over the I/O floor. 2-thread speed-up: default at 1 thread over "
                "default at 2 threads. (CPU) columns: the same 1-thread ratios from process CPU time instead of wall "
                "time, which other processes on the machine barely affect. CLI 1 / 2 threads: the CLI's own transfer "
                "stage (its --report's seconds.transfer) at --threads 1 over --threads 2, separate processes "
                "alternating, medians; the CLI runs with its own malloc settings (nothing given back to the kernel "
                "mid-run), the library rows above under glibc's defaults.\n\n");
    Table t{{"case", "scan / default", "scan / default (CPU)", "exact / kd", "exact / kd (CPU)", "default / kd",
             "convertFiles / I/O floor", "2-thread speed-up", "CLI transfer ms 1 / 2 threads", "CLI 2-thread speed-up"}};
    for (const CaseRun& r : runs)
      t.rows.push_back({label(r), ratio(r.num("linear") / r.num("default1")),
                        ratio(r.num("linearCpu") / r.num("default1Cpu")), ratio(r.num("offpoint") / r.num("paper")),
                        ratio(r.num("offpointCpu") / r.num("paperCpu")), ratio(r.num("default1") / r.num("paper")),
                        ratio(r.num("convert") / r.num("ioFloor")), ratio(r.num("default1") / r.num("default2")),
                        ms(r.num("cliTransfer1")) + " / " + ms(r.num("cliTransfer2")),
                        ratio(r.num("cliTransfer1") / r.num("cliTransfer2"))});
    t.print();
  }
  // ---- files
  {
    std::printf("## Whole job and I/O (ms; convertFiles uses the default options, threads = 0 = all)\n\n");
    std::printf("load = loadScene of both inputs; write = writeScene (file) / writeSceneGlbToMemory of the default "
                "result; I/O floor = load both + writeScene of the remesh's own geometry (zero UVs), no transfer; "
                "convertFiles stage columns are its own ConvertReport::times (medians); CLI process = "
                "gltf-uvpreserve run as a child process (wall time, includes process start-up).\n\n");
    Table t{{"case", "load both", "write (file)", "write (memory)", "I/O floor", "convertFiles", "cf: load", "cf: pair",
             "cf: transfer", "cf: optimize", "cf: write", "CLI process", "output MB"}};
    for (const CaseRun& r : runs)
      t.rows.push_back({label(r), ms(r.num("load")), ms(r.num("writeFile")), ms(r.num("writeMem")), ms(r.num("ioFloor")),
                        ms(r.num("convert")), ms(r.num("cvLoad")), ms(r.num("cvPair")), ms(r.num("cvTransfer")),
                        ms(r.num("cvOptimize")), ms(r.num("cvWrite")), ms(r.num("cliWall")), mb(r.num("outputBytes"))});
    t.print();
  }
  // ---- memory
  {
    std::printf("## Peak memory (MB, ru_maxrss)\n\n");
    std::printf("CLI peak = gltf-uvpreserve on the case as its own process; baseline = the same binary running "
                "`--version` (%.1f MB: libraries, no data); net = CLI peak - baseline. bench child = this "
                "benchmark's child process for the case (holds generator data, several results and scenes at "
                "once, so it is an upper bound). Ratios are over the input bytes (scene + remesh + external "
                "images; embedded images are inside the files). CLI output / input: the size of the CLI's own "
                "output file over the same input bytes; where it exceeds 4x, the output alone is over the memory "
                "goal's budget.\n\n",
                baselineRss / 1024.0);
    Table t{{"case", "input MB", "CLI peak", "CLI net", "bench child peak", "CLI peak / input", "CLI net / input",
             "CLI output / input"}};
    for (const CaseRun& r : runs) {
      const double in = r.num("inputBytes"), cli = r.num("cliRss") * 1024.0, net = cli - baselineRss * 1024.0;
      t.rows.push_back({label(r), mb(in), mb(cli), mb(net), mb(r.rssKb * 1024.0), ratio(cli / in), ratio(net / in),
                        ratio(r.num("cliOutputBytes") / in)});
    }
    t.print();
  }
  // ---- scaling
  const CaseRun *small = nullptr, *large = nullptr, *big = nullptr;
  for (const CaseRun& r : runs) {
    if (r.name == "gen_buckle_10k_10k") small = &r;
    if (r.name == "gen_buckle4x_40k_40k") large = &r;
    if (r.name == "gen_last_100k_120k") big = &r;
  }
  double scaleNorm = std::nan(""), scaleNormCpu = std::nan("");
  if (small && large) {
    std::printf("## Scaling: buckle 10k -> 10k vs the same surface at 4x vertices on both sides (40k -> 40k)\n\n");
    const double vs = small->num("srcVerts") + small->num("tgtVerts"), vl = large->num("srcVerts") + large->num("tgtVerts");
    const double vr = vl / vs;
    std::printf("Vertex ratio (original + remesh vertices): %.0f / %.0f = %.2fx. normalized = time ratio x 4 / "
                "vertex ratio (the time ratio for exactly 4x vertices, assuming local linearity).\n\n",
                vl, vs, vr);
    Table t{{"figure", "10k-class", "40k-class", "time ratio", "normalized to 4x vertices",
             "normalized, CPU time (1-thread figures)"}};
    const char* keys[][2] = {{"bvh", "BVH build"}, {"paper", "paper kd-tree"}, {"offpoint", "exact off+point"},
                             {"cutpoint0", "exact cut+point (no refine, no vote)"}, {"cutpoint", "exact cut+refine+point (no vote)"},
                             {"default1", "default, 1 thread"}, {"default2", "default, 2 threads"},
                             {"convert", "convertFiles"}, {"ioFloor", "I/O floor"}};
    for (auto& k : keys) {
      const double tr = large->num(k[0]) / small->num(k[0]);
      const std::string cpuKey = std::string(k[0]) + "Cpu";
      const bool oneThread = std::string(k[0]) != "default2" && small->rec.count(cpuKey);
      const double trCpu = oneThread ? large->num(cpuKey) / small->num(cpuKey) : std::nan("");
      if (std::string(k[0]) == "default1") { scaleNorm = tr * 4 / vr; scaleNormCpu = trCpu * 4 / vr; }
      t.rows.push_back({k[1], ms(small->num(k[0])), ms(large->num(k[0])), ratio(tr), ratio(tr * 4 / vr),
                        ratio(trCpu * 4 / vr)});
    }
    t.print();
  }

  // ---- goals
  std::vector<Goal> goals;
  auto verdict = [](bool met) { return std::string(met ? "met" : "MISSED"); };
  {
    Goal g{"default transfer at 100k -> 120k >= 100x faster than the paper's linear scan", "-", "not measured"};
    if (big && std::isfinite(big->num("linear"))) {
      const double x = big->num("linear") / big->num("default1"), x2 = big->num("linear") / big->num("default2");
      const double xc = big->num("linearCpu") / big->num("default1Cpu");
      g.measured = ratio(x) + " (1 thread each; CPU time: " + ratio(xc) + "; default at 2 threads: " + ratio(x2) + ")";
      g.verdict = verdict(x >= 100);
    }
    goals.push_back(g);
  }
  auto perCase = [&](const std::string& what, const std::function<double(const CaseRun&)>& f, bool lowerIsBetter,
                     double limit, bool bigOnly) {
    Goal g{what, "-", "not measured"};
    int n = 0, ok = 0;
    double worst = lowerIsBetter ? -1e300 : 1e300;
    std::string worstName;
    for (const CaseRun& r : runs) {
      if (bigOnly && r.num("tgtVerts") < 10000) continue;
      const double v = f(r);
      if (!std::isfinite(v)) continue;
      ++n;
      const bool good = lowerIsBetter ? v <= limit : v >= limit;
      ok += good;
      if (lowerIsBetter ? v > worst : v < worst) { worst = v; worstName = label(r); }
    }
    if (n) {
      g.measured = "met on " + std::to_string(ok) + "/" + std::to_string(n) + " cases; worst " + ratio(worst) + " (" +
                   worstName + ")";
      g.verdict = verdict(ok == n);
    }
    goals.push_back(g);
  };
  perCase("exact (off+point) <= 1.5x paper kd-tree", [](const CaseRun& r) { return r.num("offpoint") / r.num("paper"); },
          true, 1.5, false);
  perCase("exact (off+point) <= 1.5x paper kd-tree, by process CPU time",
          [](const CaseRun& r) { return r.num("offpointCpu") / r.num("paperCpu"); }, true, 1.5, false);
  perCase("whole CLI job (convertFiles) <= 3x the I/O floor",
          [](const CaseRun& r) { return r.num("convert") / r.num("ioFloor"); }, true, 3.0, false);
  perCase("2 threads >= 1.7x faster than 1 (default transfer), cases with >= 10k remesh vertices",
          [](const CaseRun& r) { return r.num("default1") / r.num("default2"); }, false, 1.7, true);
  perCase("2 threads >= 1.7x faster than 1 (default transfer), all cases",
          [](const CaseRun& r) { return r.num("default1") / r.num("default2"); }, false, 1.7, false);
  // Not a goal of its own: the same figure where the host took (almost) nothing from either run,
  // which tells the code's scaling from the machine's sharing.
  perCase("(the line above, counting only the cases whose 1- and 2-thread runs saw under 5% host steal)",
          [](const CaseRun& r) {
            const bool quiet = r.num("default1Steal") < 0.05 && r.num("default2Steal") < 0.05;
            return quiet ? r.num("default1") / r.num("default2") : std::nan("");
          }, false, 1.7, false);
  // Not the measure either (that is the median of repetitions in one process, above):
  // the CLI's transfer stage, each run a fresh process, whose first transfer finds cold caches
  // and untouched memory on both cores.
  perCase("(beside the goal: the CLI's own transfer stage, --threads 1 vs 2, a fresh process per run)",
          [](const CaseRun& r) { return r.num("cliTransfer1") / r.num("cliTransfer2"); }, false, 1.7, false);
  {
    Goal g{"4x vertices both sides <= 5x time (default transfer, 1 thread, normalized)", "-", "not measured"};
    if (std::isfinite(scaleNorm)) {
      g.measured = ratio(scaleNorm);
      g.verdict = verdict(scaleNorm <= 5);
    }
    goals.push_back(g);
    Goal c{"4x vertices both sides <= 5x time (default transfer, 1 thread, normalized), by process CPU time", "-",
           "not measured"};
    if (std::isfinite(scaleNormCpu)) {
      c.measured = ratio(scaleNormCpu);
      c.verdict = verdict(scaleNormCpu <= 5);
    }
    goals.push_back(c);
  }
  perCase("peak memory <= 4x (input files + images): CLI peak RSS, gross",
          [](const CaseRun& r) { return r.num("cliRss") * 1024.0 / r.num("inputBytes"); }, true, 4.0, false);
  perCase("peak memory <= 4x (input files + images): CLI peak RSS net of the process baseline",
          [&](const CaseRun& r) { return (r.num("cliRss") - baselineRss) * 1024.0 / r.num("inputBytes"); }, true, 4.0,
          false);
  {
    Goal g{"determinism: default transfer, threads 1 and 2 give identical arrays", "-", "not measured"};
    int n = 0, ok = 0;
    for (const CaseRun& r : runs)
      if (r.rec.count("deterministic")) { ++n; ok += r.num("deterministic") == 1; }
    if (n) {
      g.measured = std::to_string(ok) + "/" + std::to_string(n) + " cases identical";
      g.verdict = ok == n ? "OK" : "FAIL";
    }
    goals.push_back(g);
  }
  std::printf("## Goals\n\n");
  Table t{{"goal", "measured", "verdict"}};
  for (const Goal& g : goals) t.rows.push_back({g.what, g.measured, g.verdict});
  t.print();

  int failed = 0;
  for (const CaseRun& r : runs) failed += !r.ok;
  return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  opt.cases = (fs::path(UVP_SOURCE_DIR) / ".." / "shared" / "cases").lexically_normal().string();
  bool repsGiven = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) die(a + " needs a value");
      return argv[++i];
    };
    if (a == "--quick") opt.quick = true;
    else if (a == "--reps") { opt.reps = std::max(1, std::atoi(value().c_str())); repsGiven = true; }
    else if (a == "--cases") opt.cases = value();
    else if (a == "--only") opt.only = value();
    else if (a == "--cli") opt.cli = value();
    else if (a == "--tmp") opt.tmp = value();
    else if (a == "--case") opt.childCase = value();
    else if (a == "--profile") opt.profile = value();
    else if (a == "--keep-tmp") opt.keepTmp = true;
    else if (a == "--raw") opt.raw = value();
    else if (a == "--loop-trace") opt.loopTrace = value();
    else if (a == "-h" || a == "--help") {
      std::printf("usage: uvp-perf [--quick] [--reps N] [--cases DIR] [--only SUBSTRING] [--cli PATH] [--keep-tmp]\n"
                  "Prints Markdown tables of transfer speed and memory (see bench/README.md).\n");
      return 0;
    } else die("unknown argument '" + a + "' (see --help)");
  }
  if (opt.quick && !repsGiven) opt.reps = 2;
  if (opt.cli == "-") opt.cli.clear();
  else if (opt.cli.empty() && opt.childCase.empty()) {
    const fs::path beside = fs::path(selfExe()).parent_path() / "gltf-uvpreserve";
    if (fs::exists(beside)) opt.cli = beside.string();
    else std::fprintf(stderr, "uvp-perf: no gltf-uvpreserve beside this binary; CLI columns skipped (--cli PATH)\n");
  }
  if (!opt.loopTrace.empty() && opt.profile.empty()) die("--loop-trace needs --case and --profile");
  if (!opt.childCase.empty()) {
    if (opt.tmp.empty()) die("--case needs --tmp");
    return runCase(opt);
  }
  return runParent(opt);
}
