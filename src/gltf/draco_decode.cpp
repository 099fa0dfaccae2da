// Draco adapter: the only file of maskle that sees Draco (Debian's libdraco-dev 1.5.5). See
// draco_decode.h; the glTF side (KHR_draco_mesh_compression) is in decompress.cpp.
#include "draco_decode.h"

#include <cstring>
#include <memory>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>
#include <draco/point_cloud/point_cloud.h>

#include "maskle/error.h"

namespace maskle {
namespace {

// Every point's value of `att` converted to OutT, into `out` (point order).
template <typename OutT>
bool convert_attribute(const draco::PointAttribute& att, uint32_t points, int components,
                       std::vector<unsigned char>& out) {
  out.resize(size_t(points) * size_t(components) * sizeof(OutT));
  std::vector<OutT> value(static_cast<size_t>(components), OutT{});
  for (uint32_t p = 0; p < points; ++p) {
    const draco::AttributeValueIndex v = att.mapped_index(draco::PointIndex(p));
    if (v.value() >= att.size()) return false;
    if (!att.ConvertValue<OutT>(v, int8_t(components), value.data())) return false;
    std::memcpy(out.data() + size_t(p) * value.size() * sizeof(OutT), value.data(), value.size() * sizeof(OutT));
  }
  return true;
}

bool convert(const draco::PointAttribute& att, uint32_t points, const DracoAttributeRequest& r,
             std::vector<unsigned char>& out) {
  switch (r.component_type) {
    case 5120:
      return convert_attribute<int8_t>(att, points, r.components, out);
    case 5121:
      return convert_attribute<uint8_t>(att, points, r.components, out);
    case 5122:
      return convert_attribute<int16_t>(att, points, r.components, out);
    case 5123:
      return convert_attribute<uint16_t>(att, points, r.components, out);
    case 5125:
      return convert_attribute<uint32_t>(att, points, r.components, out);
    case 5126:
      return convert_attribute<float>(att, points, r.components, out);
    default:
      return false;
  }
}

}  // namespace

DracoMesh decode_draco(const unsigned char* data, size_t size, const std::vector<DracoAttributeRequest>& requests,
                       const std::string& file, const std::string& field) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok()) throw input_error(file, field, "corrupt Draco data: " + type.status().error_msg_string());
  draco::Decoder decoder;
  std::unique_ptr<draco::PointCloud> cloud;
  const draco::Mesh* mesh = nullptr;
  if (type.value() == draco::TRIANGULAR_MESH) {
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) throw input_error(file, field, "corrupt Draco data: " + decoded.status().error_msg_string());
    std::unique_ptr<draco::Mesh> m = std::move(decoded).value();
    mesh = m.get();
    cloud = std::move(m);
  } else if (type.value() == draco::POINT_CLOUD) {
    auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
    if (!decoded.ok()) throw input_error(file, field, "corrupt Draco data: " + decoded.status().error_msg_string());
    cloud = std::move(decoded).value();
  } else {
    throw input_error(file, field, "corrupt Draco data: unknown geometry type");
  }
  if (!cloud) throw input_error(file, field, "corrupt Draco data: nothing decoded");

  DracoMesh out;
  out.points = cloud->num_points();
  if (mesh) {
    out.indices.reserve(size_t(mesh->num_faces()) * 3);
    for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const uint32_t i = mesh->face(f)[k].value();
        if (i >= out.points)
          throw input_error(file, field,
                            "corrupt Draco data: triangle " + std::to_string(f.value()) + " refers to point " +
                                std::to_string(i) + " of " + std::to_string(out.points));
        out.indices.push_back(i);
      }
  }
  for (const DracoAttributeRequest& r : requests) {
    const draco::PointAttribute* att = cloud->GetAttributeByUniqueId(r.unique_id);
    if (!att) throw input_error(file, field, "the Draco data has no attribute with id " + std::to_string(r.unique_id));
    if (att->num_components() != r.components)
      throw input_error(file, field,
                        "the Draco attribute " + std::to_string(r.unique_id) + " has " +
                            std::to_string(int(att->num_components())) + " components, its accessor " +
                            std::to_string(r.components));
    out.attributes.emplace_back();
    if (!convert(*att, out.points, r, out.attributes.back()))
      throw input_error(file, field,
                        "the values of Draco attribute " + std::to_string(r.unique_id) +
                            " do not fit its accessor's componentType " + std::to_string(r.component_type));
  }
  return out;
}

}  // namespace maskle
