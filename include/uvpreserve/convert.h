// The whole job, as the CLI and engine import steps call it: load both scenes, pair, transfer,
// optimize, write. Never prints, never exits; everything comes back as values.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/pairing.h"
#include "uvpreserve/quality.h"
#include "uvpreserve/status.h"
#include "uvpreserve/transfer.h"

namespace uvp {

struct ConvertOptions {
  TransferOptions transfer;
  PairingOptions pairing;
  LoadOptions load;
  WriteOptions write;
  bool optimize = true;  // meshoptimizer vertex cache / fetch ordering of each output primitive
  bool measureQuality = true;  // texel error of the result (quality.h), in the report
};

struct OutputReport {  // one output primitive (a remeshed primitive splits per material)
  int material = -1;            // the original's material index
  std::string materialName;
  size_t vertices = 0, triangles = 0;
  TexelErrorStats quality;      // when measured
};

struct PrimitiveReport {
  std::string remeshLabel;             // MeshPrimitive::label() of the remeshed primitive
  std::vector<std::string> originals;  // labels of the original primitives it was paired with
  PairingRule rule = PairingRule::None;
  TransferStats stats;
  size_t outputPrimitives = 0;         // after splitting by material
  std::vector<OutputReport> outputs;   // those output primitives
  TexelErrorStats quality;             // over all of them, when measured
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
  StageTimes times;
};

// The in-memory result of convert() before writing (for engines and tests).
struct ConvertResult {
  LoadedScene original, remesh;
  std::vector<OutputPrimitive> primitives;
  ConvertReport report;
};

// Loads, pairs and transfers, without writing.
Status convertScenes(const std::string& originalPath, const std::string& remeshPath,
                     const ConvertOptions& options, ConvertResult& result);

// Loads, pairs, transfers and writes `outputPath` atomically.
Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertReport& report);

}  // namespace uvp
