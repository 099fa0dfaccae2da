// Draco adapter (private to the core library; the only file that sees Draco is src/gltf/draco_decode.cpp):
// decodes the compressed bufferView of a KHR_draco_mesh_compression primitive into plain arrays
// in the layout the primitive's accessors declare. decompress.cpp turns them into plain accessors.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace maskle {

// One attribute to decode: the id given for it in the extension's `attributes` map and the
// layout of the accessor that receives it.
struct DracoAttributeRequest {
  uint32_t unique_id = 0;
  int component_type = 5126;  // glTF componentType of the accessor (5120..5126)
  int components = 3;         // components per element (1 SCALAR .. 16 MAT4)
};

struct DracoMesh {
  uint32_t points = 0;            // decoded point (vertex) count
  std::vector<uint32_t> indices;  // #triangles * 3, into the points; empty for a point cloud
  // Per request: points * components values of its component_type, tightly packed, little-endian.
  // Integer attributes are converted by value; integer -> FLOAT divides by the type's maximum when
  // the Draco attribute is normalized (as glTF's normalized accessors are encoded).
  std::vector<std::vector<unsigned char>> attributes;
};

// Decodes `size` bytes of Draco data (a triangle mesh or a point cloud). Throws
// Error(input, file, field) when Draco cannot decode them, an id is not in the data, an
// attribute's component count differs from the request, or a value does not fit the type.
DracoMesh decode_draco(const unsigned char* data, size_t size, const std::vector<DracoAttributeRequest>& requests,
                       const std::string& file, const std::string& field);

}  // namespace maskle
