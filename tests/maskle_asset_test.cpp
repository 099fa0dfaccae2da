// Tests of the Maskle asset: fan triangulation, joint anchors and the invariant checks.
#include "maskle/maskle_asset.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>

#include "helpers.h"
#include "maskle/error.h"

namespace maskle {
namespace {

// A small flat mask made in code: a 4 x 2 grid of quads in the plane z = 0.1 (x -0.04..0.04,
// y -0.02..0.02), plus one triangle, with two joints and landmarks on distinct vertices.
Maskle good_maskle() {
  Maskle m;
  m.name = "test";
  const int nx = 4, ny = 2;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.positions.push_back({-0.04f + 0.02f * i, -0.02f + 0.02f * j, 0.1f});
  auto id = [&](int i, int j) { return uint32_t(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  m.positions.push_back({0.0f, 0.03f, 0.1f});  // vertex 15, a triangle above the top row
  m.faces.push_back({id(1, 2), id(3, 2), 15});
  m.triangles = triangulate_faces(m.faces);
  m.joint_names = {"rest", "jaw"};
  m.joint_parents = {-1, 0};
  const uint32_t V = m.vertex_count();
  for (uint32_t v = 0; v < V; ++v) {
    const float w = m.positions[v].y < 0.0f ? 0.75f : 0.0f;
    m.weights.push_back(1.0f - w);
    m.weights.push_back(w);
  }
  for (int i = 0; i < marker_count; ++i) m.landmarks[i] = uint32_t(i);
  m.tongue = {5, 6, 7};
  m.anchors.push_back(make_anchor({0.0f, 0.0f, 0.0f}, m.positions, m.triangles, 0.05f));
  m.anchors.push_back(make_anchor({0.0f, -0.03f, 0.05f}, m.positions, m.triangles, 0.05f));
  return m;
}

// Runs validate_maskle and returns the error message ("" when it accepted the Maskle).
std::string rejection(const Maskle& m) {
  try {
    validate_maskle(m, "mask.glb");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << "validate_maskle must throw an input error: " << e.message();
    EXPECT_EQ(e.file(), "mask.glb") << "the error must name the file: " << e.message();
    return e.message();
  }
  return "";
}

// Expects validate_maskle to reject `m` with `field` in the error's field.
void expect_rejected(const Maskle& m, const std::string& field, const std::string& what) {
  try {
    validate_maskle(m, "mask.glb");
    ADD_FAILURE() << "validate_maskle accepted a Maskle with " << what;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << what << ": must be an input error";
    EXPECT_EQ(e.field(), field) << what << ": wrong field in \"" << e.message() << "\"";
    EXPECT_NE(e.message().find(field), std::string::npos) << what << ": message must name the field";
  }
}

TEST(TriangulateFaces, FansQuadsAndKeepsTriangles) {
  const auto tris = triangulate_faces({{0, 1, 2, 3}, {4, 5, 6}});
  ASSERT_EQ(tris.size(), 3u) << "a quad gives two triangles and a triangle one";
  EXPECT_EQ(tris[0], glm::uvec3(0, 1, 2)) << "quad a,b,c,d -> a,b,c first";
  EXPECT_EQ(tris[1], glm::uvec3(0, 2, 3)) << "quad a,b,c,d -> a,c,d second";
  EXPECT_EQ(tris[2], glm::uvec3(4, 5, 6)) << "a triangle is kept as it is";
  EXPECT_TRUE(triangulate_faces({}).empty()) << "no faces, no triangles";
}

TEST(Anchor, PositionOnTheTriangleWithZeroOffset) {
  const std::vector<glm::vec3> p = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}};
  const std::vector<glm::uvec3> t = {{0, 1, 2}};
  JointAnchor a;
  a.triangle = 0;
  a.barycentric = {0.5f, 0.25f, 0.25f};
  const glm::vec3 q = anchor_position(a, p, t, 1.0f);
  EXPECT_NEAR(q.x, 0.5f, 1e-6f) << "barycentric point x";
  EXPECT_NEAR(q.y, 0.5f, 1e-6f) << "barycentric point y";
  EXPECT_NEAR(q.z, 0.0f, 1e-6f) << "barycentric point z";
  a.offset = {0.1f, 0.2f, 0.3f};
  const glm::vec3 r = anchor_position(a, p, t, 2.0f);
  // Frame: e1 = +X, e3 = +Z (counter-clockwise seen from +Z), e2 = e3 x e1 = +Y.
  EXPECT_NEAR(r.x, 0.5f + 0.2f, 1e-6f) << "offset.x along e1 times size";
  EXPECT_NEAR(r.y, 0.5f + 0.4f, 1e-6f) << "offset.y along e2 times size";
  EXPECT_NEAR(r.z, 0.6f, 1e-6f) << "offset.z along the normal times size";
}

TEST(Anchor, MakeAnchorPicksTheNearestTriangleAndClampsTheBarycentric) {
  const TriMesh g = test::grid(4, 4, -1.0f, 1.0f, -1.0f, 1.0f, 0.0f);
  // Beside the grid, far off its +X edge: the closest point lies on the edge x = 1.
  const JointAnchor a = make_anchor({3.0f, 0.1f, 0.5f}, g.positions, g.triangles, 1.0f);
  const glm::uvec3 t = g.triangles[a.triangle];
  const glm::vec3 base =
      a.barycentric.x * g.positions[t.x] + a.barycentric.y * g.positions[t.y] + a.barycentric.z * g.positions[t.z];
  EXPECT_NEAR(base.x, 1.0f, 1e-6f) << "closest point is on the grid's right edge";
  EXPECT_NEAR(base.y, 0.1f, 1e-6f) << "closest point keeps the joint's y";
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(a.barycentric[k], -1e-6f) << "barycentric clamped to the triangle, corner " << k;
    EXPECT_LE(a.barycentric[k], 1.0f + 1e-6f) << "barycentric clamped to the triangle, corner " << k;
  }
  EXPECT_NEAR(a.barycentric.x + a.barycentric.y + a.barycentric.z, 1.0f, 1e-6f) << "barycentric sums to 1";

