// Weight smoothing over the face's edges (Evans et al. 2009, section 3.3: "a smoothing algorithm
// (Autodesk, 2007) that ensures even distribution of weights"): Jacobi iterations
//   w_v <- (1 - s) w_v + s * mean of w_u over the edge neighbours u of v.
// Each new row is a convex combination of normalised, non-negative rows, so rows stay normalised
// and non-negative; Jacobi (read old, write new) makes the result independent of the thread count.
#include "maskle/smooth.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <glm/geometric.hpp>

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

int smoothing_iterations_for_radius(const TriMesh& mesh, const Ball& ball, float size, const SmoothOptions& options) {
  if (!(options.radius > 0.0f) || !(size > 0.0f) || !(options.strength > 0.0f)) return 0;
  const float r2 = ball.radius * ball.radius;
  auto inside = [&](uint32_t v) {
    const glm::vec3 d = mesh.positions[v] - ball.centre;
    return glm::dot(d, d) <= r2;
  };
  double sum = 0.0;  // in mesh order: the same sum on any thread count
  size_t count = 0;
  for (const glm::uvec3& t : mesh.triangles) {
    if (!inside(t.x) || !inside(t.y) || !inside(t.z)) continue;
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 e = mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[k]];
      sum += double(glm::dot(e, e));
    }
    count += 3;
  }
  if (count == 0 || !(sum > 0.0)) return 0;
  const double h2 = sum / double(count) / (double(size) * size);  // mean squared edge length / S^2
  const double n = 2.0 * double(options.radius) * options.radius / (double(options.strength) * h2);
  return int(std::min(1e6, std::round(n)));
}

}  // namespace maskle
