// The ten marker vertices the user picks on the face (paper 3.2.1) and their checks.
// File format (docs/formats.md): {"markers": {"mouth_corner_left": i, ...}}, 0-based vertex indices.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace maskle {

enum Marker : int {
  mouth_corner_left = 0,
  mouth_corner_right,
  upper_lip_top,
  upper_lip_bottom,
  lower_lip_top,
  lower_lip_bottom,
  eye_left_inner,
  eye_left_outer,
  eye_right_inner,
  eye_right_outer,
  marker_count
};

// The JSON key of each marker, in Marker order.
const std::array<const char*, marker_count>& marker_names();

using MarkerIndices = std::array<uint32_t, marker_count>;
using MarkerPoints = std::array<glm::vec3, marker_count>;

// Parses a markers JSON text. `file` names the source in errors. Throws Error(input) for JSON
// syntax errors, a missing "markers" object, missing, extra or duplicated names, values that are
// not non-negative integers, and indices >= vertex_count.
MarkerIndices parse_markers(const std::string& json_text, uint32_t vertex_count, const std::string& file);
MarkerIndices load_markers(const std::string& path, uint32_t vertex_count);
std::string markers_to_json(const MarkerIndices& markers);

// Geometric checks on marker positions (world space): throws Error(input, file, "markers") when
// the markers are degenerate (coincident, collinear) or swapped left/right (the left markers must
// lie on the character's left, given the face's forward direction from the face normals).
void check_marker_geometry(const MarkerPoints& points, const glm::vec3& face_forward, const std::string& file);

// The face's forward direction for check_marker_geometry, from the surface rather than from the
// marker vertices alone: the area-weighted normal (sum of triangle cross products, so winding
// decides) of the triangles whose centroid lies within one face size S of the markers' centroid.
// A marker clicked a few millimetres off, inside the mouth or at a lid's inner side, does not turn
// it; only the labels decide left from right. Zero when no triangle is that near.
glm::vec3 face_forward(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                       const MarkerPoints& points);

// The face frame from the markers (paper 3.2.1): origin at the mouth centre, x toward the
// character's left, y up (mouth to eyes), z forward (out of the face). `size` is the face-size
// unit S used by every threshold: the distance from the mouth centre to the eye centre.
struct FaceFrame {
  glm::vec3 origin{0.0f}, x{1, 0, 0}, y{0, 1, 0}, z{0, 0, 1};
  float size = 1.0f;
};
FaceFrame face_frame(const MarkerPoints& points);

}  // namespace maskle
