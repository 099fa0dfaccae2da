// Tests of the glTF adapter (src/gltf_io.cpp). The glTF inputs are built here, byte by byte, with
// a small writer (JSON via nlohmann, buffers packed by hand), so the tests do not depend on tinygltf.
//
// The Khronos validator is run on written files when available: MASKLE_VALIDATOR names a node
// script that takes a glTF path and prints "errors=N warnings=M" on its first line, followed by
// the messages; otherwise the project's tests/e2e/node_modules/gltf-validator (installed by
// tools/install-deps.sh) is used through a script written here; without either, the validator
// part of a test is skipped with a note.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <glm/gtc/type_ptr.hpp>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/maskle_asset.h"

namespace maskle {
namespace {

using nlohmann::json;

constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kUInt = 5125, kFloat = 5126;

std::string tmp_path(const std::string& name) {
  mkdir(MASKLE_TEST_TMP, 0755);
  return std::string(MASKLE_TEST_TMP) + "/" + name;
}

bool exists(const std::string& path) {
  struct stat st{};
  return stat(path.c_str(), &st) == 0;
}

template <typename T>
std::string bytes_of(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t n = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    out += {t[n >> 18], t[(n >> 12) & 63], t[(n >> 6) & 63], t[n & 63]};
  }
  if (i + 1 == in.size()) {
    uint32_t n = uint32_t(uint8_t(in[i])) << 16;
    out += {t[n >> 18], t[(n >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    uint32_t n = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8;
    out += {t[n >> 18], t[(n >> 12) & 63], t[(n >> 6) & 63], '='};
  }
  return out;
}

// A minimal glTF writer: one buffer, one bufferView per accessor.
struct Gltf {
  json doc = {{"asset", {{"version", "2.0"}}}, {"scene", 0}, {"scenes", {{{"nodes", json::array()}}}}};
  std::string bin;

  int view(const std::string& data, int target = 0) {
    while (bin.size() % 4) bin.push_back('\0');
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", data.size()}};
    if (target) v["target"] = target;
    bin += data;
    doc["bufferViews"].push_back(v);
    return int(doc["bufferViews"].size() - 1);
  }
  int accessor(const std::string& data, int component_type, const char* type, size_t count, json extra = json::object()) {
    json a = {{"bufferView", view(data)}, {"componentType", component_type}, {"type", type}, {"count", count}};
    a.update(extra);
    doc["accessors"].push_back(a);
    return int(doc["accessors"].size() - 1);
  }
  int positions(const std::vector<float>& xyz) {
    std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
    for (size_t i = 0; i < xyz.size(); ++i) lo[i % 3] = std::min(lo[i % 3], xyz[i]), hi[i % 3] = std::max(hi[i % 3], xyz[i]);
    return accessor(bytes_of(xyz), kFloat, "VEC3", xyz.size() / 3, {{"min", lo}, {"max", hi}});
  }
  // A mesh with the given primitives on a new root node; returns the node index.
  int mesh_node(const std::string& name, const std::vector<json>& primitives, json node = json::object()) {
    doc["meshes"].push_back({{"name", name}, {"primitives", primitives}});
    node["mesh"] = doc["meshes"].size() - 1;
    node["name"] = name;
    doc["nodes"].push_back(node);
    int n = int(doc["nodes"].size() - 1);
    doc["scenes"][0]["nodes"].push_back(n);
    return n;
  }

  std::string glb() const {
    json d = doc;
    d["buffers"] = {{{"byteLength", bin.size()}}};
    std::string j = d.dump(), b = bin;
    while (j.size() % 4) j.push_back(' ');
    while (b.size() % 4) b.push_back('\0');
    auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
    return "glTF" + u32(2) + u32(uint32_t(28 + j.size() + b.size())) + u32(uint32_t(j.size())) + "JSON" + j +
           u32(uint32_t(b.size())) + "BIN" + std::string(1, '\0') + b;
  }
  void write_glb(const std::string& path) const { write_file_atomic(path, glb()); }
  void write_gltf(const std::string& path, const std::string& bin_name) const {
    json d = doc;
    d["buffers"] = {{{"byteLength", bin.size()}, {"uri", bin_name}}};
    write_file_atomic(path.substr(0, path.find_last_of('/') + 1) + bin_name, bin);
    write_file_atomic(path, d.dump(2));
  }
  void write_gltf_data_uri(const std::string& path) const {
    json d = doc;
    d["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
    write_file_atomic(path, d.dump());
  }
};

// A unit quad in z = 0: 4 vertices, 2 triangles, normals +Z.
const std::vector<float> kQuad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
const std::vector<float> kQuadNormals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
const std::vector<uint16_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

json quad_primitive(Gltf& g, bool normals = true) {
  json p = {{"attributes", {{"POSITION", g.positions(kQuad)}}},
            {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}};
  if (normals) p["attributes"]["NORMAL"] = g.accessor(bytes_of(kQuadNormals), kFloat, "VEC3", 4);
  return p;
}

Gltf quad_gltf() {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  return g;
}

void expect_quad(const FaceScene& f, const std::string& what) {
  ASSERT_EQ(f.mesh.positions.size(), 4u) << what << ": vertex count";
  ASSERT_EQ(f.mesh.triangles.size(), 2u) << what << ": triangle count";
  for (size_t i = 0; i < 4; ++i)
    EXPECT_EQ(f.mesh.positions[i], glm::vec3(kQuad[3 * i], kQuad[3 * i + 1], kQuad[3 * i + 2])) << what << ": vertex " << i;
  EXPECT_EQ(f.mesh.triangles[0], glm::uvec3(0, 1, 2)) << what << ": triangle 0";
  EXPECT_EQ(f.mesh.triangles[1], glm::uvec3(0, 2, 3)) << what << ": triangle 1";
}

// Runs `f` and returns the maskle::Error it throws (fails the test when it throws nothing).
template <typename F>
Error error_of(F f, const std::string& what) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << what << ": no maskle::Error thrown";
  return Error(ExitCode::ok, "", "", "");
}

// ---- the validator -----------------------------------------------------------------------------

struct Validation {
  bool available = false;
  int errors = -1, warnings = -1;
  std::string output;
};

Validation validate(const std::string& path) {
  Validation v;
  std::string script;
  if (const char* env = std::getenv("MASKLE_VALIDATOR")) {
    script = env;
  } else if (const std::string module = std::string(MASKLE_TEST_DATA) + "/tests/e2e/node_modules/gltf-validator";
             exists(module)) {
    script = tmp_path("validate-" + std::to_string(getpid()) + ".js");  // ctest runs tests in parallel
    std::ofstream(script) << "const v = require('" << module << "');\n" << R"(const fs = require('fs'), path = require('path');
const f = process.argv[2];
v.validateBytes(new Uint8Array(fs.readFileSync(f)), {uri: f, maxIssues: 100,
    externalResourceFunction: (u) => Promise.resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(f), decodeURIComponent(u)))))})
  .then((r) => { console.log('errors=' + r.issues.numErrors + ' warnings=' + r.issues.numWarnings);
                 for (const m of r.issues.messages) if (m.severity <= 1) console.log(m.code + ' ' + m.pointer + ' ' + m.message); })
  .catch((e) => console.log('failed ' + e));
)";
  } else {
    return v;
  }
  v.available = true;
  const std::string out = tmp_path("validate-" + std::to_string(getpid()) + ".out");
  std::string cmd = "node '" + script + "' '" + path + "' > '" + out + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) return v;
  v.output = read_file(out);
  std::sscanf(v.output.c_str(), "errors=%d warnings=%d", &v.errors, &v.warnings);
  return v;
}

