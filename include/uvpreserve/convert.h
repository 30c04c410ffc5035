// convert.h -- the whole job on glTF scenes, as the CLI and engine import steps call it.
//
// Loads the original (textured) scene and the remeshed one, pairs each remeshed primitive with
// the original primitive(s) it came from (pairing.h), transfers TEXCOORD_0 and the material
// (transfer.h), splits the result per material, optimizes the vertex order (meshoptimizer),
// measures the texel error (quality.h) and writes a GLB / glTF (gltf.h).
//
// Three entry points, all with the same pipeline and the same ConvertReport:
//   convertScenes   files in, the result in memory (ConvertResult), nothing written;
//   convertFiles    files in, a file out (written atomically); optionally keeps the result;
//   convertBuffers  GLB / self-contained .gltf bytes in, GLB bytes out; no file system at all.
//
// Never prints, never exits, never throws for bad input: every failure comes back as a Status
// (status.h) whose kind matches the CLI's exit codes and whose message is one line naming the
// input and the reason. Thread-safe in the sense that independent calls may run concurrently;
// one call uses up to TransferOptions::threads worker threads internally. Those threads are kept,
// asleep, between calls (one set per process, serving one parallel loop at a time; a loop that
// finds them busy, as a concurrent call's would, starts threads of its own for its duration).
//
// Link: gltf_uvpreserve::uvpreserve (CMake) or `pkg-config --libs uvpreserve`.
#pragma once
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/pairing.h"
#include "uvpreserve/quality.h"
#include "uvpreserve/status.h"
#include "uvpreserve/transfer.h"

namespace uvp {

// Everything a conversion can be told. The defaults are the CLI's defaults.
struct ConvertOptions {
  TransferOptions transfer;    // method, seams, fit, refinement, max distance, threads (transfer.h)
  PairingOptions pairing;      // explicit --pair names, geometry sampling (pairing.h)
  LoadOptions load;            // external URI policy (gltf.h)
  WriteOptions write;          // generator string (gltf.h)
  bool optimize = true;  // meshoptimizer vertex cache / fetch ordering of each output primitive
  // Normals: false keeps the remesh's (smooth area-weighted normals are computed when it has
  // none); true (--normals compute) always computes them.
  bool computeNormals = false;
  bool measureQuality = true;  // texel error of the result (quality.h), in the report
  // --align: when the remesh lies off the original as given (another up axis, unit or placement:
  // its vertices on average half an edge and 0.5% of the original's diagonal or more from the
  // surface), search the similarity transform that lays it on the original (the 24 quarter-turn
  // rotations at the original's scale and centre, refined by ICP), transfer there, and write the
  // output where the remesh lay (the transform goes into its placement, not its vertices). A remesh
  // lying on the original is left exactly as it is. ConvertReport::alignment says what was done.
  bool align = false;
  // Optional progress callback; empty by default. Called on the calling thread only, between
  // stages and between remeshed primitives, never concurrently. `stage` is the stage about to
  // run or running ("load", "pair", "transfer", "optimize", "quality", "write"), then "done";
  // `fraction` is the share of the whole job done so far, in [0, 1], never decreasing, and the
  // last call is ("done", 1.0) on success. The library itself never prints.
  std::function<void(const char* stage, double fraction)> progress;
};

struct OutputReport {  // one output primitive (a remeshed primitive splits per material)
  int material = -1;            // the original's material index
  std::string materialName;
  size_t vertices = 0, triangles = 0;  // as written (after the writer's stored weld)
  size_t measuredTriangles = 0;        // the transferred triangles `quality` samples (4 each); 0 on
                                       // originals without TEXCOORD_0 (no UVs by design, nothing to measure)
  TexelErrorStats quality;      // when measured
};

struct PrimitiveReport {
  std::string remeshLabel;             // MeshPrimitive::label() of the remeshed primitive
  std::vector<std::string> originals;  // labels of the original primitives it was paired with
  PairingRule rule = PairingRule::None;
  size_t originalsJoined = 0;          // of `originals`, those joined because it lies on them (Pairing::joined)
  TransferStats stats;
  size_t outputPrimitives = 0;         // after splitting by material
  std::vector<OutputReport> outputs;   // those output primitives
  TexelErrorStats quality;             // over all of them, when measured
};

// What ConvertOptions::align did. Distances are in the original's units, over a spread sample of
// the remesh's vertices (at most 2,048), each to its closest point on the original.
struct RemeshAlignment {
  bool requested = false; // ConvertOptions::align was set
  // The remesh lay off the original as given (the placement warning's test, convert.cpp)...
  bool liesOffAsGiven = false;
  // ...or 0.5% of the original's diagonal or more from it on average (a coarse remesh moved by
  // less than half its edge passes that test), so a placement was searched; one of the second
  // kind is applied only where it lays the remesh at half the distance or less.
  bool searched = false;
  bool applied = false;   // one was found that lays it on the original, and the transfer ran there
  // The transform applied (identity unless applied): world space (less origin) of the remesh to
  // the original's, x -> scale * rotation * x + translation.
  glm::dmat4 originalFromRemesh{1.0};
  double scale = 1.0;
  glm::dmat3 rotation{1.0};  // orthogonal: a mirror (determinant -1) when `mirrored`
  glm::dvec3 translation{0.0};
  // The remesh was laid on the original mirrored (an exporter negating an axis or swapping two:
  // a left shoe made a right one), taken only when no turn lays it on the original about as well.
  bool mirrored = false;
  double meanDistanceBefore = 0.0;  // as given
  double meanDistanceAfter = 0.0;   // at the placement found (also when not applied)
  double medianEdge = 0.0;          // the remesh's, at the placement found
  // Distinct rotations that lay the remesh on the original about as well as the one taken (a
  // shape symmetric under quarter turns): more than 1 makes the choice a guess (the one nearest
  // to the remesh's own orientation is taken), and the report warns.
  int equallyGoodPlacements = 0;
  std::string description;  // "turned 90 degrees about x, scaled by 0.001, moved by (1, 2, 3)"
};

struct StageTimes {  // seconds
  double load = 0, pair = 0, transfer = 0, optimize = 0, quality = 0, write = 0, total = 0;
};

struct ConvertReport {
  std::vector<PrimitiveReport> primitives;
  std::vector<std::string> warnings;   // one line each, ready to print
  std::vector<std::string> filesRead;
  size_t inputVertices = 0, outputVertices = 0;
  size_t outputPrimitives = 0;
  bool qualityMeasured = false;
  TexelErrorStats quality;             // over the whole output, when measured
  RemeshAlignment alignment;           // ConvertOptions::align
  StageTimes times;
};

// The in-memory result of a conversion before (or after) writing (for engines, tests, previews).
struct ConvertResult {
  LoadedScene original, remesh;
  std::vector<OutputPrimitive> primitives;
  // When quality is measured: per output primitive (same order as `primitives`), the texel error
  // of each of its samples, 4 per triangle in triangle order (quality.h), none on an output over
  // originals without TEXCOORD_0; else empty.
  std::vector<std::vector<double>> sampleErrors;
  ConvertReport report;
};

// convertScenes: loads `originalPath` and `remeshPath` (.glb, .gltf, .obj or .ply; external buffers and
// images resolved against each file's folder under options.load; the original also with
// LoadOptions::expandGpuInstances), pairs, transfers, optimizes and measures, without writing
// anything.
// Needs: both files readable; the original has TEXCOORD_0 on some primitive, and every paired
// original primitive without it has a material that samples no texture with TEXCOORD_0 (its
// triangles are then written with that material and no UVs, with a warning).
// Returns: success, with `result` filled (scenes, output primitives in world space, per-sample
// errors, report; report.times.write stays 0). On failure `result.report` holds what was known
// so far (warnings, files read) and the Status says why: InvalidInput (unreadable / invalid
// input, no triangles, no TEXCOORD_0), Unsupported (a required extension), Usage (a --pair name
// that matches nothing).
Status convertScenes(const std::string& originalPath, const std::string& remeshPath,
                     const ConvertOptions& options, ConvertResult& result);

// convertFiles: convertScenes, then writes `outputPath` (.glb, or .gltf with its .bin and images
// beside it) to a temporary file in the same folder and renames it into place, so a failure
// never leaves a partial output (an existing file at `outputPath` is then left unchanged).
// Returns: as convertScenes, plus OutputFailed when the output cannot be written. `report` is
// filled in every case (report.filesRead: every file read, inputs first).
Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertReport& report);

