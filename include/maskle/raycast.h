// Ray casting against a triangle mesh (the only file that sees Embree is src/raycast.cpp).
// One object owns the Embree device and scene, built once, queried many times from many threads.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

namespace maskle {

struct RayHit {
  bool hit = false;
  uint32_t triangle = 0;        // index into the triangles the caster was built from
  float t = 0.0f;               // distance along the (unit) direction
  glm::vec3 barycentric{0.0f};  // weights of the triangle's corners 0, 1, 2
};

class RayCaster {
 public:
  // positions/triangles are copied; triangles may be empty (every query misses).
  RayCaster(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  // Nearest hit along origin + t*direction, t in [t_near, t_far]; direction need not be unit
  // (t is then in units of |direction|). Thread-safe.
  RayHit intersect(const glm::vec3& origin, const glm::vec3& direction, float t_near, float t_far) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace maskle
