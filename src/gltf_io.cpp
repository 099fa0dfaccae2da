// glTF adapter: the only file of maskle that sees tinygltf. Section numbers cite the glTF 2.0
// specification (https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html).
//
// Reading: tinygltf parses the JSON/GLB and loads the buffers; images are NOT decoded (a custom
// image loader keeps the encoded bytes), every accessor we read is bounds-checked here, and
// geometry is returned in world space. Draco- and meshopt-compressed input is decoded right after
// parsing (through src/draco_decode.cpp and src/meshopt_decode.cpp) into the plain glTF it stands
// for, so everything else here, and the output, sees uncompressed data.
//
// Writing: the loaded model is copied, all buffers are merged into buffer 0 (one BIN chunk for
// .glb, one <stem>.bin for .gltf), images that came from a URI are embedded into bufferViews of
// that buffer (so the output is self-contained wherever it is written, .glb or .gltf), the rig is
// appended, and the bytes are produced in memory and written with write_file_atomic.
#include "maskle/gltf_io.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include <tiny_gltf.h>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>
#include <nlohmann/json.hpp>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/markers.h"
#include "draco_decode.h"
#include "meshopt_decode.h"

namespace maskle {

struct FaceScene::Document {
  tinygltf::Model model;
  int scene = -1;  // the scene the face was found in (-1: the file has no scenes)
};

namespace {

using tinygltf::Model;
using nlohmann::json;

// ================================================================================================
// Small helpers
// ================================================================================================

std::string indexed(const char* array, size_t i) { return std::string(array) + "[" + std::to_string(i) + "]"; }
std::string primitive_field(int mesh, int prim) {
  return indexed("meshes", size_t(mesh)) + "." + indexed("primitives", size_t(prim));
}

std::string directory_of(const std::string& path) {
  std::string::size_type slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

std::string lower_extension(const std::string& path) {
  std::string::size_type slash = path.find_last_of('/');
  std::string::size_type dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

std::string first_line(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  return line.empty() ? "cannot parse" : line;
}

bool is_triangle_mode(int mode) {
  return mode == TINYGLTF_MODE_TRIANGLES || mode == TINYGLTF_MODE_TRIANGLE_STRIP || mode == TINYGLTF_MODE_TRIANGLE_FAN;
}

// tinygltf::Value <-> nlohmann::json, so that extras can be read and built with a real JSON API.
json to_json(const tinygltf::Value& v) {
  switch (v.Type()) {
    case tinygltf::INT_TYPE: return v.Get<int>();
    case tinygltf::REAL_TYPE: return v.Get<double>();
    case tinygltf::BOOL_TYPE: return v.Get<bool>();
    case tinygltf::STRING_TYPE: return v.Get<std::string>();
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
    default: return nullptr;
  }
}

tinygltf::Value to_value(const json& j) {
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

// ================================================================================================
// Reading a model
// ================================================================================================

// Image loader: keeps the encoded bytes of URI images (external file or data URI) in image.image
// and leaves bufferView images in their bufferView; nothing is decoded, so images are written back
// byte-identical.
bool keep_encoded_image(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                        const unsigned char* bytes, int size, void*) {
  if (image->bufferView < 0) image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

// Image writer: never re-encodes; an image still carrying a URI keeps it.
bool keep_image_uri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;
}

// Structural checks tinygltf leaves to the application: references in range, buffer views inside
// their buffers (3.6.1), and a node hierarchy that is a forest (3.5.2).
void check_structure(const Model& m, const std::string& file) {
  for (size_t i = 0; i < m.bufferViews.size(); ++i) {
    const tinygltf::BufferView& bv = m.bufferViews[i];
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size())
      throw input_error(file, indexed("bufferViews", i), "buffer " + std::to_string(bv.buffer) + " does not exist");
    const size_t buffer_size = m.buffers[size_t(bv.buffer)].data.size();
    if (bv.byteOffset > buffer_size || bv.byteLength > buffer_size - bv.byteOffset)
      throw input_error(file, indexed("bufferViews", i), "extends past the end of buffer " + std::to_string(bv.buffer));
  }
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& n = m.nodes[i];
    if (n.mesh >= int(m.meshes.size()))
      throw input_error(file, indexed("nodes", i) + ".mesh", "mesh " + std::to_string(n.mesh) + " does not exist");
    if (n.skin >= int(m.skins.size()))
      throw input_error(file, indexed("nodes", i) + ".skin", "skin " + std::to_string(n.skin) + " does not exist");
    for (int c : n.children) {
      if (c < 0 || size_t(c) >= m.nodes.size())
        throw input_error(file, indexed("nodes", i) + ".children", "node " + std::to_string(c) + " does not exist");
      if (parent[size_t(c)] != -1 || size_t(c) == i)
        throw input_error(file, indexed("nodes", size_t(c)), "has more than one parent");
      parent[size_t(c)] = int(i);
    }
  }
  // Every node must be reachable from a parentless node, otherwise it sits on a cycle.
  std::vector<bool> reached(m.nodes.size(), false);
  std::vector<int> stack;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (parent[i] == -1) stack.push_back(int(i));
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    reached[size_t(n)] = true;
    for (int c : m.nodes[size_t(n)].children) stack.push_back(c);
  }
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (!reached[i]) throw input_error(file, indexed("nodes", i), "is part of a cycle in the node hierarchy");
  for (size_t s = 0; s < m.scenes.size(); ++s)
    for (int n : m.scenes[s].nodes)
      if (n < 0 || size_t(n) >= m.nodes.size())
        throw input_error(file, indexed("scenes", s) + ".nodes", "node " + std::to_string(n) + " does not exist");
  for (size_t s = 0; s < m.skins.size(); ++s) {
    if (m.skins[s].joints.empty()) throw input_error(file, indexed("skins", s) + ".joints", "is empty");
    for (int j : m.skins[s].joints)
      if (j < 0 || size_t(j) >= m.nodes.size())
        throw input_error(file, indexed("skins", s) + ".joints", "node " + std::to_string(j) + " does not exist");
  }
}

// Deepest nesting of arrays and objects in a JSON text (strings skipped). tinygltf converts
// JSON values recursively, so a deeply nested `extras` would overflow the stack: refused first.
size_t json_depth(const char* p, size_t n) {
  size_t depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < n; ++i) {
    const char c = p[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}
constexpr size_t kMaxJsonDepth = 256;

uint32_t read_u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;  // GLB is little-endian (4.4); so are the platforms maskle builds on
}

// GLB container checks (chapter 4) with messages that say what is wrong: header, declared length
// against the file size, chunk lengths, the JSON chunk first. Returns the JSON chunk's extent.
std::pair<size_t, size_t> check_glb(const std::string& b, const std::string& file) {
  if (b.size() < 20) throw input_error(file, "glb", "truncated: " + std::to_string(b.size()) + " bytes, shorter than a GLB header and one chunk");
  const uint32_t version = read_u32(b, 4), length = read_u32(b, 8);
  if (version != 2) throw input_error(file, "glb.version", "is " + std::to_string(version) + ", expected 2");
  if (length > b.size())
    throw input_error(file, "glb.length", "truncated: the header declares " + std::to_string(length) + " bytes, the file has " +
                                              std::to_string(b.size()));
  const uint32_t json_length = read_u32(b, 12);
  if (read_u32(b, 16) != 0x4E4F534Au) throw input_error(file, "glb.chunks[0]", "the first chunk is not JSON");
  if (uint64_t(json_length) + 20 > length)
    throw input_error(file, "glb.chunks[0].chunkLength", "the JSON chunk extends past the end of the file");
  size_t at = 20 + size_t(json_length);
  at = (at + 3) / 4 * 4;
  if (at + 8 <= length) {
    const uint32_t bin_length = read_u32(b, at);
    if (uint64_t(bin_length) + at + 8 > length)
      throw input_error(file, "glb.chunks[1].chunkLength", "the BIN chunk extends past the end of the file (truncated?)");
  }
  return {20, size_t(json_length)};
}

// Compressed input (Draco, meshopt): see "Compressed input" below.
std::vector<size_t> patch_for_tinygltf(const std::string& bytes, bool glb, std::string& patched);
std::vector<std::string> decode_compressed(Model& m, const std::string& file, const std::vector<size_t>& placeholders);

// Parses a .glb (chapter 4, recognised by its magic) or a .gltf (JSON) text held in `bytes`.
// External buffers and images are resolved relative to `base_dir`; with `allow_files` false
// (loading from memory) a URI that is not a data URI is an error.
// `decoded` (optional) receives the names of the compression extensions decoded.
Model parse_model(const std::string& bytes, const std::string& path, const std::string& base_dir, bool allow_files,
                  std::vector<std::string>* decoded = nullptr) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keep_encoded_image, nullptr);
  if (!allow_files) {
    tinygltf::FsCallbacks fs{};
    fs.FileExists = [](const std::string&, void*) { return false; };
    fs.ExpandFilePath = [](const std::string& p, void*) { return p; };
    fs.ReadWholeFile = [](std::vector<unsigned char>*, std::string* err, const std::string& p, void*) {
      if (err) *err += "external file '" + p + "' cannot be read when loading from memory\n";
      return false;
    };
    fs.WriteWholeFile = [](std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; };
    loader.SetFsCallbacks(fs);
  }
  Model model;
  std::string err, warn, patched;
  std::vector<size_t> placeholders;
  bool ok = false;
  try {
    if (bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0) {
      const std::pair<size_t, size_t> json = check_glb(bytes, path);
      if (json_depth(bytes.data() + json.first, json.second) > kMaxJsonDepth)
        throw input_error(path, "", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      if (bytes.size() > std::numeric_limits<unsigned>::max()) throw input_error(path, "", "larger than 4 GiB");
      placeholders = patch_for_tinygltf(bytes, true, patched);
      const std::string& in = patched.empty() ? bytes : patched;
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(in.data()),
                                       unsigned(in.size()), base_dir);
    } else {
      std::string::size_type first = bytes.find_first_not_of(" \t\r\n");
      if (first == std::string::npos || bytes[first] != '{')
        throw input_error(path, "", "not a glTF file (neither GLB nor glTF JSON)");
      if (json_depth(bytes.data(), bytes.size()) > kMaxJsonDepth)
        throw input_error(path, "", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      if (bytes.size() > std::numeric_limits<unsigned>::max()) throw input_error(path, "", "larger than 4 GiB");
      placeholders = patch_for_tinygltf(bytes, false, patched);
      const std::string& in = patched.empty() ? bytes : patched;
      ok = loader.LoadASCIIFromString(&model, &err, &warn, in.data(), unsigned(in.size()), base_dir);
    }
  } catch (const nlohmann::json::exception& e) {  // defensive: tinygltf catches its parser's own
    throw input_error(path, "", std::string("invalid glTF JSON: ") + e.what());
  }
  if (!ok) throw input_error(path, "", "invalid glTF: " + first_line(err));
  std::vector<std::string> names = decode_compressed(model, path, placeholders);  // before anything reads an accessor
  if (decoded) *decoded = std::move(names);
  check_structure(model, path);
  return model;
}

Model read_model(const std::string& path) { return parse_model(read_file(path), path, directory_of(path), true); }

// ================================================================================================
// Node hierarchy and transforms (3.5.2, 3.5.3)
// ================================================================================================

std::vector<int> node_parents(const Model& m) {
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i)
    for (int c : m.nodes[i].children) parent[size_t(c)] = int(i);
  return parent;
}

