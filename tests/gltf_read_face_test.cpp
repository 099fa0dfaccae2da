// Tests of reading the face (src/gltf/read_face.cpp, geometry.cpp, node.cpp, accessor.cpp):
// index types, topologies and primitives, which mesh or node becomes the face, world transforms
// and normals, quantized, sparse and bufferView-less accessors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// load_face: indices, topologies, primitives
// ================================================================================================

TEST(GltfIo, AllIndexComponentTypes) {
  for (int type : {kUByte, kUShort, kUInt}) {
    Gltf g;
    std::string idx;
    if (type == kUByte) idx = bytes_of(std::vector<uint8_t>{0, 1, 2, 0, 2, 3});
    if (type == kUShort) idx = bytes_of(kQuadIndices);
    if (type == kUInt) idx = bytes_of(std::vector<uint32_t>{0, 1, 2, 0, 2, 3});
    g.mesh_node("face", {{{"attributes", {{"POSITION", g.positions(kQuad)}}},
                          {"indices", g.accessor(idx, type, "SCALAR", 6)}}});
    const std::string p = tmp_path("idx" + std::to_string(type) + ".glb");
    g.write_glb(p);
    expect_quad(load_face(p), "index componentType " + std::to_string(type));
  }
}

TEST(GltfIo, NonIndexedPrimitive) {
  Gltf g;
  g.mesh_node("face",
              {{{"attributes", {{"POSITION", g.positions({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0})}}}}});
  const std::string p = tmp_path("nonindexed.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  ASSERT_EQ(f.mesh.triangles.size(), 2u) << "6 vertices -> 2 triangles";
  EXPECT_EQ(f.mesh.triangles[1], glm::uvec3(3, 4, 5)) << "implicit indices";
}

TEST(GltfIo, StripAndFanBecomeTriangleLists) {
  Gltf g;
  json strip = {{"attributes", {{"POSITION", g.positions(kQuad)}}},
                {"indices", g.accessor(bytes_of(std::vector<uint16_t>{0, 1, 3, 2}), kUShort, "SCALAR", 4)},
                {"mode", 5}};
  json fan = {{"attributes", {{"POSITION", g.positions(kQuad)}}}, {"mode", 6}};
  g.mesh_node("face", {strip, fan});
  const std::string p = tmp_path("stripfan.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  ASSERT_EQ(f.mesh.triangles.size(), 4u) << "2 strip + 2 fan triangles";
  EXPECT_EQ(f.mesh.triangles[0], glm::uvec3(0, 1, 3)) << "strip triangle 0";
  EXPECT_EQ(f.mesh.triangles[1], glm::uvec3(3, 1, 2)) << "strip triangle 1 (odd: winding kept)";
  EXPECT_EQ(f.mesh.triangles[2], glm::uvec3(5, 6, 4)) << "fan triangle 0 (offset by 4)";
  EXPECT_EQ(f.mesh.triangles[3], glm::uvec3(6, 7, 4)) << "fan triangle 1";
}

TEST(GltfIo, TwoPrimitivesAreConcatenated) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g), quad_primitive(g)});
  const std::string p = tmp_path("twoprims.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  ASSERT_EQ(f.mesh.positions.size(), 8u) << "4 + 4 vertices";
  EXPECT_EQ(f.primitive_vertex_offsets, (std::vector<uint32_t>{0, 4, 8})) << "offsets";
  EXPECT_EQ(f.mesh.triangles[2], glm::uvec3(4, 5, 6)) << "second primitive re-indexed";
}

// ================================================================================================
// load_face: mesh choice
// ================================================================================================

TEST(GltfIo, LargestMeshPickedWithWarning) {
  const std::string p = tmp_path("twomeshes.glb");
  two_meshes().write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.mesh_name, "big") << "largest triangle mesh";
  EXPECT_EQ(f.node, 1) << "its node";
  ASSERT_EQ(f.warnings.size(), 1u) << "a warning about the choice";
  EXPECT_NE(f.warnings[0].find("big"), std::string::npos) << "warning names the pick: " << f.warnings[0];
}