#define EXPECT_VALID(path)                                                                             \
  do {                                                                                                 \
    Validation val_ = validate(path);                                                                  \
    if (val_.available) {                                                                              \
      EXPECT_EQ(val_.errors, 0) << path << ": validator errors:\n" << val_.output;                   \
      EXPECT_EQ(val_.warnings, 0) << path << ": validator warnings:\n" << val_.output;               \
    } else {                                                                                           \
      std::printf("[ NOTE     ] validator not available (run tools/install-deps.sh or set "   \
                  "MASKLE_VALIDATOR); %s not validated\n", std::string(path).c_str());                 \
    }                                                                                                  \
  } while (0)

// Reads the JSON and BIN chunks of a GLB written by maskle.
struct Glb {
  json doc;
  std::string bin;
};
Glb read_glb(const std::string& path) {
  std::string b = read_file(path);
  uint32_t jlen;
  std::memcpy(&jlen, b.data() + 12, 4);
  Glb g;
  g.doc = json::parse(b.substr(20, jlen));
  if (b.size() > 20 + jlen + 8) {
    uint32_t blen;
    std::memcpy(&blen, b.data() + 20 + jlen, 4);
    g.bin = b.substr(28 + jlen, blen);
  }
  return g;
}

// A rig of a root and `children` joints spread over the face: vertex v is weighted to joint
// v % (#J) (0.75) and the root (0.25).
FaceRig test_rig(const FaceScene& face, int children) {
  FaceRig rig;
  rig.joint_names.push_back("rest");
  rig.joint_parents.push_back(-1);
  rig.joint_positions.push_back(glm::vec3(0.0f, 0.5f, -0.1f));
  for (int j = 1; j <= children; ++j) {
    rig.joint_names.push_back("joint" + std::to_string(j));
    rig.joint_parents.push_back(0);
    rig.joint_positions.push_back(face.mesh.positions[size_t(j) % face.mesh.positions.size()]);
  }
  const size_t J = rig.joint_names.size();
  for (size_t v = 0; v < face.mesh.positions.size(); ++v) {
    uint16_t j = uint16_t(v % J);
    if (j == 0) {
      rig.joints.push_back({0, 0, 0, 0});
      rig.weights.push_back({1, 0, 0, 0});
    } else {
      rig.joints.push_back({j, 0, 0, 0});
      rig.weights.push_back({0.75f, 0.25f, 0, 0});
    }
  }
  return rig;
}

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

TEST(GltfIo, AllIndexComponentTypes) {
  for (int type : {kUByte, kUShort, kUInt}) {
    Gltf g;
    std::string idx;
    if (type == kUByte) idx = bytes_of(std::vector<uint8_t>{0, 1, 2, 0, 2, 3});
    if (type == kUShort) idx = bytes_of(kQuadIndices);
    if (type == kUInt) idx = bytes_of(std::vector<uint32_t>{0, 1, 2, 0, 2, 3});
    g.mesh_node("face", {{{"attributes", {{"POSITION", g.positions(kQuad)}}}, {"indices", g.accessor(idx, type, "SCALAR", 6)}}});
    const std::string p = tmp_path("idx" + std::to_string(type) + ".glb");
    g.write_glb(p);
    expect_quad(load_face(p), "index componentType " + std::to_string(type));
  }
}

