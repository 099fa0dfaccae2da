// Weight transfer from the fitted Maskle to the face (paper 3.3): a bidirectional ray along each
// face vertex normal onto the mask, interpolation of the hit face's vertex weights.
#pragma once
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"
#include "maskle/spatial.h"
#include "maskle/weight_rows.h"

namespace maskle {

class RayCaster;

enum class Interpolation {
  shepard,      // inverse-distance weighting of the hit face's corners (paper 3.3, Amidror 2002)
  barycentric,  // barycentric coordinates of the hit in its triangle
};

struct TransferOptions {
  Interpolation interpolation = Interpolation::barycentric;
  float shepard_power = 2.0f;
  // Only vertices inside the mask's bounding sphere (centre of its bounds, radius to the farthest
  // vertex) times this factor are considered (paper: "the largest possible circumsphere").
  float sphere_scale = 1.0f;
  float max_distance = 0.1f;    // rays longer than this (face-size units) miss; 0 = unbounded
  float min_normal_dot = 0.5f;  // hits whose mask normal disagrees more with the vertex normal miss
  // Robust additions (off for the paper method): a closest-point fallback for vertices whose ray
  // missed, gated by fallback_distance and min_normal_dot, and a harmonic inpainting of vertices
  // near the mask (within inpaint_distance) that are still unmatched.
  bool closest_fallback = true;
  float fallback_distance = 0.3f;  // face-size units
  bool inpaint = true;
  float inpaint_distance = 0.15f;  // face-size units
};

// The mask's bounding sphere (centre of its bounds, radius to the farthest vertex) scaled by
// options.sphere_scale: transfer_weights leaves the face vertices farther from its centre than its
// radius on the root without casting a ray.
Ball transfer_sphere(const std::vector<glm::vec3>& mask_positions, const TransferOptions& options);

struct TransferStats {
  uint32_t vertices = 0;    // face vertices
  uint32_t candidates = 0;  // inside the bounding sphere
  uint32_t ray_hits = 0;
  uint32_t fallback_hits = 0;
  uint32_t inpainted = 0;
  uint32_t unweighted = 0;  // left on the root joint
};

// Returns #V x #J weights for the face vertices (rows sum to 1; unmatched rows = root joint).
// face: welded mesh with unit normals. mask_positions/mask_rays/mask_tree: the fitted mask.
WeightRows transfer_weights(const TriMesh& face, const Maskle& maskle, const std::vector<glm::vec3>& mask_positions,
                            const RayCaster& mask_rays, const TriangleTree& mask_tree, float size,
                            const TransferOptions& options, TransferStats* stats = nullptr);

}  // namespace maskle
