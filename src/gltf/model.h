// Internal header of the glTF adapter (src/gltf/, not installed): the tinygltf model behind
// FaceScene::Document and the types and helpers the adapter's files share. Only the files in
// src/gltf/ include tinygltf. The files, by job: parse.cpp (bytes to a checked model),
// decompress.cpp (Draco and meshopt input to the plain glTF it stands for, through
// draco_decode.cpp and meshopt_decode.cpp), node.cpp (hierarchy and world matrices),
// accessor.cpp, geometry.cpp (mesh geometry in world space), skin.cpp (skins, load_skinned),
// read_face.cpp (load_face), existing_joints.cpp (replace_existing_joints), write.cpp (the
// Appender and serialisation), rig_merge.cpp (write_rigged_face) and maskle_format.cpp (load_maskle, write_maskle).
// Section numbers cite the glTF 2.0 specification (https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html).
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <list>
#include <string>
#include <utility>
#include <vector>

#include <tiny_gltf.h>

#include "maskle/uninitialised.h"

#include <glm/common.hpp>
#include <glm/gtc/type_precision.hpp>
#include <glm/mat4x4.hpp>
#include <nlohmann/json.hpp>

#include "maskle/gltf_io.h"
#include "maskle/mesh.h"

namespace maskle {

struct FaceScene::Document {
  tinygltf::Model model;
  int scene = -1;  // the scene the face was found in (-1: the file has no scenes)
};

// The adapter's internals: external linkage so that its files share them, used nowhere else.
namespace gltf {

using nlohmann::json;
using tinygltf::Model;

// ---- Small helpers ------------------------------------------------------------------------------

inline std::string indexed(const char* array, size_t i) { return std::string(array) + "[" + std::to_string(i) + "]"; }
inline std::string primitive_field(int mesh, int prim) {
  return indexed("meshes", size_t(mesh)) + "." + indexed("primitives", size_t(prim));
}

inline std::string directory_of(const std::string& path) {
  std::string::size_type slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

inline bool is_triangle_mode(int mode) {
  return mode == TINYGLTF_MODE_TRIANGLES || mode == TINYGLTF_MODE_TRIANGLE_STRIP || mode == TINYGLTF_MODE_TRIANGLE_FAN;
}

// tinygltf::Value <-> nlohmann::json, so that extras can be read and built with a real JSON API.
inline json to_json(const tinygltf::Value& v) {
  switch (v.Type()) {
    case tinygltf::INT_TYPE:
      return v.Get<int>();
    case tinygltf::REAL_TYPE:
      return v.Get<double>();
    case tinygltf::BOOL_TYPE:
      return v.Get<bool>();
    case tinygltf::STRING_TYPE:
      return v.Get<std::string>();
    case tinygltf::ARRAY_TYPE: {
      json a = json::array();
      for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(to_json(v.Get(int(i))));
      return a;
    }
    case tinygltf::OBJECT_TYPE: {
      json o = json::object();
      for (const std::string& k : v.Keys()) o[k] = to_json(v.Get(k));
      return o;
    }
    default:
      return nullptr;
  }
}

inline tinygltf::Value to_value(const json& j) {
  if (j.is_boolean()) return tinygltf::Value(j.get<bool>());
  if (j.is_number_integer()) return tinygltf::Value(j.get<int>());
  if (j.is_number()) return tinygltf::Value(j.get<double>());
  if (j.is_string()) return tinygltf::Value(j.get<std::string>());
  if (j.is_array()) {
    tinygltf::Value::Array a;
    for (const json& e : j) a.push_back(to_value(e));
    return tinygltf::Value(std::move(a));
  }
  if (j.is_object()) {
    tinygltf::Value::Object o;
    for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = to_value(it.value());
    return tinygltf::Value(std::move(o));
  }
  return tinygltf::Value();
}

inline uint32_t read_u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;  // GLB is little-endian (4.4); so are the platforms maskle builds on
}

inline std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out.empty() ? "none" : out;
}

// ---- parse.cpp: reading a model -----------------------------------------------------------------

// A .glb or .gltf held in `bytes` parsed, decoded and checked (see parse.cpp); read_model reads
// the file first. `files_read` (optional) receives the external files (buffers, images) read.
Model parse_model(const std::string& bytes, const std::string& path, const std::string& base_dir, bool allow_files,
                  std::vector<std::string>* decoded = nullptr, std::vector<std::string>* files_read = nullptr);
Model read_model(const std::string& path, std::vector<std::string>* files_read = nullptr);

// ---- decompress.cpp: compressed input (Draco, meshopt) ------------------------------------------

// Rewrites what tinygltf cannot load in a compressed file before parsing (`patched` stays empty
// when there is nothing to rewrite); returns the indices of the meshopt fallback placeholders.
std::vector<size_t> patch_for_tinygltf(const std::string& bytes, bool glb, std::string& patched);
// Decodes the compressed parts of a parsed model into plain glTF, before anything reads an
// accessor; returns the names of the extensions decoded (none: the model was not touched).
std::vector<std::string> decode_compressed(Model& m, const std::string& file, const std::vector<size_t>& placeholders);

// ---- node.cpp: node hierarchy and transforms (3.5.2, 3.5.3) -------------------------------------

std::vector<int> node_parents(const Model& m);
// Calls visit(n) for every node reachable from a node without a parent (`parent` as from
// node_parents), each node after its parent. Nodes on a cycle are never visited.
template <class Visit>
void visit_from_roots(const Model& m, const std::vector<int>& parent, Visit&& visit) {
  std::vector<int> stack;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (parent[i] == -1) stack.push_back(int(i));
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    visit(n);
    for (int c : m.nodes[size_t(n)].children) stack.push_back(c);
  }
}
// Local matrix of a node: `matrix` (column-major) or T * R * S.
glm::dmat4 local_matrix(const tinygltf::Node& n);
bool has_local_transform(const tinygltf::Node& n);
std::vector<glm::dmat4> world_matrices(const Model& m);
int active_scene(const Model& m);
std::vector<int> scene_order(const Model& m);

