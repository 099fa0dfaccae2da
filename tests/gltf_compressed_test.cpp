// Tests of compressed input (src/gltf/decompress.cpp, draco_decode.cpp, meshopt_decode.cpp):
// KHR_draco_mesh_compression and EXT_meshopt_compression inputs, encoded here with the libraries'
// own encoders (the glTF around them built here), decode to the source mesh and are written
// without any compression left; corrupt or inconsistent compressed data is an input error.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>
#include <glm/gtc/type_ptr.hpp>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// Compressed input: KHR_draco_mesh_compression, EXT_meshopt_compression (encoded here with the
// libraries' own encoders; the glTF around them built here)
// ================================================================================================

TEST(GltfIo, DracoExtensionOverPlainDataIsRefused) {
  Gltf g;
  json prim = quad_primitive(g);
  prim["extensions"] = {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", 0}}}}}};
  g.mesh_node("face", {prim});
  g.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  const std::string p = tmp_path("draco.glb");
  g.write_glb(p);
  expect_input_error(p, {"meshes[0].primitives[0].extensions.KHR_draco_mesh_compression", "corrupt Draco data"},
                     "Draco");
}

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
      glm::vec3 n = glm::normalize(glm::vec3(-0.2f * std::cos(float(x)) * std::cos(float(y)),
                                             0.2f * std::sin(float(x)) * std::sin(float(y)), 1.0f));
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
void expect_same_mesh(const FaceScene& f, const CodecMesh& src, float pos_tol, float normal_tol,
                      const std::string& what) {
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
    EXPECT_LE(glm::length(f.mesh.normals[v] - glm::make_vec3(&src.normals[3 * source_of[v]])), normal_tol)
        << what << ": normal of vertex " << v;
  }
  std::vector<std::array<uint32_t, 3>> a, b;
  auto canonical = [](uint32_t x, uint32_t y, uint32_t z) {  // rotation with the smallest first, winding kept
    std::array<uint32_t, 3> t{x, y, z};
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
  };
  for (const glm::uvec3& t : f.mesh.triangles) a.push_back(canonical(source_of[t.x], source_of[t.y], source_of[t.z]));
  for (size_t i = 0; i < src.indices.size(); i += 3)
    b.push_back(canonical(src.indices[i], src.indices[i + 1], src.indices[i + 2]));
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
    for (uint32_t i = 0; i < n; ++i)
      mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), &values[3 * i]);
    return int(mesh.attribute(id)->unique_id());
  };
  pos_id = add(draco::GeometryAttribute::POSITION, m.positions);
  normal_id = add(draco::GeometryAttribute::NORMAL, m.normals);
  for (size_t i = 0; i < m.indices.size(); i += 3)
    mesh.AddFace(
        {draco::PointIndex(m.indices[i]), draco::PointIndex(m.indices[i + 1]), draco::PointIndex(m.indices[i + 2])});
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
  for (size_t i = 0; i < m.positions.size(); ++i)
    lo[i % 3] = std::min(lo[i % 3], m.positions[i]), hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  f.bin = draco;
  while (f.bin.size() % 4) f.bin.push_back('\0');
  const size_t uv_at = f.bin.size();
  std::vector<float> uv(m.vertices() * 2, 0.5f);
  f.bin += bytes_of(uv);
  const int V = int(m.vertices());
  f.doc = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"name", "face"}, {"mesh", 0}}}},
      {"extensionsUsed", {"KHR_draco_mesh_compression"}},
      {"extensionsRequired", {"KHR_draco_mesh_compression"}},
      {"accessors",
       {{{"componentType", kFloat}, {"type", "VEC3"}, {"count", V}, {"min", lo}, {"max", hi}},
        {{"componentType", kFloat}, {"type", "VEC3"}, {"count", V}},
        {{"componentType", kUShort}, {"type", "SCALAR"}, {"count", m.indices.size()}},
        {{"bufferView", 1}, {"componentType", kFloat}, {"type", "VEC2"}, {"count", V}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco.size()}},
        {{"buffer", 0}, {"byteOffset", uv_at}, {"byteLength", uv.size() * 4}, {"byteStride", 8}, {"target", 34962}}}},
      {"buffers", {{{"byteLength", f.bin.size()}}}},
      {"meshes",
       {{{"name", "face"},
         {"primitives",
          {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 3}}},
            {"indices", 2},
            {"extensions",
             {{"KHR_draco_mesh_compression",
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
    EXPECT_EQ(g.doc["bufferViews"].size(), 4u)
        << what << ": the compressed bufferView dropped (TEXCOORD_0, POSITION, NORMAL, indices)";
    const json& uv = g.doc["accessors"][3];
    ASSERT_TRUE(uv.contains("bufferView")) << what << ": the uncompressed TEXCOORD_0 keeps its data";
    EXPECT_EQ(g.bin.substr(g.doc["bufferViews"][int(uv["bufferView"])].value("byteOffset", 0), src.vertices() * 8),
              bytes_of(std::vector<float>(src.vertices() * 2, 0.5f)))
        << what << ": TEXCOORD_0 bytes unchanged";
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
    for (const std::string& s : parts)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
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
  meshopt_encodeFilterOct(oct.data(), V, 4, 8,
                          [&] {
    std::vector<float> n4;  // the filter reads 4 floats per vector
    for (size_t v = 0; v < V; ++v)
      n4.insert(n4.end(), {m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2], 0.0f});
    return n4;
                          }()
                              .data());
  enc.assign(meshopt_encodeVertexBufferBound(V, 4), 0);
  enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), oct.data(), V, 4));
  const auto nor = stream(enc);
  enc.assign(meshopt_encodeIndexBufferBound(m.indices.size(), V), 0);
  enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), m.indices.data(), m.indices.size()));
  const auto idx = stream(enc);
  std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
  for (size_t i = 0; i < m.positions.size(); ++i)
    lo[i % 3] = std::min(lo[i % 3], m.positions[i]), hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  auto ext = [](std::pair<size_t, size_t> s, size_t stride, size_t count, const char* mode, const char* filter) {
    json e = {{"buffer", 0},          {"byteOffset", s.first}, {"byteLength", s.second},
              {"byteStride", stride}, {"count", count},        {"mode", mode}};
    if (filter) e["filter"] = filter;
    return json{{"EXT_meshopt_compression", e}};
  };
  const size_t I = m.indices.size();
  f.doc = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"name", "face"}, {"mesh", 0}}}},
      {"extensionsUsed", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
      {"extensionsRequired", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
      {"accessors",
       {{{"bufferView", 0}, {"componentType", kFloat}, {"type", "VEC3"}, {"count", V}, {"min", lo}, {"max", hi}},
        {{"bufferView", 1}, {"componentType", kByte}, {"normalized", true}, {"type", "VEC3"}, {"count", V}},
        {{"bufferView", 2}, {"componentType", kUInt}, {"type", "SCALAR"}, {"count", I}}}},
      {"bufferViews",
       {{{"buffer", 1},
         {"byteOffset", 0},
         {"byteLength", V * 12},
         {"byteStride", 12},
         {"target", 34962},
         {"extensions", ext(pos, 12, V, "ATTRIBUTES", nullptr)}},
        {{"buffer", 1},
         {"byteOffset", V * 12},
         {"byteLength", V * 4},
         {"byteStride", 4},
         {"target", 34962},
         {"extensions", ext(nor, 4, V, "ATTRIBUTES", "OCTAHEDRAL")}},
        {{"buffer", 1},
         {"byteOffset", V * 16},
         {"byteLength", I * 4},
         {"target", 34963},
         {"extensions", ext(idx, 4, I, "TRIANGLES", nullptr)}}}},
      {"buffers",
       {{{"byteLength", f.bin.size()}},
        {{"byteLength", V * 16 + I * 4}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}}},
      {"meshes",
       {{{"name", "face"}, {"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}}}}}}}};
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
    EXPECT_EQ(f.mesh.positions[v], glm::make_vec3(&src.positions[3 * v]))
        << "meshopt keeps the vertex order: vertex " << v;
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
    for (const std::string& s : parts)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << what << ": '" << s << "' in: " << e.what();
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
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression", "differs from the bufferView's byteLength 360"},
            "count");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["filter"] = "COLOR";
    refused(m, {"bufferViews[1].extensions.EXT_meshopt_compression.filter", "'COLOR' is not supported"},
            "unknown filter");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["buffer"] = 1;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression.buffer", "has no data"},
            "compressed data in the fallback");
  }
  {
    MeshoptFace m = good;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteStride"] = 6;
    m.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["count"] = 60;
    refused(m, {"bufferViews[0].extensions.EXT_meshopt_compression", "byteStride 6"}, "stride not a multiple of 4");
  }
}

}  // namespace
}  // namespace maskle::gltf_test
