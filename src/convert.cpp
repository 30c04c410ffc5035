// The whole job, one stage after the other: load both scenes, pair primitives, transfer UVs per
// remeshed primitive, split by material, optimize, measure, write (with a second thread, the
// measurement runs beside the serial triangle ordering: the optimize stage's, or the writer's).
// Each stage is one call; the helpers below only move data between the plain structs the
// stages share.
#include "uvpreserve/convert.h"

#include <algorithm>
#include <cctype>
#include <memory>
#include <chrono>
#include <filesystem>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <string>

#include "align.h"
#include "optimize.h"
#include "deformation.h"
#include "transfer_internal.h"

namespace uvp {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool anyNameMatches(const std::vector<MeshPrimitive>& prims, const std::string& name) {
  for (const auto& p : prims)
    if (p.nodeName == name || p.meshName == name) return true;
  return false;
}

// --pair names that match nothing are a typo the user wants to hear about, not a silent fallback.
Status checkExplicitPairs(const ConvertOptions& options, const LoadedScene& original, const LoadedScene& remesh) {
  for (const auto& [r, o] : options.pairing.explicitPairs) {
    const std::string pair = "--pair " + r + "=" + o;
    if (r.empty() || o.empty()) return Status::error(ErrorKind::Usage, pair + ": expected REMESH_NAME=ORIGINAL_NAME");
    if (!anyNameMatches(remesh.primitives, r))
      return Status::error(ErrorKind::Usage, pair + ": " + remesh.path + " has no node or mesh named '" + r + "'");
    if (!anyNameMatches(original.primitives, o))
      return Status::error(ErrorKind::Usage, pair + ": " + original.path + " has no node or mesh named '" + o + "'");
  }
  return Status::success();
}

bool hasTexCoord0(const MeshPrimitive& p) { return !p.uvs.empty() && p.uvs.size() == p.positions.size(); }

// The paired originals as one surface; group g of a triangle is the g-th distinct original
// material (in order of the originals), so the split afterwards is one primitive per material
// (and per set of KHR_materials_variants mappings, where originals of one material differ).
// An original without TEXCOORD_0 (allowed where its material samples no texture with it) is a
// group of its own, with (0, 0) as its UVs for the transfer: its triangles come out with the
// material and no UVs. A single original (the usual case) is lent rather than copied, like the
// target below, and given back when the surface goes.
class PairedSurface {
 public:
  PairedSurface(LoadedScene& original, const std::vector<size_t>& paired) {
    if (paired.size() == 1) {
      lent_ = &original.primitives[paired[0]];
      groupMaterial_.push_back(lent_->material);
      groupHasUVs_.push_back(hasTexCoord0(*lent_));
      groupUVQuantum_.push_back(groupHasUVs_[0] ? lent_->uvQuantum : 0.0);
      groupVariants_.push_back(lent_->variants);
      surface_.positions = std::move(lent_->positions);
      surface_.indices = std::move(lent_->indices);
      if (groupHasUVs_[0]) {
        surface_.uvs = std::move(lent_->uvs);
        surface_.uvSets = std::move(lent_->uvSets);
        surface_.tangents = std::move(lent_->tangents);
      } else {
        surface_.uvs.assign(surface_.positions.size(), glm::vec2(0.0f));
      }
      groupHasTangents_.push_back(!surface_.tangents.empty());
      surface_.colors = std::move(lent_->colors);
      colorAlpha_ = lent_->colorAlpha;
      surface_.group.assign(surface_.indices.size() / 3, 0);
      return;
    }
    // Vertex colours when any paired primitive has them: white (COLOR_0 multiplies the base
    // colour, so white changes nothing) for the ones without.
    bool colors = false;
    for (size_t oi : paired) {
      colors = colors || !original.primitives[oi].colors.empty();
      colorAlpha_ = colorAlpha_ || original.primitives[oi].colorAlpha;
    }
    // Further UV sets: as many as the richest paired primitive has; a primitive without one
    // gives its vertices (0, 0) there (no material of its own samples that set).
    // Tangents when any paired primitive with TEXCOORD_0 has them; a group has them when all
    // of its primitives do (the others' vertices get a placeholder, never written).
    bool tangents = false;
    for (size_t oi : paired)
      tangents = tangents || (hasTexCoord0(original.primitives[oi]) && !original.primitives[oi].tangents.empty());
    size_t sets = 0;
    for (size_t oi : paired)
      if (hasTexCoord0(original.primitives[oi])) sets = std::max(sets, original.primitives[oi].uvSets.size());
    surface_.uvSets.resize(sets);
    for (size_t oi : paired) {
      const MeshPrimitive& o = original.primitives[oi];
      const bool uvs = hasTexCoord0(o);
      int group = 0;
      while (size_t(group) < groupMaterial_.size() &&
             (groupMaterial_[size_t(group)] != o.material || groupHasUVs_[size_t(group)] != uvs ||
              groupVariants_[size_t(group)] != o.variants))
        ++group;
      if (size_t(group) == groupMaterial_.size()) {
        groupMaterial_.push_back(o.material), groupHasUVs_.push_back(uvs), groupHasTangents_.push_back(tangents && uvs);
        groupVariants_.push_back(o.variants);
        groupUVQuantum_.push_back(0.0);
      }
      if (uvs) groupUVQuantum_[size_t(group)] = std::max(groupUVQuantum_[size_t(group)], double(o.uvQuantum));
      const bool withTangents = uvs && !o.tangents.empty();
      if (!withTangents) groupHasTangents_[size_t(group)] = false;
      if (tangents) {
        if (withTangents) surface_.tangents.insert(surface_.tangents.end(), o.tangents.begin(), o.tangents.end());
        else surface_.tangents.resize(surface_.positions.size() + o.positions.size(), glm::vec4(1.0f, 0.0f, 0.0f, 1.0f));
      }
      const uint32_t base = uint32_t(surface_.positions.size());
      surface_.positions.insert(surface_.positions.end(), o.positions.begin(), o.positions.end());
      if (uvs) surface_.uvs.insert(surface_.uvs.end(), o.uvs.begin(), o.uvs.end());
      else surface_.uvs.resize(surface_.positions.size(), glm::vec2(0.0f));
      for (size_t k = 0; k < sets; ++k) {
        if (uvs && k < o.uvSets.size()) surface_.uvSets[k].insert(surface_.uvSets[k].end(), o.uvSets[k].begin(), o.uvSets[k].end());
        else surface_.uvSets[k].resize(surface_.positions.size(), glm::vec2(0.0f));
      }
      if (colors) {
        if (!o.colors.empty()) surface_.colors.insert(surface_.colors.end(), o.colors.begin(), o.colors.end());
        else surface_.colors.resize(surface_.positions.size(), glm::vec4(1.0f));
      }
      for (uint32_t i : o.indices) surface_.indices.push_back(base + i);
      surface_.group.insert(surface_.group.end(), o.indices.size() / 3, group);
    }
  }
  ~PairedSurface() {
    if (!lent_) return;
    lent_->positions = std::move(surface_.positions);
    lent_->indices = std::move(surface_.indices);
    if (groupHasUVs_[0]) {
      lent_->uvs = std::move(surface_.uvs);
      lent_->uvSets = std::move(surface_.uvSets);
      lent_->tangents = std::move(surface_.tangents);
    }
    lent_->colors = std::move(surface_.colors);
  }
  PairedSurface(const PairedSurface&) = delete;
  PairedSurface& operator=(const PairedSurface&) = delete;
  const SourceSurface& surface() const { return surface_; }
  const std::vector<int>& groupMaterial() const { return groupMaterial_; }
  const std::vector<bool>& groupHasUVs() const { return groupHasUVs_; }  // false: no TEXCOORD_0
  const std::vector<bool>& groupHasTangents() const { return groupHasTangents_; }  // all its originals have TANGENT
  const std::vector<std::vector<VariantMapping>>& groupVariants() const { return groupVariants_; }
  // The coarsest grid its originals' TEXCOORD_0 were stored on (MeshPrimitive::uvQuantum).
  const std::vector<double>& groupUVQuantum() const { return groupUVQuantum_; }
  bool colorAlpha() const { return colorAlpha_; }  // some paired COLOR_0 has alpha

