// Tests of the glTF adapter on two real faces of the bench data (MASKLE_BENCH_DIR, see
// bench_dir() in helpers.h; skipped without it): the MakeHuman face and its gold rig, and
// the Bento face with a second triangle mesh, read, rigged, written and read back.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "gltf_builder.h"

namespace maskle::gltf_test {
namespace {

// ================================================================================================
// The benchmark faces
// ================================================================================================

// The folder of a bench case, "" when there is no bench data.
std::string bench_case(const std::string& c) {
  return bench_dir().empty() ? std::string() : bench_dir() + "/cases/" + c;
}

TEST(GltfIo, BenchMakeHumanNeutral) {
  const std::string dir = bench_case("mh_neutral");
  if (dir.empty() || !exists(dir)) GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  const std::string p = dir + "/face.glb";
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
  SkinnedMesh gold = load_skinned(dir + "/gold.glb", 4491);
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
  const std::string dir = bench_case("bento_ruth2");
  if (dir.empty() || !exists(dir)) GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  const std::string p = dir + "/face.glb";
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

}  // namespace
}  // namespace maskle::gltf_test
