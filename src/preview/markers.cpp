// The markers' picture (`maskle markers --preview FILE.png`): the face shaded, front and
// three-quarter, framed on the markers, each marker a disc with its name beside it, so a person can
// check automatic markers at a glance. The frame's axes are the markers' own face frame
// (markers.h), so a face that is rotated in its file is still seen from the front.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "maskle/error.h"
#include "maskle/preview.h"
#include "preview_internal.h"

namespace maskle {

using namespace preview_detail;

namespace {

// Disc colour by confidence: green sure, amber doubtful, red below the search's refusal level.
u8c confidence_colour(float c) {
  if (c >= 0.5f) return u8c(80, 220, 100);
  if (c >= 0.2f) return u8c(250, 190, 40);
  return u8c(240, 70, 60);
}

struct Label {
  float x = 0, y = 0;  // the marker on screen
  float ty = 0;        // the label's row (spread so that labels do not overlap)
  int marker = 0;
};

// Labels on the side of the view the marker is on, rows at least `gap` apart, in screen order.
void spread(std::vector<Label>& side, float gap, float top, float bottom) {
  std::sort(side.begin(), side.end(), [](const Label& a, const Label& b) { return a.y < b.y; });
  float next = top;
  for (Label& l : side) {
    l.ty = std::max(l.y, next);
    next = l.ty + gap;
  }
  // Pushed past the bottom: shift the column up as a whole.
  if (!side.empty() && side.back().ty > bottom) {
    const float shift = side.back().ty - bottom;
    for (Label& l : side) l.ty = std::max(top, l.ty - shift);
  }
}

Image marker_view(const Scene& scene, const PreviewFrame& frame, PreviewView view, int size, const MarkerPoints& points,
                  const std::array<float, marker_count>* confidence) {
  const Camera cam = make_camera(frame, view, size, size);
  const HitBuffer hb = cast_view(scene, cam);
  Image img = shade_grey(hb, scene);
  const float radius = std::max(3.0f, float(size) / 110.0f);
  std::vector<Label> left_side, right_side;
  for (int k = 0; k < marker_count; ++k) {
    const glm::vec3 p = cam.project(points[size_t(k)]);
    Label l;
    l.x = p.x;
    l.y = p.y;
    l.marker = k;
    (p.x < 0.5f * float(size) ? left_side : right_side).push_back(l);
  }
  const float gap = 11.0f, top = float(label_band) + 4.0f, bottom = float(size) - 12.0f;
  spread(left_side, gap, top, bottom);
  spread(right_side, gap, top, bottom);
  const auto draw = [&](const std::vector<Label>& side, bool on_left) {
    for (const Label& l : side) {
      const std::string name = marker_names()[size_t(l.marker)];
      const int width = int(name.size()) * glyph_advance;
      const float tx = on_left ? 4.0f : float(size - width - 4);
      const float end = on_left ? tx + float(width) + 2.0f : tx - 2.0f;
      draw_line(img, end, l.ty + 3.0f, l.x, l.y, dim_text);
      draw_text(img, int(tx), int(l.ty), name, text_colour);
    }
  };
  draw(left_side, true);
  draw(right_side, false);
  for (int k = 0; k < marker_count; ++k) {
    const glm::vec3 p = cam.project(points[size_t(k)]);
    const u8c fill = confidence ? confidence_colour((*confidence)[size_t(k)]) : u8c(80, 220, 100);
    // A marker hidden behind the face in this view is drawn hollow.
    const int px = int(p.x), py = int(p.y);
    bool hidden = false;
    if (px >= 0 && py >= 0 && px < size && py < size) {
      const size_t i = size_t(py) * size_t(size) + size_t(px);
      hidden = hb.triangle[i] != no_hit && hb.depth[i] < p.z - 0.02f * frame.size();
    }
    draw_disc(img, p.x, p.y, radius, hidden ? background : fill, hidden ? fill : u8c(0, 0, 0));
  }
  return img;
}

}  // namespace

Image render_marker_preview(const TriMesh& face, const MarkerPoints& points,
                            const std::array<float, marker_count>* confidence, const PreviewOptions& options) {
  if (face.triangles.empty()) throw Error(ExitCode::input, options.result_file, "meshes", "the face has no triangles");
  const FaceFrame ff = face_frame(points);
  PreviewFrame frame;
  glm::vec3 lo = points[0], hi = points[0];
  for (const glm::vec3& p : points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const float margin = 0.9f * ff.size;
  frame.min = lo - glm::vec3(margin);
  frame.max = hi + glm::vec3(margin);
  frame.left = ff.x;
  frame.up = ff.y;
  frame.forward = ff.z;
  const Bounds b = bounds_of(face.positions);
  frame.scene_diagonal = glm::length(b.max - b.min);
  const int view_size = 2 * options.tile;
  const Scene scene(face);
  Image sheet(2 * view_size, view_size + label_band, background);
  fill_rect(sheet, 0, 0, sheet.width, label_band, band_colour);
  draw_text(sheet, 4, 4, "markers: " + options.result_file + " (front, three-quarter)", text_colour);
  blit(sheet, marker_view(scene, frame, PreviewView::front, view_size, points, confidence), 0, label_band);
  blit(sheet, marker_view(scene, frame, PreviewView::three_quarter, view_size, points, confidence), view_size,
       label_band);
  return sheet;
}

void write_marker_preview(const TriMesh& face, const MarkerPoints& points,
                          const std::array<float, marker_count>* confidence, const PreviewOptions& options,
                          const std::string& png_path) {
  write_png(render_marker_preview(face, points, confidence, options), png_path);
}

}  // namespace maskle
