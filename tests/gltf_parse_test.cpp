// Tests of parsing and validation in the glTF adapter (src/gltf/parse.cpp, accessor.cpp): .glb,
// .gltf with an external .bin or a data URI, loading from memory without touching files, and bad
// input (truncated or corrupt containers, JSON errors, deep nesting, accessors and bufferViews
// out of range, bad indices and positions), each refused with an input error naming the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// load_face: formats
// ================================================================================================

TEST(GltfIo, LoadsGlb) {
  const std::string p = tmp_path("quad.glb");
  quad_gltf().write_glb(p);
  FaceScene f = load_face(p);
  expect_quad(f, "glb");
  EXPECT_TRUE(f.normals_from_file) << "the NORMAL attribute is used";
  EXPECT_EQ(f.mesh.normals[2], glm::vec3(0, 0, 1)) << "normal of vertex 2";
  EXPECT_EQ(f.node, 0) << "face node";
  EXPECT_EQ(f.mesh_index, 0) << "face mesh";
  EXPECT_EQ(f.mesh_name, "face") << "mesh name";
  EXPECT_EQ(f.primitive_vertex_offsets, (std::vector<uint32_t>{0, 4})) << "primitive offsets";
  EXPECT_TRUE(f.warnings.empty()) << "one mesh: no warning";
  EXPECT_EQ(f.world, glm::mat4(1.0f)) << "root node without transform";
}

TEST(GltfIo, LoadsGltfWithExternalBin) {
  const std::string p = tmp_path("quad_ext.gltf");
  quad_gltf().write_gltf(p, "quad_ext_data.bin");
  expect_quad(load_face(p), "gltf + bin");
}

TEST(GltfIo, LoadsGltfWithDataUri) {
  const std::string p = tmp_path("quad_uri.gltf");
  quad_gltf().write_gltf_data_uri(p);
  expect_quad(load_face(p), "data URI");
}

// ================================================================================================
// load_face: bad input
// ================================================================================================

TEST(GltfIo, TruncatedGlb) {
  const std::string p = tmp_path("truncated.glb");
  std::string b = quad_gltf().glb();
  write_file_atomic(p, b.substr(0, b.size() - 40));
  expect_input_error(p, {}, "truncated GLB");
  write_file_atomic(p, b.substr(0, 10));
  expect_input_error(p, {}, "GLB header only");
}

TEST(GltfIo, JsonSyntaxError) {
  const std::string p = tmp_path("syntax.gltf");
  write_file_atomic(p, "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [ }");
  expect_input_error(p, {}, "JSON syntax error");
}

TEST(GltfIo, NotAGltfFile) {
  const std::string p = tmp_path("notgltf.glb");
  write_file_atomic(p, "\x89PNG\r\n\x1a\n not a model at all");
  expect_input_error(p, {"not a glTF"}, "PNG bytes");
  expect_input_error(tmp_path("does_not_exist.glb"), {}, "missing file");
}

TEST(GltfIo, Gltf1IsNamedAsSuch) {
  // glTF 1.0: objects keyed by id; asset.version "1.0" (tinygltf reads an empty 2.0 file), the
  // number 1 (tinygltf fails on the asset) or no asset at all; and a version 1 GLB.
  const std::string meshes = "\"meshes\": {\"box\": {\"primitives\": []}}";
  const std::string p = tmp_path("v1.gltf");
  for (const std::string& text : {"{\"asset\": {\"version\": \"1.0\"}, " + meshes + "}",
                                  "{\"asset\": {\"version\": 1}, " + meshes + "}", "{" + meshes + "}"}) {
    write_file_atomic(p, text);
    expect_input_error(p, {"glTF 1.0 is not supported", "glTF 2.0"}, text);
  }
  std::string b = quad_gltf().glb();
  b[4] = 1;
  write_file_atomic(tmp_path("v1.glb"), b);
  expect_input_error(tmp_path("v1.glb"), {"glb.version", "glTF 1.0 is not supported"}, "GLB version 1");
}

TEST(GltfIo, AccessorPastTheEndOfItsBufferView) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  g.doc["accessors"][0]["count"] = 40;
  const std::string p = tmp_path("pastend.glb");
  g.write_glb(p);
  expect_input_error(p, {"accessors[0]", "past the end of bufferView 0"}, "accessor out of range");
}

TEST(GltfIo, BufferViewPastTheEndOfTheBuffer) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  g.doc["bufferViews"][1]["byteLength"] = 100000;
  const std::string p = tmp_path("viewpastend.glb");
  g.write_glb(p);
  expect_input_error(p, {"bufferViews[1]", "buffer 0"}, "bufferView out of range");
}

TEST(GltfIo, IndexOutOfRange) {
  Gltf g;
  g.mesh_node("face", {{{"attributes", {{"POSITION", g.positions(kQuad)}}},
                        {"indices", g.accessor(bytes_of(std::vector<uint16_t>{0, 1, 9}), kUShort, "SCALAR", 3)}}});
  const std::string p = tmp_path("badindex.glb");
  g.write_glb(p);
  expect_input_error(p, {"accessors[1]", "index 9"}, "index out of range");
}

