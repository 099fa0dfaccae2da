// Preview contact sheets: a CPU ray-cast renderer (Embree through RayCaster, one primary
// ray per pixel, orthographic camera, Lambert + ambient) that shows a rigged face shaded, one weight
// heatmap per facial bone, the fitted Maskle drawn over the face, posed expressions (linear blend
// skinning of the re-created bones) and, with a gold rig, gold vs result heatmaps, a per-vertex error
// map and a weight profile along a vertical line through the lips (the paper's Figure 3). Written as
// PNG (stb_image_write is seen only by src/preview/raster.cpp). Images are byte-identical across runs and
// thread counts: each pixel is computed from its own ray only, rows in parallel.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/gtc/type_precision.hpp>
#include <glm/vec3.hpp>

#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/maskle_asset.h"
#include "maskle/poses.h"

namespace maskle {

// 8-bit RGB, rows top to bottom, (0, 0) the top-left pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width * height * 3
  Image() = default;
  Image(int w, int h, glm::u8vec3 fill = glm::u8vec3(0));
  glm::u8vec3 at(int x, int y) const;     // x in [0, width), y in [0, height)
  void set(int x, int y, glm::u8vec3 c);  // ignored outside the image
};

enum class Colormap { viridis, magma };
// The colour of t (clamped to [0, 1]) on the map: viridis(0) = (68, 1, 84), viridis(1) = (253, 231, 37);
// luminance increases with t on both maps.
glm::u8vec3 colormap(float t, Colormap map);

enum class PreviewView { front, three_quarter };  // three-quarter: turned 35 degrees toward the character's left

// What the camera frames and how the face is oriented: the frame of the standard poses
// (poses.h pose_frame); the rays start outside scene_diagonal.
using PreviewFrame = PoseFrame;
PreviewFrame preview_frame(const SkinnedMesh& skin);

// Vertex positions after moving the bones: each facial joint the expression names gets its world
// motion of poses.h expression_motions (jaw open: the jaw and the lower lip 14 degrees about `left`
// through the jaw joint; lip corners: up and out by 0.05 and 0.015 of frame.size(); brows: up by
// 0.05; lips apart: upper_lip up 0.025, lower_lip down 0.035), every other joint moves with its
// parent (a tongue under the jaw opens with it), then linear blend skinning with the stored weights
// (rows renormalised, poses.h skin_positions).
// The rest pose is the bind pose (maskle writes translation-only joints). Joints are found by name;
// missing ones do nothing. `amount` scales every angle and offset. Returns #V world positions.
std::vector<glm::vec3> posed_positions(const SkinnedMesh& skin, const PreviewFrame& frame, Expression e,
                                       float amount = 1.0f);

// One view of a mesh (world space; normals computed when mesh.normals is not #V): shaded grey, or
// coloured by a per-vertex field in [0, 1] (#V, interpolated barycentrically at the hit point) on
// the colour map, Lambert-modulated. Background (30, 32, 36). Throws std::invalid_argument when
// field is not #V or the size is not positive.
Image render_shaded(const TriMesh& mesh, const PreviewFrame& frame, PreviewView view, int width, int height);
Image render_field(const TriMesh& mesh, const std::vector<float>& field, const PreviewFrame& frame, PreviewView view,
                   int width, int height, Colormap map = Colormap::viridis);

// The fitted Maskle, world space (FitResult::fitted_mask with Maskle::triangles), drawn as its edges.
struct MaskOverlay {
  std::vector<glm::vec3> positions;   // #M
  std::vector<glm::uvec3> triangles;  // indices into positions
};

struct PreviewOptions {
  int tile = 256;                          // one tile is tile x tile pixels, its label band included (64..1024)
  int columns = 4;                         // tiles per row of the sheet (2..8)
  std::string profile_bone = "lower_lip";  // the bone of the weight profile (a facial bone name)
  float pose_amount = 1.0f;                // scales every pose
  std::string result_file, gold_file;      // shown in the header and named in errors
};

// The contact sheet: header; shaded front and three-quarter with the joints marked, the dominant
// bone per vertex, the fitted Maskle over the face (when `mask` is given); one heatmap per facial
// bone (gold and result side by side with a gold); the four expressions, front and three-quarter;
// with a gold: the per-vertex error map (largest |gold - result| over the seven facial bones, on
// magma over 0..0.25) and the weight profile of options.profile_bone. `gold` and `mask` may be null.
// Throws Error(input, result_file, "meshes") when the result has no triangles, Error(input,
// gold_file, "vertices") when the gold has other vertices than the result, Error(usage, "",
// "--tile" / "--profile-bone") for bad options.
Image render_preview_image(const SkinnedMesh& result, const SkinnedMesh* gold, const MaskOverlay* mask,
                           const PreviewOptions& options);

// PNG bytes (deterministic: fixed compression level, no timestamps).
std::string encode_png(const Image& image);
// Atomic write (temporary file, then rename); Error(output, path, ...) when it cannot write.
void write_png(const Image& image, const std::string& path);

// render_preview_image + write_png.
void render_preview(const SkinnedMesh& result, const SkinnedMesh* gold, const MaskOverlay* mask,
                    const PreviewOptions& options, const std::string& png_path);

// `maskle markers --preview FILE.png`: the face shaded, front and three-quarter (each view
// 2 x options.tile pixels square), framed on the markers and oriented by their face frame, each
// marker a disc (coloured by its confidence when given: green >= 0.5, amber >= 0.2, red below;
// hollow where the face hides it) with its name beside it. Error(input, options.result_file,
// "meshes") for a face without triangles; write_marker_preview: Error(output, png_path) when it
// cannot write.
Image render_marker_preview(const TriMesh& face, const MarkerPoints& points,
                            const std::array<float, marker_count>* confidence, const PreviewOptions& options);
void write_marker_preview(const TriMesh& face, const MarkerPoints& points,
                          const std::array<float, marker_count>* confidence, const PreviewOptions& options,
                          const std::string& png_path);

// The skin of a fit as it is written (the face's vertices, the rig's joints and finished weights).
SkinnedMesh skinned_from_fit(const FaceScene& face, const FitResult& fit);

// `maskle fit --preview DIR`: creates DIR if needed and writes DIR/preview.png of the fit with the
// fitted Maskle drawn over the face. Returns the path written. Error(output, DIR, ...) on failure.
std::string write_fit_preview(const FaceScene& face, const FitResult& fit, const Maskle& maskle, const std::string& dir,
                              PreviewOptions options = {});

}  // namespace maskle
