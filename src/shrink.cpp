// Automatic shrinking (Evans et al. 2009, section 3.2.2): the curtailed active-surface iteration
//   x_i(t+1) = x_i(t) + a (c_i - x_i(t)) + b beta            (eq. 1-3)
// with c_i the centroid of v_i's edge neighbours and beta the tongue direction at t = 0, b in units
// of the face size S (FaceFrame::size) per iteration. A mask triangle (quads split in two) that
// intersects the face freezes its three vertices (exact triangle-triangle test over an AABB tree,
// in place of Moller's test over an octree). Each moving vertex's step is also tested as a segment
// against the face, so a vertex stops on the surface instead of passing through it.
#include "maskle/shrink.h"

#include <glm/geometric.hpp>

#include "maskle/spatial.h"

namespace maskle {

ShrinkStats shrink_maskle(std::vector<glm::vec3>& x, const std::vector<glm::uvec3>& triangles,
                          const Adjacency& adjacency, const TriangleTree& face, const glm::vec3& beta, float size,
                          const ShrinkOptions& options) {
  const size_t n = x.size();
  ShrinkStats stats;
  stats.vertex_count = uint32_t(n);
  std::vector<char> frozen(n, 0);
  std::vector<char> tri_done(triangles.size(), 0);
  std::vector<glm::vec3> next(n);
  const glm::vec3 push = options.b * size * beta;
  uint32_t frozen_count = 0;

  auto freeze = [&](uint32_t v) {
    if (!frozen[v]) {
      frozen[v] = 1;
      ++frozen_count;
    }
  };
  // Contact test of every triangle with a moving vertex (paper: run at each movement iteration).
  auto collide = [&]() {
    for (size_t t = 0; t < triangles.size(); ++t) {
      if (tri_done[t]) continue;
      const glm::uvec3& tri = triangles[t];
      if (frozen[tri.x] && frozen[tri.y] && frozen[tri.z]) {
        tri_done[t] = 1;
        continue;
      }
      ++stats.collision_queries;
      if (face.intersects_triangle(x[tri.x], x[tri.y], x[tri.z])) {
        tri_done[t] = 1;
        freeze(tri.x);
        freeze(tri.y);
        freeze(tri.z);
      }
    }
  };

  collide();
  while (frozen_count < n && stats.iterations < options.max_iterations) {
    for (size_t i = 0; i < n; ++i) {
      if (frozen[i]) {
        next[i] = x[i];
        continue;
      }
      glm::vec3 c(0.0f);
      uint32_t deg = adjacency.degree(uint32_t(i));
      for (uint32_t k = adjacency.offsets[i]; k < adjacency.offsets[i + 1]; ++k) c += x[adjacency.neighbours[k]];
      glm::vec3 alpha = deg > 0 ? c / float(deg) - x[i] : glm::vec3(0.0f);
      next[i] = x[i] + options.a * alpha + push;
    }
    if (options.sweep_check) {
      for (size_t i = 0; i < n; ++i) {
        if (frozen[i]) continue;
        float t = 0.0f;
        ++stats.collision_queries;
        if (face.intersects_segment(x[i], next[i], &t)) {
          next[i] = x[i] + t * (next[i] - x[i]);  // stop on the surface
          freeze(uint32_t(i));
        }
      }
    }
    x.swap(next);
    ++stats.iterations;
    collide();
  }
  stats.frozen = frozen_count;
  stats.converged = frozen_count == n;
  return stats;
}

}  // namespace maskle
