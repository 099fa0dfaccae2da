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

#include "helpers.h"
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

// Two faces made in code for bake_average: a smooth height field (grid spacing 0.025, the ten
// markers on grid vertices), the second the first moved by a similarity, each with known weights
// of the joints "a" (a hat around the mouth) and "b" (a hat around the left eye).
constexpr int grid_nx = 48, grid_ny = 52;
constexpr float grid_x0 = -0.6f, grid_y0 = -0.4f, grid_step = 0.025f;

uint32_t grid_vertex(float x, float y) {
  return uint32_t(std::lround((y - grid_y0) / grid_step) * (grid_nx + 1) + std::lround((x - grid_x0) / grid_step));
}

float hat(const glm::vec3& p, float cx, float cy, float radius) {
  return std::max(0.0f, 1.0f - glm::length(glm::vec2(p.x - cx, p.y - cy)) / radius);
}

struct SyntheticFace {
  SkinnedMesh gold;
  TriMesh face;
  MarkerIndices markers;
};

// Weights: a = a_scale * hat(mouth), b = b_scale * hat(left eye), rest the remainder. Joints in
// the face's frame before `move`; the whole face (mesh, normals, joints) is then moved by `move`.
SyntheticFace synthetic_face(float a_scale, float b_scale, const std::vector<glm::vec3>& joints,
                             const glm::mat4& move) {
  SyntheticFace f;
  TriMesh m =
      test::grid(grid_nx, grid_ny, grid_x0, grid_x0 + grid_nx * grid_step, grid_y0, grid_y0 + grid_ny * grid_step);
  for (glm::vec3& p : m.positions) p.z = 0.15f * std::exp(-(p.x * p.x) / 0.2f) + 0.05f * std::cos(3.0f * p.y);
  f.markers[mouth_corner_left] = grid_vertex(0.25f, 0.0f);
  f.markers[mouth_corner_right] = grid_vertex(-0.25f, 0.0f);
  f.markers[upper_lip_top] = grid_vertex(0.0f, 0.1f);
  f.markers[upper_lip_bottom] = grid_vertex(0.0f, 0.025f);
  f.markers[lower_lip_top] = grid_vertex(0.0f, -0.025f);
  f.markers[lower_lip_bottom] = grid_vertex(0.0f, -0.1f);
  f.markers[eye_left_inner] = grid_vertex(0.2f, 0.7f);
  f.markers[eye_left_outer] = grid_vertex(0.45f, 0.7f);
  f.markers[eye_right_inner] = grid_vertex(-0.2f, 0.7f);
  f.markers[eye_right_outer] = grid_vertex(-0.45f, 0.7f);
  f.gold.joint_names = {"rest", "a", "b"};
  f.gold.joint_parents = {-1, 0, 0};
  for (const glm::vec3& p : m.positions) {
    const float a = a_scale * hat(p, 0.0f, 0.0f, 0.3f), b = b_scale * hat(p, 0.3f, 0.7f, 0.2f);
    f.gold.weights.insert(f.gold.weights.end(), {1.0f - a - b, a, b});
  }
  m.positions = test::transformed(move, m.positions);
  m.normals = vertex_normals(m.positions, m.triangles);
  f.gold.mesh = m;
  f.face = m;
  f.gold.joint_positions = test::transformed(move, joints);
  return f;
}

const std::vector<glm::vec3> joints_first = {{0.0f, 0.3f, -0.3f}, {0.0f, 0.0f, 0.15f}, {0.3f, 0.7f, 0.05f}};
const std::vector<glm::vec3> joints_second = {{0.0f, 0.3f, -0.3f}, {0.0f, 0.02f, 0.15f}, {0.3f, 0.74f, 0.05f}};

BakeFace bake_face(SyntheticFace f, const std::string& file) {
  BakeFace b;
  b.gold = std::move(f.gold);
  b.face = std::move(f.face);
  b.markers = f.markers;
  b.file = file;
  return b;
}

