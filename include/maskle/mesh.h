// Plain triangle meshes and the mesh utilities every stage shares: normals, welding, adjacency.
#pragma once
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/uninitialised.h"

namespace maskle {

struct Ball;  // spatial.h

struct TriMesh {
  std::vector<glm::vec3> positions;   // #V
  std::vector<glm::uvec3> triangles;  // #F, indices into positions, counter-clockwise = front
  std::vector<glm::vec3> normals;     // #V unit vertex normals, or empty
};

// Area-weighted smooth vertex normals (unit; zero for isolated vertices).
std::vector<glm::vec3> vertex_normals(const std::vector<glm::vec3>& positions,
                                      const std::vector<glm::uvec3>& triangles);

// Welding by exact position: rep[v] is the welded id of vertex v (0..count-1), the first vertex of
// each position gets the smallest id, ids follow first-occurrence order (deterministic).
struct Weld {
  std::vector<uint32_t> rep;  // #V -> welded id
  uint32_t count = 0;         // number of welded vertices
};
Weld weld_by_position(const std::vector<glm::vec3>& positions);

// The welded mesh: positions of the first vertex of each id, triangles re-indexed, degenerate
// (collapsed) triangles dropped. Normals are recomputed on the welded mesh.
TriMesh welded_mesh(const TriMesh& mesh, const Weld& weld);

// Vertex adjacency in compressed rows: neighbours of v are
// neighbours[offsets[v] .. offsets[v+1]), sorted ascending, no duplicates, no v itself.
struct Adjacency {
  std::vector<uint32_t> offsets;                                       // #V + 1
  std::vector<uint32_t, UninitialisedAllocator<uint32_t>> neighbours;  // sum of degrees
  uint32_t degree(uint32_t v) const { return offsets[v + 1] - offsets[v]; }
};
Adjacency vertex_adjacency(uint32_t vertex_count, const std::vector<glm::uvec3>& triangles);
// Only the rows of some vertices: row r lists the neighbours (vertex indices) of the vertex v with
// row_of[v] == r (row_of: #V entries, -1 = no row); the same lists as vertex_adjacency's rows.
Adjacency vertex_adjacency_rows(const std::vector<glm::uvec3>& triangles, const int* row_of, uint32_t rows);
// Adjacency from polygon faces (triangles and quads): quad diagonals are not edges.
Adjacency polygon_adjacency(uint32_t vertex_count, const std::vector<std::vector<uint32_t>>& faces);

// Axis-aligned bounds and the bounding-box diagonal (0 for an empty set).
struct Bounds {
  glm::vec3 min{0.0f}, max{0.0f};
  float diagonal() const;
};
Bounds bounds_of(const std::vector<glm::vec3>& positions);

// The part of a mesh that a computation confined to a ball can reach: the vertices inside the
// ball (not farther from its centre than its radius) grown by `rings` edge rings (the core),
// every triangle with a corner in the core, and those triangles' other corners (the rim). Vertices
// and triangles keep the mesh's order, so neighbour lists keep their order and every sum over
// them its terms' order. `mesh` needs normals (#V); it is consumed (compacted in place into the
// part: no second copy).
struct MeshPart {
  TriMesh mesh;  // positions and normals copied from the whole mesh, triangles re-indexed
  std::vector<uint32_t, UninitialisedAllocator<uint32_t>> index;  // #V of the whole mesh -> vertex of `mesh`, or `none`
  static constexpr uint32_t none = ~0u;
};
MeshPart mesh_part_in_ball(TriMesh&& mesh, const Ball& ball, int rings);

}  // namespace maskle
