// The conversion report as JSON. nlohmann::json (the JSON library tinygltf already uses) with
// ordered_json, so keys come out in the documented order.
#include "uvpreserve/report.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

namespace uvp {

namespace {

using Json = nlohmann::ordered_json;

// JSON has no infinity: a sample without UVs (infinite error) is reported as null.
Json number(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

Json qualityJson(const TexelErrorStats& q) {
  Json j;
  j["samples"] = q.samples;
  j["median"] = number(q.median);
  j["p90"] = number(q.p90);
  j["p99"] = number(q.p99);
  j["max"] = number(q.max);
  j["share_over_1"] = q.shareOver1;
  j["share_over_10"] = q.shareOver10;
  return j;
}

Json fileJson(const std::string& path) {
  Json j;
  j["path"] = path;
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  j["bytes"] = ec ? Json(nullptr) : Json(uintmax_t(size));
  return j;
}

}  // namespace

std::string reportToJson(const ConvertReport& r, const ReportFiles& files) {
  Json j;
  j["schema"] = "gltf-uvpreserve-report/1";
  j["scene"] = fileJson(files.scene);
  j["remesh"] = fileJson(files.remesh);
  j["output"] = fileJson(files.output);
  if (files.outputBytes >= 0) j["output"]["bytes"] = Json(uintmax_t(files.outputBytes));
  j["input_vertices"] = r.inputVertices;
  j["output_vertices"] = r.outputVertices;
  j["output_primitives"] = r.outputPrimitives;
  j["quality"] = r.qualityMeasured ? qualityJson(r.quality) : Json(nullptr);
  Json prims = Json::array();
  for (const PrimitiveReport& p : r.primitives) {
    Json e;
    e["remesh"] = p.remeshLabel;
    e["originals"] = p.originals;
    e["pairing"] = pairingRuleName(p.rule);
    e["originals_joined"] = p.originalsJoined;
    const TransferStats& s = p.stats;
    e["vertices_in"] = s.targetVertices;
    e["vertices_out"] = s.outputVertices;
    e["triangles_in"] = s.targetTriangles;
    e["triangles_out"] = s.outputTriangles;
    e["vertices_added_by_seams"] = s.verticesAddedBySeams;
    e["triangles_added_by_seams"] = s.trianglesAddedBySeams;
    e["straddling_triangles"] = s.straddlingTriangles;
    e["straddling_share"] = s.targetTriangles ? double(s.straddlingTriangles) / double(s.targetTriangles) : 0.0;
    e["triangles_moved_by_region_vote"] = s.trianglesMovedByRegionVote;
    e["unmatched_corners"] = s.unmatchedCorners;
    e["distance"] = {{"mean", s.meanDistance}, {"max", s.maxDistance}};
    e["winding_reversed"] = s.windingReversed;
    e["normals_reversed"] = s.normalsReversed;
    e["quality"] = r.qualityMeasured ? qualityJson(p.quality) : Json(nullptr);
    Json outs = Json::array();
    for (const OutputReport& o : p.outputs) {
      Json oj;
      oj["material"] = o.material >= 0 ? Json(o.material) : Json(nullptr);
      oj["material_name"] = o.materialName;
      oj["vertices"] = o.vertices;
      oj["triangles"] = o.triangles;
      oj["measured_triangles"] = o.measuredTriangles;
      oj["quality"] = r.qualityMeasured ? qualityJson(o.quality) : Json(nullptr);
      outs.push_back(std::move(oj));
    }
    e["outputs"] = std::move(outs);
    prims.push_back(std::move(e));
  }
  j["primitives"] = std::move(prims);
  if (r.alignment.requested) {
    const RemeshAlignment& a = r.alignment;
    Json m = Json::array();  // column-major, as a glTF node's matrix
    for (int c = 0; c < 4; ++c)
      for (int k = 0; k < 4; ++k) m.push_back(a.originalFromRemesh[c][k]);
    j["alignment"] = {{"lies_off_as_given", a.liesOffAsGiven},
                      {"searched", a.searched},
                      {"applied", a.applied},
                      {"matrix", std::move(m)},
                      {"scale", a.scale},
                      {"mirrored", a.mirrored},
                      {"description", a.description},
                      {"mean_distance_before", a.meanDistanceBefore},
                      {"mean_distance_after", a.meanDistanceAfter},
                      {"median_edge", a.medianEdge},
                      {"equally_good_placements", a.equallyGoodPlacements}};
  }
  j["warnings"] = r.warnings;
  j["files_read"] = r.filesRead;
  const StageTimes& t = r.times;
  j["seconds"] = {{"load", t.load},         {"pair", t.pair},   {"transfer", t.transfer}, {"optimize", t.optimize},
                  {"quality", t.quality},   {"write", t.write}, {"total", t.total}};
  return j.dump(2) + "\n";
}

}  // namespace uvp