TEST(GltfIo, MeshChosenByName) {
  const std::string p = tmp_path("twomeshes_name.glb");
  two_meshes().write_glb(p);
  FaceScene f = load_face(p, {"small"});
  EXPECT_EQ(f.mesh_name, "small") << "--mesh small";
  EXPECT_EQ(f.mesh.positions.size(), 3u) << "3 vertices";
  EXPECT_TRUE(f.warnings.empty()) << "explicit choice: no warning";
  Error e = error_of([&] { load_face(p, {"nose"}); }, "missing mesh name");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_NE(std::string(e.what()).find("nose"), std::string::npos) << "names the missing mesh: " << e.what();
  EXPECT_NE(std::string(e.what()).find("'big'"), std::string::npos) << "lists available meshes: " << e.what();
}

TEST(GltfIo, SharedMeshUsesFirstNodeInSceneOrder) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)}, {{"translation", {5, 0, 0}}});
  g.doc["nodes"].push_back({{"mesh", 0}, {"translation", {0, 0, 7}}});
  g.doc["scenes"][0]["nodes"] = {1, 0};
  const std::string p = tmp_path("shared.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.node, 1) << "node 1 comes first in the scene";
  EXPECT_EQ(f.mesh.positions[0], glm::vec3(0, 0, 7)) << "its transform applied";
}

// ================================================================================================
// load_face: transforms and attribute encodings
// ================================================================================================

