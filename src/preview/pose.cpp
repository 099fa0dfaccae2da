// Preview renderer, the rig: the frame (what the camera frames and how the face is oriented, from
// the facial weights and joints) and the posed expressions (rigid motions of the facial joints
// composed down the hierarchy, then linear blend skinning with the stored weights).
#include "maskle/preview.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "maskle/compare.h"
#include "preview_internal.h"

namespace maskle {

namespace preview_detail {

int find_joint(const SkinnedMesh& skin, const std::string& name) {
  for (size_t j = 0; j < skin.joint_names.size(); ++j)
    if (skin.joint_names[j] == name) return int(j);
  return -1;
}

}  // namespace preview_detail

namespace {

struct Rigid {  // p -> r * p + t
  glm::mat3 r{1.0f};
  glm::vec3 t{0.0f};
  glm::vec3 apply(const glm::vec3& p) const { return r * p + t; }
};
Rigid compose(const Rigid& a, const Rigid& b) { return {a.r * b.r, a.r * b.t + a.t}; }  // a after b

glm::mat3 axis_rotation(glm::vec3 axis, float angle) {  // Rodrigues
  axis = glm::normalize(axis);
  const float c = std::cos(angle), s = std::sin(angle), k = 1.0f - c;
  const float x = axis.x, y = axis.y, z = axis.z;
  // glm matrices are column-major: m[column][row].
  glm::mat3 m;
  m[0] = {c + x * x * k, y * x * k + z * s, z * x * k - y * s};
  m[1] = {x * y * k - z * s, c + y * y * k, z * y * k + x * s};
  m[2] = {x * z * k + y * s, y * z * k - x * s, c + z * z * k};
  return m;
}

// Rotation r about `pivot`, then a translation.
Rigid about(const glm::vec3& pivot, const glm::mat3& r, const glm::vec3& translation) {
  return {r, pivot - r * pivot + translation};
}

}  // namespace

using namespace preview_detail;

const char* expression_label(Expression e) {
  switch (e) {
    case Expression::rest:
      return "rest";
    case Expression::jaw_open:
      return "jaw open";
    case Expression::lip_corners_up:
      return "lip corners up";
    case Expression::brows_raised:
      return "brows raised";
    case Expression::lips_apart:
      return "lips apart";
  }
  return "?";
}

float PreviewFrame::size() const {
  const glm::vec3 e = max - min;
  return std::max({e.x, e.y, e.z, 1e-9f});
}

PreviewFrame preview_frame(const SkinnedMesh& skin) {
  PreviewFrame f;
  const auto& pos = skin.mesh.positions;
  const Bounds all = bounds_of(pos);
  f.scene_diagonal = std::max(all.diagonal(), 1e-6f);
  const std::vector<double> g = grouped_weights(skin);
  std::vector<uint8_t> framed(pos.size(), 0);
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  size_t count = 0;
  // The face proper: vertices a facial bone moves by a quarter or more; else any facial weight.
  for (double threshold : {0.25, 0.01}) {
    for (size_t v = 0; v < pos.size(); ++v) {
      double facial = 0.0;
      for (int c = 1; c < 8; ++c) facial += g[v * 8 + size_t(c)];
      if (facial <= threshold) continue;
      framed[v] = 1;
      ++count;
      lo = glm::min(lo, pos[v]);
      hi = glm::max(hi, pos[v]);
    }
    if (count >= 10) break;
  }
  if (count == 0) {
    std::fill(framed.begin(), framed.end(), uint8_t(1));
    lo = all.min;
    hi = all.max;
  }
  const glm::vec3 grow = 0.15f * (hi - lo);
  f.min = lo - grow;
  f.max = hi + grow;

  // Axes from the facial joints when they are there.
  auto joint = [&](const char* name, glm::vec3& out) {
    const int j = find_joint(skin, name);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) return false;
    out = skin.joint_positions[size_t(j)];
    return true;
  };
  glm::vec3 cl(0.0f), cr(0.0f), ul(0.0f), ll(0.0f), bl(0.0f), br(0.0f);
  const bool corners = joint("mouth_corner_L", cl) && joint("mouth_corner_R", cr);
  const bool brows = joint("brow_L", bl) && joint("brow_R", br);
  const bool lips = joint("upper_lip", ul) && joint("lower_lip", ll);
  glm::vec3 left(0.0f), up(0.0f), forward(0.0f);
  if (corners && glm::length(cl - cr) > 0.0f) left = glm::normalize(cl - cr);
  if (brows && (lips || corners)) {
    const glm::vec3 mouth = lips ? 0.5f * (ul + ll) : 0.5f * (cl + cr);
    const glm::vec3 d = 0.5f * (bl + br) - mouth;
    if (glm::length(d) > 0.0f) up = glm::normalize(d);
  }
  if (glm::length(left) > 0.5f && glm::length(up) > 0.5f && glm::length(glm::cross(left, up)) > 0.1f) {
    forward = glm::normalize(glm::cross(left, up));
    up = glm::normalize(glm::cross(forward, left));
  } else {
    // The mean normal of the framed vertices is forward, world +Y (or +Z) up.
    const std::vector<glm::vec3> normals =
        skin.mesh.normals.size() == pos.size() ? skin.mesh.normals : vertex_normals(pos, skin.mesh.triangles);
    glm::dvec3 sum(0.0);
    for (size_t v = 0; v < pos.size(); ++v)
      if (framed[v]) sum += glm::dvec3(normals[v]);
    forward = glm::length(sum) > 0.0 ? glm::vec3(glm::normalize(sum)) : glm::vec3(0, 0, 1);
    glm::vec3 world_up(0, 1, 0);
    if (std::abs(glm::dot(world_up, forward)) > 0.95f) world_up = glm::vec3(0, 0, 1);
    up = glm::normalize(world_up - glm::dot(world_up, forward) * forward);
  }
  f.forward = forward;
  f.up = up;
  f.left = glm::normalize(glm::cross(up, forward));
  return f;
}