TEST(BakeAverage, TheWeightsAndJointsAreTheMeanOverTheFaces) {
  const SyntheticFace first = synthetic_face(1.0f, 0.0f, joints_first, glm::mat4(1.0f));
  const Maskle base = bake_from_face(first.gold, first.markers, BakeOptions{}, "first.glb");
  const Maskle m =
      bake_average(base, {bake_face(synthetic_face(0.5f, 0.6f, joints_second, test::similarity()), "second.glb")},
                   fit_options_for(Method::maskle));
  EXPECT_NO_THROW(validate_maskle(m, "averaged.glb")) << "the averaged Maskle satisfies the asset's invariants";
  EXPECT_EQ(m.positions, base.positions) << "the mask is the first face's";
  EXPECT_EQ(m.faces, base.faces) << "the polygons are the first face's";
  EXPECT_EQ(m.landmarks, base.landmarks) << "the landmarks are the first face's";
  EXPECT_EQ(m.joint_names, base.joint_names) << "the joints are the first face's";
  EXPECT_EQ(m.joint_parents, base.joint_parents) << "the joint tree is the first face's";
  // Mean of (1, 0) and (0.5, 0.6) times the hats, at the same place of the two faces.
  float worst_a = 0.0f, worst_b = 0.0f;
  for (uint32_t v = 0; v < m.vertex_count(); ++v) {
    const glm::vec3& p = base.positions[v];
    worst_a = std::max(worst_a, std::abs(m.weight(v, 1) - 0.75f * hat(p, 0.0f, 0.0f, 0.3f)));
    worst_b = std::max(worst_b, std::abs(m.weight(v, 2) - 0.3f * hat(p, 0.3f, 0.7f, 0.2f)));
  }
  // The second face is the first's shape moved: the fit lays the mask onto the same places.
  EXPECT_LT(worst_a, 1e-4f) << "joint a: the mean of the two faces' weights at each mask vertex; measured 9e-8";
  EXPECT_LT(worst_b, 1e-4f) << "joint b: only the second face weights it, half its weight; measured 7e-8";
  const std::vector<glm::vec3> joints = recreate_joints(m, m.positions, mask_size(m));
  for (size_t j = 0; j < joints.size(); ++j)
    EXPECT_LT(glm::length(joints[j] - 0.5f * (joints_first[j] + joints_second[j])), 1e-5f)
        << "joint " << m.joint_names[j]
        << ": the mean of the two faces' joints in the first face's frame; measured at most 4.4e-7";
}

TEST(BakeAverage, NoMoreFacesIsTheOneFaceBake) {
  const SyntheticFace first = synthetic_face(1.0f, 0.3f, joints_first, glm::mat4(1.0f));
  const Maskle base = bake_from_face(first.gold, first.markers, BakeOptions{}, "first.glb");
  const Maskle m = bake_average(base, {}, fit_options_for(Method::maskle));
  EXPECT_EQ(m.positions, base.positions) << "positions of the one-face bake";
  EXPECT_EQ(m.weights, base.weights) << "weights of the one-face bake, to the bit";
  EXPECT_EQ(m.faces, base.faces) << "faces of the one-face bake";
  EXPECT_EQ(m.tongue, base.tongue) << "tongue of the one-face bake";
  ASSERT_EQ(m.anchors.size(), base.anchors.size()) << "anchors of the one-face bake";
  for (size_t j = 0; j < m.anchors.size(); ++j) {
    EXPECT_EQ(m.anchors[j].triangle, base.anchors[j].triangle) << "anchor triangle of joint " << j;
    EXPECT_EQ(m.anchors[j].barycentric, base.anchors[j].barycentric) << "anchor barycentric of joint " << j;
    EXPECT_EQ(m.anchors[j].offset, base.anchors[j].offset) << "anchor offset of joint " << j;
  }
}

TEST(BakeAverage, AFaceWithOtherJointsIsAnInputError) {
  const SyntheticFace first = synthetic_face(1.0f, 0.3f, joints_first, glm::mat4(1.0f));
  const Maskle base = bake_from_face(first.gold, first.markers, BakeOptions{}, "first.glb");
  SyntheticFace second = synthetic_face(1.0f, 0.3f, joints_first, glm::mat4(1.0f));
  second.gold.joint_names[2] = "c";
  try {
    bake_average(base, {bake_face(second, "second.glb")}, fit_options_for(Method::maskle));
    ADD_FAILURE() << "averaged a face whose joints are not the first face's";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << "other joints are an input error";
    EXPECT_EQ(e.file(), "second.glb") << "the error names the face with the other joints";
    EXPECT_EQ(e.field(), "skins") << "the error names the skins field";
  }
}

}  // namespace
}  // namespace maskle
