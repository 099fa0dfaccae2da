// Replacing the joints of an existing skin that carry the rig's names (replace_existing_joints): a
// face that maskle rigged before, or a body skin with its own `jaw`. Their weights return to their
// nearest remaining ancestor joint, they leave the skin and the node tree, and the face is read
// again, so that the fit and the merge that follow see the face as it was without them.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>

#include "maskle/error.h"
#include "model.h"

namespace maskle {
namespace gltf {

namespace {

bool is_rotation(const glm::dmat3& l) {
  const glm::dmat3 d = glm::transpose(l) * l - glm::dmat3(1.0);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if (std::abs(d[c][r]) > 1e-12) return false;
  return glm::determinant(l) > 0.0;
}

// Sets the local transform of `n` to chain * local(n). A chain that is a translation, or a
// rotation and a translation, keeps a TRS node in TRS form (so animation channels still apply);
// otherwise the node gets a matrix.
void prepend_transform(tinygltf::Node& n, const glm::dmat4& chain) {
  if (chain == glm::dmat4(1.0)) return;
  const glm::dmat3 linear(chain);
  if (n.matrix.size() != 16 && is_rotation(linear)) {
    glm::dvec3 t(0.0);
    if (n.translation.size() == 3) t = glm::dvec3(n.translation[0], n.translation[1], n.translation[2]);
    t = glm::dvec3(chain[3]) + linear * t;
    n.translation = {t.x, t.y, t.z};
    if (linear != glm::dmat3(1.0)) {
      glm::dquat q(1.0, 0.0, 0.0, 0.0);
      if (n.rotation.size() == 4) q = glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
      q = glm::normalize(glm::quat_cast(linear) * q);
      n.rotation = {q.x, q.y, q.z, q.w};
    }
    return;
  }
  const glm::dmat4 local = chain * local_matrix(n);
  n.translation.clear();
  n.rotation.clear();
  n.scale.clear();
  n.matrix.assign(glm::value_ptr(local), glm::value_ptr(local) + 16);
}

// Removes the nodes marked in `drop`: their kept children take their place (in the parent's
// children or a scene's roots) with their world transforms kept, and every reference to a node
// is renumbered (a skin's skeleton that is removed becomes its nearest kept ancestor). No removed
// node may be a joint of a skin or an animation target. Returns the new index of every old node
// (-1: removed).
std::vector<int> remove_nodes(Model& m, const std::vector<bool>& drop) {
  const size_t N = m.nodes.size();
  const std::vector<int> parent = node_parents(m);
  std::vector<glm::dmat4> local(N);
  for (size_t i = 0; i < N; ++i) local[i] = local_matrix(m.nodes[i]);
  for (size_t c = 0; c < N; ++c) {
    if (drop[c] || parent[c] < 0 || !drop[size_t(parent[c])]) continue;
    glm::dmat4 chain(1.0);
    for (int a = parent[c]; a >= 0 && drop[size_t(a)]; a = parent[size_t(a)]) chain = local[size_t(a)] * chain;
    prepend_transform(m.nodes[c], chain);
  }
  std::function<void(int, std::vector<int>&)> lift = [&](int n, std::vector<int>& out) {
    if (!drop[size_t(n)]) {
      out.push_back(n);
      return;
    }
    for (int c : m.nodes[size_t(n)].children) lift(c, out);
  };
  auto expand = [&](const std::vector<int>& list) {
    std::vector<int> out;
    for (int n : list) lift(n, out);
    return out;
  };
  for (size_t i = 0; i < N; ++i)
    if (!drop[i]) m.nodes[i].children = expand(m.nodes[i].children);
  for (tinygltf::Scene& s : m.scenes) s.nodes = expand(s.nodes);

  std::vector<int> index(N, -1);
  int next = 0;
  for (size_t i = 0; i < N; ++i)
    if (!drop[i]) index[i] = next++;
  auto kept_ancestor = [&](int n) {
    while (n >= 0 && drop[size_t(n)]) n = parent[size_t(n)];
    return n < 0 ? -1 : index[size_t(n)];
  };
  for (tinygltf::Node& n : m.nodes)
    for (int& c : n.children) c = index[size_t(c)];
  for (tinygltf::Scene& s : m.scenes)
    for (int& n : s.nodes) n = index[size_t(n)];
  for (tinygltf::Skin& s : m.skins) {
    for (int& j : s.joints) j = index[size_t(j)];
    if (s.skeleton >= 0) s.skeleton = kept_ancestor(s.skeleton);
  }
  for (tinygltf::Animation& a : m.animations)
    for (tinygltf::AnimationChannel& c : a.channels)
      if (c.target_node >= 0) c.target_node = index[size_t(c.target_node)];
  std::vector<tinygltf::Node> nodes;
  for (size_t i = 0; i < N; ++i)
    if (!drop[i]) nodes.push_back(std::move(m.nodes[i]));
  m.nodes = std::move(nodes);
  return index;
}

int influence_sets(const tinygltf::Primitive& p) {
  int n = 0;
  while (p.attributes.count("JOINTS_" + std::to_string(n)) && p.attributes.count("WEIGHTS_" + std::to_string(n))) ++n;
  return n;
}

// Rewrites the influences of one primitive skinned by a skin of J joints: joint k becomes
// new_index[k] (a replaced joint its ancestor's index), influences on the same joint are summed
// (in double), heaviest first, in as many JOINTS_n/WEIGHTS_n sets as the primitive had.
void remap_influences(Model& m, int mesh, int prim, const std::vector<size_t>& new_index, size_t new_count,
                      const std::string& file) {
  tinygltf::Primitive& p = m.meshes[size_t(mesh)].primitives[size_t(prim)];
  const int sets = influence_sets(p);
  if (sets == 0) return;
  const size_t J = new_index.size();
  std::vector<AccessorValues> jv, wv;
  for (int set = 0; set < sets; ++set) {
    jv.push_back(read_accessor(m, p.attributes.at("JOINTS_" + std::to_string(set)), {TINYGLTF_TYPE_VEC4}, file));
    wv.push_back(read_accessor(m, p.attributes.at("WEIGHTS_" + std::to_string(set)), {TINYGLTF_TYPE_VEC4}, file));
    if (jv.back().count != jv[0].count || wv.back().count != jv[0].count)
      throw input_error(file, primitive_field(mesh, prim), "JOINTS/WEIGHTS sets of different counts");
  }
  const size_t V = jv[0].count;
  std::vector<std::vector<glm::u16vec4>> joints(size_t(sets), std::vector<glm::u16vec4>(V, glm::u16vec4(0)));
  std::vector<std::vector<glm::vec4>> weights(size_t(sets), std::vector<glm::vec4>(V, glm::vec4(0.0f)));
  std::vector<std::pair<size_t, double>> row;  // (new joint, weight)
  for (size_t v = 0; v < V; ++v) {
    row.clear();
    for (int set = 0; set < sets; ++set)
      for (int c = 0; c < 4; ++c) {
        const double w = wv[size_t(set)].at(v, c);
        if (w == 0.0) continue;
        const double j = jv[size_t(set)].at(v, c);
        if (j >= double(J))
          throw input_error(
              file, primitive_field(mesh, prim),
              "joint " + std::to_string(size_t(j)) + " out of range (skin has " + std::to_string(J) + ")");
        const size_t nj = new_index[size_t(j)];
        auto it = std::find_if(row.begin(), row.end(), [&](const auto& e) { return e.first == nj; });
        if (it == row.end())
          row.push_back({nj, w});
        else
          it->second += w;
      }
    std::stable_sort(row.begin(), row.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    for (size_t k = 0; k < row.size(); ++k) {
      joints[k / 4][v][int(k % 4)] = uint16_t(row[k].first);
      weights[k / 4][v][int(k % 4)] = float(row[k].second);
    }
  }
  Appender add{m};
  for (int set = 0; set < sets; ++set)
    std::tie(p.attributes["JOINTS_" + std::to_string(set)], p.attributes["WEIGHTS_" + std::to_string(set)]) =
        add.influences(joints[size_t(set)], weights[size_t(set)], new_count);
}

void erase_influences(tinygltf::Primitive& p) {
  for (auto it = p.attributes.begin(); it != p.attributes.end();)
    it = it->first.rfind("JOINTS_", 0) == 0 || it->first.rfind("WEIGHTS_", 0) == 0 ? p.attributes.erase(it)
                                                                                   : std::next(it);
}

}  // namespace

}  // namespace gltf

using namespace gltf;

std::vector<std::string> replace_existing_joints(FaceScene& face, const std::vector<std::string>& rig_joint_names,
                                                 ExistingJoints mode) {
  if (face.skin < 0) return {};
  const int s = face.skin;
  const Model& in = face.document->model;
  const std::vector<int> joints = in.skins[size_t(s)].joints;
  const size_t J = joints.size();
  std::vector<bool> replaced(J, false);
  std::vector<std::string> names;
  for (size_t k = 0; k < J; ++k) {
    const std::string& name = in.nodes[size_t(joints[k])].name;
    if (std::find(rig_joint_names.begin(), rig_joint_names.end(), name) == rig_joint_names.end()) continue;
    if (mode == ExistingJoints::error)
      throw input_error(face.path, indexed("nodes", size_t(joints[k])),
                        "the face's skin already has a joint named '" + name +
                            "', one of the Maskle's joints (a face rigged before?); --existing-joints replace "
                            "replaces such joints");
    replaced[k] = true;
    names.push_back(name);
  }
  if (names.empty()) return {};

  Model m = in;
  const std::vector<int> parent = node_parents(m);
  std::map<int, size_t> skin_index;  // node -> index in the skin
  for (size_t k = 0; k < J; ++k) skin_index.emplace(joints[k], k);
  const bool whole = std::find(replaced.begin(), replaced.end(), false) == replaced.end();
  // The joint that takes a replaced joint's weight: its nearest ancestor joint not replaced.
  std::vector<size_t> new_index(J, 0);
  std::vector<int> kept_joints;
  for (size_t k = 0; k < J; ++k)
    if (!replaced[k]) {
      new_index[k] = kept_joints.size();
      kept_joints.push_back(joints[k]);
    }
  std::vector<std::string> heirs;
  for (size_t k = 0; k < J && !whole; ++k) {
    if (!replaced[k]) continue;
    int a = parent[size_t(joints[k])];
    while (a >= 0 && !(skin_index.count(a) && !replaced[skin_index[a]])) a = parent[size_t(a)];
    if (a < 0)
      throw input_error(face.path, indexed("nodes", size_t(joints[k])),
                        "joint '" + in.nodes[size_t(joints[k])].name +
                            "' has the name of one of the Maskle's joints but no ancestor joint of the skin without "
                            "one to take its weight; rename it");
    new_index[k] = new_index[skin_index[a]];
    const std::string& heir = m.nodes[size_t(a)].name;
    if (std::find(heirs.begin(), heirs.end(), heir) == heirs.end()) heirs.push_back(heir);
  }

  // Meshes skinned by the skin; one also used by a node not skinned by it is copied first.
  std::vector<int> meshes;
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const int mi = m.nodes[i].mesh;
    if (m.nodes[i].skin != s || mi < 0 || std::find(meshes.begin(), meshes.end(), mi) != meshes.end()) continue;
    int use = mi;
    for (const tinygltf::Node& n : m.nodes)
      if (n.mesh == mi && n.skin != s) {
        m.meshes.push_back(m.meshes[size_t(mi)]);
        use = int(m.meshes.size() - 1);
        for (tinygltf::Node& o : m.nodes)
          if (o.mesh == mi && o.skin == s) o.mesh = use;
        break;
      }
    meshes.push_back(use);
  }
  if (m.buffers.empty()) m.buffers.emplace_back();
  for (int mi : meshes)
    for (size_t pi = 0; pi < m.meshes[size_t(mi)].primitives.size(); ++pi) {
      if (whole)
        erase_influences(m.meshes[size_t(mi)].primitives[pi]);
      else
        remap_influences(m, mi, int(pi), new_index, kept_joints.size(), face.path);
    }

