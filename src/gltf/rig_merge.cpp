// Adding the rig to the face (write_rigged_face): the model is copied and the rig goes in, either
// as a new skeleton and skin (a face node that is not a transform-free root gets its world matrix
// baked into the geometry first) or, for a face that already has a skin, merged into that skin
// under a parent joint whose weights the facial joints are carved out of. Rigid bindings then put
// other meshes (eyes, teeth) under joints, and write.cpp serialises the result.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>

#include "maskle/error.h"
#include "model.h"

namespace maskle {
namespace gltf {

// Joint nodes and their skin (3.7.3). Joint j gets a node named names[j]; the root sits at the
// scene root with translation = its world position, every other joint is a child of its parent
// with translation = the offset from it; no rotation or scale. The inverse bind matrix of joint j
// is inverse(world(j)) * mesh_world, world(j) summed in double from the float translations
// actually written so that the bind pose is exact. Returns the skin index.
int add_skeleton(Model& m, int scene, const std::vector<std::string>& names, const std::vector<int>& parents,
                 const std::vector<glm::vec3>& positions, const glm::dmat4& mesh_world) {
  const size_t J = names.size();
  const int first = int(m.nodes.size());
  std::vector<glm::vec3> translation(J);
  tinygltf::Skin skin;
  for (size_t j = 0; j < J; ++j) {
    const int p = parents[j];
    translation[j] = p >= 0 ? positions[j] - positions[size_t(p)] : positions[j];
    tinygltf::Node n;
    n.name = names[j];
    n.translation = {translation[j].x, translation[j].y, translation[j].z};
    m.nodes.push_back(n);
    skin.joints.push_back(first + int(j));
  }
  std::vector<glm::mat4> ibm(J);
  for (size_t j = 0; j < J; ++j) {
    const int p = parents[j];
    if (p >= 0) {
      m.nodes[size_t(first + p)].children.push_back(first + int(j));
    } else {
      m.scenes[size_t(scene)].nodes.push_back(first + int(j));
      skin.skeleton = first + int(j);
    }
    glm::dmat4 inverse_joint(1.0);
    for (int k = int(j); k != -1; k = parents[size_t(k)])
      inverse_joint[3] -= glm::dvec4(glm::dvec3(translation[size_t(k)]), 0.0);
    ibm[j] = glm::mat4(inverse_joint * mesh_world);
  }
  skin.inverseBindMatrices = Appender{m}.accessor(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
  m.skins.push_back(skin);
  return int(m.skins.size() - 1);
}

namespace {

void check_rig(const FaceScene& face, const FaceRig& rig, const Model& m, const std::string& path) {
  auto fail = [&](const std::string& msg) { throw Error(ExitCode::output, path, "rig", msg); };
  const size_t J = rig.joint_names.size(), V = face.mesh.positions.size();
  if (J == 0 || rig.joint_parents.size() != J || rig.joint_positions.size() != J)
    fail("joint names, parents and positions must have the same non-zero count");
  if (rig.joints.size() != V || rig.weights.size() != V) fail("joints/weights must have one entry per face vertex");
  if (std::count(rig.joint_parents.begin(), rig.joint_parents.end(), -1) != 1)
    fail("the rig must have exactly one root");
  for (size_t j = 0; j < J; ++j) {
    // Walking up from j must reach the root within J steps (parents in range, no cycle).
    int p = int(j);
    for (size_t steps = 0; p != -1; ++steps) {
      if (steps > J || p < -1 || p >= int(J)) fail("bad parent of joint '" + rig.joint_names[j] + "'");
      p = rig.joint_parents[size_t(p)];
    }
  }
  for (const glm::u16vec4& jv : rig.joints)
    if (size_t(std::max({jv.x, jv.y, jv.z, jv.w})) >= J) fail("joint index out of range");
  if (face.node < 0 || size_t(face.node) >= m.nodes.size() || face.mesh_index < 0 ||
      size_t(face.mesh_index) >= m.meshes.size() ||
      face.primitive_vertex_offsets.size() != m.meshes[size_t(face.mesh_index)].primitives.size() + 1)
    fail("the face scene does not match its document");
}

// Rewrites the face mesh's geometry with the world matrix baked in: POSITION, NORMAL, TANGENT and
// morph-target deltas get new accessors; with a mirroring matrix (det < 0) triangle primitives
// get new, re-wound TRIANGLES indices so front faces stay front faces.
void bake_world_transform(Model& m, int mesh_index, const glm::dmat4& world, const std::string& file) {
  const glm::dmat3 linear(world);
  const glm::dmat3 normal_matrix = glm::inverseTranspose(linear);
  const bool mirrored = glm::determinant(linear) < 0.0;
  Appender add{m};
  auto transformed = [&](int accessor, const glm::dmat3& mat, double w, bool normalize) {
    const AccessorValues v = read_accessor(m, accessor, {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, file);
    std::vector<glm::vec3> out(v.count);
    for (size_t i = 0; i < v.count; ++i) {
      glm::dvec3 p = mat * glm::dvec3(v.at(i, 0), v.at(i, 1), v.at(i, 2)) + w * glm::dvec3(world[3]);
      if (normalize && glm::length(p) > 0.0) p = glm::normalize(p);
      out[i] = glm::vec3(p);
    }
    return std::make_pair(v, out);
  };
  tinygltf::Mesh& mesh = m.meshes[size_t(mesh_index)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    tinygltf::Primitive prim = mesh.primitives[pi];  // copy: `m` grows while we work
    for (auto& [name, accessor] : prim.attributes) {
      if (name == "POSITION") {
        accessor = add.positions(transformed(accessor, linear, 1.0, false).second);
      } else if (name == "NORMAL") {
        accessor = add.vec3s(transformed(accessor, normal_matrix, 0.0, true).second);
      } else if (name == "TANGENT") {  // xyz a direction, w the handedness (flips when mirrored)
        auto [src, xyz] = transformed(accessor, linear, 0.0, true);
        std::vector<glm::vec4> t(src.count);
        for (size_t i = 0; i < src.count; ++i) t[i] = glm::vec4(xyz[i], float(mirrored ? -src.at(i, 3) : src.at(i, 3)));
        accessor = add.accessor(t, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
      }
    }
    // Morph-target deltas (3.7.2.2) are linear: POSITION deltas by the linear part, NORMAL and
    // TANGENT deltas by the normal matrix / linear part without renormalising.
    for (std::map<std::string, int>& target : prim.targets)
      for (auto& [name, accessor] : target) {
        if (name == "POSITION")
          accessor = add.positions(transformed(accessor, linear, 0.0, false).second);
        else if (name == "NORMAL")
          accessor = add.vec3s(transformed(accessor, normal_matrix, 0.0, false).second);
        else if (name == "TANGENT")
          accessor = add.vec3s(transformed(accessor, linear, 0.0, false).second);
      }
    if (mirrored && is_triangle_mode(prim.mode) && position_accessor(prim) >= 0) {
      const size_t n = m.accessors[size_t(position_accessor(mesh.primitives[pi]))].count;
      std::vector<uint32_t> idx;
      if (prim.indices >= 0) {
        for (double d : read_accessor(m, prim.indices, {TINYGLTF_TYPE_SCALAR}, file).values) idx.push_back(uint32_t(d));
      } else {
        for (size_t v = 0; v < n; ++v) idx.push_back(uint32_t(v));
      }
      std::vector<glm::uvec3> tris = assemble_triangles(idx, prim.mode, file, primitive_field(mesh_index, int(pi)));
      for (glm::uvec3& t : tris) std::swap(t.y, t.z);
      prim.indices = add.indices(tris, n);
      prim.mode = TINYGLTF_MODE_TRIANGLES;
    }
    m.meshes[size_t(mesh_index)].primitives[pi] = prim;
  }
}

// Makes `node` a root node of `scene` without transform (3.7.3: the transform of a skinned mesh
// node is ignored, and the validator warns when it is not a root or has a transform). Returns
// the node that now holds the mesh: `node` itself when it has no children, else a new root node
// (same name) that takes the mesh, leaving `node` and its subtree where they were.
int move_mesh_to_root(Model& m, int node, int scene) {
  int holder = node;
  if (!m.nodes[size_t(node)].children.empty()) {
    tinygltf::Node n;
    n.name = m.nodes[size_t(node)].name;
    n.mesh = m.nodes[size_t(node)].mesh;
    n.weights = m.nodes[size_t(node)].weights;
    m.nodes[size_t(node)].mesh = -1;
    m.nodes.push_back(n);
    holder = int(m.nodes.size() - 1);
  } else {
    for (tinygltf::Node& p : m.nodes)
      p.children.erase(std::remove(p.children.begin(), p.children.end(), node), p.children.end());
    for (tinygltf::Scene& s : m.scenes) s.nodes.erase(std::remove(s.nodes.begin(), s.nodes.end(), node), s.nodes.end());
    tinygltf::Node& n = m.nodes[size_t(node)];
    n.matrix.clear();
    n.translation.clear();
    n.rotation.clear();
    n.scale.clear();
  }
  m.scenes[size_t(scene)].nodes.push_back(holder);
  return holder;
}

// When another node instances the mesh of `node` too, `node` gets its own copy of the mesh (so
// the other instance keeps the mesh as it was). Returns the mesh index `node` now uses.
int unshare_mesh(Model& m, int node, int mesh_index) {
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (int(i) != node && m.nodes[i].mesh == mesh_index) {
      m.meshes.push_back(m.meshes[size_t(mesh_index)]);
      mesh_index = int(m.meshes.size() - 1);
      m.nodes[size_t(node)].mesh = mesh_index;
      break;
    }
  return mesh_index;
}

// Returns the node of every rig joint.
// The face primitives' influences go to `tail`, borrowed from `rig`.
std::vector<int> add_rig(Model& m, int scene_hint, const FaceScene& face, const FaceRig& rig, BufferTail& tail,
                         const std::string& path) {
  check_rig(face, rig, m, path);
  if (m.scenes.empty()) {  // joints must live in a scene: make one from the parentless nodes
    tinygltf::Scene s;
    std::vector<int> parent = node_parents(m);
    for (size_t i = 0; i < m.nodes.size(); ++i)
      if (parent[i] == -1) s.nodes.push_back(int(i));
    m.scenes.push_back(s);
    m.defaultScene = 0;
  }
  const int scene = scene_hint >= 0 ? scene_hint : 0;
  int node = face.node;
  // Other nodes instancing the face mesh keep an unskinned copy (3.7.4).
  const int mesh_index = unshare_mesh(m, node, face.mesh_index);

  // A face node below another node or with its own transform: its world matrix is baked into
  // the geometry and the mesh moves to a transform-free root node. The rendered result is the
  // same, and the inverse bind matrices become plain inverse(world joint).
  const bool is_root = node_parents(m)[size_t(node)] == -1;
  if (!is_root || has_local_transform(m.nodes[size_t(node)])) {
    bake_world_transform(m, mesh_index, world_matrices(m)[size_t(node)], path);
    node = move_mesh_to_root(m, node, scene);
  }
  const glm::dmat4 face_world = world_matrices(m)[size_t(node)];

  const int skin = add_skeleton(m, scene, rig.joint_names, rig.joint_parents, rig.joint_positions, face_world);
  m.nodes[size_t(node)].skin = skin;
  const size_t J = rig.joint_names.size();
  Appender add{m, &tail};

  // JOINTS_0/WEIGHTS_0 on every primitive (3.7.3.3); a primitive that is not part of the face
  // (points, lines) follows the root joint rigidly. Older influence sets are removed.
  tinygltf::Mesh& mesh = m.meshes[size_t(mesh_index)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const uint32_t b = face.primitive_vertex_offsets[pi], e = face.primitive_vertex_offsets[pi + 1];
    std::vector<glm::u16vec4> rigid_joints;
    std::vector<glm::vec4> rigid_weights;
    if (b == e && position_accessor(mesh.primitives[pi]) >= 0) {
      // Read, not only counted: the reader checks the count against its bufferView (a points or
      // lines primitive was never read for the face).
      const size_t n = read_accessor(m, position_accessor(mesh.primitives[pi]), {TINYGLTF_TYPE_VEC3}, face.path).count;
      rigid_joints.assign(n, glm::u16vec4(0));
      rigid_weights.assign(n, glm::vec4(1, 0, 0, 0));
    }
    std::map<std::string, int>& attrs = mesh.primitives[pi].attributes;
    for (auto it = attrs.begin(); it != attrs.end();)
      it = it->first.rfind("JOINTS_", 0) == 0 || it->first.rfind("WEIGHTS_", 0) == 0 ? attrs.erase(it) : std::next(it);
    std::tie(attrs["JOINTS_0"], attrs["WEIGHTS_0"]) =
        b < e ? add.influences(rig.joints.data() + b, rig.weights.data() + b, e - b, J, true)
              : add.influences(rigid_joints, rigid_weights, J);
  }
  return m.skins[size_t(skin)].joints;
}

// Makes the pieces P's weight is split into (P's share and the facial weights, as floats) add up,
// in double, to a sum that rounds to the float w again, so that re-rigging
// (replace_existing_joints sums them back) returns exactly w to P. The float rounding of each
// piece can leave the sum a few ulps off; the lightest piece, the one with the finest float
// spacing, then takes the remainder (it changes by at most about half an ulp of w).
void restore_sum(std::vector<std::pair<double, size_t>>& pieces, float w) {
  if (pieces.empty()) return;
  double sum = 0.0;
  for (const auto& p : pieces) sum += p.first;
  if (float(sum) == w) return;
  size_t r = 0;
  for (size_t k = 1; k < pieces.size(); ++k)
    if (pieces[k].first <= pieces[r].first) r = k;
  const double others = sum - pieces[r].first;
  float x = float(double(w) - others);
  for (int step = 0; step < 4 && float(double(x) + others) != w; ++step)
    x = std::nextafter(x, float(double(x) + others) < w ? 2.0f : -1.0f);
  if (x >= 0.0f && float(double(x) + others) == w) pieces[r].first = double(x);
}

// Number of JOINTS_n/WEIGHTS_n sets of a primitive.
int influence_sets(const tinygltf::Primitive& p) {
  int n = 0;
  while (p.attributes.count("JOINTS_" + std::to_string(n)) && p.attributes.count("WEIGHTS_" + std::to_string(n))) ++n;
  return n;
}

// A face that already has a skin: the facial joints are added to that skin under the parent
// joint P (the Maskle's root joint becomes P), and each vertex's facial weights are carved out
// of P's share: facial joint j gets w_P * f_j, P keeps w_P * (1 - sum f), every other joint keeps
// its weight, so the body deforms exactly as before. A vertex keeps at most 4 influences per
// JOINTS/WEIGHTS set the primitive had; when the facial joints do not fit in the free slots, the
// lightest facial influences are dropped and their weight returns to P (the body's influences
// are never dropped). P's pieces sum back to w_P (restore_sum), so that re-rigging the output
// returns P its weight exactly. New joints are translation-only children, their inverse bind matrices
// inverse(world(j)) * world(P) * IBM(P), so that they bind the mesh exactly as P does.
// Returns the node of every rig joint (rig joint 0, the root, is P).
std::vector<int> merge_rig(Model& m, const FaceScene& face, const FaceRig& rig, const RigWriteOptions& options,
                           RigWriteReport& report, const std::string& path) {
  check_rig(face, rig, m, path);
  const int node = face.node, skin = face.skin;
  if (skin < 0 || skin >= int(m.skins.size()) || m.nodes[size_t(node)].skin != skin)
    throw Error(ExitCode::output, path, "rig", "the face scene does not match its document");
  const std::vector<glm::dmat4> world = world_matrices(m);
  const std::vector<int> old_joints = m.skins[size_t(skin)].joints;
  const size_t OJ = old_joints.size(), V = face.mesh.positions.size(), RJ = rig.joint_names.size();
  const std::vector<glm::dmat4> ibm = inverse_bind_matrices(m, skin, face.path);
  const SkinnedNode old = read_skinned_node(m, node, world, face.path);
  if (old.weights.size() != V * OJ)
    throw Error(ExitCode::output, path, "rig", "the face scene does not match its document");

  // The parent joint: named, or the one that dominates where the face gets facial weights.
  int parent = -1;
  if (!options.parent_joint.empty()) {
    for (size_t k = 0; k < OJ && parent < 0; ++k)
      if (m.nodes[size_t(old_joints[k])].name == options.parent_joint) parent = int(k);
    if (parent < 0)
      throw Error(ExitCode::usage, face.path, "--parent-joint",
                  "the face's skin has no joint named '" + options.parent_joint +
                      "' (joints: " + quoted_list(face.skin_joint_names) + ")");
  } else {
    std::vector<double> score(OJ, 0.0), total(OJ, 0.0);
    for (size_t v = 0; v < V; ++v) {
      double facial = 0.0;
      for (int c = 0; c < 4; ++c)
        if (rig.joints[v][c] != 0) facial += rig.weights[v][c];
      for (size_t k = 0; k < OJ; ++k) score[k] += facial * old.weights[v * OJ + k], total[k] += old.weights[v * OJ + k];
    }
    const bool any = *std::max_element(score.begin(), score.end()) > 0.0;
    const std::vector<double>& by = any ? score : total;
    parent = int(std::max_element(by.begin(), by.end()) - by.begin());
    report.warnings.push_back("the face already has a skin (" + std::to_string(OJ) +
                              " joints): facial joints added under '" +
                              m.nodes[size_t(old_joints[size_t(parent)])].name +
                              "', the joint that dominates the face; choose another with --parent-joint");
  }
  report.parent_joint = m.nodes[size_t(old_joints[size_t(parent)])].name;
  const int parent_node = old_joints[size_t(parent)];
  const glm::dmat4 bind = world[size_t(parent_node)] * ibm[size_t(parent)];

  // Facial joint nodes, parents before children (rig joint 0 is P); they join the skin in the
  // rig's joint order, as in a face without a skin, whatever the order of the tree.
  std::vector<int> rig_node(RJ, -1);
  std::vector<glm::dmat4> rig_world(RJ, glm::dmat4(1.0));
  const int root = int(std::find(rig.joint_parents.begin(), rig.joint_parents.end(), -1) - rig.joint_parents.begin());
  rig_node[size_t(root)] = parent_node;
  rig_world[size_t(root)] = world[size_t(parent_node)];
  std::vector<size_t> new_index(RJ, size_t(parent));  // index in the merged skin
  tinygltf::Skin& sk = m.skins[size_t(skin)];
  std::vector<glm::dmat4> all_ibm = ibm;
  for (size_t placed = 1; placed < RJ;) {
    for (size_t j = 0; j < RJ; ++j) {
      const int p = rig.joint_parents[j];
      if (rig_node[j] >= 0 || p < 0 || rig_node[size_t(p)] < 0) continue;
      const glm::dvec3 t(glm::inverse(rig_world[size_t(p)]) * glm::dvec4(glm::dvec3(rig.joint_positions[j]), 1.0));
      tinygltf::Node n;
      n.name = rig.joint_names[j];
      n.translation = {double(float(t.x)), double(float(t.y)), double(float(t.z))};
      m.nodes.push_back(n);
      rig_node[j] = int(m.nodes.size() - 1);
      m.nodes[size_t(rig_node[size_t(p)])].children.push_back(rig_node[j]);
      glm::dmat4 local(1.0);
      local[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1.0);
      rig_world[j] = rig_world[size_t(p)] * local;
      ++placed;
    }
  }
  for (size_t j = 0; j < RJ; ++j) {
    if (int(j) == root) continue;
    new_index[j] = sk.joints.size();
    sk.joints.push_back(rig_node[j]);
    all_ibm.push_back(glm::inverse(rig_world[j]) * bind);
  }
  std::vector<glm::mat4> ibm_out(all_ibm.begin(), all_ibm.end());
  Appender add{m};
  sk.inverseBindMatrices = add.accessor(ibm_out, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
  const size_t J = sk.joints.size();

  // Another node instancing the face mesh keeps the body-only weights (a copy of the mesh).
  const int mesh_index = unshare_mesh(m, node, face.mesh_index);

  tinygltf::Mesh& mesh = m.meshes[size_t(mesh_index)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const uint32_t b = face.primitive_vertex_offsets[pi], e = face.primitive_vertex_offsets[pi + 1];
    if (b == e) continue;  // points, lines: keep their influences
    const int sets = std::max(1, influence_sets(mesh.primitives[pi]));
    const size_t capacity = size_t(sets) * 4;
    std::vector<std::vector<glm::u16vec4>> joints(size_t(sets), std::vector<glm::u16vec4>(e - b, glm::u16vec4(0)));
    std::vector<std::vector<glm::vec4>> weights(size_t(sets), std::vector<glm::vec4>(e - b, glm::vec4(0.0f)));
    for (uint32_t v = b; v < e; ++v) {
      const double wp = old.weights[size_t(v) * OJ + size_t(parent)];
      std::vector<std::pair<double, size_t>> body, facial;  // (weight, merged joint index)
      for (size_t k = 0; k < OJ; ++k)
        if (k != size_t(parent) && old.weights[size_t(v) * OJ + k] != 0.0)
          body.push_back({old.weights[size_t(v) * OJ + k], k});
      if (wp > 0.0)
        for (int c = 0; c < 4; ++c)
          if (rig.joints[v][c] != root && rig.weights[v][c] > 0.0f)
            facial.push_back({double(float(wp * rig.weights[v][c])), new_index[rig.joints[v][c]]});
      std::stable_sort(facial.begin(), facial.end(), [](auto& x, auto& y) { return x.first > y.first; });
      double facial_sum = 0.0;
      for (const auto& f : facial) facial_sum += f.first;
      const size_t slots = capacity - std::min(capacity - 1, body.size());  // P had a slot
      // P needs a slot of its own unless the facial joints take all of its weight.
      const bool parent_needed = wp - facial_sum > 1e-9 || facial.size() > slots;
      const size_t keep = std::min(facial.size(), parent_needed ? slots - 1 : slots);
      if (keep < facial.size()) {
        report.dropped_influences += facial.size() - keep;
        facial.resize(keep);
      }
      facial_sum = 0.0;
      for (const auto& f : facial) facial_sum += f.first;
      std::vector<std::pair<double, size_t>> row = body;
      if (wp > 0.0) {
        const double share = wp - facial_sum;
        if ((parent_needed && share > 0.0) || facial.empty())
          facial.insert(facial.begin(), {double(float(share)), size_t(parent)});
        restore_sum(facial, float(wp));
      }
      row.insert(row.end(), facial.begin(), facial.end());
      std::stable_sort(row.begin(), row.end(), [](auto& x, auto& y) { return x.first > y.first; });
      if (row.size() > capacity) row.resize(capacity);  // only when the input itself had more
      for (size_t k = 0; k < row.size(); ++k) {
        joints[k / 4][v - b][int(k % 4)] = uint16_t(row[k].second);
        weights[k / 4][v - b][int(k % 4)] = float(row[k].first);
      }
    }
    std::map<std::string, int>& attrs = mesh.primitives[pi].attributes;
    for (auto it = attrs.begin(); it != attrs.end();)
      it = it->first.rfind("JOINTS_", 0) == 0 || it->first.rfind("WEIGHTS_", 0) == 0 ? attrs.erase(it) : std::next(it);
    for (int set = 0; set < sets; ++set)
      std::tie(attrs["JOINTS_" + std::to_string(set)], attrs["WEIGHTS_" + std::to_string(set)]) =
          add.influences(joints[size_t(set)], weights[size_t(set)], J);
  }
  if (report.dropped_influences > 0)
    report.warnings.push_back(std::to_string(report.dropped_influences) +
                              " facial influences did not fit in the 4 slots per influence set of their vertex: "
                              "dropped (the lightest first), their weight returned to '" +
                              report.parent_joint + "'");
  return rig_node;
}

// Rigid bindings (--bind MESH=JOINT): every scene node using mesh MESH becomes a child of the
// joint node, with a local matrix that keeps its world transform.
void bind_meshes(Model& m, int scene, const FaceScene& face, const FaceRig& rig, const std::vector<int>& rig_nodes,
                 const RigWriteOptions& options, const std::string& path) {
  for (const auto& [mesh_name, joint_name] : options.bind) {
    const std::string field = "--bind " + mesh_name + "=" + joint_name;
    int joint = -1;
    for (size_t j = 0; j < rig.joint_names.size() && joint < 0; ++j)
      if (rig.joint_names[j] == joint_name) joint = rig_nodes[j];
    if (joint < 0 && face.skin >= 0)
      for (int j : m.skins[size_t(face.skin)].joints)
        if (joint < 0 && m.nodes[size_t(j)].name == joint_name) joint = j;
    if (joint < 0) {
      std::vector<std::string> names = rig.joint_names;
      names.insert(names.end(), face.skin_joint_names.begin(), face.skin_joint_names.end());
      throw Error(ExitCode::usage, face.path, field,
                  "no joint named '" + joint_name + "' (joints: " + quoted_list(names) + ")");
    }
    std::vector<int> nodes;
    for (int n : scene_order(m))
      if (m.nodes[size_t(n)].mesh >= 0 && m.meshes[size_t(m.nodes[size_t(n)].mesh)].name == mesh_name)
        nodes.push_back(n);
    if (nodes.empty()) {
      std::vector<std::string> names;
      for (const tinygltf::Mesh& me : m.meshes) names.push_back(me.name);
      throw Error(ExitCode::usage, face.path, field,
                  "no node of the scene uses a mesh named '" + mesh_name + "' (meshes: " + quoted_list(names) + ")");
    }
    for (int n : nodes) {
      if (n == face.node || m.nodes[size_t(n)].mesh == m.nodes[size_t(face.node)].mesh)
        throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is the face mesh");
      if (m.nodes[size_t(n)].skin >= 0)
        throw Error(ExitCode::usage, face.path, field,
                    "'" + mesh_name + "' is skinned; only unskinned meshes can be bound rigidly");
      const std::vector<int> parent = node_parents(m);
      for (int a = joint; a != -1; a = parent[size_t(a)])
        if (a == n)
          throw Error(ExitCode::usage, face.path, field,
                      "joint '" + joint_name + "' lies inside the node of '" + mesh_name + "'");
      const std::vector<glm::dmat4> world = world_matrices(m);
      const glm::dmat4 local = glm::inverse(world[size_t(joint)]) * world[size_t(n)];
      for (tinygltf::Node& p : m.nodes)
        p.children.erase(std::remove(p.children.begin(), p.children.end(), n), p.children.end());
      for (tinygltf::Scene& s : m.scenes) s.nodes.erase(std::remove(s.nodes.begin(), s.nodes.end(), n), s.nodes.end());
      tinygltf::Node& nd = m.nodes[size_t(n)];
      nd.translation.clear();
      nd.rotation.clear();
      nd.scale.clear();
      nd.matrix.assign(glm::value_ptr(local), glm::value_ptr(local) + 16);
      if (local == glm::dmat4(1.0)) nd.matrix.clear();
      m.nodes[size_t(joint)].children.push_back(n);
    }
  }
  (void)scene;
  (void)path;
}

}  // namespace

}  // namespace gltf

using namespace gltf;

void check_rig_write_options(const FaceScene& face, const std::vector<std::string>& rig_joint_names,
                             const RigWriteOptions& options) {
  const Model& m = face.document->model;
  if (face.skin >= 0)
    for (int j : m.skins[size_t(face.skin)].joints)
      if (std::find(rig_joint_names.begin(), rig_joint_names.end(), m.nodes[size_t(j)].name) != rig_joint_names.end())
        throw input_error(
            face.path, indexed("nodes", size_t(j)),
            "the face's skin already has a joint named '" + m.nodes[size_t(j)].name +
                "', one of the rig's joints; replace_existing_joints replaces such joints before the fit");
  if (!options.parent_joint.empty() &&
      std::find(rig_joint_names.begin(), rig_joint_names.end(), options.parent_joint) != rig_joint_names.end())
    throw Error(ExitCode::usage, face.path, "--parent-joint",
                "'" + options.parent_joint + "' is one of the Maskle's joints; the facial joints cannot go under it");
  if (face.skin < 0 && !options.parent_joint.empty())
    throw Error(ExitCode::usage, face.path, "--parent-joint", "the face has no skin to add the facial joints to");
  if (!options.parent_joint.empty() && std::find(face.skin_joint_names.begin(), face.skin_joint_names.end(),
                                                 options.parent_joint) == face.skin_joint_names.end())
    throw Error(ExitCode::usage, face.path, "--parent-joint",
                "the face's skin has no joint named '" + options.parent_joint +
                    "' (joints: " + quoted_list(face.skin_joint_names) + ")");
  for (const auto& [mesh_name, joint_name] : options.bind) {
    const std::string field = "--bind " + mesh_name + "=" + joint_name;
    std::vector<std::string> joints = rig_joint_names;
    joints.insert(joints.end(), face.skin_joint_names.begin(), face.skin_joint_names.end());
    if (std::find(joints.begin(), joints.end(), joint_name) == joints.end())
      throw Error(ExitCode::usage, face.path, field,
                  "no joint named '" + joint_name + "' (joints: " + quoted_list(joints) + ")");
    bool used = false;
    for (int n : scene_order(m)) {
      const tinygltf::Node& nd = m.nodes[size_t(n)];
      if (nd.mesh < 0 || m.meshes[size_t(nd.mesh)].name != mesh_name) continue;
      used = true;
      if (nd.mesh == face.mesh_index)
        throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is the face mesh");
      if (nd.skin >= 0)
        throw Error(ExitCode::usage, face.path, field,
                    "'" + mesh_name + "' is skinned; only unskinned meshes can be bound rigidly");
    }
    if (!used) {
      std::vector<std::string> names;
      for (const tinygltf::Mesh& me : m.meshes) names.push_back(me.name);
      throw Error(ExitCode::usage, face.path, field,
                  "no node of the scene uses a mesh named '" + mesh_name + "' (meshes: " + quoted_list(names) + ")");
    }
  }
}

void write_rigged_face(const FaceScene& face, const FaceRig& rig, const std::string& path) {
  write_rigged_face(face, rig, path, RigWriteOptions{});
}

RigWriteReport write_rigged_face(const FaceScene& face, const FaceRig& rig, const std::string& path,
                                 const RigWriteOptions& options) {
  // Room in buffer 0 for what is appended to it, so that appending does not move the input's
  // bytes: the influences of a face with a skin (up to 8 + 16 bytes a vertex and set; a face
  // without one gets them in a BufferTail), the inverse bind matrices, and when the face's world
  // matrix is baked in, its new positions, normals and tangents (40 bytes a vertex).
  const size_t sets = face.skin >= 0 ? 2 : 0;
  Model m = copy_with_room(face.document->model,
                           face.mesh.positions.size() * (24 * sets + 40) + (rig.joint_names.size() + 256) * 64);
  RigWriteReport report;
  check_rig_write_options(face, rig.joint_names, options);
  BufferTail tail;
  std::vector<int> rig_nodes;
  if (face.skin >= 0) {
    rig_nodes = merge_rig(m, face, rig, options, report, path);
  } else {
    rig_nodes = add_rig(m, face.document->scene, face, rig, tail, path);
  }
  if (!options.bind.empty()) {
    if (m.scenes.empty()) throw Error(ExitCode::output, path, "rig", "the face scene does not match its document");
    bind_meshes(m, face.document->scene, face, rig, rig_nodes, options, path);
  }
  write_model(std::move(m), path, tail);
  return report;
}

}  // namespace maskle
