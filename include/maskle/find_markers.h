// Automatic markers: the ten marker vertices of paper 3.2.1 found on the face by registering the
// Maskle's mask (a template face carrying the ten landmarks) rigidly, then non-rigidly, and reading
// its landmarks off the fitted mask (docs/algorithms/find-markers.md).
#pragma once
#include <array>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "maskle/markers.h"
#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"

namespace maskle {

struct MarkerSearchOptions {
  // The glTF convention is the first guess; the search then tries rotations up to this far (degrees)
  // about each axis and lets the rigid fit settle the orientation.
  float max_rotation_degrees = 20.0f;
  // The face is refused (Error(fit)) when the rigid fit of the mask is worse than these (face-size
  // units S = mouth centre to eye centre; set from the bench faces with a wide margin, see the doc).
  float max_residual = 0.09f;    // rms point-to-plane distance of the matched mask samples / S
  float max_unmatched = 0.25f;   // fraction of mask samples without a compatible face point
  float min_confidence = 0.35f;  // any marker below: refused
  bool refine = true;            // non-rigid registration after the rigid fit (off: rigid only)
  // The snap compares face normals with the registered landmark's normal, unless that normal has
  // turned from the rigidly posed template's by more than acos(this) (the registration folded the
  // mask there): then with the rigid one. The slit's markers (upper_lip_bottom, lower_lip_top)
  // always use the rigid one.
  float snap_fold_dot = 0.5f;
  // find_markers_among: the face shares a template's mesh when at least this fraction of the
  // registered mask's edges lie on face edges (MarkerSearch::coincidence; measured: 0.946-0.975 for
  // the Bento Maskle on the Ruth2 head and its warps, at most 0.39 for it on MakeHuman faces).
  float min_coincidence = 0.65f;
  // ... or shares its surface, whatever its mesh (subdivided, smoothed): the rigid fit's residual
  // and unmatched fraction at most these (measured for the Bento Maskle: 0.000 / 0.000 on the
  // Ruth2 head subdivided, 0.006 / 0.000 smoothed once; 0.014 / 0.023 decimated to 500 vertices,
  // its lips gone, left out; at least 0.039 residual on the MakeHuman faces).
  float max_shape_residual = 0.01f;
  float max_shape_unmatched = 0.03f;
  // find_markers_among tries another template only when the face's edges under the first mask are
  // within this factor of the other template's (relative to each one's face size): it bounds the
  // time a dense face spends on a coarse template (the Ruth2 head smoothed once, 6x its vertices,
  // measures 0.33 against the Bento Maskle).
  float max_edge_ratio = 4.0f;
};

struct MarkerSearch {
  MarkerIndices markers{};                       // vertex indices of the input (unwelded) face
  MarkerPoints points{};                         // their positions
  std::array<float, marker_count> confidence{};  // 0..1 per marker
  float residual = 0.0f;                         // rms point-to-plane distance / S of the rigid fit
  float unmatched = 0.0f;                        // fraction of mask samples unmatched in the rigid fit
  float scale = 1.0f;                            // mask -> face: x = scale * orientation * p + translation
  glm::mat3 orientation{1.0f};                   // the face's frame: columns left, up, front (world)
  glm::vec3 translation{0.0f};
  float face_size = 0.0f;   // S of the found markers (world units)
  uint32_t hypotheses = 0;  // rigid-fit starts tried
  // The fraction of the registered mask's edges whose ends are mutual nearest neighbours of two face
  // vertices joined by a face edge: near 1 when the face shares the template's mesh (warped or not).
  float coincidence = 0.0f;
  float face_edge = 0.0f;       // median edge length of the face under the mask / S
  uint32_t template_index = 0;  // find_markers_among: 0 the first template, i the (i-1)-th other
  // find_markers_among: the face shares the chosen template's mesh (2), only its surface (1), or
  // neither (0: the first template's result stands).
  uint32_t shares = 0;
  double seconds = 0.0;
  std::vector<std::pair<std::string, double>> counts;  // stage statistics, in order (for -v / --report)
  std::vector<std::string> warnings;
};

// Finds the ten markers on `face` (world space; normals are recomputed on the welded mesh) with the
// mask and landmarks of `maskle` as the template. Several meshes / a full body: the head is looked
// for at the top of the mesh along the up axis. Throws Error(ExitCode::fit, file, "markers",
// "no face found: ...") when no pose of the mask fits well enough, or a marker's confidence is
// below options.min_confidence, or the markers found fail check_marker_geometry.
MarkerSearch find_markers(const TriMesh& face, const Maskle& maskle, const std::string& file,
                          const MarkerSearchOptions& options = {});

// The template's median edge length (the mean at each mask vertex, tongue left out) over its face
// size S (landmarks' face_frame): what MarkerSearch::face_edge is compared with.
float template_edge_length(const Maskle& maskle);

// Another template for find_markers_among, loaded only when it is tried.
struct MarkerTemplate {
  std::string name;              // for messages and reports (e.g. its path)
  std::function<Maskle()> load;  // throws Error like load_maskle
};

// The automatic choice of the template (docs/algorithms/find-markers.md, "Which template"):
// find_markers with `first`; when the face shares neither its mesh (coincidence below
// options.min_coincidence) nor its surface (rigid residual above max_shape_residual or unmatched
// above max_shape_unmatched), or is refused, each of `others` whose edge length is within
// options.max_edge_ratio of the face's is searched too, and one whose mesh the face shares wins
// (the highest coincidence), else one whose surface it shares (the lowest residual). Otherwise the
// first template's result stands (or its refusal is thrown). MarkerSearch::template_index names the
// template used and MarkerSearch::shares how; the search's counts say how many were searched
// ("templates_searched"), each one's coincidence ("coincidence_i"), rigid residual ("residual_i"),
// edge ratio ("edge_ratio_i") and refusal ("refused_i": the template refused
// the face, or could not be loaded or searched; the latter also adds a warning). Another template
// never makes the search fail: only the first template's refusal or error is thrown.
MarkerSearch find_markers_among(const TriMesh& face, const Maskle& first, const std::vector<MarkerTemplate>& others,
                                const std::string& file, const MarkerSearchOptions& options = {});

}  // namespace maskle
