// Tests of maskle::TriangleTree (src/spatial.cpp, CGAL AABB tree) and maskle::PointTree.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include <glm/geometric.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/spatial.h"

namespace maskle {
namespace {

constexpr float kSphereTol = 2e-3f;  // level-4 unit icosphere: faces at most ~1e-3 inside

const TriMesh& sphere() {
  static const TriMesh m = test::icosphere(4);
  return m;
}

// A 4x4 grid in z = 0 over [-1, 1]^2.
const TriMesh& plane() {
  static const TriMesh m = test::grid(4, 4, -1, 1, -1, 1, 0.0f);
  return m;
}

glm::vec3 reconstruct(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& t, const ClosestPoint& c) {
  const glm::uvec3 f = t[c.triangle];
  return c.barycentric.x * p[f.x] + c.barycentric.y * p[f.y] + c.barycentric.z * p[f.z];
}

void expect_valid_barycentric(const ClosestPoint& c, const char* what) {
  EXPECT_NEAR(c.barycentric.x + c.barycentric.y + c.barycentric.z, 1.0f, 1e-6f) << what << ": weights sum to 1";
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(c.barycentric[i], 0.0f) << what << ": weight " << i << " non-negative";
    EXPECT_LE(c.barycentric[i], 1.0f) << what << ": weight " << i << " at most 1";
  }
}

TEST(TriangleTree, TriangleAgainstPlane) {
  TriangleTree tree(plane().positions, plane().triangles);
  ASSERT_FALSE(tree.empty()) << "grid has triangles";
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, -0.5f}, {0.4f, 0.1f, 0.5f}, {0.1f, 0.4f, 0.5f}))
      << "a triangle crossing the plane intersects";
  EXPECT_FALSE(tree.intersects_triangle({0.1f, 0.1f, 0.1f}, {0.4f, 0.1f, 0.1f}, {0.1f, 0.4f, 0.1f}))
      << "a parallel triangle above the plane does not";
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, 0.0f}, {0.4f, 0.1f, 0.5f}, {0.1f, 0.4f, 0.5f}))
      << "a triangle touching the plane at one vertex does (exact predicates)";
  EXPECT_TRUE(tree.intersects_triangle({0.5f, 0.5f, 0.0f}, {0.8f, 0.5f, 0.5f}, {0.5f, 0.8f, 0.5f}))
      << "touching at a grid vertex";
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, 0.0f}, {0.4f, 0.1f, 0.0f}, {0.1f, 0.4f, 0.0f}))
      << "a coplanar triangle overlapping the grid";
  EXPECT_FALSE(tree.intersects_triangle({1.5f, 0.1f, -0.5f}, {1.8f, 0.1f, 0.5f}, {1.5f, 0.4f, 0.5f}))
      << "a crossing triangle outside the grid's extent";
}

TEST(TriangleTree, DegenerateQueryTriangles) {
  TriangleTree tree(plane().positions, plane().triangles);
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, -1.0f}, {0.1f, 0.1f, 1.0f}, {0.1f, 0.1f, 0.5f}))
      << "collinear corners: the segment through the plane intersects";
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, 0.5f}, {0.1f, 0.1f, -1.0f}, {0.1f, 0.1f, 1.0f}))
      << "collinear, longest edge not first";
  EXPECT_TRUE(tree.intersects_triangle({0.1f, 0.1f, -1.0f}, {0.1f, 0.1f, -1.0f}, {0.1f, 0.1f, 1.0f}))
      << "repeated corner: segment through the plane";
  EXPECT_FALSE(tree.intersects_triangle({0.1f, 0.1f, 0.2f}, {0.1f, 0.1f, 1.0f}, {0.1f, 0.1f, 0.5f}))
      << "collinear segment above the plane";
  EXPECT_TRUE(tree.intersects_triangle({0.3f, 0.2f, 0.0f}, {0.3f, 0.2f, 0.0f}, {0.3f, 0.2f, 0.0f}))
      << "a point on the plane";
  EXPECT_FALSE(tree.intersects_triangle({0.3f, 0.2f, 0.1f}, {0.3f, 0.2f, 0.1f}, {0.3f, 0.2f, 0.1f}))
      << "a point above the plane";
}