// ---- accessor.cpp: accessors (3.6.2) ------------------------------------------------------------

struct AccessorValues {
  size_t count = 0;
  int components = 0;
  // count * components; not zero-filled where a bufferView writes every value
  std::vector<double, UninitialisedAllocator<double>> values;
  double at(size_t i, int c) const { return values[i * size_t(components) + size_t(c)]; }
};

double decode_component(const unsigned char* p, int type, bool normalized);
bool valid_component_type(int t);
AccessorValues read_accessor(const Model& m, int index, std::initializer_list<int> types, const std::string& file);
// Sets every accessor's min/max that the file declares, and those POSITION requires (3.6.2.5,
// 3.7.2.1), to the values of its data (the raw values, sparse substitution applied). Returns the
// indices of the accessors whose declared bounds were missing or differed. Throws Error(input)
// for a non-finite value in such an accessor (the bounds could not be written).
std::vector<int> rewrite_bounds(Model& m, const std::string& file);

// ---- geometry.cpp: mesh geometry ----------------------------------------------------------------

std::vector<glm::uvec3> assemble_triangles(const std::vector<uint32_t>& idx, int mode, const std::string& file,
                                           const std::string& field);
int position_accessor(const tinygltf::Primitive& p);
// The triangles of a triangle primitive with `vertex_count` vertices (its indices, or 0..n-1),
// indices checked against the count.
std::vector<glm::uvec3> primitive_triangles(const Model& m, const tinygltf::Primitive& prim, size_t vertex_count,
                                            const std::string& file, const std::string& field);

