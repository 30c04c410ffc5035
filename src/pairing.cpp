// Pairing: which original primitive(s) each remeshed primitive came from.
//
// Rules, first that applies wins, per remeshed primitive:
//   1. explicit --pair REMESH=ORIGINAL (node or mesh names);
//   2. same node name, else same mesh name (non-empty);
//   3. same position in the list, when both scenes have as many primitives, and the pair is
//      plausible (mean sample distance under 5% of the pair's bounding-box diagonal, and most
//      samples not clearly closer to another original);
//   4. geometry: sampled remesh vertices vote for the original primitive closest to them.
// Then originals that no rule gave to any remesh primitive are joined to the one that lies on
// them (see joinUnpairedOriginals): a remesher that merged a scene of many parts, or an object
// joined in Blender under one part's name, leaves every part but one unpaired otherwise.
// Names are tried first because they are cheap and the user's intent; geometry decides when the
// remesher renamed everything (Blender calls its output "remesh", the mesh "src.NNN").
#include "uvpreserve/pairing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "uvpreserve/surface_index.h"

namespace uvp {

namespace {

constexpr double kOrderPlausibleShare = 0.05;   // of the pair's bbox diagonal
constexpr double kGeometryRangeShare = 0.10;    // of the combined originals' bbox diagonal
constexpr double kGeometryVoteShare = 0.02;     // of the samples within range
// Joining unpaired originals: the remesh vertices sampled (all of them up to this many: a small
// part, a button on a shoe, holds a few hundredths of a percent of them); a sample counts for
// an original when it lies at under kJoinCloserShare of its distance to the remesh primitive's
// paired surface (clearly on the unpaired one, not just beside it).
constexpr size_t kJoinSamples = 65536;
constexpr double kJoinCloserShare = 0.5;
// ... and when it lies off that surface by this share of the originals' diagonal at least: a
// vertex on it (a coincident copy's distances differ from its own by rounding) speaks for none.
constexpr double kJoinOffShare = 1e-5;

struct Box {
  glm::dvec3 lo{std::numeric_limits<double>::infinity()};
  glm::dvec3 hi{-std::numeric_limits<double>::infinity()};
  bool empty() const { return !(lo.x <= hi.x); }
  void add(const glm::dvec3& p) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
  void add(const Box& b) {
    if (!b.empty()) { add(b.lo); add(b.hi); }
  }
  double diagonal() const { return empty() ? 0.0 : glm::length(hi - lo); }
  double distanceSquared(const glm::dvec3& p) const {
    glm::dvec3 d = glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0));
    return glm::dot(d, d);
  }
  double distanceSquared(const Box& b) const {  // the gap between two boxes, squared
    glm::dvec3 d = glm::max(glm::max(lo - b.hi, b.lo - hi), glm::dvec3(0.0));
    return glm::dot(d, d);
  }
};

Box boxOf(const MeshPrimitive& m) {
  Box b;
  for (uint32_t i : m.indices)
    if (i < m.positions.size()) b.add(glm::dvec3(m.positions[i]));
  return b;
}

// Up to `count` vertices of the triangles, evenly strided over the used vertices in index order
// (so unused vertices never vote, and the choice is the same on every run).
std::vector<glm::dvec3> samplesOf(const MeshPrimitive& m, size_t count) {
  // The used vertices in increasing order, marked rather than sorted (linear in the indices).
  std::vector<char> isUsed(m.positions.size(), 0);
  for (uint32_t i : m.indices)
    if (i < m.positions.size()) isUsed[i] = 1;
  std::vector<uint32_t> used;
  for (size_t v = 0; v < isUsed.size(); ++v)
    if (isUsed[v]) used.push_back(uint32_t(v));
  std::vector<glm::dvec3> out;
  if (used.empty() || count == 0) return out;
  const size_t n = std::min(count, used.size());
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) out.emplace_back(m.positions[used[i * used.size() / n]]);
  return out;
}

