// Internal to the preview renderer (src/preview/): the drawing primitives, the camera and the ray
// cast views shared by its files. Not part of the public API (include/maskle/preview.h).
#pragma once
#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/type_precision.hpp>
#include <glm/vec3.hpp>

#include <tbb/parallel_for.h>

#include "maskle/mesh.h"
#include "maskle/preview.h"
#include "maskle/raycast.h"

namespace maskle::preview_detail {

// ---- raster.cpp: colours, drawing, the bitmap font, colour maps --------------------------------

using u8c = glm::u8vec3;
inline const u8c background(30, 32, 36);
inline const u8c band_colour(16, 17, 20);
inline const u8c text_colour(235, 235, 235);
inline const u8c dim_text(150, 150, 155);

void fill_rect(Image& img, int x0, int y0, int w, int h, u8c c);
void blit(Image& dst, const Image& src, int x0, int y0);

constexpr int glyph_advance = 6;  // 5 columns + 1 space, times the scale
constexpr int label_band = 14;    // the height of a tile's or a sheet's label band, pixels

// Draws `text` with its top-left corner at (x, y); returns the x after the last character.
int draw_text(Image& img, int x, int y, const std::string& text, u8c c, int scale = 1);
void draw_line(Image& img, float x0, float y0, float x1, float y1, u8c c, int thickness = 1);
void draw_disc(Image& img, float cx, float cy, float radius, u8c fill, u8c outline);

glm::vec3 colormap_linear(float t, Colormap map);  // 0..255 floats
u8c to_u8(glm::vec3 c);                            // 0..255 floats, rounded

// ---- pose.cpp ----------------------------------------------------------------------------------

int find_joint(const SkinnedMesh& skin, const std::string& name);  // -1 when there is none

// ---- render.cpp: camera and ray casting --------------------------------------------------------

struct Camera {
  glm::vec3 centre{0.0f}, right{1, 0, 0}, up{0, 1, 0}, dir{0, 0, -1};  // dir: the viewing direction
  float pixel = 1.0f;                                                  // world size of a pixel
  float back = 1.0f;                                                   // rays start this far behind the centre plane
  int width = 1, height = 1;

  glm::vec3 origin(float px, float py) const {  // pixel coordinates (0,0 top-left corner)
    return centre + right * ((px - 0.5f * float(width)) * pixel) + up * ((0.5f * float(height) - py) * pixel) -
           dir * back;
  }
  // Pixel coordinates and depth (distance along dir from the ray origins' plane).
  glm::vec3 project(const glm::vec3& p) const {
    const glm::vec3 d = p - centre;
    return {glm::dot(d, right) / pixel + 0.5f * float(width), 0.5f * float(height) - glm::dot(d, up) / pixel,
            glm::dot(d, dir) + back};
  }
};

Camera make_camera(const PreviewFrame& frame, PreviewView view, int width, int height);

constexpr uint32_t no_hit = std::numeric_limits<uint32_t>::max();

// Per pixel: the triangle hit (no_hit for the background), barycentric weights and depth.
struct HitBuffer {
  Camera cam;
  std::vector<uint32_t> triangle;
  std::vector<glm::vec3> bary;
  std::vector<float> depth;
  uint32_t at(int x, int y) const { return triangle[size_t(y) * size_t(cam.width) + size_t(x)]; }
};

// A mesh ready to be cast against: its normals and its Embree scene.
struct Scene {
  const TriMesh* mesh = nullptr;
  std::vector<glm::vec3> normals;
  std::unique_ptr<RayCaster> caster;
  explicit Scene(const TriMesh& m) : mesh(&m) {
    normals = m.normals.size() == m.positions.size() ? m.normals : vertex_normals(m.positions, m.triangles);
    caster = std::make_unique<RayCaster>(m.positions, m.triangles);
  }
};

HitBuffer cast_view(const Scene& scene, const Camera& cam);

// Colours every pixel: base(triangle, barycentric) in 0..255, times ambient + (1 - ambient) * Lambert
// of a key light above and left of the viewer (two-sided).
template <class BaseColour>
Image shade(const HitBuffer& hb, const Scene& scene, float ambient, BaseColour base) {
  const Camera& cam = hb.cam;
  Image img(cam.width, cam.height, background);
  const glm::vec3 light = glm::normalize(-cam.dir + 0.45f * cam.up - 0.3f * cam.right);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      const size_t i = size_t(y) * size_t(cam.width) + size_t(x);
      const uint32_t t = hb.triangle[i];
      if (t == no_hit) continue;
      const glm::uvec3 tri = scene.mesh->triangles[t];
      const glm::vec3 b = hb.bary[i];
      glm::vec3 n = b.x * scene.normals[tri.x] + b.y * scene.normals[tri.y] + b.z * scene.normals[tri.z];
      const float len = glm::length(n);
      if (len > 0.0f) {
        n /= len;
      } else {
        const auto& p = scene.mesh->positions;
        n = glm::normalize(glm::cross(p[tri.y] - p[tri.x], p[tri.z] - p[tri.x]));
      }
      if (glm::dot(n, cam.dir) > 0.0f) n = -n;
      const float lambert = std::max(0.0f, glm::dot(n, light));
      img.set(x, y, to_u8(base(tri, b) * (ambient + (1.0f - ambient) * lambert)));
    }
  });
  return img;
}

Image shade_grey(const HitBuffer& hb, const Scene& scene);
Image shade_field(const HitBuffer& hb, const Scene& scene, const std::vector<float>& field, Colormap map);

}  // namespace maskle::preview_detail
