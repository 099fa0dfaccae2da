#include "maskle/register.h"

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/spatial.h"

using namespace maskle;

TEST(Register, PullsAnOffsetCapOntoTheSphere) {
  TriMesh face = test::icosphere(4, 1.0f);
  TriangleTree tree(face.positions, face.triangles);
  // The mask: the front cap (z > 0.5) of a sphere of radius 1.08, i.e. 8% off the face.
  TriMesh big = test::icosphere(3, 1.08f);
  TriMesh cap;
  std::vector<int> id(big.positions.size(), -1);
  for (size_t i = 0; i < big.positions.size(); ++i)
    if (big.positions[i].z > 0.5f) {
      id[i] = int(cap.positions.size());
      cap.positions.push_back(big.positions[i]);
    }
  for (const glm::uvec3& t : big.triangles)
    if (id[t.x] >= 0 && id[t.y] >= 0 && id[t.z] >= 0) cap.triangles.push_back({uint32_t(id[t.x]), uint32_t(id[t.y]), uint32_t(id[t.z])});
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 7);
    markers[k] = glm::normalize(cap.positions[lm[k]]);
  }
  Maskle m = test::maskle_from_mesh(cap, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  std::vector<glm::vec3> x = cap.positions;
  RegisterOptions o;
  o.max_distance = 0.5f;
  RegisterStats s = register_maskle(x, m, markers, face, tree, 1.0f, o);
  EXPECT_GT(s.mean_distance_before, 0.07f);
  EXPECT_LT(s.mean_distance_after, 0.005f) << "registered onto the face";
  EXPECT_EQ(s.matched, cap.positions.size()) << "every vertex found a compatible closest point";
  for (int k = 0; k < marker_count; ++k)
    EXPECT_LT(glm::length(x[lm[k]] - markers[k]), 0.01f) << "landmark " << k << " on its marker";
}
