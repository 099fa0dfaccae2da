// meshoptimizer adapter (private to the core library; the only file that sees meshoptimizer is
// src/gltf/meshopt_decode.cpp): decodes the compressed data of an EXT_meshopt_compression /
// KHR_meshopt_compression bufferView. decompress.cpp reads the extension and places the result.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace maskle {

enum class MeshoptMode { attributes, triangles, indices };
enum class MeshoptFilter { none, octahedral, quaternion, exponential };

// Decodes `size` compressed bytes into `count` elements of `stride` bytes (the bufferView's
// contents, count * stride bytes). The stride rules of the extension are checked first
// (ATTRIBUTES: a multiple of 4 up to 256; TRIANGLES / INDICES: 2 or 4, TRIANGLES a count that is a
// multiple of 3; filters: octahedral 4 or 8, quaternion 8, exponential a multiple of 4; filters
// only with ATTRIBUTES). Throws Error(input, file, field) for a rule broken or data the codec
// refuses (corrupt, truncated, or an encoding version meshoptimizer 0.18 does not know).
std::vector<unsigned char> decode_meshopt(const unsigned char* data, size_t size, size_t count, size_t stride,
                                          MeshoptMode mode, MeshoptFilter filter, const std::string& file,
                                          const std::string& field);

}  // namespace maskle
