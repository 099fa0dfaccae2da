// Reading the face (load_face): the file is parsed, the face is picked (the node or mesh named in
// the options, else the largest triangle mesh of the scene, with a warning when there was a
// choice) and its geometry read in world space, or in its skinned rest pose when it already has
// a skin. The model stays in FaceScene::Document for the writer.
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "model.h"

namespace maskle {

using namespace gltf;

namespace gltf {

void read_face_geometry(const Model& m, FaceScene& face) {
  const std::vector<glm::dmat4> world = world_matrices(m);
  face.world = glm::mat4(world[size_t(face.node)]);
  face.skin = m.nodes[size_t(face.node)].skin;
  face.skin_joint_names.clear();
  Geometry g =
      read_geometry(m, face.mesh_index, face.skin >= 0 ? glm::dmat4(1.0) : world[size_t(face.node)], face.path);
  if (face.skin >= 0) {
    pose_skinned_face(m, face.node, world, g, face.path);
    for (int j : m.skins[size_t(face.skin)].joints) face.skin_joint_names.push_back(m.nodes[size_t(j)].name);
  }
  face.mesh = std::move(g.mesh);
  face.normals_from_file = g.normals_from_file;
  face.primitive_vertex_offsets = std::move(g.offsets);
}

}  // namespace gltf

namespace {

FaceScene face_of_model(std::shared_ptr<FaceScene::Document> doc, const std::string& path,
                        const FaceLoadOptions& options) {
  doc->scene = active_scene(doc->model);
  const Model& m = doc->model;
  if (!options.mesh_name.empty() && !options.node_name.empty())
    throw Error(ExitCode::usage, path, "--node", "give --mesh or --node, not both");

  // The first node (scene order) of every mesh in the scene.
  const std::vector<int> order = scene_order(m);
  std::map<int, int> node_of_mesh;
  std::vector<int> meshes_in_order;
  for (int n : order) {
    int mesh = m.nodes[size_t(n)].mesh;
    if (mesh >= 0 && node_of_mesh.emplace(mesh, n).second) meshes_in_order.push_back(mesh);
  }

  int mesh = -1, node = -1;
  FaceScene face;
  if (!options.node_name.empty()) {
    std::vector<std::string> names;
    for (int n : order) {
      const tinygltf::Node& nd = m.nodes[size_t(n)];
      if (nd.mesh >= 0 && mesh_vertex_count(m, nd.mesh) > 0) names.push_back(nd.name);
      if (node < 0 && nd.name == options.node_name) node = n;
    }
    if (node < 0)
      throw input_error(path, "nodes",
                        "no node named '" + options.node_name +
                            "' in the scene (nodes with a triangle mesh: " + quoted_list(names) + ")");
    mesh = m.nodes[size_t(node)].mesh;
    if (mesh < 0 || mesh_vertex_count(m, mesh) == 0)
      throw input_error(path, indexed("nodes", size_t(node)), "node '" + options.node_name + "' has no triangle mesh");
  } else if (!options.mesh_name.empty()) {
    for (size_t i = 0; i < m.meshes.size() && mesh < 0; ++i)
      if (m.meshes[i].name == options.mesh_name) mesh = int(i);
    if (mesh < 0) {
      std::vector<std::string> names;
      for (const tinygltf::Mesh& me : m.meshes) names.push_back(me.name);
      throw input_error(path, "meshes",
                        "no mesh named '" + options.mesh_name + "' (available: " + quoted_list(names) + ")");
    }
    if (!node_of_mesh.count(mesh))
      throw input_error(path, indexed("meshes", size_t(mesh)),
                        "mesh '" + options.mesh_name + "' is not used by a node of the scene");
    if (mesh_vertex_count(m, mesh) == 0)
      throw input_error(path, indexed("meshes", size_t(mesh)), "mesh '" + options.mesh_name + "' has no triangles");
    node = node_of_mesh[mesh];
  } else {
    size_t best = 0, triangle_meshes = 0;
    for (int candidate : meshes_in_order) {
      size_t n = mesh_vertex_count(m, candidate);
      if (n == 0) continue;
      ++triangle_meshes;
      if (n > best) best = n, mesh = candidate;
    }
    if (mesh < 0) throw input_error(path, "meshes", "no triangle mesh in the scene");
    if (triangle_meshes > 1)
      face.warnings.push_back("several triangle meshes (" + std::to_string(triangle_meshes) + "); picked '" +
                              m.meshes[size_t(mesh)].name + "' (" + std::to_string(best) +
                              " vertices, the largest); choose another with --mesh or --node");
    node = node_of_mesh[mesh];
  }

  face.path = path;
  face.node = node;
  face.mesh_index = mesh;
  face.mesh_name = m.meshes[size_t(mesh)].name;
  read_face_geometry(m, face);
  face.document = std::move(doc);
  return face;
}

// Compressors renumber vertices (gltf-transform's draco and meshopt both do): said once, since
// marker indices picked on the uncompressed file then point at other vertices.
void warn_decoded(FaceScene& face, const std::vector<std::string>& decoded) {
  if (decoded.empty()) return;
  std::string names;
  for (const std::string& n : decoded) names += (names.empty() ? "" : ", ") + n;
  face.warnings.push_back("decoded " + names +
                          "; compressors usually renumber vertices, so the marker indices must "
                          "be picked on this file, not on an uncompressed original");
}

// A material needs a tangent space when it has a normal texture (core, or clearcoat's) or an
// anisotropy texture (3.9.3; KHR_materials_clearcoat, KHR_materials_anisotropy). A primitive
// without NORMAL and TANGENT under such a material is invalid unless the core normal texture lets
// a client generate the tangents (the validator's MESH_PRIMITIVE_NO_TANGENT_SPACE error): maskle
// does not make tangents, so such a file is refused.
void check_tangent_space(const Model& m, const std::string& file) {
  auto has_texture = [](const tinygltf::ExtensionMap& ext, const char* name, const char* key) {
    const auto it = ext.find(name);
    return it != ext.end() && it->second.IsObject() && it->second.Has(key);
  };
  for (size_t mi = 0; mi < m.meshes.size(); ++mi)
    for (size_t pi = 0; pi < m.meshes[mi].primitives.size(); ++pi) {
      const tinygltf::Primitive& p = m.meshes[mi].primitives[pi];
      if (p.material < 0 || size_t(p.material) >= m.materials.size()) continue;
      const tinygltf::Material& mat = m.materials[size_t(p.material)];
      if (mat.normalTexture.index >= 0 || (p.attributes.count("NORMAL") && p.attributes.count("TANGENT"))) continue;
      const char* ext = has_texture(mat.extensions, "KHR_materials_clearcoat", "clearcoatNormalTexture")
                            ? "KHR_materials_clearcoat's clearcoatNormalTexture"
                        : has_texture(mat.extensions, "KHR_materials_anisotropy", "anisotropyTexture")
                            ? "KHR_materials_anisotropy's anisotropyTexture"
                            : nullptr;
      if (ext != nullptr)
        throw input_error(file, primitive_field(int(mi), int(pi)),
                          "its material '" + mat.name + "' needs a tangent space (" + ext +
                              ") but the primitive has no NORMAL and TANGENT and the material no normalTexture: "
                              "invalid glTF that maskle cannot repair; add tangents first (e.g. npx "
                              "@gltf-transform/cli tangents IN OUT)");
    }
}

// The file's own problems that have one right repair are repaired in the document, so that the
// face is read and the output written from the repaired data: unusable normals are recomputed
// (before the face is read) and accessors' min/max rewritten from their data (after the face's
// own checks, whose messages are the more specific); what cannot be repaired is refused.
void repair_normals_of(Model& m, const std::string& path, std::vector<std::string>& warnings, uint32_t& recomputed) {
  check_tangent_space(m, path);
  const NormalRepair normals = repair_normals(m, path);
  recomputed = uint32_t(normals.recomputed);
  if (normals.recomputed > 0) {
    std::vector<std::string> names;
    for (int mi : normals.meshes) names.push_back(m.meshes[size_t(mi)].name);
    warnings.push_back("NORMAL: " + std::to_string(normals.recomputed) + " of " + std::to_string(normals.total) +
                       " normals were zero, not of unit length or not finite: recomputed from the triangles "
                       "(area-weighted) in mesh " +
                       quoted_list(names) + "; the output carries the recomputed normals");
  }
}

void repair_bounds(Model& m, const std::string& path, std::vector<std::string>& warnings) {
  const std::vector<int> bounds = rewrite_bounds(m, path);
  if (!bounds.empty()) {
    std::string list;
    for (size_t k = 0; k < bounds.size() && k < 4; ++k)
      list += (k ? ", " : "") + indexed("accessors", size_t(bounds[k]));
    if (bounds.size() > 4) list += ", ...";
    warnings.push_back(std::to_string(bounds.size()) +
                       " accessors' min/max were missing or did not match their data (" + list +
                       "): rewritten from the data");
  }
}

FaceScene load_model_face(std::shared_ptr<FaceScene::Document> doc, const std::string& path,
                          const FaceLoadOptions& options, const std::vector<std::string>& decoded) {
  std::vector<std::string> repairs;
  uint32_t recomputed = 0;
  repair_normals_of(doc->model, path, repairs, recomputed);
  Model& model = doc->model;
  FaceScene face = face_of_model(std::move(doc), path, options);  // the face's own checks come first
  repair_bounds(model, path, repairs);
  face.normals_recomputed = recomputed;
  warn_decoded(face, decoded);
  face.warnings.insert(face.warnings.end(), repairs.begin(), repairs.end());
  return face;
}

}  // namespace

FaceScene load_face(const std::string& path, const FaceLoadOptions& options) {
  auto doc = std::make_shared<FaceScene::Document>();
  std::vector<std::string> decoded;
  std::vector<std::string> files{path};
  doc->model = parse_model(read_file(path), path, directory_of(path), true, &decoded, &files);
  FaceScene face = load_model_face(std::move(doc), path, options, decoded);
  face.files = std::move(files);
  return face;
}

FaceScene load_face_from_memory(const std::string& bytes, const std::string& name, const FaceLoadOptions& options) {
  auto doc = std::make_shared<FaceScene::Document>();
  std::vector<std::string> decoded;
  doc->model = parse_model(bytes, name, "", false, &decoded);
  return load_model_face(std::move(doc), name, options, decoded);
}

}  // namespace maskle
