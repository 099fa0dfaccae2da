// Tests of writing (src/gltf/write.cpp, rig_merge.cpp for a face without a skin, skin.cpp for
// reading the result back): the rigged face reads back with its rig, nested and mirrored faces
// are baked to the root, images stay byte-identical, the output is deterministic, and output
// errors leave no file behind. Written files go through the Khronos validator when available.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <tiny_gltf.h>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// Writing
// ================================================================================================

TEST(GltfIo, RiggedFaceReadsBack) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g), quad_primitive(g)});
  g.mesh_node("teeth", {quad_primitive(g)}, {{"translation", {0, 0, -1}}});
  const std::string in = tmp_path("rig_in.glb");
  g.write_glb(in);
  FaceScene f = load_face(in, {"face"});
  FaceRig rig = test_rig(f, 7);
  for (const std::string name : {"rig_out.glb", "rig_out.gltf"}) {
    const std::string out = tmp_path(name);
    write_rigged_face(f, rig, out);
    SkinnedMesh s = load_skinned(out, 8);
    ASSERT_EQ(s.mesh.positions.size(), 8u) << name << ": vertex count kept";
    EXPECT_EQ(s.mesh.positions, f.mesh.positions) << name << ": positions and order unchanged";
    EXPECT_EQ(s.mesh.triangles, f.mesh.triangles) << name << ": triangles unchanged";
    EXPECT_EQ(s.joint_names, rig.joint_names) << name << ": joint names in rig order";
    EXPECT_EQ(s.joint_parents, rig.joint_parents) << name << ": joint parents";
    for (size_t j = 0; j < 8; ++j)
      EXPECT_LT(glm::length(s.joint_positions[j] - rig.joint_positions[j]), 1e-6f)
          << name << ": joint " << j << " position";
    ASSERT_EQ(s.weights.size(), 8u * 8u) << name << ": dense weights";
    for (size_t v = 0; v < 8; ++v)
      for (size_t j = 0; j < 8; ++j) {
        float want = 0.0f;
        for (int k = 0; k < 4; ++k)
          if (rig.joints[v][k] == j) want += rig.weights[v][k];
        EXPECT_EQ(s.weights[v * 8 + j], want) << name << ": weight of vertex " << v << " joint " << j;
      }
    EXPECT_VALID(out);
    // The other mesh is kept.
    FaceScene teeth = load_face(out, {"teeth"});
    EXPECT_EQ(teeth.mesh.positions[0], glm::vec3(0, 0, -1)) << name << ": other mesh and its node kept";
  }
  EXPECT_TRUE(exists(tmp_path("rig_out.bin"))) << ".gltf output has <stem>.bin beside it";
  json gltf = json::parse(read_file(tmp_path("rig_out.gltf")));
  EXPECT_EQ(gltf["buffers"].size(), 1u) << "one buffer";
  EXPECT_EQ(gltf["buffers"][0]["uri"], "rig_out.bin") << "buffer uri";
}

// A joint whose parent comes later in the skin (the bundled Maskles hang lower_lip, joint 2, under
// jaw, joint 7): its node is a child of the parent's node, its translation the offset from the
// parent, and its inverse bind matrix the inverse of its world matrix.
TEST(GltfIo, JointTreeIsWrittenRelativeToTheParent) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g), quad_primitive(g)});
  const std::string in = tmp_path("tree_in.glb");
  g.write_glb(in);
  FaceScene f = load_face(in);
  FaceRig rig = test_rig(f, 7);
  rig.joint_positions[7] = glm::vec3(0.1f, -0.3f, 0.2f);
  rig.joint_parents[2] = 7;
  const std::string out = tmp_path("tree_out.glb");
  write_rigged_face(f, rig, out);
  const SkinnedMesh s = load_skinned(out, 8);
  EXPECT_EQ(s.joint_parents, rig.joint_parents) << "the tree reads back";
  for (size_t j = 0; j < 8; ++j)
    EXPECT_LT(glm::length(s.joint_positions[j] - rig.joint_positions[j]), 1e-6f) << "world position of joint " << j;
  const Glb glb = read_glb(out);
  const json& skin = glb.doc["skins"][0];
  const json& nodes = glb.doc["nodes"];
  const int lip = skin["joints"][2], jaw = skin["joints"][7], root = skin["joints"][0];
  const std::vector<int> jaw_children = nodes[jaw].value("children", std::vector<int>{});
  const std::vector<int> root_children = nodes[root].value("children", std::vector<int>{});
  EXPECT_NE(std::find(jaw_children.begin(), jaw_children.end(), lip), jaw_children.end()) << "lower lip under jaw";
  EXPECT_EQ(std::find(root_children.begin(), root_children.end(), lip), root_children.end()) << "not under the root";
  const glm::vec3 offset = rig.joint_positions[2] - rig.joint_positions[7];
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(nodes[lip]["translation"][size_t(c)].get<double>(), offset[c], 1e-6) << "translation " << c;
  const json& acc = glb.doc["accessors"][skin["inverseBindMatrices"].get<size_t>()];
  const json& view = glb.doc["bufferViews"][acc["bufferView"].get<size_t>()];
  const size_t at = view.value("byteOffset", size_t(0)) + acc.value("byteOffset", size_t(0)) + 2 * 16 * sizeof(float);
  float ibm[16];
  std::memcpy(ibm, glb.bin.data() + at, sizeof ibm);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(ibm[12 + c], -rig.joint_positions[2][c], 1e-6) << "inverse bind matrix of the lower lip, row " << c;
  EXPECT_VALID(out);
}