TEST(GltfIo, NonIndexedPrimitive) {
  Gltf g;
  g.mesh_node("face", {{{"attributes", {{"POSITION", g.positions({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0})}}}}});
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

Gltf two_meshes() {
  Gltf g;
  g.mesh_node("small", {{{"attributes", {{"POSITION", g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0})}}}}});
  g.mesh_node("big", {quad_primitive(g)});
  return g;
}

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
  json prim = {{"attributes", {{"POSITION", g.positions(kQuad)}, {"NORMAL", g.accessor(bytes_of(n), kFloat, "VEC3", 4)}}},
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
  int a = g.accessor(bytes_of(q), kShort, "VEC3", 4, {{"normalized", true}, {"min", {-32767, 0, -32768}}, {"max", {32767, 32767, 0}}});
  g.doc["bufferViews"][g.doc["accessors"][a]["bufferView"].get<int>()]["byteStride"] = 8;
  g.mesh_node("face", {{{"attributes", {{"POSITION", a}}}, {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}}},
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
  json sparse = {{"count", 1},
                 {"indices", {{"bufferView", g.view(bytes_of(std::vector<uint8_t>{2, 0, 0, 0}))}, {"componentType", kUByte}}},
                 {"values", {{"bufferView", g.view(bytes_of(std::vector<float>{5, 5, 0}))}}}};
  int pos = g.positions(kQuad);
  g.doc["accessors"][pos]["sparse"] = sparse;
  g.doc["accessors"][pos]["max"] = {5, 5, 0};
  // NORMAL: no bufferView (zeros) and a sparse substitution of all four normals.
  json nsparse = {{"count", 4},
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
// load_face: bad input
// ================================================================================================

void expect_input_error(const std::string& path, const std::vector<std::string>& parts, const std::string& what) {
  Error e = error_of([&] { load_face(path); }, what);
  EXPECT_EQ(e.code(), ExitCode::input) << what << ": " << e.what();
  EXPECT_EQ(e.file(), path) << what << ": names the file";
  for (const std::string& s : parts) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
  EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << what << ": one line: " << e.what();
}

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

TEST(GltfIo, DracoExtensionOverPlainDataIsRefused) {
  Gltf g;
  json prim = quad_primitive(g);
  prim["extensions"] = {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", 0}}}}}};
  g.mesh_node("face", {prim});
  g.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  const std::string p = tmp_path("draco.glb");
  g.write_glb(p);
  expect_input_error(p, {"meshes[0].primitives[0].extensions.KHR_draco_mesh_compression", "corrupt Draco data"}, "Draco");
}

TEST(GltfIo, NoTriangleMesh) {
  Gltf g;
  g.mesh_node("lines", {{{"attributes", {{"POSITION", g.positions(kQuad)}}}, {"mode", 1}}});
  const std::string p = tmp_path("lines.glb");
  g.write_glb(p);
  expect_input_error(p, {"meshes", "no triangle mesh"}, "only lines");
}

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
      EXPECT_LT(glm::length(s.joint_positions[j] - rig.joint_positions[j]), 1e-6f) << name << ": joint " << j << " position";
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
    EXPECT_LT(glm::length(again.mesh.normals[i] - f.mesh.normals[i]), 1e-6f) << "normal " << i << " (mirrored transform)";
  for (size_t t = 0; t < again.mesh.triangles.size(); ++t) {  // winding still gives the same facing
    const glm::uvec3 tri = again.mesh.triangles[t];
    glm::vec3 n = glm::cross(again.mesh.positions[tri.y] - again.mesh.positions[tri.x], again.mesh.positions[tri.z] - again.mesh.positions[tri.x]);
    EXPECT_GT(glm::dot(n, f.mesh.normals[tri.x]), 0.0f) << "triangle " << t << " faces along its normals";
  }
  EXPECT_VALID(out);
}

// Valid 1 x 1 RGB PNGs (two pixel colours).
const std::string kPngA(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
    "\x00\x90\x77\x53\xde\x00\x00\x00\x0c\x49\x44\x41\x54\x78\x9c\x63\x10\x50\x30\x00\x00\x00\xa4\x00\x61\x34\x66\x7d"
    "\x72\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82", 69);
const std::string kPngB(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
    "\x00\x90\x77\x53\xde\x00\x00\x00\x0c\x49\x44\x41\x54\x78\x9c\x63\x58\xb0\xe1\x00\x00\x04\x04\x02\x11\xeb\x61\x28"
    "\x74\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82", 69);

TEST(GltfIo, ImagesAreKeptByteIdentical) {
  // Three images: in a bufferView, an external file beside the .gltf, a data URI. All must come
  // out byte-identical (never re-encoded), embedded in the output, in whatever directory it is.
  Gltf g;
  json prim = quad_primitive(g);
  prim["attributes"]["TEXCOORD_0"] = g.accessor(bytes_of(std::vector<float>{0, 0, 1, 0, 1, 1, 0, 1}), kFloat, "VEC2", 4);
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
  for (size_t i = 0; i < 3; ++i) EXPECT_TRUE(doc["images"][i].contains("bufferView")) << "image " << i << " in the .bin";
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

// ================================================================================================
// Robustness (issue 6): memory loading, container checks, --node, existing skins, --bind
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

// Regression (fuzzing): tinygltf converts JSON values recursively; a deep `extras` overflowed the stack.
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
  g.mesh_node("face", {{{"attributes", {{"POSITION", pos}, {"NORMAL", nor}}}, {"indices", idx}}}, {{"scale", {0.001, 0.001, 0.001}}});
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
  EXPECT_EQ(load_skinned(tmp_path("mm_rigged.glb")).mesh.positions, f.mesh.positions) << "written in metres, same positions";
  EXPECT_VALID(tmp_path("mm_rigged.glb"));
}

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
  EXPECT_EQ(f.mesh.positions.size(), 4u);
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
  EXPECT_EQ(r.parent_joint, "spine");
  for (const std::string& w : r.warnings)
    EXPECT_EQ(w.find("dominates"), std::string::npos) << "a chosen parent is not a warning: " << w;
  EXPECT_EQ(r.dropped_influences, 1u) << "vertex 3 (spine, arm_l, head + jaw, lip): lip dropped";
  SkinnedMesh s = load_skinned(tmp_path("merge_spine.glb"), 4);
  EXPECT_EQ(s.joint_parents[4], 0) << "jaw under spine";
  EXPECT_NEAR(s.weights[1 * 6 + 0], 0.25f * 0.6f, 1e-6f) << "spine's share carved";
  EXPECT_NEAR(s.weights[1 * 6 + 1], 0.75f, 1e-6f) << "head unchanged";
  EXPECT_NEAR(s.weights[1 * 6 + 4], 0.25f * 0.4f, 1e-6f) << "jaw = spine x 0.4";
  o.parent_joint = "neck";
  Error e = error_of([&] { write_rigged_face(f, facial_rig(f), tmp_path("merge_neck.glb"), o); }, "unknown parent joint");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
  EXPECT_EQ(e.field(), "--parent-joint") << e.what();
  EXPECT_NE(std::string(e.what()).find("'head'"), std::string::npos) << "lists the joints: " << e.what();
  EXPECT_FALSE(exists(tmp_path("merge_neck.glb"))) << "no output";
  const std::string plain = tmp_path("merge_plain.glb");
  quad_gltf().write_glb(plain);
  FaceScene q = load_face(plain);
  e = error_of([&] { write_rigged_face(q, test_rig(q, 1), tmp_path("merge_plain_out.glb"), o); }, "--parent-joint without a skin");
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
}

TEST(GltfIo, BindMeshRigidlyToAJoint) {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  const float s = std::sqrt(0.5f);
  g.mesh_node("eye", {quad_primitive(g)}, {{"translation", {0.3, 0.6, 0.1}}, {"rotation", {0, s, 0, s}}, {"scale", {0.1, 0.1, 0.1}}});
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
  ASSERT_GE(joint1, 0);
  ASSERT_TRUE(glb.doc["nodes"][joint1].contains("children")) << "the eye's node is a child of joint1";
  EXPECT_EQ(glb.doc["nodes"][joint1]["children"][0], 1) << "node 1 (eye)";
  for (const json& n : glb.doc["scenes"][0]["nodes"]) EXPECT_NE(n, 1) << "no longer a scene root";
  const FaceScene eye_after = load_face(out, {"eye"});
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(glm::length(eye_after.mesh.positions[i] - eye_before.mesh.positions[i]), 1e-6f) << "eye vertex " << i << " stays put";
  EXPECT_VALID(out);
  for (auto [bind, what] : {std::make_pair(std::make_pair(std::string("nose"), std::string("joint1")), "unknown mesh"),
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
// Maskle
// ================================================================================================

// A 4 x 3 quad grid with a bump, 8 joints (root + 7), rows with 1 to 6 non-zero weights (two
// JOINTS/WEIGHTS sets).
Maskle test_maskle() {
  Maskle m;
  m.name = "test_mask";
  const int nx = 4, ny = 3;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.positions.push_back({0.02f * i - 0.04f, 0.03f * j - 0.045f, 0.01f * float(i % 2 + j % 2)});
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = uint32_t(j * (nx + 1) + i);
      if ((i + j) % 3 == 0) {
        m.faces.push_back({a, a + 1, a + nx + 2});
        m.faces.push_back({a, a + nx + 2, a + nx + 1});
      } else {
        m.faces.push_back({a, a + 1, a + nx + 2, a + nx + 1});
      }
    }
  m.triangles = triangulate_faces(m.faces);
  m.joint_names = {"rest", "upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"};
  m.joint_parents = {-1, 0, 0, 0, 0, 0, 0, 0};
  const uint32_t V = m.vertex_count(), J = m.joint_count();
  m.weights.assign(size_t(V) * J, 0.0f);
  for (uint32_t v = 0; v < V; ++v) {
    const uint32_t n = 1 + v % 6;
    std::vector<float> raw(J, 0.0f);
    for (uint32_t k = 0; k < n; ++k) raw[(v + 3 * k) % J] += float(k + 1);
    float sum = 0.0f;
    for (float r : raw) sum += r;
    for (uint32_t j = 0; j < J; ++j) m.weights[size_t(v) * J + j] = raw[j] / sum;
  }
  m.landmarks = {5, 9, 7, 12, 17, 2, 15, 16, 18, 19};
  m.tongue = {11, 12, 13};
  for (uint32_t j = 0; j < J; ++j)
    m.anchors.push_back({j % uint32_t(m.triangles.size()), glm::vec3(0.2f, 0.3f, 0.5f), glm::vec3(0.1f * j, -0.2f, 0.3f)});
  return m;
}

TEST(GltfIo, MaskleRoundTrip) {
  const Maskle m = test_maskle();
  for (const std::string name : {"mask.glb", "mask.gltf"}) {
    const std::string p = tmp_path(name);
    write_maskle(m, p);
    Maskle r = load_maskle(p);
    EXPECT_EQ(r.name, m.name) << name << ": name";
    EXPECT_EQ(r.positions, m.positions) << name << ": positions float-exact";
    EXPECT_EQ(r.faces, m.faces) << name << ": faces";
    EXPECT_EQ(r.triangles, m.triangles) << name << ": triangles";
    EXPECT_EQ(r.joint_names, m.joint_names) << name << ": joint names";
    EXPECT_EQ(r.joint_parents, m.joint_parents) << name << ": joint parents";
    EXPECT_EQ(r.landmarks, m.landmarks) << name << ": landmarks";
    EXPECT_EQ(r.tongue, m.tongue) << name << ": tongue";
    ASSERT_EQ(r.anchors.size(), m.anchors.size()) << name << ": anchors";
    for (size_t j = 0; j < m.anchors.size(); ++j) {
      EXPECT_EQ(r.anchors[j].triangle, m.anchors[j].triangle) << name << ": anchor " << j << " triangle";
      EXPECT_EQ(r.anchors[j].barycentric, m.anchors[j].barycentric) << name << ": anchor " << j << " barycentric";
      EXPECT_EQ(r.anchors[j].offset, m.anchors[j].offset) << name << ": anchor " << j << " offset";
    }
    ASSERT_EQ(r.weights.size(), m.weights.size()) << name << ": weights size";
    for (size_t i = 0; i < m.weights.size(); ++i) EXPECT_NEAR(r.weights[i], m.weights[i], 1e-6) << name << ": weight " << i;
    EXPECT_VALID(p);
  }
  Glb glb = read_glb(tmp_path("mask.glb"));
  const json& attrs = glb.doc["meshes"][0]["primitives"][0]["attributes"];
  EXPECT_TRUE(attrs.contains("JOINTS_1") && attrs.contains("WEIGHTS_1")) << "6 influences need two sets";
  EXPECT_FALSE(attrs.contains("JOINTS_2")) << "and no more";
  EXPECT_EQ(glb.doc["nodes"][0]["skin"], 0) << "node 0 is the skinned mask";
  // The joints sit at the anchors' positions.
  SkinnedMesh s = load_skinned(tmp_path("mask.glb"));
  MarkerPoints pts;
  for (int k = 0; k < marker_count; ++k) pts[size_t(k)] = m.positions[m.landmarks[size_t(k)]];
  for (uint32_t j = 0; j < m.joint_count(); ++j)
    EXPECT_LT(glm::length(s.joint_positions[j] - anchor_position(m.anchors[j], m.positions, m.triangles, face_frame(pts).size)), 1e-6f)
        << "joint " << j << " at its anchor";
}

TEST(GltfIo, MaskleErrors) {
  const std::string p = tmp_path("mask_noskin.glb");
  quad_gltf().write_glb(p);
  Error e = error_of([&] { load_maskle(p); }, "no skin");
  EXPECT_EQ(e.code(), ExitCode::input) << e.what();
  EXPECT_NE(std::string(e.what()).find("skin"), std::string::npos) << "mentions the skin: " << e.what();

  // Remove one landmark and one anchor from a valid file.
  write_maskle(test_maskle(), tmp_path("mask_ok.gltf"));
  json doc = json::parse(read_file(tmp_path("mask_ok.gltf")));
  json broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["landmarks"].erase("eye_left_inner");
  write_file_atomic(tmp_path("mask_ok.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_ok.gltf")); }, "missing landmark");
  EXPECT_EQ(e.field(), "extras.maskle.landmarks.eye_left_inner") << e.what();
  broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["anchors"].erase("jaw");
  write_file_atomic(tmp_path("mask_ok.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_ok.gltf")); }, "missing anchor");
  EXPECT_EQ(e.field(), "extras.maskle.anchors.jaw") << e.what();
  broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["tongue"][0] = 1000;
  write_file_atomic(tmp_path("mask_ok.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_ok.gltf")); }, "tongue index out of range");
  EXPECT_EQ(e.field(), "extras.maskle.tongue[0]") << e.what();
  broken = doc;
  broken["nodes"][0].erase("extras");
  write_file_atomic(tmp_path("mask_ok.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_ok.gltf")); }, "no extras");
  EXPECT_EQ(e.field(), "extras.maskle") << e.what();
}