 private:
  MeshPrimitive* lent_ = nullptr;
  SourceSurface surface_;
  std::vector<int> groupMaterial_;
  std::vector<bool> groupHasUVs_, groupHasTangents_;
  std::vector<std::vector<VariantMapping>> groupVariants_;  // KHR_materials_variants, per group
  std::vector<double> groupUVQuantum_;
  bool colorAlpha_ = false;
};

// A remesh primitive's arrays lent to the transfer as its target, moved rather than copied (on a
// large remesh they are the largest input arrays), and given back when the lender goes, on
// every path: the caller's scene holds them again once the transfer returns.
class LentTarget {
 public:
  explicit LentTarget(MeshPrimitive& r) : r_(r), withNormals_(r.normals.size() == r.positions.size()) {
    target_.positions = std::move(r.positions);
    target_.indices = std::move(r.indices);
    if (withNormals_) target_.normals = std::move(r.normals);
  }
  ~LentTarget() {
    r_.positions = std::move(target_.positions);
    r_.indices = std::move(target_.indices);
    if (withNormals_) r_.normals = std::move(target_.normals);
  }
  LentTarget(const LentTarget&) = delete;
  LentTarget& operator=(const LentTarget&) = delete;
  const TargetMesh& target() const { return target_; }

 private:
  MeshPrimitive& r_;
  const bool withNormals_;
  TargetMesh target_;
};

OutputPrimitive outputShell(const MeshPrimitive& r) {
  OutputPrimitive p;
  p.remeshNode = r.node;
  p.remeshMesh = r.mesh;
  p.remeshPrimitive = r.primitive;
  p.worldFromLocal = r.worldFromLocal;
  return p;
}

// One output primitive per group that has triangles, in group order. Vertices are renumbered in
// order of first use by that group's triangles, so only used vertices are kept. A group whose
// original has no TEXCOORD_0 gets no UVs (nor further UV sets); `withoutUVs` receives, per
// primitive added, whether it is such a one.
void splitByGroup(const MeshPrimitive& r, const TransferResult& tr, const PairedSurface& paired,
                  std::vector<OutputPrimitive>& out, std::vector<bool>& withoutUVs) {
  const std::vector<int>& groupMaterial = paired.groupMaterial();
  const std::vector<bool>& groupHasUVs = paired.groupHasUVs();
  const std::vector<bool>& groupHasTangents = paired.groupHasTangents();
  const bool colorAlpha = paired.colorAlpha();
  const size_t triangles = tr.indices.size() / 3;
  const bool haveNormals = tr.normals.size() == tr.positions.size() && !tr.normals.empty();
  const bool haveUVs = tr.uvs.size() == tr.positions.size();
  size_t sets = 0;  // the further UV sets, while each has one value per vertex
  while (sets < tr.uvSets.size() && tr.uvSets[sets].size() == tr.positions.size()) ++sets;
  const bool haveColors = tr.colors.size() == tr.positions.size() && !tr.colors.empty();
  auto groupOf = [&](size_t t) {
    int g = t < tr.group.size() ? tr.group[t] : 0;
    return (g >= 0 && size_t(g) < groupMaterial.size()) ? g : 0;
  };
  std::vector<uint32_t> newIndex(tr.positions.size(), UINT32_MAX);
  for (size_t g = 0; g < groupMaterial.size(); ++g) {
    OutputPrimitive p = outputShell(r);
    p.material = groupMaterial[g];
    p.variants = paired.groupVariants()[g];
    const bool uvs = haveUVs && groupHasUVs[g];
    const bool tangents = uvs && groupHasTangents[g] && tr.tangents.size() == tr.positions.size();
    const size_t groupSets = groupHasUVs[g] ? sets : 0;
    p.uvSets.resize(groupSets);
    p.colorAlpha = haveColors && colorAlpha;
    std::fill(newIndex.begin(), newIndex.end(), UINT32_MAX);
    for (size_t t = 0; t < triangles; ++t) {
      if (size_t(groupOf(t)) != g) continue;
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = tr.indices[3 * t + k];
        if (newIndex[v] == UINT32_MAX) {
          newIndex[v] = uint32_t(p.positions.size());
          p.positions.push_back(tr.positions[v]);
          if (haveNormals) p.normals.push_back(tr.normals[v]);
          if (uvs) p.uvs.push_back(tr.uvs[v]);
          for (size_t k = 0; k < groupSets; ++k) p.uvSets[k].push_back(tr.uvSets[k][v]);
          if (haveColors) p.colors.push_back(tr.colors[v]);
          if (tangents) p.tangents.push_back(tr.tangents[v]);
        }
        p.indices.push_back(newIndex[v]);
      }
    }
    if (!p.indices.empty()) out.push_back(std::move(p)), withoutUVs.push_back(!groupHasUVs[g]);
  }
}

// Progress shares of the whole job: load, pair, transfer, optimize, quality; write is the rest.
constexpr double kLoadEnd = 0.05, kPairEnd = 0.08, kTransferEnd = 0.80, kOptimizeEnd = 0.83, kQualityEnd = 0.97;