TEST(TriangleTree, SegmentFirstCrossingOnSphere) {
  const TriMesh& m = sphere();
  TriangleTree tree(m.positions, m.triangles);
  for (const glm::vec3& d : test::random_directions(100, 3)) {
    float t = -1.0f;
    ASSERT_TRUE(tree.intersects_segment(-3.0f * d, 3.0f * d, &t)) << "a diameter segment crosses the sphere";
    EXPECT_NEAR(t, 2.0f / 6.0f, kSphereTol / 6.0f) << "first crossing is the near side (enters at distance 2 of 6)";
    EXPECT_TRUE(tree.intersects_segment(-3.0f * d, 3.0f * d)) << "without t too";
    float t_in = -1.0f;
    ASSERT_TRUE(tree.intersects_segment(glm::vec3(0.0f), 2.0f * d, &t_in)) << "from the centre outwards";
    EXPECT_NEAR(t_in, 0.5f, kSphereTol / 2.0f) << "crosses at radius 1 of 2";
  }
  float t = 42.0f;
  EXPECT_FALSE(tree.intersects_segment({0, 0, 0}, {0.5f, 0, 0}, &t)) << "segment inside the sphere";
  EXPECT_FALSE(tree.intersects_segment({0, 1.5f, -3}, {0, 1.5f, 3}, &t)) << "segment beside the sphere";
  EXPECT_FALSE(tree.intersects_segment({0, 0, 1.5f}, {0, 0, 3}, &t)) << "segment outside, pointing away";
  EXPECT_EQ(t, 42.0f) << "t untouched on a miss";
}

TEST(TriangleTree, SegmentOnPlane) {
  TriangleTree tree(plane().positions, plane().triangles);
  float t = -1.0f;
  ASSERT_TRUE(tree.intersects_segment({0.3f, 0.2f, 1.0f}, {0.3f, 0.2f, -3.0f}, &t)) << "vertical segment crosses";
  EXPECT_NEAR(t, 0.25f, 1e-6f) << "crossing at z = 0 is a quarter of the way";
  ASSERT_TRUE(tree.intersects_segment({-2.0f, 0.1f, 0.0f}, {2.0f, 0.1f, 0.0f}, &t)) << "coplanar segment overlaps";
  EXPECT_NEAR(t, 0.25f, 1e-6f) << "coplanar overlap starts at the grid edge x = -1";
  ASSERT_TRUE(tree.intersects_segment({0.3f, 0.2f, 0.0f}, {0.3f, 0.2f, 0.0f}, &t)) << "a point segment on the plane";
  EXPECT_EQ(t, 0.0f) << "point segment: t = 0";
  EXPECT_FALSE(tree.intersects_segment({0.3f, 0.2f, 0.5f}, {0.3f, 0.2f, 0.5f}, &t)) << "a point segment above";
  ASSERT_TRUE(tree.intersects_segment({0.3f, 0.2f, 0.0f}, {0.3f, 0.2f, 1.0f}, &t)) << "starts on the plane";
  EXPECT_EQ(t, 0.0f) << "touching at the start: t = 0";
}

TEST(TriangleTree, ClosestPointOnSphere) {
  const TriMesh& m = sphere();
  TriangleTree tree(m.positions, m.triangles);
  for (const glm::vec3& d : test::random_directions(200, 4)) {
    for (float r : {2.0f, 0.5f}) {
      const char* where = r > 1 ? "outside" : "inside";
      const ClosestPoint c = tree.closest(r * d);
      ASSERT_LT(c.triangle, m.triangles.size()) << where << ": triangle index in range";
      EXPECT_NEAR(c.distance, std::abs(r - 1.0f), kSphereTol) << where << ": distance to the unit sphere";
      EXPECT_LT(glm::length(c.point - d), 0.05f) << where << ": point near the radial projection";
      EXPECT_NEAR(glm::length(c.point), 1.0f, kSphereTol) << where << ": point on the sphere";
      EXPECT_NEAR(glm::length(c.point - r * d), c.distance, 1e-5f) << where << ": distance is |p - point|";
      expect_valid_barycentric(c, where);
      EXPECT_LT(glm::length(reconstruct(m.positions, m.triangles, c) - c.point), 1e-5f)
          << where << ": barycentric weights reconstruct the point";
    }
  }
}