// A NORMAL is usable when it is finite and its length is 1 within this tolerance (the
// glTF-Validator accepts 0.00674: what is kept passes it).
constexpr double normal_length_tolerance = 0.006;
bool usable_normal(double x, double y, double z);
size_t accessor_uses(const Model& m, int index);
struct NormalRepair {
  size_t recomputed = 0, total = 0;  // normals replaced, of the NORMAL values of the primitives repaired
  std::vector<int> meshes;           // meshes with a repaired primitive, in order
};
// Every NORMAL of every mesh primitive that is not usable is replaced by the area-weighted smooth
// normal of its vertex over its primitive's triangles (local space, vertex_normals); a primitive
// with such a normal gets a new FLOAT accessor (good values kept). Throws Error(input) when a bad
// normal cannot be recomputed (no triangles, or no triangle of non-zero area at the vertex).
NormalRepair repair_normals(Model& m, const std::string& file);
size_t mesh_vertex_count(const Model& m, int mesh);

// The concatenated triangle primitives of a mesh, in world space.
struct Geometry {
  TriMesh mesh;
  bool normals_from_file = false;
  std::vector<uint32_t> offsets;  // #primitives + 1 (non-triangle primitives add no vertex)
};

Geometry read_geometry(const Model& m, int mesh_index, const glm::dmat4& world, const std::string& file);

// ---- skin.cpp: skinned meshes (3.7.3) -----------------------------------------------------------

struct SkinnedNode {
  int node = -1;
  Geometry geometry;
  std::vector<float> weights;  // #V x #J, summed over all JOINTS_n/WEIGHTS_n sets
};

SkinnedNode read_skinned_node(const Model& m, int node, const std::vector<glm::dmat4>& world, const std::string& file);
void read_joints(const Model& m, int skin, std::vector<std::string>& names, std::vector<int>& parents);
std::vector<glm::dmat4> inverse_bind_matrices(const Model& m, int skin, const std::string& file);
void pose_skinned_face(const Model& m, int node, const std::vector<glm::dmat4>& world, Geometry& g,
                       const std::string& file);

// ---- read_face.cpp: the face ---------------------------------------------------------------------

// Reads world, skin, skin_joint_names, mesh, normals_from_file and primitive_vertex_offsets of
// face.node / face.mesh_index in `m`: world space, or the skinned rest pose when the node has a skin.
void read_face_geometry(const Model& m, FaceScene& face);

// ---- write.cpp: appending data, serialisation ---------------------------------------------------

// Bytes that belong at the end of buffer 0 but are not put there: write_model streams them after
// buffer 0's own bytes (or appends them first where it cannot). Each piece starts 4-byte aligned,
// where Appender would have put it.
struct BufferTail {
  struct Piece {
    size_t offset;  // in buffer 0
    const unsigned char* data;
    size_t size;
  };
  std::vector<Piece> pieces;
  std::list<std::vector<unsigned char>> kept;  // copies that pieces point into
  size_t end(size_t buffer_bytes) const {
    return pieces.empty() ? buffer_bytes : pieces.back().offset + pieces.back().size;
  }
};

// Appends bufferViews/accessors to buffer 0 (4-byte aligned, 3.6.2.4). With a tail, nothing more
// is put into buffer 0: the views' bytes go to the tail, copied, or `borrowed` (the caller keeps
// them unchanged until the model is written).
struct Appender {
  Model& m;
  BufferTail* tail = nullptr;

  int view(const void* data, size_t size, int target, size_t stride, bool borrowed = false) {
    if (m.buffers.empty()) m.buffers.emplace_back();
    std::vector<unsigned char>& buf = m.buffers[0].data;
    const unsigned char* p = static_cast<const unsigned char*>(data);
    tinygltf::BufferView bv;
    bv.buffer = 0;
    bv.byteLength = size;
    bv.byteStride = stride;
    bv.target = target;
    if (tail) {
      bv.byteOffset = (tail->end(buf.size()) + 3) / 4 * 4;
      if (!borrowed) p = tail->kept.emplace_back(p, p + size).data();
      tail->pieces.push_back({bv.byteOffset, p, size});
    } else {
      buf.resize((buf.size() + 3) / 4 * 4, 0);
      bv.byteOffset = buf.size();
      buf.insert(buf.end(), p, p + size);
    }
    m.bufferViews.push_back(bv);
    return int(m.bufferViews.size() - 1);
  }