void notify(const ConvertOptions& options, const char* stage, double fraction) {
  if (options.progress) options.progress(stage, std::min(1.0, std::max(0.0, fraction)));
}

// The writer's options: its weld of equal stored vertices is part of the optimization, and with
// quantization (which always makes some vertices equal, and the triangles are ordered again
// after that weld) the ordering is left to it.
WriteOptions writeOptions(const ConvertOptions& options) {
  WriteOptions w = options.write;
  w.weldStored = w.weldStored && options.optimize;
  w.orderStored = w.weldStored && w.quantize;
  w.threads = options.transfer.threads;
  return w;
}

// The texel-error measurement when it is left to run beside the write (see convertLoaded): the
// original's indices the pairing built, which the meter reuses.
struct DeferredQuality {
  bool pending = false;
  std::vector<std::shared_ptr<const SurfaceIndex>> originalIndices;
};

// The original is read with each EXT_mesh_gpu_instancing instance in its place: a remesh may
// hold them as realized geometry, and each needs its surface.
LoadOptions originalLoadOptions(const ConvertOptions& options) {
  LoadOptions load = options.load;
  load.expandGpuInstances = true;
  load.originNearScene = true;
  return load;
}

// The remesh is read at the original's origin, so both are in one world space.
LoadOptions remeshLoadOptions(const ConvertOptions& options, const LoadedScene& original) {
  LoadOptions load = options.load;
  load.origin = original.origin;
  load.originNearScene = false;
  return load;
}

// World-space bounds of every primitive of a scene (false: no finite position).
// Widens [lo, hi] by the finite positions (`any`: whether it holds one yet); false while none.
bool growBounds(const std::vector<glm::vec3>& positions, glm::dvec3& lo, glm::dvec3& hi, bool any = false) {
  for (const glm::vec3& v : positions) {
    const glm::dvec3 d(v);
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) continue;
    lo = any ? glm::min(lo, d) : d;
    hi = any ? glm::max(hi, d) : d;
    any = true;
  }
  return any;
}

bool sceneBounds(const LoadedScene& scene, glm::dvec3& lo, glm::dvec3& hi) {
  bool any = false;
  for (const MeshPrimitive& p : scene.primitives) any = growBounds(p.positions, lo, hi, any);
  return any;
}

using detail::shortNumber;

// Why two things that should coincide (a remesh and its original) do not, from their bounding
// boxes: the remesh at a unit factor of the original's size (exported in other units), with two
// axes swapped (a Z-up file against a Y-up one), or moved. Empty when none of these fits.
std::string boundsHint(const glm::dvec3& olo, const glm::dvec3& ohi, const glm::dvec3& rlo, const glm::dvec3& rhi) {
  const glm::dvec3 eo = ohi - olo, er = rhi - rlo;
  const double dO = glm::length(eo), dR = glm::length(er);
  if (!(dO > 0.0) || !(dR > 0.0) || !std::isfinite(dO) || !std::isfinite(dR)) return {};
  const double ratio = dR / dO;
  struct Unit {
    double factor;
    const char *small, *large;
  };
  static const Unit units[] = {{1000, "millimetres", "metres"}, {100, "centimetres", "metres"},
                               {10, "millimetres", "centimetres"}, {25.4, "millimetres", "inches"},
                               {2.54, "centimetres", "inches"},    {39.3701, "inches", "metres"},
                               {3.28084, "feet", "metres"},        {12, "inches", "feet"},
                               {30.48, "centimetres", "feet"},     {304.8, "millimetres", "feet"}};
  for (const Unit& u : units) {
    if (std::abs(ratio / u.factor - 1.0) <= 0.03)
      return "the remesh is about " + shortNumber(u.factor) + "x the original's size, as if in " + u.small + " against " +
             u.large;
    if (std::abs(ratio * u.factor - 1.0) <= 0.03)
      return "the remesh is about 1/" + shortNumber(u.factor) + " of the original's size, as if in " + u.large + " against " +
             u.small;
  }
  if (ratio > 1.25 || ratio < 0.8) return "the remesh is " + shortNumber(ratio, 3) + "x the original's size";
  // The same size: the same extents, or the same with two axes swapped, and where.
  auto sameExtents = [&](const glm::dvec3& a) { return glm::length(a - er) <= 0.05 * dO; };
  const char* axis = "xyz";
  if (!sameExtents(eo))
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b) {
        glm::dvec3 swapped = eo;
        std::swap(swapped[a], swapped[b]);
        if (sameExtents(swapped))
          return std::string("the remesh's extents are the original's with ") + axis[a] + " and " + axis[b] +
                 " swapped, as if rotated by 90 degrees" + (a == 1 && b == 2 ? " (a Z-up file against a Y-up one)" : "");
      }
  if (!sameExtents(eo)) return {};
  const glm::dvec3 moved = (rlo + rhi - olo - ohi) * 0.5;
  if (glm::length(moved) <= 0.05 * dO) return {};  // (the same box, as far as boxes tell)
  return "the remesh is the original's size, moved by (" + shortNumber(moved.x) + ", " + shortNumber(moved.y) + ", " +
         shortNumber(moved.z) + ")";
}

// Why two files that share no space may still be one model (boundsHint over both scenes); the
// generic reason when the boxes tell nothing.
std::string commonSpaceHint(const LoadedScene& original, const LoadedScene& remesh) {
  const std::string generic = "not the same model, or moved or scaled";
  glm::dvec3 olo, ohi, rlo, rhi;
  if (!sceneBounds(original, olo, ohi) || !sceneBounds(remesh, rlo, rhi)) return generic;
  const std::string hint = boundsHint(olo, ohi, rlo, rhi);
  return hint.empty() ? generic : hint;
}