std::vector<glm::vec3> posed_positions(const SkinnedMesh& skin, const PreviewFrame& frame, Expression e, float amount) {
  const size_t nj = skin.joint_names.size();
  const size_t nv = skin.mesh.positions.size();
  const float s = frame.size() * amount;
  std::vector<Rigid> local(nj);
  auto set = [&](const char* name, const glm::mat3& r, const glm::vec3& translation) {
    const int j = find_joint(skin, name);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) return;
    local[size_t(j)] = about(skin.joint_positions[size_t(j)], r, translation);
  };
  const glm::mat3 id(1.0f);
  bool jaw_drives_lower_lip = false;
  switch (e) {
    case Expression::rest:
      break;
    case Expression::jaw_open:
      // About the character's left axis a positive angle moves points in front of the pivot down.
      set("jaw", axis_rotation(frame.left, glm::radians(14.0f) * amount), glm::vec3(0.0f));
      jaw_drives_lower_lip = true;
      break;
    case Expression::lip_corners_up:
      set("mouth_corner_L", id, s * (0.05f * frame.up + 0.015f * frame.left));
      set("mouth_corner_R", id, s * (0.05f * frame.up - 0.015f * frame.left));
      break;
    case Expression::brows_raised:
      set("brow_L", id, s * 0.05f * frame.up);
      set("brow_R", id, s * 0.05f * frame.up);
      break;
    case Expression::lips_apart:
      set("upper_lip", id, s * 0.025f * frame.up);
      set("lower_lip", id, -s * 0.035f * frame.up);
      break;
  }
  // A jaw-open control drives the lower lip too: when lower_lip is not under the jaw (a flat rig,
  // as maskle writes), it gets the jaw's motion about the jaw's pivot.
  const int jaw = find_joint(skin, "jaw"), lower_lip = find_joint(skin, "lower_lip");
  if (jaw_drives_lower_lip && jaw >= 0 && lower_lip >= 0) {
    bool under_jaw = false;
    for (int k = lower_lip, guard = 0; k >= 0 && size_t(k) < skin.joint_parents.size() && guard <= int(nj); ++guard) {
      k = skin.joint_parents[size_t(k)];
      under_jaw = under_jaw || k == jaw;
    }
    if (!under_jaw) local[size_t(lower_lip)] = local[size_t(jaw)];
  }
  // World motions down the hierarchy (parents first, whatever the joint order).
  std::vector<Rigid> world(nj);
  std::vector<uint8_t> done(nj, 0);
  for (size_t j = 0; j < nj; ++j) {
    std::vector<size_t> chain;
    size_t k = j;
    while (!done[k]) {
      chain.push_back(k);
      const int p = k < skin.joint_parents.size() ? skin.joint_parents[k] : -1;
      if (p < 0 || size_t(p) >= nj || chain.size() > nj) break;
      k = size_t(p);
    }
    for (size_t c = chain.size(); c-- > 0;) {
      const size_t q = chain[c];
      if (done[q]) continue;
      const int p = q < skin.joint_parents.size() ? skin.joint_parents[q] : -1;
      world[q] = (p >= 0 && size_t(p) < nj && done[size_t(p)]) ? compose(world[size_t(p)], local[q]) : local[q];
      done[q] = 1;
    }
  }
  std::vector<glm::vec3> out(nv);
  for (size_t v = 0; v < nv; ++v) {
    const glm::vec3 p = skin.mesh.positions[v];
    glm::vec3 acc(0.0f);
    float sum = 0.0f;
    for (size_t j = 0; j < nj; ++j) {
      const float w = skin.weights[v * nj + j];
      if (w == 0.0f) continue;
      acc += w * world[j].apply(p);
      sum += w;
    }
    out[v] = sum > 0.0f ? acc / sum : p;
  }
  return out;
}

}  // namespace maskle