// Spatial indices over the original primitives, built the first time they are needed.
class Originals {
 public:
  Originals(const std::vector<MeshPrimitive>& prims, int threads) : prims_(prims), index_(prims.size()), threads_(threads) {
    boxes_.reserve(prims.size());
    for (const auto& p : prims) {
      boxes_.push_back(boxOf(p));
      all_.add(boxes_.back());
    }
  }
  size_t size() const { return prims_.size(); }
  const Box& box(size_t i) const { return boxes_[i]; }
  const Box& all() const { return all_; }
  std::vector<std::shared_ptr<const SurfaceIndex>> takeIndices() { return std::move(index_); }
  const SurfaceIndex& index(size_t i) {
    if (!index_[i]) {
      // (A copy of the indices only where some triangle must be left out: at 1.6M triangles the
      // copy was 19 MB of the peak, held through the index build.)
      const MeshPrimitive& m = prims_[i];
      index_[i] = allIndicesValid(m) ? std::make_shared<const SurfaceIndex>(m.positions, m.indices, threads_)
                                     : std::make_shared<const SurfaceIndex>(m.positions, validIndices(m), threads_);
    }
    return *index_[i];
  }
  // Distance from p to original i, or +inf when it has no triangles.
  double distance(size_t i, const glm::dvec3& p) {
    const SurfaceIndex& idx = index(i);
    if (idx.empty()) return std::numeric_limits<double>::infinity();
    return std::sqrt(idx.closest(p).distanceSquared);
  }
  // The originals among `among` (all when null) with triangles whose boxes lie within `range` of
  // `box`: the only ones a sample of a remesh primitive in `box` can find within range.
  std::vector<size_t> near(const Box& box, double range, const std::vector<size_t>* among = nullptr) const {
    std::vector<size_t> out;
    const size_t n = among ? among->size() : prims_.size();
    for (size_t k = 0; k < n; ++k) {
      const size_t i = among ? (*among)[k] : k;
      if (!boxes_[i].empty() && boxes_[i].distanceSquared(box) <= range * range) out.push_back(i);
    }
    return out;
  }
  // The closest original among `candidates` (all when null); ties go to the lowest index.
  // `hint` (an original, or SIZE_MAX) is measured first: the previous sample's answer, for samples
  // that follow each other over the surface, bounds the search so that the boxes of most others
  // are passed over. The answer is the same with any hint.
  // `within`: only originals closer than that are looked for (none found: SIZE_MAX).
  std::pair<size_t, double> closest(const glm::dvec3& p, const std::vector<size_t>* candidates = nullptr,
                                    size_t hint = SIZE_MAX,
                                    double within = std::numeric_limits<double>::infinity()) {
    size_t best = SIZE_MAX;
    double bestD2 = within * within;
    if (hint < prims_.size() && !boxes_[hint].empty() && boxes_[hint].distanceSquared(p) <= bestD2 &&
        !index(hint).empty()) {
      const double d2 = index(hint).closest(p).distanceSquared;
      if (d2 < bestD2) best = hint, bestD2 = d2;
    }
    const size_t n = candidates ? candidates->size() : prims_.size();
    for (size_t k = 0; k < n; ++k) {
      const size_t i = candidates ? (*candidates)[k] : k;
      if (boxes_[i].empty() || boxes_[i].distanceSquared(p) > bestD2) continue;
      if (i == hint) continue;
      const SurfaceIndex& idx = index(i);
      if (idx.empty()) continue;
      const double d2 = idx.closest(p).distanceSquared;
      if (d2 < bestD2 || (d2 == bestD2 && best != SIZE_MAX && i < best)) { best = i; bestD2 = d2; }
    }
    if (best == SIZE_MAX) return {SIZE_MAX, std::numeric_limits<double>::infinity()};
    return {best, std::sqrt(bestD2)};
  }

