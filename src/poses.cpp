// The standard poses of a facial rig (include/maskle/poses.h). Not in the paper: its Figure 5 shows
// expressions made with the re-created bones; these four are maskle's fixed versions of them, the
// preview's expression tiles and the poses of compare's deformation error.
#include "maskle/poses.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "maskle/compare.h"

namespace maskle {

namespace {

int find_joint(const SkinnedMesh& skin, const std::string& name) {
  for (size_t j = 0; j < skin.joint_names.size() && j < skin.joint_positions.size(); ++j)
    if (skin.joint_names[j] == name) return int(j);
  return -1;
}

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
JointMotion about(const glm::vec3& pivot, const glm::mat3& r, const glm::vec3& translation) {
  return {r, pivot - r * pivot + translation, true};
}

}  // namespace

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

const std::vector<Expression>& standard_expressions() {
  static const std::vector<Expression> e = {Expression::jaw_open, Expression::lip_corners_up, Expression::brows_raised,
                                            Expression::lips_apart};
  return e;
}

float PoseFrame::size() const {
  const glm::vec3 e = max - min;
  return std::max({e.x, e.y, e.z, 1e-9f});
}

PoseFrame pose_frame(const SkinnedMesh& skin) {
  PoseFrame f;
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
    if (j < 0) return false;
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

std::vector<JointMotion> expression_motions(const SkinnedMesh& skin, const PoseFrame& frame, Expression e,
                                            float amount) {
  std::vector<JointMotion> m(skin.joint_names.size());
  const float s = frame.size() * amount;
  // Joint `name` moved by r about the joint `pivot` (its own by default), then translated.
  auto set = [&](const char* name, const glm::mat3& r, const glm::vec3& translation, const char* pivot = nullptr) {
    const int j = find_joint(skin, name), p = pivot ? find_joint(skin, pivot) : j;
    if (j < 0 || p < 0) return;
    m[size_t(j)] = about(skin.joint_positions[size_t(p)], r, translation);
  };
  const glm::mat3 id(1.0f);
  switch (e) {
    case Expression::rest:
      break;
    case Expression::jaw_open: {
      // About the character's left axis a positive angle moves points in front of the pivot down.
      const glm::mat3 r = axis_rotation(frame.left, glm::radians(14.0f) * amount);
      set("jaw", r, glm::vec3(0.0f));
      set("lower_lip", r, glm::vec3(0.0f), "jaw");
      break;
    }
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
  return m;
}

std::vector<glm::vec3> skin_positions(const SkinnedMesh& skin, const std::vector<JointMotion>& motions) {
  const size_t nj = std::min(skin.joint_names.size(), motions.size());
  const size_t stride = skin.joint_names.size();
  const size_t nv = skin.mesh.positions.size();
  std::vector<glm::vec3> out(nv);
  for (size_t v = 0; v < nv; ++v) {
    const glm::vec3 p = skin.mesh.positions[v];
    glm::vec3 acc(0.0f);
    float sum = 0.0f;
    for (size_t j = 0; j < nj; ++j) {
      const float w = skin.weights[v * stride + j];
      if (w == 0.0f) continue;
      acc += w * motions[j].apply(p);
      sum += w;
    }
    out[v] = sum > 0.0f ? acc / sum : p;
  }
  return out;
}

}  // namespace maskle