TEST(GltfIo, RiggedNestedFaceIsBakedToTheRoot) {
  Gltf g;
  const float s = std::sqrt(0.5f);
  g.mesh_node("face", {quad_primitive(g)}, {{"rotation", {0, 0, s, s}}, {"scale", {2, -2, 2}}});
  g.doc["nodes"].push_back({{"name", "head"}, {"translation", {1, 2, 3}}, {"children", {0}}});
  g.doc["scenes"][0]["nodes"] = {1};
  const std::string in = tmp_path("nested_rig_in.gltf");
  g.write_gltf(in, "nested_rig_in.bin");
  FaceScene f = load_face(in);
  const std::string out = tmp_path("nested_rig_out.glb");
  write_rigged_face(f, test_rig(f, 3), out);
  SkinnedMesh sk = load_skinned(out, 4);
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(sk.mesh.positions[i] - f.mesh.positions[i]), 1e-6f) << "world position of vertex " << i;
  FaceScene again = load_face(out);
  EXPECT_EQ(again.world, glm::mat4(1.0f)) << "the skinned mesh node has no transform";
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(again.mesh.normals[i] - f.mesh.normals[i]), 1e-6f)
        << "normal " << i << " (mirrored transform)";
  for (size_t t = 0; t < again.mesh.triangles.size(); ++t) {  // winding still gives the same facing
    const glm::uvec3 tri = again.mesh.triangles[t];
    glm::vec3 n = glm::cross(again.mesh.positions[tri.y] - again.mesh.positions[tri.x],
                             again.mesh.positions[tri.z] - again.mesh.positions[tri.x]);
    EXPECT_GT(glm::dot(n, f.mesh.normals[tri.x]), 0.0f) << "triangle " << t << " faces along its normals";
  }
  EXPECT_VALID(out);
}

// Valid 1 x 1 RGB PNGs (two pixel colours).
const std::string kPngA(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
    "\x00\x90\x77\x53\xde\x00\x00\x00\x0c\x49\x44\x41\x54\x78\x9c\x63\x10\x50\x30\x00\x00\x00\xa4\x00\x61\x34\x66\x7d"
    "\x72\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82",
    69);
const std::string kPngB(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
    "\x00\x90\x77\x53\xde\x00\x00\x00\x0c\x49\x44\x41\x54\x78\x9c\x63\x58\xb0\xe1\x00\x00\x04\x04\x02\x11\xeb\x61\x28"
    "\x74\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82",
    69);

