// Preview renderer, the views: an orthographic camera framing the face, one primary ray per pixel
// through Embree (RayCaster), Lambert + ambient shading, grey or a per-vertex field on a colour map.
// Determinism: every pixel comes from its own ray and its own arithmetic; rows run in parallel but
// never share a pixel, so the bytes do not depend on the thread count.
#include "maskle/preview.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <glm/geometric.hpp>

#include <tbb/parallel_for.h>

#include "maskle/raycast.h"
#include "preview_internal.h"

namespace maskle {

namespace preview_detail {

Camera make_camera(const PreviewFrame& frame, PreviewView view, int width, int height) {
  Camera cam;
  cam.width = width;
  cam.height = height;
  glm::vec3 toward = frame.forward, right = frame.left;
  if (view == PreviewView::three_quarter) {
    const float a = glm::radians(35.0f);
    toward = std::cos(a) * frame.forward + std::sin(a) * frame.left;
    right = std::cos(a) * frame.left - std::sin(a) * frame.forward;
  }
  cam.dir = -toward;
  cam.right = right;
  cam.up = frame.up;
  cam.centre = 0.5f * (frame.min + frame.max);
  float hx = 0.0f, hy = 0.0f;
  for (int k = 0; k < 8; ++k) {
    const glm::vec3 corner((k & 1) ? frame.max.x : frame.min.x, (k & 2) ? frame.max.y : frame.min.y,
                           (k & 4) ? frame.max.z : frame.min.z);
    hx = std::max(hx, std::abs(glm::dot(corner - cam.centre, right)));
    hy = std::max(hy, std::abs(glm::dot(corner - cam.centre, frame.up)));
  }
  cam.pixel = std::max({2.0f * hx / float(width), 2.0f * hy / float(height), 1e-9f});
  cam.back = std::max(frame.scene_diagonal, 1e-6f) * 1.5f;
  return cam;
}

HitBuffer cast_view(const Scene& scene, const Camera& cam) {
  HitBuffer hb;
  hb.cam = cam;
  const size_t n = size_t(cam.width) * size_t(cam.height);
  hb.triangle.assign(n, no_hit);
  hb.bary.assign(n, glm::vec3(0.0f));
  hb.depth.assign(n, std::numeric_limits<float>::infinity());
  const float t_far = 2.0f * cam.back;
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      const RayHit h = scene.caster->intersect(cam.origin(float(x) + 0.5f, float(y) + 0.5f), cam.dir, 0.0f, t_far);
      if (!h.hit) continue;
      const size_t i = size_t(y) * size_t(cam.width) + size_t(x);
      hb.triangle[i] = h.triangle;
      hb.bary[i] = h.barycentric;
      hb.depth[i] = h.t;
    }
  });
  return hb;
}

namespace {

const glm::vec3 skin_grey(205, 198, 190);

}  // namespace

Image shade_grey(const HitBuffer& hb, const Scene& scene) {
  return shade(hb, scene, 0.2f, [](const glm::uvec3&, const glm::vec3&) { return skin_grey; });
}

Image shade_field(const HitBuffer& hb, const Scene& scene, const std::vector<float>& field, Colormap map) {
  return shade(hb, scene, 0.45f, [&](const glm::uvec3& tri, const glm::vec3& b) {
    return colormap_linear(b.x * field[tri.x] + b.y * field[tri.y] + b.z * field[tri.z], map);
  });
}

}  // namespace preview_detail

namespace {

void check_view_args(const TriMesh& mesh, int width, int height) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("preview: the view size must be positive");
  if (mesh.normals.size() != 0 && mesh.normals.size() != mesh.positions.size())
    throw std::invalid_argument("preview: mesh.normals is neither empty nor #V");
}

}  // namespace

using namespace preview_detail;

Image render_shaded(const TriMesh& mesh, const PreviewFrame& frame, PreviewView view, int width, int height) {
  check_view_args(mesh, width, height);
  const Scene scene(mesh);
  return shade_grey(cast_view(scene, make_camera(frame, view, width, height)), scene);
}

Image render_field(const TriMesh& mesh, const std::vector<float>& field, const PreviewFrame& frame, PreviewView view,
                   int width, int height, Colormap map) {
  check_view_args(mesh, width, height);
  if (field.size() != mesh.positions.size()) throw std::invalid_argument("preview: the field is not #V values");
  const Scene scene(mesh);
  return shade_field(cast_view(scene, make_camera(frame, view, width, height)), scene, field, map);
}

}  // namespace maskle
