// Initial placement of the Maskle (Evans et al. 2009, section 3.2.1).
//
// The paper scales the mask from the distances between the ten markers, orients it to the face and
// lets the user place it in front of the face with its tongue aimed into the mouth. Here every step
// is decided from the markers: the rotation maps the mask's landmark frame onto the face's marker
// frame (FaceFrame: mouth-to-eyes up, left-right lateral), the scale is the least-squares scale of
// the landmark/marker pairs under that rotation, the translation matches the centroids and then
// puts the mask's mouth slit (midpoint of its upper_lip_bottom and lower_lip_top landmarks) on the
// face's slit across the tongue direction; finally, when PlacementOptions::front_offset > 0 (the
// paper method), the mask is moved back along the tongue direction until no triangle touches the face.
#include "maskle/placement.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "maskle/error.h"
#include "maskle/spatial.h"

namespace maskle {

glm::vec3 Placement::apply(const glm::vec3& p) const {
  return scale * (rotation * p) + translation - offset * tongue_direction;
}

static glm::mat3 frame_matrix(const FaceFrame& f) { return glm::mat3(f.x, f.y, f.z); }

static MarkerPoints landmark_points(const Maskle& m) {
  MarkerPoints p;
  for (int k = 0; k < marker_count; ++k) p[k] = m.positions[m.landmarks[k]];
  return p;
}

Placement place_on_face(const Maskle& maskle, const MarkerPoints& face_markers) {
  const MarkerPoints mask_markers = landmark_points(maskle);
  const FaceFrame ff = face_frame(face_markers);
  const FaceFrame mf = face_frame(mask_markers);
  if (!(ff.size > 0.0f) || !(mf.size > 0.0f))
    throw Error(ExitCode::fit, "", "placement", "degenerate markers or landmarks: the face size is zero");

  Placement pl;
  pl.face_frame = ff;
  pl.rotation = frame_matrix(ff) * glm::transpose(frame_matrix(mf));

  glm::vec3 cf(0.0f), cm(0.0f);
  for (int k = 0; k < marker_count; ++k) {
    cf += face_markers[k];
    cm += mask_markers[k];
  }
  cf /= float(marker_count);
  cm /= float(marker_count);
  double num = 0.0, den = 0.0;
  for (int k = 0; k < marker_count; ++k) {
    glm::vec3 a = pl.rotation * (mask_markers[k] - cm);
    num += glm::dot(glm::dvec3(face_markers[k] - cf), glm::dvec3(a));
    den += glm::dot(glm::dvec3(a), glm::dvec3(a));
  }
  if (!(den > 0.0) || !(num > 0.0))
    throw Error(ExitCode::fit, "", "placement", "the landmarks and the markers cannot be matched by a similarity");
  pl.scale = float(num / den);
  pl.translation = cf - pl.scale * (pl.rotation * cm);

  // Tongue direction (beta of eq. 2): from the mask's slit landmark toward the tongue's centroid,
  // or the mask's backward axis when it has no tongue.
  const glm::vec3 mask_slit = 0.5f * (mask_markers[upper_lip_bottom] + mask_markers[lower_lip_top]);
  glm::vec3 beta_mask = -mf.z;
  if (!maskle.tongue.empty()) {
    glm::vec3 c(0.0f);
    for (uint32_t v : maskle.tongue) c += maskle.positions[v];
    c /= float(maskle.tongue.size());
    glm::vec3 d = c - mask_slit;
    // Keep the tongue's direction only when it points into the face (behind the landmark plane).
    if (glm::length(d) > 1e-6f * mf.size && glm::dot(d, -mf.z) > 0.0f) beta_mask = glm::normalize(d);
  }
  pl.tongue_direction = glm::normalize(pl.rotation * beta_mask);

  // Aim the tongue at the face's slit: remove the offset across the tongue direction.
  const glm::vec3 face_slit = 0.5f * (face_markers[upper_lip_bottom] + face_markers[lower_lip_top]);
  glm::vec3 miss = face_slit - (pl.scale * (pl.rotation * mask_slit) + pl.translation);
  miss -= glm::dot(miss, pl.tongue_direction) * pl.tongue_direction;
  pl.translation += miss;

  double rms = 0.0;
  for (int k = 0; k < marker_count; ++k) {
    glm::vec3 d = pl.apply(mask_markers[k]) - face_markers[k];
    rms += glm::dot(d, d);
  }
  pl.landmark_rms = float(std::sqrt(rms / marker_count) / ff.size);
  return pl;
}

FaceLikeness face_likeness(const MarkerPoints& p, const Placement& placement) {
  const FaceFrame f = face_frame(p);
  FaceLikeness m;
  m.landmark_rms = placement.landmark_rms;
  float eyes_low = std::numeric_limits<float>::infinity(), mouth_high = -eyes_low;
  for (int k = 0; k < marker_count; ++k) {
    const float y = glm::dot(p[k] - f.origin, f.y) / f.size;
    if (k >= eye_left_inner)
      eyes_low = std::min(eyes_low, y);
    else
      mouth_high = std::max(mouth_high, y);
  }
  m.eye_height = eyes_low - mouth_high;
  const glm::vec3 left_eye = 0.5f * (p[eye_left_inner] + p[eye_left_outer]);
  const glm::vec3 right_eye = 0.5f * (p[eye_right_inner] + p[eye_right_outer]);
  m.mouth_eye_ratio = glm::length(p[mouth_corner_left] - p[mouth_corner_right]) / glm::length(left_eye - right_eye);
  return m;
}

void check_face_likeness(const FaceLikeness& m, const FaceCheckOptions& o, const std::string& file) {
  if (!o.enabled) return;
  auto refuse = [&](const std::string& what) {
    throw Error(ExitCode::fit, file, "markers",
                "the markers do not describe a face: " + what + " (docs/algorithms/placement.md; --force fits anyway)");
  };
  auto num = [](float v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", double(v));
    return std::string(b);
  };
  if (!(m.landmark_rms <= o.max_landmark_rms))
    refuse("the ten-marker similarity fit's residual is " + num(m.landmark_rms) + " face sizes, above the bound " +
           num(o.max_landmark_rms));
  if (!(m.eye_height >= o.min_eye_height))
    refuse("the eye markers are " + num(m.eye_height) + " face sizes above the mouth markers, below the bound " +
           num(o.min_eye_height));
  if (!(m.mouth_eye_ratio >= o.min_mouth_eye_ratio && m.mouth_eye_ratio <= o.max_mouth_eye_ratio))
    refuse("the mouth width is " + num(m.mouth_eye_ratio) + " times the distance of the eyes, outside the bounds " +
           num(o.min_mouth_eye_ratio) + " .. " + num(o.max_mouth_eye_ratio));
}

void move_in_front(Placement& pl, const Maskle& maskle, const TriangleTree& face, const PlacementOptions& options) {
  if (!(options.front_offset > 0.0f) || face.empty()) return;
  // Step back until the whole mask is clear of the face, then keep a small gap.
  const float size = pl.face_frame.size;
  const float step = 0.05f * size;
  pl.offset = options.front_offset * size;
  const float limit = pl.offset + 20.0f * size;
  for (;;) {
    bool touches = false;
    for (const glm::uvec3& t : maskle.triangles) {
      if (face.intersects_triangle(pl.apply(maskle.positions[t.x]), pl.apply(maskle.positions[t.y]),
                                   pl.apply(maskle.positions[t.z]))) {
        touches = true;
        break;
      }
    }
    if (!touches) break;
    pl.offset += step;
    if (pl.offset > limit)
      throw Error(ExitCode::fit, "", "placement",
                  "the Maskle cannot be placed in front of the face without touching it (check the markers)");
  }
  pl.offset += options.clearance * size;
}

Placement place_maskle(const Maskle& maskle, const MarkerPoints& face_markers, const TriangleTree* face,
                       const PlacementOptions& options) {
  Placement pl = place_on_face(maskle, face_markers);
  if (face != nullptr) move_in_front(pl, maskle, *face, options);
  return pl;
}

std::vector<glm::vec3> placed_positions(const Maskle& maskle, const Placement& placement) {
  std::vector<glm::vec3> out(maskle.positions.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = placement.apply(maskle.positions[i]);
  return out;
}

}  // namespace maskle
