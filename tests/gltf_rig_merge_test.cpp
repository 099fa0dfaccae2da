// Tests of faces that already have a skin and of rigid bindings (src/gltf/skin.cpp,
// rig_merge.cpp, existing_joints.cpp): the skinned face is read in its rest pose, the facial
// joints are merged into the existing skin under a parent joint whose weights they are carved out
// of (the body's weights, morph targets and node untouched), --parent-joint, --bind, and joints
// named like the rig's replaced (re-rigging).
#include <gtest/gtest.h>

#include <algorithm>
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

// ================================================================================================
// Re-rigging: joints named like the rig's are replaced (replace_existing_joints)
// ================================================================================================

// Names of the nodes of a written GLB.
std::vector<std::string> node_names(const std::string& path) {
  const Glb glb = read_glb(path);
  std::vector<std::string> names;
  for (const json& n : glb.doc["nodes"]) names.push_back(n.value("name", ""));
  return names;
}

TEST(GltfIo, RiggedOutputRiggedAgainGivesTheSameRig) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  const float s = std::sqrt(0.5f);
  g.mesh_node("eye", {quad_primitive(g)},
              {{"translation", {0.3, 0.6, 0.1}}, {"rotation", {0, s, 0, s}}, {"scale", {0.1, 0.1, 0.1}}});
  const std::string in = tmp_path("rerig_in.glb"), once = tmp_path("rerig_once.glb"),
                    twice = tmp_path("rerig_twice.glb");
  g.write_glb(in);
  RigWriteOptions o;
  o.bind = {{"eye", "joint1"}};
  FaceScene f = load_face(in, {"face"});
  const FaceRig rig = test_rig(f, 2);
  write_rigged_face(f, rig, once, o);

  FaceScene r = load_face(once, {"face"});
  ASSERT_EQ(r.skin, 0) << "the rigged output has a skin";
  Error e = error_of([&] { write_rigged_face(r, rig, tmp_path("rerig_dup.glb"), o); }, "rig joints already there");
  EXPECT_EQ(e.code(), ExitCode::input) << "writing over joints of the same names is refused: " << e.what();
  EXPECT_NE(std::string(e.what()).find("'rest'"), std::string::npos) << "names the joint: " << e.what();
  EXPECT_FALSE(exists(tmp_path("rerig_dup.glb"))) << "no output";
  e = error_of([&] { replace_existing_joints(r, rig.joint_names, ExistingJoints::error); }, "error mode");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_EQ(e.file(), once) << "names the file: " << e.what();
  EXPECT_EQ(e.field().rfind("nodes[", 0), 0u) << "names the joint's node: " << e.what();
  EXPECT_NE(std::string(e.what()).find("'rest'"), std::string::npos) << "names the joint: " << e.what();
  EXPECT_EQ(r.skin, 0) << "error mode leaves the face as it was";

  const std::vector<std::string> replaced = replace_existing_joints(r, rig.joint_names);
  EXPECT_EQ(replaced, rig.joint_names) << "every joint of the skin is one of the rig's";
  EXPECT_EQ(r.skin, -1) << "the skin had nothing else: the face has no skin any more";
  EXPECT_TRUE(r.skin_joint_names.empty()) << "no skin joints";
  ASSERT_FALSE(r.warnings.empty()) << "the replacement is reported";
  for (const std::string& name : rig.joint_names)
    EXPECT_NE(r.warnings.back().find("'" + name + "'"), std::string::npos)
        << "names " << name << ": " << r.warnings.back();
  ASSERT_EQ(r.mesh.positions.size(), f.mesh.positions.size()) << "same vertices";
  for (size_t i = 0; i < f.mesh.positions.size(); ++i)
    EXPECT_EQ(r.mesh.positions[i], f.mesh.positions[i]) << "vertex " << i << " exactly where the fit saw it first";
  EXPECT_EQ(r.mesh.normals, f.mesh.normals) << "normals as before";
  write_rigged_face(r, rig, twice, o);

  SkinnedMesh a = load_skinned(once, 4), b = load_skinned(twice, 4);
  EXPECT_EQ(b.joint_names, a.joint_names) << "the rig's joints once, as in the first output";
  EXPECT_EQ(b.joint_parents, a.joint_parents) << "same hierarchy";
  EXPECT_EQ(b.weights, a.weights) << "same weights, to the float";
  EXPECT_EQ(b.joint_positions, a.joint_positions) << "same joint positions";
  EXPECT_EQ(node_names(twice), node_names(once)) << "no node left over from the first rig";
  EXPECT_EQ(node_names(once), (std::vector<std::string>{"face", "eye", "rest", "joint1", "joint2"}))
      << "the nodes of the first output";
  const FaceScene eye_once = load_face(once, {"eye"}), eye_twice = load_face(twice, {"eye"});
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(eye_twice.mesh.positions[i] - eye_once.mesh.positions[i]), 1e-6f)
        << "eye vertex " << i << ": re-parented off the old joint1 and bound to the new one, world kept";
  EXPECT_VALID(twice);
}