 private:
  static bool allIndicesValid(const MeshPrimitive& m) {
    if (m.indices.size() % 3 != 0) return false;
    for (const uint32_t v : m.indices)
      if (v >= m.positions.size()) return false;
    return true;
  }
  static std::vector<uint32_t> validIndices(const MeshPrimitive& m) {
    std::vector<uint32_t> out;
    out.reserve(m.indices.size());
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
      if (m.indices[t] < m.positions.size() && m.indices[t + 1] < m.positions.size() &&
          m.indices[t + 2] < m.positions.size())
        out.insert(out.end(), m.indices.begin() + t, m.indices.begin() + t + 3);
    return out;
  }
  const std::vector<MeshPrimitive>& prims_;
  std::vector<std::shared_ptr<const SurfaceIndex>> index_;
  const int threads_;
  std::vector<Box> boxes_;
  Box all_;
};

bool nameMatches(const std::string& name, const MeshPrimitive& m) {
  return !name.empty() && (m.nodeName == name || m.meshName == name);
}

std::vector<size_t> byName(const std::vector<MeshPrimitive>& originals, const MeshPrimitive& r) {
  std::vector<size_t> out;
  if (!r.nodeName.empty())
    for (size_t i = 0; i < originals.size(); ++i)
      if (originals[i].nodeName == r.nodeName) out.push_back(i);
  if (out.empty() && !r.meshName.empty())
    for (size_t i = 0; i < originals.size(); ++i)
      if (originals[i].meshName == r.meshName) out.push_back(i);
  return out;
}

double meanDistance(Originals& originals, const std::vector<glm::dvec3>& samples,
                    const std::vector<size_t>& chosen) {
  if (samples.empty() || chosen.empty()) return 0.0;
  double sum = 0;
  size_t previous = SIZE_MAX;
  for (const auto& p : samples) {
    const auto [best, d] = originals.closest(p, &chosen, previous);
    sum += d;
    previous = best;
  }
  return sum / double(samples.size());
}

// Whether most of the samples of remesh primitive `rm` (distanceToR[k]: sample k's distance to
// original `r`) lie clearly closer to some other original than to `r`: under kJoinCloserShare of
// that distance, and off `r` by kJoinOffShare of the diagonal or more. A coincident copy of `r`
// is never closer.
bool liesOnAnother(Originals& orig, const MeshPrimitive& rm, const std::vector<glm::dvec3>& samples,
                   const std::vector<double>& distanceToR, size_t r) {
  const double range = kGeometryRangeShare * orig.all().diagonal();
  const double offFloor = kJoinOffShare * orig.all().diagonal();
  std::vector<size_t> others = orig.near(boxOf(rm), range);
  others.erase(std::remove(others.begin(), others.end(), r), others.end());
  if (others.empty()) return false;
  // Only originals closer than kJoinCloserShare of the sample's distance to `r` are looked for
  // (most boxes are passed over), and the count stops once the answer is known.
  size_t elsewhere = 0, previous = SIZE_MAX;
  for (size_t k = 0; k < samples.size(); ++k) {
    if (2 * elsewhere > samples.size() || 2 * (elsewhere + samples.size() - k) <= samples.size()) break;
    const double own = distanceToR[k];
    if (!(own > offFloor)) continue;
    const auto [other, d] = orig.closest(samples[k], &others, previous, kJoinCloserShare * own);
    if (other == SIZE_MAX) continue;
    previous = other;
    if (d < kJoinCloserShare * own) ++elsewhere;
  }
  return 2 * elsewhere > samples.size();
}