// Local matrix of a node: `matrix` (column-major) or T * R * S.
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
  if (n.scale.size() == 3) s = glm::dmat4(glm::dmat3(glm::dvec3(n.scale[0], 0, 0), glm::dvec3(0, n.scale[1], 0),
                                                      glm::dvec3(0, 0, n.scale[2])));
  return t * r * s;
}

bool has_local_transform(const tinygltf::Node& n) { return local_matrix(n) != glm::dmat4(1.0); }

// World matrix of every node (the hierarchy was checked to be a forest).
std::vector<glm::dmat4> world_matrices(const Model& m) {
  std::vector<glm::dmat4> world(m.nodes.size(), glm::dmat4(1.0));
  std::vector<int> parent = node_parents(m);
  std::vector<int> stack;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (parent[i] == -1) stack.push_back(int(i));
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    const glm::dmat4 p = parent[size_t(n)] == -1 ? glm::dmat4(1.0) : world[size_t(parent[size_t(n)])];
    world[size_t(n)] = p * local_matrix(m.nodes[size_t(n)]);
    for (int c : m.nodes[size_t(n)].children) stack.push_back(c);
  }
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

// ================================================================================================
// Accessors (3.6.2)
// ================================================================================================

struct AccessorValues {
  size_t count = 0;
  int components = 0;
  std::vector<double> values;  // count * components
  double at(size_t i, int c) const { return values[i * size_t(components) + size_t(c)]; }
};

// One component, normalized integers decoded as in 3.11 (signed: max(c / MAX, -1)).
double decode_component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t v; std::memcpy(&v, p, 1); return normalized ? std::max(v / 127.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { uint8_t v; std::memcpy(&v, p, 1); return normalized ? v / 255.0 : v; }
    case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0 : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    default: { float v; std::memcpy(&v, p, 4); return v; }  // FLOAT
  }
}

bool valid_component_type(int t) {
  return t == TINYGLTF_COMPONENT_TYPE_BYTE || t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
         t == TINYGLTF_COMPONENT_TYPE_SHORT || t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
         t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT || t == TINYGLTF_COMPONENT_TYPE_FLOAT;
}

// Pointer to `size` bytes at `offset` inside bufferView `view`, or an error naming the accessor.
const unsigned char* view_bytes(const Model& m, int view, size_t offset, size_t size, const std::string& file,
                                const std::string& field) {
  if (view < 0 || size_t(view) >= m.bufferViews.size())
    throw input_error(file, field, "bufferView " + std::to_string(view) + " does not exist");
  const tinygltf::BufferView& bv = m.bufferViews[size_t(view)];
  if (offset > bv.byteLength || size > bv.byteLength - offset)
    throw input_error(file, field, "reads past the end of bufferView " + std::to_string(view));
  return m.buffers[size_t(bv.buffer)].data.data() + bv.byteOffset + offset;
}

// Reads accessor `index` (any component type, byteStride, no bufferView = zeros, sparse
// substitution 3.6.2.3). `types` lists the accepted element types.
AccessorValues read_accessor(const Model& m, int index, std::initializer_list<int> types, const std::string& file) {
  const std::string field = indexed("accessors", size_t(std::max(index, 0)));
  if (index < 0 || size_t(index) >= m.accessors.size())
    throw input_error(file, "accessors", "accessor " + std::to_string(index) + " does not exist");
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  if (std::find(types.begin(), types.end(), a.type) == types.end())
    throw input_error(file, field, "unexpected type " + std::to_string(a.type));
  if (!valid_component_type(a.componentType))
    throw input_error(file, field, "componentType " + std::to_string(a.componentType) + " is not allowed");
  AccessorValues out;
  out.count = a.count;
  out.components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  const size_t csize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
  const size_t esize = csize * size_t(out.components);
  // Bound the count before allocating: a bufferView cannot hold more elements than bytes (the
  // exact extent is checked below); an accessor without one (zeros, 3.6.2.3) is capped at 2^25
  // values, far above any face.
  if (a.bufferView >= 0 && size_t(a.bufferView) < m.bufferViews.size() &&
      out.count > m.bufferViews[size_t(a.bufferView)].byteLength)
    throw input_error(file, field, "count " + std::to_string(out.count) + " does not fit in bufferView " + std::to_string(a.bufferView));
  if (a.bufferView < 0 && out.count > (size_t(1) << 25) / size_t(out.components))
    throw input_error(file, field, "count " + std::to_string(out.count) + " is too large for an accessor without a bufferView");
  if (a.sparse.isSparse && size_t(std::max(a.sparse.count, 0)) > out.count)
    throw input_error(file, field + ".sparse.count", "is larger than the accessor's count");
  out.values.assign(out.count * size_t(out.components), 0.0);
  auto decode_element = [&](const unsigned char* p, size_t i) {
    for (int c = 0; c < out.components; ++c)
      out.values[i * size_t(out.components) + size_t(c)] = decode_component(p + size_t(c) * csize, a.componentType, a.normalized);
  };
  if (a.bufferView >= 0 && out.count > 0) {
    if (size_t(a.bufferView) >= m.bufferViews.size())
      throw input_error(file, field, "bufferView " + std::to_string(a.bufferView) + " does not exist");
    const size_t stride_field = m.bufferViews[size_t(a.bufferView)].byteStride;
    if (stride_field != 0 && stride_field < esize)
      throw input_error(file, field, "byteStride of bufferView " + std::to_string(a.bufferView) + " is smaller than an element");
    const size_t stride = stride_field != 0 ? stride_field : esize;
    const unsigned char* base = view_bytes(m, a.bufferView, a.byteOffset, stride * (out.count - 1) + esize, file, field);
    for (size_t i = 0; i < out.count; ++i) decode_element(base + i * stride, i);
  }
  if (a.sparse.isSparse && a.sparse.count > 0) {
    const size_t n = size_t(a.sparse.count);
    const int itype = a.sparse.indices.componentType;
    if (itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      throw input_error(file, field + ".sparse.indices", "componentType " + std::to_string(itype) + " is not allowed");
    const size_t isize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(itype)));
    const unsigned char* ip = view_bytes(m, a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), n * isize,
                                         file, field + ".sparse.indices");
    const unsigned char* vp = view_bytes(m, a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), n * esize,
                                         file, field + ".sparse.values");
    for (size_t k = 0; k < n; ++k) {
      const double target = decode_component(ip + k * isize, itype, false);
      if (target >= double(out.count))
        throw input_error(file, field + ".sparse.indices", "index " + std::to_string(size_t(target)) + " out of range");
      decode_element(vp + k * esize, size_t(target));
    }
  }
  return out;
}

