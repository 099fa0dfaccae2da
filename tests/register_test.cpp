#include "maskle/register.h"

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/fit.h"
#include "maskle/spatial.h"

using namespace maskle;

// The part of a sphere mesh in front of z = zmin (vertices and the triangles among them).
static TriMesh front_cap(const TriMesh& sphere, float zmin) {
  TriMesh cap;
  std::vector<int> id(sphere.positions.size(), -1);
  for (size_t i = 0; i < sphere.positions.size(); ++i)
    if (sphere.positions[i].z > zmin) {
      id[i] = int(cap.positions.size());
      cap.positions.push_back(sphere.positions[i]);
    }
  for (const glm::uvec3& t : sphere.triangles)
    if (id[t.x] >= 0 && id[t.y] >= 0 && id[t.z] >= 0)
      cap.triangles.push_back({uint32_t(id[t.x]), uint32_t(id[t.y]), uint32_t(id[t.z])});
  return cap;
}

TEST(Register, PullsAnOffsetCapOntoTheSphere) {
  TriMesh face = test::icosphere(4, 1.0f);
  TriangleTree tree(face.positions, face.triangles);
  // The mask: the front cap (z > 0.5) of a sphere of radius 1.08, i.e. 8% off the face.
  TriMesh cap = front_cap(test::icosphere(3, 1.08f), 0.5f);
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 7);
    markers[k] = glm::normalize(cap.positions[lm[k]]);
  }
  Maskle m = test::maskle_from_mesh(
      cap, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  std::vector<glm::vec3> x = cap.positions;
  RegisterOptions o;
  o.max_distance = 0.5f;
  auto mean_distance = [&](const std::vector<glm::vec3>& p) {
    double sum = 0.0;
    for (const glm::vec3& q : p) sum += tree.closest(q).distance;
    return sum / double(p.size());
  };
  EXPECT_GT(mean_distance(x), 0.07) << "the mask starts away from the face surface";
  RegisterStats s = register_maskle(x, m, markers, face, nullptr, 1.0f, o);
  EXPECT_LT(mean_distance(x), 0.005) << "registered onto the face";
  EXPECT_GT(s.match_distance_before, 0.03f) << "after the landmark-only first round";
  EXPECT_LT(s.match_distance_after, s.match_distance_before / 4) << "matched face vertices drew near";
  EXPECT_EQ(s.matched, cap.positions.size()) << "every vertex found a compatible closest point";
  for (int k = 0; k < marker_count; ++k)
    EXPECT_LT(glm::length(x[lm[k]] - markers[k]), 0.01f) << "landmark " << k << " on its marker";
}

TEST(Register, ClosestPointRoundsNeedTheFaceTree) {
  RegisterOptions o;
  EXPECT_FALSE(uses_face_tree(o)) << "the default matches face vertices only";
  o.feature_rounds = 5;
  EXPECT_TRUE(uses_face_tree(o)) << "feature rounds match closest surface points";
  TriMesh face = test::icosphere(3, 1.0f);
  TriMesh cap = test::icosphere(2, 1.05f);
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k);
    markers[k] = glm::normalize(cap.positions[k]);
  }
  Maskle m = test::maskle_from_mesh(
      cap, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  std::vector<glm::vec3> x = cap.positions;
  o.iterations = 8;
  o.max_distance = 0.5f;
  EXPECT_THROW(register_maskle(x, m, markers, face, nullptr, 1.0f, o), Error)
      << "closest-point rounds without a face tree are refused";
  TriangleTree tree(face.positions, face.triangles);
  RegisterStats s = register_maskle(x, m, markers, face, &tree, 1.0f, o);
  EXPECT_EQ(s.iterations, 8) << "all iterations run";
  EXPECT_GT(s.matched, 0u) << "some mask vertices are matched";
  EXPECT_LT(s.match_distance_after, s.match_distance_before / 2) << "drawn toward the closest surface points";
}