// Originals that no rule paired with any remesh primitive (and that have triangles) join the
// remesh primitive whose vertices lie on them. With a scene of many parts merged into one
// remesh, each part gets a small share of the geometry rule's samples (256 over 100 parts:
// two or three each, under its 2% floor, and some none), and a joined object keeps one part's
// name, so the name rule pairs it with that part alone: every other part's surface, material
// and UVs were lost to the nearest paired one. A remesh vertex speaks for an unpaired original
// when it lies clearly closer to it (under kJoinCloserShare of the distance) than to the
// remesh primitive's paired surface, so a remesh that only lies beside an unpaired original
// (an unremeshed part on it, a neighbour touching it) takes nothing from it, and a duplicate
// of a paired surface (a second LOD, a coincident sheet) is never joined. Explicit pairs are
// the user's word and stay as given.
void joinUnpairedOriginals(Originals& orig, const std::vector<MeshPrimitive>& originals,
                           const std::vector<MeshPrimitive>& remeshed, size_t minSamples,
                           std::vector<Pairing>& pairs) {
  std::vector<char> paired(originals.size(), 0);
  for (const Pairing& p : pairs)
    for (size_t i : p.originals) paired[i] = 1;
  std::vector<size_t> unpaired;
  for (size_t i = 0; i < originals.size(); ++i)
    if (!paired[i] && !orig.box(i).empty()) unpaired.push_back(i);
  if (unpaired.empty()) return;
  const double range = kGeometryRangeShare * orig.all().diagonal();
  const double offFloor = kJoinOffShare * orig.all().diagonal();
  // The candidates are fixed before any remesh primitive is joined to, so the result does not
  // depend on the remesh primitives' order; an original two remesh primitives lie on joins both.
  for (Pairing& p : pairs) {
    if (p.originals.empty() || p.rule == PairingRule::Explicit) continue;
    const MeshPrimitive& rm = remeshed[p.remesh];
    const std::vector<size_t> near = orig.near(boxOf(rm), range, &unpaired);
    if (near.empty()) continue;
    std::vector<char> joins(originals.size(), 0);
    size_t joined = 0;
    size_t previous = SIZE_MAX;
    for (const glm::dvec3& s : samplesOf(rm, std::max(minSamples, kJoinSamples))) {
      // The closest candidate within range (a sample beyond every candidate's box by more costs
      // a pass over the boxes), then whether it lies clearly closer than the paired surface.
      const auto [candidate, d] = orig.closest(s, &near, previous, range);
      if (candidate == SIZE_MAX) continue;
      previous = candidate;
      if (joins[candidate]) continue;
      const double off = orig.closest(s, &p.originals).second;
      if (off > offFloor && d < kJoinCloserShare * off) joins[candidate] = 1, ++joined;
      if (joined == near.size()) break;
    }
    if (joined == 0) continue;
    for (size_t i : near)
      if (joins[i]) p.originals.push_back(i);
    std::sort(p.originals.begin(), p.originals.end());
    p.joined = joined;
    p.meanDistance = meanDistance(orig, samplesOf(rm, minSamples), p.originals);
  }
}

}  // namespace

std::vector<Pairing> pairPrimitives(const std::vector<MeshPrimitive>& originals,
                                    const std::vector<MeshPrimitive>& remeshed,
                                    const PairingOptions& options) {
  std::vector<std::shared_ptr<const SurfaceIndex>> unused;
  return pairPrimitives(originals, remeshed, options, unused);
}