// Same as above, and keeps the whole in-memory result (geometry, per-sample errors, report) in
// `result`, e.g. to draw a preview (preview.h) of what was written. With options.write.quantize
// its primitives are welded but keep the transfer's triangle order: the writer orders the
// triangles once, after merging the vertices quantization makes equal (WriteOptions::orderStored),
// so the file holds the same triangles in another order.
Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertResult& result);

// Side products written together with the output, all or nothing (the CLI's --report, --preview
// and --depfile): called once the output's files are built in memory and the quality measured
// (`result` complete, its report counting what the file holds), before anything is written.
// `output` holds the output's files, the main one last. Add the side files to `side`. A failure
// returned here is convertFiles' result, and no file is written.
using SideFiles = std::function<Status(const ConvertResult& result, const std::vector<OutputFile>& output,
                                       std::vector<OutputFile>& side)>;

// Same as above, and writes the files `sideFiles` adds with the output: every file to a temporary
// first (writeFilesAtomically), then all renamed into place, the side files first and the
// output's main file last. So a failure of any of them (a side file's folder missing, say)
// leaves no file changed: a build system never sees a new output beside a failed exit code.
Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertResult& result,
                    const SideFiles& sideFiles);

// convertBuffers: the same job on bytes in memory, for engines and asset pipelines that never
// touch the file system. `scene` / `remesh` hold a .glb or a self-contained .gltf (JSON with
// data: URIs); external URIs are refused (InvalidInput), so nothing outside the buffers is read.
// The buffers are only read during the call and may be freed afterwards.
// Returns: success with `glbOut` replaced by the GLB bytes of the output (the same bytes
// convertFiles writes to a .glb) and `report` filled (report.filesRead empty); on failure
// `glbOut` is left empty and the Status names "scene buffer" or "remesh buffer" and the reason.
Status convertBuffers(const unsigned char* scene, size_t sceneSize, const unsigned char* remesh,
                      size_t remeshSize, const ConvertOptions& options, std::vector<unsigned char>& glbOut,
                      ConvertReport& report);

}  // namespace uvp
