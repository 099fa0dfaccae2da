#include "maskle/smooth.h"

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
