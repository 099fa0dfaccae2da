// Automatic shrinking of the placed Maskle onto the face (paper 3.2.2, eq. 1-3).
#pragma once
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/mesh.h"

namespace maskle {

class TriangleTree;

struct ShrinkOptions {
  float a = 0.005f;           // weight of alpha (pull toward the neighbour centroid), eq. (2)
  float b = 0.05f;            // weight of beta (tongue direction), in face-size units per iteration
  int max_iterations = 2000;  // bound: never hang
  bool sweep_check = true;    // also test each vertex's path of the step: never fly through the face
};

struct ShrinkStats {
  int iterations = 0;
  uint32_t frozen = 0;  // vertices frozen by contact
  uint32_t vertex_count = 0;
  uint64_t collision_queries = 0;  // triangle-triangle + segment queries against the face tree
  bool converged = false;          // every vertex frozen before the bound
};

// positions: the placed mask (in/out). triangles: the mask's triangles (quads split in two);
// adjacency: its polygon edges. beta: unit direction into the face. size: face-size unit (metres).
ShrinkStats shrink_maskle(std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                          const Adjacency& adjacency, const TriangleTree& face, const glm::vec3& beta, float size,
                          const ShrinkOptions& options = {});

}  // namespace maskle