std::vector<Pairing> pairPrimitives(const std::vector<MeshPrimitive>& originals,
                                    const std::vector<MeshPrimitive>& remeshed, const PairingOptions& options,
                                    std::vector<std::shared_ptr<const SurfaceIndex>>& indices) {
  Originals orig(originals, options.threads);
  const size_t sampleCount = std::max<size_t>(options.geometrySamples, 1);
  const bool sameCount = originals.size() == remeshed.size();
  std::vector<Pairing> out;
  out.reserve(remeshed.size());

  for (size_t r = 0; r < remeshed.size(); ++r) {
    const MeshPrimitive& rm = remeshed[r];
    Pairing p;
    p.remesh = r;
    const std::vector<glm::dvec3> samples = samplesOf(rm, sampleCount);

    // 1. Explicit pairs: every original whose node or mesh carries the name.
    for (const auto& [remeshName, originalName] : options.explicitPairs) {
      if (!nameMatches(remeshName, rm)) continue;
      for (size_t i = 0; i < originals.size(); ++i)
        if (nameMatches(originalName, originals[i]) &&
            std::find(p.originals.begin(), p.originals.end(), i) == p.originals.end())
          p.originals.push_back(i);
    }
    if (!p.originals.empty()) {
      std::sort(p.originals.begin(), p.originals.end());
      p.rule = PairingRule::Explicit;
      p.meanDistance = meanDistance(orig, samples, p.originals);
      out.push_back(std::move(p));
      continue;
    }

    // 2. Same node name, else same mesh name.
    p.originals = byName(originals, rm);
    if (!p.originals.empty()) {
      p.rule = PairingRule::ByName;
      p.meanDistance = meanDistance(orig, samples, p.originals);
      out.push_back(std::move(p));
      continue;
    }

    if (samples.empty()) {  // nothing to place: no triangles
      out.push_back(std::move(p));
      continue;
    }

    // 3. By order, when it is geometrically plausible: near the original of its place, and not
    //    lying on another one instead (a lining's remesh 2% of the size inside the upper's, the
    //    remesher having swapped the two: near enough to the upper for the distance test, it
    //    took the upper's UVs, every sample 128 texels off).
    if (sameCount) {
      Box pair = orig.box(r);
      pair.add(boxOf(rm));
      std::vector<double> own(samples.size());
      double sum = 0;
      for (size_t k = 0; k < samples.size(); ++k) sum += own[k] = orig.distance(r, samples[k]);
      const double mean = sum / double(samples.size());  // (meanDistance over {r})
      if (!orig.box(r).empty() && mean < kOrderPlausibleShare * pair.diagonal() &&
          !liesOnAnother(orig, rm, samples, own, r)) {
        p.originals = {r};
        p.rule = PairingRule::ByOrder;
        p.meanDistance = mean;
        out.push_back(std::move(p));
        continue;
      }
    }

    // 4. By geometry: each sample votes for the original closest to it.
    const double range = kGeometryRangeShare * orig.all().diagonal();
    // Only originals within range of the remesh primitive's box can take a vote (a scene of
    // thousands of parts: each sample would pass every other part's box).
    const std::vector<size_t> near = orig.near(boxOf(rm), range);
    std::vector<size_t> votes(originals.size(), 0);
    size_t inRange = 0;
    size_t previous = SIZE_MAX;
    for (const auto& s : samples) {
      auto [best, d] = orig.closest(s, &near, previous);
      if (best != SIZE_MAX) previous = best;
      if (best == SIZE_MAX || d > range) continue;
      votes[best]++;
      inRange++;
    }
    if (inRange > 0) {
      for (size_t i = 0; i < originals.size(); ++i)
        if (votes[i] > 0 && double(votes[i]) >= kGeometryVoteShare * double(inRange)) p.originals.push_back(i);
      if (p.originals.empty())  // votes spread thin over many originals: keep the strongest
        p.originals.push_back(size_t(std::max_element(votes.begin(), votes.end()) - votes.begin()));
      p.rule = PairingRule::ByGeometry;
      p.meanDistance = meanDistance(orig, samples, p.originals);
    }
    out.push_back(std::move(p));
  }
  joinUnpairedOriginals(orig, originals, remeshed, sampleCount, out);
  indices = orig.takeIndices();
  return out;
}

const char* pairingRuleName(PairingRule rule) {
  switch (rule) {
    case PairingRule::Explicit: return "explicit";
    case PairingRule::ByName: return "name";
    case PairingRule::ByOrder: return "order";
    case PairingRule::ByGeometry: return "geometry";
    case PairingRule::None: return "none";
  }
  return "none";
}

}  // namespace uvp