  // Directly above a vertex shared by several triangles: the lowest index wins the tie.
  const JointAnchor b = make_anchor({0.0f, 0.0f, 1.0f}, g.positions, g.triangles, 1.0f);
  uint32_t first = 0;
  for (uint32_t i = 0; i < g.triangles.size(); ++i) {
    const glm::uvec3 tr = g.triangles[i];
    const uint32_t centre = 2 * 5 + 2;  // vertex (0, 0)
    if (tr.x == centre || tr.y == centre || tr.z == centre) {
      first = i;
      break;
    }
  }
  EXPECT_EQ(b.triangle, first) << "ties between triangles go to the lowest index";
}

TEST(Anchor, RoundTripInFrontBehindAndBesideTheMask) {
  const TriMesh g = test::grid(6, 4, -0.05f, 0.05f, -0.03f, 0.03f, 0.17f);
  const float size = 0.0659f;
  const std::vector<glm::vec3> joints = {
      {0.01f, 0.005f, 0.19f},    // in front
      {0.0f, 0.0275f, 0.0161f},  // far behind (a "rest" joint inside the head)
      {-0.02f, -0.01f, 0.15f},   // just behind
      {0.08f, 0.0f, 0.17f},      // beside, in the plane
      {-0.07f, 0.05f, 0.12f},    // beside and behind, off a corner
      {0.0f, 0.0f, 0.17f},       // on the mask
  };
  for (const glm::vec3& j : joints) {
    const JointAnchor a = make_anchor(j, g.positions, g.triangles, size);
    ASSERT_LT(a.triangle, g.triangles.size()) << "anchor triangle in range";
    const glm::vec3 q = anchor_position(a, g.positions, g.triangles, size);
    EXPECT_LT(glm::length(q - j), 1e-6f) << "anchor reproduces joint (" << j.x << ", " << j.y << ", " << j.z
                                         << "), got (" << q.x << ", " << q.y << ", " << q.z << ")";
  }
}

TEST(Anchor, RoundTripOnACurvedMask) {
  const TriMesh s = test::icosphere(1, 0.08f, {0.0f, 0.7f, 0.1f});
  const float size = 0.066f;
  for (const glm::vec3& j :
       {glm::vec3(0.0f, 0.7f, 0.1f), glm::vec3(0.03f, 0.75f, 0.2f), glm::vec3(-0.1f, 0.6f, 0.05f)}) {
    const JointAnchor a = make_anchor(j, s.positions, s.triangles, size);
    const glm::vec3 q = anchor_position(a, s.positions, s.triangles, size);
    EXPECT_LT(glm::length(q - j), 1e-6f) << "round trip on a sphere for joint (" << j.x << ", " << j.y << ", " << j.z
                                         << ")";
  }
}

TEST(Anchor, FollowsARigidMotionAndUniformScaleOfTheMask) {
  const TriMesh g = test::grid(5, 3, -0.05f, 0.05f, -0.03f, 0.03f, 0.17f);
  const float size = 0.0659f;
  const std::vector<glm::vec3> joints = {
      {0.0f, 0.0275f, 0.0161f}, {0.03f, 0.0024f, 0.1708f}, {-0.0337f, 0.09f, 0.172f}, {0.0f, -0.015f, 0.14f}};
  const glm::mat4 m = test::similarity();
  const float s = test::similarity_scale;
  const std::vector<glm::vec3> moved = test::transformed(m, g.positions);
  for (const glm::vec3& j : joints) {
    const JointAnchor a = make_anchor(j, g.positions, g.triangles, size);
    const glm::vec3 expected(m * glm::vec4(j, 1.0f));
    const glm::vec3 q = anchor_position(a, moved, g.triangles, size * s);
    EXPECT_LT(glm::length(q - expected), 1e-5f)
        << "the anchor of joint (" << j.x << ", " << j.y << ", " << j.z << ") must follow the mask's similarity";
  }
}

TEST(Anchor, MakeAnchorRejectsAnEmptyMaskOrZeroSize) {
  const TriMesh g = test::grid(1, 1, 0.0f, 1.0f, 0.0f, 1.0f);
  EXPECT_THROW(make_anchor({0, 0, 0}, g.positions, {}, 1.0f), Error) << "no triangles to anchor on";
  EXPECT_THROW(make_anchor({0, 0, 0}, g.positions, g.triangles, 0.0f), Error) << "a zero face size";
}

TEST(ValidateMaskle, AcceptsAGoodMaskle) {
  const Maskle m = good_maskle();
  EXPECT_EQ(rejection(m), "") << "a good Maskle must be accepted";
}

TEST(ValidateMaskle, RejectsBadMeshAndFaces) {
  {
    Maskle m = good_maskle();
    m.positions.clear();
    expect_rejected(m, "positions", "an empty mesh");
  }
  {
    Maskle m = good_maskle();
    m.faces.clear();
    m.triangles.clear();
    expect_rejected(m, "extras.maskle.faces", "no faces");
  }
  {
    Maskle m = good_maskle();
    m.faces[2] = {1, 2};
    m.triangles = triangulate_faces(m.faces);
    expect_rejected(m, "extras.maskle.faces", "a two-corner face");
  }
  {
    Maskle m = good_maskle();
    m.faces[2] = {0, 1, 2, 3, 4};
    m.triangles = triangulate_faces(m.faces);
    expect_rejected(m, "extras.maskle.faces", "a pentagon");
  }
  {
    Maskle m = good_maskle();
    m.faces[1][2] = m.vertex_count();
    m.triangles = triangulate_faces(m.faces);
    expect_rejected(m, "extras.maskle.faces", "a face corner out of range");
  }
  {
    Maskle m = good_maskle();
    m.triangles.pop_back();
    expect_rejected(m, "triangles", "too few triangles");
  }
  {
    Maskle m = good_maskle();
    std::swap(m.triangles[0], m.triangles[1]);
    expect_rejected(m, "triangles", "triangles not matching the faces' fan split");
  }
  {
    Maskle m = good_maskle();
    m.positions[3].y = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(m, "positions", "a NaN position");
  }
}

TEST(ValidateMaskle, RejectsBadJoints) {
  {
    Maskle m = good_maskle();
    m.joint_names.clear();
    expect_rejected(m, "joint_names", "no joints");
  }
  {
    Maskle m = good_maskle();
    m.joint_parents = {-1};
    expect_rejected(m, "joint_parents", "a parent list of the wrong size");
  }
  {
    Maskle m = good_maskle();
    m.joint_parents = {1, -1};
    expect_rejected(m, "joint_parents", "the root not at index 0");
  }
  {
    Maskle m = good_maskle();
    m.joint_parents = {-1, 5};
    expect_rejected(m, "joint_parents", "a parent index out of range");
  }
  {
    Maskle m = good_maskle();
    m.joint_parents = {-1, -1};
    expect_rejected(m, "joint_parents", "a second root");
  }
  {
    Maskle m = good_maskle();
    m.joint_names = {"rest", "a", "b"};
    m.joint_parents = {-1, 2, 1};
    m.weights.clear();
    for (uint32_t v = 0; v < m.vertex_count(); ++v) m.weights.insert(m.weights.end(), {1.0f, 0.0f, 0.0f});
    m.anchors.push_back(m.anchors[1]);
    expect_rejected(m, "joint_parents", "a parent cycle");
  }
  {
    Maskle m = good_maskle();
    m.joint_names[1] = "rest";
    expect_rejected(m, "joint_names", "a duplicated joint name");
  }
}

TEST(ValidateMaskle, RejectsBadWeights) {
  {
    Maskle m = good_maskle();
    m.weights.pop_back();
    expect_rejected(m, "weights", "weights of the wrong size");
  }
  {
    Maskle m = good_maskle();
    m.weights[0] = 1.5f;
    m.weights[1] = -0.5f;
    expect_rejected(m, "weights", "a negative weight");
  }
  {
    Maskle m = good_maskle();
    m.weights[2] = std::numeric_limits<float>::infinity();
    expect_rejected(m, "weights", "an infinite weight");
  }
  {
    Maskle m = good_maskle();
    m.weights[4] = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(m, "weights", "a NaN weight");
  }
  {
    Maskle m = good_maskle();
    m.weights[6] = 0.9f;
    m.weights[7] = 0.0f;
    expect_rejected(m, "weights", "a row summing to 0.9");
  }
  {
    Maskle m = good_maskle();
    m.weights[6] += 5e-5f;  // within the 1e-4 tolerance
    EXPECT_EQ(rejection(m), "") << "a row off by 5e-5 is within tolerance";
  }
}

TEST(ValidateMaskle, RejectsBadLandmarksAndTongue) {
  {
    Maskle m = good_maskle();
    m.landmarks[upper_lip_top] = m.vertex_count();
    expect_rejected(m, "extras.maskle.landmarks", "a landmark out of range");
  }
  {
    Maskle m = good_maskle();
    m.landmarks[eye_right_outer] = m.landmarks[mouth_corner_left];
    expect_rejected(m, "extras.maskle.landmarks", "a duplicated landmark");
  }
  {
    Maskle m = good_maskle();
    m.tongue.push_back(m.vertex_count() + 3);
    expect_rejected(m, "extras.maskle.tongue", "a tongue vertex out of range");
  }
}

TEST(ValidateMaskle, RejectsBadAnchors) {
  {
    Maskle m = good_maskle();
    m.anchors.pop_back();
    expect_rejected(m, "anchors", "one anchor missing");
  }
  {
    Maskle m = good_maskle();
    m.anchors[1].triangle = uint32_t(m.triangles.size());
    expect_rejected(m, "anchors.jaw", "an anchor triangle out of range");
  }
  {
    Maskle m = good_maskle();
    m.anchors[1].barycentric = {0.5f, 0.5f, 0.5f};
    expect_rejected(m, "anchors.jaw", "a barycentric summing to 1.5");
  }
  {
    Maskle m = good_maskle();
    m.anchors[0].offset.z = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(m, "anchors.rest", "a NaN offset");
  }
}

TEST(ValidateMaskle, RejectsAFitSettingOutOfRange) {
  for (int bad : {-1, 1001}) {
    Maskle m = good_maskle();
    m.fit.smooth = bad;
    expect_rejected(m, "fit.smooth", "smoothing " + std::to_string(bad));
  }
  Maskle m = good_maskle();
  m.fit.smooth = 1000;
  EXPECT_EQ(rejection(m), "") << "1000 iterations is allowed";
  for (double bad : {0.0, -0.5, 10.5}) {
    Maskle r = good_maskle();
    r.fit.smooth_radius = bad;
    expect_rejected(r, "fit.smooth_radius", "smoothing radius " + std::to_string(bad));
  }
  m.fit.smooth_radius = 0.22;
  expect_rejected(m, "fit.smooth_radius", "iterations and a radius");
  m.fit.smooth.reset();
  EXPECT_EQ(rejection(m), "") << "a radius alone is allowed";
}

}  // namespace
}  // namespace maskle
