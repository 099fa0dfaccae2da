// Tests of faces that already have a skin and of rigid bindings (src/gltf/skin.cpp,
// rig_merge.cpp): the skinned face is read in its rest pose, the facial joints are merged into
// the existing skin under a parent joint whose weights they are carved out of (the body's
// weights, morph targets and node untouched), --parent-joint, and --bind.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// Existing skins, --bind
// ================================================================================================

// A body skin for the quad: joints "spine" (root, at the origin), "head" (translation (0, 0.5, 0)),
// "arm_l", "arm_r"; every vertex 0.25 spine + 0.75 head, except vertex 3: 0.1 spine, 0.5 arm_l,
// 0.4 head. The inverse bind matrices move the mesh up by 2; with `node_transform` the face node
// also has a translation, which skinning ignores.
Gltf skinned_quad(bool node_transform = false) {
  Gltf g;
  json prim = quad_primitive(g);
  std::vector<uint8_t> joints = {0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 2, 1, 0};
  std::vector<float> weights = {0.25f, 0.75f, 0, 0, 0.25f, 0.75f, 0, 0, 0.25f, 0.75f, 0, 0, 0.1f, 0.5f, 0.4f, 0};
  prim["attributes"]["JOINTS_0"] = g.accessor(bytes_of(joints), kUByte, "VEC4", 4);
  prim["attributes"]["WEIGHTS_0"] = g.accessor(bytes_of(weights), kFloat, "VEC4", 4);
  prim["targets"] = {{{"POSITION", g.positions(std::vector<float>(12, 0.125f))}}};
  json node = {{"skin", 0}};
  if (node_transform) node["translation"] = {7, 7, 7};
  g.mesh_node("face", {prim}, node);
  g.doc["meshes"][0]["weights"] = {0.0};
  g.doc["nodes"].push_back({{"name", "spine"}, {"children", {2, 3, 4}}});
  g.doc["nodes"].push_back({{"name", "head"}, {"translation", {0, 0.5, 0}}});
  g.doc["nodes"].push_back({{"name", "arm_l"}, {"translation", {0.5, 0, 0}}});
  g.doc["nodes"].push_back({{"name", "arm_r"}, {"translation", {-0.5, 0, 0}}});
  g.doc["scenes"][0]["nodes"].push_back(1);
  // IBM_j = inverse(world_j) * T(0, 2, 0): every joint binds the mesh 2 up.
  std::vector<float> ibm;
  for (glm::vec3 t : {glm::vec3(0), glm::vec3(0, 0.5f, 0), glm::vec3(0.5f, 0, 0), glm::vec3(-0.5f, 0, 0)}) {
    glm::mat4 m(1.0f);
    m[3] = glm::vec4(-t + glm::vec3(0, 2, 0), 1.0f);
    ibm.insert(ibm.end(), glm::value_ptr(m), glm::value_ptr(m) + 16);
  }
  g.doc["skins"] = {{{"joints", {1, 2, 3, 4}}, {"inverseBindMatrices", g.accessor(bytes_of(ibm), kFloat, "MAT4", 4)}}};
  return g;
}

// A rig like the Maskle's: root "rest", "jaw" under it, "lip" under jaw. Facial fractions: vertex 0
// none, vertex 1 jaw 0.4, vertices 2 and 3 jaw 0.3 + lip 0.2 (the root takes the rest).
FaceRig facial_rig(const FaceScene& f) {
  FaceRig rig;
  rig.joint_names = {"rest", "jaw", "lip"};
  rig.joint_parents = {-1, 0, 1};
  rig.joint_positions = {glm::vec3(0, 2.5f, -0.1f), glm::vec3(0.5f, 2.2f, 0), glm::vec3(0.5f, 2.0f, 0.05f)};
  rig.joints = {{0, 0, 0, 0}, {0, 1, 0, 0}, {0, 1, 2, 0}, {0, 1, 2, 0}};
  rig.weights = {{1, 0, 0, 0}, {0.6f, 0.4f, 0, 0}, {0.5f, 0.3f, 0.2f, 0}, {0.5f, 0.3f, 0.2f, 0}};
  EXPECT_EQ(f.mesh.positions.size(), 4u) << "facial_rig is made for the 4-vertex quad";
  return rig;
}

TEST(GltfIo, SkinnedFaceIsReadInItsRestPose) {
  const std::string p = tmp_path("skinned_face.glb");
  skinned_quad(true).write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.skin, 0) << "the face's skin";
  EXPECT_EQ(f.skin_joint_names, (std::vector<std::string>{"spine", "head", "arm_l", "arm_r"})) << "its joints";
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(f.mesh.positions[i] - glm::vec3(kQuad[3 * i], kQuad[3 * i + 1] + 2, kQuad[3 * i + 2])), 1e-6f)
        << "vertex " << i << ": joints x inverse bind matrices (2 up), the node's translation ignored";
}

