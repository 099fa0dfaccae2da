// Skinned meshes (3.7.3): a skinned node's geometry with dense weights summed over its JOINTS_n/
// WEIGHTS_n sets, a skin's joints and inverse bind matrices, the rest pose of a face that already
// has a skin, and load_skinned (the skinned mesh read back for compare and bake).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/mat3x3.hpp>

#include "maskle/error.h"
#include "model.h"

namespace maskle {
namespace gltf {

SkinnedNode read_skinned_node(const Model& m, int node, const std::vector<glm::dmat4>& world, const std::string& file) {
  const tinygltf::Node& n = m.nodes[size_t(node)];
  const size_t J = m.skins[size_t(n.skin)].joints.size();
  SkinnedNode s;
  s.node = node;
  s.geometry = read_geometry(m, n.mesh, world[size_t(node)], file);
  s.weights.assign(s.geometry.mesh.positions.size() * J, 0.0f);
  const tinygltf::Mesh& mesh = m.meshes[size_t(n.mesh)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const size_t begin = s.geometry.offsets[pi], count = s.geometry.offsets[pi + 1] - begin;
    if (count == 0) continue;
    const tinygltf::Primitive& prim = mesh.primitives[pi];
    for (int set = 0;; ++set) {
      auto jit = prim.attributes.find("JOINTS_" + std::to_string(set));
      auto wit = prim.attributes.find("WEIGHTS_" + std::to_string(set));
      if (jit == prim.attributes.end() || wit == prim.attributes.end()) break;
      const AccessorValues jv = read_accessor(m, jit->second, {TINYGLTF_TYPE_VEC4}, file);
      const AccessorValues wv = read_accessor(m, wit->second, {TINYGLTF_TYPE_VEC4}, file);
      if (jv.count != count || wv.count != count)
        throw input_error(file, primitive_field(n.mesh, int(pi)), "JOINTS/WEIGHTS count differs from POSITION count");
      for (size_t v = 0; v < count; ++v)
        for (int c = 0; c < 4; ++c) {
          const double w = wv.at(v, c);
          if (w == 0.0) continue;
          const double j = jv.at(v, c);
          // Not "j >= J": a float JOINTS accessor may hold NaN, a negative, a huge or a fractional value.
          if (!(j >= 0.0 && j < double(J) && j == std::floor(j))) {
            char text[32];
            std::snprintf(text, sizeof text, "%g", j);
            throw input_error(file, indexed("accessors", size_t(jit->second)),
                              std::string("joint ") + text + " out of range (skin has " + std::to_string(J) + ")");
          }
          s.weights[(begin + v) * J + size_t(j)] += float(w);
        }
    }
  }
  return s;
}

// Names, parents (index within the skin's joints, -1 if not a joint) of a skin's joints.
void read_joints(const Model& m, int skin, std::vector<std::string>& names, std::vector<int>& parents) {
  const std::vector<int>& joints = m.skins[size_t(skin)].joints;
  std::vector<int> node_parent = node_parents(m);
  names.clear();
  parents.clear();
  for (int j : joints) {
    names.push_back(m.nodes[size_t(j)].name);
    auto it = std::find(joints.begin(), joints.end(), node_parent[size_t(j)]);
    parents.push_back(it == joints.end() ? -1 : int(it - joints.begin()));
  }
}

// Inverse bind matrices of a skin (identity when the skin has none, 3.7.3.1).
std::vector<glm::dmat4> inverse_bind_matrices(const Model& m, int skin, const std::string& file) {
  const tinygltf::Skin& s = m.skins[size_t(skin)];
  std::vector<glm::dmat4> ibm(s.joints.size(), glm::dmat4(1.0));
  if (s.inverseBindMatrices < 0) return ibm;
  const AccessorValues v = read_accessor(m, s.inverseBindMatrices, {TINYGLTF_TYPE_MAT4}, file);
  if (v.count < s.joints.size())
    throw input_error(
        file, indexed("skins", size_t(skin)) + ".inverseBindMatrices",
        "has " + std::to_string(v.count) + " matrices for " + std::to_string(s.joints.size()) + " joints");
  for (size_t j = 0; j < s.joints.size(); ++j)
    for (int c = 0; c < 16; ++c) {
      const double x = v.at(j, c);
      if (!std::isfinite(x))
        throw input_error(file, indexed("skins", size_t(skin)) + ".inverseBindMatrices",
                          "non-finite matrix of joint " + std::to_string(j));
      ibm[j][c / 4][c % 4] = x;
    }
  return ibm;
}

// A skinned face (a character rigged for the body) in its rest pose: every vertex of `g` (read in
// mesh space) moved by the blend of its joints' world * inverse bind matrices (3.7.3.3; the
// node's own transform is ignored). A vertex without weights gets the node's world transform.
void pose_skinned_face(const Model& m, int node, const std::vector<glm::dmat4>& world, Geometry& g,
                       const std::string& file) {
  const int skin = m.nodes[size_t(node)].skin;
  const std::vector<int>& joints = m.skins[size_t(skin)].joints;
  const std::vector<glm::dmat4> ibm = inverse_bind_matrices(m, skin, file);
  std::vector<glm::dmat4> joint_matrix(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) joint_matrix[j] = world[size_t(joints[j])] * ibm[j];
  const SkinnedNode s = read_skinned_node(m, node, world, file);  // for the weights
  const size_t J = joints.size();
  for (size_t v = 0; v < g.mesh.positions.size(); ++v) {
    glm::dmat4 blend(0.0);
    double sum = 0.0;
    for (size_t j = 0; j < J; ++j) {
      const double w = s.weights[v * J + j];
      if (w != 0.0) blend += w * joint_matrix[j], sum += w;
    }
    blend = sum > 0.0 ? blend / sum : world[size_t(node)];
    const glm::dvec3 p(blend * glm::dvec4(glm::dvec3(g.mesh.positions[v]), 1.0));
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw input_error(file, indexed("skins", size_t(skin)),
                        "the skinned rest pose of vertex " + std::to_string(v) + " is not finite");
    g.mesh.positions[v] = glm::vec3(p);
    if (g.normals_from_file) {
      const glm::dvec3 n = glm::inverseTranspose(glm::dmat3(blend)) * glm::dvec3(g.mesh.normals[v]);
      const double len = glm::length(n);
      g.mesh.normals[v] = len > 1e-12 && std::isfinite(len) ? glm::vec3(n / len) : g.mesh.normals[v];
    }
  }
  if (!g.normals_from_file) g.mesh.normals = vertex_normals(g.mesh.positions, g.mesh.triangles);
}

}  // namespace gltf

using namespace gltf;

SkinnedMesh load_skinned(const std::string& path, uint32_t vertex_count) {
  std::vector<std::string> files{path};
  const Model m = read_model(path, &files);
  std::string seen;
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& n = m.nodes[i];
    if (n.mesh < 0 || n.skin < 0) continue;
    const size_t count = mesh_vertex_count(m, n.mesh);
    if (vertex_count != 0 && count != vertex_count) {
      seen += (seen.empty() ? "" : ", ") + indexed("nodes", i) + " '" + n.name + "' " + std::to_string(count);
      continue;
    }
    const std::vector<glm::dmat4> world = world_matrices(m);
    SkinnedNode s = read_skinned_node(m, int(i), world, path);
    SkinnedMesh out;
    out.files = files;
    out.mesh = std::move(s.geometry.mesh);
    out.weights = std::move(s.weights);
    read_joints(m, n.skin, out.joint_names, out.joint_parents);
    for (int j : m.skins[size_t(n.skin)].joints)
      out.joint_positions.push_back(glm::vec3(glm::dvec3(world[size_t(j)][3])));
    return out;
  }
  if (seen.empty()) throw input_error(path, "skins", "no node with a mesh and a skin");
  throw input_error(path, "meshes",
                    "no skinned mesh with " + std::to_string(vertex_count) + " vertices (seen: " + seen + ")");
}

}  // namespace maskle