// ================================================================================================
// Compressed input: KHR_draco_mesh_compression (primitives), EXT_meshopt_compression and
// KHR_meshopt_compression (bufferViews)
// ================================================================================================
// Decoded right after parsing, before anything reads an accessor: the model becomes the plain
// glTF it stands for. Every bufferView's bytes (decoded for meshopt) are repacked into one buffer,
// each Draco primitive gets plain accessor data in the types its accessors declare, the compressed
// bufferViews are dropped (references renumbered) and the extensions removed, so the rest of the
// adapter, and the output, never see compression. Files without these extensions are not touched.

constexpr const char* kDraco = "KHR_draco_mesh_compression";
constexpr const char* kMeshopt[] = {"EXT_meshopt_compression", "KHR_meshopt_compression"};

const char* meshopt_extension(const tinygltf::ExtensionMap& ext) {
  for (const char* name : kMeshopt)
    if (ext.count(name)) return name;
  return nullptr;
}

// Two things of compressed files tinygltf 2.7 cannot load, rewritten in the JSON before parsing
// (only when the file names one of the extensions; `patched` receives the rewritten file, and
// stays empty when there was nothing to rewrite):
//  - a meshopt fallback placeholder, a buffer with neither a uri nor the GLB BIN chunk
//    ({"byteLength": N}, 'Fallback buffers' of the extension): in a .gltf tinygltf fails, in a GLB
//    it copies (part of) the BIN chunk into it or fails when N is larger. Such buffers become a
//    one-byte data URI; their indices are returned (only the decoder may use them, and it writes
//    elsewhere).
//  - the indices accessor of a Draco primitive has no bufferView (3.7.2.1 allows that; tinygltf
//    refuses it): it gets the primitive's Draco bufferView until the decoder replaces it.
std::vector<size_t> patch_for_tinygltf(const std::string& bytes, bool glb, std::string& patched) {
  if (bytes.find("meshopt_compression") == std::string::npos && bytes.find(kDraco) == std::string::npos) return {};
  size_t json_at = 0, json_size = bytes.size();
  bool bin_chunk = false;
  if (glb) {  // the container was checked by check_glb
    json_at = 20;
    json_size = read_u32(bytes, 12);
    const size_t at = (20 + json_size + 3) / 4 * 4;
    bin_chunk = at + 8 <= read_u32(bytes, 8) && read_u32(bytes, at + 4) == 0x004E4942u;
  }
  json doc = json::parse(bytes.begin() + std::ptrdiff_t(json_at), bytes.begin() + std::ptrdiff_t(json_at + json_size), nullptr,
                         false);
  if (doc.is_discarded() || !doc.is_object()) return {};
  bool changed = false;
  if (doc.contains("meshes") && doc["meshes"].is_array() && doc.contains("accessors") && doc["accessors"].is_array())
    for (const json& mesh : doc["meshes"]) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (const json& p : mesh["primitives"]) {
        if (!p.is_object() || !p.contains("indices") || !p["indices"].is_number_unsigned()) continue;
        const json* draco = p.contains("extensions") && p["extensions"].is_object() && p["extensions"].contains(kDraco)
                                ? &p["extensions"][kDraco] : nullptr;
        if (!draco || !draco->is_object() || !draco->contains("bufferView") || !(*draco)["bufferView"].is_number_unsigned()) continue;
        const size_t index = p["indices"].get<size_t>();
        if (index >= doc["accessors"].size() || !doc["accessors"][index].is_object() || doc["accessors"][index].contains("bufferView"))
          continue;
        doc["accessors"][index]["bufferView"] = (*draco)["bufferView"];
        changed = true;
      }
    }
  bool uses_meshopt = false;
  if (doc.contains("extensionsUsed") && doc["extensionsUsed"].is_array())
    for (const json& e : doc["extensionsUsed"])
      uses_meshopt = uses_meshopt || e == kMeshopt[0] || e == kMeshopt[1];
  std::vector<size_t> placeholders;
  if (uses_meshopt && doc.contains("buffers") && doc["buffers"].is_array()) {
    for (size_t i = 0; i < doc["buffers"].size(); ++i) {
      json& b = doc["buffers"][i];
      if (!b.is_object() || b.contains("uri") || (glb && i == 0 && bin_chunk)) continue;
      b["uri"] = "data:application/octet-stream;base64,AA==";
      b["byteLength"] = 1;
      placeholders.push_back(i);
      changed = true;
    }
  }
  if (!changed) return {};
  std::string text = doc.dump();
  if (!glb) {
    patched = std::move(text);
    return placeholders;
  }
  while (text.size() % 4) text.push_back(' ');
  const size_t rest_at = std::min(bytes.size(), (20 + json_size + 3) / 4 * 4);
  const size_t rest_end = std::max(rest_at, std::min<size_t>(bytes.size(), read_u32(bytes, 8)));
  const std::string rest = bytes.substr(rest_at, rest_end - rest_at);
  auto u32 = [](size_t v) {
    const uint32_t x = uint32_t(v);
    return std::string(reinterpret_cast<const char*>(&x), 4);
  };
  patched = "glTF" + u32(2) + u32(20 + text.size() + rest.size()) + u32(text.size()) + "JSON" + text + rest;
  return placeholders;
}

// An unsigned integer member of an extension object (`required`, else `fallback` when absent).
size_t extension_uint(const json& o, const char* key, bool required, size_t fallback, const std::string& file,
                      const std::string& field) {
  if (!o.contains(key)) {
    if (required) throw input_error(file, field, std::string("'") + key + "' is missing");
    return fallback;
  }
  const json& v = o[key];
  if (!v.is_number_integer() || v.get<int64_t>() < 0)
    throw input_error(file, field + "." + key, "must be a non-negative integer");
  return size_t(v.get<int64_t>());
}

