#include "maskle/compare.h"

#include <gtest/gtest.h>

#include "maskle/error.h"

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
