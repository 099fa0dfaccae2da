// Tests of maskle::RayCaster (src/raycast.cpp, Embree).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include <glm/geometric.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/raycast.h"

namespace maskle {
namespace {

// Level-4 unit icosphere: faces lie at most ~1e-3 inside the sphere.
constexpr float kSphereTol = 2e-3f;

const TriMesh& sphere() {
  static const TriMesh m = test::icosphere(4);
  return m;
}

glm::vec3 reconstruct(const TriMesh& m, const RayHit& h) {
  const glm::uvec3 t = m.triangles[h.triangle];
  return h.barycentric.x * m.positions[t.x] + h.barycentric.y * m.positions[t.y] + h.barycentric.z * m.positions[t.z];
}

void expect_valid_barycentric(const RayHit& h, const char* what) {
  EXPECT_NEAR(h.barycentric.x + h.barycentric.y + h.barycentric.z, 1.0f, 1e-5f) << what << ": weights sum to 1";
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(h.barycentric[i], -1e-5f) << what << ": weight " << i << " non-negative";
    EXPECT_LE(h.barycentric[i], 1.0f + 1e-5f) << what << ": weight " << i << " at most 1";
  }
}

TEST(RayCaster, HitsSphereFromOutside) {
  const TriMesh& m = sphere();
  RayCaster rc(m.positions, m.triangles);
  for (const glm::vec3& d : test::random_directions(200, 1)) {
    const glm::vec3 origin = 3.0f * d;
    RayHit h = rc.intersect(origin, -d, 0.0f, 100.0f);
    ASSERT_TRUE(h.hit) << "ray from outside towards the centre must hit";
    EXPECT_NEAR(h.t, 2.0f, kSphereTol) << "enters the unit sphere at distance 2";
    ASSERT_LT(h.triangle, m.triangles.size()) << "triangle index in range";
    expect_valid_barycentric(h, "outside");
    const glm::vec3 p = origin - h.t * d;
    EXPECT_LT(glm::length(reconstruct(m, h) - p), 1e-4f) << "barycentric weights reconstruct the hit point";

    // A non-unit direction: t is measured in units of |direction|.
    RayHit h2 = rc.intersect(origin, -2.0f * d, 0.0f, 100.0f);
    ASSERT_TRUE(h2.hit) << "scaled direction still hits";
    EXPECT_NEAR(h2.t, 1.0f, kSphereTol) << "t halves when the direction doubles";
    EXPECT_EQ(h2.triangle, h.triangle) << "same triangle with a scaled direction";
  }
}

TEST(RayCaster, HitsSphereFromInside) {
  const TriMesh& m = sphere();
  RayCaster rc(m.positions, m.triangles);
  for (const glm::vec3& d : test::random_directions(200, 2)) {
    RayHit h = rc.intersect(glm::vec3(0.0f), d, 0.0f, 10.0f);
    ASSERT_TRUE(h.hit) << "ray from the centre must hit";
    EXPECT_NEAR(h.t, 1.0f, kSphereTol) << "unit radius";
    expect_valid_barycentric(h, "inside");
    EXPECT_LT(glm::length(reconstruct(m, h) - h.t * d), 1e-4f) << "barycentric weights reconstruct the hit point";
  }
  const glm::vec3 o(0.3f, 0.0f, 0.0f);
  RayHit px = rc.intersect(o, {1, 0, 0}, 0.0f, 10.0f);
  RayHit nx = rc.intersect(o, {-1, 0, 0}, 0.0f, 10.0f);
  ASSERT_TRUE(px.hit && nx.hit) << "off-centre inside rays hit both ways";
  EXPECT_NEAR(px.t, 0.7f, kSphereTol) << "+x from x=0.3";
  EXPECT_NEAR(nx.t, 1.3f, kSphereTol) << "-x from x=0.3";
}

TEST(RayCaster, Misses) {
  const TriMesh& m = sphere();
  RayCaster rc(m.positions, m.triangles);
  EXPECT_FALSE(rc.intersect({0, 0, -3}, {0, 0, -1}, 0.0f, 100.0f).hit) << "pointing away from the sphere";
  EXPECT_FALSE(rc.intersect({0, 1.5f, -3}, {0, 0, 1}, 0.0f, 100.0f).hit) << "passing beside the sphere";
  EXPECT_FALSE(rc.intersect({0, 0, -3}, {0, 0, 0}, 0.0f, 100.0f).hit) << "zero direction never hits";
}

TEST(RayCaster, RespectsTNearAndTFar) {
  const TriMesh& m = sphere();
  RayCaster rc(m.positions, m.triangles);
  const glm::vec3 o(0, 0, -3), d(0, 0, 1);  // crossings at t = 2 and t = 4
  RayHit all = rc.intersect(o, d, 0.0f, 10.0f);
  ASSERT_TRUE(all.hit) << "full range hits";
  EXPECT_NEAR(all.t, 2.0f, kSphereTol) << "nearest crossing first";
  EXPECT_FALSE(rc.intersect(o, d, 0.0f, 1.5f).hit) << "t_far before the first crossing";
  RayHit second = rc.intersect(o, d, 2.5f, 10.0f);
  ASSERT_TRUE(second.hit) << "t_near past the first crossing finds the second";
  EXPECT_NEAR(second.t, 4.0f, kSphereTol) << "the far side";
  EXPECT_FALSE(rc.intersect(o, d, 2.5f, 3.5f).hit) << "window between the crossings";
  RayHit window = rc.intersect(o, d, 1.9f, 2.1f);
  EXPECT_TRUE(window.hit) << "window around the first crossing";
  EXPECT_GE(window.t, 1.9f) << "t >= t_near";
  EXPECT_LE(window.t, 2.1f) << "t <= t_far";
  EXPECT_FALSE(rc.intersect(o, d, 5.0f, 1.0f).hit) << "empty interval t_far < t_near";
}

TEST(RayCaster, GridHitReportsTheRightTriangle) {
  const TriMesh g = test::grid(4, 4, -1, 1, -1, 1, 0.25f);
  RayCaster rc(g.positions, g.triangles);
  const glm::vec3 o(0.3f, -0.6f, 2.0f);
  RayHit h = rc.intersect(o, {0, 0, -1}, 0.0f, 10.0f);
  ASSERT_TRUE(h.hit) << "vertical ray hits the grid";
  EXPECT_NEAR(h.t, 1.75f, 1e-5f) << "plane at z = 0.25";
  expect_valid_barycentric(h, "grid");
  EXPECT_LT(glm::length(reconstruct(g, h) - glm::vec3(0.3f, -0.6f, 0.25f)), 1e-5f)
      << "the reported triangle and weights contain the hit point";
}

TEST(RayCaster, EmptyCasterMisses) {
  RayCaster none({}, {});
  EXPECT_FALSE(none.intersect({0, 0, 0}, {0, 0, 1}, 0.0f, 1e30f).hit) << "no geometry at all";
  EXPECT_FALSE(none.intersect({0, 0, 0}, {0, 0, -1}, 0.0f, 1e30f).hit) << "no geometry, the other way";
  RayCaster no_triangles({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {});
  EXPECT_FALSE(no_triangles.intersect({0.1f, 0.1f, -1}, {0, 0, 1}, 0.0f, 10.0f).hit) << "positions, no triangles";
}

TEST(RayCaster, DegenerateTrianglesAreHarmless) {
  // A zero-area triangle next to a good one: rays still find the good one.
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 2, 0}};
  std::vector<glm::uvec3> t = {{0, 1, 1}, {0, 1, 2}, {3, 3, 3}};
  RayCaster rc(p, t);
  RayHit h = rc.intersect({0.2f, 0.2f, 1}, {0, 0, -1}, 0.0f, 10.0f);
  ASSERT_TRUE(h.hit) << "the good triangle is hit";
  EXPECT_EQ(h.triangle, 1u) << "index of the caller's triangle";
}