// ================================================================================================
// The benchmark faces
// ================================================================================================

std::string bench_face(const std::string& c) { return "/work/shared/bench/cases/" + c + "/face.glb"; }

TEST(GltfIo, BenchMakeHumanNeutral) {
  const std::string p = bench_face("mh_neutral");
  if (!exists(p)) GTEST_SKIP() << p << " not present";
  FaceScene f = load_face(p);
  EXPECT_EQ(f.mesh.positions.size(), 4491u) << "vertices";
  EXPECT_EQ(f.mesh.triangles.size(), 8924u) << "triangles";
  EXPECT_TRUE(f.normals_from_file) << "NORMAL present";
  EXPECT_TRUE(f.warnings.empty()) << "single mesh";
  const std::string out = tmp_path("mh_neutral_rigged.glb");
  write_rigged_face(f, test_rig(f, 7), out);
  SkinnedMesh s = load_skinned(out, 4491);
  EXPECT_EQ(s.mesh.positions, f.mesh.positions) << "positions unchanged";
  EXPECT_VALID(out);
  write_unchanged(f, tmp_path("mh_neutral_unchanged.glb"));
  EXPECT_VALID(tmp_path("mh_neutral_unchanged.glb"));
  // The gold file reads back as a skinned mesh of the same face.
  SkinnedMesh gold = load_skinned("/work/shared/bench/cases/mh_neutral/gold.glb", 4491);
  EXPECT_EQ(gold.mesh.positions, f.mesh.positions) << "gold: same vertices";
  ASSERT_EQ(gold.joint_names.size(), 8u) << "gold: 8 joints";
  EXPECT_EQ(gold.joint_names[0], "rest") << "gold: root";
  EXPECT_EQ(gold.joint_names[7], "jaw") << "gold: last joint";
  EXPECT_EQ(gold.joint_parents, (std::vector<int>{-1, 0, 0, 0, 0, 0, 0, 0})) << "gold: parents";
  for (size_t v = 0; v < 4491; v += 97) {
    float sum = 0.0f;
    for (size_t j = 0; j < 8; ++j) sum += gold.weights[v * 8 + j];
    EXPECT_NEAR(sum, 1.0f, 1e-6f) << "gold: row " << v << " sums to 1";
  }
}