TEST(TriangleTree, ClosestPointOnPlaneExact) {
  TriangleTree tree(plane().positions, plane().triangles);
  const ClosestPoint above = tree.closest({0.3f, 0.2f, 1.0f});
  EXPECT_NEAR(above.distance, 1.0f, 1e-6f) << "straight above";
  EXPECT_LT(glm::length(above.point - glm::vec3(0.3f, 0.2f, 0.0f)), 1e-6f) << "foot of the perpendicular";
  expect_valid_barycentric(above, "above");
  const ClosestPoint side = tree.closest({2.0f, 0.1f, 0.0f});
  EXPECT_NEAR(side.distance, 1.0f, 1e-6f) << "beside the grid";
  EXPECT_LT(glm::length(side.point - glm::vec3(1.0f, 0.1f, 0.0f)), 1e-6f) << "on the boundary edge";
  EXPECT_LT(glm::length(reconstruct(plane().positions, plane().triangles, side) - side.point), 1e-6f)
      << "edge point reconstructs";
  const ClosestPoint corner = tree.closest({3.0f, 3.0f, 1.0f});
  EXPECT_LT(glm::length(corner.point - glm::vec3(1.0f, 1.0f, 0.0f)), 1e-6f) << "the corner vertex";
  const float wmax = std::max({corner.barycentric.x, corner.barycentric.y, corner.barycentric.z});
  EXPECT_EQ(wmax, 1.0f) << "a vertex has one weight of exactly 1";
}

TEST(TriangleTree, DegenerateInputTrianglesAreSkipped) {
  // The grid's triangles with zero-area ones interleaved, including one that would be closest.
  TriMesh g = plane();
  const uint32_t base = uint32_t(g.positions.size());
  g.positions.push_back({0.3f, 0.2f, 0.5f});
  g.positions.push_back({0.3f, 0.2f, 1.5f});
  g.positions.push_back({0.3f, 0.2f, 1.0f});
  std::vector<glm::uvec3> tris;
  std::vector<uint32_t> grid_index;            // caller's index of each grid triangle
  tris.push_back({base, base + 1, base + 2});  // collinear, vertical at (0.3, 0.2)
  for (size_t i = 0; i < g.triangles.size(); ++i) {
    if (i % 5 == 0) tris.push_back({base, base, base + 1});  // repeated vertex
    grid_index.push_back(uint32_t(tris.size()));
    tris.push_back(g.triangles[i]);
  }
  tris.push_back({base + 2, base + 2, base + 2});

  TriangleTree tree(g.positions, tris);
  ASSERT_FALSE(tree.empty()) << "the grid triangles remain";
  const ClosestPoint c = tree.closest({0.3f, 0.2f, 1.0f});
  EXPECT_NEAR(c.distance, 1.0f, 1e-6f) << "the degenerate segment at distance 0 is not in the tree";
  ASSERT_LT(c.triangle, tris.size()) << "index in range of the caller's triangles";
  EXPECT_TRUE(std::find(grid_index.begin(), grid_index.end(), c.triangle) != grid_index.end())
      << "the index is the caller's index of a grid triangle";
  EXPECT_LT(glm::length(reconstruct(g.positions, tris, c) - c.point), 1e-6f)
      << "weights refer to the caller's triangle";
  EXPECT_FALSE(tree.intersects_triangle({0.2f, 0.2f, 1.0f}, {0.4f, 0.1f, 1.0f}, {0.4f, 0.3f, 1.0f}))
      << "a triangle through the degenerate segment does not intersect";

  // Every grid triangle's centroid maps back to that triangle's caller index.
  for (size_t i = 0; i < g.triangles.size(); ++i) {
    const glm::uvec3 f = g.triangles[i];
    const glm::vec3 centroid = (g.positions[f.x] + g.positions[f.y] + g.positions[f.z]) / 3.0f;
    const ClosestPoint ci = tree.closest(centroid + glm::vec3(0, 0, 0.01f));
    EXPECT_EQ(ci.triangle, grid_index[i]) << "grid triangle " << i << " maps to the caller's index";
  }

  TriangleTree only_degenerate(g.positions, {{base, base + 1, base + 2}, {0, 0, 1}});
  EXPECT_TRUE(only_degenerate.empty()) << "only zero-area triangles: empty";
  EXPECT_FALSE(only_degenerate.intersects_triangle({0.2f, 0.2f, 1.0f}, {0.4f, 0.1f, 1.0f}, {0.4f, 0.3f, 1.0f}))
      << "empty tree intersects nothing";
  EXPECT_FALSE(only_degenerate.intersects_segment({0.3f, 0.2f, 0.0f}, {0.3f, 0.2f, 2.0f})) << "nor segments";
}

