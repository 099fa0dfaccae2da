// Initial placement of the Maskle on the face (paper 3.2.1).
#pragma once
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "maskle/markers.h"
#include "maskle/maskle_asset.h"

namespace maskle {

class TriangleTree;

struct PlacementOptions {
  // Move the placed mask this far in front of the face (face-size units, along the face's forward
  // axis) and further until no mask triangle touches the face: the paper's start for shrinking
  // (the paper method uses 0.3). 0, the default, leaves the mask on the face, where the
  // registration of the default method starts.
  float front_offset = 0.0f;
  float clearance = 0.02f;  // extra gap kept after the collision-free offset, face-size units
};

// x_face = scale * rotation * x_mask + translation, then the offset along -tongue_direction.
struct Placement {
  float scale = 1.0f;
  glm::mat3 rotation{1.0f};
  glm::vec3 translation{0.0f};
  glm::vec3 tongue_direction{0, 0, -1};  // beta of eq. (2): unit, world, into the face
  float offset = 0.0f;                   // world distance moved along -tongue_direction
  float landmark_rms = 0.0f;             // rms landmark-to-marker distance after the similarity / face size
  FaceFrame face_frame;                  // the face's frame from the markers
  glm::vec3 apply(const glm::vec3& p) const;
};

// Scale, orientation and translation from the ten landmark/marker pairs (least-squares similarity,
// Umeyama 1991), the tongue aimed at the mouth slit (midpoint of upper_lip_bottom and
// lower_lip_top); offset 0: the mask on the face. Throws Error(fit) on a degenerate configuration.
Placement place_on_face(const Maskle& maskle, const MarkerPoints& face_markers);

// Moves a placement on the face (offset 0) options.front_offset in front of it along
// -tongue_direction, then in steps until no mask triangle touches `face`, plus options.clearance.
// Does nothing when front_offset <= 0 or `face` is empty. Throws Error(fit) when no offset up to
// 20 face sizes more clears the face.
void move_in_front(Placement& placement, const Maskle& maskle, const TriangleTree& face,
                   const PlacementOptions& options);

// place_on_face, then move_in_front when `face` is not null. `face` may be null when
// front_offset == 0.
Placement place_maskle(const Maskle& maskle, const MarkerPoints& face_markers, const TriangleTree* face,
                       const PlacementOptions& options = {});

// The placed mask vertices.
std::vector<glm::vec3> placed_positions(const Maskle& maskle, const Placement& placement);

}  // namespace maskle