// A remesh lies on its original: within a fraction of its own edge length of the surface. On
// the shared pairs the mean distance of its vertices is at most 0.14 of the remesh's median edge
// and 0.35% of the original's diagonal, and none lies beyond --max-distance. One placed
// differently (another up axis, unit or placement) that still overlaps the original converts,
// with no error, into UVs that mean nothing. The warning for that: the vertices lie on average
// 0.5% of the diagonal or more from the surface, and half an edge or more (or 2% of the
// diagonal: a coarse remesh's long edges). Otherwise, 1% or more of the vertices with no surface
// within --max-distance get a milder warning: that may be geometry the original lacks (a hole the
// remesher closed) as well as a partly misplaced remesh. The shared pairs' remeshes under a
// root node turned or scaled about the origin: turned 90 degrees about x, "lies off" on 15 of
// 15; 45 degrees about y, 10 plus 5 milder; 20 degrees, 9 plus 5; scaled by 1.1, 11 plus 1; by
// 0.9, 9 (the rest: their vertices, on average, near enough to the surface for their edges).
// `about`: the primitive and its originals, as the warnings name them. Empty when neither applies.
std::string placementWarning(const std::string& about, const MeshPrimitive& remesh, const SourceSurface& surface,
                             const TransferStats& stats, double maxDistanceOption) {
  if (stats.targetVertices == 0 || stats.unmatchedCorners >= stats.targetVertices || remesh.indices.empty() ||
      surface.positions.empty())
    return {};
  // The median edge of a spread sample of the triangles (at most 16,384 of them: no copy of a
  // large remesh's edges).
  const double medianEdge = detail::medianEdgeLength({&remesh});
  glm::dvec3 lo, hi, rlo, rhi;
  if (!growBounds(surface.positions, lo, hi) || !growBounds(remesh.positions, rlo, rhi)) return {};
  const double diag = glm::length(hi - lo), mean = stats.meanDistance;
  const double unmatchedShare = double(stats.unmatchedCorners) / double(stats.targetVertices);
  const bool off = detail::liesOff(mean, medianEdge, diag);
  const std::string unmatched = std::to_string(stats.unmatchedCorners) + " of its " +
                                std::to_string(stats.targetVertices) + " vertices (" +
                                shortNumber(100.0 * unmatchedShare, 3) + "%) have no surface within --max-distance (" +
                                shortNumber(maxDistanceOption >= 0 ? maxDistanceOption : 0.05 * diag, 3) + ")";
  if (!off) {
    if (unmatchedShare < 0.01) return {};
    return about + ": " + unmatched +
           "; their UVs are filled from their neighbours (geometry the original lacks, such as a hole the remesher "
           "closed, or a remesh partly moved off the original)";
  }
  std::string text = about + " lies off the original surface: ";
  if (stats.unmatchedCorners > 0) text += unmatched + " and the others lie ";
  else text += "its vertices lie ";
  text += shortNumber(mean, 3) + " from it on average (" + shortNumber(medianEdge > 0 ? mean / medianEdge : 0.0, 3) +
          " times its median edge; a remesh lies within a fraction of an edge), so its UVs are unreliable";
  const std::string hint = boundsHint(lo, hi, rlo, rhi);
  return text + (hint.empty() ? "; check that both files use the same up axis, units and placement" : ": " + hint);
}

// Everything after loading: pair, transfer, split, optimize, measure. `result.original` and
// `result.remesh` are loaded; the load time is already in the report. `writing`: the caller
// writes the result with writeOptions(options) next. With two or more threads the measurement
// runs beside the triangle ordering (serial meshoptimizer passes) when the optimize stage
// orders; when the writer orders (quantizing) and `deferred` is given, it is not made here but
// handed to the caller (deferred->pending), to run beside the write.
Status convertLoaded(const ConvertOptions& options, bool writing, ConvertResult& result, Clock::time_point start,
                     DeferredQuality* deferred);

// Step 5, the texel error of every output primitive (quality.h), into the report's outputs
// (listed by convertLoaded) and result.sampleErrors. Reads the original scene and the output
// primitives only. `progress`: report it through options.progress (not from a second thread).
// `measured`: the primitives' sample errors found already (beside their triangle ordering,
// step 4), or null.
void measureQuality(const ConvertOptions& options, const std::vector<std::shared_ptr<const SurfaceIndex>>& originalIndices,
                    ConvertResult& result, bool progress, std::vector<std::vector<double>>* measured = nullptr);

Status loadAndConvert(const std::string& originalPath, const std::string& remeshPath,
                      const ConvertOptions& options, bool writing, ConvertResult& result,
                      DeferredQuality* deferred = nullptr) {
  const auto start = Clock::now();
  result = ConvertResult{};
  ConvertReport& report = result.report;
  LoadedScene& original = result.original;
  LoadedScene& remesh = result.remesh;

  // 1. Load.
  const auto stage = Clock::now();
  notify(options, "load", 0.0);
  if (Status s = loadScene(originalPath, originalLoadOptions(options), original); !s) return s;
  notify(options, "load", kLoadEnd / 2);
  if (Status s = loadScene(remeshPath, remeshLoadOptions(options, original), remesh); !s) {
    report.filesRead = original.filesRead;
    return s;
  }
  report.times.load = secondsSince(stage);
  return convertLoaded(options, writing, result, start, deferred);
}

