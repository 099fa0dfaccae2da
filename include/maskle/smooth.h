// Weight smoothing over the face mesh's edges (paper 3.3, last step).
#pragma once
#include <cstdint>
#include <vector>

#include "maskle/mesh.h"
#include "maskle/weight_rows.h"

namespace maskle {

struct SmoothOptions {
  // 0 = no smoothing, the default: the baked weights are already smooth and smoothing blurs the
  // lip borders. The paper method smooths twice.
  int iterations = 0;
  float strength = 0.5f;  // move this fraction toward the neighbour average per iteration
};

// weights: #V x joint_count, in/out. Rows stay non-negative and sum to one; rows that are
// entirely root (joint 0) and have only root neighbours do not change. Parallel and deterministic
// (Jacobi iterations: results do not depend on the thread count).
void smooth_weights(WeightRows& weights, uint32_t joint_count, const Adjacency& adjacency,
                    const SmoothOptions& options = {});

}  // namespace maskle