// settle_markers keeps markers that agree with the face's features and moves the ones farther than
// the tolerance onto their settled landmarks.
TEST(Register, SettleMarkersKeepsPreciseMarkersAndMovesFarOnes) {
  TriMesh face = test::icosphere(4, 1.0f);
  TriMesh sphere = test::icosphere(3, 1.0f);
  TriMesh cap;
  std::vector<int> id(sphere.positions.size(), -1);
  for (size_t i = 0; i < sphere.positions.size(); ++i)
    if (sphere.positions[i].z > 0.3f) {
      id[i] = int(cap.positions.size());
      cap.positions.push_back(sphere.positions[i]);
    }
  for (const glm::uvec3& t : sphere.triangles)
    if (id[t.x] >= 0 && id[t.y] >= 0 && id[t.z] >= 0)
      cap.triangles.push_back({uint32_t(id[t.x]), uint32_t(id[t.y]), uint32_t(id[t.z])});
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 11);
    markers[k] = cap.positions[lm[k]];
  }
  Maskle m = test::maskle_from_mesh(
      cap, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  RegisterOptions o;
  o.max_distance = 0.5f;
  MarkerHintOptions hint;
  uint32_t moved = 99;
  MarkerPoints same = settle_markers(cap.positions, m, markers, face, nullptr, 1.0f, o, hint, &moved);
  EXPECT_EQ(moved, 0u) << "markers on their landmarks stay";
  EXPECT_EQ(same, markers) << "markers on their landmarks are returned unchanged";
  // One marker far off (0.3 S) along the sphere: the fading pin lets its landmark stay nearer its
  // neighbours, and the marker is moved onto it.
  MarkerPoints off = markers;
  off[3] = glm::normalize(markers[3] + glm::vec3(0.3f, 0.0f, 0.0f));
  MarkerPoints settled = settle_markers(cap.positions, m, off, face, nullptr, 1.0f, o, hint, &moved);
  EXPECT_GE(moved, 1u) << "the far marker is counted as moved";
  EXPECT_GT(glm::length(settled[3] - off[3]), hint.tolerance) << "the far marker moved";
  EXPECT_LT(glm::length(settled[3] - markers[3]), glm::length(off[3] - markers[3])) << "toward the mask's own place";
  hint.tolerance = 0.0f;
  EXPECT_NE(settle_markers(cap.positions, m, off, face, nullptr, 1.0f, o, hint, &moved)[0], off[0])
      << "tolerance 0 moves any marker the registration moved at all";
}

// A mask denser than the face: with one mask vertex per face vertex (the default) the mask stays
// spread over the surface; without, mask vertices collapse in clusters onto the face's vertices.
TEST(Register, OneToOneKeepsADenseMaskFromClusteringOnACoarseFace) {
  TriMesh face = test::icosphere(2, 1.0f);  // 162 vertices
  TriMesh cap = front_cap(test::icosphere(4, 1.02f), 0.6f);  // of 2562 vertices, 16 x as dense
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 11);
    markers[k] = cap.positions[lm[k]] / 1.02f;
  }
  Maskle m = test::maskle_from_mesh(
      cap, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
  m.faces.clear();
  for (const glm::uvec3& t : cap.triangles) m.faces.push_back({t.x, t.y, t.z});
  // Mask vertices within 0.01 of a face vertex: at most one per face vertex when spread out.
  auto clustered = [&](const std::vector<glm::vec3>& x) {
    uint32_t count = 0;
    for (const glm::vec3& q : face.positions) {
      uint32_t near = 0;
      for (const glm::vec3& p : x) near += glm::length(p - q) < 0.01f;
      count += near > 1 ? near - 1 : 0;
    }
    return count;
  };
  TriangleTree tree(face.positions, face.triangles);
  auto mean_distance = [&](const std::vector<glm::vec3>& p) {
    double sum = 0.0;
    for (const glm::vec3& q : p) sum += tree.closest(q).distance;
    return sum / double(p.size());
  };
  RegisterOptions o;
  o.max_distance = 0.5f;
  o.one_to_one = false;
  std::vector<glm::vec3> snapped = cap.positions;
  register_maskle(snapped, m, markers, face, nullptr, 1.0f, o);
  o.one_to_one = true;
  std::vector<glm::vec3> spread = cap.positions;
  register_maskle(spread, m, markers, face, nullptr, 1.0f, o);
  EXPECT_EQ(clustered(cap.positions), 0u) << "the start has no clusters";
  EXPECT_GT(clustered(snapped), 20u) << "without the rule, vertices pile up on face vertices";
  EXPECT_LT(clustered(spread), clustered(snapped) / 4) << "with it, they spread";
  // Off their vertex, the others lie on its tangent plane: above the coarse facets by at most the
  // sagitta, nearer than the start.
  // (Measured: 0.031 at the start, 0.017 registered.)
  EXPECT_LT(mean_distance(spread), 0.6 * mean_distance(cap.positions)) << "and draw near the face";
  // Which vertex keeps a face vertex does not depend on the thread count.
  std::vector<glm::vec3> one = cap.positions, two = cap.positions;
  {
    auto limit = limit_threads(1);
    register_maskle(one, m, markers, face, nullptr, 1.0f, o);
  }
  {
    auto limit = limit_threads(2);
    register_maskle(two, m, markers, face, nullptr, 1.0f, o);
  }
  EXPECT_TRUE(one == two && one == spread) << "bit-identical with 1 and 2 threads";
}
