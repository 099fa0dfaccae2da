// Non-rigid final fit of the placed Maskle to the face (the default method; an extension of the
// active surface of paper 3.2.2 where the constant tongue force is replaced by the pull toward the
// closest face point with a compatible normal, and the markers pin their landmarks).
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "maskle/markers.h"
#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"

namespace maskle {

class TriangleTree;
class PointTree;

struct RegisterOptions {
  int iterations = 30;           // closest-point / smooth-displacement rounds
  float stiffness = 1e5f;        // bi-Laplacian regularisation of the displacement field, first round
  float stiffness_decay = 0.7f;  // multiplied each round: stiff (nearly affine) first, then follow the face
  float max_distance = 0.15f;    // closest points farther than this (face-size units) are ignored
  float min_normal_dot = 0.5f;   // closest points whose normal disagrees more are ignored
  float marker_weight = 100.0f;  // weight of the landmark = marker constraints
  // The pin's weight in round r is max(marker_floor, marker_weight * marker_decay^r): 1 keeps the
  // landmarks pinned to the markers in every round; below 1 the face's features take over.
  float marker_decay = 1.0f;
  float marker_floor = 0.0f;
  // Feature-aware matching: > 0 matches each mask vertex to the face vertex (among its
  // `neighbours` nearest) minimising |x - q|^2 + (normal_weight * S)^2 |n_x - n_q|^2, so creases
  // (lip borders, nose wings, the chin fold) meet their like; 0 = plain closest surface point.
  float normal_weight = 0.3f;
  uint32_t neighbours = 16;
  // Rounds (from the first) that use feature-aware matching; later rounds use the closest surface
  // point. Fewer rounds help re-meshed coarse faces and hurt MakeHuman-topology ones (measured in
  // docs/algorithms/register.md), so the default keeps matching in every round.
  int feature_rounds = 30;
  // One mask vertex per face vertex: when several mask vertices pick the same face vertex in a
  // feature-aware round, the one it matches best (lowest cost; the lowest index at a tie) keeps it
  // as its target, and the others are pulled only along that vertex's normal, onto its tangent
  // plane (free to slide). Otherwise a face coarser than the mask, or a chin longer than the
  // mask's, draws clusters of mask vertices onto single face vertices (docs/algorithms/register.md).
  bool one_to_one = true;
};

// Markers as a hint: how far a marker may be from where the face's features put its landmark.
// Set on the bench faces (docs/algorithms/register.md): a precise click stays within 0.035 S of
// its settled landmark, one two rings of neighbours off is mostly farther.
struct MarkerHintOptions {
  float tolerance = 0.04f;  // face-size units S; 0 = the markers are used as given
  float decay = 0.7f;       // the settling registration's marker_decay
  float floor = 1.0f;       // and its marker_floor (1 = a matched vertex's weight)
};

struct RegisterStats {
  int iterations = 0;
  uint32_t matched = 0;  // mask vertices matched in the last round
  // Mean distance (face-size units) from the matched mask vertices to their targets (the face
  // vertex of feature-aware matching, or the closest surface point) in the first round, before
  // any motion, and with the last round's matching once more after the last solve.
  float match_distance_before = 0;
  float match_distance_after = 0;
};

// Whether registration with these options queries the face's triangle tree (closest-point
// rounds: feature-aware matching off, or more rounds than feature_rounds). The default does not.
bool uses_face_tree(const RegisterOptions& options);

// The face vertices that feature-aware matching picks from: those of the triangles touching a
// sphere around the placed mask (grown by the matching distance), with their normals and a
// kD-tree. A registration builds them from its start positions; a run that registers twice from
// the same placed mask (settle_markers, then the registration) builds them once and passes them.
struct MatchSamples {
  std::vector<glm::vec3> positions, normals;
  std::shared_ptr<const PointTree> tree;  // null when feature-aware matching is off or nothing is near
};
MatchSamples match_samples(const TriMesh& face, const std::vector<glm::vec3>& placed, float size,
                           const RegisterOptions& options);

// positions: the placed mask (in/out), in world space. face: the welded face mesh with normals.
// face_tree: the face's triangles; may be null when !uses_face_tree(options). samples: as
// match_samples(face, positions, size, options) gives them, or null to build them here.
RegisterStats register_maskle(std::vector<glm::vec3>& positions, const Maskle& maskle, const MarkerPoints& face_markers,
                              const TriMesh& face, const TriangleTree* face_tree, float size,
                              const RegisterOptions& options = {}, const MatchSamples* samples = nullptr);

// Settles the markers: registers a copy of the placed mask (`placed`) with the pin fading
// (marker_decay = hint.decay, marker_floor = hint.floor, the rest as `options`), then moves every
// marker that is farther than hint.tolerance * size from its registered landmark onto the
// landmark. Returns the settled markers; *moved (if not null) counts the markers moved.
MarkerPoints settle_markers(std::vector<glm::vec3> placed, const Maskle& maskle, const MarkerPoints& face_markers,
                            const TriMesh& face, const TriangleTree* face_tree, float size,
                            const RegisterOptions& options, const MarkerHintOptions& hint, uint32_t* moved = nullptr,
                            const MatchSamples* samples = nullptr);

}  // namespace maskle
