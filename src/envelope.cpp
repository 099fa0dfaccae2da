// The envelope baseline of Evans et al. 2009, section 4 (Autodesk 2007; Blender's envelope
// weights): each bone is a capsule around its segment; a vertex within the inner radius gets the
// bone's full weight, between inner and outer radius a smooth falloff, outside nothing. The root
// joint takes what the facial bones leave; rows with more than 1 in total are normalised.
#include "maskle/envelope.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <glm/geometric.hpp>

namespace maskle {

static float segment_distance(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 ab = b - a;
  float len2 = glm::dot(ab, ab);
  float t = len2 > 0.0f ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

WeightRows envelope_weights(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& joints,
                            const std::vector<glm::vec3>& tails, float size, const EnvelopeOptions& options) {
  const uint32_t nv = uint32_t(positions.size());
  const uint32_t nj = uint32_t(joints.size());
  WeightRows w(size_t(nv) * nj);  // every element is written below
  const float r0 = options.inner_radius * size, r1 = options.outer_radius * size;
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, nv, 4096), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t v = r.begin(); v != r.end(); ++v) {
      float* row = &w[size_t(v) * nj];
      float total = 0.0f;
      for (uint32_t j = 1; j < nj; ++j) {
        float d = segment_distance(positions[v], joints[j], tails[j]);
        float x = d <= r0 ? 1.0f : d >= r1 ? 0.0f : 1.0f - (d - r0) / (r1 - r0);
        row[j] = x * x * (3.0f - 2.0f * x);  // smoothstep falloff
        total += row[j];
      }
      if (total > 1.0f) {
        for (uint32_t j = 1; j < nj; ++j) row[j] /= total;
        row[0] = 0.0f;
      } else {
        row[0] = 1.0f - total;
      }
    }
  });
  return w;
}

}  // namespace maskle