TEST(GltfIo, BenchBentoPicksNodeZero) {
  const std::string p = bench_face("bento_ruth2");
  if (!exists(p)) GTEST_SKIP() << p << " not present";
  FaceScene f = load_face(p);
  EXPECT_EQ(f.node, 0) << "node 0 'face'";
  EXPECT_EQ(f.mesh_name, "face") << "mesh name";
  EXPECT_EQ(f.mesh.positions.size(), 1396u) << "vertices";
  EXPECT_EQ(f.warnings.size(), 1u) << "mouth_interior is a second triangle mesh";
  const std::string out = tmp_path("bento_rigged.gltf");
  write_rigged_face(f, test_rig(f, 7), out);
  SkinnedMesh s = load_skinned(out, 1396);
  EXPECT_EQ(s.mesh.positions, f.mesh.positions) << "positions unchanged";
  EXPECT_EQ(load_face(out, {"mouth_interior"}).mesh.positions.size(), 133u) << "mouth_interior kept";
  EXPECT_VALID(out);
  write_rigged_face(f, test_rig(f, 7), tmp_path("bento_rigged.glb"));
  EXPECT_VALID(tmp_path("bento_rigged.glb"));
}

// ================================================================================================
// Compressed input: KHR_draco_mesh_compression, EXT_meshopt_compression (encoded here with the
// libraries' own encoders; the glTF around them built here)
// ================================================================================================

// A wavy 6 x 5 grid (30 vertices, 40 triangles) with unit normals; spacing 0.1.
struct CodecMesh {
  std::vector<float> positions, normals;  // #V x 3
  std::vector<uint32_t> indices;          // #F x 3
  size_t vertices() const { return positions.size() / 3; }
};
CodecMesh codec_mesh() {
  CodecMesh m;
  const int W = 6, H = 5;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float z = 0.02f * std::sin(float(x)) * std::cos(float(y));
      m.positions.insert(m.positions.end(), {0.1f * float(x), 0.1f * float(y), z});
      glm::vec3 n = glm::normalize(glm::vec3(-0.2f * std::cos(float(x)) * std::cos(float(y)), 0.2f * std::sin(float(x)) * std::sin(float(y)), 1.0f));
      m.normals.insert(m.normals.end(), {n.x, n.y, n.z});
    }
  for (int y = 0; y + 1 < H; ++y)
    for (int x = 0; x + 1 < W; ++x) {
      const uint32_t i = uint32_t(y * W + x);
      m.indices.insert(m.indices.end(), {i, i + 1, i + uint32_t(W) + 1, i, i + uint32_t(W) + 1, i + uint32_t(W)});
    }
  return m;
}