TEST(GltfIo, ExistingSkinKeepsTheBodyAndCarvesTheParent) {
  const std::string in = tmp_path("merge_in.glb");
  skinned_quad().write_glb(in);
  const std::string before = read_file(in);
  FaceScene f = load_face(in);
  const FaceRig rig = facial_rig(f);
  const std::string out = tmp_path("merge_out.glb");
  RigWriteReport r = write_rigged_face(f, rig, out, RigWriteOptions{});
  EXPECT_EQ(r.parent_joint, "head") << "head dominates where the facial weights are";
  ASSERT_FALSE(r.warnings.empty()) << "the chosen parent is reported";
  EXPECT_NE(r.warnings[0].find("'head'"), std::string::npos) << r.warnings[0];
  EXPECT_EQ(read_file(in), before) << "the input is not modified";
  SkinnedMesh s = load_skinned(out, 4);
  ASSERT_EQ(s.joint_names, (std::vector<std::string>{"spine", "head", "arm_l", "arm_r", "jaw", "lip"}))
      << "body joints kept in order, facial joints appended (the Maskle root is 'head')";
  EXPECT_EQ(s.joint_parents[4], 1) << "jaw under head";
  EXPECT_EQ(s.joint_parents[5], 4) << "lip under jaw";
  EXPECT_LT(glm::length(s.joint_positions[4] - rig.joint_positions[1]), 1e-6f) << "jaw at its fitted position";
  EXPECT_LT(glm::length(s.joint_positions[5] - rig.joint_positions[2]), 1e-6f) << "lip at its fitted position";
  const float want[4][6] = {{0.25f, 0.75f, 0, 0, 0, 0},
                            {0.25f, 0.75f * 0.6f, 0, 0, 0.75f * 0.4f, 0},
                            {0.25f, 0.75f * 0.5f, 0, 0, 0.75f * 0.3f, 0.75f * 0.2f},
                            // spine, arm_l, head + 2 facial joints: one free slot; the lighter
                            // facial joint (lip) returns to head.
                            {0.1f, 0.4f * 0.5f + 0.4f * 0.2f, 0.5f, 0, 0.4f * 0.3f, 0}};
  for (size_t v = 0; v < 4; ++v) {
    float sum = 0.0f;
    for (size_t j = 0; j < 6; ++j) {
      EXPECT_NEAR(s.weights[v * 6 + j], want[v][j], 1e-6f) << "vertex " << v << " joint " << s.joint_names[j];
      sum += s.weights[v * 6 + j];
    }
    EXPECT_NEAR(sum, 1.0f, 1e-6f) << "vertex " << v << " sums to 1";
  }
  EXPECT_EQ(s.weights[0 * 6 + 0], 0.25f) << "body joint weights are copied exactly";
  EXPECT_EQ(s.weights[3 * 6 + 2], 0.5f) << "body joint weights are copied exactly";
  EXPECT_EQ(r.dropped_influences, 1u) << "the 5th influence of vertex 3";
  // The rest pose is unchanged: the new joints bind the mesh as head does.
  FaceScene back = load_face(out);
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(back.mesh.positions[i] - f.mesh.positions[i]), 1e-5f) << "rest pose of vertex " << i;
  // Morph targets and the node are untouched.
  Glb glb = read_glb(out);
  const json& prim = glb.doc["meshes"][0]["primitives"][0];
  ASSERT_EQ(prim["targets"].size(), 1u) << "the morph target is kept";
  Glb orig = read_glb(in);
  const int ta = prim["targets"][0]["POSITION"], oa = orig.doc["meshes"][0]["primitives"][0]["targets"][0]["POSITION"];
  auto accessor_bytes = [](const Glb& g, int a) {
    const json& bv = g.doc["bufferViews"][g.doc["accessors"][a]["bufferView"].get<int>()];
    return g.bin.substr(bv.value("byteOffset", 0), bv["byteLength"].get<size_t>());
  };
  EXPECT_EQ(accessor_bytes(glb, ta), accessor_bytes(orig, oa)) << "morph target deltas byte-identical";
  EXPECT_EQ(glb.doc["meshes"][0]["weights"], orig.doc["meshes"][0]["weights"]) << "default morph weights kept";
  EXPECT_EQ(glb.doc["nodes"][0]["translation"], orig.doc["nodes"][0]["translation"]) << "face node untouched";
  EXPECT_EQ(glb.doc["skins"].size(), 1u) << "the existing skin is extended, no second skin";
  EXPECT_VALID(out);
}

