// The standard poses of a facial rig: four expressions (jaw open, lip corners up, brows raised,
// lips apart), each a world-space rigid motion per facial joint, scaled to the face. The one
// definition the preview's expression tiles and compare's deformation error both use.
#pragma once
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "maskle/rig.h"

namespace maskle {

enum class Expression { rest, jaw_open, lip_corners_up, brows_raised, lips_apart };
const char* expression_label(Expression e);  // "jaw open", ...
// The four expressions that are not the rest pose, in the order above.
const std::vector<Expression>& standard_expressions();

// The face a rig moves and how it is oriented. The box is the bounding box of the vertices whose
// facial weight (the seven bones' sum, compare.h grouped_weights) exceeds 0.25 (0.01 when fewer
// than 10 do; the whole mesh when none), grown by 15% of its extent on each side. The axes come
// from the facial joints (left: mouth_corner_R -> mouth_corner_L, up: lips -> brows) when present,
// else the mean normal of the framed vertices is forward and world +Y is up. Orthonormal,
// left = up x forward.
struct PoseFrame {
  glm::vec3 min{0.0f}, max{0.0f};
  glm::vec3 left{1, 0, 0}, up{0, 1, 0}, forward{0, 0, 1};
  float scene_diagonal = 1.0f;  // the whole mesh's diagonal
  float size() const;           // the box's largest extent: the unit the poses scale with
};
PoseFrame pose_frame(const SkinnedMesh& skin);

// A joint's rigid motion p -> r * p + t; `posed` when the expression names the joint.
struct JointMotion {
  glm::mat3 r{1.0f};
  glm::vec3 t{0.0f};
  bool posed = false;
  glm::vec3 apply(const glm::vec3& p) const { return r * p + t; }
};

// The world-space motion of every joint of `skin` in expression `e` (#J; identity, not posed, for
// the joints the expression does not name), each joint's own, not composed with its parents':
// - jaw open: jaw rotates 14 degrees about frame.left through the jaw joint (opening), and
//   lower_lip gets the same motion (about the jaw joint), as a jaw-open control drives both;
// - lip corners up: mouth_corner_L / _R translate by (0.05 up +- 0.015 left) x frame.size();
// - brows raised: brow_L, brow_R translate by 0.05 up x frame.size();
// - lips apart: upper_lip translates by 0.025 up, lower_lip by 0.035 down, x frame.size().
// The pivots are the rig's own joint positions; `amount` scales every angle and offset. Joints are
// found by name (the first of a name); missing ones do nothing (without a jaw, jaw open moves
// nothing).
std::vector<JointMotion> expression_motions(const SkinnedMesh& skin, const PoseFrame& frame, Expression e,
                                            float amount = 1.0f);

// Linear blend skinning with the stored weights, the rest pose as the bind pose: vertex v goes to
// sum_j w_vj M_j(p_v) / sum_j w_vj (p_v where the row is zero). `motions` is #J world motions.
// Returns #V world positions.
std::vector<glm::vec3> skin_positions(const SkinnedMesh& skin, const std::vector<JointMotion>& motions);

}  // namespace maskle
