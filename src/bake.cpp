// Baking a Maskle from a rigged face (the reverse of the transfer of Evans et al. 2009, section
// 3.3): the hero face's weights are sampled onto the mask, its joints become anchors.
#include "maskle/bake.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "maskle/error.h"
#include "maskle/spatial.h"

namespace maskle {

namespace {

std::vector<float> normalised_rows(const std::vector<float>& w, size_t nj) {
  std::vector<float> out(w.size());
  for (size_t v = 0; v * nj < w.size(); ++v) {
    double s = 0.0;
    for (size_t j = 0; j < nj; ++j) s += std::max(0.0f, w[v * nj + j]);
    for (size_t j = 0; j < nj; ++j)
      out[v * nj + j] = s > 0 ? float(std::max(0.0f, w[v * nj + j]) / s) : (j == 0 ? 1.0f : 0.0f);
  }
  return out;
}

int root_joint(const SkinnedMesh& gold, const std::string& file) {
  for (size_t j = 0; j < gold.joint_parents.size(); ++j)
    if (gold.joint_parents[j] < 0) return int(j);
  throw input_error(file, "skins", "the skin has no root joint");
}

// Joint order of the baked Maskle: the root first, then the others in skin order.
std::vector<int> joint_order(const SkinnedMesh& gold, int root) {
  std::vector<int> order = {root};
  for (int j = 0; j < int(gold.joint_names.size()); ++j)
    if (j != root) order.push_back(j);
  return order;
}

void fill_joints(Maskle& m, const SkinnedMesh& gold, const std::vector<int>& order) {
  std::vector<int> new_index(gold.joint_names.size(), -1);
  for (size_t k = 0; k < order.size(); ++k) new_index[order[k]] = int(k);
  for (int j : order) {
    m.joint_names.push_back(gold.joint_names[j]);
    int p = gold.joint_parents[j];
    m.joint_parents.push_back(p < 0 ? -1 : new_index[p]);
  }
}

std::vector<float> reorder_columns(const std::vector<float>& w, size_t nj, const std::vector<int>& order) {
  std::vector<float> out(w.size());
  for (size_t v = 0; v * nj < w.size(); ++v)
    for (size_t k = 0; k < order.size(); ++k) out[v * nj + k] = w[v * nj + order[k]];
  return out;
}

float mask_size(const Maskle& m) {
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = m.positions[m.landmarks[k]];
  return face_frame(lm).size;
}

void set_anchors(Maskle& m, const SkinnedMesh& gold, const std::vector<int>& order) {
  const float size = mask_size(m);
  for (int j : order) m.anchors.push_back(make_anchor(gold.joint_positions[j], m.positions, m.triangles, size));
}

}  // namespace

Maskle bake_from_face(const SkinnedMesh& gold, const MarkerIndices& markers, const BakeOptions& options,
                      const std::string& gold_file) {
  const size_t nv = gold.mesh.positions.size();
  const size_t nj = gold.joint_names.size();
  const int root = root_joint(gold, gold_file);
  const std::vector<float> w = normalised_rows(gold.weights, nj);
  const Adjacency adj = vertex_adjacency(uint32_t(nv), gold.mesh.triangles);

  std::vector<char> in(nv, 0);
  for (size_t v = 0; v < nv; ++v)
    for (size_t j = 0; j < nj; ++j)
      if (int(j) != root && w[v * nj + j] > 0.0f) in[v] = 1;
  for (uint32_t mk : markers) in[mk] = 1;
  for (int ring = 0; ring < options.margin_rings; ++ring) {
    std::vector<char> grown = in;
    for (size_t v = 0; v < nv; ++v)
      if (in[v])
        for (uint32_t k = adj.offsets[v]; k < adj.offsets[v + 1]; ++k) grown[adj.neighbours[k]] = 1;
    in.swap(grown);
  }
  std::vector<int> new_id(nv, -1);
  Maskle m;
  m.name = options.name;
  for (size_t v = 0; v < nv; ++v)
    if (in[v]) {
      new_id[v] = int(m.positions.size());
      m.positions.push_back(gold.mesh.positions[v]);
    }
  for (const glm::uvec3& t : gold.mesh.triangles)
    if (new_id[t.x] >= 0 && new_id[t.y] >= 0 && new_id[t.z] >= 0)
      m.faces.push_back({uint32_t(new_id[t.x]), uint32_t(new_id[t.y]), uint32_t(new_id[t.z])});
  // Drop vertices that ended up in no face (isolated corners of the region).
  {
    std::vector<char> used(m.positions.size(), 0);
    for (const auto& f : m.faces)
      for (uint32_t c : f) used[c] = 1;
    std::vector<int> remap(m.positions.size(), -1);
    std::vector<glm::vec3> pos;
    for (size_t i = 0; i < m.positions.size(); ++i)
      if (used[i]) {
        remap[i] = int(pos.size());
        pos.push_back(m.positions[i]);
      }
    for (auto& f : m.faces)
      for (uint32_t& c : f) c = uint32_t(remap[c]);
    for (size_t v = 0; v < nv; ++v)
      if (new_id[v] >= 0) new_id[v] = remap[new_id[v]];
    m.positions = pos;
  }
  m.triangles = triangulate_faces(m.faces);
  for (int k = 0; k < marker_count; ++k) {
    if (new_id[markers[k]] < 0)
      throw input_error(gold_file, std::string("markers.") + marker_names()[k],
                        "the marker vertex is in no triangle of the mask region");
    m.landmarks[k] = uint32_t(new_id[markers[k]]);
  }
  const std::vector<int> order = joint_order(gold, root);
  fill_joints(m, gold, order);
  const std::vector<float> wr = reorder_columns(w, nj, order);
  m.weights.resize(m.positions.size() * nj);
  for (size_t v = 0; v < nv; ++v)
    if (new_id[v] >= 0) std::copy_n(&wr[v * nj], nj, &m.weights[size_t(new_id[v]) * nj]);

  // Tongue: the mouth interior, i.e. mask vertices behind the slit, within the mouth's width.
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = m.positions[m.landmarks[k]];
  const FaceFrame f = face_frame(lm);
  const glm::vec3 slit = 0.5f * (lm[upper_lip_bottom] + lm[lower_lip_top]);
  const float half_width = 0.5f * glm::length(lm[mouth_corner_left] - lm[mouth_corner_right]);
  for (uint32_t v = 0; v < m.vertex_count(); ++v) {
    glm::vec3 d = m.positions[v] - slit;
    if (glm::dot(d, f.z) < -0.05f * f.size && std::abs(glm::dot(d, f.x)) < half_width &&
        std::abs(glm::dot(d, f.y)) < 0.25f * f.size)
      m.tongue.push_back(v);
  }
  set_anchors(m, gold, order);
  validate_maskle(m, gold_file);
  return m;
}

Maskle bake_onto_template(const SkinnedMesh& gold, const TriMesh& gold_face, const MarkerIndices& markers,
                          const Maskle& templ, const FitOptions& fit_options, const std::string& gold_file) {
  const size_t nj = gold.joint_names.size();
  const int root = root_joint(gold, gold_file);
  // Fit the template with the pipeline; only its fitted vertices are used.
  FitResult fit = fit_face(gold_face, gold_file, markers, templ, fit_options);
  Maskle m;
  m.name = templ.name;
  m.positions = fit.fitted_mask;
  m.faces = templ.faces;
  m.triangles = templ.triangles;
  m.landmarks = templ.landmarks;
  m.tongue = templ.tongue;
  m.fit = templ.fit;  // a template's fit settings stay with its layout
  const std::vector<int> order = joint_order(gold, root);
  fill_joints(m, gold, order);
  const std::vector<float> w = reorder_columns(normalised_rows(gold.weights, nj), nj, order);
  TriangleTree tree(gold.mesh.positions, gold.mesh.triangles);
  m.weights.assign(m.positions.size() * nj, 0.0f);
  for (size_t i = 0; i < m.positions.size(); ++i) {
    ClosestPoint cp = tree.closest(m.positions[i]);
    const glm::uvec3& t = gold.mesh.triangles[cp.triangle];
    for (size_t j = 0; j < nj; ++j)
      m.weights[i * nj + j] =
          cp.barycentric.x * w[t.x * nj + j] + cp.barycentric.y * w[t.y * nj + j] + cp.barycentric.z * w[t.z * nj + j];
  }
  m.weights = normalised_rows(m.weights, nj);
  set_anchors(m, gold, order);
  validate_maskle(m, gold_file);
  return m;
}

Maskle bake_average(const Maskle& base, const std::vector<BakeFace>& faces, const FitOptions& fit_options) {
  if (faces.empty()) return base;
  const size_t nv = base.positions.size();
  const size_t nj = base.joint_names.size();
  const float size = mask_size(base);
  std::vector<double> weights(base.weights.begin(), base.weights.end());
  std::vector<glm::dvec3> joints(nj);
  for (size_t j = 0; j < nj; ++j)
    joints[j] = glm::dvec3(anchor_position(base.anchors[j], base.positions, base.triangles, size));
  for (const BakeFace& f : faces) {
    const Maskle fitted = bake_onto_template(f.gold, f.face, f.markers, base, fit_options, f.file);
    if (fitted.joint_names.size() != nj)
      throw input_error(f.file, "skins",
                        "the skin has " + std::to_string(fitted.joint_names.size()) + " joints, the first gold " +
                            std::to_string(nj) + "; every gold must have the same joints");
    for (size_t j = 0; j < nj; ++j) {
      const auto it = std::find(fitted.joint_names.begin(), fitted.joint_names.end(), base.joint_names[j]);
      if (it == fitted.joint_names.end())
        throw input_error(f.file, "skins",
                          "the skin has no joint '" + base.joint_names[j] + "'; every gold must have the same joints");
      const size_t c = size_t(it - fitted.joint_names.begin());
      for (size_t v = 0; v < nv; ++v) weights[v * nj + j] += fitted.weights[v * nj + c];
      // The face's joint, placed on its fitted mask, carried onto the unfitted base mask.
      joints[j] += glm::dvec3(anchor_position(fitted.anchors[c], base.positions, base.triangles, size));
    }
  }
  const double n = double(faces.size() + 1);
  Maskle m = base;
  std::vector<float> mean(weights.size());
  for (size_t i = 0; i < weights.size(); ++i) mean[i] = float(weights[i] / n);
  m.weights = normalised_rows(mean, nj);
  for (size_t j = 0; j < nj; ++j) m.anchors[j] = make_anchor(glm::vec3(joints[j] / n), m.positions, m.triangles, size);
  validate_maskle(m, faces.front().file);
  return m;
}

}  // namespace maskle
