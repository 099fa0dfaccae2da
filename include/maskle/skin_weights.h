// Finishing dense weights into glTF JOINTS_0/WEIGHTS_0 (after meshoptimizer gltf/mesh.cpp
// filterBones, as gltfpack does).
#pragma once
#include <cstdint>
#include <vector>

#include <glm/gtc/type_precision.hpp>
#include <glm/vec4.hpp>

#include "maskle/mesh.h"
#include "maskle/weight_rows.h"

namespace maskle {

struct SkinLimitOptions {
  int max_influences = 4;
  float min_weight = 1e-4f;  // influences below this are dropped before the limit
  // Smooth top-k limit (subtract the (k+1)-th weight, clip, renormalise: no crease where the set of
  // kept joints changes) instead of the hard cut. Off by default: the hard cut stays closer to the
  // unpruned weights (docs/algorithms/skin-weights.md).
  bool smooth_limit = false;
};

// dense: #V x joint_count. Keeps the heaviest max_influences (<= 4), renormalised, heaviest first, ties by joint index,
// unused slots joint 0 weight 0, float sums of exactly 1 ((w0 + w1) + w2) + w3 == 1.0f. Rows that are all zero become
// joint 0 weight 1.
void limit_skin_weights(const std::vector<float>& dense, uint32_t joint_count, std::vector<glm::u16vec4>& joints,
                        std::vector<glm::vec4>& weights, const SkinLimitOptions& options = {});

// The skin of #V vertices whose dense rows were computed on a part of them: welded (#V, Weld::rep)
// maps each vertex to its welded id, row_of (a MeshPart::index) each welded id to its row of
// `rows` (#rows x joint_count) or MeshPart::none. Vertex v takes that row limited as
// limit_skin_weights does, or joint 0 weight 1 without a row. Fills joints and weights (#V each)
// and, when `dense` is not null, *dense (#V x joint_count: the rows before limiting). Parallel;
// the result does not depend on the thread count.
void finish_skin_weights(const WeightRows& rows, uint32_t joint_count, const std::vector<uint32_t>& welded,
                         const uint32_t* row_of, std::vector<glm::u16vec4>& joints, std::vector<glm::vec4>& weights,
                         std::vector<float>* dense, const SkinLimitOptions& options = {});

}  // namespace maskle
