#include "maskle/skin_weights.h"

#include <gtest/gtest.h>

using namespace maskle;

TEST(SkinWeights, KeepsFourHeaviestFirstWithExactSums) {
  std::vector<float> dense = {0.05f, 0.3f, 0.1f, 0.25f, 0.2f, 0.1f,   // 6 influences
                              1.0f,  0.0f, 0.0f, 0.0f,  0.0f, 0.0f,   // root only
                              0.0f,  0.0f, 0.0f, 0.0f,  0.0f, 0.0f,   // empty row
                              0.0f,  0.7f, 0.0f, 0.0f,  0.3f, 0.0f};  // two
  std::vector<glm::u16vec4> j;
  std::vector<glm::vec4> w;
  limit_skin_weights(dense, 6, j, w);
  ASSERT_EQ(j.size(), 4u) << "one joint row per vertex";
  EXPECT_EQ(j[0], glm::u16vec4(1, 3, 4, 2)) << "heaviest first, ties by joint index";
  EXPECT_GE(w[0].x, w[0].y) << "weights sorted heaviest first (slot 0 >= 1)";
  EXPECT_GE(w[0].y, w[0].z) << "weights sorted heaviest first (slot 1 >= 2)";
  EXPECT_GE(w[0].z, w[0].w) << "weights sorted heaviest first (slot 2 >= 3)";
  for (size_t v = 0; v < w.size(); ++v)
    EXPECT_EQ(((w[v].x + w[v].y) + w[v].z) + w[v].w, 1.0f) << "exact float sum, vertex " << v;
  EXPECT_EQ(j[1], glm::u16vec4(0)) << "root only";
  EXPECT_EQ(w[2], glm::vec4(1, 0, 0, 0)) << "an empty row goes to the root";
  EXPECT_EQ(j[3], glm::u16vec4(1, 4, 0, 0)) << "unused slots are joint 0";
  EXPECT_EQ(w[3].z, 0.0f) << "unused slot has zero weight";
  EXPECT_NEAR(w[3].x, 0.7f, 1e-6f) << "the two-influence row keeps its 0.7";
}

TEST(SkinWeights, SmoothLimitFadesTheLastKeptInfluence) {
  std::vector<float> dense = {0.4f, 0.3f, 0.1f, 0.1f, 0.1f};
  std::vector<glm::u16vec4> j;
  std::vector<glm::vec4> w;
  SkinLimitOptions o;
  o.smooth_limit = true;
  limit_skin_weights(dense, 5, j, w, o);
  EXPECT_EQ(w[0].z, 0.0f) << "weights equal to the dropped one fade to zero";
  EXPECT_EQ(((w[0].x + w[0].y) + w[0].z) + w[0].w, 1.0f) << "exact float sum after the smooth limit";
}