std::string glb_of(json doc, std::string bin) {
  std::string j = doc.dump();
  while (j.size() % 4) j.push_back(' ');
  while (bin.size() % 4) bin.push_back('\0');
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  return "glTF" + u32(2) + u32(uint32_t(28 + j.size() + bin.size())) + u32(uint32_t(j.size())) + "JSON" + j +
         u32(uint32_t(bin.size())) + "BIN" + std::string(1, '\0') + bin;
}

// The loaded face against the source mesh: every vertex matched by position (the codecs may
// reorder), positions within `pos_tol`, normals within `normal_tol`, the same triangles.
void expect_same_mesh(const FaceScene& f, const CodecMesh& src, float pos_tol, float normal_tol, const std::string& what) {
  ASSERT_EQ(f.mesh.positions.size(), src.vertices()) << what << ": vertex count";
  ASSERT_EQ(f.mesh.triangles.size(), src.indices.size() / 3) << what << ": triangle count";
  EXPECT_TRUE(f.normals_from_file) << what << ": normals read";
  std::vector<uint32_t> source_of(f.mesh.positions.size());
  for (size_t v = 0; v < f.mesh.positions.size(); ++v) {
    float best = 1e30f;
    for (size_t s = 0; s < src.vertices(); ++s) {
      const float d = glm::length(f.mesh.positions[v] - glm::make_vec3(&src.positions[3 * s]));
      if (d < best) best = d, source_of[v] = uint32_t(s);
    }
    EXPECT_LE(best, pos_tol) << what << ": vertex " << v << " is not where a source vertex is";
    EXPECT_LE(glm::length(f.mesh.normals[v] - glm::make_vec3(&src.normals[3 * source_of[v]])), normal_tol) << what << ": normal of vertex " << v;
  }
  std::vector<std::array<uint32_t, 3>> a, b;
  auto canonical = [](uint32_t x, uint32_t y, uint32_t z) {  // rotation with the smallest first, winding kept
    std::array<uint32_t, 3> t{x, y, z};
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
  };
  for (const glm::uvec3& t : f.mesh.triangles) a.push_back(canonical(source_of[t.x], source_of[t.y], source_of[t.z]));
  for (size_t i = 0; i < src.indices.size(); i += 3) b.push_back(canonical(src.indices[i], src.indices[i + 1], src.indices[i + 2]));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b) << what << ": the same triangles, same winding";
}

// Draco-encodes `m` (positions 14 bits, normals 10 bits); ids of POSITION and NORMAL returned.
std::string draco_encode(const CodecMesh& m, bool sequential, int& pos_id, int& normal_id) {
  draco::Mesh mesh;
  const uint32_t n = uint32_t(m.vertices());
  mesh.set_num_points(n);
  auto add = [&](draco::GeometryAttribute::Type type, const std::vector<float>& values) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
    const int id = mesh.AddAttribute(ga, true, n);
    for (uint32_t i = 0; i < n; ++i) mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), &values[3 * i]);
    return int(mesh.attribute(id)->unique_id());
  };
  pos_id = add(draco::GeometryAttribute::POSITION, m.positions);
  normal_id = add(draco::GeometryAttribute::NORMAL, m.normals);
  for (size_t i = 0; i < m.indices.size(); i += 3)
    mesh.AddFace({draco::PointIndex(m.indices[i]), draco::PointIndex(m.indices[i + 1]), draco::PointIndex(m.indices[i + 2])});
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 14);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
  enc.SetEncodingMethod(sequential ? draco::MESH_SEQUENTIAL_ENCODING : draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buf;
  const draco::Status st = enc.EncodeMeshToBuffer(mesh, &buf);
  EXPECT_TRUE(st.ok()) << st.error_msg_string();
  return std::string(buf.data(), buf.size());
}

// A face whose only primitive is Draco-compressed, as gltf-transform writes it: accessors
// without bufferViews, the compressed data in bufferView 0, plus an uncompressed TEXCOORD_0.
struct DracoFace {
  json doc;
  std::string bin;
};
DracoFace draco_face(const CodecMesh& m, const std::string& draco, int pos_id, int normal_id) {
  DracoFace f;
  std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
  for (size_t i = 0; i < m.positions.size(); ++i) lo[i % 3] = std::min(lo[i % 3], m.positions[i]), hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  f.bin = draco;
  while (f.bin.size() % 4) f.bin.push_back('\0');
  const size_t uv_at = f.bin.size();
  std::vector<float> uv(m.vertices() * 2, 0.5f);
  f.bin += bytes_of(uv);
  const int V = int(m.vertices());
  f.doc = {{"asset", {{"version", "2.0"}}}, {"scene", 0}, {"scenes", {{{"nodes", {0}}}}}, {"nodes", {{{"name", "face"}, {"mesh", 0}}}},
           {"extensionsUsed", {"KHR_draco_mesh_compression"}}, {"extensionsRequired", {"KHR_draco_mesh_compression"}},
           {"accessors", {{{"componentType", kFloat}, {"type", "VEC3"}, {"count", V}, {"min", lo}, {"max", hi}},
                          {{"componentType", kFloat}, {"type", "VEC3"}, {"count", V}},
                          {{"componentType", kUShort}, {"type", "SCALAR"}, {"count", m.indices.size()}},
                          {{"bufferView", 1}, {"componentType", kFloat}, {"type", "VEC2"}, {"count", V}}}},
           {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco.size()}},
                            {{"buffer", 0}, {"byteOffset", uv_at}, {"byteLength", uv.size() * 4}, {"byteStride", 8}, {"target", 34962}}}},
           {"buffers", {{{"byteLength", f.bin.size()}}}},
           {"meshes", {{{"name", "face"}, {"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 3}}}, {"indices", 2},
                                                            {"extensions", {{"KHR_draco_mesh_compression",
                                                                             {{"bufferView", 0}, {"attributes", {{"POSITION", pos_id}, {"NORMAL", normal_id}}}}}}}}}}}}}};
  return f;
}