TEST(TriangleTree, EmptyTree) {
  TriangleTree tree({}, {});
  EXPECT_TRUE(tree.empty()) << "no triangles";
  EXPECT_FALSE(tree.intersects_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0})) << "nothing to intersect";
  EXPECT_FALSE(tree.intersects_segment({0, 0, -1}, {0, 0, 1})) << "nothing to cross";
  EXPECT_THROW(tree.closest({0, 0, 0}), Error) << "closest on an empty tree is an error, not a crash";
}

TEST(TriangleTree, BadIndexThrows) {
  EXPECT_THROW(TriangleTree({{0, 0, 0}, {1, 0, 0}}, {{0, 1, 2}}), Error) << "an index past the positions throws";
}

TEST(TriangleTree, ConcurrentQueriesMatchSingleThread) {
  const TriMesh& m = sphere();
  TriangleTree tree(m.positions, m.triangles);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  const size_t n = 3000;
  std::vector<glm::vec3> a(n), b(n), c(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = {u(rng), u(rng), u(rng)};
    b[i] = {u(rng), u(rng), u(rng)};
    c[i] = a[i] + 0.1f * glm::vec3(u(rng), u(rng), u(rng));
  }
  struct Result {
    ClosestPoint cp;
    bool seg = false;
    float t = -1.0f;
    bool tri = false;
  };
  auto run = [&](size_t i) {
    Result r;
    r.cp = tree.closest(a[i]);
    r.seg = tree.intersects_segment(a[i], b[i], &r.t);
    r.tri = tree.intersects_triangle(a[i], b[i], c[i]);
    return r;
  };
  std::vector<Result> expected(n), got(n);
  for (size_t i = 0; i < n; ++i) expected[i] = run(i);
  const unsigned n_threads = 8;
  std::vector<std::thread> threads;
  for (unsigned k = 0; k < n_threads; ++k)
    threads.emplace_back([&, k] {
      for (size_t i = k; i < n; i += n_threads) got[i] = run(i);
    });
  for (auto& th : threads) th.join();
  size_t crossings = 0;
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(expected[i].cp.triangle, got[i].cp.triangle) << "query " << i << ": same closest triangle";
    ASSERT_EQ(expected[i].cp.point, got[i].cp.point) << "query " << i << ": same closest point";
    ASSERT_EQ(expected[i].cp.distance, got[i].cp.distance) << "query " << i << ": same distance";
    ASSERT_EQ(expected[i].seg, got[i].seg) << "query " << i << ": same segment answer";
    ASSERT_EQ(expected[i].t, got[i].t) << "query " << i << ": same segment t";
    ASSERT_EQ(expected[i].tri, got[i].tri) << "query " << i << ": same triangle answer";
    crossings += expected[i].seg;
  }
  EXPECT_GT(crossings, n / 10) << "some segments cross (the test is not vacuous)";
}

}  // namespace
}  // namespace maskle

