// The rig as plain data: what the pipeline adds to a face (FaceRig) and a skinned mesh read back
// for scoring, baking and previews (SkinnedMesh). No file format here: gltf_io.h reads and writes
// them.
#pragma once
#include <string>
#include <vector>

#include <glm/gtc/type_precision.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "maskle/mesh.h"

namespace maskle {

// The rig to add to the face.
struct FaceRig {
  std::vector<std::string> joint_names;    // #J, joint 0 the root
  std::vector<int> joint_parents;          // #J, -1 for the root
  std::vector<glm::vec3> joint_positions;  // #J world space
  // Per face vertex (#V of FaceScene::mesh), up to four influences heaviest first, exact float sums
  // of 1, unused slots joint 0 weight 0 (see skin_weights.h).
  std::vector<glm::u16vec4> joints;
  std::vector<glm::vec4> weights;
};

// A skinned mesh with dense weights (for compare, bake and preview; load_skinned in gltf_io.h
// reads one from a file).
struct SkinnedMesh {
  TriMesh mesh;
  std::vector<std::string> joint_names;    // #J
  std::vector<int> joint_parents;          // #J, -1 where the parent is not a joint
  std::vector<glm::vec3> joint_positions;  // #J world space, from the joint nodes
  std::vector<float> weights;              // #V x #J, as stored (not renormalised)
  std::vector<std::string> files;          // load_skinned: the file and the external buffers and images read
};

// The rig as a skinned mesh with dense weights (#V x #J, each vertex's four influences summed into
// their joints' columns): what compare and the preview read, without a round trip through a file.
SkinnedMesh skinned_mesh(const TriMesh& mesh, const FaceRig& rig);
// The rig's weights as #V x #J floats (vertex_count rows; each vertex's four influences summed
// into their joints' columns; vertices beyond the rig's rows stay zero).
std::vector<float> dense_weights(const FaceRig& rig, size_t vertex_count);

}  // namespace maskle
