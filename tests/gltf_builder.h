// The glTF builder shared by the tests of the glTF adapter (src/gltf/, tests/gltf_*_test.cpp):
// the glTF inputs are built in the tests, byte by byte, with a small writer (JSON via nlohmann,
// buffers packed by hand), so the tests do not depend on tinygltf. Also here: temporary paths,
// the expected quad, error capture, reading back a written GLB, a test rig, the bench data folder
// and the validator.
//
// The Khronos validator is run on written files when available: MASKLE_VALIDATOR names a node
// script that takes a glTF path and prints "errors=N warnings=M" on its first line, followed by
// the messages; otherwise the project's tests/e2e/node_modules/gltf-validator (installed by
// tools/install-deps.sh) is used through a script written here; without either, the validator
// part of a test is skipped with a note.
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"

namespace maskle::gltf_test {

using nlohmann::json;

inline constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kUInt = 5125, kFloat = 5126;

inline std::string tmp_path(const std::string& name) {
  mkdir(MASKLE_TEST_TMP, 0755);
  return std::string(MASKLE_TEST_TMP) + "/" + name;
}

inline bool exists(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0;
}

template <typename T>
inline std::string bytes_of(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

inline std::string base64(const std::string& in) {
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
  int accessor(const std::string& data, int component_type, const char* type, size_t count,
               json extra = json::object()) {
    json a = {{"bufferView", view(data)}, {"componentType", component_type}, {"type", type}, {"count", count}};
    a.update(extra);
    doc["accessors"].push_back(a);
    return int(doc["accessors"].size() - 1);
  }
  int positions(const std::vector<float>& xyz) {
    std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
    for (size_t i = 0; i < xyz.size(); ++i)
      lo[i % 3] = std::min(lo[i % 3], xyz[i]), hi[i % 3] = std::max(hi[i % 3], xyz[i]);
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
inline const std::vector<float> kQuad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
inline const std::vector<float> kQuadNormals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
inline const std::vector<uint16_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

inline json quad_primitive(Gltf& g, bool normals = true) {
  json p = {{"attributes", {{"POSITION", g.positions(kQuad)}}},
            {"indices", g.accessor(bytes_of(kQuadIndices), kUShort, "SCALAR", 6)}};
  if (normals) p["attributes"]["NORMAL"] = g.accessor(bytes_of(kQuadNormals), kFloat, "VEC3", 4);
  return p;
}

inline Gltf quad_gltf() {
  Gltf g;
  g.mesh_node("face", {quad_primitive(g)});
  return g;
}

inline void expect_quad(const FaceScene& f, const std::string& what) {
  ASSERT_EQ(f.mesh.positions.size(), 4u) << what << ": vertex count";
  ASSERT_EQ(f.mesh.triangles.size(), 2u) << what << ": triangle count";
  for (size_t i = 0; i < 4; ++i)
    EXPECT_EQ(f.mesh.positions[i], glm::vec3(kQuad[3 * i], kQuad[3 * i + 1], kQuad[3 * i + 2]))
        << what << ": vertex " << i;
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

inline Validation validate(const std::string& path) {
  Validation v;
  std::string script;
  if (const char* env = std::getenv("MASKLE_VALIDATOR")) {
    script = env;
  } else if (const std::string module = std::string(MASKLE_TEST_DATA) + "/tests/e2e/node_modules/gltf-validator";
             exists(module)) {
    script = tmp_path("validate-" + std::to_string(getpid()) + ".js");  // ctest runs tests in parallel
    std::ofstream(script) << "const v = require('" << module << "');\n"
                          << R"(const fs = require('fs'), path = require('path');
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

#define EXPECT_VALID(path)                                                             \
  do {                                                                                 \
    Validation val_ = validate(path);                                                  \
    if (val_.available) {                                                              \
      EXPECT_EQ(val_.errors, 0) << path << ": validator errors:\n" << val_.output;     \
      EXPECT_EQ(val_.warnings, 0) << path << ": validator warnings:\n" << val_.output; \
    } else {                                                                           \
      ADD_FAILURE() << "validator not available (run tools/install-deps.sh or set "    \
                       "MASKLE_VALIDATOR); "                                           \
                    << path << " not validated";                                       \
    }                                                                                  \
  } while (0)

// Reads the JSON and BIN chunks of a GLB written by maskle.
struct Glb {
  json doc;
  std::string bin;
};
inline Glb read_glb(const std::string& path) {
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
inline FaceRig test_rig(const FaceScene& face, int children) {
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

inline Gltf two_meshes() {
  Gltf g;
  g.mesh_node("small", {{{"attributes", {{"POSITION", g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0})}}}}});
  g.mesh_node("big", {quad_primitive(g)});
  return g;
}

inline void expect_input_error(const std::string& path, const std::vector<std::string>& parts,
                               const std::string& what) {
  Error e = error_of([&] { load_face(path); }, what);
  EXPECT_EQ(e.code(), ExitCode::input) << what << ": " << e.what();
  EXPECT_EQ(e.file(), path) << what << ": names the file";
  for (const std::string& s : parts)
    EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
  EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << what << ": one line: " << e.what();
}

// The bench data folder: tests/helpers.h.
using test::bench_dir;

}  // namespace maskle::gltf_test
