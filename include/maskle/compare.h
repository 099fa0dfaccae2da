// Comparison of a result's weights with a gold-standard rig (the paper's Table 1 measure, section 4;
// the benchmark's scoring rule in MASKLE_BENCH_DIR/README.md, reproduced exactly), and of how the
// vertices move in the standard poses (poses.h): the deformation error, in millimetres.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "maskle/rig.h"

namespace maskle {

// The seven facial bones of the paper's rig; every other joint counts as "rest".
const std::vector<std::string>& facial_bone_names();

struct CompareOptions {
  float threshold = 0.01f;  // scored set: vertices where gold or result has a facial weight above this
};

struct BoneScore {
  std::string name;
  double mean_percent = 0.0;  // mean |gold - result| over the scored set, x 100
  double max_abs = 0.0;       // largest |gold - result| (0..1)
};

// Distances between the gold's and the result's vertices posed alike, over the scored set: in
// millimetres (glTF units are metres) and in % of the face size (PoseFrame::size of the gold).
// p95: the nearest-rank 95th percentile (the ceil(0.95 n)-th smallest).
struct Deformation {
  double mean_mm = 0.0, p95_mm = 0.0, max_mm = 0.0;
  double mean_pct = 0.0, p95_pct = 0.0, max_pct = 0.0;
};

struct PoseDeformation {
  std::string pose;  // "jaw_open", "lip_corners_up", "brows_raised", "lips_apart"
  Deformation error;
};

struct CompareResult {
  std::vector<BoneScore> bones;     // the seven facial bones, in facial_bone_names() order
  double mean_percent = 0.0;        // mean of the seven: the paper's figure
  double rest_percent = 0.0;        // the rest group's mean error
  double max_abs = 0.0;             // worst vertex's largest facial-bone difference
  uint32_t worst_vertex = 0;        // its index
  double dominant_agreement = 0.0;  // share of scored vertices whose argmax over the 8 groups agrees
  uint32_t scored = 0;              // |M|
  uint32_t vertices = 0;
  std::vector<std::string> missing_joints;  // facial names the result lacks
  // The deformation error: per standard pose, and over all four (mean: of the four poses' means;
  // p95 and max: over every pose's scored vertices together).
  Deformation deformation;
  std::vector<PoseDeformation> poses;  // standard_expressions() order
  double face_size_mm = 0.0;           // PoseFrame::size() of the gold, x 1000
};

// Groups both meshes' weights into rest + 7 facial bones (by joint name), renormalises rows and
// scores. The deformation error poses both rigs with the standard poses of poses.h in the gold's
// frame (pose_frame(gold): the same world-space motions for both), each joint alone (not composed
// down the hierarchy), each rig about its own joint positions, and measures per scored vertex
// |(gold posed - gold rest) - (result posed - result rest)|. Throws Error(input, result_file, "vertices") when the
// vertex counts differ or positions differ (not the same vertices in the same order).
CompareResult compare_skins(const SkinnedMesh& gold, const SkinnedMesh& result, const std::string& gold_file,
                            const std::string& result_file, const CompareOptions& options = {});

// Grouped rows (#V x 8, order rest + facial_bone_names()), renormalised.
std::vector<double> grouped_weights(const SkinnedMesh& skin);

}  // namespace maskle

namespace maskle {

// The benchmark's untruncated gold weights (MASKLE_BENCH_DIR/README.md: raw little-endian float32,
// #V rows x 8 columns rest + facial_bone_names()). Replaces gold's joints and weights with them,
// keeping the gold's own position of each facial joint (the first joint of that name). Throws
// Error(input, path, ...) when the size is not #V x 8, Error(input, path, "skins") when a column
// weights a vertex and the gold has no joint of its name.
void use_gold_weights_f32(SkinnedMesh& gold, const std::string& path);
// The untruncated gold weights to use for `gold_file`: `explicit_path` when given, else
// gold_weights.f32 in the gold file's directory when it exists, else "".
std::string gold_weights_for(const std::string& gold_file, const std::string& explicit_path = "");

}  // namespace maskle
