// The rig types as plain data (include/maskle/rig.h).
#include "maskle/rig.h"

namespace maskle {

SkinnedMesh skinned_mesh(const TriMesh& mesh, const FaceRig& rig) {
  SkinnedMesh s;
  s.mesh = mesh;
  s.joint_names = rig.joint_names;
  s.joint_parents = rig.joint_parents;
  s.joint_positions = rig.joint_positions;
  const size_t nj = s.joint_names.size(), nv = s.mesh.positions.size();
  s.weights.assign(nv * nj, 0.0f);
  for (size_t v = 0; v < nv && v < rig.joints.size() && v < rig.weights.size(); ++v)
    for (int k = 0; k < 4; ++k) {
      const size_t j = rig.joints[v][k];
      if (j < nj) s.weights[v * nj + j] += rig.weights[v][k];
    }
  return s;
}

}  // namespace maskle