Status convertLoaded(const ConvertOptions& options, bool writing, ConvertResult& result, Clock::time_point start,
                     DeferredQuality* deferred) {
  ConvertReport& report = result.report;
  LoadedScene& original = result.original;
  LoadedScene& remesh = result.remesh;
  auto stage = Clock::now();
  for (const LoadedScene* scene : {&original, &remesh}) {
    report.warnings.insert(report.warnings.end(), scene->warnings.begin(), scene->warnings.end());
    report.filesRead.insert(report.filesRead.end(), scene->filesRead.begin(), scene->filesRead.end());
  }
  if (original.primitives.empty())
    return Status::error(ErrorKind::InvalidInput, original.path + ": has no triangle primitives");
  if (remesh.primitives.empty())
    return Status::error(ErrorKind::InvalidInput, remesh.path + ": has no triangle primitives");
  if (Status s = checkExplicitPairs(options, original, remesh); !s) return s;

  // 1b. --align: a remesh lying off the original as given is laid on it (align.h) before anything
  // reads its geometry; the writer puts the output back where it lay.
  if (options.align) {
    report.alignment = detail::findAlignment(original, remesh, options.transfer.threads);
    report.alignment.requested = true;
    const RemeshAlignment& a = report.alignment;
    const std::string figures = "its vertices lie " + shortNumber(a.meanDistanceAfter, 3) +
                                " from the original on average (" +
                                shortNumber(a.medianEdge > 0 ? a.meanDistanceAfter / a.medianEdge : 0.0, 3) +
                                " times its median edge), against " + shortNumber(a.meanDistanceBefore, 3) + " as given";
    if (a.applied) {
      detail::applyAlignment(a.originalFromRemesh, remesh);
      if (a.equallyGoodPlacements > 1)
        report.warnings.push_back(remesh.path + ": --align: " + std::to_string(a.equallyGoodPlacements) +
                                  (a.mirrored ? " mirrored placements" : " placements") +
                                  " turned by quarter turns lay it on the original about equally well (a "
                                  "symmetric shape); the smallest turn was taken (" + a.description +
                                  "): check the output's UVs, or place the remesh yourself");
    } else if (a.searched && a.liesOffAsGiven) {  // (one that lay on it stays as it was)
      const bool none = a.description.rfind("none", 0) == 0;  // nothing to compare
      report.warnings.push_back(remesh.path + ": --align found no placement that lays it on " + original.path + " (" +
                                (none ? a.description : "the best, " + a.description + ": " + figures) +
                                "); converted where it lies");
    }
  }

  // 2. Pair.
  notify(options, "pair", kLoadEnd);
  stage = Clock::now();
  PairingOptions pairingOptions = options.pairing;
  pairingOptions.threads = options.transfer.threads;  // the indices it builds use the transfer's threads
  // The spatial indices pairing builds over original primitives serve the transfer and the
  // quality measurement too, where they cover the same triangles (one original primitive: the
  // usual case), instead of two more builds of the same tree.
  std::vector<std::shared_ptr<const SurfaceIndex>> originalIndices;
  const std::vector<Pairing> pairings =
      pairPrimitives(original.primitives, remesh.primitives, pairingOptions, originalIndices);
  report.times.pair = secondsSince(stage);
  // An original primitive no remesh primitive lies on is not in the output at all (a part the
  // user left out of the remesh, or a remesh exported without it): say so, since its material
  // and texture vanish with it. One line per primitive, or one line for many.
  {
    std::vector<char> paired(original.primitives.size(), 0);
    for (const Pairing& p : pairings)
      for (size_t oi : p.originals) paired[oi] = 1;
    std::vector<std::string> left;
    for (size_t i = 0; i < original.primitives.size(); ++i)
      if (!paired[i] && !original.primitives[i].indices.empty()) left.push_back(original.primitives[i].label());
    const char* why = " (no remesh primitive lies on it, and none is paired with it by name or --pair): "
                      "nothing of it is in the output";
    if (left.size() <= 3) {
      for (const std::string& label : left)
        report.warnings.push_back(original.path + ": " + label + " is paired with no remesh primitive" + why);
    } else {
      std::string names;
      for (size_t k = 0; k < 3; ++k) names += (k ? ", " : "") + left[k];
      report.warnings.push_back(original.path + ": " + std::to_string(left.size()) +
                                " primitives are paired with no remesh primitive (no remesh primitive lies on "
                                "them, and none is paired with them by name or --pair): nothing of them is in the "
                                "output: " + names + " and " + std::to_string(left.size() - 3) + " more");
    }
  }
  // An original primitive without TEXCOORD_0 is fine where its material samples no texture with
  // it (a plain-colour part of a textured scene): the remesh triangles over it get the material
  // and no UVs. An original with no TEXCOORD_0 anywhere is not the textured original (the two
  // files given the other way round, most likely), and one whose material needs TEXCOORD_0 is
  // broken itself: both are refused.
  bool originalHasUVs = false;
  for (const MeshPrimitive& o : original.primitives) originalHasUVs = originalHasUVs || hasTexCoord0(o);
  std::vector<bool> warnedWithoutUVs(original.primitives.size(), false);
  for (const Pairing& p : pairings)
    for (size_t oi : p.originals) {
      const MeshPrimitive& o = original.primitives[oi];
      if (hasTexCoord0(o) || warnedWithoutUVs[oi]) continue;
      const MaterialInfo* m = o.material >= 0 && size_t(o.material) < original.materials.size()
                                  ? &original.materials[size_t(o.material)]
                                  : nullptr;
      const std::string materialName = m ? "'" + m->name + "'" : "";
      if (!originalHasUVs) {
        // What the user can do about it: an OBJ or PLY original names its UVs otherwise, and a
        // remesh that has UVs where the original has none is most likely the original itself.
        std::string ext = std::filesystem::path(original.path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        const char* asStored = ext == ".obj" ? " (no vt texture coordinates on its faces)"
                               : ext == ".ply" ? " (no s t / u v vertex properties or face texcoord lists)"
                                               : "";
        bool remeshHasUVs = false;
        for (const MeshPrimitive& r : remesh.primitives) remeshHasUVs = remeshHasUVs || hasTexCoord0(r);
        return Status::error(ErrorKind::InvalidInput,
                             original.path + ": " + o.label() + " has no TEXCOORD_0" + asStored +
                                 (remeshHasUVs ? "; the remesh " + remesh.path +
                                                     " has UVs: were SCENE and REMESH given the other way round?"
                                               : ""));
      }
      if (m && m->samplesTexCoord0)
        return Status::error(ErrorKind::InvalidInput, original.path + ": " + o.label() + " has no TEXCOORD_0, which its material " +
                                                          materialName + " samples a texture with");
      report.warnings.push_back(original.path + ": " + o.label() + " has no TEXCOORD_0 (" +
                                (m ? "its material " + materialName + " samples no texture with it" : "it has no material") +
                                "): the remesh triangles over it get " + (m ? "that material" : "no material") + " and no UVs" +
                                (o.uvSets.empty() ? "" : ", and its further UV sets are dropped (they need TEXCOORD_0)"));
      warnedWithoutUVs[oi] = true;
    }
  // An index is kept only while a later stage will use it: the transfer of each pairing with
  // that original alone, and the quality meter when that original is the only one it measures
  // against (the primitives with TEXCOORD_0). A scene of many primitives would otherwise hold
  // all their indices through the transfers.
  std::vector<size_t> transfersLeft(original.primitives.size(), 0);
  for (const Pairing& p : pairings)
    if (p.originals.size() == 1) ++transfersLeft[p.originals[0]];
  size_t meterOriginal = SIZE_MAX, measured = 0;
  for (size_t i = 0; i < original.primitives.size(); ++i) {
    const MeshPrimitive& o = original.primitives[i];
    if (hasTexCoord0(o)) ++measured, meterOriginal = i;
  }
  if (measured != 1 || !options.measureQuality) meterOriginal = SIZE_MAX;
  auto releaseUnused = [&](size_t i) {
    if (transfersLeft[i] == 0 && i != meterOriginal) originalIndices[i].reset();
  };
  for (size_t i = 0; i < originalIndices.size(); ++i) releaseUnused(i);

  // 3. Transfer, one remeshed primitive after the other (the transfer itself is parallel).
  // outputWithoutUVs: per output primitive, whether it lies on originals without TEXCOORD_0 (no
  // UVs by design: not measured).
  std::vector<bool> outputWithoutUVs;
  stage = Clock::now();
  size_t trianglesTotal = 0, trianglesDone = 0;
  for (const Pairing& pairing : pairings) trianglesTotal += remesh.primitives[pairing.remesh].indices.size() / 3;
  for (const Pairing& pairing : pairings) {
    const MeshPrimitive& r = remesh.primitives[pairing.remesh];
    notify(options, "transfer",
                kPairEnd + (kTransferEnd - kPairEnd) * double(trianglesDone) / double(std::max<size_t>(1, trianglesTotal)));
    trianglesDone += r.indices.size() / 3;
    report.inputVertices += r.positions.size();
    PrimitiveReport pr;
    pr.remeshLabel = r.label();
    pr.rule = pairing.rule;
    pr.originalsJoined = pairing.joined;
    for (size_t oi : pairing.originals) pr.originals.push_back(original.primitives[oi].label());
    if (!r.uvs.empty())
      report.warnings.push_back(remesh.path + ": " + r.label() + " already has TEXCOORD_0; it is replaced");
    if (!r.colors.empty())
      report.warnings.push_back(remesh.path + ": " + r.label() +
                                " has COLOR_0; dropped (the output's vertex colours come from the original)");
    if (!r.tangents.empty())
      report.warnings.push_back(remesh.path + ": " + r.label() +
                                " has TANGENT; dropped (they follow its old UVs: the output's tangents come from the original)");
    if (!r.uvSets.empty())
      report.warnings.push_back(remesh.path + ": " + r.label() + " has " +
                                (r.uvSets.size() == 1 ? std::string("TEXCOORD_1")
                                                      : "TEXCOORD_1..TEXCOORD_" + std::to_string(r.uvSets.size())) +
                                "; dropped (the output's UV sets come from the original)");
    const size_t before = result.primitives.size();

    const double det = glm::determinant(glm::dmat3(r.worldFromLocal));
    if (!r.indices.empty() && (!std::isfinite(det) || det == 0.0))  // the writer could not move it back
      return Status::error(ErrorKind::Unsupported, remesh.path + ": " + r.label() +
                                                       ": the node's world transform is singular (a zero scale); "
                                                       "new geometry cannot be written under it");
    if (r.indices.empty()) {
      report.warnings.push_back(remesh.path + ": " + r.label() + " has no triangles; skipped");
    } else if (pairing.originals.empty()) {
      report.warnings.push_back(remesh.path + ": " + r.label() +
                                " matches no original primitive; written without UVs (no original surface lies near "
                                "its vertices: check it overlaps " + original.path + ", or use --pair and --max-distance)");
      OutputPrimitive p = outputShell(r);
      p.positions = r.positions;
      if (r.normals.size() == r.positions.size()) p.normals = r.normals;
      p.indices = r.indices;
      result.primitives.push_back(std::move(p));
      outputWithoutUVs.push_back(false);
      pr.stats.targetVertices = pr.stats.outputVertices = r.positions.size();
      pr.stats.targetTriangles = pr.stats.outputTriangles = r.indices.size() / 3;
    } else {
      // The fit and the refinement weigh errors in texels of each group's base-colour texture
      // (2048 x 2048 without one, as the quality definition says), per unit of the UVs as stored:
      // through the material's texture transform, which the measure applies (an original that
      // gltfpack quantized stores UVs 16 times smaller, scaled back by its transform).
      const PairedSurface paired(original, pairing.originals);
      const std::vector<int>& groupMaterial = paired.groupMaterial();
      TransferOptions transfer = options.transfer;
      transfer.groupTextureSize.clear();
      for (int m : groupMaterial)
        transfer.groupTextureSize.push_back(texelsPerUV(
            m >= 0 && size_t(m) < original.materials.size() ? textureSpaceOf(original.materials[size_t(m)]) : TextureSpace{}));
      transfer.groupUVQuantum = paired.groupUVQuantum();
      TransferResult tr;
      Status transferred;
      {
        const LentTarget lent(remesh.primitives[pairing.remesh]);
        const SourceSurface& surface = paired.surface();
        const SurfaceIndex* built = pairing.originals.size() == 1 && originalIndices[pairing.originals[0]]
                                        ? originalIndices[pairing.originals[0]].get()
                                        : nullptr;
        transferred = built && built->sameTriangles(surface.positions, surface.indices)
                          ? transferUVs(surface, *built, lent.target(), transfer, tr)
                          : transferUVs(surface, lent.target(), transfer, tr);
      }
      if (!transferred) return Status::error(transferred.kind, remesh.path + ": " + r.label() + ": " + transferred.message);
      if (tr.stats.targetVertices > 0 && tr.stats.unmatchedCorners == tr.stats.targetVertices) {
        // Paired (by --pair, name or order) but nowhere near: no transferred UV would mean anything.
        report.warnings.push_back(remesh.path + ": " + r.label() + " has no vertex within --max-distance of " +
                                  pr.originals.front() + " in " + original.path +
                                  " it was paired with; written without UVs");
        OutputPrimitive p = outputShell(r);
        p.positions = r.positions;
        if (r.normals.size() == r.positions.size()) p.normals = r.normals;
        p.indices = r.indices;
        result.primitives.push_back(std::move(p));
        outputWithoutUVs.push_back(false);
      } else {
        // (Not for the paper's method, whose distances are to a face of the nearest vertex's
        // ring: on the shared pairs up to 0.63 of an edge.)
        if (options.transfer.method == Method::Exact) {
          std::string originals;
          for (const std::string& label : pr.originals) originals += (originals.empty() ? "" : ", ") + label;
          const std::string about =
              remesh.path + ": " + r.label() + " (paired with " + originals + " in " + original.path + ")";
          std::string w = placementWarning(about, r, paired.surface(), tr.stats, options.transfer.maxDistance);
          if (!w.empty()) report.warnings.push_back(std::move(w));
        }
        // (which parts, when only some of a remesh of several connected parts are)
        auto ofParts = [&](size_t reversed) {
          return reversed == tr.stats.remeshParts ? std::string()
                                                  : " in " + std::to_string(reversed) + " of its " +
                                                        std::to_string(tr.stats.remeshParts) + " connected parts";
        };
        if (tr.stats.windingReversed)
          report.warnings.push_back(remesh.path + ": " + r.label() + " is inside out against the original" +
                                    ofParts(tr.stats.partsWindingReversed) +
                                    " (its triangles wound the other way, facing in): its UVs were transferred as for "
                                    "the outward mesh, and it is written with its own winding (a viewer that culls "
                                    "back faces shows its inside)");
        if (tr.stats.normalsReversed)
          report.warnings.push_back(remesh.path + ": " + r.label() + " has its normals reversed against the original's" +
                                    ofParts(tr.stats.partsNormalsReversed) +
                                    " (pointing in): its UVs were transferred as for outward normals, and it is "
                                    "written with its own (lit from the inside)");
        splitByGroup(r, tr, paired, result.primitives, outputWithoutUVs);
      }
      pr.stats = tr.stats;
    }
    detail::carryDeformation(r, original, pairing.originals, result.primitives, before, report.warnings);
    pr.outputPrimitives = result.primitives.size() - before;
    report.primitives.push_back(std::move(pr));
    if (pairing.originals.size() == 1) {
      --transfersLeft[pairing.originals[0]];
      releaseUnused(pairing.originals[0]);
    }
  }
  report.times.transfer = secondsSince(stage);
  detail::agreeOnMorphTargets(result.primitives, remesh.path, report.warnings);
  for (std::string& w : notCarried(original, remesh, result.primitives)) report.warnings.push_back(std::move(w));
  // Some remesh primitives far from the original are written without UVs (warned above); when
  // that is every one of them, the two files share no space at all and the run fails.
  bool anyUVs = false, anyTriangles = false;
  for (size_t i = 0; i < result.primitives.size(); ++i) {
    const OutputPrimitive& p = result.primitives[i];
    anyUVs = anyUVs || !p.uvs.empty() || outputWithoutUVs[i];  // (the latter by design, placed)
    anyTriangles = anyTriangles || !p.indices.empty();
  }
  if (anyTriangles && !anyUVs)
    return Status::error(ErrorKind::InvalidInput,
                         remesh.path + ": no remesh triangle lies within --max-distance of the original " +
                             original.path +
                             " (no triangles in common space: " + commonSpaceHint(original, remesh) +
                             (report.alignment.searched && report.alignment.liesOffAsGiven && !report.alignment.applied
                                  ? "; --align found no placement that lays it on the original"
                                  : "") +
                             "; raise --max-distance if this is intended)");

  // 4. Optimize.
  notify(options, "optimize", kTransferEnd);
  stage = Clock::now();
  for (OutputPrimitive& p : result.primitives) {
    if (options.computeNormals || p.normals.size() != p.positions.size()) detail::computeSmoothNormals(p);
    detail::orthonormalizeTangents(p);  // (against the normals just settled)
  }
  // With a second thread, the texel error of a primitive ordered here is measured while its
  // triangle order is found (serial meshoptimizer passes), on the welded triangles before they
  // move, and its samples are then put in the new order (the same triangles, corners in the same
  // order: the same errors).
  std::vector<std::vector<double>> measuredBesideOrder;
  if (options.optimize) {
    // Ordered here unless the writer orders them after its weld of the stored values (a second
    // vertex-cache, overdraw and fetch pass over the same triangles was a tenth of the job).
    const bool writerOrders = writing && writeOptions(options).orderStored;
    std::unique_ptr<TexelErrorMeter> meter;
    if (!writerOrders && options.measureQuality && detail::threadCount(options.transfer.threads) >= 2)
      meter.reset(new TexelErrorMeter(original, options.transfer.threads, originalIndices));
    for (OutputPrimitive& p : result.primitives) {
      if (writerOrders) {
        detail::weldPrimitive(p);
      } else if (meter) {
        std::vector<double> before;
        const std::vector<uint32_t> origin = detail::optimizePrimitiveBeside(
            p, options.write.overdrawThreshold,
            [&](const OutputPrimitive& welded) { before = meter->sampleErrors(welded, options.transfer.threads); });
        std::vector<double> errors;
        if (origin.size() == p.indices.size() / 3 && before.size() == 4 * origin.size()) {
          errors.resize(before.size());
          for (size_t k = 0; k < origin.size(); ++k)
            for (size_t s = 0; s < 4; ++s) errors[4 * k + s] = before[4 * size_t(origin[k]) + s];
        } else {
          errors = meter->sampleErrors(p, options.transfer.threads);  // as it now is
        }
        measuredBesideOrder.push_back(std::move(errors));
      } else {
        detail::optimizePrimitive(p, options.write.overdrawThreshold);
      }
    }
  }
  // Texture periods per unit of an output primitive's stored UVs, through its material's
  // texture transform.
  auto periodsPerUV = [&](int material) {
    if (material < 0 || size_t(material) >= original.materials.size()) return glm::dvec2(1.0);
    TextureSpace space = textureSpaceOf(original.materials[size_t(material)]);
    space.width = space.height = 1;
    return texelsPerUV(space);
  };
  if (options.write.quantize)
    for (const OutputPrimitive& p : result.primitives)
      if (std::string w = detail::uvRangeWarning(p, periodsPerUV(p.material)); !w.empty())
        report.warnings.push_back(remesh.path + ": " + w);
  report.times.optimize = secondsSince(stage);

  // 5. Quality, per output primitive (texel error, quality.h): the outputs are listed here, and
  // measured here or, with `deferred`, beside the caller's write.
  {
    size_t next = 0;
    for (PrimitiveReport& pr : report.primitives)
      for (size_t k = 0; k < pr.outputPrimitives; ++k, ++next) {
        const OutputPrimitive& p = result.primitives[next];
        OutputReport o;
        o.material = p.material;
        if (p.material >= 0 && size_t(p.material) < original.materials.size())
          o.materialName = original.materials[size_t(p.material)].name;
        o.vertices = p.positions.size();
        o.triangles = p.indices.size() / 3;
        o.measuredTriangles = outputWithoutUVs[next] ? 0 : o.triangles;
        pr.outputs.push_back(std::move(o));
      }
  }
  if (options.measureQuality && !measuredBesideOrder.empty()) {
    stage = Clock::now();
    measureQuality(options, originalIndices, result, true, &measuredBesideOrder);
    report.times.quality = secondsSince(stage);
  } else if (options.measureQuality && deferred && detail::threadCount(options.transfer.threads) >= 2) {
    notify(options, "quality", kOptimizeEnd);  // it starts with the write
    deferred->pending = true;
    deferred->originalIndices = std::move(originalIndices);
  } else if (options.measureQuality) {
    notify(options, "quality", kOptimizeEnd);
    stage = Clock::now();
    measureQuality(options, originalIndices, result, true);
    report.times.quality = secondsSince(stage);
  }

  report.outputPrimitives = result.primitives.size();
  for (const OutputPrimitive& p : result.primitives) report.outputVertices += p.positions.size();
  report.times.total = secondsSince(start);
  notify(options, "write", kQualityEnd);
  return Status::success();
}

void measureQuality(const ConvertOptions& options, const std::vector<std::shared_ptr<const SurfaceIndex>>& originalIndices,
                    ConvertResult& result, bool progress, std::vector<std::vector<double>>* measured) {
  ConvertReport& report = result.report;
  std::unique_ptr<TexelErrorMeter> meter;
  if (!measured) meter.reset(new TexelErrorMeter(result.original, options.transfer.threads, originalIndices));
  // Each output primitive's errors are summarised once, and pooled (copied) for its remesh
  // primitive and for the whole output only where those hold more than it: for the usual one
  // primitive all three are the same figures, and each pooling of a large output was a copy
  // and a selection over millions of samples.
  std::vector<double> all;
  size_t next = 0;
  const bool oneOutput = result.primitives.size() == 1;
  for (PrimitiveReport& pr : report.primitives) {
    std::vector<double> mine;
    for (OutputReport& o : pr.outputs) {  // one per output primitive, in order
      if (progress)
        notify(options, "quality", kOptimizeEnd + (kQualityEnd - kOptimizeEnd) * double(next) / double(result.primitives.size()));
      // (An output on originals without TEXCOORD_0 has no ground truth: no samples.)
      std::vector<double> e = o.measuredTriangles == 0 ? std::vector<double>()
                              : measured ? std::move((*measured)[next])
                                         : meter->sampleErrors(result.primitives[next], options.transfer.threads);
      ++next;
      o.quality = summarizeTexelErrors(e);
      if (pr.outputs.size() > 1) mine.insert(mine.end(), e.begin(), e.end());
      if (!oneOutput) all.insert(all.end(), e.begin(), e.end());
      result.sampleErrors.push_back(std::move(e));
    }
    pr.quality = pr.outputs.size() == 1 ? pr.outputs.back().quality : summarizeTexelErrors(std::move(mine));
  }
  if (oneOutput) {
    for (const PrimitiveReport& pr : report.primitives)
      if (!pr.outputs.empty()) report.quality = pr.outputs.back().quality;
  } else {
    report.quality = summarizeTexelErrors(std::move(all));
  }
  report.qualityMeasured = true;
}

// Step 6 with the deferred measurement beside it (detail::runBeside): write() runs on the
// caller's thread. The write reads the scenes and the output primitives only; the measurement
// writes only the report's quality figures and the sample errors, and is done when this returns.
void writeWithQuality(const ConvertOptions& options, DeferredQuality& deferred, ConvertResult& result,
                      const std::function<void()>& write) {
  std::function<void()> measure;
  double seconds = 0;
  if (deferred.pending)
    measure = [&] {
      const auto start = Clock::now();
      measureQuality(options, deferred.originalIndices, result, false);
      seconds = secondsSince(start);
    };
  detail::runBeside(measure, write);
  if (deferred.pending) result.report.times.quality = seconds;
}

}  // namespace

