// glTF adapter (the only file that sees tinygltf is src/gltf_io.cpp): reads faces, Maskles and
// skinned results into plain structs and writes the rigged face back, keeping everything else of
// the input (other meshes, materials, textures, names, extras) as it was.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/gtc/type_precision.hpp>
#include <glm/mat4x4.hpp>

#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"

namespace maskle {

struct FaceLoadOptions {
  std::string mesh_name;  // pick the mesh with this name; empty: the largest triangle mesh
};

// The face to rig: world-space geometry of one mesh node (all its triangle primitives
// concatenated, in primitive order), plus the opaque document it came from.
struct FaceScene {
  std::string path;
  TriMesh mesh;                        // world space; normals from the file or computed (see below)
  bool normals_from_file = false;      // false: computed as area-weighted smooth normals
  int node = -1;                       // glTF node index of the face
  int mesh_index = -1;                 // glTF mesh index of the face
  std::string mesh_name;
  glm::mat4 world{1.0f};               // world matrix of the face node
  std::vector<uint32_t> primitive_vertex_offsets;  // #primitives + 1, into mesh.positions
  std::vector<std::string> warnings;   // e.g. "several triangle meshes; picked 'face'"

  struct Document;                     // the tinygltf model, opaque here
  std::shared_ptr<Document> document;
};

// Loads a .glb or .gltf face. Throws Error(input, path, field) for a missing or unreadable file,
// a file that is not glTF, no triangle mesh (or no mesh named mesh_name), bad accessors,
// non-finite positions.
FaceScene load_face(const std::string& path, const FaceLoadOptions& options = {});

// The rig to add to the face.
struct FaceRig {
  std::vector<std::string> joint_names;  // #J, joint 0 the root
  std::vector<int> joint_parents;        // #J, -1 for the root
  std::vector<glm::vec3> joint_positions;  // #J world space
  // Per face vertex (#V of FaceScene::mesh), up to four influences heaviest first, exact float sums
  // of 1, unused slots joint 0 weight 0 (see skin_weights.h).
  std::vector<glm::u16vec4> joints;
  std::vector<glm::vec4> weights;
};

// Writes the face with the rig: joint nodes (root at the top level, translation only), a skin with
// inverse bind matrices, JOINTS_0/WEIGHTS_0 on every primitive of the face mesh. Format follows the
// extension (.glb, or .gltf with a .bin beside it). Written to a temporary file in the same
// directory and renamed. Throws Error(output, path, ...) when it cannot write.
void write_rigged_face(const FaceScene& face, const FaceRig& rig, const std::string& path);

// Writes the input unchanged through the same writer (the I/O floor of the benchmarks).
void write_unchanged(const FaceScene& face, const std::string& path);

// Loads a Maskle (.glb/.gltf): first skinned mesh node; extras as in docs/formats.md.
// Throws Error(input, path, field) when the skin, the weights or the extras are missing or bad.
Maskle load_maskle(const std::string& path);
// Writes a Maskle as .glb/.gltf (a skinned mesh whose joints sit at the anchors' positions).
void write_maskle(const Maskle& maskle, const std::string& path);

// A skinned mesh read back (for compare and bake): world positions of the first skinned mesh
// primitive set with `vertex_count` vertices (or the first skinned mesh when 0), dense weights
// summed over all JOINTS_n/WEIGHTS_n sets, joint names and world joint positions.
struct SkinnedMesh {
  TriMesh mesh;
  std::vector<std::string> joint_names;    // #J
  std::vector<int> joint_parents;          // #J, -1 where the parent is not a joint
  std::vector<glm::vec3> joint_positions;  // #J world space, from the joint nodes
  std::vector<float> weights;              // #V x #J, as stored (not renormalised)
};
SkinnedMesh load_skinned(const std::string& path, uint32_t vertex_count = 0);

}  // namespace maskle