// The decoded bytes of a meshopt-compressed bufferView (count * byteStride).
std::vector<unsigned char> decode_meshopt_view(const Model& m, size_t view, const char* name,
                                               const std::vector<bool>& placeholder, const std::string& file) {
  const std::string field = indexed("bufferViews", view) + ".extensions." + name;
  const json e = to_json(m.bufferViews[view].extensions.at(name));
  if (!e.is_object()) throw input_error(file, field, "must be an object");
  const size_t buffer = extension_uint(e, "buffer", true, 0, file, field);
  const size_t offset = extension_uint(e, "byteOffset", false, 0, file, field);
  const size_t length = extension_uint(e, "byteLength", true, 0, file, field);
  const size_t stride = extension_uint(e, "byteStride", true, 0, file, field);
  const size_t count = extension_uint(e, "count", true, 0, file, field);
  const std::string mode = e.contains("mode") && e["mode"].is_string() ? e["mode"].get<std::string>() : "";
  const std::string filter = !e.contains("filter") ? "NONE" : e["filter"].is_string() ? e["filter"].get<std::string>() : "";
  if (buffer >= m.buffers.size()) throw input_error(file, field + ".buffer", "buffer " + std::to_string(buffer) + " does not exist");
  if (placeholder[buffer])
    throw input_error(file, field + ".buffer", "buffer " + std::to_string(buffer) + " has no data (a fallback buffer)");
  const size_t have = m.buffers[buffer].data.size();
  if (offset > have || length > have - offset)
    throw input_error(file, field, "extends past the end of buffer " + std::to_string(buffer));
  const size_t view_length = m.bufferViews[view].byteLength;
  if (stride == 0 || count > view_length / stride || count * stride != view_length)
    throw input_error(file, field, "count x byteStride (" + std::to_string(count) + " x " + std::to_string(stride) +
                                       ") differs from the bufferView's byteLength " + std::to_string(view_length));
  // No codec mode expands data more than 64 times (ATTRIBUTES: 2 header bits per 16 bytes); a
  // larger claim is corrupt and is refused before allocating it.
  if (view_length / 128 > length + 64)
    throw input_error(file, field, std::to_string(view_length) + " bytes cannot be decoded from " + std::to_string(length) +
                                       " compressed bytes (corrupt?)");
  MeshoptMode mo;
  if (mode == "ATTRIBUTES") mo = MeshoptMode::attributes;
  else if (mode == "TRIANGLES") mo = MeshoptMode::triangles;
  else if (mode == "INDICES") mo = MeshoptMode::indices;
  else throw input_error(file, field + ".mode", "'" + mode + "' is not ATTRIBUTES, TRIANGLES or INDICES");
  MeshoptFilter fi;
  if (filter == "NONE") fi = MeshoptFilter::none;
  else if (filter == "OCTAHEDRAL") fi = MeshoptFilter::octahedral;
  else if (filter == "QUATERNION") fi = MeshoptFilter::quaternion;
  else if (filter == "EXPONENTIAL") fi = MeshoptFilter::exponential;
  else throw input_error(file, field + ".filter", "'" + filter + "' is not supported (NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL)");
  return decode_meshopt(m.buffers[buffer].data.data() + offset, length, count, stride, mo, fi, file, field);
}

// Exact min/max of an accessor over `bytes` (its bufferView's contents), in the accessor's raw
// component values as 3.6.2.5 asks; left as it is when the accessor does not fit (read_accessor
// reports that later) or is sparse.
void recompute_bounds(tinygltf::Accessor& a, const std::vector<unsigned char>& bytes, size_t stride_field) {
  const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  if (n <= 0 || !valid_component_type(a.componentType) || a.sparse.isSparse || a.count == 0) return;
  const size_t csize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
  const size_t esize = csize * size_t(n), stride = stride_field ? stride_field : esize;
  if (stride < esize || a.byteOffset > bytes.size() || a.count - 1 > (bytes.size() - a.byteOffset) / stride ||
      (a.count - 1) * stride + esize > bytes.size() - a.byteOffset)
    return;
  std::vector<double> lo(size_t(n), std::numeric_limits<double>::infinity()), hi(size_t(n), -std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < a.count; ++i)
    for (int c = 0; c < n; ++c) {
      const double v = decode_component(bytes.data() + a.byteOffset + i * stride + size_t(c) * csize, a.componentType, false);
      lo[size_t(c)] = std::min(lo[size_t(c)], v), hi[size_t(c)] = std::max(hi[size_t(c)], v);
    }
  a.minValues = lo;
  a.maxValues = hi;
}

// Replaces a Draco primitive's data by plain accessors whose bytes are appended to `views` (and
// m.bufferViews). Returns the compressed bufferView.
size_t decode_draco_primitive(Model& m, int mesh, int prim_index, std::vector<std::vector<unsigned char>>& views,
                              const std::string& file) {
  tinygltf::Primitive& prim = m.meshes[size_t(mesh)].primitives[size_t(prim_index)];
  const std::string field = primitive_field(mesh, prim_index) + ".extensions." + kDraco;
  const json e = to_json(prim.extensions.at(kDraco));
  if (!e.is_object()) throw input_error(file, field, "must be an object");
  const size_t view = extension_uint(e, "bufferView", true, 0, file, field);
  if (view >= views.size()) throw input_error(file, field + ".bufferView", "bufferView " + std::to_string(view) + " does not exist");
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP)
    throw input_error(file, field, "mode " + std::to_string(prim.mode) + " is not TRIANGLES or TRIANGLE_STRIP");
  if (!e.contains("attributes") || !e["attributes"].is_object()) throw input_error(file, field + ".attributes", "is missing");

  std::vector<DracoAttributeRequest> requests;
  std::vector<std::pair<std::string, int>> targets;  // (semantic, accessor) per request
  for (auto it = e["attributes"].begin(); it != e["attributes"].end(); ++it) {
    const std::string afield = field + ".attributes." + it.key();
    if (!it.value().is_number_integer() || it.value().get<int64_t>() < 0 || it.value().get<int64_t>() > INT32_MAX)
      throw input_error(file, afield, "must be a non-negative integer id");
    auto at = prim.attributes.find(it.key());
    if (at == prim.attributes.end()) throw input_error(file, afield, "is not an attribute of the primitive");
    if (at->second < 0 || size_t(at->second) >= m.accessors.size())
      throw input_error(file, afield, "accessor " + std::to_string(at->second) + " does not exist");
    const tinygltf::Accessor& a = m.accessors[size_t(at->second)];
    const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (n <= 0 || !valid_component_type(a.componentType))
      throw input_error(file, indexed("accessors", size_t(at->second)), "has an invalid type or componentType");
    requests.push_back({uint32_t(it.value().get<int64_t>()), a.componentType, n});
    targets.emplace_back(it.key(), at->second);
  }
  if (prim.indices >= 0) {
    if (size_t(prim.indices) >= m.accessors.size())
      throw input_error(file, primitive_field(mesh, prim_index) + ".indices", "accessor " + std::to_string(prim.indices) + " does not exist");
    const int ct = m.accessors[size_t(prim.indices)].componentType;
    if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      throw input_error(file, indexed("accessors", size_t(prim.indices)), "indices must be unsigned integers");
  }

  const DracoMesh d = decode_draco(views[view].data(), views[view].size(), requests, file, field);
  auto add_view = [&](std::vector<unsigned char> bytes, int target, size_t stride) {
    tinygltf::BufferView bv;
    bv.buffer = 0;
    bv.byteLength = bytes.size();
    bv.byteStride = stride;
    bv.target = target;
    m.bufferViews.push_back(bv);
    views.push_back(std::move(bytes));
    return int(m.bufferViews.size() - 1);
  };
  for (size_t k = 0; k < requests.size(); ++k) {
    tinygltf::Accessor& a = m.accessors[size_t(targets[k].second)];
    if (a.count != d.points)
      throw input_error(file, field, indexed("accessors", size_t(targets[k].second)) + " (" + targets[k].first + ") has count " +
                                         std::to_string(a.count) + ", the Draco data decodes to " + std::to_string(d.points) + " points");
    // Vertex attribute elements start on 4-byte boundaries (3.6.2.4): pad each to the stride.
    const size_t esize = d.points ? d.attributes[k].size() / d.points : 0, stride = (esize + 3) / 4 * 4;
    std::vector<unsigned char> bytes(size_t(d.points) * stride, 0);
    for (size_t p = 0; p < d.points; ++p) std::memcpy(bytes.data() + p * stride, d.attributes[k].data() + p * esize, esize);
    a.bufferView = add_view(std::move(bytes), TINYGLTF_TARGET_ARRAY_BUFFER, stride);
    a.byteOffset = 0;
    a.sparse = tinygltf::Accessor().sparse;
    if (!a.minValues.empty() || !a.maxValues.empty() || targets[k].first == "POSITION") recompute_bounds(a, views.back(), stride);
  }
  if (prim.indices >= 0 || !d.indices.empty()) {
    if (prim.indices < 0) {
      tinygltf::Accessor a;
      a.type = TINYGLTF_TYPE_SCALAR;
      a.componentType = d.points <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      a.count = d.indices.size();
      m.accessors.push_back(a);
      prim.indices = int(m.accessors.size() - 1);
    }
    tinygltf::Accessor& a = m.accessors[size_t(prim.indices)];
    if (prim.mode == TINYGLTF_MODE_TRIANGLES && a.count != d.indices.size())
      throw input_error(file, field, indexed("accessors", size_t(prim.indices)) + " (indices) has count " + std::to_string(a.count) +
                                         ", the Draco data decodes to " + std::to_string(d.indices.size()) + " indices");
    const size_t csize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
    const uint64_t limit = csize == 1 ? 0xffu : csize == 2 ? 0xffffu : 0xffffffffu;
    std::vector<unsigned char> bytes(d.indices.size() * csize);
    for (size_t i = 0; i < d.indices.size(); ++i) {
      if (d.indices[i] > limit)
        throw input_error(file, field, "index " + std::to_string(d.indices[i]) + " does not fit the componentType of " +
                                           indexed("accessors", size_t(prim.indices)));
      const uint32_t v = d.indices[i];
      std::memcpy(bytes.data() + i * csize, &v, csize);  // little-endian
    }
    a.bufferView = add_view(std::move(bytes), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, 0);
    a.byteOffset = 0;
    a.count = d.indices.size();
    a.sparse = tinygltf::Accessor().sparse;
    if (!a.minValues.empty() || !a.maxValues.empty()) recompute_bounds(a, views.back(), 0);
    prim.mode = TINYGLTF_MODE_TRIANGLES;  // Draco decodes triangle lists (also of a TRIANGLE_STRIP primitive)
  }
  prim.extensions.erase(kDraco);
  return view;
}

