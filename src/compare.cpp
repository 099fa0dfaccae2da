// Comparison with a gold-standard rig: the measure of Evans et al. 2009, section 4 (mean absolute
// weight difference per bone over a scored vertex set, averaged over the seven bones), with the
// scored set and grouping of the benchmark's scoring rule (MASKLE_BENCH_DIR/README.md, "Scoring"): joints map by name,
// every non-facial joint is "rest", rows are renormalised, M = vertices where gold or result has a facial weight above
// the threshold.
#include "maskle/compare.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>

#include <glm/geometric.hpp>

#include "maskle/error.h"
#include "maskle/poses.h"

namespace maskle {

const std::vector<std::string>& facial_bone_names() {
  static const std::vector<std::string> names = {"upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L",
                                                 "brow_R",    "jaw"};
  return names;
}

std::vector<double> grouped_weights(const SkinnedMesh& skin) {
  const auto& facial = facial_bone_names();
  const size_t nv = skin.mesh.positions.size();
  const size_t nj = skin.joint_names.size();
  std::vector<int> column(nj, 0);
  for (size_t j = 0; j < nj; ++j) {
    auto it = std::find(facial.begin(), facial.end(), skin.joint_names[j]);
    column[j] = it == facial.end() ? 0 : int(it - facial.begin()) + 1;
  }
  std::vector<double> g(nv * 8, 0.0);
  for (size_t v = 0; v < nv; ++v) {
    double* row = &g[v * 8];
    for (size_t j = 0; j < nj; ++j) row[column[j]] += skin.weights[v * nj + j];
    double sum = 0.0;
    for (int c = 0; c < 8; ++c) sum += row[c];
    if (sum != 0.0)
      for (int c = 0; c < 8; ++c) row[c] /= sum;
  }
  return g;
}

namespace {

// Mean, nearest-rank 95th percentile and max of `d` (scene units), in mm and % of `size`.
Deformation summarise(std::vector<double> d, double size) {
  Deformation e;
  if (d.empty()) return e;
  double total = 0.0;
  for (double x : d) total += x;
  const size_t rank = size_t(std::ceil(0.95 * double(d.size()))) - 1;
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(rank), d.end());
  const double mean = total / double(d.size()), p95 = d[rank], mx = *std::max_element(d.begin(), d.end());
  e = {1000.0 * mean, 1000.0 * p95, 1000.0 * mx, 100.0 * mean / size, 100.0 * p95 / size, 100.0 * mx / size};
  return e;
}

// The standard poses applied to both rigs alike; distances of the displacements over `scored`.
void deformation_error(const SkinnedMesh& gold, const SkinnedMesh& result, const std::vector<uint32_t>& scored,
                       CompareResult& r) {
  const PoseFrame frame = pose_frame(gold);
  const double size = double(frame.size());
  r.face_size_mm = 1000.0 * size;
  std::vector<double> all;
  all.reserve(scored.size() * standard_expressions().size());
  for (Expression e : standard_expressions()) {
    const std::vector<glm::vec3> pg = skin_positions(gold, expression_motions(gold, frame, e));
    const std::vector<glm::vec3> pr = skin_positions(result, expression_motions(result, frame, e));
    std::vector<double> d(scored.size());
    for (size_t k = 0; k < scored.size(); ++k) {
      const uint32_t v = scored[k];
      const glm::dvec3 move_g = glm::dvec3(pg[v]) - glm::dvec3(gold.mesh.positions[v]);
      const glm::dvec3 move_r = glm::dvec3(pr[v]) - glm::dvec3(result.mesh.positions[v]);
      d[k] = glm::length(move_g - move_r);
    }
    all.insert(all.end(), d.begin(), d.end());
    std::string name = expression_label(e);
    std::replace(name.begin(), name.end(), ' ', '_');
    r.poses.push_back({name, summarise(std::move(d), size)});
  }
  // Every pose has the same vertices: the mean over all of them is the mean of the poses' means.
  r.deformation = summarise(std::move(all), size);
}

}  // namespace