  // The skin: the kept joints and their inverse bind matrices, or no skin at all.
  if (whole) {
    m.skins.erase(m.skins.begin() + s);
    for (tinygltf::Node& n : m.nodes) {
      if (n.skin == s) {
        n.skin = -1;  // its transform was ignored while skinned (3.7.3): the bind pose is mesh space
        n.matrix.clear();
        n.translation.clear();
        n.rotation.clear();
        n.scale.clear();
      } else if (n.skin > s) {
        --n.skin;
      }
    }
  } else {
    tinygltf::Skin& sk = m.skins[size_t(s)];
    if (sk.inverseBindMatrices >= 0) {
      const std::vector<glm::dmat4> ibm = inverse_bind_matrices(m, s, face.path);
      std::vector<glm::mat4> kept;
      for (size_t k = 0; k < J; ++k)
        if (!replaced[k]) kept.push_back(glm::mat4(ibm[k]));
      sk.inverseBindMatrices = Appender{m}.accessor(kept, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
    }
    sk.joints = kept_joints;
  }

  // The replaced joints' nodes leave the tree unless something else uses them.
  std::vector<bool> drop(m.nodes.size(), false);
  std::vector<std::string> stay;
  for (size_t k = 0; k < J; ++k) {
    if (!replaced[k]) continue;
    const int n = joints[k];
    const tinygltf::Node& nd = m.nodes[size_t(n)];
    bool used = nd.mesh >= 0 || nd.camera >= 0 || nd.skin >= 0 || !nd.extensions.empty();
    for (size_t si = 0; si < m.skins.size() && !used; ++si)
      used = m.skins[si].skeleton == n || std::count(m.skins[si].joints.begin(), m.skins[si].joints.end(), n) > 0;
    for (const tinygltf::Animation& a : m.animations)
      for (const tinygltf::AnimationChannel& c : a.channels) used = used || c.target_node == n;
    if (used)
      stay.push_back(nd.name);
    else
      drop[size_t(n)] = true;
  }
  const std::vector<int> index = remove_nodes(m, drop);
  face.node = index[size_t(face.node)];
  face.mesh_index = m.nodes[size_t(face.node)].mesh;

  auto doc = std::make_shared<FaceScene::Document>();
  doc->model = std::move(m);
  doc->scene = face.document->scene;
  face.document = std::move(doc);
  read_face_geometry(face.document->model, face);

  std::string w = "the face's skin has the Maskle's joints " + quoted_list(names) + " (a face rigged before?): ";
  if (whole)
    w += "replaced; the skin had no other joints and was removed, the face is rigged as one without a skin";
  else
    w += "replaced, their weights returned to " + quoted_list(heirs);
  if (!stay.empty())
    w += "; " + quoted_list(stay) +
         " left the skin but stay in the node tree (used by an animation, "
         "another skin, a mesh or a camera)";
  face.warnings.push_back(w);
  return names;
}

}  // namespace maskle
