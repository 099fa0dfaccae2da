// Node hierarchy and transforms (3.5.2, 3.5.3): node parents, local and world matrices, the scene
// the face lives in and its nodes in depth-first pre-order. parse.cpp checked the hierarchy to be
// a forest, so every walk here ends.
#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>

#include "model.h"

namespace maskle {
namespace gltf {

std::vector<int> node_parents(const Model& m) {
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i)
    for (int c : m.nodes[i].children) parent[size_t(c)] = int(i);
  return parent;
}

glm::dmat4 local_matrix(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3) t[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1.0);
  if (n.rotation.size() == 4) {
    // Unit quaternion (x, y, z, w) to a rotation matrix.
    double x = n.rotation[0], y = n.rotation[1], z = n.rotation[2], w = n.rotation[3];
    r[0] = glm::dvec4(1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w), 0);
    r[1] = glm::dvec4(2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w), 0);
    r[2] = glm::dvec4(2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y), 0);
  }
  if (n.scale.size() == 3)
    s = glm::dmat4(
        glm::dmat3(glm::dvec3(n.scale[0], 0, 0), glm::dvec3(0, n.scale[1], 0), glm::dvec3(0, 0, n.scale[2])));
  return t * r * s;
}

bool has_local_transform(const tinygltf::Node& n) { return local_matrix(n) != glm::dmat4(1.0); }

// World matrix of every node (the hierarchy was checked to be a forest).
std::vector<glm::dmat4> world_matrices(const Model& m) {
  std::vector<glm::dmat4> world(m.nodes.size(), glm::dmat4(1.0));
  const std::vector<int> parent = node_parents(m);
  visit_from_roots(m, parent, [&](int n) {
    const glm::dmat4 p = parent[size_t(n)] == -1 ? glm::dmat4(1.0) : world[size_t(parent[size_t(n)])];
    world[size_t(n)] = p * local_matrix(m.nodes[size_t(n)]);
  });
  return world;
}

// The scene the face lives in: `scene`, else scene 0, else -1 (no scenes).
int active_scene(const Model& m) {
  if (m.defaultScene >= 0 && size_t(m.defaultScene) < m.scenes.size()) return m.defaultScene;
  return m.scenes.empty() ? -1 : 0;
}

// Nodes of the active scene in depth-first pre-order (all parentless nodes when there is no scene).
std::vector<int> scene_order(const Model& m) {
  std::vector<int> roots;
  int s = active_scene(m);
  if (s >= 0) {
    roots = m.scenes[size_t(s)].nodes;
  } else {
    std::vector<int> parent = node_parents(m);
    for (size_t i = 0; i < m.nodes.size(); ++i)
      if (parent[i] == -1) roots.push_back(int(i));
  }
  std::vector<int> order, stack(roots.rbegin(), roots.rend());
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    order.push_back(n);
    const std::vector<int>& ch = m.nodes[size_t(n)].children;
    stack.insert(stack.end(), ch.rbegin(), ch.rend());
  }
  return order;
}

}  // namespace gltf
}  // namespace maskle
