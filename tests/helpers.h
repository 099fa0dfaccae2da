// Small meshes made in code for the unit tests (pmp tests/helpers.h style).
#pragma once
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "maskle/mesh.h"

namespace maskle::test {

// A regular grid in the plane z = z0 spanning [x0, x1] x [y0, y1] with nx x ny quads split in two,
// facing +Z.
inline TriMesh grid(int nx, int ny, float x0, float x1, float y0, float y1, float z0 = 0.0f) {
  TriMesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.positions.push_back({x0 + (x1 - x0) * i / nx, y0 + (y1 - y0) * j / ny, z0});
  auto id = [&](int i, int j) { return uint32_t(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  m.normals = vertex_normals(m.positions, m.triangles);
  return m;
}

// An icosphere of the given radius and centre, `levels` subdivisions (level 0: 12 vertices),
// outward-facing triangles.
inline TriMesh icosphere(int levels, float radius = 1.0f, glm::vec3 centre = glm::vec3(0.0f)) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<glm::vec3> p = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                              {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (auto& q : p) q = glm::normalize(q);
  std::vector<glm::uvec3> f = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                               {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                               {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      p.push_back(glm::normalize(p[a] + p[b]));
      uint32_t id = uint32_t(p.size() - 1);
      mid[key] = id;
      return id;
    };
    std::vector<glm::uvec3> g;
    for (auto& tri : f) {
      uint32_t a = midpoint(tri.x, tri.y), b = midpoint(tri.y, tri.z), c = midpoint(tri.z, tri.x);
      g.push_back({tri.x, a, c});
      g.push_back({tri.y, b, a});
      g.push_back({tri.z, c, b});
      g.push_back({a, b, c});
    }
    f = g;
  }
  TriMesh m;
  for (auto& q : p) m.positions.push_back(centre + radius * q);
  m.triangles = f;
  m.normals = vertex_normals(m.positions, m.triangles);
  return m;
}

// n unit vectors uniformly distributed on the sphere (normalised Gaussian triples), the same for
// the same seed.
inline std::vector<glm::vec3> random_directions(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<glm::vec3> d;
  while (int(d.size()) < n) {
    glm::vec3 v(g(rng), g(rng), g(rng));
    if (glm::length(v) > 1e-3f) d.push_back(glm::normalize(v));
  }
  return d;
}

// The benchmark cases' folder (cases/<case>/face.glb, markers.json, gold.glb, ...; not in this
// repository): the environment variable MASKLE_BENCH_DIR, else the CMake cache variable of the
// same name (tests/CMakeLists.txt, default ../shared/bench beside the checkout), else "".
// Tests that need it skip (GTEST_SKIP) when the folder is absent.
inline std::string bench_dir() {
  if (const char* env = std::getenv("MASKLE_BENCH_DIR")) return env;
#ifdef MASKLE_BENCH_DIR
  return MASKLE_BENCH_DIR;
#else
  return "";
#endif
}

}  // namespace maskle::test

#include "maskle/maskle_asset.h"

namespace maskle::test {

// A Maskle made from a triangle mesh: joints "rest" + one joint per entry of `joint_names`,
// weights from `weight_of(position, joint)` (joint 0 takes the remainder), landmarks the given
// vertices, anchors at the given joint positions (or the mask centroid).
template <class WeightFn>
Maskle maskle_from_mesh(const TriMesh& mesh, const std::vector<std::string>& joint_names, WeightFn weight_of,
                        const MarkerIndices& landmarks) {
  Maskle m;
  m.name = "test";
  m.positions = mesh.positions;
  for (const glm::uvec3& t : mesh.triangles) m.faces.push_back({t.x, t.y, t.z});
  m.triangles = mesh.triangles;
  m.joint_names = {"rest"};
  m.joint_parents = {-1};
  for (const std::string& n : joint_names) {
    m.joint_names.push_back(n);
    m.joint_parents.push_back(0);
  }
  const uint32_t nj = m.joint_count();
  m.weights.assign(m.positions.size() * nj, 0.0f);
  for (size_t v = 0; v < m.positions.size(); ++v) {
    float rest = 1.0f;
    for (uint32_t j = 1; j < nj; ++j) {
      float w = weight_of(m.positions[v], j);
      m.weights[v * nj + j] = w;
      rest -= w;
    }
    m.weights[v * nj] = rest;
  }
  m.landmarks = landmarks;
  for (uint32_t j = 0; j < nj; ++j) m.anchors.push_back(JointAnchor{0, glm::vec3(1, 0, 0), glm::vec3(0.0f)});
  return m;
}

// Ten face-like marker points in a frame (x left, y up, z forward), mouth at the origin.
inline MarkerPoints canonical_markers() {
  MarkerPoints p;
  p[mouth_corner_left] = {0.25f, 0.0f, 0.0f};
  p[mouth_corner_right] = {-0.25f, 0.0f, 0.0f};
  p[upper_lip_top] = {0.0f, 0.1f, 0.1f};
  p[upper_lip_bottom] = {0.0f, 0.01f, 0.08f};
  p[lower_lip_top] = {0.0f, -0.01f, 0.08f};
  p[lower_lip_bottom] = {0.0f, -0.1f, 0.1f};
  p[eye_left_inner] = {0.2f, 0.7f, 0.0f};
  p[eye_left_outer] = {0.45f, 0.72f, -0.05f};
  p[eye_right_inner] = {-0.2f, 0.7f, 0.0f};
  p[eye_right_outer] = {-0.45f, 0.72f, -0.05f};
  return p;
}

// A fixed similarity (translation, rotation about a skew axis, uniform scale) for the tests that
// move a mask or a face and expect results to follow.
constexpr float similarity_scale = 1.35f;
inline glm::mat4 similarity() {
  glm::mat4 t(1.0f);
  t = glm::translate(t, glm::vec3(0.3f, -1.2f, 0.05f));
  t = glm::rotate(t, 0.7f, glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f)));
  return glm::scale(t, glm::vec3(similarity_scale));
}
inline std::vector<glm::vec3> transformed(const glm::mat4& t, const std::vector<glm::vec3>& points) {
  std::vector<glm::vec3> out;
  for (const glm::vec3& p : points) out.push_back(glm::vec3(t * glm::vec4(p, 1.0f)));
  return out;
}

}  // namespace maskle::test
