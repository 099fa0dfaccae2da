// Accessors (3.6.2): reads any accessor into doubles, whatever its component type, byteStride,
// normalization or sparse substitution, and checks that everything it reads lies inside its
// bufferView, so a bad file gives an input error instead of reading out of bounds.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "maskle/error.h"
#include "model.h"

namespace maskle {
namespace gltf {

// One component, normalized integers decoded as in 3.11 (signed: max(c / MAX, -1)).
double decode_component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      uint8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }  // FLOAT
  }
}

bool valid_component_type(int t) {
  return t == TINYGLTF_COMPONENT_TYPE_BYTE || t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
         t == TINYGLTF_COMPONENT_TYPE_SHORT || t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
         t == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT || t == TINYGLTF_COMPONENT_TYPE_FLOAT;
}

namespace {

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

}  // namespace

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
  if (a.bufferView >= 0 && size_t(a.bufferView) >= m.bufferViews.size())
    throw input_error(file, field, "bufferView " + std::to_string(a.bufferView) + " does not exist");
  if (a.bufferView >= 0 && out.count > m.bufferViews[size_t(a.bufferView)].byteLength)
    throw input_error(
        file, field,
        "count " + std::to_string(out.count) + " does not fit in bufferView " + std::to_string(a.bufferView));
  if (a.bufferView < 0 && out.count > (size_t(1) << 25) / size_t(out.components))
    throw input_error(file, field,
                      "count " + std::to_string(out.count) + " is too large for an accessor without a bufferView");
  if (a.sparse.isSparse && size_t(std::max(a.sparse.count, 0)) > out.count)
    throw input_error(file, field + ".sparse.count", "is larger than the accessor's count");
  // Every value is decoded from the bufferView below; without one the accessor is zeros (3.6.2.3).
  if (a.bufferView >= 0)
    out.values.resize(out.count * size_t(out.components));
  else
    out.values.assign(out.count * size_t(out.components), 0.0);
  auto decode_element = [&](const unsigned char* p, size_t i) {
    for (int c = 0; c < out.components; ++c)
      out.values[i * size_t(out.components) + size_t(c)] =
          decode_component(p + size_t(c) * csize, a.componentType, a.normalized);
  };
  if (a.bufferView >= 0 && out.count > 0) {
    const size_t stride_field = m.bufferViews[size_t(a.bufferView)].byteStride;
    if (stride_field != 0 && stride_field < esize)
      throw input_error(file, field,
                        "byteStride of bufferView " + std::to_string(a.bufferView) + " is smaller than an element");
    const size_t stride = stride_field != 0 ? stride_field : esize;
    const unsigned char* base =
        view_bytes(m, a.bufferView, a.byteOffset, stride * (out.count - 1) + esize, file, field);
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

std::vector<int> rewrite_bounds(Model& m, const std::string& file) {
  std::vector<bool> required(m.accessors.size(), false);
  auto require = [&](const std::map<std::string, int>& attributes) {
    const auto it = attributes.find("POSITION");
    if (it != attributes.end() && it->second >= 0 && size_t(it->second) < required.size())
      required[size_t(it->second)] = true;
  };
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives) {
      require(p.attributes);
      for (const std::map<std::string, int>& t : p.targets) require(t);
    }
  std::vector<int> changed;
  for (size_t i = 0; i < m.accessors.size(); ++i) {
    tinygltf::Accessor& a = m.accessors[i];
    if (!required[i] && a.minValues.empty() && a.maxValues.empty()) continue;
    if (a.count == 0 || !valid_component_type(a.componentType) ||
        tinygltf::GetNumComponentsInType(uint32_t(a.type)) <= 0)
      continue;
    // Matrices of 1- and 2-byte components have padded columns (3.6.2.4), which read_accessor
    // does not skip; their bounds are left as declared.
    const bool matrix = a.type == TINYGLTF_TYPE_MAT2 || a.type == TINYGLTF_TYPE_MAT3 || a.type == TINYGLTF_TYPE_MAT4;
    if (matrix && tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)) < 4) continue;
    // The bounds are of the stored values: `normalized` does not apply to them.
    const bool normalized = a.normalized;
    a.normalized = false;
    AccessorValues v;
    try {
      v = read_accessor(m, int(i), {a.type}, file);
    } catch (...) {
      a.normalized = normalized;
      throw;
    }
    a.normalized = normalized;
    std::vector<double> lo(size_t(v.components)), hi(size_t(v.components));
    for (int c = 0; c < v.components; ++c) lo[size_t(c)] = hi[size_t(c)] = v.at(0, c);
    for (size_t e = 0; e < v.count; ++e)
      for (int c = 0; c < v.components; ++c) {
        const double x = v.at(e, c);
        if (!std::isfinite(x))
          throw input_error(file, indexed("accessors", i), "non-finite value at element " + std::to_string(e));
        lo[size_t(c)] = std::min(lo[size_t(c)], x);
        hi[size_t(c)] = std::max(hi[size_t(c)], x);
      }
    // Declared bounds of float components that round to the same float are the same bounds (the
    // JSON's decimals need not be the float's shortest form): those are kept as written.
    const bool floats = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    auto same = [&](const std::vector<double>& declared, const std::vector<double>& actual) {
      if (declared.size() != actual.size()) return false;
      for (size_t c = 0; c < actual.size(); ++c)
        if (floats ? float(declared[c]) != float(actual[c]) : declared[c] != actual[c]) return false;
      return true;
    };
    if (same(a.minValues, lo) && same(a.maxValues, hi)) continue;
    changed.push_back(int(i));
    a.minValues = std::move(lo);
    a.maxValues = std::move(hi);
  }
  return changed;
}

}  // namespace gltf
}  // namespace maskle
