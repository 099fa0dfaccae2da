// Mesh geometry: the triangle primitives of a mesh (lists, strips and fans) read through their
// accessors and concatenated in primitive order into one TriMesh in world space, with the file's
// normals where every one of them is usable and computed smooth normals otherwise; and the repair
// of a file's unusable normals (zero, not of unit length, not finite) before anything reads them.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/mat3x3.hpp>

#include "maskle/error.h"
#include "model.h"

namespace maskle {
namespace gltf {

// Triangle list of a primitive (3.7.2.1 topology types); strips and fans are converted, their
// degenerate (stitching) triangles dropped.
std::vector<glm::uvec3> assemble_triangles(const std::vector<uint32_t>& idx, int mode, const std::string& file,
                                           const std::string& field) {
  std::vector<glm::uvec3> tris;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (idx.size() % 3 != 0)
      throw input_error(file, field, "TRIANGLES with an index count that is not a multiple of 3");
    tris.reserve(idx.size() / 3);
    for (size_t i = 0; i + 2 < idx.size(); i += 3) tris.push_back({idx[i], idx[i + 1], idx[i + 2]});
    return tris;
  }
  for (size_t i = 0; i + 2 < idx.size(); ++i) {
    glm::uvec3 t = mode == TINYGLTF_MODE_TRIANGLE_STRIP ? (i % 2 == 0 ? glm::uvec3(idx[i], idx[i + 1], idx[i + 2])
                                                                      : glm::uvec3(idx[i + 1], idx[i], idx[i + 2]))
                                                        : glm::uvec3(idx[i + 1], idx[i + 2], idx[0]);
    if (t.x != t.y && t.y != t.z && t.x != t.z) tris.push_back(t);
  }
  return tris;
}

int position_accessor(const tinygltf::Primitive& p) {
  auto it = p.attributes.find("POSITION");
  return it == p.attributes.end() ? -1 : it->second;
}

std::vector<glm::uvec3> primitive_triangles(const Model& m, const tinygltf::Primitive& prim, size_t vertex_count,
                                            const std::string& file, const std::string& field) {
  std::vector<uint32_t> idx;
  if (prim.indices >= 0) {
    const AccessorValues iv = read_accessor(m, prim.indices, {TINYGLTF_TYPE_SCALAR}, file);
    const int ct = m.accessors[size_t(prim.indices)].componentType;
    if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      throw input_error(file, indexed("accessors", size_t(prim.indices)), "indices must be unsigned integers");
    idx.reserve(iv.count);
    for (double d : iv.values) {
      if (d >= double(vertex_count))
        throw input_error(file, indexed("accessors", size_t(prim.indices)),
                          "index " + std::to_string(uint64_t(d)) + " out of range (" + field + " has " +
                              std::to_string(vertex_count) + " vertices)");
      idx.push_back(uint32_t(d));
    }
  } else {
    for (size_t v = 0; v < vertex_count; ++v) idx.push_back(uint32_t(v));
  }
  return assemble_triangles(idx, prim.mode, file, field);
}

// How many references the model has to accessor `index` (attributes, morph targets, indices,
// skins, animation samplers).
size_t accessor_uses(const Model& m, int index) {
  size_t n = 0;
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives) {
      n += size_t(p.indices == index);
      for (const auto& kv : p.attributes) n += size_t(kv.second == index);
      for (const auto& t : p.targets)
        for (const auto& kv : t) n += size_t(kv.second == index);
    }
  for (const tinygltf::Skin& s : m.skins) n += size_t(s.inverseBindMatrices == index);
  for (const tinygltf::Animation& a : m.animations)
    for (const tinygltf::AnimationSampler& s : a.samplers) n += size_t(s.input == index) + size_t(s.output == index);
  return n;
}

bool usable_normal(double x, double y, double z) {
  const double length = std::sqrt(x * x + y * y + z * z);
  return std::isfinite(length) && std::abs(length - 1.0) <= normal_length_tolerance;
}

