// The Maskle file format (docs/maskle-format.md): node 0 = the mask mesh node (skin 0,
// extras.maskle = landmarks, tongue, faces, anchors), joint nodes after it, the root joint at the
// scene root. load_maskle reads and validates it; write_maskle writes a skinned mesh whose joints
// sit at the anchors' positions.
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "maskle/error.h"
#include "maskle/markers.h"
#include "maskle/maskle_asset.h"
#include "model.h"

namespace maskle {

using namespace gltf;

namespace {

uint32_t vertex_index(const json& j, uint32_t limit, const std::string& file, const std::string& field) {
  if (!j.is_number_integer() || j.get<int64_t>() < 0 || j.get<int64_t>() >= int64_t(limit))
    throw input_error(file, field, "must be an index in 0.." + std::to_string(int64_t(limit) - 1));
  return j.get<uint32_t>();
}

glm::vec3 vec3_of(const json& j, const std::string& file, const std::string& field) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw input_error(file, field, "must be an array of 3 numbers");
  return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

const json& member(const json& o, const char* key, const std::string& file, const std::string& field) {
  if (!o.is_object() || !o.contains(key)) throw input_error(file, field, "missing");
  return o[key];
}

Maskle maskle_of_model(const Model& m, const std::string& path) {
  int node = -1;
  for (size_t i = 0; i < m.nodes.size() && node < 0; ++i)
    if (m.nodes[i].mesh >= 0 && m.nodes[i].skin >= 0) node = int(i);
  if (node < 0) throw input_error(path, "skins", "Maskle has no skin (no node with a mesh and a skin)");
  SkinnedNode s = read_skinned_node(m, node, world_matrices(m), path);
  const tinygltf::Node& n = m.nodes[size_t(node)];

  Maskle mk;
  mk.name = n.name;
  mk.positions = std::move(s.geometry.mesh.positions);
  mk.triangles = std::move(s.geometry.mesh.triangles);
  read_joints(m, n.skin, mk.joint_names, mk.joint_parents);
  const uint32_t V = mk.vertex_count(), J = mk.joint_count();
  mk.weights = std::move(s.weights);
  for (uint32_t v = 0; v < V; ++v) {  // rows renormalised
    double sum = 0.0;
    for (uint32_t j = 0; j < J; ++j) sum += mk.weights[size_t(v) * J + j];
    if (sum > 0.0)
      for (uint32_t j = 0; j < J; ++j) mk.weights[size_t(v) * J + j] = float(mk.weights[size_t(v) * J + j] / sum);
  }

  const json extras = to_json(n.extras);
  const json& x = member(extras, "maskle", path, "extras.maskle");
  if (!x.contains("version") || x["version"] != 1) throw input_error(path, "extras.maskle.version", "must be 1");
  const json& landmarks = member(x, "landmarks", path, "extras.maskle.landmarks");
  for (int k = 0; k < marker_count; ++k) {
    const std::string field = std::string("extras.maskle.landmarks.") + marker_names()[size_t(k)];
    mk.landmarks[size_t(k)] = vertex_index(member(landmarks, marker_names()[size_t(k)], path, field), V, path, field);
  }
  if (x.contains("tongue")) {
    if (!x["tongue"].is_array()) throw input_error(path, "extras.maskle.tongue", "must be an array");
    for (size_t i = 0; i < x["tongue"].size(); ++i)
      mk.tongue.push_back(vertex_index(x["tongue"][i], V, path, "extras.maskle.tongue[" + std::to_string(i) + "]"));
  }
  if (x.contains("faces")) {
    const json& faces = x["faces"];
    if (!faces.is_array()) throw input_error(path, "extras.maskle.faces", "must be an array");
    for (size_t f = 0; f < faces.size(); ++f) {
      const std::string field = "extras.maskle.faces[" + std::to_string(f) + "]";
      if (!faces[f].is_array() || faces[f].size() < 3 || faces[f].size() > 4)
        throw input_error(path, field, "must be an array of 3 or 4 vertex indices");
      std::vector<uint32_t> face;
      for (const json& c : faces[f]) face.push_back(vertex_index(c, V, path, field));
      mk.faces.push_back(face);
    }
    if (triangulate_faces(mk.faces) != mk.triangles)
      throw input_error(path, "extras.maskle.faces", "do not triangulate to the mesh's indices");
  } else {
    for (const glm::uvec3& t : mk.triangles) mk.faces.push_back({t.x, t.y, t.z});
  }
  const json& anchors = member(x, "anchors", path, "extras.maskle.anchors");
  for (const std::string& name : mk.joint_names) {
    const std::string field = "extras.maskle.anchors." + name;
    const json& a = member(anchors, name.c_str(), path, field);
    JointAnchor anchor;
    anchor.triangle = vertex_index(member(a, "triangle", path, field + ".triangle"), uint32_t(mk.triangles.size()),
                                   path, field + ".triangle");
    anchor.barycentric = vec3_of(member(a, "barycentric", path, field + ".barycentric"), path, field + ".barycentric");
    anchor.offset = vec3_of(member(a, "offset", path, field + ".offset"), path, field + ".offset");
    mk.anchors.push_back(anchor);
  }
  if (x.contains("fit")) {
    const json& fit = x["fit"];
    if (!fit.is_object()) throw input_error(path, "extras.maskle.fit", "must be an object");
    for (auto it = fit.begin(); it != fit.end(); ++it)
      if (it.key() != "smooth" && it.key() != "smooth_radius" && it.key() != "one_to_one")
        throw input_error(path, "extras.maskle.fit." + it.key(),
                          "is not a fit setting a Maskle can carry (smooth, smooth_radius, one_to_one)");
    if (fit.contains("smooth")) {
      const json& v = fit["smooth"];
      if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > 1000)
        throw input_error(path, "extras.maskle.fit.smooth", "must be an integer 0..1000");
      mk.fit.smooth = v.get<int>();
    }
    if (fit.contains("smooth_radius")) {
      const json& v = fit["smooth_radius"];
      if (!v.is_number() || !(v.get<double>() > 0.0) || v.get<double>() > 10.0)
        throw input_error(path, "extras.maskle.fit.smooth_radius", "must be a number in (0, 10] (face-size units)");
      if (fit.contains("smooth"))
        throw input_error(path, "extras.maskle.fit.smooth_radius", "and fit.smooth cannot both be set");
      mk.fit.smooth_radius = v.get<double>();
    }
    if (fit.contains("one_to_one")) {
      const json& v = fit["one_to_one"];
      if (!v.is_boolean()) throw input_error(path, "extras.maskle.fit.one_to_one", "must be true or false");
      mk.fit.one_to_one = v.get<bool>();
    }
  }
  validate_maskle(mk, path);
  return mk;
}

}  // namespace

