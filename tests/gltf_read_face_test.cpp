// Tests of reading the face (src/gltf/read_face.cpp, geometry.cpp, node.cpp, accessor.cpp):
// index types, topologies and primitives, which mesh or node becomes the face, world transforms
// and normals, quantized, sparse and bufferView-less accessors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "gltf_builder.h"
#include "maskle/fit.h"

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
  const float h = std::sqrt(0.5f);
  const std::vector<float> n = {h, h, 0, h, h, 0, h, h, 0, h, h, 0};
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

// ================================================================================================
// load_face: unusable normals recomputed, min/max rewritten from the data
// ================================================================================================

// A wavy 5 x 4 grid (20 vertices, 24 triangles) and its area-weighted normals.
struct Wavy {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::uvec3> triangles;
  Wavy() {
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x) positions.push_back({0.1f * x, 0.1f * y, 0.03f * std::sin(1.3f * x + 0.7f * y)});
    for (uint32_t y = 0; y < 3; ++y)
      for (uint32_t x = 0; x < 4; ++x) {
        const uint32_t a = y * 5 + x;
        triangles.push_back({a, a + 1, a + 6});
        triangles.push_back({a, a + 6, a + 5});
      }
    normals = vertex_normals(positions, triangles);
  }
  // The grid as a .glb whose NORMAL accessor has `file_normals` and declares min/max [-1, 1]
  // (stale: a grid's normals never reach -1 in z), as an editor that broke them would leave it.
  std::string glb(const std::vector<glm::vec3>& file_normals, int extra_vertices = 0) const {
    Gltf g;
    std::vector<float> p, n;
    for (const glm::vec3& q : positions) p.insert(p.end(), {q.x, q.y, q.z});
    for (const glm::vec3& q : file_normals) n.insert(n.end(), {q.x, q.y, q.z});
    for (int k = 0; k < extra_vertices; ++k) p.insert(p.end(), {0.5f, 0.5f, 0.5f});
    std::vector<uint16_t> idx;
    for (const glm::uvec3& t : triangles) idx.insert(idx.end(), {uint16_t(t.x), uint16_t(t.y), uint16_t(t.z)});
    const json bounds = {{"min", {-1, -1, -1}}, {"max", {1, 1, 1}}};
    g.mesh_node("face", {{{"attributes",
                           {{"POSITION", g.positions(p)},
                            {"NORMAL", g.accessor(bytes_of(n), kFloat, "VEC3", file_normals.size(), bounds)}}},
                          {"indices", g.accessor(bytes_of(idx), 5123, "SCALAR", idx.size())}}});
    return g.glb();
  }
};

TEST(GltfIo, ZeroNanAndNonUnitNormalsAreRecomputed) {
  const Wavy w;
  std::vector<glm::vec3> broken = w.normals;
  broken[0] = glm::vec3(0.0f);                       // zero
  broken[7] = glm::vec3(std::nanf(""), 0.0f, 1.0f);  // not finite
  broken[12] = 0.5f * w.normals[12];                 // not of unit length
  broken[13] = 1.003f * w.normals[13];               // unit within the tolerance: kept
  const std::string in = tmp_path("broken_normals.glb");
  write_file_atomic(in, w.glb(broken));
  const FaceScene f = load_face(in);
  EXPECT_EQ(f.normals_recomputed, 3u) << "the zero, NaN and non-unit normals are recomputed, the near-unit one kept";
  EXPECT_TRUE(f.normals_from_file) << "the other normals are the file's";
  std::string warning;
  for (const std::string& s : f.warnings)
    if (s.rfind("NORMAL:", 0) == 0) warning = s;
  EXPECT_NE(warning.find("3 of 20 normals"), std::string::npos) << "one warning names how many: " << warning;
  for (size_t v : {size_t(0), size_t(7), size_t(12)})
    EXPECT_LT(glm::length(f.mesh.normals[v] - w.normals[v]), 1e-6f) << "vertex " << v << ": the area-weighted normal";
  EXPECT_LT(glm::length(f.mesh.normals[13] - w.normals[13]), 1e-6f) << "the near-unit normal, normalised";
  for (const std::string& s : f.warnings)
    EXPECT_EQ(s.find("min/max"), std::string::npos) << "the repaired accessor is new; the stale one is unused: " << s;

  // The written face carries the repaired normals, unit length, and validates (the stale bounds
  // of the replaced accessor are rewritten from its data).
  const std::string out = tmp_path("broken_normals_rigged.glb");
  write_rigged_face(f, test_rig(f, 2), out);
  const Glb glb = read_glb(out);
  const int normal = glb.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"];
  const json& a = glb.doc["accessors"][size_t(normal)];
  ASSERT_EQ(a["componentType"], kFloat) << "FLOAT normals";
  const json& view = glb.doc["bufferViews"][a["bufferView"].get<size_t>()];
  for (size_t v = 0; v < 20; ++v) {
    float n[3];
    std::memcpy(n, glb.bin.data() + view.value("byteOffset", 0) + a.value("byteOffset", 0) + 12 * v, 12);
    const float length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    EXPECT_NEAR(length, v == 13 ? 1.003f : 1.0f, 1e-5f)
        << "written normal " << v << ": unit, or the file's near-unit one";
  }
  EXPECT_VALID(out);
}

