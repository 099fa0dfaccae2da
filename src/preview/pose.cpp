// Preview renderer, the rig: the frame (poses.h pose_frame: what the camera frames and how the face
// is oriented) and the posed expressions (the standard poses of poses.h, each facial joint's world
// motion carried down to the joints under it, then linear blend skinning with the stored weights).
#include "maskle/preview.h"

#include <cstdint>
#include <vector>

#include "maskle/poses.h"
#include "preview_internal.h"

namespace maskle {

namespace preview_detail {

int find_joint(const SkinnedMesh& skin, const std::string& name) {
  for (size_t j = 0; j < skin.joint_names.size(); ++j)
    if (skin.joint_names[j] == name) return int(j);
  return -1;
}

}  // namespace preview_detail

PreviewFrame preview_frame(const SkinnedMesh& skin) { return pose_frame(skin); }

std::vector<glm::vec3> posed_positions(const SkinnedMesh& skin, const PreviewFrame& frame, Expression e, float amount) {
  const size_t nj = skin.joint_names.size();
  const std::vector<JointMotion> own = expression_motions(skin, frame, e, amount);
  // Down the hierarchy (parents first, whatever the joint order): a posed joint moves by its own
  // world motion, every other joint with its parent.
  std::vector<JointMotion> world(nj);
  std::vector<uint8_t> done(nj, 0);
  for (size_t j = 0; j < nj; ++j) {
    std::vector<size_t> chain;
    size_t k = j;
    while (!done[k]) {
      chain.push_back(k);
      const int p = k < skin.joint_parents.size() ? skin.joint_parents[k] : -1;
      if (p < 0 || size_t(p) >= nj || chain.size() > nj) break;
      k = size_t(p);
    }
    for (size_t c = chain.size(); c-- > 0;) {
      const size_t q = chain[c];
      if (done[q]) continue;
      const int p = q < skin.joint_parents.size() ? skin.joint_parents[q] : -1;
      world[q] = (own[q].posed || p < 0 || size_t(p) >= nj || !done[size_t(p)]) ? own[q] : world[size_t(p)];
      done[q] = 1;
    }
  }
  return skin_positions(skin, world);
}

}  // namespace maskle
