// Weight smoothing over the face mesh's edges (paper 3.3, last step).
#pragma once
#include <cstdint>
#include <vector>

#include "maskle/mesh.h"
#include "maskle/spatial.h"
#include "maskle/weight_rows.h"

namespace maskle {

struct SmoothOptions {
  // 0 = no smoothing, the default: the baked weights are already smooth and smoothing blurs the
  // lip borders. The paper method smooths twice.
  int iterations = 0;
  float strength = 0.5f;  // move this fraction toward the neighbour average per iteration
  // > 0: smooth to this radius instead, in face-size units S, whatever the face's resolution: the
  // fit sets `iterations` from the face's edges near the mask (smoothing_iterations_for_radius).
  float radius = 0.0f;
  // A radius never costs more than this many iterations: on a face dense enough to need more (the
  // count grows with the vertex count; at the Bento Maskle's 0.23, 51 on an 8982-vertex head) the
  // fit smooths this many, a narrower radius, and warns. Iterations cost in proportion to their number.
  int max_radius_iterations = 64;
};

// The iterations that smooth to options.radius (face-size units; size = S) on this face: each
// Jacobi iteration spreads a weight by a kernel of variance s h^2 / 2 per surface axis (h the rms
// edge length), so n iterations reach sigma^2 = n s h^2 / 2 and n = round(2 r^2 / (s h^2)), with h
// measured over the edges of the triangles whose three corners lie in `ball` (the fit passes the
// ball around the fitted mask's centroid that holds the mask). 0 when radius <= 0 or no triangle is in
// the ball; at most 10^6 (the fit then smooths at most max_radius_iterations).
int smoothing_iterations_for_radius(const TriMesh& mesh, const Ball& ball, float size, const SmoothOptions& options);

// weights: #V x joint_count, in/out. Rows stay non-negative and sum to one; rows that are
// entirely root (joint 0) and have only root neighbours do not change. Parallel and deterministic
// (Jacobi iterations: results do not depend on the thread count).
void smooth_weights(WeightRows& weights, uint32_t joint_count, const Adjacency& adjacency,
                    const SmoothOptions& options = {});

}  // namespace maskle
