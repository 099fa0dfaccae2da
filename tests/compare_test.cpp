#include "maskle/compare.h"

#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/poses.h"

using namespace maskle;

static SkinnedMesh skin(const std::vector<std::string>& names, const std::vector<float>& w, size_t nv) {
  SkinnedMesh s;
  for (size_t v = 0; v < nv; ++v) s.mesh.positions.push_back({float(v), 0, 0});
  s.joint_names = names;
  s.joint_parents.assign(names.size(), 0);
  s.joint_positions.assign(names.size(), glm::vec3(0.0f));
  s.weights = w;
  return s;
}

TEST(Compare, ScoresTheMeanPerBoneOverTheScoredSet) {
  // Gold: root + upper_lip; result names its joints differently ordered and adds a body joint.
  SkinnedMesh gold = skin({"rest", "upper_lip"}, {1, 0, 0.5f, 0.5f, 0, 1}, 3);
  SkinnedMesh res = skin({"upper_lip", "spine", "rest"}, {0, 0.5f, 0.5f, 0.3f, 0, 0.7f, 0.5f, 0.5f, 0}, 3);
  CompareResult r = compare_skins(gold, res, "g", "r");
  // Vertex 0: gold 0 facial, result 0 -> not scored. Vertex 1: |0.5 - 0.3|. Vertex 2: |1 - 0.5|.
  EXPECT_EQ(r.scored, 2u) << "vertex 0 (no facial weight in gold or result) is not scored";
  EXPECT_NEAR(r.bones[0].mean_percent, 100.0 * (0.2 + 0.5) / 2, 1e-4) << "upper_lip";
  EXPECT_NEAR(r.mean_percent, r.bones[0].mean_percent / 7.0, 1e-6) << "the other six bones are zero";
  EXPECT_EQ(r.worst_vertex, 2u) << "vertex 2 (|1 - 0.5|) is the worst";
  EXPECT_NEAR(r.max_abs, 0.5, 1e-6) << "the largest difference is vertex 2's 0.5";
  EXPECT_EQ(r.missing_joints.size(), 6u) << "the result lacks six facial names";
  EXPECT_NEAR(r.dominant_agreement, 0.5, 1e-9) << "vertex 2: gold upper_lip vs result tie -> first (rest)";
}

TEST(Compare, RejectsDifferentMeshes) {
  SkinnedMesh gold = skin({"rest"}, {1, 1}, 2);
  SkinnedMesh res = skin({"rest"}, {1, 1, 1}, 3);
  EXPECT_THROW(compare_skins(gold, res, "g", "r"), Error) << "meshes of different vertex counts are rejected";
  SkinnedMesh moved = skin({"rest"}, {1, 1}, 2);
  moved.mesh.positions[1].y = 5.0f;
  EXPECT_THROW(compare_skins(gold, moved, "g", "r"), Error) << "same count, other positions";
}

// ---- the deformation error -------------------------------------------------------------------------

namespace {

// A flat face in the plane z = 0, [-1, 1]^2 x `scale` (looking +Z, left +X, up +Y), the root and
// the seven facial joints side by side; every vertex weighted `weight` by `bone`, the rest by the
// root. With weight > 0.25 the whole grid is framed: the face size is 2 x 1.3 x scale.
SkinnedMesh flat_face(const std::string& bone, float weight, float scale = 1.0f) {
  SkinnedMesh s;
  s.mesh = test::grid(10, 10, -scale, scale, -scale, scale);
  s.joint_names = {"rest", "upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"};
  s.joint_parents = {-1, 0, 0, 0, 0, 0, 0, 0};
  s.joint_positions = {{0, 0, -1},    {0, 0.1f, 0},    {0, -0.1f, 0},    {0.4f, 0, 0},
                       {-0.4f, 0, 0}, {0.4f, 0.7f, 0}, {-0.4f, 0.7f, 0}, {0, 0, -1}};
  for (glm::vec3& q : s.joint_positions) q *= scale;
  const size_t nj = s.joint_names.size();
  const size_t b = size_t(std::find(s.joint_names.begin(), s.joint_names.end(), bone) - s.joint_names.begin());
  s.weights.assign(s.mesh.positions.size() * nj, 0.0f);
  for (size_t v = 0; v < s.mesh.positions.size(); ++v) {
    s.weights[v * nj + b] = weight;
    s.weights[v * nj] = 1.0f - weight;
  }
  return s;
}

const PoseDeformation& pose(const CompareResult& r, const std::string& name) {
  for (const PoseDeformation& p : r.poses)
    if (p.pose == name) return p;
  static const PoseDeformation none{"none", {}};
  ADD_FAILURE() << "no pose " << name;
  return none;
}

}  // namespace

