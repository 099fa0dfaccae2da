// Comparison of a result's weights with a gold-standard rig (the paper's Table 1 measure, section 4;
// the benchmark's scoring rule in MASKLE_BENCH_DIR/README.md, reproduced exactly).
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
};

// Groups both meshes' weights into rest + 7 facial bones (by joint name), renormalises rows and
// scores. Throws Error(input, result_file, "vertices") when the vertex counts differ or positions
// differ (not the same vertices in the same order).
CompareResult compare_skins(const SkinnedMesh& gold, const SkinnedMesh& result, const std::string& gold_file,
                            const std::string& result_file, const CompareOptions& options = {});

// Grouped rows (#V x 8, order rest + facial_bone_names()), renormalised.
std::vector<double> grouped_weights(const SkinnedMesh& skin);

}  // namespace maskle

namespace maskle {

// The benchmark's untruncated gold weights (MASKLE_BENCH_DIR/README.md: raw little-endian float32,
// #V rows x 8 columns rest + facial_bone_names()). Replaces gold's joints and weights with them.
// Throws Error(input, path, ...) when the size is not #V x 8.
void use_gold_weights_f32(SkinnedMesh& gold, const std::string& path);
// The untruncated gold weights to use for `gold_file`: `explicit_path` when given, else
// gold_weights.f32 in the gold file's directory when it exists, else "".
std::string gold_weights_for(const std::string& gold_file, const std::string& explicit_path = "");

}  // namespace maskle
