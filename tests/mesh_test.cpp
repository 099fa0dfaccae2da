#include "maskle/mesh.h"

#include <gtest/gtest.h>

#include "helpers.h"

using namespace maskle;

TEST(Mesh, SphereNormalsPointOutward) {
  TriMesh s = test::icosphere(2, 2.0f);
  for (size_t i = 0; i < s.positions.size(); ++i)
    EXPECT_GT(glm::dot(s.normals[i], glm::normalize(s.positions[i])), 0.99f) << "vertex " << i;
}

TEST(Mesh, WeldMergesSeamDuplicatesInFirstOccurrenceOrder) {
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 0, 0}, {0, 1, 0}, {-0.0f, 0, 0}};
  Weld w = weld_by_position(p);
  EXPECT_EQ(w.count, 3u) << "three distinct positions (+0 and -0 are one)";
  EXPECT_EQ(w.rep[0], 0u) << "the first position is its own representative";
  EXPECT_EQ(w.rep[1], 1u) << "the second position is its own representative";
  EXPECT_EQ(w.rep[2], 0u) << "duplicate maps to the first";
  EXPECT_EQ(w.rep[3], 2u) << "the third distinct position is representative 2";
  EXPECT_EQ(w.rep[4], 0u) << "-0 welds with +0";
}

TEST(Mesh, WeldedMeshDropsCollapsedTriangles) {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
  m.triangles = {{0, 1, 2}, {0, 1, 3}};
  TriMesh w = welded_mesh(m, weld_by_position(m.positions));
  EXPECT_EQ(w.positions.size(), 3u) << "the duplicate (1,0,0) is welded away";
  EXPECT_EQ(w.triangles.size(), 1u) << "the triangle using both copies of (1,0,0) collapses";
}

TEST(Mesh, AdjacencyOfAGridVertex) {
  TriMesh g = test::grid(2, 2, 0, 1, 0, 1);
  Adjacency a = vertex_adjacency(uint32_t(g.positions.size()), g.triangles);
  EXPECT_EQ(a.degree(4), 6u) << "centre of a 2x2 split grid has 6 neighbours";
  EXPECT_EQ(a.degree(0), 3u) << "corner with the diagonal";
  std::vector<std::vector<uint32_t>> quads = {{0, 1, 4, 3}, {1, 2, 5, 4}, {3, 4, 7, 6}, {4, 5, 8, 7}};
  Adjacency q = polygon_adjacency(9, quads);
  EXPECT_EQ(q.degree(4), 4u) << "quad diagonals are not edges";
}
