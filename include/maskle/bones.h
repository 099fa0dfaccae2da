// Bone re-creation on the fitted Maskle (paper 3.3): each joint follows its anchor triangle.
#pragma once
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/maskle_asset.h"

namespace maskle {

// World joint positions on the fitted mask. size: face-size unit of the fitted mask (FaceFrame::size
// of the face markers), so anchor offsets scale with the face.
std::vector<glm::vec3> recreate_joints(const Maskle& maskle, const std::vector<glm::vec3>& fitted_positions,
                                       float size);

}  // namespace maskle