TEST(GltfIo, ExistingSkinParentJointOption) {
  const std::string in = tmp_path("merge_parent.glb");
  skinned_quad().write_glb(in);
  FaceScene f = load_face(in);
  RigWriteOptions o;
  o.parent_joint = "spine";
  RigWriteReport r = write_rigged_face(f, facial_rig(f), tmp_path("merge_spine.glb"), o);
  EXPECT_EQ(r.parent_joint, "spine") << "the parent joint given in the options";
  for (const std::string& w : r.warnings)
    EXPECT_EQ(w.find("dominates"), std::string::npos) << "a chosen parent is not a warning: " << w;
  EXPECT_EQ(r.dropped_influences, 1u) << "vertex 3 (spine, arm_l, head + jaw, lip): lip dropped";
  SkinnedMesh s = load_skinned(tmp_path("merge_spine.glb"), 4);
  EXPECT_EQ(s.joint_parents[4], 0) << "jaw under spine";
  EXPECT_NEAR(s.weights[1 * 6 + 0], 0.25f * 0.6f, 1e-6f) << "spine's share carved";
  EXPECT_NEAR(s.weights[1 * 6 + 1], 0.75f, 1e-6f) << "head unchanged";
  EXPECT_NEAR(s.weights[1 * 6 + 4], 0.25f * 0.4f, 1e-6f) << "jaw = spine x 0.4";
  o.parent_joint = "neck";
  Error e =
      error_of([&] { write_rigged_face(f, facial_rig(f), tmp_path("merge_neck.glb"), o); }, "unknown parent joint");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
  EXPECT_EQ(e.field(), "--parent-joint") << e.what();
  EXPECT_NE(std::string(e.what()).find("'head'"), std::string::npos) << "lists the joints: " << e.what();
  EXPECT_FALSE(exists(tmp_path("merge_neck.glb"))) << "no output";
  const std::string plain = tmp_path("merge_plain.glb");
  quad_gltf().write_glb(plain);
  FaceScene q = load_face(plain);
  e = error_of([&] { write_rigged_face(q, test_rig(q, 1), tmp_path("merge_plain_out.glb"), o); },
               "--parent-joint without a skin");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
}

TEST(GltfIo, BindMeshRigidlyToAJoint) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  const float s = std::sqrt(0.5f);
  g.mesh_node("eye", {quad_primitive(g)},
              {{"translation", {0.3, 0.6, 0.1}}, {"rotation", {0, s, 0, s}}, {"scale", {0.1, 0.1, 0.1}}});
  const std::string in = tmp_path("bind_in.glb");
  g.write_glb(in);
  FaceScene f = load_face(in, {"face"});
  const FaceScene eye_before = load_face(in, {"eye"});
  FaceRig rig = test_rig(f, 2);
  RigWriteOptions o;
  o.bind = {{"eye", "joint1"}};
  const std::string out = tmp_path("bind_out.glb");
  write_rigged_face(f, rig, out, o);
  Glb glb = read_glb(out);
  int joint1 = -1;
  for (size_t i = 0; i < glb.doc["nodes"].size(); ++i)
    if (glb.doc["nodes"][i].value("name", "") == "joint1") joint1 = int(i);
  ASSERT_GE(joint1, 0) << "the output has a node named joint1";
  ASSERT_TRUE(glb.doc["nodes"][joint1].contains("children")) << "the eye's node is a child of joint1";
  EXPECT_EQ(glb.doc["nodes"][joint1]["children"][0], 1) << "node 1 (eye)";
  for (const json& n : glb.doc["scenes"][0]["nodes"]) EXPECT_NE(n, 1) << "no longer a scene root";
  const FaceScene eye_after = load_face(out, {"eye"});
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(eye_after.mesh.positions[i] - eye_before.mesh.positions[i]), 1e-6f)
        << "eye vertex " << i << " stays put";
  EXPECT_VALID(out);
  for (auto [bind, what] :
       {std::make_pair(std::make_pair(std::string("nose"), std::string("joint1")), "unknown mesh"),
        std::make_pair(std::make_pair(std::string("eye"), std::string("nope")), "unknown joint"),
        std::make_pair(std::make_pair(std::string("face"), std::string("joint1")), "the face mesh")}) {
    o.bind = {bind};
    Error e = error_of([&] { write_rigged_face(f, rig, tmp_path("bind_bad.glb"), o); }, what);
    EXPECT_EQ(e.code(), ExitCode::usage) << what << ": " << e.what();
    EXPECT_NE(e.field().find("--bind"), std::string::npos) << what << ": " << e.what();
    EXPECT_FALSE(exists(tmp_path("bind_bad.glb"))) << what << ": no output";
  }
}

}  // namespace
}  // namespace maskle::gltf_test