  // Accessor over a new bufferView holding `count` elements from `elements`. Vertex attributes
  // (ARRAY_BUFFER) get an explicit byteStride.
  template <typename T>
  int accessor(const T* elements, size_t count, int component_type, int type, int target, std::vector<double> min = {},
               std::vector<double> max = {}, bool borrowed = false) {
    tinygltf::Accessor a;
    a.bufferView =
        view(elements, count * sizeof(T), target, target == TINYGLTF_TARGET_ARRAY_BUFFER ? sizeof(T) : 0, borrowed);
    a.componentType = component_type;
    a.count = count;
    a.type = type;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    m.accessors.push_back(a);
    return int(m.accessors.size() - 1);
  }
  template <typename T>
  int accessor(const std::vector<T>& elements, int component_type, int type, int target, std::vector<double> min = {},
               std::vector<double> max = {}) {
    return accessor(elements.data(), elements.size(), component_type, type, target, std::move(min), std::move(max));
  }

  int positions(const std::vector<glm::vec3>& p) {
    glm::vec3 lo(0.0f), hi(0.0f);
    if (!p.empty()) lo = hi = p[0];
    for (const glm::vec3& q : p) lo = glm::min(lo, q), hi = glm::max(hi, q);
    return accessor(p, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER,
                    {lo.x, lo.y, lo.z}, {hi.x, hi.y, hi.z});
  }

  int vec3s(const std::vector<glm::vec3>& v) {
    return accessor(v, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  }

  int indices(const std::vector<glm::uvec3>& tris, size_t vertex_count) {
    if (vertex_count <= 65535) {  // 65535 is the primitive restart value, not a valid index
      std::vector<uint16_t> idx;
      for (const glm::uvec3& t : tris) idx.insert(idx.end(), {uint16_t(t.x), uint16_t(t.y), uint16_t(t.z)});
      return accessor(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                      TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    }
    std::vector<uint32_t> idx;
    for (const glm::uvec3& t : tris) idx.insert(idx.end(), {t.x, t.y, t.z});
    return accessor(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                    TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }

  // JOINTS_n (UNSIGNED_BYTE up to 256 joints, else UNSIGNED_SHORT; never normalized) and WEIGHTS_n (FLOAT).
  // `count` vertices from `joints` and `weights` (borrowed: see above).
  std::pair<int, int> influences(const glm::u16vec4* joints, const glm::vec4* weights, size_t count, size_t joint_count,
                                 bool borrowed = false) {
    int j;
    if (joint_count <= 256) {
      std::vector<glm::u8vec4> small(joints, joints + count);
      j = accessor(small, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      j = accessor(joints, count, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4,
                   TINYGLTF_TARGET_ARRAY_BUFFER, {}, {}, borrowed);
    }
    int w = accessor(weights, count, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER,
                     {}, {}, borrowed);
    return {j, w};
  }
  std::pair<int, int> influences(const std::vector<glm::u16vec4>& joints, const std::vector<glm::vec4>& weights,
                                 size_t joint_count) {
    return influences(joints.data(), weights.data(), joints.size(), joint_count);
  }
};

// Serialises `model` with `tail` at the end of its buffer 0 (see write.cpp).
void write_model(Model model, const std::string& path, const BufferTail& tail = {});

// A copy of `m` whose buffer 0 has room for `room` more bytes: appending that much to it does
// not move the bytes it holds.
Model copy_with_room(const Model& m, size_t room);

// ---- rig_merge.cpp: adding the rig ----------------------------------------------------------------

int add_skeleton(Model& m, int scene, const std::vector<std::string>& names, const std::vector<int>& parents,
                 const std::vector<glm::vec3>& positions, const glm::dmat4& mesh_world);

}  // namespace gltf
}  // namespace maskle
