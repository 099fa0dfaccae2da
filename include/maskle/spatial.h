// Static triangle-mesh queries over an AABB tree (the only file that sees CGAL is src/spatial.cpp):
// exact triangle-triangle intersection tests (the collision of paper 3.2.2), segment crossing
// and closest points. Built once, queried many times; queries are thread-safe.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

namespace maskle {

struct ClosestPoint {
  uint32_t triangle = 0;
  glm::vec3 point{0.0f};
  glm::vec3 barycentric{1, 0, 0};  // of `point` in `triangle`
  float distance = 0.0f;
};

// A ball in world space: the region of a mesh that a computation can reach.
struct Ball {
  glm::vec3 centre{0.0f};
  float radius = 0.0f;  // metres (world units)
};

// Centre of the points' bounds, radius to the farthest point times `scale` plus `margin`.
Ball bounding_ball(const std::vector<glm::vec3>& points, float scale = 1.0f, float margin = 0.0f);

class TriangleTree {
 public:
  // Every triangle of the mesh (zero-area ones are left out). positions/triangles are copied.
  TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles);
  // Region-first tree: the triangles within `distance` of a point of `near` (the region, up to a
  // grid cell more) go into the tree built now, the others into a second tree built on the first
  // query that may need them (a query primitive, or the ball through a closest point, not inside
  // the region) and only if their bounds can matter. Answers are those of the whole mesh (closest:
  // up to the choice among equidistant triangles). Memory and build time then scale with the part
  // of the mesh the queries reach. `near` empty or distance <= 0: every triangle, built now.
  // The triangles are copied but the positions are not: they must outlive the tree.
  TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
               const std::vector<glm::vec3>& near, float distance);
  ~TriangleTree();
  TriangleTree(const TriangleTree&) = delete;
  TriangleTree& operator=(const TriangleTree&) = delete;

  bool empty() const;
  // Triangles in the tree built at construction (the region's; all of them without a region).
  size_t region_triangles() const;
  // Whether the triangles outside the region were needed (and their tree built).
  bool outside_built() const;

  // Does triangle (a, b, c) intersect (touch or cross) any triangle of the tree? Exact predicates;
  // a degenerate query triangle is tested as a segment or a point.
  bool intersects_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) const;
  // Does segment [a, b] cross any triangle? If so, `t` (when non-null) gets the parameter of the
  // first crossing from a (0..1).
  bool intersects_segment(const glm::vec3& a, const glm::vec3& b, float* t = nullptr) const;
  // Closest point of the mesh to p. Precondition: !empty().
  ClosestPoint closest(const glm::vec3& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace maskle

namespace maskle {

// k-nearest-neighbour queries over a static point set (CGAL's kd-tree). Thread-safe queries.
class PointTree {
 public:
  explicit PointTree(const std::vector<glm::vec3>& points);
  ~PointTree();
  PointTree(const PointTree&) = delete;
  PointTree& operator=(const PointTree&) = delete;

  // Indices of the (up to) k points nearest to p, nearest first.
  void nearest(const glm::vec3& p, uint32_t k, std::vector<uint32_t>& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace maskle
