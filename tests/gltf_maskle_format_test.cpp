// Tests of the Maskle file format (src/gltf/maskle_format.cpp, docs/maskle-format.md): a Maskle
// written as .glb and .gltf reads back exactly, its joints at the anchors' positions, and missing
// or bad extras are input errors naming the field.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "gltf_builder.h"
#include "maskle/markers.h"
#include "maskle/maskle_asset.h"

namespace maskle::gltf_test {
namespace {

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
    for (int i = 0; i <= nx; ++i)
      m.positions.push_back({0.02f * i - 0.04f, 0.03f * j - 0.045f, 0.01f * float(i % 2 + j % 2)});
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
    m.anchors.push_back(
        {j % uint32_t(m.triangles.size()), glm::vec3(0.2f, 0.3f, 0.5f), glm::vec3(0.1f * j, -0.2f, 0.3f)});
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
    for (size_t i = 0; i < m.weights.size(); ++i)
      EXPECT_NEAR(r.weights[i], m.weights[i], 1e-6) << name << ": weight " << i;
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
    EXPECT_LT(glm::length(s.joint_positions[j] -
                          anchor_position(m.anchors[j], m.positions, m.triangles, face_frame(pts).size)),
              1e-6f)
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

// The fit settings a Maskle carries (extras.maskle.fit): written only when set, read back, and a
// bad value or an unknown setting is an input error naming its field.
TEST(GltfIo, MaskleFitSettings) {
  Maskle m = test_maskle();
  write_maskle(m, tmp_path("mask_fit.gltf"));
  json doc = json::parse(read_file(tmp_path("mask_fit.gltf")));
  EXPECT_FALSE(doc["nodes"][0]["extras"]["maskle"].contains("fit")) << "no settings, no key";
  EXPECT_FALSE(load_maskle(tmp_path("mask_fit.gltf")).fit.smooth.has_value());
  m.fit.smooth = 15;
  for (const std::string name : {"mask_fit.glb", "mask_fit.gltf"}) {
    write_maskle(m, tmp_path(name));
    const Maskle r = load_maskle(tmp_path(name));
    ASSERT_TRUE(r.fit.smooth.has_value()) << name;
    EXPECT_EQ(*r.fit.smooth, 15) << name;
    EXPECT_VALID(tmp_path(name));
  }
  doc = json::parse(read_file(tmp_path("mask_fit.gltf")));
  EXPECT_EQ(doc["nodes"][0]["extras"]["maskle"]["fit"], json({{"smooth", 15}}));
  for (const json& bad : {json(-1), json(1001), json(2.5), json("15"), json(true)}) {
    json broken = doc;
    broken["nodes"][0]["extras"]["maskle"]["fit"]["smooth"] = bad;
    write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
    const Error e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "smooth " + bad.dump());
    EXPECT_EQ(e.code(), ExitCode::input) << e.what();
    EXPECT_EQ(e.field(), "extras.maskle.fit.smooth") << e.what();
  }
  json broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["fit"]["iterations"] = 3;
  write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
  Error e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "unknown setting");
  EXPECT_EQ(e.field(), "extras.maskle.fit.iterations") << e.what();
  for (const json& bad : {json(1), json("false"), json::array({true})}) {
    broken = doc;
    broken["nodes"][0]["extras"]["maskle"]["fit"]["one_to_one"] = bad;
    write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
    e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "one_to_one " + bad.dump());
    EXPECT_EQ(e.field(), "extras.maskle.fit.one_to_one") << e.what();
  }
  for (const json& bad : {json(0), json(-0.1), json(10.5), json("0.2")}) {
    broken = doc;
    broken["nodes"][0]["extras"]["maskle"]["fit"].erase("smooth");
    broken["nodes"][0]["extras"]["maskle"]["fit"]["smooth_radius"] = bad;
    write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
    e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "smooth_radius " + bad.dump());
    EXPECT_EQ(e.field(), "extras.maskle.fit.smooth_radius") << e.what();
  }
  broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["fit"]["smooth_radius"] = 0.2;
  write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "smooth and smooth_radius");
  EXPECT_EQ(e.field(), "extras.maskle.fit.smooth_radius") << e.what();
  {
    Maskle r = m;
    r.fit.smooth.reset();
    r.fit.smooth_radius = 0.22;
    write_maskle(r, tmp_path("mask_fit_radius.glb"));
    const Maskle back = load_maskle(tmp_path("mask_fit_radius.glb"));
    ASSERT_TRUE(back.fit.smooth_radius.has_value());
    EXPECT_EQ(*back.fit.smooth_radius, 0.22);
    EXPECT_FALSE(back.fit.smooth.has_value());
    EXPECT_VALID(tmp_path("mask_fit_radius.glb"));
  }
  m.fit.one_to_one = false;
  write_maskle(m, tmp_path("mask_fit.gltf"));
  EXPECT_EQ(json::parse(read_file(tmp_path("mask_fit.gltf")))["nodes"][0]["extras"]["maskle"]["fit"],
            json({{"smooth", 15}, {"one_to_one", false}}));
  ASSERT_TRUE(load_maskle(tmp_path("mask_fit.gltf")).fit.one_to_one.has_value());
  EXPECT_FALSE(*load_maskle(tmp_path("mask_fit.gltf")).fit.one_to_one);
  broken = doc;
  broken["nodes"][0]["extras"]["maskle"]["fit"] = json::array({15});
  write_file_atomic(tmp_path("mask_fit_bad.gltf"), broken.dump());
  e = error_of([&] { load_maskle(tmp_path("mask_fit_bad.gltf")); }, "fit not an object");
  EXPECT_EQ(e.field(), "extras.maskle.fit") << e.what();
}

}  // namespace
}  // namespace maskle::gltf_test