TEST(GltfIo, DracoMeshIsDecoded) {
  const CodecMesh src = codec_mesh();
  for (bool sequential : {false, true}) {
    const std::string what = sequential ? "Draco sequential" : "Draco edgebreaker";
    int pos_id = -1, normal_id = -1;
    const std::string draco = draco_encode(src, sequential, pos_id, normal_id);
    const DracoFace d = draco_face(src, draco, pos_id, normal_id);
    const std::string input = glb_of(d.doc, d.bin);
    // The edgebreaker input is also the fuzz seed tests/fuzz/corpus/gltf/draco_grid.glb.
    if (!sequential) write_file_atomic(tmp_path("draco_grid.glb"), input);
    const FaceScene f = load_face_from_memory(input, "draco.glb");
    // 14-bit positions over a 0.5 extent: steps of 3e-5; 10-bit normals: about 2e-3 per component.
    expect_same_mesh(f, src, 1e-4f, 1e-2f, what);
    ASSERT_EQ(f.warnings.size(), 1u) << what << ": a warning about the vertex order";
    EXPECT_NE(f.warnings[0].find("decoded KHR_draco_mesh_compression"), std::string::npos) << f.warnings[0];
    const std::string out = tmp_path(sequential ? "draco_seq_out.glb" : "draco_eb_out.glb");
    write_unchanged(f, out);
    const Glb g = read_glb(out);
    EXPECT_FALSE(g.doc.contains("extensionsUsed")) << what << ": extension dropped: " << g.doc.dump();
    EXPECT_FALSE(g.doc.contains("extensionsRequired")) << what << ": extension dropped";
    EXPECT_EQ(g.doc.dump().find("draco"), std::string::npos) << what << ": no Draco left: " << g.doc.dump();
    EXPECT_EQ(g.doc["bufferViews"].size(), 4u) << what << ": the compressed bufferView dropped (TEXCOORD_0, POSITION, NORMAL, indices)";
    const json& uv = g.doc["accessors"][3];
    ASSERT_TRUE(uv.contains("bufferView")) << what << ": the uncompressed TEXCOORD_0 keeps its data";
    EXPECT_EQ(g.bin.substr(g.doc["bufferViews"][int(uv["bufferView"])].value("byteOffset", 0), src.vertices() * 8),
              bytes_of(std::vector<float>(src.vertices() * 2, 0.5f))) << what << ": TEXCOORD_0 bytes unchanged";
    EXPECT_VALID(out);
  }
}

TEST(GltfIo, CorruptDracoDataIsRefused) {
  const CodecMesh src = codec_mesh();
  int pos_id = -1, normal_id = -1;
  const std::string draco = draco_encode(src, false, pos_id, normal_id);
  const std::string field = "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression";
  auto refused = [&](const DracoFace& d, const std::vector<std::string>& parts, const std::string& what) {
    Error e = error_of([&] { load_face_from_memory(glb_of(d.doc, d.bin), "bad.glb"); }, what);
    EXPECT_EQ(e.code(), ExitCode::input) << what << ": " << e.what();
    EXPECT_EQ(e.file(), "bad.glb") << what;
    for (const std::string& s : parts) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << what << ": one line: " << e.what();
  };
  {
    DracoFace d = draco_face(src, draco, pos_id, normal_id);
    for (size_t i = 8; i < draco.size(); i += 3) d.bin[i] = char(d.bin[i] ^ 0x5a);
    refused(d, {field}, "bytes flipped");
  }
  {
    DracoFace d = draco_face(src, draco.substr(0, draco.size() / 3), pos_id, normal_id);
    refused(d, {field, "corrupt Draco data"}, "truncated");
  }
  {
    DracoFace d = draco_face(src, std::string(64, 'x'), pos_id, normal_id);
    refused(d, {field, "corrupt Draco data"}, "not Draco at all");
  }
  {
    DracoFace d = draco_face(src, draco, pos_id, normal_id);
    d.doc["accessors"][1]["count"] = src.vertices() + 1;
    refused(d, {field, "accessors[1] (NORMAL) has count 31", "decodes to 30 points"}, "accessor count differs");
  }
  {
    DracoFace d = draco_face(src, draco, pos_id, normal_id);
    d.doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["NORMAL"] = 7;
    refused(d, {field, "no attribute with id 7"}, "unknown attribute id");
  }
  {
    DracoFace d = draco_face(src, draco, pos_id, normal_id);
    d.doc["accessors"][1]["type"] = "VEC4";
    refused(d, {field, "3 components, its accessor 4"}, "component count differs");
  }
}