Status convertScenes(const std::string& originalPath, const std::string& remeshPath,
                     const ConvertOptions& options, ConvertResult& result) {
  Status s = loadAndConvert(originalPath, remeshPath, options, false, result);
  if (s) notify(options, "done", 1.0);
  return s;
}

// The report's output counts become what the file holds (the writer's stored weld merges
// vertices that quantization made equal).
static void reportWritten(const WrittenGeometry& written, ConvertReport& report) {
  report.outputVertices = written.vertices;
  size_t next = 0;
  for (PrimitiveReport& pr : report.primitives)
    for (OutputReport& o : pr.outputs) {
      if (next < written.primitiveVertices.size()) {
        o.vertices = written.primitiveVertices[next];
        o.triangles = written.primitiveTriangles[next];
      }
      ++next;
    }
}

Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertResult& result,
                    const SideFiles& sideFiles) {
  const auto start = Clock::now();
  DeferredQuality deferred;
  Status s = loadAndConvert(originalPath, remeshPath, options, true, result, &deferred);
  if (!s) return s;
  // 6. Write (with the quality measurement beside it, when deferred): the files are built in
  // memory, then the side files, then all are written together.
  const auto stage = Clock::now();
  WrittenGeometry written;
  std::vector<OutputFile> files;
  Status w;
  double writeSeconds = 0;  // building the files and writing them; not the wait for the measurement
  writeWithQuality(options, deferred, result, [&] {
    w = buildSceneFiles(outputPath, result.original, result.remesh, result.primitives, writeOptions(options), files,
                        &written);
    writeSeconds = secondsSince(stage);
  });
  if (!w) return w;
  reportWritten(written, result.report);
  if (sideFiles) {
    std::vector<OutputFile> side;
    if (Status f = sideFiles(result, files, side); !f) return f;
    files.insert(files.begin(), std::make_move_iterator(side.begin()), std::make_move_iterator(side.end()));
  }
  const auto commit = Clock::now();
  if (Status c = writeFilesAtomically(files); !c) return c;
  result.report.times.write = writeSeconds + secondsSince(commit);
  result.report.times.total = secondsSince(start);
  notify(options, "done", 1.0);
  return Status::success();
}

Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertResult& result) {
  return convertFiles(originalPath, remeshPath, outputPath, options, result, SideFiles());
}