// The bufferViews the model refers to (accessors, sparse accessors, images).
std::vector<bool> referenced_views(const Model& m) {
  std::vector<bool> used(m.bufferViews.size(), false);
  auto mark = [&](int v) {
    if (v >= 0 && size_t(v) < used.size()) used[size_t(v)] = true;
  };
  for (const tinygltf::Accessor& a : m.accessors) {
    mark(a.bufferView);
    if (a.sparse.isSparse) mark(a.sparse.indices.bufferView), mark(a.sparse.values.bufferView);
  }
  for (const tinygltf::Image& img : m.images) mark(img.bufferView);
  return used;
}

// Returns the names of the extensions decoded (none: the model was not touched).
std::vector<std::string> decode_compressed(Model& m, const std::string& file, const std::vector<size_t>& placeholders) {
  std::vector<std::string> decoded;
  auto note = [&](const std::string& name) {
    if (std::find(decoded.begin(), decoded.end(), name) == decoded.end()) decoded.push_back(name);
  };
  for (const tinygltf::BufferView& bv : m.bufferViews)
    if (const char* name = meshopt_extension(bv.extensions)) note(name);
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives)
      if (p.extensions.count(kDraco)) note(kDraco);
  if (decoded.empty() && placeholders.empty()) return decoded;
  std::vector<bool> placeholder(m.buffers.size(), false);
  for (size_t p : placeholders)
    if (p < placeholder.size()) placeholder[p] = true;
  const std::vector<bool> used_before = referenced_views(m);

  // Every bufferView's bytes: decoded (meshopt) or copied from its buffer.
  std::vector<std::vector<unsigned char>> views(m.bufferViews.size());
  for (size_t i = 0; i < m.bufferViews.size(); ++i) {
    tinygltf::BufferView& bv = m.bufferViews[i];
    if (const char* name = meshopt_extension(bv.extensions)) {
      views[i] = decode_meshopt_view(m, i, name, placeholder, file);
      bv.extensions.erase(name);
      continue;
    }
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size())
      throw input_error(file, indexed("bufferViews", i), "buffer " + std::to_string(bv.buffer) + " does not exist");
    if (placeholder[size_t(bv.buffer)])
      throw input_error(file, indexed("bufferViews", i), "buffer " + std::to_string(bv.buffer) +
                                                             " has no data (a meshopt fallback buffer) and the view is not compressed");
    const std::vector<unsigned char>& b = m.buffers[size_t(bv.buffer)].data;
    if (bv.byteOffset > b.size() || bv.byteLength > b.size() - bv.byteOffset)
      throw input_error(file, indexed("bufferViews", i), "extends past the end of buffer " + std::to_string(bv.buffer));
    views[i].assign(b.begin() + std::ptrdiff_t(bv.byteOffset), b.begin() + std::ptrdiff_t(bv.byteOffset + bv.byteLength));
  }
  // Bounds of accessors over decoded meshopt data (filters are lossy; the bounds in the file
  // describe the uncompressed original).
  for (tinygltf::Accessor& a : m.accessors)
    if (a.bufferView >= 0 && size_t(a.bufferView) < views.size() && (!a.minValues.empty() || !a.maxValues.empty()) &&
        views[size_t(a.bufferView)].size() == m.bufferViews[size_t(a.bufferView)].byteLength)
      recompute_bounds(a, views[size_t(a.bufferView)], m.bufferViews[size_t(a.bufferView)].byteStride);

  std::vector<bool> drop(m.bufferViews.size(), false);
  for (size_t mi = 0; mi < m.meshes.size(); ++mi)
    for (size_t pi = 0; pi < m.meshes[mi].primitives.size(); ++pi)
      if (m.meshes[mi].primitives[pi].extensions.count(kDraco))
        drop[decode_draco_primitive(m, int(mi), int(pi), views, file)] = true;
  // Also dropped: views only the decoded accessors used (an uncompressed Draco fallback).
  const std::vector<bool> used_after = referenced_views(m);
  drop.resize(m.bufferViews.size(), false);
  for (size_t i = 0; i < used_before.size(); ++i) drop[i] = (drop[i] || used_before[i]) && !used_after[i];

  // One buffer with the kept views (each keeps its byteOffset mod 4, so accessor alignment holds).
  std::vector<int> renumber(m.bufferViews.size(), -1);
  std::vector<tinygltf::BufferView> kept;
  tinygltf::Buffer out;
  if (!m.buffers.empty()) out.name = m.buffers[0].name, out.extras = m.buffers[0].extras;
  for (size_t i = 0; i < m.bufferViews.size(); ++i) {
    if (drop[i]) continue;
    tinygltf::BufferView bv = m.bufferViews[i];
    const size_t residue = bv.byteOffset % 4;
    out.data.resize((out.data.size() + 3) / 4 * 4 + residue, 0);
    bv.buffer = 0;
    bv.byteOffset = out.data.size();
    out.data.insert(out.data.end(), views[i].begin(), views[i].end());
    renumber[i] = int(kept.size());
    kept.push_back(bv);
  }
  auto fix = [&](int& v) {
    if (v >= 0 && size_t(v) < renumber.size()) v = renumber[size_t(v)];
  };
  for (tinygltf::Accessor& a : m.accessors) {
    fix(a.bufferView);
    if (a.sparse.isSparse) fix(a.sparse.indices.bufferView), fix(a.sparse.values.bufferView);
  }
  for (tinygltf::Image& img : m.images) fix(img.bufferView);
  m.bufferViews = std::move(kept);
  m.buffers.assign(1, std::move(out));
  for (std::vector<std::string>* list : {&m.extensionsUsed, &m.extensionsRequired})
    list->erase(std::remove_if(list->begin(), list->end(),
                               [](const std::string& s) { return s == kDraco || s == kMeshopt[0] || s == kMeshopt[1]; }),
                list->end());
  return decoded;
}

// ================================================================================================
// Mesh geometry
// ================================================================================================

// Triangle list of a primitive (3.7.2.1 topology types); strips and fans are converted, their
// degenerate (stitching) triangles dropped.
std::vector<glm::uvec3> assemble_triangles(const std::vector<uint32_t>& idx, int mode, const std::string& file,
                                           const std::string& field) {
  std::vector<glm::uvec3> tris;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (idx.size() % 3 != 0) throw input_error(file, field, "TRIANGLES with an index count that is not a multiple of 3");
    for (size_t i = 0; i + 2 < idx.size(); i += 3) tris.push_back({idx[i], idx[i + 1], idx[i + 2]});
    return tris;
  }
  for (size_t i = 0; i + 2 < idx.size(); ++i) {
    glm::uvec3 t = mode == TINYGLTF_MODE_TRIANGLE_STRIP
                       ? (i % 2 == 0 ? glm::uvec3(idx[i], idx[i + 1], idx[i + 2]) : glm::uvec3(idx[i + 1], idx[i], idx[i + 2]))
                       : glm::uvec3(idx[i + 1], idx[i + 2], idx[0]);
    if (t.x != t.y && t.y != t.z && t.x != t.z) tris.push_back(t);
  }
  return tris;
}

int position_accessor(const tinygltf::Primitive& p) {
  auto it = p.attributes.find("POSITION");
  return it == p.attributes.end() ? -1 : it->second;
}

// Number of vertices the face mesh gets from a primitive (0 for points, lines, no POSITION).
size_t triangle_vertex_count(const Model& m, const tinygltf::Primitive& p) {
  int pos = position_accessor(p);
  if (!is_triangle_mode(p.mode) || pos < 0 || size_t(pos) >= m.accessors.size()) return 0;
  return m.accessors[size_t(pos)].count;
}

