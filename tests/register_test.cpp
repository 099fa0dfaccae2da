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

// Coverage (RegisterOptions::coverage): a mask shrunk toward the pole of the sphere it came from
// leaves a ring of the face uncovered. Matching mask vertices to face vertices alone keeps it
// shrunk (every mask vertex finds a face vertex under it); with coverage, the face vertices no mask
// vertex picked pull the mask out over them, nearer where each vertex belongs.
TEST(Register, CoverageSpreadsAShrunkMaskOverTheFace) {
  TriMesh face = test::icosphere(4, 1.0f);
  TriMesh cap = front_cap(face, 0.5f);  // the face's own vertices: where each mask vertex belongs
  auto shrink = [](glm::vec3 p) {       // 85 % of its angle from the pole
    const float a = std::acos(std::min(1.0f, p.z)) * 0.85f, r = std::hypot(p.x, p.y);
    return r > 0 ? glm::vec3(p.x / r * std::sin(a), p.y / r * std::sin(a), std::cos(a)) : p;
  };
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 7);
    markers[k] = shrink(cap.positions[lm[k]]);  // the markers too: only the face can say otherwise
  }
  Maskle m = test::maskle_from_mesh(
      cap, {"jaw"}, [](const glm::vec3&, uint32_t) { return 0.5f; }, lm);  // all weighted
  std::vector<glm::vec3> start;
  for (const glm::vec3& p : cap.positions) start.push_back(shrink(p));
  auto error = [&](const std::vector<glm::vec3>& x) {
    double sum = 0.0;
    for (size_t i = 0; i < x.size(); ++i) sum += glm::length(x[i] - cap.positions[i]);
    return sum / double(x.size());
  };
  RegisterOptions o;
  o.marker_weight = 1e-3f;  // the landmarks follow the face
  o.coverage = 0.0f;
  std::vector<glm::vec3> matched = start;
  register_maskle(matched, m, markers, face, nullptr, 1.0f, o);
  o.coverage = 1.0f;
  std::vector<glm::vec3> covered = start;
  RegisterStats s = register_maskle(covered, m, markers, face, nullptr, 1.0f, o);
  EXPECT_GT(s.coverage_samples, 0u);
  EXPECT_GT(s.covered, 0u);
  EXPECT_LT(error(covered), 0.7 * error(matched)) << "start " << error(start) << ", without coverage "
                                                  << error(matched) << ", with " << error(covered);
  std::vector<glm::vec3> one = start, two = start;
  {
    auto limit = limit_threads(1);
    register_maskle(one, m, markers, face, nullptr, 1.0f, o);
  }
  {
    auto limit = limit_threads(2);
    register_maskle(two, m, markers, face, nullptr, 1.0f, o);
  }
  EXPECT_TRUE(one == two && one == covered) << "bit-identical with 1 and 2 threads";
}

// A mask exactly on the face it was cut from stays there: the face vertices no mask vertex picks
// lie past the mask's unweighted margin, and a sample whose nearest mask vertex carries no facial
// weight does not pull.
TEST(Register, CoverageLeavesAnExactFitWhereItIs) {
  TriMesh face = test::icosphere(4, 1.0f);
  TriMesh cap = front_cap(face, 0.5f);
  MarkerIndices lm;
  MarkerPoints markers;
  for (int k = 0; k < marker_count; ++k) {
    lm[k] = uint32_t(k * 7);
    markers[k] = cap.positions[lm[k]];
  }
  // Weighted above z = 0.7, a margin of unweighted rings below it.
  Maskle m = test::maskle_from_mesh(
      cap, {"jaw"}, [](const glm::vec3& p, uint32_t) { return p.z > 0.7f ? 0.5f : 0.0f; }, lm);
  std::vector<glm::vec3> x = cap.positions;
  RegisterStats s = register_maskle(x, m, markers, face, nullptr, 1.0f, RegisterOptions{});
  EXPECT_EQ(s.covered, 0u);
  float moved = 0.0f;
  for (size_t i = 0; i < x.size(); ++i) moved = std::max(moved, glm::length(x[i] - cap.positions[i]));
  EXPECT_LT(moved, 1e-4f);
  // Weighted to its edge, the face past the edge pulls it out: the rule above is what keeps it.
  Maskle edge = test::maskle_from_mesh(
      cap, {"jaw"}, [](const glm::vec3&, uint32_t) { return 0.5f; }, lm);
  std::vector<glm::vec3> y = cap.positions;
  EXPECT_GT(register_maskle(y, edge, markers, face, nullptr, 1.0f, RegisterOptions{}).covered, 0u);
}