TEST(CompareDeformation, AGoldComparedWithItselfScoresZero) {
  SkinnedMesh gold = flat_face("jaw", 0.6f);
  // Mixed weights over all seven bones, so every pose moves something.
  const size_t nj = gold.joint_names.size();
  for (size_t v = 0; v < gold.mesh.positions.size(); ++v)
    for (size_t j = 0; j < nj; ++j) gold.weights[v * nj + j] = float((v + 3 * j) % 5) / 10.0f;
  const CompareResult r = compare_skins(gold, gold, "g", "g");
  ASSERT_EQ(r.poses.size(), 4u) << "four standard poses";
  EXPECT_EQ(r.scored, r.vertices) << "every vertex has facial weight";
  for (const PoseDeformation& p : r.poses) {
    EXPECT_EQ(p.error.mean_mm, 0.0) << p.pose << ": self-compare moves every vertex alike";
    EXPECT_EQ(p.error.max_mm, 0.0) << p.pose << ": self-compare max";
  }
  EXPECT_EQ(r.deformation.mean_mm, 0.0) << "the overall mean is 0";
  EXPECT_EQ(r.deformation.p95_mm, 0.0) << "the overall p95 is 0";
  EXPECT_EQ(r.deformation.max_mm, 0.0) << "the overall max is 0";
  EXPECT_EQ(r.deformation.mean_pct, 0.0) << "the overall mean in % is 0";
  // The poses do move this rig: the zero is not for want of motion.
  const PoseFrame f = pose_frame(gold);
  const auto moved = skin_positions(gold, expression_motions(gold, f, Expression::brows_raised));
  EXPECT_GT(glm::length(moved[0] - gold.mesh.positions[0]), 1e-3f) << "brows raised moves vertex 0";
}

TEST(CompareDeformation, AKnownDisplacementIsReportedExactly) {
  // brows raised translates brow_L by 0.05 x the face size (2.6): the gold's vertices move 0.13 m,
  // the result's, half weighted, 0.065 m; the other poses move neither rig.
  const CompareResult r = compare_skins(flat_face("brow_L", 1.0f), flat_face("brow_L", 0.5f), "g", "r");
  EXPECT_NEAR(r.face_size_mm, 2600.0, 1e-3) << "the face size: the framed box's extent, 2 x 1.3 m";
  const Deformation& b = pose(r, "brows_raised").error;
  EXPECT_NEAR(b.mean_mm, 65.0, 1e-3) << "brows raised: every vertex 65 mm apart";
  EXPECT_NEAR(b.p95_mm, 65.0, 1e-3) << "brows raised p95";
  EXPECT_NEAR(b.max_mm, 65.0, 1e-3) << "brows raised max";
  EXPECT_NEAR(b.mean_pct, 2.5, 1e-5) << "65 mm of 2600 mm";
  for (const char* other : {"jaw_open", "lip_corners_up", "lips_apart"})
    EXPECT_EQ(pose(r, other).error.max_mm, 0.0) << other << " moves no brow";
  // Overall: three poses of zeros and one of 65 mm.
  EXPECT_NEAR(r.deformation.mean_mm, 65.0 / 4.0, 1e-3) << "the overall mean is the mean of the four poses";
  EXPECT_NEAR(r.deformation.p95_mm, 65.0, 1e-3) << "the top 5% of all distances are the brows'";
  EXPECT_NEAR(r.deformation.max_mm, 65.0, 1e-3) << "the overall max";
  EXPECT_NEAR(r.deformation.mean_pct, 2.5 / 4.0, 1e-5) << "the overall mean in %";
  EXPECT_EQ(r.poses[0].pose, "jaw_open") << "the poses in standard_expressions() order";
}

TEST(CompareDeformation, EachRigPivotsAboutItsOwnJoints) {
  // Same weights (all jaw, then all lower lip), the result's jaw joint 0.1 m higher: jaw open turns
  // both by 14 degrees about their own jaw joint, so the vertices end 2 sin(7 deg) x 0.1 m apart.
  const double expected_mm = 2.0 * std::sin(7.0 * M_PI / 180.0) * 100.0;
  for (const char* bone : {"jaw", "lower_lip"}) {
    SkinnedMesh gold = flat_face(bone, 1.0f), result = flat_face(bone, 1.0f);
    result.joint_positions[7].y += 0.1f;
    const CompareResult r = compare_skins(gold, result, "g", "r");
    const Deformation& j = pose(r, "jaw_open").error;
    EXPECT_NEAR(j.mean_mm, expected_mm, 1e-3) << bone << ": jaw open about each rig's own jaw";
    EXPECT_NEAR(j.max_mm, expected_mm, 1e-3) << bone << ": every vertex alike";
    EXPECT_EQ(pose(r, "brows_raised").error.max_mm, 0.0) << bone << ": brows raised moves neither";
  }
}

