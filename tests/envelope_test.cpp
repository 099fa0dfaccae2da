#include "maskle/envelope.h"

#include <gtest/gtest.h>

using namespace maskle;

TEST(Envelope, InnerFullOuterNothingAndRowsSumToOne) {
  std::vector<glm::vec3> joints = {{0, 0, -5}, {0, 0, 0}, {1, 0, 0}};
  std::vector<glm::vec3> tails = joints;
  std::vector<glm::vec3> p = {{0, 0, 0}, {0.05f, 0, 0}, {0.5f, 0, 0}, {0, 3, 0}};
  EnvelopeOptions o;
  o.inner_radius = 0.1f;
  o.outer_radius = 0.6f;
  WeightRows w = envelope_weights(p, joints, tails, 1.0f, o);
  EXPECT_FLOAT_EQ(w[0 * 3 + 1], 1.0f) << "at the joint: full weight";
  EXPECT_FLOAT_EQ(w[1 * 3 + 1], 1.0f) << "inside the inner radius";
  EXPECT_NEAR(w[2 * 3 + 1], w[2 * 3 + 2], 1e-6f) << "halfway: both bones alike";
  EXPECT_FLOAT_EQ(w[3 * 3 + 0], 1.0f) << "far away: the root";
  for (size_t v = 0; v < p.size(); ++v) EXPECT_NEAR(w[v * 3] + w[v * 3 + 1] + w[v * 3 + 2], 1.0f, 1e-6f) << "row " << v;
}
