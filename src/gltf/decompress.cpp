// Compressed input: KHR_draco_mesh_compression (primitives), EXT_meshopt_compression and
// KHR_meshopt_compression (bufferViews). Decoded right after parsing, before anything reads an
// accessor: the model becomes the plain glTF it stands for. Every bufferView's bytes (decoded for
// meshopt) are repacked into one buffer, each Draco primitive gets plain accessor data in the
// types its accessors declare, the compressed bufferViews are dropped (references renumbered) and
// the extensions removed, so the rest of the adapter, and the output, never see compression.
// Files without these extensions are not touched. The codecs themselves are behind
// draco_decode.h and meshopt_decode.h.
#include <algorithm>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "draco_decode.h"
#include "maskle/error.h"
#include "meshopt_decode.h"
#include "model.h"

namespace maskle {
namespace gltf {

namespace {

constexpr const char* kDraco = "KHR_draco_mesh_compression";
constexpr const char* kMeshopt[] = {"EXT_meshopt_compression", "KHR_meshopt_compression"};

const char* meshopt_extension(const tinygltf::ExtensionMap& ext) {
  for (const char* name : kMeshopt)
    if (ext.count(name)) return name;
  return nullptr;
}

}  // namespace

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
  json doc = json::parse(bytes.begin() + std::ptrdiff_t(json_at), bytes.begin() + std::ptrdiff_t(json_at + json_size),
                         nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return {};
  bool changed = false;
  if (doc.contains("meshes") && doc["meshes"].is_array() && doc.contains("accessors") && doc["accessors"].is_array())
    for (const json& mesh : doc["meshes"]) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (const json& p : mesh["primitives"]) {
        if (!p.is_object() || !p.contains("indices") || !p["indices"].is_number_unsigned()) continue;
        const json* draco = p.contains("extensions") && p["extensions"].is_object() && p["extensions"].contains(kDraco)
                                ? &p["extensions"][kDraco]
                                : nullptr;
        if (!draco || !draco->is_object() || !draco->contains("bufferView") ||
            !(*draco)["bufferView"].is_number_unsigned())
          continue;
        const size_t index = p["indices"].get<size_t>();
        if (index >= doc["accessors"].size() || !doc["accessors"][index].is_object() ||
            doc["accessors"][index].contains("bufferView"))
          continue;
        doc["accessors"][index]["bufferView"] = (*draco)["bufferView"];
        changed = true;
      }
    }
  bool uses_meshopt = false;
  if (doc.contains("extensionsUsed") && doc["extensionsUsed"].is_array())
    for (const json& e : doc["extensionsUsed"]) uses_meshopt = uses_meshopt || e == kMeshopt[0] || e == kMeshopt[1];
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

namespace {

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
  const std::string filter = !e.contains("filter")     ? "NONE"
                             : e["filter"].is_string() ? e["filter"].get<std::string>()
                                                       : "";
  if (buffer >= m.buffers.size())
    throw input_error(file, field + ".buffer", "buffer " + std::to_string(buffer) + " does not exist");
  if (placeholder[buffer])
    throw input_error(file, field + ".buffer", "buffer " + std::to_string(buffer) + " has no data (a fallback buffer)");
  const size_t have = m.buffers[buffer].data.size();
  if (offset > have || length > have - offset)
    throw input_error(file, field, "extends past the end of buffer " + std::to_string(buffer));
  const size_t view_length = m.bufferViews[view].byteLength;
  if (stride == 0 || count > view_length / stride || count * stride != view_length)
    throw input_error(file, field,
                      "count x byteStride (" + std::to_string(count) + " x " + std::to_string(stride) +
                          ") differs from the bufferView's byteLength " + std::to_string(view_length));
  // No codec mode expands data more than 64 times (ATTRIBUTES: 2 header bits per 16 bytes); a
  // larger claim is corrupt and is refused before allocating it.
  if (view_length / 128 > length + 64)
    throw input_error(file, field,
                      std::to_string(view_length) + " bytes cannot be decoded from " + std::to_string(length) +
                          " compressed bytes (corrupt?)");
  MeshoptMode mo;
  if (mode == "ATTRIBUTES")
    mo = MeshoptMode::attributes;
  else if (mode == "TRIANGLES")
    mo = MeshoptMode::triangles;
  else if (mode == "INDICES")
    mo = MeshoptMode::indices;
  else
    throw input_error(file, field + ".mode", "'" + mode + "' is not ATTRIBUTES, TRIANGLES or INDICES");
  MeshoptFilter fi;
  if (filter == "NONE")
    fi = MeshoptFilter::none;
  else if (filter == "OCTAHEDRAL")
    fi = MeshoptFilter::octahedral;
  else if (filter == "QUATERNION")
    fi = MeshoptFilter::quaternion;
  else if (filter == "EXPONENTIAL")
    fi = MeshoptFilter::exponential;
  else
    throw input_error(file, field + ".filter",
                      "'" + filter + "' is not supported (NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL)");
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
  std::vector<double> lo(size_t(n), std::numeric_limits<double>::infinity()),
      hi(size_t(n), -std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < a.count; ++i)
    for (int c = 0; c < n; ++c) {
      const double v =
          decode_component(bytes.data() + a.byteOffset + i * stride + size_t(c) * csize, a.componentType, false);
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
  if (view >= views.size())
    throw input_error(file, field + ".bufferView", "bufferView " + std::to_string(view) + " does not exist");
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP)
    throw input_error(file, field, "mode " + std::to_string(prim.mode) + " is not TRIANGLES or TRIANGLE_STRIP");
  if (!e.contains("attributes") || !e["attributes"].is_object())
    throw input_error(file, field + ".attributes", "is missing");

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
      throw input_error(file, primitive_field(mesh, prim_index) + ".indices",
                        "accessor " + std::to_string(prim.indices) + " does not exist");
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
      throw input_error(file, field,
                        indexed("accessors", size_t(targets[k].second)) + " (" + targets[k].first + ") has count " +
                            std::to_string(a.count) + ", the Draco data decodes to " + std::to_string(d.points) +
                            " points");
    // Vertex attribute elements start on 4-byte boundaries (3.6.2.4): pad each to the stride.
    const size_t esize = d.points ? d.attributes[k].size() / d.points : 0, stride = (esize + 3) / 4 * 4;
    std::vector<unsigned char> bytes(size_t(d.points) * stride, 0);
    for (size_t p = 0; p < d.points; ++p)
      std::memcpy(bytes.data() + p * stride, d.attributes[k].data() + p * esize, esize);
    a.bufferView = add_view(std::move(bytes), TINYGLTF_TARGET_ARRAY_BUFFER, stride);
    a.byteOffset = 0;
    a.sparse = tinygltf::Accessor().sparse;
    if (!a.minValues.empty() || !a.maxValues.empty() || targets[k].first == "POSITION")
      recompute_bounds(a, views.back(), stride);
  }
  if (prim.indices >= 0 || !d.indices.empty()) {
    if (prim.indices < 0) {
      tinygltf::Accessor a;
      a.type = TINYGLTF_TYPE_SCALAR;
      a.componentType =
          d.points <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      a.count = d.indices.size();
      m.accessors.push_back(a);
      prim.indices = int(m.accessors.size() - 1);
    }
    tinygltf::Accessor& a = m.accessors[size_t(prim.indices)];
    if (prim.mode == TINYGLTF_MODE_TRIANGLES && a.count != d.indices.size())
      throw input_error(file, field,
                        indexed("accessors", size_t(prim.indices)) + " (indices) has count " + std::to_string(a.count) +
                            ", the Draco data decodes to " + std::to_string(d.indices.size()) + " indices");
    const size_t csize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
    const uint64_t limit = csize == 1 ? 0xffu : csize == 2 ? 0xffffu : 0xffffffffu;
    std::vector<unsigned char> bytes(d.indices.size() * csize);
    for (size_t i = 0; i < d.indices.size(); ++i) {
      if (d.indices[i] > limit)
        throw input_error(file, field,
                          "index " + std::to_string(d.indices[i]) + " does not fit the componentType of " +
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

}  // namespace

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
      throw input_error(file, indexed("bufferViews", i),
                        "buffer " + std::to_string(bv.buffer) +
                            " has no data (a meshopt fallback buffer) and the view is not compressed");
    const std::vector<unsigned char>& b = m.buffers[size_t(bv.buffer)].data;
    if (bv.byteOffset > b.size() || bv.byteLength > b.size() - bv.byteOffset)
      throw input_error(file, indexed("bufferViews", i), "extends past the end of buffer " + std::to_string(bv.buffer));
    views[i].assign(b.begin() + std::ptrdiff_t(bv.byteOffset),
                    b.begin() + std::ptrdiff_t(bv.byteOffset + bv.byteLength));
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
    list->erase(
        std::remove_if(list->begin(), list->end(),
                       [](const std::string& s) { return s == kDraco || s == kMeshopt[0] || s == kMeshopt[1]; }),
        list->end());
  return decoded;
}

}  // namespace gltf
}  // namespace maskle
