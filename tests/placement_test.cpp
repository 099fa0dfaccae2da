#include "maskle/placement.h"

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "helpers.h"

using namespace maskle;

static Maskle landmark_mask() {
  TriMesh m;
  MarkerPoints p = test::canonical_markers();
  MarkerIndices lm;
  for (int k = 0; k < marker_count; ++k) {
    m.positions.push_back(p[k]);
    lm[k] = uint32_t(k);
  }
  m.positions.push_back({0.0f, 0.3f, 0.2f});
  m.triangles = {{0, 1, 10}};
  return test::maskle_from_mesh(
      m, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
}

TEST(Placement, RecoversAKnownSimilarityTransform) {
  Maskle mask = landmark_mask();
  const float s = 1.7f;
  const glm::mat3 R = glm::mat3(glm::rotate(glm::mat4(1.0f), 0.6f, glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f))));
  const glm::vec3 t(0.4f, -2.0f, 5.0f);
  MarkerPoints face;
  for (int k = 0; k < marker_count; ++k) face[k] = s * (R * mask.positions[k]) + t;
  PlacementOptions o;
  o.front_offset = 0.0f;
  Placement pl = place_maskle(mask, face, nullptr, o);
  EXPECT_NEAR(pl.scale, s, 1e-4f) << "scale";
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(pl.rotation[c][r], R[c][r], 1e-4f) << "rotation " << c << "," << r;
  EXPECT_LT(pl.landmark_rms, 1e-4f) << "landmarks land on the markers";
  for (const glm::vec3& p : mask.positions) {
    glm::vec3 expected = s * (R * p) + t;
    EXPECT_LT(glm::length(pl.apply(p) - expected), 1e-4f) << "vertex placed like the similarity";
  }
  const glm::vec3 back = -face_frame(test::canonical_markers()).z;
  EXPECT_GT(glm::dot(pl.tongue_direction, R * back), 0.9999f) << "no tongue: beta is the mask's back axis";
}

TEST(Placement, AimsTheTongueAtTheMouthSlit) {
  Maskle mask = landmark_mask();
  MarkerPoints face;
  for (int k = 0; k < marker_count; ++k) face[k] = mask.positions[k];
  // Move only the face's slit markers down: the mask must follow across the tongue direction.
  face[upper_lip_bottom].y -= 0.05f;
  face[lower_lip_top].y -= 0.05f;
  PlacementOptions o;
  o.front_offset = 0.0f;
  Placement pl = place_maskle(mask, face, nullptr, o);
  glm::vec3 slit = 0.5f * (pl.apply(mask.positions[upper_lip_bottom]) + pl.apply(mask.positions[lower_lip_top]));
  glm::vec3 target = 0.5f * (face[upper_lip_bottom] + face[lower_lip_top]);
  glm::vec3 d = slit - target;
  d -= glm::dot(d, pl.tongue_direction) * pl.tongue_direction;
  EXPECT_LT(glm::length(d), 1e-5f) << "the slit lies on the tongue's line";
}
