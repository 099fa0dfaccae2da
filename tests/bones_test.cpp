// Tests of bone re-creation (paper 3.3: "a simple script recreates the bones of the rig, using the
// locations of the vertices of the Maskle"): every joint is re-created from its anchor on the
// fitted mask, so it follows the mask's motion and scales with the fitted face size.
#include "maskle/bones.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>

#include "helpers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"

namespace maskle {
namespace {

// The face size of a mask with these positions: FaceFrame::size of its ten landmarks, as the fit
// computes it for the fitted mask.
float mask_size(const Maskle& m, const std::vector<glm::vec3>& positions) {
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = positions[m.landmarks[k]];
  return face_frame(lm).size;
}

// A flat mask made in code: a 10 x 8 grid in the plane z = 0.17 (x -0.05..0.05, y -0.04..0.04,
// 1 cm apart) with face-like landmarks on its vertices (mouth in the lower half, eyes near the top,
// the character's left at +x), and joints "rest" (far behind, inside the head), "upper_lip" (just
// behind the upper half), "jaw" (behind the lower half) and "brow_L" (in front, up left), anchored
// with make_anchor at `joints`.
struct AnchoredMask {
  Maskle maskle;
  std::vector<glm::vec3> joints;  // the positions the anchors were made from
};

AnchoredMask anchored_mask() {
  const TriMesh g = test::grid(10, 8, -0.05f, 0.05f, -0.04f, 0.04f, 0.17f);
  auto id = [](int i, int j) { return uint32_t(j * 11 + i); };
  MarkerIndices lm{};
  lm[mouth_corner_left] = id(8, 2);
  lm[mouth_corner_right] = id(2, 2);
  lm[upper_lip_top] = id(5, 4);
  lm[upper_lip_bottom] = id(5, 3);
  lm[lower_lip_top] = id(5, 2);
  lm[lower_lip_bottom] = id(5, 1);
  lm[eye_left_inner] = id(6, 7);
  lm[eye_left_outer] = id(9, 7);
  lm[eye_right_inner] = id(4, 7);
  lm[eye_right_outer] = id(1, 7);
  AnchoredMask a;
  a.maskle = test::maskle_from_mesh(
      g, {"upper_lip", "jaw", "brow_L"}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  a.joints = {{0.0f, 0.0075f, 0.02f}, {0.0f, 0.012f, 0.16f}, {0.004f, -0.028f, 0.145f}, {0.03f, 0.035f, 0.18f}};
  const float size = mask_size(a.maskle, a.maskle.positions);
  a.maskle.anchors.clear();
  for (const glm::vec3& j : a.joints)
    a.maskle.anchors.push_back(make_anchor(j, a.maskle.positions, a.maskle.triangles, size));
  validate_maskle(a.maskle, "anchored_mask");
  return a;
}

std::string str(const glm::vec3& p) {
  return "(" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) + ")";
}

TEST(RecreateJoints, OnTheUnchangedMaskTheJointsAreWhereTheAnchorsWereMade) {
  const AnchoredMask a = anchored_mask();
  const Maskle& m = a.maskle;
  const std::vector<glm::vec3> j = recreate_joints(m, m.positions, mask_size(m, m.positions));
  ASSERT_EQ(j.size(), m.joint_count()) << "one position per joint, the root included";
  for (uint32_t k = 0; k < m.joint_count(); ++k)
    EXPECT_LT(glm::length(j[k] - a.joints[k]), 1e-6f)
        << m.joint_names[k] << ": re-created at " << str(j[k]) << ", anchored at " << str(a.joints[k]);
}

TEST(RecreateJoints, ASimilarityOfTheMaskMovesTheJointsByTheSameSimilarity) {
  const AnchoredMask a = anchored_mask();
  const Maskle& m = a.maskle;
  const glm::mat4 t = test::similarity();
  const float s = test::similarity_scale;
  const std::vector<glm::vec3> moved = test::transformed(t, m.positions);
  // The size comes from the moved landmarks, as in the fit: s times the mask's own.
  const float size = mask_size(m, moved);
  EXPECT_NEAR(size, s * mask_size(m, m.positions), 1e-6f) << "the face size scales with the mask";
  const std::vector<glm::vec3> j = recreate_joints(m, moved, size);
  ASSERT_EQ(j.size(), m.joint_count()) << "one recreated joint per Maskle joint";
  for (uint32_t k = 0; k < m.joint_count(); ++k) {
    const glm::vec3 want(t * glm::vec4(a.joints[k], 1.0f));
    EXPECT_LT(glm::length(j[k] - want), 1e-5f)
        << m.joint_names[k] << ": re-created at " << str(j[k]) << ", the similarity puts it at " << str(want);
  }
}

TEST(RecreateJoints, EachJointFollowsItsOwnPartOfTheMask) {
  // "Opening the jaw": the lower half of the mask (y < -0.015) moves down 1 cm, the rest stays.
  // The jaw is anchored there and moves with it; the other joints' triangles stay, and so do they.
  const AnchoredMask a = anchored_mask();
  const Maskle& m = a.maskle;
  const float size = mask_size(m, m.positions);
  const glm::vec3 down(0.0f, -0.01f, 0.0f);
  std::vector<glm::vec3> opened = m.positions;
  for (glm::vec3& p : opened)
    if (p.y < -0.015f) p += down;
  const auto jaw = std::find(m.joint_names.begin(), m.joint_names.end(), "jaw") - m.joint_names.begin();
  for (uint32_t k = 0; k < m.joint_count(); ++k) {
    const glm::uvec3 t = m.triangles[m.anchors[k].triangle];
    const bool lower = m.positions[t.x].y < -0.015f && m.positions[t.y].y < -0.015f && m.positions[t.z].y < -0.015f;
    const bool upper = m.positions[t.x].y > -0.015f && m.positions[t.y].y > -0.015f && m.positions[t.z].y > -0.015f;
    ASSERT_TRUE(k == jaw ? lower : upper)
        << m.joint_names[k] << ": anchor triangle " << m.anchors[k].triangle << " is not on the side this test assumes";
  }
  const std::vector<glm::vec3> j = recreate_joints(m, opened, size);
  ASSERT_EQ(j.size(), m.joint_count()) << "one recreated joint per Maskle joint";
  for (uint32_t k = 0; k < m.joint_count(); ++k) {
    const glm::vec3 want = a.joints[k] + (k == jaw ? down : glm::vec3(0.0f));
    EXPECT_LT(glm::length(j[k] - want), 1e-6f)
        << m.joint_names[k] << ": re-created at " << str(j[k]) << ", expected " << str(want);
  }
}

TEST(RecreateJoints, TheOffsetFromTheMaskScalesWithTheGivenFaceSize) {
  // Same mask, twice the face size: each joint's offset from its anchor point on the mask doubles.
  const AnchoredMask a = anchored_mask();
  const Maskle& m = a.maskle;
  const float size = mask_size(m, m.positions);
  const std::vector<glm::vec3> j = recreate_joints(m, m.positions, 2.0f * size);
  ASSERT_EQ(j.size(), m.joint_count()) << "one recreated joint per Maskle joint";
  for (uint32_t k = 0; k < m.joint_count(); ++k) {
    const JointAnchor& an = m.anchors[k];
    const glm::uvec3 t = m.triangles[an.triangle];
    const glm::vec3 base =
        an.barycentric.x * m.positions[t.x] + an.barycentric.y * m.positions[t.y] + an.barycentric.z * m.positions[t.z];
    const glm::vec3 want = base + 2.0f * (a.joints[k] - base);
    EXPECT_LT(glm::length(j[k] - want), 1e-6f)
        << m.joint_names[k] << ": re-created at " << str(j[k]) << ", expected " << str(want);
  }
}

// The default Maskle fitted to a bundled example: its re-created joints lie near the example's gold
// joints (the MakeHuman artist's joints, by name), in units of the face size of the face's markers.
void expect_joints_near_gold(const std::string& example, float bound, const std::string& measured) {
  const std::string dir = std::string(MASKLE_TEST_DATA) + "/examples/" + example;
  const FaceScene face = load_face(dir + "/face.glb");
  const MarkerIndices markers = load_markers(dir + "/markers.json", uint32_t(face.mesh.positions.size()));
  const Maskle m = load_maskle(std::string(MASKLE_TEST_DATA) + "/maskles/default.glb");
  const FitResult r = fit_face(face.mesh, face.path, markers, m, fit_options_for(Method::maskle));
  const SkinnedMesh gold = load_skinned(dir + "/gold.glb");
  MarkerPoints pts;
  for (int k = 0; k < marker_count; ++k) pts[k] = face.mesh.positions[markers[k]];
  const float size = face_frame(pts).size;
  ASSERT_EQ(r.rig.joint_names.size(), r.rig.joint_positions.size()) << "the rig has a position for every joint name";
  int matched = 0;
  for (size_t k = 0; k < r.rig.joint_names.size(); ++k) {
    const auto g = std::find(gold.joint_names.begin(), gold.joint_names.end(), r.rig.joint_names[k]);
    if (g == gold.joint_names.end()) continue;
    ++matched;
    const float d = glm::length(r.rig.joint_positions[k] - gold.joint_positions[g - gold.joint_names.begin()]) / size;
    EXPECT_LT(d, bound) << example << ": joint " << r.rig.joint_names[k] << " is " << d << " face sizes ("
                        << 1000.0f * d * size << " mm) from the gold joint; measured " << measured;
  }
  EXPECT_EQ(matched, int(m.joint_count()))
      << example << ": every joint of the default Maskle has a gold joint of its name";
}

TEST(RecreateJoints, TheDefaultMaskleOnTheNeutralExampleReproducesTheGoldJoints) {
  // The default Maskle is cut from this face (maskles/README.md), so its joints come back almost exactly.
  expect_joints_near_gold("mh_neutral", 1e-3f, "at most 8.1e-5 face sizes (0.0057 mm, the root joint)");
}

}  // namespace
}  // namespace maskle