Maskle load_maskle(const std::string& path) { return maskle_of_model(read_model(path), path); }
Maskle load_maskle_from_memory(const std::string& bytes, const std::string& name) {
  return maskle_of_model(parse_model(bytes, name, "", false), name);
}

void write_maskle(const Maskle& mk, const std::string& path) {
  validate_maskle(mk, path);
  const uint32_t V = mk.vertex_count(), J = mk.joint_count();
  Model m;
  m.asset.version = "2.0";
  m.asset.generator = "maskle";
  m.buffers.emplace_back();
  Appender add{m};

  // Geometry: one TRIANGLES primitive.
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = add.positions(mk.positions);
  std::vector<glm::vec3> normals = vertex_normals(mk.positions, mk.triangles);
  for (glm::vec3& nv : normals)
    if (nv == glm::vec3(0.0f)) nv = glm::vec3(0, 0, 1);  // isolated vertex: any unit normal
  prim.attributes["NORMAL"] = add.vec3s(normals);
  prim.indices = add.indices(mk.triangles, V);

  // Influences: each row's non-zero weights heaviest first, as many sets of four as needed.
  std::vector<std::vector<std::pair<float, uint32_t>>> rows(V);
  size_t widest = 1;
  for (uint32_t v = 0; v < V; ++v) {
    for (uint32_t j = 0; j < J; ++j)
      if (mk.weight(v, j) != 0.0f) rows[v].push_back({mk.weight(v, j), j});
    std::stable_sort(rows[v].begin(), rows[v].end(), [](auto& a, auto& b) { return a.first > b.first; });
    widest = std::max(widest, rows[v].size());
  }
  for (size_t set = 0; set * 4 < widest; ++set) {
    std::vector<glm::u16vec4> joints(V, glm::u16vec4(0));
    std::vector<glm::vec4> weights(V, glm::vec4(0.0f));
    for (uint32_t v = 0; v < V; ++v)
      for (size_t k = 0; k < 4 && set * 4 + k < rows[v].size(); ++k) {
        weights[v][int(k)] = rows[v][set * 4 + k].first;
        joints[v][int(k)] = uint16_t(rows[v][set * 4 + k].second);
      }
    std::tie(prim.attributes["JOINTS_" + std::to_string(set)], prim.attributes["WEIGHTS_" + std::to_string(set)]) =
        add.influences(joints, weights, J);
  }
  tinygltf::Mesh mesh;
  mesh.name = mk.name;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);

  // Mask node with the maskle extras.
  json x;
  x["version"] = 1;
  for (int k = 0; k < marker_count; ++k) x["landmarks"][marker_names()[size_t(k)]] = mk.landmarks[size_t(k)];
  x["tongue"] = mk.tongue;
  x["faces"] = mk.faces;
  for (uint32_t j = 0; j < J; ++j) {
    const JointAnchor& a = mk.anchors[j];
    x["anchors"][mk.joint_names[j]] = {{"triangle", a.triangle},
                                       {"barycentric", {a.barycentric.x, a.barycentric.y, a.barycentric.z}},
                                       {"offset", {a.offset.x, a.offset.y, a.offset.z}}};
  }
  if (mk.fit.smooth) x["fit"]["smooth"] = *mk.fit.smooth;
  if (mk.fit.smooth_radius) x["fit"]["smooth_radius"] = *mk.fit.smooth_radius;
  if (mk.fit.one_to_one) x["fit"]["one_to_one"] = *mk.fit.one_to_one;
  tinygltf::Node mask_node;
  mask_node.name = mk.name;
  mask_node.mesh = 0;
  mask_node.extras = to_value(json{{"maskle", x}});
  m.nodes.push_back(mask_node);

  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  // Joints at their anchors' positions (offsets in units of the mask's face size).
  MarkerPoints points;
  for (int k = 0; k < marker_count; ++k) points[size_t(k)] = mk.positions[mk.landmarks[size_t(k)]];
  const float size = face_frame(points).size;
  std::vector<glm::vec3> joint_positions;
  for (uint32_t j = 0; j < J; ++j)
    joint_positions.push_back(anchor_position(mk.anchors[j], mk.positions, mk.triangles, size));
  m.nodes[0].skin = add_skeleton(m, 0, mk.joint_names, mk.joint_parents, joint_positions, glm::dmat4(1.0));
  write_model(std::move(m), path);
}

}  // namespace maskle
