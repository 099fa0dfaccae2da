// glTF adapter (only the files of src/gltf/ see tinygltf): reads faces, Maskles and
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
#include "maskle/rig.h"

namespace maskle {

struct FaceLoadOptions {
  std::string mesh_name;       // pick the mesh with this name (its first node in scene order)
  std::string node_name = {};  // or the node with this name (not both); both empty: the largest triangle mesh
};

// The face to rig: world-space geometry of one mesh node (all its triangle primitives
// concatenated, in primitive order), plus the opaque document it came from.
struct FaceScene {
  std::string path;
  TriMesh mesh;                    // world space; normals from the file or computed (see below)
  bool normals_from_file = false;  // false: computed as area-weighted smooth normals
  // The file's normals that were zero, not of unit length or not finite, recomputed (area-weighted)
  // in the document before reading: the output carries the recomputed ones (see load_face).
  uint32_t normals_recomputed = 0;
  int node = -1;        // glTF node index of the face
  int mesh_index = -1;  // glTF mesh index of the face
  std::string mesh_name;
  glm::mat4 world{1.0f};                           // world matrix of the face node
  std::vector<uint32_t> primitive_vertex_offsets;  // #primitives + 1, into mesh.positions
  std::vector<std::string> warnings;               // e.g. "several triangle meshes; picked 'face'"
  std::vector<std::string> files;  // the file and the external buffers and images read (none from memory)
  // A face that already has a skin (a character rigged for the body): its skin index, -1 when
  // none, and the names of its joints. The geometry is then the skin's rest pose.
  int skin = -1;
  std::vector<std::string> skin_joint_names;