size_t mesh_vertex_count(const Model& m, int mesh) {
  size_t n = 0;
  for (const tinygltf::Primitive& p : m.meshes[size_t(mesh)].primitives) n += triangle_vertex_count(m, p);
  return n;
}

// The concatenated triangle primitives of a mesh, in world space.
struct Geometry {
  TriMesh mesh;
  bool normals_from_file = false;
  std::vector<uint32_t> offsets;  // #primitives + 1 (non-triangle primitives add no vertex)
};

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
      for (size_t v = 0; v < nor.count && all_normals; ++v) {
        glm::dvec3 n = normal_matrix * glm::dvec3(nor.at(v, 0), nor.at(v, 1), nor.at(v, 2));
        double len = glm::length(n);
        all_normals = std::isfinite(len) && len > 1e-12;
        if (all_normals) g.mesh.normals.push_back(glm::vec3(n / len));
      }
    } else {
      all_normals = false;
    }
    std::vector<uint32_t> idx;
    if (prim.indices >= 0) {
      const AccessorValues iv = read_accessor(m, prim.indices, {TINYGLTF_TYPE_SCALAR}, file);
      const int ct = m.accessors[size_t(prim.indices)].componentType;
      if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        throw input_error(file, indexed("accessors", size_t(prim.indices)), "indices must be unsigned integers");
      idx.reserve(iv.count);
      for (double d : iv.values) {
        if (d >= double(pos.count))
          throw input_error(file, indexed("accessors", size_t(prim.indices)),
                            "index " + std::to_string(uint64_t(d)) + " out of range (" + pfield + " has " +
                                std::to_string(pos.count) + " vertices)");
        idx.push_back(uint32_t(d));
      }
    } else {
      for (size_t v = 0; v < pos.count; ++v) idx.push_back(uint32_t(v));
    }
    for (const glm::uvec3& t : assemble_triangles(idx, prim.mode, file, pfield))
      g.mesh.triangles.push_back(t + glm::uvec3(base));
    g.offsets.push_back(uint32_t(g.mesh.positions.size()));
  }
  g.normals_from_file = all_normals && !g.mesh.positions.empty();
  if (!g.normals_from_file) g.mesh.normals = vertex_normals(g.mesh.positions, g.mesh.triangles);
  return g;
}

// ================================================================================================
// Skinned meshes (3.7.3)
// ================================================================================================

struct SkinnedNode {
  int node = -1;
  Geometry geometry;
  std::vector<float> weights;  // #V x #J, summed over all JOINTS_n/WEIGHTS_n sets
};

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
          if (j >= double(J))
            throw input_error(file, indexed("accessors", size_t(jit->second)),
                              "joint " + std::to_string(size_t(j)) + " out of range (skin has " + std::to_string(J) + ")");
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
    throw input_error(file, indexed("skins", size_t(skin)) + ".inverseBindMatrices",
                      "has " + std::to_string(v.count) + " matrices for " + std::to_string(s.joints.size()) + " joints");
  for (size_t j = 0; j < s.joints.size(); ++j)
    for (int c = 0; c < 16; ++c) {
      const double x = v.at(j, c);
      if (!std::isfinite(x))
        throw input_error(file, indexed("skins", size_t(skin)) + ".inverseBindMatrices", "non-finite matrix of joint " + std::to_string(j));
      ibm[j][c / 4][c % 4] = x;
    }
  return ibm;
}

// A skinned face (a character rigged for the body) in its rest pose: every vertex of `g` (read in
// mesh space) moved by the blend of its joints' world * inverse bind matrices (3.7.3.3; the
// node's own transform is ignored). A vertex without weights gets the node's world transform.
void pose_skinned_face(const Model& m, int node, const std::vector<glm::dmat4>& world, Geometry& g, const std::string& file) {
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
      throw input_error(file, indexed("skins", size_t(skin)), "the skinned rest pose of vertex " + std::to_string(v) + " is not finite");
    g.mesh.positions[v] = glm::vec3(p);
    if (g.normals_from_file) {
      const glm::dvec3 n = glm::inverseTranspose(glm::dmat3(blend)) * glm::dvec3(g.mesh.normals[v]);
      const double len = glm::length(n);
      g.mesh.normals[v] = len > 1e-12 && std::isfinite(len) ? glm::vec3(n / len) : g.mesh.normals[v];
    }
  }
  if (!g.normals_from_file) g.mesh.normals = vertex_normals(g.mesh.positions, g.mesh.triangles);
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out.empty() ? "none" : out;
}

// ================================================================================================
// Writing: appending data, buffers, images, serialisation
// ================================================================================================

// Appends bufferViews/accessors to buffer 0 (4-byte aligned, 3.6.2.4).
struct Appender {
  Model& m;