CompareResult compare_skins(const SkinnedMesh& gold, const SkinnedMesh& result, const std::string& gold_file,
                            const std::string& result_file, const CompareOptions& options) {
  const size_t nv = gold.mesh.positions.size();
  if (result.mesh.positions.size() != nv)
    throw input_error(result_file, "vertices",
                      "has " + std::to_string(result.mesh.positions.size()) + " vertices, the gold rig " + gold_file +
                          " has " + std::to_string(nv) + ": not the same mesh");
  const float diag = bounds_of(gold.mesh.positions).diagonal();
  for (size_t v = 0; v < nv; ++v) {
    if (glm::length(gold.mesh.positions[v] - result.mesh.positions[v]) > 1e-3f * diag)
      throw input_error(result_file, "vertices",
                        "vertex " + std::to_string(v) + " is not where it is in " + gold_file +
                            " (the vertices must be the same, in the same order)");
  }
  CompareResult r;
  r.vertices = uint32_t(nv);
  const auto& facial = facial_bone_names();
  for (const std::string& f : facial)
    if (std::find(result.joint_names.begin(), result.joint_names.end(), f) == result.joint_names.end())
      r.missing_joints.push_back(f);
  const std::vector<double> g = grouped_weights(gold), w = grouped_weights(result);
  std::vector<double> sum(8, 0.0);
  std::vector<double> mx(8, 0.0);
  uint32_t agree = 0;
  std::vector<uint32_t> scored;  // the scored set M, ascending
  for (size_t v = 0; v < nv; ++v) {
    const double* a = &g[v * 8];
    const double* b = &w[v * 8];
    bool in_m = false;
    for (int c = 1; c < 8; ++c) in_m = in_m || a[c] > options.threshold || b[c] > options.threshold;
    if (!in_m) continue;
    ++r.scored;
    scored.push_back(uint32_t(v));
    double worst = 0.0;
    for (int c = 0; c < 8; ++c) {
      double d = std::abs(a[c] - b[c]);
      sum[c] += d;
      mx[c] = std::max(mx[c], d);
      if (c > 0) worst = std::max(worst, d);
    }
    if (worst > r.max_abs) {
      r.max_abs = worst;
      r.worst_vertex = uint32_t(v);
    }
    if (std::max_element(a, a + 8) - a == std::max_element(b, b + 8) - b) ++agree;
  }
  if (r.scored == 0)
    throw input_error(gold_file, "weights", "no vertex has a facial weight above the threshold in either rig");
  double total = 0.0;
  for (int c = 1; c < 8; ++c) {
    BoneScore s;
    s.name = facial[c - 1];
    s.mean_percent = 100.0 * sum[c] / r.scored;
    s.max_abs = mx[c];
    total += s.mean_percent;
    r.bones.push_back(s);
  }
  r.mean_percent = total / 7.0;
  r.rest_percent = 100.0 * sum[0] / r.scored;
  r.dominant_agreement = double(agree) / r.scored;
  deformation_error(gold, result, scored, r);
  return r;
}

}  // namespace maskle

#include <cstring>

#include "maskle/file_util.h"

namespace maskle {

std::string gold_weights_for(const std::string& gold_file, const std::string& explicit_path) {
  if (!explicit_path.empty()) return explicit_path;
  std::error_code ec;
  const std::filesystem::path f32 = std::filesystem::path(gold_file).parent_path() / "gold_weights.f32";
  return std::filesystem::is_regular_file(f32, ec) ? f32.string() : std::string();
}

void use_gold_weights_f32(SkinnedMesh& gold, const std::string& path) {
  const std::string data = read_file(path);
  const size_t nv = gold.mesh.positions.size();
  if (data.size() != nv * 8 * sizeof(float))
    throw input_error(path, "",
                      "has " + std::to_string(data.size()) + " bytes; expected " + std::to_string(nv) +
                          " rows x 8 float32 columns for the gold mesh");
  std::vector<float> w(nv * 8);
  std::memcpy(w.data(), data.data(), data.size());  // little-endian hosts (x86-64, arm64)
  // Each facial joint keeps the gold's own position: the poses of the deformation error pivot there.
  std::vector<glm::vec3> positions(8, glm::vec3(0.0f));
  const auto& facial = facial_bone_names();
  for (size_t c = 0; c < facial.size(); ++c) {
    const auto it = std::find(gold.joint_names.begin(), gold.joint_names.end(), facial[c]);
    const size_t j = size_t(it - gold.joint_names.begin());
    if (it != gold.joint_names.end() && j < gold.joint_positions.size()) {
      positions[c + 1] = gold.joint_positions[j];
      continue;
    }
    for (size_t v = 0; v < nv; ++v)
      if (w[v * 8 + c + 1] != 0.0f)
        throw input_error(path, "skins",
                          "column " + std::to_string(c + 1) + " weights " + facial[c] +
                              " but the gold rig has no joint of that name to pose it about");
  }
  gold.weights = std::move(w);
  gold.joint_names = {"rest"};
  for (const std::string& f : facial) gold.joint_names.push_back(f);
  gold.joint_parents = {-1, 0, 0, 0, 0, 0, 0, 0};
  gold.joint_positions = positions;
}

}  // namespace maskle