// The quad skinned to a body with teeth: spine (root, origin) -> head (0, 0.5, 0) -> teeth, and
// arm_l (0.5, 0, 0). With `jaw`, a body joint named like the Maskle's sits between head and teeth
// (translation (0, -0.25, 0)) and takes 0.25 of head's 0.75 on vertex 0; without it, teeth hangs
// under head at the same place and head keeps 0.75. Every joint binds the mesh 2 up.
Gltf body_with_teeth(bool jaw) {
  Gltf g;
  json prim = quad_primitive(g);
  // Skin joints: 0 spine, 1 head, 2 arm_l, 3 teeth, 4 jaw.
  std::vector<uint8_t> joints = {0, 1, uint8_t(jaw ? 4 : 0), 0, 0, 1, 0, 0, 0, 1, 3, 0, 0, 2, 1, 0};
  std::vector<float> weights = {
      0.25f, jaw ? 0.5f : 0.75f, jaw ? 0.25f : 0.0f, 0, 0.25f, 0.75f, 0, 0, 0.25f, 0.5f, 0.25f, 0, 0.1f, 0.5f, 0.4f, 0};
  prim["attributes"]["JOINTS_0"] = g.accessor(bytes_of(joints), kUByte, "VEC4", 4);
  prim["attributes"]["WEIGHTS_0"] = g.accessor(bytes_of(weights), kFloat, "VEC4", 4);
  g.mesh_node("face", {prim}, {{"skin", 0}});
  g.doc["nodes"].push_back({{"name", "spine"}, {"children", {2, 3}}});
  g.doc["nodes"].push_back({{"name", "head"}, {"translation", {0, 0.5, 0}}, {"children", {jaw ? 5 : 4}}});
  g.doc["nodes"].push_back({{"name", "arm_l"}, {"translation", {0.5, 0, 0}}});
  g.doc["nodes"].push_back({{"name", "teeth"}, {"translation", {0, jaw ? 0.0 : -0.25, 0.125}}});
  if (jaw) g.doc["nodes"].push_back({{"name", "jaw"}, {"translation", {0, -0.25, 0}}, {"children", {4}}});
  g.doc["scenes"][0]["nodes"].push_back(1);
  std::vector<glm::vec3> world = {glm::vec3(0), glm::vec3(0, 0.5f, 0), glm::vec3(0.5f, 0, 0),
                                  glm::vec3(0, 0.25f, 0.125f)};
  if (jaw) world.push_back(glm::vec3(0, 0.25f, 0));
  std::vector<float> ibm;
  for (glm::vec3 t : world) {
    glm::mat4 m(1.0f);
    m[3] = glm::vec4(-t + glm::vec3(0, 2, 0), 1.0f);
    ibm.insert(ibm.end(), glm::value_ptr(m), glm::value_ptr(m) + 16);
  }
  json skin_joints = jaw ? json{1, 2, 3, 4, 5} : json{1, 2, 3, 4};
  g.doc["skins"] = {{{"joints", skin_joints},
                     {"skeleton", 1},
                     {"inverseBindMatrices", g.accessor(bytes_of(ibm), kFloat, "MAT4", world.size())}}};
  return g;
}

TEST(GltfIo, BodyJointNamedLikeTheMasklesIsReplaced) {
  const std::string with = tmp_path("jaw_body.glb"), without = tmp_path("jawless_body.glb");
  body_with_teeth(true).write_glb(with);
  body_with_teeth(false).write_glb(without);
  FaceScene plain = load_face(without), f = load_face(with);
  const FaceRig rig = facial_rig(plain);  // rest, jaw, lip
  const std::vector<std::string> replaced = replace_existing_joints(f, rig.joint_names);
  EXPECT_EQ(replaced, std::vector<std::string>{"jaw"}) << "the body's jaw, nothing else";
  EXPECT_EQ(f.skin_joint_names, (std::vector<std::string>{"spine", "head", "arm_l", "teeth"}))
      << "jaw left the skin, the other joints stay in order";
  ASSERT_FALSE(f.warnings.empty()) << "the replacement is reported";
  EXPECT_NE(f.warnings.back().find("'jaw'"), std::string::npos) << "names jaw: " << f.warnings.back();
  EXPECT_NE(f.warnings.back().find("'head'"), std::string::npos)
      << "names where its weight went: " << f.warnings.back();
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(f.mesh.positions[i], plain.mesh.positions[i]) << "rest pose of vertex " << i;

  const std::string out = tmp_path("jaw_body_out.glb"), ref = tmp_path("jawless_body_out.glb");
  RigWriteReport r = write_rigged_face(f, rig, out, RigWriteOptions{});
  write_rigged_face(plain, rig, ref, RigWriteOptions{});
  EXPECT_EQ(r.parent_joint, "head") << "the facial joints go under head, not under a Maskle joint";
  SkinnedMesh a = load_skinned(out, 4), b = load_skinned(ref, 4);
  EXPECT_EQ(a.joint_names, (std::vector<std::string>{"spine", "head", "arm_l", "teeth", "jaw", "lip"}))
      << "one jaw: the new one";
  EXPECT_EQ(a.joint_names, b.joint_names) << "as rigging the body that never had a jaw";
  EXPECT_EQ(a.joint_parents, b.joint_parents) << "teeth now under head, as in the body without a jaw";
  EXPECT_EQ(a.weights, b.weights) << "jaw's weight returned to head, then the same merge: the same weights";
  EXPECT_EQ(a.weights[2 * 6 + 3], 0.25f) << "teeth keeps its weight";
  EXPECT_EQ(a.joint_positions[3], glm::vec3(0, 0.25f, 0.125f)) << "teeth stays where it was";
  EXPECT_EQ(a.joint_positions, b.joint_positions) << "joints where they are in the jawless rig";
  EXPECT_EQ(node_names(out).size(), node_names(ref).size()) << "the old jaw node is gone";
  EXPECT_VALID(out);

  // The merged output rigged again: the merged facial joints are replaced, their weight returns
  // to head (the split's float pieces sum back to head's weight), then the same merge.
  FaceScene again = load_face(out);
  EXPECT_EQ(replace_existing_joints(again, rig.joint_names), (std::vector<std::string>{"jaw", "lip"}))
      << "the facial joints of the first merge";
  const std::string out2 = tmp_path("jaw_body_out2.glb");
  EXPECT_EQ(write_rigged_face(again, rig, out2, RigWriteOptions{}).parent_joint, "head") << "under head again";
  SkinnedMesh c = load_skinned(out2, 4);
  ASSERT_EQ(c.joint_names, a.joint_names) << "no duplicate names";
  EXPECT_EQ(c.weights, a.weights) << "the weights of the first merge, to the float";
  EXPECT_VALID(out2);

  // A parent joint named like a Maskle joint is refused.
  RigWriteOptions o;
  o.parent_joint = "jaw";
  Error e = error_of([&] { check_rig_write_options(plain, rig.joint_names, o); }, "--parent-joint jaw");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
  EXPECT_EQ(e.field(), "--parent-joint") << e.what();
}

