// meshoptimizer adapter: the only file of maskle that sees meshoptimizer (Debian's
// libmeshoptimizer-dev 0.18). See meshopt_decode.h; the glTF side is in decompress.cpp.
// The library asserts on bad arguments, so every argument rule is checked here first; the
// decoders themselves bound-check the data and return an error code for corrupt input.
#include "meshopt_decode.h"

#include <meshoptimizer.h>

#include "maskle/error.h"

namespace maskle {

std::vector<unsigned char> decode_meshopt(const unsigned char* data, size_t size, size_t count, size_t stride,
                                          MeshoptMode mode, MeshoptFilter filter, const std::string& file,
                                          const std::string& field) {
  const std::string s = std::to_string(stride);
  if (mode == MeshoptMode::attributes) {
    if (stride == 0 || stride % 4 != 0 || stride > 256)
      throw input_error(file, field, "byteStride " + s + " is not a multiple of 4 in 4..256 (mode ATTRIBUTES)");
  } else {
    if (stride != 2 && stride != 4)
      throw input_error(file, field, "byteStride " + s + " must be 2 or 4 for index data");
    if (filter != MeshoptFilter::none) throw input_error(file, field, "a filter is only allowed with mode ATTRIBUTES");
    if (mode == MeshoptMode::triangles && count % 3 != 0)
      throw input_error(file, field, "count " + std::to_string(count) + " is not a multiple of 3 (mode TRIANGLES)");
  }
  if (filter == MeshoptFilter::octahedral && stride != 4 && stride != 8)
    throw input_error(file, field, "byteStride " + s + " must be 4 or 8 with filter OCTAHEDRAL");
  if (filter == MeshoptFilter::quaternion && stride != 8)
    throw input_error(file, field, "byteStride " + s + " must be 8 with filter QUATERNION");

  std::vector<unsigned char> out(count * stride);
  if (count == 0) return out;
  int rc = 0;
  switch (mode) {
    case MeshoptMode::attributes:
      // 0xa0 is version 0 of the vertex codec, the only one meshoptimizer 0.18 decodes
      // (KHR_meshopt_compression also allows version 1, 0xa1).
      if (size > 0 && data[0] != 0xa0 && (data[0] & 0xf0) == 0xa0)
        throw input_error(file, field,
                          "vertex codec version " + std::to_string(data[0] & 0x0f) +
                              " is not supported (meshoptimizer 0.18 decodes version 0)");
      rc = meshopt_decodeVertexBuffer(out.data(), count, stride, data, size);
      break;
    case MeshoptMode::triangles:
      rc = meshopt_decodeIndexBuffer(out.data(), count, stride, data, size);
      break;
    case MeshoptMode::indices:
      rc = meshopt_decodeIndexSequence(out.data(), count, stride, data, size);
      break;
  }
  if (rc != 0) throw input_error(file, field, "corrupt meshopt data (the decoder returned " + std::to_string(rc) + ")");
  switch (filter) {
    case MeshoptFilter::none:
      break;
    case MeshoptFilter::octahedral:
      meshopt_decodeFilterOct(out.data(), count, stride);
      break;
    case MeshoptFilter::quaternion:
      meshopt_decodeFilterQuat(out.data(), count, stride);
      break;
    case MeshoptFilter::exponential:
      meshopt_decodeFilterExp(out.data(), count, stride);
      break;
  }
  return out;
}

}  // namespace maskle
