// Weight smoothing over the face's edges (Evans et al. 2009, section 3.3: "a smoothing algorithm
// (Autodesk, 2007) that ensures even distribution of weights"): Jacobi iterations
//   w_v <- (1 - s) w_v + s * mean of w_u over the edge neighbours u of v.
// Each new row is a convex combination of normalised, non-negative rows, so rows stay normalised
// and non-negative; Jacobi (read old, write new) makes the result independent of the thread count.
#include "maskle/smooth.h"

#include <tbb/parallel_for.h>

namespace maskle {

void smooth_weights(WeightRows& weights, uint32_t joint_count, const Adjacency& adjacency,
                    const SmoothOptions& options) {
  const uint32_t nv = uint32_t(adjacency.offsets.size()) - 1;
  const uint32_t nj = joint_count;
  if (options.iterations <= 0 || nv == 0 || nj == 0) return;
  const float s = options.strength;
  // Rows that are pure root and whose neighbours are too stay unchanged: skip them.
  auto pure_root = [&](const WeightRows& w, uint32_t v) { return w[size_t(v) * nj] == 1.0f; };
  WeightRows next(weights.size());  // every row is written in each iteration
  for (int it = 0; it < options.iterations; ++it) {
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, nv, 2048), [&](const tbb::blocked_range<uint32_t>& r) {
      std::vector<double> acc(nj);
      for (uint32_t v = r.begin(); v != r.end(); ++v) {
        const float* row = &weights[size_t(v) * nj];
        float* out = &next[size_t(v) * nj];
        uint32_t deg = adjacency.degree(v);
        bool all_root = pure_root(weights, v);
        for (uint32_t k = adjacency.offsets[v]; all_root && k < adjacency.offsets[v + 1]; ++k)
          all_root = pure_root(weights, adjacency.neighbours[k]);
        if (deg == 0 || all_root) {
          std::copy(row, row + nj, out);
          continue;
        }
        std::fill(acc.begin(), acc.end(), 0.0);
        for (uint32_t k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
          const float* nb = &weights[size_t(adjacency.neighbours[k]) * nj];
          for (uint32_t j = 0; j < nj; ++j) acc[j] += nb[j];
        }
        double sum = 0.0;
        for (uint32_t j = 0; j < nj; ++j) {
          acc[j] = (1.0 - s) * row[j] + s * acc[j] / deg;
          if (acc[j] < 0.0) acc[j] = 0.0;
          sum += acc[j];
        }
        for (uint32_t j = 0; j < nj; ++j) out[j] = float(acc[j] / sum);
      }
    });
    weights.swap(next);
  }
}

}  // namespace maskle
