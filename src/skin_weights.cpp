// Finishing dense weights for glTF (after meshoptimizer gltf/mesh.cpp filterBones): drop tiny
// influences, top-k limit (hard or smooth), heaviest first, exact float sums.
#include "maskle/skin_weights.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <tbb/parallel_for.h>

namespace maskle {

void limit_skin_weights(const std::vector<float>& dense, uint32_t joint_count, std::vector<glm::u16vec4>& joints,
                        std::vector<glm::vec4>& weights, const SkinLimitOptions& options) {
  const uint32_t nj = joint_count;
  const size_t nv = nj ? dense.size() / nj : 0;
  const int k = std::clamp(options.max_influences, 1, 4);
  joints.assign(nv, glm::u16vec4(0));
  weights.assign(nv, glm::vec4(0.0f));
  std::vector<uint32_t> order(nj);
  for (size_t v = 0; v < nv; ++v) {
    const float* row = &dense[v * nj];
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return row[a] > row[b]; });
    double sum = 0.0;
    for (uint32_t j : order) sum += std::max(0.0f, row[j]);
    float w[4] = {0, 0, 0, 0};
    int used = 0;
    if (sum > 0.0) {
      // Smooth limit: subtract the first dropped weight so the kept ones fade out continuously.
      double cut = options.smooth_limit && nj > uint32_t(k) ? std::max(0.0f, row[order[k]]) / sum : 0.0;
      double kept = 0.0;
      double vals[4] = {0, 0, 0, 0};
      for (int i = 0; i < k && i < int(nj); ++i) {
        double x = std::max(0.0f, row[order[i]]) / sum - cut;
        if (x <= options.min_weight) break;
        vals[i] = x;
        kept += x;
        used = i + 1;
      }
      for (int i = 0; i < used; ++i) w[i] = float(vals[i] / kept);
    }
    if (used == 0) {
      joints[v] = glm::u16vec4(0);
      weights[v] = glm::vec4(1, 0, 0, 0);
      continue;
    }
    // Exact sum: adjust the heaviest weight until ((w0 + w1) + w2) + w3 == 1 in float.
    for (int iter = 0; iter < 64; ++iter) {
      float s = ((w[0] + w[1]) + w[2]) + w[3];
      if (s == 1.0f) break;
      w[0] = s > 1.0f ? std::nextafter(w[0], 0.0f) : std::nextafter(w[0], 2.0f);
    }
    glm::u16vec4 jj(0);
    for (int i = 0; i < used; ++i) jj[i] = uint16_t(order[i]);
    joints[v] = jj;
    weights[v] = glm::vec4(w[0], w[1], w[2], w[3]);
  }
}

void finish_skin_weights(const WeightRows& rows, uint32_t joint_count, const std::vector<uint32_t>& welded,
                         const uint32_t* row_of, std::vector<glm::u16vec4>& joints, std::vector<glm::vec4>& weights,
                         std::vector<float>* dense, const SkinLimitOptions& options) {
  const uint32_t nj = joint_count;
  const size_t nv = welded.size();
  joints.resize(nv);
  weights.resize(nv);
  if (dense) dense->assign(nv * nj, 0.0f);
  // Vertices without a row are pure root (joint 0 weight 1, which limit_skin_weights keeps as is);
  // the others are finished in blocks, in parallel (each row on its own: same result).
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 4096), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<float> block;
    std::vector<size_t> at;
    for (size_t v = r.begin(); v != r.end(); ++v) {
      const uint32_t p = row_of[welded[v]];
      if (p == MeshPart::none) {
        joints[v] = glm::u16vec4(0);
        weights[v] = glm::vec4(1, 0, 0, 0);
        if (dense) (*dense)[v * nj] = 1.0f;
        continue;
      }
      at.push_back(v);
      block.insert(block.end(), &rows[size_t(p) * nj], &rows[size_t(p) * nj] + nj);
      if (dense) std::copy_n(&rows[size_t(p) * nj], nj, &(*dense)[v * nj]);
    }
    std::vector<glm::u16vec4> jj;
    std::vector<glm::vec4> ww;
    limit_skin_weights(block, nj, jj, ww, options);
    for (size_t i = 0; i < at.size(); ++i) {
      joints[at[i]] = jj[i];
      weights[at[i]] = ww[i];
    }
  });
}

}  // namespace maskle
