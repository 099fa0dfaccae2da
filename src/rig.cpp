// The rig types as plain data (include/maskle/rig.h).
#include "maskle/rig.h"

namespace maskle {

std::vector<float> dense_weights(const FaceRig& rig, size_t vertex_count) {
  const size_t nj = rig.joint_names.size();
  std::vector<float> w(vertex_count * nj, 0.0f);
  for (size_t v = 0; v < vertex_count && v < rig.joints.size() && v < rig.weights.size(); ++v)
    for (int k = 0; k < 4; ++k) {
      const size_t j = rig.joints[v][k];
      if (j < nj) w[v * nj + j] += rig.weights[v][k];
    }
  return w;
}

SkinnedMesh skinned_mesh(const TriMesh& mesh, const FaceRig& rig) {
  SkinnedMesh s;
  s.mesh = mesh;
  s.joint_names = rig.joint_names;
  s.joint_parents = rig.joint_parents;
  s.joint_positions = rig.joint_positions;
  s.weights = dense_weights(rig, s.mesh.positions.size());
  return s;
}

}  // namespace maskle