TEST(GltfIo, ImagesAreKeptByteIdentical) {
  // Three images: in a bufferView, an external file beside the .gltf, a data URI. All must come
  // out byte-identical (never re-encoded), embedded in the output, in whatever directory it is.
  Gltf g;
  json prim = quad_primitive(g);
  prim["attributes"]["TEXCOORD_0"] =
      g.accessor(bytes_of(std::vector<float>{0, 0, 1, 0, 1, 1, 0, 1}), kFloat, "VEC2", 4);
  prim["material"] = 0;
  g.mesh_node("face", {prim});
  g.doc["materials"] = {{{"name", "skin"},
                         {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}},
                         {"occlusionTexture", {{"index", 1}}},
                         {"emissiveTexture", {{"index", 2}}},
                         {"emissiveFactor", {1, 1, 1}}}};
  g.doc["samplers"] = {{{"magFilter", 9729}}};
  g.doc["textures"] = {{{"source", 0}, {"sampler", 0}}, {{"source", 1}}, {{"source", 2}}};
  g.doc["images"] = {{{"bufferView", g.view(kPngA)}, {"mimeType", "image/png"}},
                     {{"uri", "tex%20external.png"}},
                     {{"uri", "data:image/png;base64," + base64(kPngA)}}};
  mkdir(tmp_path("tex").c_str(), 0755);
  write_file_atomic(tmp_path("tex/tex external.png"), kPngB);
  const std::string in = tmp_path("tex/tex_in.gltf");
  g.write_gltf(in, "tex_in.bin");
  FaceScene f = load_face(in);
  const std::vector<std::string> want = {kPngA, kPngB, kPngA};
  const std::string out = tmp_path("tex_out.glb");
  write_unchanged(f, out);
  Glb glb = read_glb(out);
  ASSERT_EQ(glb.doc["images"].size(), 3u) << "three images";
  for (size_t i = 0; i < 3; ++i) {
    const json& img = glb.doc["images"][i];
    ASSERT_TRUE(img.contains("bufferView")) << "image " << i << " embedded in the GLB";
    EXPECT_FALSE(img.contains("uri")) << "image " << i << " has no URI left";
    EXPECT_EQ(img["mimeType"], "image/png") << "image " << i << " mime type";
    const json& v = glb.doc["bufferViews"][img["bufferView"].get<size_t>()];
    EXPECT_EQ(glb.bin.substr(v.value("byteOffset", size_t(0)), v["byteLength"].get<size_t>()), want[i])
        << "image " << i << " bytes unchanged";
  }
  EXPECT_EQ(glb.doc["materials"][0]["name"], "skin") << "material kept";
  EXPECT_EQ(glb.doc["textures"][0]["sampler"], 0) << "texture sampler kept";
  EXPECT_VALID(out);
  // .gltf output in another directory: the images are in its .bin.
  const std::string out2 = tmp_path("tex_out.gltf");
  write_unchanged(f, out2);
  json doc = json::parse(read_file(out2));
  for (size_t i = 0; i < 3; ++i)
    EXPECT_TRUE(doc["images"][i].contains("bufferView")) << "image " << i << " in the .bin";
  EXPECT_VALID(out2);
}

TEST(GltfIo, OutputIsDeterministic) {
  const std::string in = tmp_path("det_in.glb");
  two_meshes().write_glb(in);
  FaceScene f = load_face(in);
  FaceRig rig = test_rig(f, 2);
  write_rigged_face(f, rig, tmp_path("det1.glb"));
  write_rigged_face(f, rig, tmp_path("det2.glb"));
  EXPECT_EQ(read_file(tmp_path("det1.glb")), read_file(tmp_path("det2.glb"))) << "same input, same bytes";
  FaceScene again = load_face(in);
  write_rigged_face(again, rig, tmp_path("det3.glb"));
  EXPECT_EQ(read_file(tmp_path("det1.glb")), read_file(tmp_path("det3.glb"))) << "same bytes after a reload";
}

// The writer has tinygltf make the JSON chunk and streams buffer 0 itself: the file is the one
// tinygltf's own GLB writer makes for the same document, with a BIN chunk of each length modulo
// 4 and JSON that holds the text of a byteLength elsewhere (a node's extras).
TEST(GltfIo, GlbEqualsTinygltfsOwnWriter) {
  for (size_t tail = 0; tail < 4; ++tail) {
    Gltf g;
    json extras = {{"buffers", {{{"byteLength", 0}}}}, {"text", "\"buffers\":[{\"byteLength\":0}]"}};
    g.mesh_node("face", {quad_primitive(g)}, {{"extras", extras}});
    g.view(std::string(tail + 4, 'x'));  // the BIN chunk's length: 4-aligned + tail
    const std::string in = tmp_path("tinygltf_in.glb"), out = tmp_path("tinygltf_out.glb");
    g.write_glb(in);
    write_unchanged(load_face(in), out);
    tinygltf::TinyGLTF loader;
    tinygltf::Model m;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, in)) << err;
    std::ostringstream own;
    ASSERT_TRUE(loader.WriteGltfSceneToStream(&m, own, false, true));
    EXPECT_EQ(read_file(out), own.str()) << "BIN chunk of 4k + " << tail << " bytes";
    EXPECT_VALID(out);
  }
}