TEST(GltfIo, AnimatedJointNamedLikeTheMasklesLeavesOnlyTheSkin) {
  Gltf g = body_with_teeth(true);
  const std::vector<float> times = {0.0f, 1.0f}, moves = {0, -0.25f, 0, 0, -0.3f, 0};
  const int in = g.accessor(bytes_of(times), kFloat, "SCALAR", 2, {{"min", {0.0}}, {"max", {1.0}}});
  const int out = g.accessor(bytes_of(moves), kFloat, "VEC3", 2);
  json channel = {{"sampler", 0}, {"target", {{"node", 5}, {"path", "translation"}}}};
  json sampler = {{"input", in}, {"output", out}};
  g.doc["animations"] = json::array({{{"samplers", json::array({sampler})}, {"channels", json::array({channel})}}});
  const std::string path = tmp_path("jaw_animated.glb");
  g.write_glb(path);
  FaceScene f = load_face(path);
  const FaceRig rig = facial_rig(f);
  EXPECT_EQ(replace_existing_joints(f, rig.joint_names), std::vector<std::string>{"jaw"}) << "jaw is replaced";
  EXPECT_EQ(f.skin_joint_names, (std::vector<std::string>{"spine", "head", "arm_l", "teeth"})) << "jaw left the skin";
  EXPECT_NE(f.warnings.back().find("stay in the node tree"), std::string::npos) << f.warnings.back();
  const std::string o = tmp_path("jaw_animated_out.glb");
  write_rigged_face(f, rig, o, RigWriteOptions{});
  Glb glb = read_glb(o);
  const int target = glb.doc["animations"][0]["channels"][0]["target"]["node"];
  EXPECT_EQ(glb.doc["nodes"][target]["name"], "jaw") << "the animation still drives the old jaw node";
  SkinnedMesh s = load_skinned(o, 4);
  EXPECT_EQ(std::count(s.joint_names.begin(), s.joint_names.end(), "jaw"), 1) << "one jaw in the skin";
  EXPECT_EQ(s.joint_parents[3], -1) << "teeth stays under the old jaw node, which is no joint of the skin now";
  EXPECT_EQ(s.joint_positions[3], glm::vec3(0, 0.25f, 0.125f)) << "teeth stays where it was";
  EXPECT_EQ(s.joint_parents[4], 1) << "the new jaw under head";
  EXPECT_VALID(o);
}

TEST(GltfIo, ReplacedRootWithoutAnHeirIsAnInputError) {
  Gltf g = skinned_quad();
  g.doc["nodes"][1]["name"] = "rest";  // the body's root, named like the Maskle's root
  const std::string in = tmp_path("rest_root.glb");
  g.write_glb(in);
  FaceScene f = load_face(in);
  Error e = error_of([&] { replace_existing_joints(f, facial_rig(f).joint_names); }, "root named rest");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_EQ(e.field(), "nodes[1]") << e.what();
  EXPECT_NE(std::string(e.what()).find("rename it"), std::string::npos) << "says what to do: " << e.what();
  EXPECT_EQ(f.skin_joint_names, (std::vector<std::string>{"rest", "head", "arm_l", "arm_r"})) << "face unchanged";
}

}  // namespace
}  // namespace maskle::gltf_test