  struct Document;  // the tinygltf model, opaque here
  std::shared_ptr<Document> document;
};

// Loads a .glb or .gltf face. Throws Error(input, path, field) for a missing or unreadable file,
// a file that is not glTF 2.0, no triangle mesh (or no mesh named mesh_name), bad accessors,
// non-finite positions. The file's own repairable problems are repaired in the document, with a
// warning each: unusable NORMAL values of any mesh are recomputed from their triangles, and
// accessors' min/max are rewritten from their data; problems without a repair (a normal with no
// triangle to recompute it from, a material needing tangents the primitive lacks, a non-finite
// value under declared bounds) are an input error.
FaceScene load_face(const std::string& path, const FaceLoadOptions& options = {});
// The same from the bytes of a .glb or .gltf held in memory; `name` names it in errors. URIs
// other than data URIs (external .bin, images) are an input error: nothing is read from disk.
FaceScene load_face_from_memory(const std::string& bytes, const std::string& name, const FaceLoadOptions& options = {});

// What to do when the face's skin already has joints named like the rig's (a face that maskle
// rigged before, or a body skin with its own `jaw`).
enum class ExistingJoints {
  replace,  // replace them (replace_existing_joints below)
  error,    // Error(input, face path, nodes[n]) naming the first such joint
};

// Makes `face` ready for a rig whose joints are named `rig_joint_names` (the Maskle's, its root
// "rest" included). Every joint of the face's skin with one of those names is replaced: its
// weight, on every mesh skinned by that skin, returns to its nearest ancestor joint of the skin
// that has none of those names; it leaves the skin, and leaves the node tree unless an animation
// or another skin uses it or it holds a mesh or camera (its other children then hang under its
// parent, world transforms kept). A skin left with no joints is removed: the face is then
// rigged as one without a skin, its bind-pose geometry (mesh space) read with the node's own
// transform cleared (skinning ignored it). The geometry, skin and skin_joint_names of `face` are
// read again from the changed document, a warning names what was replaced, and the names are
// returned (empty: nothing to replace, `face` unchanged). Throws Error(input, face path, nodes[n])
// in `error` mode, or when a replaced joint has no such ancestor while other joints stay.
std::vector<std::string> replace_existing_joints(FaceScene& face, const std::vector<std::string>& rig_joint_names,
                                                 ExistingJoints mode = ExistingJoints::replace);

// Writes the face with the rig: joint nodes (root at the top level, translation only), a skin with
// inverse bind matrices, JOINTS_0/WEIGHTS_0 on every primitive of the face mesh. Format follows the
// extension (.glb, or .gltf with a .bin beside it). Written to a temporary file in the same
// directory and renamed. Throws Error(output, path, ...) when it cannot write.
void write_rigged_face(const FaceScene& face, const FaceRig& rig, const std::string& path);

struct RigWriteOptions {
  // A face that already has a skin (FaceScene::skin >= 0) keeps its joints and weights; the
  // facial joints are added under this joint of that skin (the Maskle's root joint becomes it)
  // and the facial weights are carved out of its share: facial joint j gets w_parent * f_j, the
  // parent keeps w_parent * (1 - sum f), other joints are unchanged. A vertex keeps at most 4
  // influences per JOINTS/WEIGHTS set it had; facial influences that do not fit are dropped
  // (lightest first) and their weight returns to the parent. Empty: the joint with the largest
  // sum over the vertices of (its weight x the vertex's facial weight). Given for a face without
  // a skin: Error(usage).
  std::string parent_joint;
  // Rigid bindings: every scene node using the mesh named `first` (eyeballs, teeth, tongue)
  // becomes a child of the joint named `second` (a facial joint or one of the existing skin),
  // its world transform unchanged. Error(usage) for an unknown mesh or joint, the face mesh, a
  // skinned mesh, or a joint inside that mesh's node.
  std::vector<std::pair<std::string, std::string>> bind;
};
struct RigWriteReport {
  std::string parent_joint;       // the joint the facial joints went under (existing skin only)
  size_t dropped_influences = 0;  // facial influences dropped for want of a slot
  std::vector<std::string> warnings;
};
// The checks of `options` that need only the names (done again by write_rigged_face): lets the
// CLI refuse a bad --parent-joint or --bind before fitting. Throws Error(usage) as described above,
// and for a parent joint named like a rig joint; Error(input) when the face's skin has a joint
// named like a rig joint (replace_existing_joints was not called).
void check_rig_write_options(const FaceScene& face, const std::vector<std::string>& rig_joint_names,
                             const RigWriteOptions& options);
// write_rigged_face with options; the 3-argument form uses the defaults.
RigWriteReport write_rigged_face(const FaceScene& face, const FaceRig& rig, const std::string& path,
                                 const RigWriteOptions& options);

// The files the writers write for `path`: the path itself and, for a .gltf, the <stem>.bin beside
// it. Error(usage) for a path that does not end in .glb or .gltf (any case), so that a command can
// refuse it before any work.
std::vector<std::string> output_files(const std::string& path);
// Refuses with Error(usage, path, field) an output that is one of `inputs` or, for a glTF output
// (`gltf`), whose .bin is (and, by output_files, a glTF output that is not .glb or .gltf).
void refuse_output_over_inputs(const std::string& path, bool gltf, const std::vector<std::string>& inputs,
                               const std::string& field);

// Writes the input unchanged through the same writer (the I/O floor of the benchmarks).
void write_unchanged(const FaceScene& face, const std::string& path);

// Loads a Maskle (.glb/.gltf): first skinned mesh node; extras as in docs/formats.md.
// Throws Error(input, path, field) when the skin, the weights or the extras are missing or bad.
Maskle load_maskle(const std::string& path);
// The same from bytes in memory (data URIs only, as load_face_from_memory).
Maskle load_maskle_from_memory(const std::string& bytes, const std::string& name);
// Writes a Maskle as .glb/.gltf (a skinned mesh whose joints sit at the anchors' positions).
void write_maskle(const Maskle& maskle, const std::string& path);

// A skinned mesh read back (for compare and bake): world positions of the first skinned mesh
// primitive set with `vertex_count` vertices (or the first skinned mesh when 0), dense weights
// summed over all JOINTS_n/WEIGHTS_n sets, joint names and world joint positions.
SkinnedMesh load_skinned(const std::string& path, uint32_t vertex_count = 0);

}  // namespace maskle