TEST(CompareDeformation, TheHierarchyDoesNotChangeThePoses) {
  // The result's lower_lip and a teeth joint hang under the jaw; the gold's are flat. Each joint is
  // posed alone: the same weights deform alike (the preview, which carries motions to children,
  // moves the teeth with the jaw).
  SkinnedMesh gold = flat_face("lower_lip", 0.5f);
  gold.joint_names.push_back("teeth");
  gold.joint_parents.push_back(0);
  gold.joint_positions.push_back({0, -0.2f, -0.3f});
  const size_t nj = gold.joint_names.size(), nv = gold.mesh.positions.size();
  std::vector<float> w(nv * nj, 0.0f);
  for (size_t v = 0; v < nv; ++v) {
    w[v * nj + 2] = 0.5f;
    w[v * nj + 8] = 0.5f;
  }
  gold.weights = w;
  SkinnedMesh result = gold;
  result.joint_parents[2] = 7;
  result.joint_parents[8] = 7;
  const CompareResult r = compare_skins(gold, result, "g", "r");
  EXPECT_EQ(r.deformation.max_mm, 0.0) << "a hierarchical and a flat rig with the same weights deform alike";
  // Composed down the hierarchy the result's teeth would open with the jaw: the poses do reach them.
  const PoseFrame f = pose_frame(gold);
  const auto jaw = expression_motions(result, f, Expression::jaw_open);
  EXPECT_GT(glm::length(jaw[7].apply(gold.mesh.positions[0]) - gold.mesh.positions[0]), 0.01f)
      << "jaw open moves vertex 0 when weighted by the jaw";
  EXPECT_FALSE(jaw[8].posed) << "the teeth joint is not posed";
}

TEST(CompareDeformation, MillimetresScaleWithTheFacePercentDoesNot) {
  // The same faces 10x larger: ten times the millimetres, the same % of the face size.
  const CompareResult small = compare_skins(flat_face("brow_L", 1.0f), flat_face("brow_L", 0.5f), "g", "r");
  const CompareResult large =
      compare_skins(flat_face("brow_L", 1.0f, 10.0f), flat_face("brow_L", 0.5f, 10.0f), "g", "r");
  EXPECT_NEAR(large.deformation.mean_mm, 10.0 * small.deformation.mean_mm, 1e-2) << "mm scale with the face";
  EXPECT_NEAR(large.face_size_mm, 26000.0, 1e-2) << "metres to millimetres: 26 m is 26000 mm";
  EXPECT_NEAR(large.deformation.mean_pct, small.deformation.mean_pct, 1e-5) << "% of the face size needs no unit";
  EXPECT_NEAR(large.deformation.max_pct, small.deformation.max_pct, 1e-5) << "max in % needs no unit";
}

TEST(CompareDeformation, UntruncatedGoldWeightsKeepTheGoldsJoints) {
  mkdir(MASKLE_TEST_TMP, 0755);
  const std::string path = std::string(MASKLE_TEST_TMP) + "/compare_gold_weights.f32";
  SkinnedMesh gold = flat_face("jaw", 1.0f);
  const size_t nv = gold.mesh.positions.size();
  std::vector<float> f32(nv * 8, 0.0f);
  for (size_t v = 0; v < nv; ++v) f32[v * 8 + 7] = 1.0f;  // jaw
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(f32.data()), std::streamsize(f32.size() * 4));
  SkinnedMesh replaced = gold;
  use_gold_weights_f32(replaced, path);
  ASSERT_EQ(replaced.joint_positions.size(), 8u) << "rest + the seven facial joints";
  EXPECT_EQ(replaced.joint_positions[7], gold.joint_positions[7]) << "the jaw keeps the gold file's position";
  EXPECT_EQ(replaced.joint_positions[5], gold.joint_positions[5]) << "brow_L keeps the gold file's position";
  EXPECT_EQ(compare_skins(replaced, gold, "g", "r").deformation.max_mm, 0.0)
      << "the same weights and joints from the .f32 deform like the gold file";
  SkinnedMesh no_jaw = gold;
  no_jaw.joint_names[7] = "chin";
  try {
    use_gold_weights_f32(no_jaw, path);
    ADD_FAILURE() << "a weighted column without its joint must be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "skins") << "the error names the skins";
  }
}
