// Bone re-creation (Evans et al. 2009, section 3.3): "given the location of a manually created
// base bone, a simple script recreates the bones of the rig, using the locations of the vertices
// of the Maskle". Each joint of the Maskle is stored as an anchor on one mask triangle
// (maskle_asset.h), so on the fitted mask it is re-created where its triangle went, with its
// offset scaled by the fitted face size.
#include "maskle/bones.h"

namespace maskle {

std::vector<glm::vec3> recreate_joints(const Maskle& maskle, const std::vector<glm::vec3>& fitted_positions,
                                       float size) {
  std::vector<glm::vec3> joints(maskle.joint_count());
  for (uint32_t j = 0; j < maskle.joint_count(); ++j)
    joints[j] = anchor_position(maskle.anchors[j], fitted_positions, maskle.triangles, size);
  return joints;
}

}  // namespace maskle
