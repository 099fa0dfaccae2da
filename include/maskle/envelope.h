// The envelope baseline (Maya / Blender envelope weights, the paper's comparison in Table 1):
// each facial bone a capsule with an inner radius (full weight) and an outer radius (zero).
#pragma once
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/mesh.h"
#include "maskle/weight_rows.h"

namespace maskle {

struct EnvelopeOptions {
  float inner_radius = 0.12f;  // face-size units
  float outer_radius = 0.40f;  // face-size units
};

// Bones are segments from joint j to tails[j] (a point for tails[j] == joints[j]); joint 0 is the
// root and takes the remainder. Returns #V x #J rows summing to 1.
WeightRows envelope_weights(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& joints,
                            const std::vector<glm::vec3>& tails, float size, const EnvelopeOptions& options = {});

}  // namespace maskle