TEST(GltfIo, TheFitDoesNotUseTheFilesNormals) {
  // The fit's rays go along the normals of the welded mesh, computed from its triangles: the
  // same weights whatever the face's normals are, broken ones included.
  const std::string dir = std::string(MASKLE_TEST_DATA) + "/examples/mh_neutral";
  const FaceScene face = load_face(dir + "/face.glb");
  const MarkerIndices markers = load_markers(dir + "/markers.json", uint32_t(face.mesh.positions.size()));
  const Maskle maskle = load_maskle(std::string(MASKLE_TEST_DATA) + "/maskles/default.glb");
  TriMesh broken = face.mesh;
  for (size_t v = 0; v < broken.normals.size(); ++v)
    broken.normals[v] = v % 3 == 0 ? glm::vec3(0.0f) : v % 3 == 1 ? glm::vec3(NAN) : -3.0f * broken.normals[v];
  FitOptions o;
  o.registration.iterations = 2;
  const FitResult good = fit_face(face.mesh, "face.glb", markers, maskle, o);
  const FitResult bad = fit_face(broken, "face.glb", markers, maskle, o);
  EXPECT_EQ(good.dense_weights, bad.dense_weights) << "identical weights with zero, NaN and flipped normals";
}

TEST(GltfIo, NormalsThatCannotBeRecomputedAreRefused) {
  const Wavy w;
  // A vertex that no triangle uses, with a zero normal: nothing to recompute it from.
  std::vector<glm::vec3> normals = w.normals;
  normals.push_back(glm::vec3(0.0f));
  const std::string isolated = tmp_path("isolated_zero_normal.glb");
  write_file_atomic(isolated, w.glb(normals, 1));
  const Error e = error_of([&] { load_face(isolated); }, "isolated vertex with a zero normal");
  EXPECT_EQ(e.code(), ExitCode::input) << "an input error";
  EXPECT_EQ(e.field(), "meshes[0].primitives[0].attributes.NORMAL") << "names the attribute";
  EXPECT_NE(e.message().find("normal 20"), std::string::npos) << "names the vertex: " << e.message();
}

TEST(GltfIo, StaleAndMissingPositionBoundsAreRewritten) {
  Gltf g = quad_gltf();
  g.doc["accessors"][0]["min"] = {-5, -5, -5};  // stale
  const std::string p = tmp_path("stale_bounds.glb");
  g.write_glb(p);
  const FaceScene f = load_face(p);
  bool warned = false;
  for (const std::string& s : f.warnings) warned |= s.find("accessors[0]") != std::string::npos;
  EXPECT_TRUE(warned) << "a warning names the accessor whose bounds were rewritten";
  const std::string out = tmp_path("stale_bounds_rigged.glb");
  write_rigged_face(f, test_rig(f, 1), out);
  EXPECT_EQ(read_glb(out).doc["accessors"][0]["min"], json({0, 0, 0})) << "min from the data";
  EXPECT_VALID(out);
  Gltf h = quad_gltf();
  h.doc["accessors"][0].erase("min");
  h.doc["accessors"][0].erase("max");
  h.write_glb(p);
  const FaceScene u = load_face(p);
  write_rigged_face(u, test_rig(u, 1), out);
  EXPECT_EQ(read_glb(out).doc["accessors"][0]["max"], json({1, 1, 0})) << "POSITION bounds added where missing";
}

}  // namespace
}  // namespace maskle::gltf_test