TEST(GltfIo, WorldTransformOfNestedNode) {
  Gltf g;
  // child: rotation 90 degrees about +Z, scale 2; parent: translation (1, 2, 3).
  const float s = std::sqrt(0.5f);
  g.mesh_node("face", {quad_primitive(g)}, {{"rotation", {0, 0, s, s}}, {"scale", {2, 2, 2}}});
  g.doc["nodes"].push_back({{"name", "head"}, {"translation", {1, 2, 3}}, {"children", {0}}});
  g.doc["scenes"][0]["nodes"] = {1};
  const std::string p = tmp_path("nested.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  // (x, y, 0) -> rotate -> (-y, x, 0) -> scale 2 -> translate.
  for (size_t i = 0; i < 4; ++i) {
    glm::vec3 want(1 - 2 * kQuad[3 * i + 1], 2 + 2 * kQuad[3 * i], 3);
    EXPECT_LT(glm::length(f.mesh.positions[i] - want), 1e-6f) << "world position of vertex " << i;
    EXPECT_LT(glm::length(f.mesh.normals[i] - glm::vec3(0, 0, 1)), 1e-6f) << "unit world normal of vertex " << i;
  }
  EXPECT_LT(std::abs(f.world[3][0] - 1.0f), 1e-6f) << "world matrix translation";
}

TEST(GltfIo, MatrixTransformAndNormalInverseTranspose) {
  Gltf g;
  // Non-uniform scale (x3) in a matrix: normals use the inverse transpose and are renormalised.
  const std::vector<float> n = {1, 1, 0, 1, 1, 0, 1, 1, 0, 1, 1, 0};
  json prim = {
      {"attributes", {{"POSITION", g.positions(kQuad)}, {"NORMAL", g.accessor(bytes_of(n), kFloat, "VEC3", 4)}}},
      {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}};
  g.mesh_node("face", {prim}, {{"matrix", {3, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}});
  const std::string p = tmp_path("matrix.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.mesh.positions[1], glm::vec3(3, 0, 0)) << "scaled x";
  glm::vec3 want = glm::normalize(glm::vec3(1.0f / 3.0f, 1, 0));
  EXPECT_LT(glm::length(f.mesh.normals[0] - want), 1e-6f) << "inverse-transpose normal";
}

TEST(GltfIo, QuantizedNormalizedInt16Positions) {
  Gltf g;
  g.doc["extensionsUsed"] = {"KHR_mesh_quantization"};
  g.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  // int16 VEC3 padded to 8 bytes per element (byteStride 8), normalized.
  std::vector<int16_t> q = {0, 0, 0, 0, 32767, 0, 0, 0, 32767, 32767, 0, 0, -32767, 16384, -32768, 0};
  int a = g.accessor(bytes_of(q), kShort, "VEC3", 4,
                     {{"normalized", true}, {"min", {-32767, 0, -32768}}, {"max", {32767, 32767, 0}}});
  g.doc["bufferViews"][g.doc["accessors"][a]["bufferView"].get<int>()]["byteStride"] = 8;
  g.mesh_node(
      "face",
      {{{"attributes", {{"POSITION", a}}}, {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}}},
      {{"scale", {2, 2, 2}}});
  const std::string p = tmp_path("quantized.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.mesh.positions[1], glm::vec3(2, 0, 0)) << "32767 -> 1, scaled by 2";
  EXPECT_LT(glm::length(f.mesh.positions[3] - glm::vec3(-2, 2 * 16384 / 32767.0f, -2)), 1e-6f)
      << "-32767 and -32768 both -> -1 (clamped)";
  EXPECT_FALSE(f.normals_from_file) << "no NORMAL: computed";
}

TEST(GltfIo, SparseAccessorsAndAccessorWithoutBufferView) {
  Gltf g;
  // POSITION: the quad with vertex 2 replaced by (5, 5, 0) through a sparse substitution.
  json sparse = {
      {"count", 1},
      {"indices", {{"bufferView", g.view(bytes_of(std::vector<uint8_t>{2, 0, 0, 0}))}, {"componentType", kUByte}}},
      {"values", {{"bufferView", g.view(bytes_of(std::vector<float>{5, 5, 0}))}}}};
  int pos = g.positions(kQuad);
  g.doc["accessors"][pos]["sparse"] = sparse;
  g.doc["accessors"][pos]["max"] = {5, 5, 0};
  // NORMAL: no bufferView (zeros) and a sparse substitution of all four normals.
  json nsparse = {
      {"count", 4},
      {"indices", {{"bufferView", g.view(bytes_of(std::vector<uint16_t>{0, 1, 2, 3}))}, {"componentType", kUShort}}},
      {"values", {{"bufferView", g.view(bytes_of(kQuadNormals))}}}};
  g.doc["accessors"].push_back({{"componentType", kFloat}, {"type", "VEC3"}, {"count", 4}, {"sparse", nsparse}});
  int nor = int(g.doc["accessors"].size() - 1);
  g.mesh_node("face", {{{"attributes", {{"POSITION", pos}, {"NORMAL", nor}}},
                        {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}}});
  const std::string p = tmp_path("sparse.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_EQ(f.mesh.positions[2], glm::vec3(5, 5, 0)) << "sparse substitution";
  EXPECT_EQ(f.mesh.positions[1], glm::vec3(1, 0, 0)) << "other vertices from the bufferView";
  EXPECT_TRUE(f.normals_from_file) << "sparse-only normals are valid";
  EXPECT_EQ(f.mesh.normals[3], glm::vec3(0, 0, 1)) << "normal from the sparse values";
}

TEST(GltfIo, MissingNormalsAreComputed) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g, false)});
  const std::string p = tmp_path("nonormals.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  EXPECT_FALSE(f.normals_from_file) << "computed normals";
  ASSERT_EQ(f.mesh.normals.size(), 4u) << "one normal per vertex";
  EXPECT_LT(glm::length(f.mesh.normals[0] - glm::vec3(0, 0, 1)), 1e-6f) << "counter-clockwise quad faces +Z";
}
// ================================================================================================
// load_face: --node, quantized positions in millimetres
// ================================================================================================

TEST(GltfIo, FaceChosenByNode) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  g.mesh_node("big", {quad_primitive(g), quad_primitive(g)}, {{"translation", {0, 0, 5}}});
  // A second node instancing mesh 0 with its own transform: --node picks it, --mesh cannot.
  g.doc["nodes"].push_back({{"name", "face_copy"}, {"mesh", 0}, {"translation", {0, 3, 0}}});
  g.doc["scenes"][0]["nodes"].push_back(2);
  g.doc["nodes"].push_back({{"name", "empty"}});
  g.doc["scenes"][0]["nodes"].push_back(3);
  const std::string p = tmp_path("bynode.glb");
  g.write_glb(p);
  FaceLoadOptions o;
  o.node_name = "face_copy";
  FaceScene f = load_face(p, o);
  EXPECT_EQ(f.node, 2) << "the named node";
  EXPECT_EQ(f.mesh.positions[0], glm::vec3(0, 3, 0)) << "with that node's transform";
  EXPECT_TRUE(f.warnings.empty()) << "no choice was made: no warning";
  EXPECT_EQ(load_face(p).mesh.positions.size(), 8u) << "default: the largest triangle mesh";
  EXPECT_EQ(load_face(p).warnings.size(), 1u) << "default with a choice: a warning";
  o.node_name = "nope";
  Error e = error_of([&] { load_face(p, o); }, "unknown node");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_NE(std::string(e.what()).find("'face_copy'"), std::string::npos) << "lists the candidates: " << e.what();
  o.node_name = "empty";
  e = error_of([&] { load_face(p, o); }, "node without mesh");
  EXPECT_EQ(e.field(), "nodes[3]") << e.what();
  o.node_name = "face";
  o.mesh_name = "face";
  e = error_of([&] { load_face(p, o); }, "--mesh and --node");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
}

TEST(GltfIo, QuantizedUnnormalizedPositionsInMillimetres) {
  // KHR_mesh_quantization: UNSIGNED_SHORT positions (not normalized) in millimetres with a node
  // scale of 0.001, UNSIGNED_BYTE indices, BYTE normalized normals padded to 4 bytes.
  Gltf g;
  g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  std::vector<uint16_t> q = {0, 0, 0, 1000, 0, 0, 1000, 1000, 0, 0, 1000, 0};
  std::vector<int8_t> n = {0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0};
  int pos = g.accessor(bytes_of(q), kUShort, "VEC3", 4, {{"min", {0, 0, 0}}, {"max", {1000, 1000, 0}}});
  int nor = g.accessor(bytes_of(n), kByte, "VEC3", 4, {{"normalized", true}});
  g.doc["bufferViews"][g.doc["accessors"][nor]["bufferView"].get<int>()]["byteStride"] = 4;
  int idx = g.accessor(bytes_of(std::vector<uint8_t>{0, 1, 2, 0, 2, 3}), kUByte, "SCALAR", 6);
  g.mesh_node("face", {{{"attributes", {{"POSITION", pos}, {"NORMAL", nor}}}, {"indices", idx}}},
              {{"scale", {0.001, 0.001, 0.001}}});
  const std::string p = tmp_path("mm.glb");
  g.write_glb(p);
  FaceScene f = load_face(p);
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(f.mesh.positions[i] - glm::vec3(kQuad[3 * i], kQuad[3 * i + 1], kQuad[3 * i + 2])), 1e-6f)
        << "vertex " << i << " in metres";
  EXPECT_TRUE(f.normals_from_file) << "BYTE normals used";
  EXPECT_LT(glm::length(f.mesh.normals[2] - glm::vec3(0, 0, 1)), 1e-6f) << "unit normal after the 0.001 scale";
  FaceRig rig = test_rig(f, 2);
  write_rigged_face(f, rig, tmp_path("mm_rigged.glb"));
  EXPECT_EQ(load_skinned(tmp_path("mm_rigged.glb")).mesh.positions, f.mesh.positions)
      << "written in metres, same positions";
  EXPECT_VALID(tmp_path("mm_rigged.glb"));
}

}  // namespace
}  // namespace maskle::gltf_test
