// The Maskle asset (paper 3.1): a low-resolution facial mask weighted for a bone rig, with its ten
// landmark vertices, its tongue and the anchors that re-create the joints on a fitted mask.
// Stored as glTF with the maskle data in extras (docs/formats.md).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/markers.h"

namespace maskle {

// A joint placed relative to one mask triangle (paper 3.3 "using the locations of the vertices of
// the Maskle"): position = barycentric point on the triangle + offset in the triangle's frame
// (e1 = unit edge v0->v1, e3 = unit normal, e2 = e3 x e1), the offset in units of the mask's face
// size (FaceFrame::size of its landmarks), so it scales with the fit.
struct JointAnchor {
  uint32_t triangle = 0;           // index into Maskle::triangles
  glm::vec3 barycentric{1, 0, 0};  // weights of the triangle's three corners
  glm::vec3 offset{0.0f};          // (e1, e2, e3) components / size
};

// The fit settings a Maskle is meant to be used with (extras.maskle.fit). Each one unset means the
// method's default; a setting given on the command line (or to the library) overrides them.
struct MaskleFitSettings {
  std::optional<int> smooth;            // weight smoothing iterations (SmoothOptions::iterations), 0..1000
  std::optional<double> smooth_radius;  // or a smoothing radius (SmoothOptions::radius, S units), (0, 10]
  std::optional<bool> one_to_one;       // RegisterOptions::one_to_one
};

struct Maskle {
  std::string name;
  std::vector<glm::vec3> positions;          // #V, the mask's own frame (face looks +Z, left +X, up +Y)
  std::vector<std::vector<uint32_t>> faces;  // #P polygons (3 or 4 corners), counter-clockwise
  std::vector<glm::uvec3> triangles;         // faces split into triangles (quad a,b,c,d -> abc, acd)
  std::vector<std::string> joint_names;      // #J, joint 0 is the root ("rest" of the face)
  std::vector<int> joint_parents;            // #J, -1 for the root
  std::vector<float> weights;                // #V x #J row-major, rows non-negative, sum 1
  MarkerIndices landmarks{};                 // the ten landmark vertices, in Marker order
  std::vector<uint32_t> tongue;              // tongue vertices: the part aimed into the mouth slit
  std::vector<JointAnchor> anchors;          // #J
  MaskleFitSettings fit;                     // settings the fit should use with this Maskle

  uint32_t vertex_count() const { return static_cast<uint32_t>(positions.size()); }
  uint32_t joint_count() const { return static_cast<uint32_t>(joint_names.size()); }
  float weight(uint32_t v, uint32_t j) const { return weights[size_t(v) * joint_count() + j]; }
};

// Splits polygon faces into triangles (fan from the first corner).
std::vector<glm::uvec3> triangulate_faces(const std::vector<std::vector<uint32_t>>& faces);

// Checks the invariants above; throws Error(input, file, field) naming the first violation
// (missing landmarks, weights of the wrong size, negative or unnormalised rows, anchors out of range).
void validate_maskle(const Maskle& maskle, const std::string& file);

// Joint position of anchor `a` on a mask with the given positions; `size` = the face size of that mask.
glm::vec3 anchor_position(const JointAnchor& a, const std::vector<glm::vec3>& positions,
                          const std::vector<glm::uvec3>& triangles, float size);
// The anchor that reproduces `joint` on the given mask: nearest triangle, barycentric of the
// closest point, offset = remainder in the triangle frame / size.
JointAnchor make_anchor(const glm::vec3& joint, const std::vector<glm::vec3>& positions,
                        const std::vector<glm::uvec3>& triangles, float size);

}  // namespace maskle
