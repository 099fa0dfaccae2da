// Google Benchmark of the geometric queries: Embree ray casts and CGAL closest-point / triangle
// intersection queries on an icosphere (levels 3..5: 1280, 5120, 20480 triangles).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include "helpers.h"
#include "maskle/raycast.h"
#include "maskle/spatial.h"

namespace {

using maskle::TriMesh;

std::vector<glm::vec3> random_points(size_t n, float lo, float hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<glm::vec3> p(n);
  for (auto& q : p) q = {u(rng), u(rng), u(rng)};
  return p;
}

std::vector<glm::vec3> random_directions(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<glm::vec3> d;
  while (d.size() < n) {
    glm::vec3 v(g(rng), g(rng), g(rng));
    if (glm::length(v) > 1e-3f) d.push_back(glm::normalize(v));
  }
  return d;
}

constexpr size_t kQueries = 4096;

void BM_RayCasterBuild(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  for (auto _ : state) {
    maskle::RayCaster rc(m.positions, m.triangles);
    benchmark::DoNotOptimize(&rc);
  }
  state.counters["triangles"] = double(m.triangles.size());
}
BENCHMARK(BM_RayCasterBuild)->DenseRange(3, 5)->Unit(benchmark::kMillisecond);

void BM_RayIntersect(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  maskle::RayCaster rc(m.positions, m.triangles);
  const auto o = random_points(kQueries, -1.5f, 1.5f, 1);
  const auto d = random_directions(kQueries, 2);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rc.intersect(o[i], d[i], 0.0f, 10.0f));
    i = (i + 1) % kQueries;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RayIntersect)->DenseRange(3, 5);

void BM_TreeBuild(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  for (auto _ : state) {
    maskle::TriangleTree tree(m.positions, m.triangles);
    benchmark::DoNotOptimize(&tree);
  }
  state.counters["triangles"] = double(m.triangles.size());
}
BENCHMARK(BM_TreeBuild)->DenseRange(3, 5)->Unit(benchmark::kMillisecond);

void BM_TreeClosest(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  maskle::TriangleTree tree(m.positions, m.triangles);
  const auto p = random_points(kQueries, -2.0f, 2.0f, 5);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tree.closest(p[i]));
    i = (i + 1) % kQueries;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TreeClosest)->DenseRange(3, 5);

// Small triangles near the surface (the collision test of a shrinking Maskle).
void BM_TreeIntersectsTriangle(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  maskle::TriangleTree tree(m.positions, m.triangles);
  const auto d = random_directions(kQueries, 6);
  const auto jitter = random_points(2 * kQueries, -0.05f, 0.05f, 7);
  size_t i = 0;
  for (auto _ : state) {
    const glm::vec3 a = d[i] * 1.01f;
    benchmark::DoNotOptimize(tree.intersects_triangle(a, a + jitter[2 * i], a + jitter[2 * i + 1]));
    i = (i + 1) % kQueries;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TreeIntersectsTriangle)->DenseRange(3, 5);

void BM_TreeSegmentFirstT(benchmark::State& state) {
  const TriMesh m = maskle::test::icosphere(int(state.range(0)));
  maskle::TriangleTree tree(m.positions, m.triangles);
  const auto a = random_points(kQueries, -2.0f, 2.0f, 8);
  const auto b = random_points(kQueries, -2.0f, 2.0f, 9);
  size_t i = 0;
  for (auto _ : state) {
    float t = 0.0f;
    benchmark::DoNotOptimize(tree.intersects_segment(a[i], b[i], &t));
    benchmark::DoNotOptimize(t);
    i = (i + 1) % kQueries;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TreeSegmentFirstT)->DenseRange(3, 5);

}  // namespace

BENCHMARK_MAIN();