namespace maskle {
namespace {

// The region-first tree (built from the triangles near some points, the rest on demand) answers
// as the whole-mesh tree does, for queries inside and far outside the region.
TEST(TriangleTree, RegionTreeAnswersAsTheWholeTree) {
  const TriMesh& m = sphere();
  TriangleTree whole(m.positions, m.triangles);
  std::vector<glm::vec3> near;
  for (size_t v = 0; v < m.positions.size(); ++v)
    if (m.positions[v].z > 0.8f) near.push_back(m.positions[v]);  // a cap around +Z
  ASSERT_FALSE(near.empty()) << "the sphere has vertices in the +Z cap";
  TriangleTree region(m.positions, m.triangles, near, 0.1f);
  EXPECT_LT(region.region_triangles(), m.triangles.size()) << "the region is a part of the mesh";
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-2.5f, 2.5f);
  for (int q = 0; q < 600; ++q) {
    glm::vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    if (q % 2 == 0) a = glm::vec3(0, 0, 1) + 0.2f * a;  // half the queries start near the cap
    EXPECT_NEAR(region.closest(a).distance, whole.closest(a).distance, 1e-6f) << "query " << q;
    float tw = -1, tr = -1;
    bool hw = whole.intersects_segment(a, b, &tw), hr = region.intersects_segment(a, b, &tr);
    ASSERT_EQ(hr, hw) << "segment " << q;
    if (hw) EXPECT_NEAR(tr, tw, 1e-6f) << "segment " << q;
    EXPECT_EQ(region.intersects_triangle(a, b, c), whole.intersects_triangle(a, b, c)) << "triangle " << q;
  }
  EXPECT_TRUE(region.outside_built()) << "far queries needed the rest of the mesh";
}

// ---- PointTree: the k nearest, against brute force.

double squared_distance(const glm::vec3& q, const glm::vec3& p) {
  const double dx = double(q.x) - p.x, dy = double(q.y) - p.y, dz = double(q.z) - p.z;
  return dx * dx + dy * dy + dz * dz;
}

// The squared distances of the k nearest points, nearest first (brute force).
std::vector<double> brute_distances(const std::vector<glm::vec3>& pts, const glm::vec3& q, uint32_t k) {
  std::vector<double> all;
  for (const glm::vec3& p : pts) all.push_back(squared_distance(q, p));
  std::sort(all.begin(), all.end());
  all.resize(std::min<size_t>(k, all.size()));
  return all;
}

// `got` holds distinct indices whose distances are the brute force's k smallest, nearest first
// (which of several exactly equidistant points is left to the tree).
::testing::AssertionResult are_nearest(const std::vector<glm::vec3>& pts, const glm::vec3& q, uint32_t k,
                                       const std::vector<uint32_t>& got) {
  std::vector<double> d;
  for (uint32_t i : got) {
    if (i >= pts.size()) return ::testing::AssertionFailure() << "index " << i << " out of range";
    d.push_back(squared_distance(q, pts[i]));
  }
  std::vector<uint32_t> sorted = got;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    return ::testing::AssertionFailure() << "an index is listed twice";
  if (d != brute_distances(pts, q, k))
    return ::testing::AssertionFailure() << "distances differ from brute force (" << got.size() << " found)";
  return ::testing::AssertionSuccess();
}

// Named point sets: surface-like, clustered and degenerate (many exact ties among them).
std::vector<std::pair<const char*, std::vector<glm::vec3>>> point_sets() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<std::pair<const char*, std::vector<glm::vec3>>> sets;
  sets.emplace_back("icosphere", sphere().positions);
  std::vector<glm::vec3> random_sphere;
  for (int i = 0; i < 3000; ++i) {
    glm::vec3 v(g(rng), g(rng), g(rng));
    random_sphere.push_back(0.1f * glm::normalize(v) + glm::vec3(0.3f, -2.0f, 1.0f));
  }
  sets.emplace_back("random sphere", random_sphere);
  std::vector<glm::vec3> grid;  // a regular grid in z = 0, every point listed twice
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) grid.emplace_back(0.25f * float(x), 0.25f * float(y), 0.0f);
  grid.insert(grid.end(), grid.begin(), grid.end());
  sets.emplace_back("doubled grid", grid);
  std::vector<glm::vec3> clusters;
  for (int c = 0; c < 6; ++c) {
    const glm::vec3 at(5.0f * u(rng), 5.0f * u(rng), 5.0f * u(rng));
    for (int i = 0; i < 400; ++i) clusters.push_back(at + 0.01f * glm::vec3(g(rng), g(rng), g(rng)));
  }
  sets.emplace_back("clusters", clusters);
  sets.emplace_back("all equal", std::vector<glm::vec3>(300, glm::vec3(0.5f, -0.25f, 2.0f)));
  std::vector<glm::vec3> line;
  for (int i = 0; i < 500; ++i)
    line.push_back(glm::vec3(1.0f, 2.0f, 3.0f) + float(i % 97) * glm::vec3(0.5f, 0.25f, 0.0f));
  sets.emplace_back("collinear", line);
  std::vector<glm::vec3> flat;
  for (int i = 0; i < 2000; ++i) flat.emplace_back(u(rng), 1.5f, u(rng));
  sets.emplace_back("flat", flat);
  sets.emplace_back("one point", std::vector<glm::vec3>{glm::vec3(1.0f)});
  return sets;
}

