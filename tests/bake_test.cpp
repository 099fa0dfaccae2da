// Tests of baking a Maskle from a rigged face (docs/algorithms/bake.md) on the bundled example:
// the baked Maskle keeps the gold rig (weights, joints as anchors, markers as landmarks), and
// fitting it back onto the same face reproduces the gold weights.
#include "maskle/bake.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "maskle/bones.h"
#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"

namespace maskle {
namespace {

const std::string example = std::string(MASKLE_TEST_DATA) + "/examples/mh_neutral";

struct Gold {
  SkinnedMesh gold;
  MarkerIndices markers;
};

const Gold& neutral_gold() {
  static const Gold g = [] {
    Gold x;
    x.gold = load_skinned(example + "/gold.glb");
    x.markers = load_markers(example + "/markers.json", uint32_t(x.gold.mesh.positions.size()));
    return x;
  }();
  return g;
}

const Maskle& baked_neutral() {
  static const Maskle m = bake_from_face(neutral_gold().gold, neutral_gold().markers, BakeOptions{}, "gold.glb");
  return m;
}

float mask_size(const Maskle& m) {
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = m.positions[m.landmarks[k]];
  return face_frame(lm).size;
}

// The gold's weight row of vertex v, negative weights clamped and renormalised (as bake reads it),
// with its columns in the baked Maskle's joint order (by name).
std::vector<float> gold_row(const SkinnedMesh& gold, uint32_t v, const std::vector<std::string>& names) {
  const size_t nj = gold.joint_names.size();
  double s = 0.0;
  for (size_t j = 0; j < nj; ++j) s += std::max(0.0f, gold.weights[v * nj + j]);
  std::vector<float> row;
  for (const std::string& n : names) {
    const size_t j = size_t(std::find(gold.joint_names.begin(), gold.joint_names.end(), n) - gold.joint_names.begin());
    row.push_back(float(std::max(0.0f, gold.weights[v * nj + j]) / s));
  }
  return row;
}

TEST(BakeFromFace, TheBakedMaskleKeepsTheGoldRig) {
  const SkinnedMesh& gold = neutral_gold().gold;
  const MarkerIndices& markers = neutral_gold().markers;
  const Maskle& m = baked_neutral();
  EXPECT_NO_THROW(validate_maskle(m, "baked.glb")) << "the baked Maskle satisfies the asset's invariants";
  EXPECT_EQ(m.name, "baked") << "the bake names the Maskle as asked";
  EXPECT_GT(m.vertex_count(), 100u) << "a mask region was cut";
  EXPECT_LT(m.vertex_count(), gold.mesh.positions.size()) << "the region is part of the face, not all of it";

  // Joints: the gold's, the root first (the gold's root is its joint 0, so the same order).
  ASSERT_EQ(gold.joint_parents[0], -1) << "this test assumes the gold's root is its first joint";
  EXPECT_EQ(m.joint_names, gold.joint_names) << "joint names and order of the gold";
  EXPECT_EQ(m.joint_parents, gold.joint_parents) << "joint hierarchy of the gold";

  // Landmarks: the marker vertices of the gold face.
  for (int k = 0; k < marker_count; ++k)
    EXPECT_TRUE(m.positions[m.landmarks[k]] == gold.mesh.positions[markers[k]])
        << "landmark " << marker_names()[k] << " is not the gold's marker vertex";

  // Anchors: re-created on the baked mask itself, the joints are the gold joints.
  const std::vector<glm::vec3> joints = recreate_joints(m, m.positions, mask_size(m));
  ASSERT_EQ(joints.size(), gold.joint_positions.size()) << "one recreated joint per gold joint";
  for (size_t j = 0; j < joints.size(); ++j)
    EXPECT_LT(glm::length(joints[j] - gold.joint_positions[j]), 1e-6f) << "joint " << m.joint_names[j];

  // Weights: every mask vertex is a gold vertex (same position) and carries its gold row exactly.
  std::map<std::tuple<float, float, float>, uint32_t> gold_vertex;
  for (uint32_t v = 0; v < gold.mesh.positions.size(); ++v) {
    const glm::vec3& p = gold.mesh.positions[v];
    gold_vertex.emplace(std::make_tuple(p.x, p.y, p.z), v);
  }
  const uint32_t nj = m.joint_count();
  int bad_rows = 0;
  for (uint32_t v = 0; v < m.vertex_count(); ++v) {
    const glm::vec3& p = m.positions[v];
    auto it = gold_vertex.find(std::make_tuple(p.x, p.y, p.z));
    ASSERT_NE(it, gold_vertex.end()) << "mask vertex " << v << " is not a vertex of the gold face";
    const std::vector<float> want = gold_row(gold, it->second, m.joint_names);
    for (uint32_t j = 0; j < nj; ++j)
      if (std::abs(m.weight(v, j) - want[j]) > 1e-6f) {
        if (++bad_rows <= 5)
          ADD_FAILURE() << "mask vertex " << v << " (gold vertex " << it->second << "): weight of " << m.joint_names[j]
                        << " is " << m.weight(v, j) << ", the gold's " << want[j];
        break;
      }
  }
  EXPECT_EQ(bad_rows, 0) << "mask vertices whose weights differ from the gold's";

  // Every vertex with a facial weight is in the mask (the region is cut around the rig).
  uint32_t facial = 0;
  for (uint32_t v = 0; v < gold.mesh.positions.size(); ++v) {
    const std::vector<float> row = gold_row(gold, v, m.joint_names);
    if (std::any_of(row.begin() + 1, row.end(), [](float w) { return w > 0.0f; })) ++facial;
  }
  EXPECT_GE(m.vertex_count(), facial) << "at least every facially weighted vertex";

  // Tongue: mask vertices behind the mouth slit.
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = m.positions[m.landmarks[k]];
  const FaceFrame f = face_frame(lm);
  const glm::vec3 slit = 0.5f * (lm[upper_lip_bottom] + lm[lower_lip_top]);
  EXPECT_FALSE(m.tongue.empty()) << "the mouth interior of the example is the tongue";
  for (uint32_t v : m.tongue)
    EXPECT_LT(glm::dot(m.positions[v] - slit, f.z), 0.0f) << "tongue vertex " << v << " behind the slit";
}

TEST(BakeFromFace, MoreMarginRingsCutALargerMask) {
  const Gold& g = neutral_gold();
  BakeOptions one;
  one.margin_rings = 1;
  one.name = "tight";
  const Maskle tight = bake_from_face(g.gold, g.markers, one, "gold.glb");
  EXPECT_EQ(tight.name, "tight") << "the bake names the Maskle as asked";
  EXPECT_NO_THROW(validate_maskle(tight, "tight.glb")) << "the one-ring Maskle satisfies the asset's invariants";
  EXPECT_LT(tight.vertex_count(), baked_neutral().vertex_count())
      << "one ring: fewer vertices than the default 2 rings";
}

TEST(BakeFromFace, AGoldWithoutARootJointIsAnInputError) {
  SkinnedMesh gold = neutral_gold().gold;
  for (int& p : gold.joint_parents) p = 0;  // every joint a child: no root
  try {
    bake_from_face(gold, neutral_gold().markers, BakeOptions{}, "gold.glb");
    ADD_FAILURE() << "baked a skin without a root joint";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << "a skin without a root joint is an input error";
    EXPECT_EQ(e.file(), "gold.glb") << "the error names the gold file";
    EXPECT_EQ(e.field(), "skins") << "the error names the skins field";
  }
}

// The natural round trip: bake a Maskle from the gold rig, fit it onto the same face with the
// default method and score the result against that gold: the rig comes back.
TEST(BakeFromFace, FittingTheBakedMaskleOntoItsFaceReproducesTheGold) {
  const SkinnedMesh& gold = neutral_gold().gold;
  const FaceScene face = load_face(example + "/face.glb");
  ASSERT_EQ(face.mesh.positions.size(), gold.mesh.positions.size()) << "the example face is the gold's own mesh";
  const FitResult r =
      fit_face(face.mesh, face.path, neutral_gold().markers, baked_neutral(), fit_options_for(Method::maskle));
  SkinnedMesh result;
  result.mesh = face.mesh;
  result.joint_names = r.rig.joint_names;
  result.weights = r.dense_weights;
  const CompareResult c = compare_skins(gold, result, "gold.glb", "result");
  EXPECT_TRUE(c.missing_joints.empty()) << "every facial joint is in the result";
  EXPECT_LT(c.mean_percent, 0.02) << "facial mean error of the round trip, in %; measured 0.0021";
  EXPECT_GT(c.dominant_agreement, 0.999) << "share of vertices with the gold's dominant bone; measured 1 (all)";
  // The re-created joints are the gold joints.
  for (size_t j = 0; j < r.rig.joint_names.size(); ++j) {
    const auto g = std::find(gold.joint_names.begin(), gold.joint_names.end(), r.rig.joint_names[j]);
    ASSERT_NE(g, gold.joint_names.end()) << r.rig.joint_names[j];
    EXPECT_LT(glm::length(r.rig.joint_positions[j] - gold.joint_positions[g - gold.joint_names.begin()]), 1e-4f)
        << "joint " << r.rig.joint_names[j] << " of the round trip, in metres; measured at most 5.7e-6 (the root)";
  }
}

}  // namespace
}  // namespace maskle