TEST(GltfIo, AttributeAccessorOrSceneThatDoesNotExist) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  Gltf bad_position = g;
  bad_position.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 999;
  bad_position.write_glb(tmp_path("badposition.glb"));
  expect_input_error(tmp_path("badposition.glb"),
                     {"meshes[0].primitives[0].attributes.POSITION", "accessor 999 does not exist"},
                     "POSITION accessor out of range");
  Gltf bad_scene = g;
  bad_scene.doc["scene"] = 7;
  bad_scene.write_glb(tmp_path("badscene.glb"));
  expect_input_error(tmp_path("badscene.glb"), {"scene", "scene 7 does not exist"}, "default scene out of range");
}

TEST(GltfIo, NanPosition) {
  Gltf g;
  std::vector<float> q = kQuad;
  q[4] = std::nanf("");
  g.mesh_node("face", {{{"attributes", {{"POSITION", g.accessor(bytes_of(q), kFloat, "VEC3", 4)}}},
                        {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}}});
  const std::string p = tmp_path("nan.glb");
  g.write_glb(p);
  expect_input_error(p, {"accessors[0]", "non-finite", "vertex 1"}, "NaN position");
}

TEST(GltfIo, NoTriangleMesh) {
  Gltf g;
  g.mesh_node("lines", {{{"attributes", {{"POSITION", g.positions(kQuad)}}}, {"mode", 1}}});
  const std::string p = tmp_path("lines.glb");
  g.write_glb(p);
  expect_input_error(p, {"meshes", "no triangle mesh"}, "only lines");
}

// ================================================================================================
// Memory loading and container checks
// ================================================================================================

TEST(GltfIo, LoadFromMemoryReadsNoFiles) {
  Gltf g = quad_gltf();
  const std::string p = tmp_path("mem_ext.gltf");
  g.write_gltf(p, "mem_ext.bin");
  expect_quad(load_face(p), "from the file, with its external .bin");
  Error e = error_of([&] { load_face_from_memory(read_file(p), "mem.gltf"); }, "external .bin from memory");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_EQ(e.file(), "mem.gltf") << e.what();
  expect_quad(load_face_from_memory(g.glb(), "mem.glb"), "GLB from memory");
  const std::string d = tmp_path("mem_data.gltf");
  g.write_gltf_data_uri(d);
  expect_quad(load_face_from_memory(read_file(d), "mem.gltf"), "data URI from memory");
}

// tinygltf converts JSON values recursively: a deep `extras` would overflow the stack.
TEST(GltfIo, DeeplyNestedJsonIsRefused) {
  Gltf g = quad_gltf();
  std::string deep = std::string(100000, '[') + std::string(100000, ']');
  std::string text = g.doc.dump();
  text.insert(1, "\"extras\": " + deep + ", ");
  Error e = error_of([&] { load_face_from_memory(text, "deep.gltf"); }, "deep JSON");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_NE(std::string(e.what()).find("nested deeper"), std::string::npos) << e.what();
  Gltf ok = quad_gltf();
  ok.doc["extras"] = json::parse(std::string(200, '[') + std::string(200, ']'));
  expect_quad(load_face_from_memory(ok.glb(), "nested200.glb"), "200 levels are fine");
}

TEST(GltfIo, GlbContainerLengthsAreChecked) {
  const std::string b = quad_gltf().glb();
  auto with_u32 = [&](size_t at, uint32_t v) {
    std::string c = b;
    std::memcpy(&c[at], &v, 4);
    return c;
  };
  uint32_t json_length;
  std::memcpy(&json_length, b.data() + 12, 4);
  struct Case {
    std::string bytes, field, what;
  } cases[] = {
      {with_u32(8, uint32_t(b.size() + 100)), "glb.length", "declared length beyond the file"},
      {with_u32(12, uint32_t(b.size())), "glb.chunks[0].chunkLength", "JSON chunk beyond the file"},
      {with_u32(16, 0x12345678u), "glb.chunks[0]", "first chunk not JSON"},
      {with_u32(20 + json_length, 1u << 30), "glb.chunks[1].chunkLength", "BIN chunk beyond the file"},
      {with_u32(4, 1u), "glb.version", "GLB version 1"},
      {b.substr(0, 16), "glb", "header only"},
  };
  for (const Case& c : cases) {
    Error e = error_of([&] { load_face_from_memory(c.bytes, "c.glb"); }, c.what);
    EXPECT_EQ(e.code(), ExitCode::input) << c.what << ": " << e.what();
    EXPECT_EQ(e.field(), c.field) << c.what << ": " << e.what();
  }
}

TEST(GltfIo, HugeAccessorWithoutBufferViewIsRefused) {
  Gltf g = quad_gltf();
  g.doc["accessors"].push_back({{"componentType", kFloat}, {"type", "VEC3"}, {"count", 2000000000}});
  g.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = g.doc["accessors"].size() - 1;
  Error e = error_of([&] { load_face_from_memory(g.glb(), "huge.glb"); }, "2e9 zeros");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_NE(std::string(e.what()).find("accessors[3]"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace maskle::gltf_test
