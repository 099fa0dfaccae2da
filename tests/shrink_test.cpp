#include "maskle/shrink.h"

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/spatial.h"

using namespace maskle;

TEST(Shrink, FreezesOnContactAndStaysOutsideASphere) {
  TriMesh sphere = test::icosphere(4, 1.0f);
  TriangleTree tree(sphere.positions, sphere.triangles);
  TriMesh mask = test::grid(8, 8, -0.6f, 0.6f, -0.6f, 0.6f, 2.0f);
  Adjacency adj = vertex_adjacency(uint32_t(mask.positions.size()), mask.triangles);
  std::vector<glm::vec3> x = mask.positions;
  ShrinkStats s = shrink_maskle(x, mask.triangles, adj, tree, {0, 0, -1}, 1.0f);
  EXPECT_TRUE(s.converged) << "every vertex touches: " << s.frozen << " of " << s.vertex_count;
  EXPECT_LT(s.iterations, 100) << "about (2 - 1) / 0.05 steps";
  EXPECT_GT(s.collision_queries, 0u) << "the shrink asks the collision tree";
  const float sphere_inradius = 0.995f;  // the icosphere's faces lie slightly inside the unit sphere
  for (size_t i = 0; i < x.size(); ++i) {
    float r = glm::length(x[i]);
    EXPECT_GE(r, sphere_inradius) << "vertex " << i << " went into the sphere";
    EXPECT_LT(r, 1.2f) << "vertex " << i << " stopped far from the sphere";
    EXPECT_GT(x[i].z, 0.0f) << "vertex " << i << " flew through";
  }
}

TEST(Shrink, StopsAtTheBoundWhenItNeverTouches) {
  TriMesh sphere = test::icosphere(2, 1.0f);
  TriangleTree tree(sphere.positions, sphere.triangles);
  TriMesh mask = test::grid(2, 2, 3.0f, 4.0f, 3.0f, 4.0f, 2.0f);  // beside the sphere
  Adjacency adj = vertex_adjacency(uint32_t(mask.positions.size()), mask.triangles);
  ShrinkOptions o;
  o.max_iterations = 50;
  std::vector<glm::vec3> x = mask.positions;
  ShrinkStats s = shrink_maskle(x, mask.triangles, adj, tree, {0, 0, -1}, 1.0f, o);
  EXPECT_FALSE(s.converged) << "a mask beside the sphere never converges";
  EXPECT_EQ(s.iterations, 50) << "bounded";
  EXPECT_EQ(s.frozen, 0u) << "no vertex froze: none touches the sphere";
}

TEST(Shrink, AThinSheetIsNotPassedThrough) {
  // A large step toward a single-sided plane: the segment test must stop every vertex on it.
  TriMesh plane = test::grid(4, 4, -2, 2, -2, 2, 0.0f);
  TriangleTree tree(plane.positions, plane.triangles);
  TriMesh mask = test::grid(3, 3, -0.5f, 0.5f, -0.5f, 0.5f, 0.3f);
  Adjacency adj = vertex_adjacency(uint32_t(mask.positions.size()), mask.triangles);
  ShrinkOptions o;
  o.b = 1.0f;  // 1 unit per iteration: three times the distance to the plane
  std::vector<glm::vec3> x = mask.positions;
  ShrinkStats s = shrink_maskle(x, mask.triangles, adj, tree, {0, 0, -1}, 1.0f, o);
  EXPECT_TRUE(s.converged) << "every vertex stops at the plane";
  for (size_t i = 0; i < x.size(); ++i) EXPECT_GE(x[i].z, -1e-5f) << "vertex " << i << " passed through the plane";
}