  int view(const void* data, size_t size, int target, size_t stride) {
    std::vector<unsigned char>& buf = m.buffers[0].data;
    buf.resize((buf.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView bv;
    bv.buffer = 0;
    bv.byteOffset = buf.size();
    bv.byteLength = size;
    bv.byteStride = stride;
    bv.target = target;
    const unsigned char* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + size);
    m.bufferViews.push_back(bv);
    return int(m.bufferViews.size() - 1);
  }

  // Accessor over a new bufferView. Vertex attributes (ARRAY_BUFFER) get an explicit byteStride.
  template <typename T>
  int accessor(const std::vector<T>& elements, int component_type, int type, int target,
               std::vector<double> min = {}, std::vector<double> max = {}) {
    tinygltf::Accessor a;
    a.bufferView = view(elements.data(), elements.size() * sizeof(T), target,
                        target == TINYGLTF_TARGET_ARRAY_BUFFER ? sizeof(T) : 0);
    a.componentType = component_type;
    a.count = elements.size();
    a.type = type;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    m.accessors.push_back(a);
    return int(m.accessors.size() - 1);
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
      return accessor(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    }
    std::vector<uint32_t> idx;
    for (const glm::uvec3& t : tris) idx.insert(idx.end(), {t.x, t.y, t.z});
    return accessor(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }

  // JOINTS_n (UNSIGNED_BYTE up to 256 joints, else UNSIGNED_SHORT; never normalized) and WEIGHTS_n (FLOAT).
  std::pair<int, int> influences(const std::vector<glm::u16vec4>& joints, const std::vector<glm::vec4>& weights,
                                 size_t joint_count) {
    int j;
    if (joint_count <= 256) {
      std::vector<glm::u8vec4> small(joints.begin(), joints.end());
      j = accessor(small, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      j = accessor(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    int w = accessor(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
    return {j, w};
  }
};

// All buffers concatenated into buffer 0 (each start 4-byte aligned so accessor alignment is
// kept); the merged buffer has no URI: it becomes the GLB BIN chunk or the <stem>.bin file.
// Names and extras of buffers other than buffer 0 are dropped.
void merge_buffers(Model& m) {
  if (m.buffers.empty()) {
    m.buffers.emplace_back();
    return;
  }
  std::vector<size_t> base(m.buffers.size(), 0);
  std::vector<unsigned char>& out = m.buffers[0].data;
  for (size_t b = 1; b < m.buffers.size(); ++b) {
    out.resize((out.size() + 3) / 4 * 4, 0);
    base[b] = out.size();
    out.insert(out.end(), m.buffers[b].data.begin(), m.buffers[b].data.end());
  }
  for (tinygltf::BufferView& bv : m.bufferViews) {
    bv.byteOffset += base[size_t(bv.buffer)];
    bv.buffer = 0;
  }
  m.buffers.resize(1);
  m.buffers[0].uri.clear();
}

// MIME type from the image's magic bytes (3.8.2 image formats; WebP and KTX2 for their extensions).
std::string sniff_mime_type(const std::vector<unsigned char>& b) {
  auto starts = [&](const char* magic, size_t n, size_t at = 0) {
    return b.size() >= at + n && std::memcmp(b.data() + at, magic, n) == 0;
  };
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "image/png";
  if (starts("\xff\xd8\xff", 3)) return "image/jpeg";
  if (starts("RIFF", 4) && starts("WEBP", 4, 8)) return "image/webp";
  if (starts("\xabKTX 20\xbb", 8)) return "image/ktx2";
  return {};
}

// Images loaded from a URI (external file or data URI) are moved into bufferViews of buffer 0,
// byte-identical, so the output never refers to files beside the input. An external image of an
// unrecognised format, or one that could not be read, keeps its URI.
void embed_images(Model& m) {
  Appender add{m};
  for (tinygltf::Image& img : m.images) {
    if (img.bufferView >= 0 || img.image.empty()) continue;
    std::string mime = img.mimeType.empty() ? sniff_mime_type(img.image) : img.mimeType;
    if (mime.empty()) continue;
    img.bufferView = add.view(img.image.data(), img.image.size(), 0, 0);
    img.mimeType = mime;
    img.uri.clear();
    img.image.clear();
  }
}

// Serialises a model (buffers merged, images embedded) to `path`: .glb with one BIN chunk, or
// .gltf with a <stem>.bin beside it. Both written atomically (the .bin first).
void write_model(Model model, const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".glb" && ext != ".gltf")
    throw Error(ExitCode::usage, path, "", "unknown output format '" + ext + "': the output must end in .glb or .gltf");
  merge_buffers(model);
  embed_images(model);
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(keep_image_uri, nullptr);
  std::ostringstream out;
  if (ext == ".glb") {
    if (!writer.WriteGltfSceneToStream(&model, out, false, true))
      throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
    write_file_atomic(path, out.str());
    return;
  }
  // .gltf: serialise without the buffer bytes, then point buffer 0 at the .bin file.
  std::vector<unsigned char> bin;
  bin.swap(model.buffers[0].data);
  if (!writer.WriteGltfSceneToStream(&model, out, true, false))
    throw Error(ExitCode::output, path, "", "cannot serialise the glTF model");
  json doc = json::parse(out.str());
  const std::string file = path.substr(path.find_last_of('/') + 1);
  const std::string bin_name = file.substr(0, file.size() - ext.size()) + ".bin";
  doc["buffers"][0]["byteLength"] = bin.size();
  doc["buffers"][0]["uri"] = bin_name;
  write_file_atomic(directory_of(path) + bin_name, std::string(bin.begin(), bin.end()));
  write_file_atomic(path, doc.dump(2) + "\n");
}

// ================================================================================================
// Adding the rig to the face
// ================================================================================================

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
    for (int k = int(j); k != -1; k = parents[size_t(k)]) inverse_joint[3] -= glm::dvec4(glm::dvec3(translation[size_t(k)]), 0.0);
    ibm[j] = glm::mat4(inverse_joint * mesh_world);
  }
  skin.inverseBindMatrices = Appender{m}.accessor(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
  m.skins.push_back(skin);
  return int(m.skins.size() - 1);
}

void check_rig(const FaceScene& face, const FaceRig& rig, const Model& m, const std::string& path) {
  auto fail = [&](const std::string& msg) { throw Error(ExitCode::output, path, "rig", msg); };
  const size_t J = rig.joint_names.size(), V = face.mesh.positions.size();
  if (J == 0 || rig.joint_parents.size() != J || rig.joint_positions.size() != J)
    fail("joint names, parents and positions must have the same non-zero count");
  if (rig.joints.size() != V || rig.weights.size() != V) fail("joints/weights must have one entry per face vertex");
  if (std::count(rig.joint_parents.begin(), rig.joint_parents.end(), -1) != 1) fail("the rig must have exactly one root");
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
        if (name == "POSITION") accessor = add.positions(transformed(accessor, linear, 0.0, false).second);
        else if (name == "NORMAL") accessor = add.vec3s(transformed(accessor, normal_matrix, 0.0, false).second);
        else if (name == "TANGENT") accessor = add.vec3s(transformed(accessor, linear, 0.0, false).second);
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
    for (tinygltf::Node& p : m.nodes) p.children.erase(std::remove(p.children.begin(), p.children.end(), node), p.children.end());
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
std::vector<int> add_rig(Model& m, int scene_hint, const FaceScene& face, const FaceRig& rig, const std::string& path) {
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
  Appender add{m};

  // JOINTS_0/WEIGHTS_0 on every primitive (3.7.3.3); a primitive that is not part of the face
  // (points, lines) follows the root joint rigidly. Older influence sets are removed.
  tinygltf::Mesh& mesh = m.meshes[size_t(mesh_index)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const uint32_t b = face.primitive_vertex_offsets[pi], e = face.primitive_vertex_offsets[pi + 1];
    std::vector<glm::u16vec4> joints(rig.joints.begin() + b, rig.joints.begin() + e);
    std::vector<glm::vec4> weights(rig.weights.begin() + b, rig.weights.begin() + e);
    if (b == e && position_accessor(mesh.primitives[pi]) >= 0) {
      const size_t n = m.accessors[size_t(position_accessor(mesh.primitives[pi]))].count;
      joints.assign(n, glm::u16vec4(0));
      weights.assign(n, glm::vec4(1, 0, 0, 0));
    }
    std::map<std::string, int>& attrs = mesh.primitives[pi].attributes;
    for (auto it = attrs.begin(); it != attrs.end();)
      it = it->first.rfind("JOINTS_", 0) == 0 || it->first.rfind("WEIGHTS_", 0) == 0 ? attrs.erase(it) : std::next(it);
    std::tie(attrs["JOINTS_0"], attrs["WEIGHTS_0"]) = add.influences(joints, weights, J);
  }
  return m.skins[size_t(skin)].joints;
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
// are never dropped). New joints are translation-only children, their inverse bind matrices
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
  if (old.weights.size() != V * OJ) throw Error(ExitCode::output, path, "rig", "the face scene does not match its document");

  // The parent joint: named, or the one that dominates where the face gets facial weights.
  int parent = -1;
  if (!options.parent_joint.empty()) {
    for (size_t k = 0; k < OJ && parent < 0; ++k)
      if (m.nodes[size_t(old_joints[k])].name == options.parent_joint) parent = int(k);
    if (parent < 0)
      throw Error(ExitCode::usage, face.path, "--parent-joint",
                  "the face's skin has no joint named '" + options.parent_joint + "' (joints: " + quoted_list(face.skin_joint_names) + ")");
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
    report.warnings.push_back("the face already has a skin (" + std::to_string(OJ) + " joints): facial joints added under '" +
                              m.nodes[size_t(old_joints[size_t(parent)])].name +
                              "', the joint that dominates the face; choose another with --parent-joint");
  }
  report.parent_joint = m.nodes[size_t(old_joints[size_t(parent)])].name;
  const int parent_node = old_joints[size_t(parent)];
  const glm::dmat4 bind = world[size_t(parent_node)] * ibm[size_t(parent)];

  // Facial joint nodes, parents before children (rig joint 0 is P).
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
      new_index[j] = sk.joints.size();
      sk.joints.push_back(rig_node[j]);
      all_ibm.push_back(glm::inverse(rig_world[j]) * bind);
      ++placed;
    }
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
        if (k != size_t(parent) && old.weights[size_t(v) * OJ + k] != 0.0) body.push_back({old.weights[size_t(v) * OJ + k], k});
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
        if (share > 0.0 || facial.empty()) row.push_back({share, size_t(parent)});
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
                              "dropped (the lightest first), their weight returned to '" + report.parent_joint + "'");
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
      throw Error(ExitCode::usage, face.path, field, "no joint named '" + joint_name + "' (joints: " + quoted_list(names) + ")");
    }
    std::vector<int> nodes;
    for (int n : scene_order(m))
      if (m.nodes[size_t(n)].mesh >= 0 && m.meshes[size_t(m.nodes[size_t(n)].mesh)].name == mesh_name) nodes.push_back(n);
    if (nodes.empty()) {
      std::vector<std::string> names;
      for (const tinygltf::Mesh& me : m.meshes) names.push_back(me.name);
      throw Error(ExitCode::usage, face.path, field, "no node of the scene uses a mesh named '" + mesh_name + "' (meshes: " +
                                                         quoted_list(names) + ")");
    }
    for (int n : nodes) {
      if (n == face.node || m.nodes[size_t(n)].mesh == m.nodes[size_t(face.node)].mesh)
        throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is the face mesh");
      if (m.nodes[size_t(n)].skin >= 0)
        throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is skinned; only unskinned meshes can be bound rigidly");
      const std::vector<int> parent = node_parents(m);
      for (int a = joint; a != -1; a = parent[size_t(a)])
        if (a == n) throw Error(ExitCode::usage, face.path, field, "joint '" + joint_name + "' lies inside the node of '" + mesh_name + "'");
      const std::vector<glm::dmat4> world = world_matrices(m);
      const glm::dmat4 local = glm::inverse(world[size_t(joint)]) * world[size_t(n)];
      for (tinygltf::Node& p : m.nodes) p.children.erase(std::remove(p.children.begin(), p.children.end(), n), p.children.end());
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

// ================================================================================================
// Public API
// ================================================================================================

namespace {

FaceScene face_of_model(std::shared_ptr<FaceScene::Document> doc, const std::string& path, const FaceLoadOptions& options) {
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
      throw input_error(path, "nodes", "no node named '" + options.node_name + "' in the scene (nodes with a triangle mesh: " +
                                           quoted_list(names) + ")");
    mesh = m.nodes[size_t(node)].mesh;
    if (mesh < 0 || mesh_vertex_count(m, mesh) == 0)
      throw input_error(path, indexed("nodes", size_t(node)), "node '" + options.node_name + "' has no triangle mesh");
  } else if (!options.mesh_name.empty()) {
    for (size_t i = 0; i < m.meshes.size() && mesh < 0; ++i)
      if (m.meshes[i].name == options.mesh_name) mesh = int(i);
    if (mesh < 0) {
      std::vector<std::string> names;
      for (const tinygltf::Mesh& me : m.meshes) names.push_back(me.name);
      throw input_error(path, "meshes", "no mesh named '" + options.mesh_name + "' (available: " + quoted_list(names) + ")");
    }
    if (!node_of_mesh.count(mesh))
      throw input_error(path, indexed("meshes", size_t(mesh)), "mesh '" + options.mesh_name + "' is not used by a node of the scene");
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
  const std::vector<glm::dmat4> world = world_matrices(m);
  face.world = glm::mat4(world[size_t(face.node)]);
  face.skin = m.nodes[size_t(node)].skin;
  Geometry g = read_geometry(m, mesh, face.skin >= 0 ? glm::dmat4(1.0) : world[size_t(face.node)], path);
  if (face.skin >= 0) {
    pose_skinned_face(m, node, world, g, path);
    for (int j : m.skins[size_t(face.skin)].joints) face.skin_joint_names.push_back(m.nodes[size_t(j)].name);
  }
  face.mesh = std::move(g.mesh);
  face.normals_from_file = g.normals_from_file;
  face.primitive_vertex_offsets = std::move(g.offsets);
  face.document = std::move(doc);
  return face;
}

}  // namespace

namespace {
// Compressors renumber vertices (gltf-transform's draco and meshopt both do): said once, since
// marker indices picked on the uncompressed file then point at other vertices.
void warn_decoded(FaceScene& face, const std::vector<std::string>& decoded) {
  if (decoded.empty()) return;
  std::string names;
  for (const std::string& n : decoded) names += (names.empty() ? "" : ", ") + n;
  face.warnings.push_back("decoded " + names + "; compressors usually renumber vertices, so the marker indices must "
                          "be picked on this file, not on an uncompressed original");
}
}  // namespace

FaceScene load_face(const std::string& path, const FaceLoadOptions& options) {
  auto doc = std::make_shared<FaceScene::Document>();
  std::vector<std::string> decoded;
  doc->model = parse_model(read_file(path), path, directory_of(path), true, &decoded);
  FaceScene face = face_of_model(std::move(doc), path, options);
  warn_decoded(face, decoded);
  return face;
}

FaceScene load_face_from_memory(const std::string& bytes, const std::string& name, const FaceLoadOptions& options) {
  auto doc = std::make_shared<FaceScene::Document>();
  std::vector<std::string> decoded;
  doc->model = parse_model(bytes, name, "", false, &decoded);
  FaceScene face = face_of_model(std::move(doc), name, options);
  warn_decoded(face, decoded);
  return face;
}

void check_rig_write_options(const FaceScene& face, const std::vector<std::string>& rig_joint_names,
                             const RigWriteOptions& options) {
  const Model& m = face.document->model;
  if (face.skin < 0 && !options.parent_joint.empty())
    throw Error(ExitCode::usage, face.path, "--parent-joint", "the face has no skin to add the facial joints to");
  if (!options.parent_joint.empty() &&
      std::find(face.skin_joint_names.begin(), face.skin_joint_names.end(), options.parent_joint) == face.skin_joint_names.end())
    throw Error(ExitCode::usage, face.path, "--parent-joint",
                "the face's skin has no joint named '" + options.parent_joint + "' (joints: " + quoted_list(face.skin_joint_names) + ")");
  for (const auto& [mesh_name, joint_name] : options.bind) {
    const std::string field = "--bind " + mesh_name + "=" + joint_name;
    std::vector<std::string> joints = rig_joint_names;
    joints.insert(joints.end(), face.skin_joint_names.begin(), face.skin_joint_names.end());
    if (std::find(joints.begin(), joints.end(), joint_name) == joints.end())
      throw Error(ExitCode::usage, face.path, field, "no joint named '" + joint_name + "' (joints: " + quoted_list(joints) + ")");
    bool used = false;
    for (int n : scene_order(m)) {
      const tinygltf::Node& nd = m.nodes[size_t(n)];
      if (nd.mesh < 0 || m.meshes[size_t(nd.mesh)].name != mesh_name) continue;
      used = true;
      if (nd.mesh == face.mesh_index) throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is the face mesh");
      if (nd.skin >= 0)
        throw Error(ExitCode::usage, face.path, field, "'" + mesh_name + "' is skinned; only unskinned meshes can be bound rigidly");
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
  Model m = face.document->model;
  RigWriteReport report;
  check_rig_write_options(face, rig.joint_names, options);
  std::vector<int> rig_nodes;
  if (face.skin >= 0) {
    rig_nodes = merge_rig(m, face, rig, options, report, path);
  } else {
    rig_nodes = add_rig(m, face.document->scene, face, rig, path);
  }
  if (!options.bind.empty()) {
    if (m.scenes.empty()) throw Error(ExitCode::output, path, "rig", "the face scene does not match its document");
    bind_meshes(m, face.document->scene, face, rig, rig_nodes, options, path);
  }
  write_model(std::move(m), path);
  return report;
}

void write_unchanged(const FaceScene& face, const std::string& path) { write_model(face.document->model, path); }

SkinnedMesh load_skinned(const std::string& path, uint32_t vertex_count) {
  const Model m = read_model(path);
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
    out.mesh = std::move(s.geometry.mesh);
    out.weights = std::move(s.weights);
    read_joints(m, n.skin, out.joint_names, out.joint_parents);
    for (int j : m.skins[size_t(n.skin)].joints) out.joint_positions.push_back(glm::vec3(glm::dvec3(world[size_t(j)][3])));
    return out;
  }
  if (seen.empty()) throw input_error(path, "skins", "no node with a mesh and a skin");
  throw input_error(path, "meshes", "no skinned mesh with " + std::to_string(vertex_count) + " vertices (seen: " + seen + ")");
}

// ---- Maskle -------------------------------------------------------------------------------------
// Format: node 0 = the mask mesh node (skin 0, extras.maskle = landmarks, tongue, faces, anchors),
// joint nodes after it, the root joint at the scene root.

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

}  // namespace

namespace {
Maskle maskle_of_model(const Model& m, const std::string& path);
}  // namespace

Maskle load_maskle(const std::string& path) { return maskle_of_model(read_model(path), path); }
Maskle load_maskle_from_memory(const std::string& bytes, const std::string& name) {
  return maskle_of_model(parse_model(bytes, name, "", false), name);
}

namespace {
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
  if (!x.contains("version") || x["version"] != 1)
    throw input_error(path, "extras.maskle.version", "must be 1");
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
    anchor.triangle = vertex_index(member(a, "triangle", path, field + ".triangle"), uint32_t(mk.triangles.size()), path,
                                   field + ".triangle");
    anchor.barycentric = vec3_of(member(a, "barycentric", path, field + ".barycentric"), path, field + ".barycentric");
    anchor.offset = vec3_of(member(a, "offset", path, field + ".offset"), path, field + ".offset");
    mk.anchors.push_back(anchor);
  }
  validate_maskle(mk, path);
  return mk;
}
}  // namespace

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
  for (uint32_t j = 0; j < J; ++j) joint_positions.push_back(anchor_position(mk.anchors[j], mk.positions, mk.triangles, size));
  m.nodes[0].skin = add_skeleton(m, 0, mk.joint_names, mk.joint_parents, joint_positions, glm::dmat4(1.0));
  write_model(std::move(m), path);
}

}  // namespace maskle