// meshopt: positions (float, no filter), normals (OCTAHEDRAL, 8 bits: BYTE normalized with
// KHR_mesh_quantization) and TRIANGLES indices, decoded into a placeholder fallback buffer
// ({"byteLength": N} only) as gltfpack and gltf-transform write them.
struct MeshoptFace {
  json doc;
  std::string bin;  // buffer 0: the compressed streams
};
MeshoptFace meshopt_face(const CodecMesh& m) {
  MeshoptFace f;
  const size_t V = m.vertices();
  auto stream = [&](std::vector<unsigned char> bytes) {
    while (f.bin.size() % 4) f.bin.push_back('\0');
    const size_t at = f.bin.size();
    f.bin.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return std::pair<size_t, size_t>(at, bytes.size());
  };
  std::vector<unsigned char> enc(meshopt_encodeVertexBufferBound(V, 12));
  enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), m.positions.data(), V, 12));
  const auto pos = stream(enc);
  std::vector<int8_t> oct(V * 4);
  meshopt_encodeFilterOct(oct.data(), V, 4, 8, [&] {
    std::vector<float> n4;  // the filter reads 4 floats per vector
    for (size_t v = 0; v < V; ++v) n4.insert(n4.end(), {m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2], 0.0f});
    return n4;
  }().data());
  enc.assign(meshopt_encodeVertexBufferBound(V, 4), 0);
  enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), oct.data(), V, 4));
  const auto nor = stream(enc);
  enc.assign(meshopt_encodeIndexBufferBound(m.indices.size(), V), 0);
  enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), m.indices.data(), m.indices.size()));
  const auto idx = stream(enc);
  std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
  for (size_t i = 0; i < m.positions.size(); ++i) lo[i % 3] = std::min(lo[i % 3], m.positions[i]), hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  auto ext = [](std::pair<size_t, size_t> s, size_t stride, size_t count, const char* mode, const char* filter) {
    json e = {{"buffer", 0}, {"byteOffset", s.first}, {"byteLength", s.second}, {"byteStride", stride}, {"count", count}, {"mode", mode}};
    if (filter) e["filter"] = filter;
    return json{{"EXT_meshopt_compression", e}};
  };
  const size_t I = m.indices.size();
  f.doc = {{"asset", {{"version", "2.0"}}}, {"scene", 0}, {"scenes", {{{"nodes", {0}}}}}, {"nodes", {{{"name", "face"}, {"mesh", 0}}}},
           {"extensionsUsed", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
           {"extensionsRequired", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
           {"accessors", {{{"bufferView", 0}, {"componentType", kFloat}, {"type", "VEC3"}, {"count", V}, {"min", lo}, {"max", hi}},
                          {{"bufferView", 1}, {"componentType", kByte}, {"normalized", true}, {"type", "VEC3"}, {"count", V}},
                          {{"bufferView", 2}, {"componentType", kUInt}, {"type", "SCALAR"}, {"count", I}}}},
           {"bufferViews", {{{"buffer", 1}, {"byteOffset", 0}, {"byteLength", V * 12}, {"byteStride", 12}, {"target", 34962},
                             {"extensions", ext(pos, 12, V, "ATTRIBUTES", nullptr)}},
                            {{"buffer", 1}, {"byteOffset", V * 12}, {"byteLength", V * 4}, {"byteStride", 4}, {"target", 34962},
                             {"extensions", ext(nor, 4, V, "ATTRIBUTES", "OCTAHEDRAL")}},
                            {{"buffer", 1}, {"byteOffset", V * 16}, {"byteLength", I * 4}, {"target", 34963},
                             {"extensions", ext(idx, 4, I, "TRIANGLES", nullptr)}}}},
           {"buffers", {{{"byteLength", f.bin.size()}},
                        {{"byteLength", V * 16 + I * 4}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}}},
           {"meshes", {{{"name", "face"}, {"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}}}}}}}};
  return f;
}

TEST(GltfIo, MeshoptIsDecoded) {
  const CodecMesh src = codec_mesh();
  const MeshoptFace m = meshopt_face(src);
  const std::string input = glb_of(m.doc, m.bin);
  write_file_atomic(tmp_path("meshopt_grid.glb"), input);  // also the fuzz seed tests/fuzz/corpus/gltf/meshopt_grid.glb
  const FaceScene f = load_face_from_memory(input, "meshopt.glb");
  expect_same_mesh(f, src, 0.0f, 2e-2f, "meshopt .glb");  // positions lossless, 8-bit octahedral normals
  ASSERT_EQ(f.warnings.size(), 1u) << "a warning about the vertex order";
  EXPECT_NE(f.warnings[0].find("decoded EXT_meshopt_compression"), std::string::npos) << f.warnings[0];
  for (size_t v = 0; v < src.vertices(); ++v)
    EXPECT_EQ(f.mesh.positions[v], glm::make_vec3(&src.positions[3 * v])) << "meshopt keeps the vertex order: vertex " << v;
  const std::string out = tmp_path("meshopt_out.glb");
  write_unchanged(f, out);
  const Glb g = read_glb(out);
  EXPECT_EQ(g.doc.dump().find("meshopt"), std::string::npos) << "no meshopt left: " << g.doc.dump();
  EXPECT_EQ(g.doc["extensionsRequired"], json({"KHR_mesh_quantization"})) << "KHR_mesh_quantization stays";
  EXPECT_EQ(g.doc["buffers"].size(), 1u) << "one buffer";
  EXPECT_VALID(out);

  // The same as .gltf: the compressed buffer a data URI, the fallback without any uri.
  json doc = m.doc;
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(m.bin);
  const FaceScene t = load_face_from_memory(doc.dump(), "meshopt.gltf");
  expect_same_mesh(t, src, 0.0f, 2e-2f, "meshopt .gltf");
}

TEST(GltfIo, CorruptMeshoptDataIsRefused) {
  const CodecMesh src = codec_mesh();
  auto refused = [&](const MeshoptFace& m, const std::vector<std::string>& parts, const std::string& what) {
    Error e = error_of([&] { load_face_from_memory(glb_of(m.doc, m.bin), "bad.glb"); }, what);
    EXPECT_EQ(e.code(), ExitCode::input) << what << ": " << e.what();
    for (const std::string& s : parts) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << what << ": one line: " << e.what();
  };
  const MeshoptFace good = meshopt_face(src);
  for (int view = 0; view < 3; ++view) {
    MeshoptFace m = good;
    const json& e = m.doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"];
    const size_t at = e["byteOffset"], n = e["byteLength"];
    for (size_t i = at; i < at + n; ++i) m.bin[i] = char(0xff);
    refused(m, {"bufferViews[" + std::to_string(view) + "].extensions.EXT_meshopt_compression", "corrupt meshopt data"},
            "stream " + std::to_string(view) + " overwritten");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteLength"] = 5;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression", "corrupt"}, "truncated stream");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["count"] = 31;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression", "differs from the bufferView's byteLength 360"}, "count");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["filter"] = "COLOR";
    refused(m, {"bufferViews[1].extensions.EXT_meshopt_compression.filter", "'COLOR' is not supported"}, "unknown filter");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["buffer"] = 1;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression.buffer", "has no data"}, "compressed data in the fallback");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteStride"] = 6;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["count"] = 60;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression", "byteStride 6"}, "stride not a multiple of 4");
  }
}

}  // namespace
}  // namespace maskle
