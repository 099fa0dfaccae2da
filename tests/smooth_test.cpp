#include "maskle/smooth.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "helpers.h"

using namespace maskle;

TEST(Smooth, KeepsRowsNormalisedAndNonNegative) {
  TriMesh g = test::grid(10, 10, 0, 1, 0, 1);
  const uint32_t nv = uint32_t(g.positions.size()), nj = 4;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  WeightRows w(nv * nj);
  for (uint32_t v = 0; v < nv; ++v) {
    float s = 0;
    for (uint32_t j = 0; j < nj; ++j) s += (w[v * nj + j] = u(rng));
    for (uint32_t j = 0; j < nj; ++j) w[v * nj + j] /= s;
  }
  WeightRows before = w;
  Adjacency adj = vertex_adjacency(nv, g.triangles);
  smooth_weights(w, nj, adj, SmoothOptions{5, 0.5f});
  double change = 0;
  for (uint32_t v = 0; v < nv; ++v) {
    float s = 0;
    for (uint32_t j = 0; j < nj; ++j) {
      EXPECT_GE(w[v * nj + j], 0.0f) << "row " << v;
      s += w[v * nj + j];
      change += std::abs(w[v * nj + j] - before[v * nj + j]);
    }
    EXPECT_NEAR(s, 1.0f, 1e-6f) << "row " << v << " sums to one";
  }
  EXPECT_GT(change, 1.0) << "smoothing changed the noise";
}

TEST(Smooth, ZeroIterationsAndPureRootRegionsChangeNothing) {
  TriMesh g = test::grid(4, 4, 0, 1, 0, 1);
  const uint32_t nv = uint32_t(g.positions.size()), nj = 2;
  WeightRows w(nv * nj, 0.0f);
  for (uint32_t v = 0; v < nv; ++v) w[v * nj] = 1.0f;
  w[0] = 0.0f;
  w[1] = 1.0f;  // vertex 0 fully on joint 1
  Adjacency adj = vertex_adjacency(nv, g.triangles);
  WeightRows same = w;
  smooth_weights(same, nj, adj, SmoothOptions{0, 0.5f});
  EXPECT_EQ(same, w) << "0 iterations";
  smooth_weights(same, nj, adj, SmoothOptions{1, 0.5f});
  EXPECT_LT(same[1], 1.0f) << "vertex 0 shares with its root neighbours";
  EXPECT_EQ(same[(nv - 1) * nj], 1.0f) << "the far corner stays pure root";
}

// A radius becomes iterations on the face's own edges: n = round(2 r^2 / (s h^2)), h the rms edge
// length in face-size units, over the triangles inside the ball; the same radius on a grid twice as
// fine takes four times the iterations.
TEST(Smooth, IterationsForARadiusFollowTheEdgeLength) {
  TriMesh one;
  one.positions = {{0, 0, 0}, {1, 0, 0}, {0.5f, std::sqrt(3.0f) / 2, 0}};  // every edge 1
  one.triangles = {{0, 1, 2}};
  const Ball all{glm::vec3(0.0f), 10.0f};
  SmoothOptions o;
  EXPECT_EQ(smoothing_iterations_for_radius(one, all, 1.0f, o), 0) << "no radius, no iterations";
  o.radius = 0.5f;
  EXPECT_EQ(smoothing_iterations_for_radius(one, all, 1.0f, o), 1) << "2 * 0.25 / (0.5 * 1)";
  o.radius = 1.0f;
  EXPECT_EQ(smoothing_iterations_for_radius(one, all, 1.0f, o), 4);
  EXPECT_EQ(smoothing_iterations_for_radius(one, all, 2.0f, o), 16) << "edges of half a face size";
  EXPECT_EQ(smoothing_iterations_for_radius(one, Ball{glm::vec3(5.0f), 1.0f}, 1.0f, o), 0)
      << "no triangle in the ball";
  o.radius = 10.0f;
  EXPECT_EQ(smoothing_iterations_for_radius(one, all, 100.0f, o), 1000000) << "bounded";

  o.radius = 0.3f;
  const TriMesh coarse = test::grid(10, 10, 0, 1, 0, 1), fine = test::grid(20, 20, 0, 1, 0, 1);
  const int nc = smoothing_iterations_for_radius(coarse, all, 1.0f, o);
  const int nf = smoothing_iterations_for_radius(fine, all, 1.0f, o);
  EXPECT_GT(nc, 10);
  EXPECT_EQ(nc, 27) << "edges 0.1, 0.1 and 0.1414: h^2 = 0.0133, 2 * 0.09 / (0.5 * 0.0133)";
  EXPECT_NEAR(double(nf) / nc, 4.0, 0.05)
      << "iterations go with 1 / h^2: " << nc << " and " << nf;
}