Status convertFiles(const std::string& originalPath, const std::string& remeshPath,
                    const std::string& outputPath, const ConvertOptions& options, ConvertReport& report) {
  ConvertResult result;
  Status s = convertFiles(originalPath, remeshPath, outputPath, options, result);
  report = std::move(result.report);
  return s;
}

Status convertBuffers(const unsigned char* scene, size_t sceneSize, const unsigned char* remesh,
                      size_t remeshSize, const ConvertOptions& options, std::vector<unsigned char>& glbOut,
                      ConvertReport& report) {
  const auto start = Clock::now();
  glbOut.clear();
  ConvertResult result;
  // 1. Load, from memory: no base folder, so external URIs are refused.
  auto stage = Clock::now();
  notify(options, "load", 0.0);
  Status s = loadSceneFromMemory(scene, sceneSize, "", "scene buffer", originalLoadOptions(options), result.original);
  if (s) {
    notify(options, "load", kLoadEnd / 2);
    s = loadSceneFromMemory(remesh, remeshSize, "", "remesh buffer", remeshLoadOptions(options, result.original), result.remesh);
  }
  DeferredQuality deferred;
  if (s) {
    result.report.times.load = secondsSince(stage);
    s = convertLoaded(options, true, result, start, &deferred);
  }
  if (s) {
    // 6. Write, into memory (with the quality measurement beside it, when deferred).
    stage = Clock::now();
    WrittenGeometry written;
    writeWithQuality(options, deferred, result, [&] {
      s = writeSceneGlbToMemory(result.original, result.remesh, result.primitives, writeOptions(options), glbOut, &written);
      result.report.times.write = secondsSince(stage);
    });
    if (!s) glbOut.clear();
    else reportWritten(written, result.report);
  }
  result.report.times.total = secondsSince(start);
  report = std::move(result.report);
  if (s) notify(options, "done", 1.0);
  return s;
}

}  // namespace uvp