NormalRepair repair_normals(Model& m, const std::string& file) {
  NormalRepair r;
  for (size_t mi = 0; mi < m.meshes.size(); ++mi) {
    for (size_t pi = 0; pi < m.meshes[mi].primitives.size(); ++pi) {
      const tinygltf::Primitive& prim = m.meshes[mi].primitives[pi];
      const auto nit = prim.attributes.find("NORMAL");
      if (nit == prim.attributes.end()) continue;
      const std::string pfield = primitive_field(int(mi), int(pi));
      const AccessorValues nor = read_accessor(m, nit->second, {TINYGLTF_TYPE_VEC3}, file);
      std::vector<size_t> bad;
      for (size_t v = 0; v < nor.count; ++v)
        if (!usable_normal(nor.at(v, 0), nor.at(v, 1), nor.at(v, 2))) bad.push_back(v);
      if (bad.empty()) continue;
      const std::string nfield = pfield + ".attributes.NORMAL";
      const int pos_index = position_accessor(prim);
      if (!is_triangle_mode(prim.mode) || pos_index < 0)
        throw input_error(file, nfield,
                          "normal " + std::to_string(bad[0]) +
                              " is zero, not of unit length or not finite, and a primitive without triangles gives "
                              "none to recompute it from");
      const AccessorValues pos = read_accessor(m, pos_index, {TINYGLTF_TYPE_VEC3}, file);
      if (nor.count != pos.count) throw input_error(file, nfield, "NORMAL count differs from POSITION count");
      std::vector<glm::vec3> p(pos.count), n(nor.count);
      for (size_t v = 0; v < pos.count; ++v) p[v] = glm::vec3(pos.at(v, 0), pos.at(v, 1), pos.at(v, 2));
      for (size_t v = 0; v < nor.count; ++v) n[v] = glm::vec3(nor.at(v, 0), nor.at(v, 1), nor.at(v, 2));
      const std::vector<glm::vec3> computed = vertex_normals(p, primitive_triangles(m, prim, pos.count, file, pfield));
      for (size_t v : bad) {
        if (!(glm::length(computed[v]) > 0.5f))
          throw input_error(file, nfield,
                            "normal " + std::to_string(v) +
                                " is zero, not of unit length or not finite, and no triangle of non-zero area gives "
                                "that vertex a direction to recompute it from");
        n[v] = computed[v];
      }
      // A new FLOAT accessor (the old one may be quantised or sparse); it takes the old one's
      // place when nothing else uses that, so that no unused accessor keeps the broken values.
      const int old_index = nit->second, fresh = Appender{m}.vec3s(n);
      if (accessor_uses(m, old_index) == 1) {
        tinygltf::Accessor a = m.accessors[size_t(fresh)];
        a.name = m.accessors[size_t(old_index)].name;
        m.accessors[size_t(old_index)] = a;
        m.accessors.pop_back();
      } else {
        m.meshes[mi].primitives[pi].attributes["NORMAL"] = fresh;
      }
      r.recomputed += bad.size();
      r.total += nor.count;
      if (std::find(r.meshes.begin(), r.meshes.end(), int(mi)) == r.meshes.end()) r.meshes.push_back(int(mi));
    }
  }
  return r;
}

namespace {

// Number of vertices the face mesh gets from a primitive (0 for points, lines, no POSITION).
size_t triangle_vertex_count(const Model& m, const tinygltf::Primitive& p) {
  int pos = position_accessor(p);
  if (!is_triangle_mode(p.mode) || pos < 0 || size_t(pos) >= m.accessors.size()) return 0;
  return m.accessors[size_t(pos)].count;
}

}  // namespace

size_t mesh_vertex_count(const Model& m, int mesh) {
  size_t n = 0;
  for (const tinygltf::Primitive& p : m.meshes[size_t(mesh)].primitives) n += triangle_vertex_count(m, p);
  return n;
}

namespace {
// Room for `more` elements, growing geometrically: a mesh of many primitives stays linear.
template <class V>
void grow(V& v, size_t more) {
  const size_t need = v.size() + more;
  if (need > v.capacity()) v.reserve(std::max(need, 2 * v.capacity()));
}
}  // namespace

Geometry read_geometry(const Model& m, int mesh_index, const glm::dmat4& world, const std::string& file) {
  const tinygltf::Mesh& mesh = m.meshes[size_t(mesh_index)];
  const glm::dmat3 normal_matrix = glm::inverseTranspose(glm::dmat3(world));
  Geometry g;
  g.offsets.push_back(0);
  bool all_normals = true;
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const tinygltf::Primitive& prim = mesh.primitives[pi];
    const std::string pfield = primitive_field(mesh_index, int(pi));
    if (!is_triangle_mode(prim.mode) || position_accessor(prim) < 0) {
      g.offsets.push_back(g.offsets.back());
      continue;
    }
    const int pos_index = position_accessor(prim);
    const AccessorValues pos = read_accessor(m, pos_index, {TINYGLTF_TYPE_VEC3}, file);
    const uint32_t base = uint32_t(g.mesh.positions.size());
    grow(g.mesh.positions, pos.count);
    for (size_t v = 0; v < pos.count; ++v) {
      glm::dvec3 p(pos.at(v, 0), pos.at(v, 1), pos.at(v, 2));
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw input_error(file, indexed("accessors", size_t(pos_index)),
                          "non-finite POSITION at vertex " + std::to_string(v) + " (" + pfield + ")");
      g.mesh.positions.push_back(glm::vec3(glm::dvec3(world * glm::dvec4(p, 1.0))));
    }
    // NORMAL: used when present, finite and non-zero everywhere (else recomputed below).
    auto nit = prim.attributes.find("NORMAL");
    if (all_normals && nit != prim.attributes.end()) {
      const AccessorValues nor = read_accessor(m, nit->second, {TINYGLTF_TYPE_VEC3}, file);
      if (nor.count != pos.count)
        throw input_error(file, indexed("accessors", size_t(nit->second)), "NORMAL count differs from POSITION count");
      grow(g.mesh.normals, nor.count);
      for (size_t v = 0; v < nor.count && all_normals; ++v) {
        glm::dvec3 n = normal_matrix * glm::dvec3(nor.at(v, 0), nor.at(v, 1), nor.at(v, 2));
        double len = glm::length(n);
        all_normals = std::isfinite(len) && len > 1e-12;
        if (all_normals) g.mesh.normals.push_back(glm::vec3(n / len));
      }
    } else {
      all_normals = false;
    }
    const std::vector<glm::uvec3> tris = primitive_triangles(m, prim, pos.count, file, pfield);
    grow(g.mesh.triangles, tris.size());
    for (const glm::uvec3& t : tris) g.mesh.triangles.push_back(t + glm::uvec3(base));
    g.offsets.push_back(uint32_t(g.mesh.positions.size()));
  }
  g.normals_from_file = all_normals && !g.mesh.positions.empty();
  if (!g.normals_from_file) g.mesh.normals = vertex_normals(g.mesh.positions, g.mesh.triangles);
  return g;
}

}  // namespace gltf
}  // namespace maskle