// Queries near and far from the points, exactly on some of them, and at the grid's symmetric spots.
std::vector<glm::vec3> queries_for(const std::vector<glm::vec3>& pts) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  glm::vec3 lo = pts[0], hi = pts[0];
  for (const glm::vec3& p : pts) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::vec3 mid = 0.5f * (lo + hi), half = 0.5f * (hi - lo) + glm::vec3(1e-3f);
  std::vector<glm::vec3> q;
  for (int i = 0; i < 60; ++i) q.push_back(mid + half * glm::vec3(u(rng), u(rng), u(rng)));
  for (int i = 0; i < 20; ++i) q.push_back(mid + 1000.0f * glm::vec3(u(rng), u(rng), u(rng)));
  for (size_t i = 0; i < pts.size(); i += std::max<size_t>(1, pts.size() / 25)) q.push_back(pts[i]);
  q.push_back(glm::vec3(0.125f, 0.125f, 0.0f));  // the centre of a grid cell: four points tie
  q.push_back(glm::vec3(0.125f, 0.25f, 1.0f));
  return q;
}

TEST(SpatialPointTree, SameAsBruteForce) {
  for (const auto& [name, pts] : point_sets()) {
    const PointTree tree(pts);
    std::vector<uint32_t> got;
    for (const glm::vec3& q : queries_for(pts))
      for (uint32_t k : {1u, 4u, 16u, 33u, uint32_t(pts.size()), uint32_t(pts.size()) + 7u}) {
        tree.nearest(q, k, got);
        ASSERT_TRUE(are_nearest(pts, q, k, got))
            << name << ", k " << k << ", query " << q.x << " " << q.y << " " << q.z;
      }
  }
}

TEST(SpatialPointTree, ZeroKAndNoPoints) {
  std::vector<uint32_t> got{7};
  PointTree(sphere().positions).nearest(glm::vec3(0.0f), 0, got);
  EXPECT_TRUE(got.empty());
  got = {7};
  PointTree(std::vector<glm::vec3>{}).nearest(glm::vec3(0.0f), 5, got);
  EXPECT_TRUE(got.empty());
}

TEST(SpatialPointTree, ConcurrentQueries) {
  const std::vector<glm::vec3>& pts = sphere().positions;
  const PointTree tree(pts);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  std::vector<glm::vec3> q(2000);
  for (glm::vec3& v : q) v = {u(rng), u(rng), u(rng)};
  std::vector<std::vector<uint32_t>> got(4 * q.size());
  std::vector<std::thread> threads;
  for (size_t t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (size_t i = 0; i < q.size(); ++i) tree.nearest(q[i], 16, got[t * q.size() + i]);
    });
  for (std::thread& th : threads) th.join();
  for (size_t i = 0; i < q.size(); ++i) {
    ASSERT_TRUE(are_nearest(pts, q[i], 16, got[i]));
    for (size_t t = 1; t < 4; ++t) ASSERT_EQ(got[t * q.size() + i], got[i]) << "thread " << t;
  }
}

}  // namespace
}  // namespace maskle
