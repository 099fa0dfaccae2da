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

class TriangleTree {
public:
  TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles);
  ~TriangleTree();
  TriangleTree(const TriangleTree&) = delete;
  TriangleTree& operator=(const TriangleTree&) = delete;

  bool empty() const;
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