TEST(RayCaster, BadIndexThrows) {
  try {
    RayCaster rc({{0, 0, 0}, {1, 0, 0}}, {{0, 1, 2}});
    FAIL() << "an index past the positions must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::fit) << "fit error";
    EXPECT_EQ(e.field(), "raycast") << "stage field";
  }
}

TEST(RayCaster, ManyCastersCoexist) {
  const TriMesh& m = sphere();
  std::vector<std::unique_ptr<RayCaster>> casters;
  for (int i = 0; i < 4; ++i) casters.push_back(std::make_unique<RayCaster>(m.positions, m.triangles));
  casters.erase(casters.begin() + 1);  // release one while the others live
  for (auto& c : casters) EXPECT_TRUE(c->intersect({0, 0, 0}, {1, 0, 0}, 0, 10).hit) << "each caster works";
}

TEST(RayCaster, ConcurrentQueriesMatchSingleThread) {
  const TriMesh& m = sphere();
  RayCaster rc(m.positions, m.triangles);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  const auto dirs = test::random_directions(4000, 8);
  std::vector<glm::vec3> origins;
  for (size_t i = 0; i < dirs.size(); ++i) origins.push_back({u(rng), u(rng), u(rng)});

  auto run = [&](size_t i) {
    return std::make_pair(rc.intersect(origins[i], dirs[i], 0.0f, 10.0f), rc.intersect(origins[i], -dirs[i], 0.0f, 10.0f));
  };
  std::vector<std::pair<RayHit, RayHit>> expected(dirs.size()), got(dirs.size());
  for (size_t i = 0; i < dirs.size(); ++i) expected[i] = run(i);

  const unsigned n_threads = 8;
  std::vector<std::thread> threads;
  for (unsigned k = 0; k < n_threads; ++k)
    threads.emplace_back([&, k] {
      for (size_t i = k; i < dirs.size(); i += n_threads) got[i] = run(i);
    });
  for (auto& th : threads) th.join();

  size_t hits = 0;
  for (size_t i = 0; i < dirs.size(); ++i) {
    for (int w = 0; w < 2; ++w) {
      const RayHit& a = w ? expected[i].second : expected[i].first;
      const RayHit& b = w ? got[i].second : got[i].first;
      ASSERT_EQ(a.hit, b.hit) << "ray " << i << " mode " << w << ": same hit flag";
      if (!a.hit) continue;
      ++hits;
      ASSERT_EQ(a.triangle, b.triangle) << "ray " << i << " mode " << w << ": same triangle";
      ASSERT_EQ(a.t, b.t) << "ray " << i << " mode " << w << ": same t";
      ASSERT_EQ(a.barycentric, b.barycentric) << "ray " << i << " mode " << w << ": same barycentric";
    }
  }
  EXPECT_GT(hits, dirs.size() / 4) << "many rays hit (the test is not vacuous)";
}

}  // namespace
}  // namespace maskle
