// Initial placement of the Maskle on the face (paper 3.2.1).
#pragma once
#include <string>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "maskle/markers.h"
#include "maskle/maskle_asset.h"

namespace maskle {

class TriangleTree;

// The bounds of the check that the markers describe a face (check_face_likeness), in face-size
// units S where they are distances. Set from the benchmark faces and the examples with a wide
// margin; the measured values are in docs/algorithms/placement.md.
struct FaceCheckOptions {
  bool enabled = true;            // false (--force): fit whatever the markers look like
  float max_landmark_rms = 0.5f;  // the ten-marker similarity fit's residual (Placement::landmark_rms)
  float min_eye_height = 0.3f;    // the lowest eye marker above the highest mouth marker (face frame y)
  float min_mouth_eye_ratio = 0.3f, max_mouth_eye_ratio = 2.0f;  // mouth width / distance of the eye centres
};

struct PlacementOptions {
  // Move the placed mask this far in front of the face (face-size units, along the face's forward
  // axis) and further until no mask triangle touches the face: the paper's start for shrinking
  // (the paper method uses 0.3). 0, the default, leaves the mask on the face, where the
  // registration of the default method starts.
  float front_offset = 0.0f;
  float clearance = 0.02f;  // extra gap kept after the collision-free offset, face-size units
  FaceCheckOptions face_check;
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

// How face-like ten markers are: the residual of the template's similarity fit to them and two
// measures of their arrangement in the face frame (FaceFrame: y from the mouth to the eyes).
struct FaceLikeness {
  float landmark_rms = 0.0f;     // Placement::landmark_rms, face sizes
  float eye_height = 0.0f;       // min y of the four eye markers - max y of the six mouth markers, face sizes
  float mouth_eye_ratio = 0.0f;  // |mouth_corner_left - mouth_corner_right| / |left eye centre - right eye centre|
};
FaceLikeness face_likeness(const MarkerPoints& face_markers, const Placement& placement);
// Throws Error(fit, file, "markers") naming the first measure outside its bound ("the markers do
// not describe a face: ...") unless options.enabled is false.
void check_face_likeness(const FaceLikeness& measures, const FaceCheckOptions& options, const std::string& file);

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