// A face without a skin gets its influences streamed after buffer 0 into a .glb (the weights,
// and the joints with more than 256 joints, read from the rig when the file is written), and
// appended to buffer 0 for a .gltf: the same buffer either way. A points primitive between the
// face's primitives (rigid influences) puts pieces of its own between the rig's.
TEST(GltfIo, StreamedSkinEqualsAppendedSkin) {
  for (int children : {2, 299}) {
    Gltf g;
    json points = {{"attributes", {{"POSITION", g.positions(kQuad)}}}, {"mode", 0}};
    g.mesh_node("face", {quad_primitive(g), points, quad_primitive(g)});
    const std::string in = tmp_path("tail_in.glb"), glb = tmp_path("tail_out.glb"), gltf = tmp_path("tail_out.gltf");
    g.write_glb(in);
    const FaceScene f = load_face(in);
    const FaceRig rig = test_rig(f, children);
    write_rigged_face(f, rig, glb);
    write_rigged_face(f, rig, gltf);
    const std::string b = read_file(glb), bin = read_file(tmp_path("tail_out.bin"));
    uint32_t json_length = 0, bin_length = 0;
    std::memcpy(&json_length, b.data() + 12, 4);
    std::memcpy(&bin_length, b.data() + 20 + json_length, 4);
    const json from_glb = json::parse(b.substr(20, json_length));
    json from_gltf = json::parse(read_file(gltf));
    from_gltf["buffers"][0].erase("uri");
    EXPECT_EQ(from_glb, from_gltf) << children + 1 << " joints: the same document";
    EXPECT_EQ(b.substr(28 + json_length, bin.size()), bin) << children + 1 << " joints: the same buffer";
    EXPECT_EQ(bin_length, (bin.size() + 3) / 4 * 4);
    EXPECT_EQ(b.size(), 28 + json_length + bin_length);
    EXPECT_EQ(
        from_glb["accessors"][from_glb["meshes"][0]["primitives"][1]["attributes"]["JOINTS_0"].get<int>()]["count"], 4)
        << "the points follow the root";
    EXPECT_VALID(glb);
  }
}

TEST(GltfIo, UnchangedWriteKeepsGeometry) {
  const std::string in = tmp_path("unchanged_in.glb");
  two_meshes().write_glb(in);
  FaceScene f = load_face(in);
  for (const std::string name : {"unchanged_out.glb", "unchanged_out.gltf"}) {
    write_unchanged(f, tmp_path(name));
    FaceScene g = load_face(tmp_path(name));
    EXPECT_EQ(g.mesh.positions, f.mesh.positions) << name << ": positions";
    EXPECT_EQ(g.mesh.triangles, f.mesh.triangles) << name << ": triangles";
    EXPECT_VALID(tmp_path(name));
  }
}

TEST(GltfIo, OutputErrors) {
  const std::string in = tmp_path("outerr_in.glb");
  quad_gltf().write_glb(in);
  FaceScene f = load_face(in);
  const std::string missing_dir = tmp_path("no/such/dir/out.glb");
  Error e = error_of([&] { write_unchanged(f, missing_dir); }, "non-existent directory");
  EXPECT_EQ(e.code(), ExitCode::output) << e.what();
  EXPECT_FALSE(exists(missing_dir)) << "no file left";
  const std::string missing_gltf = tmp_path("no/such/dir/out.gltf");
  e = error_of([&] { write_rigged_face(f, test_rig(f, 1), missing_gltf); }, "non-existent directory (.gltf)");
  EXPECT_EQ(e.code(), ExitCode::output) << e.what();
  EXPECT_FALSE(exists(tmp_path("no/such/dir/out.bin"))) << "no .bin left";
  e = error_of([&] { write_unchanged(f, tmp_path("out.obj")); }, "unknown extension");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
  EXPECT_NE(std::string(e.what()).find(".glb"), std::string::npos) << "says what is accepted: " << e.what();
  EXPECT_FALSE(exists(tmp_path("out.obj"))) << "nothing written";
}

TEST(GltfIo, LoadSkinnedErrors) {
  const std::string p = tmp_path("unskinned.glb");
  quad_gltf().write_glb(p);
  Error e = error_of([&] { load_skinned(p); }, "no skin");
  EXPECT_EQ(e.field(), "skins") << e.what();
  FaceScene f = load_face(p);
  write_rigged_face(f, test_rig(f, 1), tmp_path("skinned4.glb"));
  e = error_of([&] { load_skinned(tmp_path("skinned4.glb"), 5); }, "vertex count mismatch");
  EXPECT_NE(std::string(e.what()).find("4"), std::string::npos) << "lists the seen vertex counts: " << e.what();
}

}  // namespace
}  // namespace maskle::gltf_test
