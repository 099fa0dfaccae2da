// Preview contact sheets (issue 7): ray-cast views of a rigged face, weight heatmaps, the fitted
// Maskle, posed expressions and the gold comparison (the paper's Figure 3 profile). The only file
// that sees stb_image_write. Determinism: every pixel comes from its own ray and its own arithmetic;
// rows run in parallel but never share a pixel, so the bytes do not depend on the thread count.
#include "maskle/preview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <stdexcept>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include <tbb/parallel_for.h>

#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/raycast.h"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace maskle {

// ---- images -----------------------------------------------------------------------------------

Image::Image(int w, int h, glm::u8vec3 fill) : width(w), height(h), rgb(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * 3) {
  for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
    rgb[i] = fill.x;
    rgb[i + 1] = fill.y;
    rgb[i + 2] = fill.z;
  }
}

glm::u8vec3 Image::at(int x, int y) const {
  const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

void Image::set(int x, int y, glm::u8vec3 c) {
  if (x < 0 || y < 0 || x >= width || y >= height) return;
  const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
  rgb[i] = c.x;
  rgb[i + 1] = c.y;
  rgb[i + 2] = c.z;
}

namespace {

using u8c = glm::u8vec3;
const u8c background(30, 32, 36);
const u8c band_colour(16, 17, 20);
const u8c text_colour(235, 235, 235);
const u8c dim_text(150, 150, 155);

void fill_rect(Image& img, int x0, int y0, int w, int h, u8c c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y0 + h); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x0 + w); ++x) img.set(x, y, c);
}

void blit(Image& dst, const Image& src, int x0, int y0) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) dst.set(x0 + x, y0 + y, src.at(x, y));
}

// ---- a 5x7 bitmap font (upper case, digits, punctuation); lower case is drawn as upper case ------

struct Glyph {
  char c;
  const char* rows;  // 7 rows of 5 columns, '#' = ink
};
const Glyph glyphs[] = {
    {' ', "..................................."}, {'A', ".###.#...##...#######...##...##...#"},
    {'B', "####.#...##...#####.#...##...#####."}, {'C', ".###.#...##....#....#....#...#.###."},
    {'D', "###..#..#.#...##...##...##..#.###.."}, {'E', "######....#....####.#....#....#####"},
    {'F', "######....#....####.#....#....#...."}, {'G', ".###.#...##....#.####...##...#.####"},
    {'H', "#...##...##...#######...##...##...#"}, {'I', ".###...#....#....#....#....#...###."},
    {'J', "..###...#....#....#....#.#..#..##.."}, {'K', "#...##..#.#.#..##...#.#..#..#.#...#"},
    {'L', "#....#....#....#....#....#....#####"}, {'M', "#...###.###.#.##.#.##...##...##...#"},
    {'N', "#...##...###..##.#.##..###...##...#"}, {'O', ".###.#...##...##...##...##...#.###."},
    {'P', "####.#...##...#####.#....#....#...."}, {'Q', ".###.#...##...##...##.#.##..#..##.#"},
    {'R', "####.#...##...#####.#.#..#..#.#...#"}, {'S', ".#####....#.....###.....#....#####."},
    {'T', "#####..#....#....#....#....#....#.."}, {'U', "#...##...##...##...##...##...#.###."},
    {'V', "#...##...##...##...##...#.#.#...#.."}, {'W', "#...##...##...##.#.##.#.##.#.#.#.#."},
    {'X', "#...##...#.#.#...#...#.#.#...##...#"}, {'Y', "#...##...#.#.#...#....#....#....#.."},
    {'Z', "#####....#...#...#...#...#....#####"}, {'0', ".###.#...##..###.#.###..##...#.###."},
    {'1', "..#...##....#....#....#....#...###."}, {'2', ".###.#...#....#...#...#...#...#####"},
    {'3', "#####...#...#.....#.....##...#.###."}, {'4', "...#...##..#.#.#..#.#####...#....#."},
    {'5', "######....####.....#....##...#.###."}, {'6', "..##..#...#....####.#...##...#.###."},
    {'7', "#####....#...#...#...#....#....#..."}, {'8', ".###.#...##...#.###.#...##...#.###."},
    {'9', ".###.#...##...#.####....#...#..##.."}, {'.', "..........................##...##.."},
    {',', ".....................##....#...#..."}, {':', "......##...##........##...##......."},
    {'-', "...............#####..............."}, {'_', "..............................#####"},
    {'%', "##...##..#...#...#...#...#..##...##"}, {'/', ".........#...#...#...#...#........."},
    {'(', "...#...#...#....#....#.....#.....#."}, {')', ".#.....#.....#....#....#...#...#..."},
    {'|', "..#....#....#....#....#....#....#.."}, {'+', ".......#....#..#####..#....#......."},
    {'=', "..........#####.....#####.........."}, {'\'', "..#....#...#......................."},
    {'<', "...#...#...#...#.....#.....#.....#."}, {'>', ".#.....#.....#.....#...#...#...#..."},
    {'?', ".###.#...#....#...#...#.........#.."}, {'!', "..#....#....#....#....#.........#.."},
    {'#', ".#.#..#.#.#####.#.#.#####.#.#..#.#."}, {'*', ".......#..#.#.#.###.#.#.#..#......."},
    {'[', ".###..#....#....#....#....#....###."}, {']', ".###....#....#....#....#....#..###."},
};

const Glyph& glyph_of(char c) {
  if (c >= 'a' && c <= 'z') c = char(c - 'a' + 'A');
  for (const Glyph& g : glyphs)
    if (g.c == c) return g;
  for (const Glyph& g : glyphs)
    if (g.c == '?') return g;
  return glyphs[0];
}

constexpr int glyph_advance = 6;  // 5 columns + 1 space, times the scale

// Draws `text` with its top-left corner at (x, y); returns the x after the last character.
int draw_text(Image& img, int x, int y, const std::string& text, u8c c, int scale = 1) {
  for (char ch : text) {
    const Glyph& g = glyph_of(ch);
    for (int r = 0; r < 7; ++r)
      for (int col = 0; col < 5; ++col)
        if (g.rows[r * 5 + col] == '#')
          for (int sy = 0; sy < scale; ++sy)
            for (int sx = 0; sx < scale; ++sx) img.set(x + col * scale + sx, y + r * scale + sy, c);
    x += glyph_advance * scale;
  }
  return x;
}

void draw_line(Image& img, float x0, float y0, float x1, float y1, u8c c, int thickness = 1) {
  const int steps = int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
  for (int s = 0; s <= steps; ++s) {
    const float f = float(s) / float(steps);
    const int x = int(std::floor(x0 + (x1 - x0) * f)), y = int(std::floor(y0 + (y1 - y0) * f));
    for (int dy = 0; dy < thickness; ++dy)
      for (int dx = 0; dx < thickness; ++dx) img.set(x + dx, y + dy, c);
  }
}

void draw_disc(Image& img, float cx, float cy, float radius, u8c fill, u8c outline) {
  const int r = int(std::ceil(radius + 1));
  for (int y = int(cy) - r; y <= int(cy) + r; ++y)
    for (int x = int(cx) - r; x <= int(cx) + r; ++x) {
      const float d = std::hypot(float(x) + 0.5f - cx, float(y) + 0.5f - cy);
      if (d <= radius) img.set(x, y, fill);
      else if (d <= radius + 1.2f) img.set(x, y, outline);
    }
}

// ---- colour maps (matplotlib's viridis and magma at nine stops, linearly interpolated) ----------

const std::array<glm::vec3, 9> viridis_stops = {{{68, 1, 84}, {71, 45, 123}, {59, 82, 139}, {44, 114, 142},
                                                 {33, 145, 140}, {40, 174, 128}, {94, 201, 98}, {173, 220, 48},
                                                 {253, 231, 37}}};
const std::array<glm::vec3, 9> magma_stops = {{{0, 0, 4}, {28, 16, 68}, {79, 18, 123}, {129, 37, 129}, {181, 54, 122},
                                               {229, 80, 100}, {251, 135, 97}, {254, 194, 135}, {252, 253, 191}}};

glm::vec3 colormap_linear(float t, Colormap map) {  // 0..255 floats
  const auto& s = map == Colormap::viridis ? viridis_stops : magma_stops;
  if (!(t > 0.0f)) t = 0.0f;  // NaN too
  if (t > 1.0f) t = 1.0f;
  const float f = t * 8.0f;
  const int i = std::min(7, int(f));
  const float u = f - float(i);
  return s[size_t(i)] * (1.0f - u) + s[size_t(i) + 1] * u;
}

u8c to_u8(glm::vec3 c) {  // 0..255 floats, rounded
  auto q = [](float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 255.0f))); };
  return {q(c.x), q(c.y), q(c.z)};
}

// The bones in compare.h order, with a colour each (rest first).
const std::array<glm::vec3, 8> group_colours = {{{175, 175, 175}, {230, 60, 60}, {60, 120, 235}, {245, 160, 40},
                                                 {250, 225, 70}, {80, 200, 90}, {40, 205, 205}, {200, 90, 225}}};

int find_joint(const SkinnedMesh& skin, const std::string& name) {
  for (size_t j = 0; j < skin.joint_names.size(); ++j)
    if (skin.joint_names[j] == name) return int(j);
  return -1;
}

// ---- camera and ray casting -------------------------------------------------------------------

struct Camera {
  glm::vec3 centre{0.0f}, right{1, 0, 0}, up{0, 1, 0}, dir{0, 0, -1};  // dir: the viewing direction
  float pixel = 1.0f;  // world size of a pixel
  float back = 1.0f;   // rays start this far behind the centre plane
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

const glm::vec3 skin_grey(205, 198, 190);

Image shade_grey(const HitBuffer& hb, const Scene& scene) {
  return shade(hb, scene, 0.2f, [](const glm::uvec3&, const glm::vec3&) { return skin_grey; });
}

Image shade_field(const HitBuffer& hb, const Scene& scene, const std::vector<float>& field, Colormap map) {
  return shade(hb, scene, 0.45f, [&](const glm::uvec3& tri, const glm::vec3& b) {
    return colormap_linear(b.x * field[tri.x] + b.y * field[tri.y] + b.z * field[tri.z], map);
  });
}

void check_view_args(const TriMesh& mesh, int width, int height) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("preview: the view size must be positive");
  if (mesh.normals.size() != 0 && mesh.normals.size() != mesh.positions.size())
    throw std::invalid_argument("preview: mesh.normals is neither empty nor #V");
}

// ---- the rig: frame, poses --------------------------------------------------------------------

struct Rigid {  // p -> r * p + t
  glm::mat3 r{1.0f};
  glm::vec3 t{0.0f};
  glm::vec3 apply(const glm::vec3& p) const { return r * p + t; }
};
Rigid compose(const Rigid& a, const Rigid& b) { return {a.r * b.r, a.r * b.t + a.t}; }  // a after b

glm::mat3 axis_rotation(glm::vec3 axis, float angle) {  // Rodrigues
  axis = glm::normalize(axis);
  const float c = std::cos(angle), s = std::sin(angle), k = 1.0f - c;
  const float x = axis.x, y = axis.y, z = axis.z;
  // glm matrices are column-major: m[column][row].
  glm::mat3 m;
  m[0] = {c + x * x * k, y * x * k + z * s, z * x * k - y * s};
  m[1] = {x * y * k - z * s, c + y * y * k, z * y * k + x * s};
  m[2] = {x * z * k + y * s, y * z * k - x * s, c + z * z * k};
  return m;
}

// Rotation r about `pivot`, then a translation.
Rigid about(const glm::vec3& pivot, const glm::mat3& r, const glm::vec3& translation) {
  return {r, pivot - r * pivot + translation};
}

std::string base_name(const std::string& path) {
  const size_t s = path.find_last_of('/');
  return s == std::string::npos ? path : path.substr(s + 1);
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

glm::u8vec3 colormap(float t, Colormap map) { return to_u8(colormap_linear(t, map)); }

const char* expression_label(Expression e) {
  switch (e) {
    case Expression::rest: return "rest";
    case Expression::jaw_open: return "jaw open";
    case Expression::lip_corners_up: return "lip corners up";
    case Expression::brows_raised: return "brows raised";
    case Expression::lips_apart: return "lips apart";
  }
  return "?";
}

float PreviewFrame::size() const {
  const glm::vec3 e = max - min;
  return std::max({e.x, e.y, e.z, 1e-9f});
}

PreviewFrame preview_frame(const SkinnedMesh& skin) {
  PreviewFrame f;
  const auto& pos = skin.mesh.positions;
  const Bounds all = bounds_of(pos);
  f.scene_diagonal = std::max(all.diagonal(), 1e-6f);
  const std::vector<double> g = grouped_weights(skin);
  std::vector<uint8_t> framed(pos.size(), 0);
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  size_t count = 0;
  // The face proper: vertices a facial bone moves by a quarter or more; else any facial weight.
  for (double threshold : {0.25, 0.01}) {
    for (size_t v = 0; v < pos.size(); ++v) {
      double facial = 0.0;
      for (int c = 1; c < 8; ++c) facial += g[v * 8 + size_t(c)];
      if (facial <= threshold) continue;
      framed[v] = 1;
      ++count;
      lo = glm::min(lo, pos[v]);
      hi = glm::max(hi, pos[v]);
    }
    if (count >= 10) break;
  }
  if (count == 0) {
    std::fill(framed.begin(), framed.end(), uint8_t(1));
    lo = all.min;
    hi = all.max;
  }
  const glm::vec3 grow = 0.15f * (hi - lo);
  f.min = lo - grow;
  f.max = hi + grow;

  // Axes from the facial joints when they are there.
  auto joint = [&](const char* name, glm::vec3& out) {
    const int j = find_joint(skin, name);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) return false;
    out = skin.joint_positions[size_t(j)];
    return true;
  };
  glm::vec3 cl(0.0f), cr(0.0f), ul(0.0f), ll(0.0f), bl(0.0f), br(0.0f);
  const bool corners = joint("mouth_corner_L", cl) && joint("mouth_corner_R", cr);
  const bool brows = joint("brow_L", bl) && joint("brow_R", br);
  const bool lips = joint("upper_lip", ul) && joint("lower_lip", ll);
  glm::vec3 left(0.0f), up(0.0f), forward(0.0f);
  if (corners && glm::length(cl - cr) > 0.0f) left = glm::normalize(cl - cr);
  if (brows && (lips || corners)) {
    const glm::vec3 mouth = lips ? 0.5f * (ul + ll) : 0.5f * (cl + cr);
    const glm::vec3 d = 0.5f * (bl + br) - mouth;
    if (glm::length(d) > 0.0f) up = glm::normalize(d);
  }
  if (glm::length(left) > 0.5f && glm::length(up) > 0.5f && glm::length(glm::cross(left, up)) > 0.1f) {
    forward = glm::normalize(glm::cross(left, up));
    up = glm::normalize(glm::cross(forward, left));
  } else {
    // The mean normal of the framed vertices is forward, world +Y (or +Z) up.
    const std::vector<glm::vec3> normals =
        skin.mesh.normals.size() == pos.size() ? skin.mesh.normals : vertex_normals(pos, skin.mesh.triangles);
    glm::dvec3 sum(0.0);
    for (size_t v = 0; v < pos.size(); ++v)
      if (framed[v]) sum += glm::dvec3(normals[v]);
    forward = glm::length(sum) > 0.0 ? glm::vec3(glm::normalize(sum)) : glm::vec3(0, 0, 1);
    glm::vec3 world_up(0, 1, 0);
    if (std::abs(glm::dot(world_up, forward)) > 0.95f) world_up = glm::vec3(0, 0, 1);
    up = glm::normalize(world_up - glm::dot(world_up, forward) * forward);
  }
  f.forward = forward;
  f.up = up;
  f.left = glm::normalize(glm::cross(up, forward));
  return f;
}

std::vector<glm::vec3> posed_positions(const SkinnedMesh& skin, const PreviewFrame& frame, Expression e, float amount) {
  const size_t nj = skin.joint_names.size();
  const size_t nv = skin.mesh.positions.size();
  const float s = frame.size() * amount;
  std::vector<Rigid> local(nj);
  auto set = [&](const char* name, const glm::mat3& r, const glm::vec3& translation) {
    const int j = find_joint(skin, name);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) return;
    local[size_t(j)] = about(skin.joint_positions[size_t(j)], r, translation);
  };
  const glm::mat3 id(1.0f);
  bool jaw_drives_lower_lip = false;
  switch (e) {
    case Expression::rest: break;
    case Expression::jaw_open:
      // About the character's left axis a positive angle moves points in front of the pivot down.
      set("jaw", axis_rotation(frame.left, glm::radians(14.0f) * amount), glm::vec3(0.0f));
      jaw_drives_lower_lip = true;
      break;
    case Expression::lip_corners_up:
      set("mouth_corner_L", id, s * (0.05f * frame.up + 0.015f * frame.left));
      set("mouth_corner_R", id, s * (0.05f * frame.up - 0.015f * frame.left));
      break;
    case Expression::brows_raised:
      set("brow_L", id, s * 0.05f * frame.up);
      set("brow_R", id, s * 0.05f * frame.up);
      break;
    case Expression::lips_apart:
      set("upper_lip", id, s * 0.025f * frame.up);
      set("lower_lip", id, -s * 0.035f * frame.up);
      break;
  }
  // A jaw-open control drives the lower lip too: when lower_lip is not under the jaw (a flat rig,
  // as maskle writes), it gets the jaw's motion about the jaw's pivot.
  const int jaw = find_joint(skin, "jaw"), lower_lip = find_joint(skin, "lower_lip");
  if (jaw_drives_lower_lip && jaw >= 0 && lower_lip >= 0) {
    bool under_jaw = false;
    for (int k = lower_lip, guard = 0; k >= 0 && size_t(k) < skin.joint_parents.size() && guard <= int(nj); ++guard) {
      k = skin.joint_parents[size_t(k)];
      under_jaw = under_jaw || k == jaw;
    }
    if (!under_jaw) local[size_t(lower_lip)] = local[size_t(jaw)];
  }
  // World motions down the hierarchy (parents first, whatever the joint order).
  std::vector<Rigid> world(nj);
  std::vector<uint8_t> done(nj, 0);
  for (size_t j = 0; j < nj; ++j) {
    std::vector<size_t> chain;
    size_t k = j;
    while (!done[k]) {
      chain.push_back(k);
      const int p = k < skin.joint_parents.size() ? skin.joint_parents[k] : -1;
      if (p < 0 || size_t(p) >= nj || chain.size() > nj) break;
      k = size_t(p);
    }
    for (size_t c = chain.size(); c-- > 0;) {
      const size_t q = chain[c];
      if (done[q]) continue;
      const int p = q < skin.joint_parents.size() ? skin.joint_parents[q] : -1;
      world[q] = (p >= 0 && size_t(p) < nj && done[size_t(p)]) ? compose(world[size_t(p)], local[q]) : local[q];
      done[q] = 1;
    }
  }
  std::vector<glm::vec3> out(nv);
  for (size_t v = 0; v < nv; ++v) {
    const glm::vec3 p = skin.mesh.positions[v];
    glm::vec3 acc(0.0f);
    float sum = 0.0f;
    for (size_t j = 0; j < nj; ++j) {
      const float w = skin.weights[v * nj + j];
      if (w == 0.0f) continue;
      acc += w * world[j].apply(p);
      sum += w;
    }
    out[v] = sum > 0.0f ? acc / sum : p;
  }
  return out;
}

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

// ---- the contact sheet --------------------------------------------------------------------------

namespace {

constexpr int label_band = 14;

struct Cell {
  Image image;  // span * tile wide, tile high
  int span = 1;
};

struct Section {
  std::string title;
  std::vector<std::pair<std::string, u8c>> legend;  // coloured swatches with names
  int colour_bar = -1;                              // -1 none, else a Colormap with its range label
  std::string colour_bar_label;
  std::vector<Cell> cells;
};

// A tile: the label band on top, the view below.
Cell tile_of(const Image& view, const std::string& label, int tile, int span = 1) {
  Cell c;
  c.span = span;
  c.image = Image(tile * span, tile, background);
  fill_rect(c.image, 0, 0, c.image.width, label_band, band_colour);
  draw_text(c.image, 4, 4, label, text_colour);
  blit(c.image, view, 0, label_band);
  // A one-pixel frame between tiles.
  for (int x = 0; x < c.image.width; ++x) c.image.set(x, c.image.height - 1, band_colour);
  for (int y = 0; y < c.image.height; ++y) c.image.set(c.image.width - 1, y, band_colour);
  return c;
}

void draw_joints(Image& view, const Camera& cam, const SkinnedMesh& skin, int radius) {
  const auto& facial = facial_bone_names();
  for (size_t b = 0; b < facial.size(); ++b) {
    const int j = find_joint(skin, facial[b]);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) continue;
    const glm::vec3 p = cam.project(skin.joint_positions[size_t(j)]);
    draw_disc(view, p.x, p.y, float(radius), to_u8(group_colours[b + 1]), u8c(0, 0, 0));
  }
}

void blend(Image& img, int x, int y, u8c c, float alpha) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  img.set(x, y, to_u8(glm::vec3(img.at(x, y)) * (1.0f - alpha) + glm::vec3(c) * alpha));
}

// The fitted Maskle over the face: a translucent tint where the mask is visible (a ray against the
// mask that is not behind the face), its boundary opaque, its interior edges translucent when they
// are long enough on screen to be told apart. Parts hidden by the face are not drawn.
void draw_mask(Image& view, const HitBuffer& hb, const MaskOverlay& mask, float eps) {
  std::vector<glm::uvec3> tris;
  for (const glm::uvec3& t : mask.triangles)
    if (t.x < mask.positions.size() && t.y < mask.positions.size() && t.z < mask.positions.size()) tris.push_back(t);
  if (tris.empty()) return;
  const Camera& cam = hb.cam;
  const u8c colour(255, 150, 30);
  const RayCaster caster(mask.positions, tris);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      const RayHit h = caster.intersect(cam.origin(float(x) + 0.5f, float(y) + 0.5f), cam.dir, 0.0f, 2.0f * cam.back);
      if (h.hit && h.t <= hb.depth[size_t(y) * size_t(cam.width) + size_t(x)] + eps) blend(view, x, y, colour, 0.3f);
    }
  });
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  for (const glm::uvec3& t : tris)
    for (int k = 0; k < 3; ++k) edges.emplace_back(std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3]));
  std::sort(edges.begin(), edges.end());
  double length = 0.0;
  size_t interior = 0;
  for (size_t i = 0; i < edges.size(); ++i) {
    const bool shared = (i + 1 < edges.size() && edges[i + 1] == edges[i]) || (i > 0 && edges[i - 1] == edges[i]);
    if (!shared) continue;
    const glm::vec3 p = cam.project(mask.positions[edges[i].first]), q = cam.project(mask.positions[edges[i].second]);
    length += double(std::hypot(q.x - p.x, q.y - p.y));
    ++interior;
  }
  const bool draw_interior = interior > 0 && length / double(interior) >= 6.0;
  const int thick = std::max(1, cam.width / 128);
  for (size_t i = 0; i < edges.size(); ++i) {
    if (i > 0 && edges[i - 1] == edges[i]) continue;  // each edge once
    const bool boundary = !(i + 1 < edges.size() && edges[i + 1] == edges[i]);
    if (!boundary && !draw_interior) continue;
    const glm::vec3 p = cam.project(mask.positions[edges[i].first]), q = cam.project(mask.positions[edges[i].second]);
    const int steps = int(std::ceil(std::max(std::abs(q.x - p.x), std::abs(q.y - p.y)))) + 1;
    if (steps > 4 * (cam.width + cam.height)) continue;  // far off screen
    for (int st = 0; st <= steps; ++st) {
      const float f = float(st) / float(steps);
      const glm::vec3 r = p + (q - p) * f;
      const int x = int(std::floor(r.x)), y = int(std::floor(r.y));
      if (x < 0 || y < 0 || x >= cam.width || y >= cam.height) continue;
      if (r.z > hb.depth[size_t(y) * size_t(cam.width) + size_t(x)] + eps) continue;
      for (int dy = 0; dy < (boundary ? thick : 1); ++dy)
        for (int dx = 0; dx < (boundary ? thick : 1); ++dx)
          if (boundary)
            view.set(x + dx, y + dy, colour);
          else
            blend(view, x + dx, y + dy, colour, 0.45f);
    }
  }
}

// The vertical line of the profile: through the lip centre, +-0.25 face sizes up and down.
struct ProfileLine {
  glm::vec3 centre{0.0f};
  float half = 0.0f;
  glm::vec3 at(float f, const PreviewFrame& frame) const { return centre + frame.up * (half * (1.0f - 2.0f * f)); }  // f 0 top
};

ProfileLine profile_line(const SkinnedMesh& skin, const PreviewFrame& frame) {
  ProfileLine l;
  l.centre = 0.5f * (frame.min + frame.max);
  const int u = find_joint(skin, "upper_lip"), d = find_joint(skin, "lower_lip");
  const int cl = find_joint(skin, "mouth_corner_L"), cr = find_joint(skin, "mouth_corner_R");
  const size_t nj = skin.joint_positions.size();
  if (u >= 0 && d >= 0 && size_t(u) < nj && size_t(d) < nj)
    l.centre = 0.5f * (skin.joint_positions[size_t(u)] + skin.joint_positions[size_t(d)]);
  else if (cl >= 0 && cr >= 0 && size_t(cl) < nj && size_t(cr) < nj)
    l.centre = 0.5f * (skin.joint_positions[size_t(cl)] + skin.joint_positions[size_t(cr)]);
  l.half = 0.25f * frame.size();
  return l;
}

void draw_profile_line(Image& view, const Camera& cam, const ProfileLine& line, const PreviewFrame& frame) {
  const glm::vec3 a = cam.project(line.at(0.0f, frame)), b = cam.project(line.at(1.0f, frame));
  draw_line(view, a.x, a.y, b.x, b.y, u8c(255, 255, 255));
}

// The paper's Figure 3: weight of one bone along the vertical line, gold and result.
Image profile_plot(const Scene& scene, const PreviewFrame& frame, const ProfileLine& line,
                   const std::vector<float>& gold, const std::vector<float>& result, int width, int height,
                   const SkinnedMesh& skin) {
  Image img(width, height, background);
  const int left = 34, right = 12, top = 20, bottom = 30;
  const int pw = width - left - right, ph = height - top - bottom;
  const u8c axis(120, 120, 128), gold_c(255, 200, 60), result_c(80, 220, 255);
  for (int k = 0; k <= 4; ++k) {
    const int y = top + ph - (ph * k) / 4;
    for (int x = left; x < left + pw; x += (k == 0 ? 1 : 3)) img.set(x, y, axis);
    draw_text(img, 4, y - 3, fmt("%.2f", 0.25 * k), dim_text);
  }
  for (int y = top; y <= top + ph; ++y) img.set(left, y, axis);
  const Camera cam = make_camera(frame, PreviewView::front, 64, 64);
  const int n = std::max(2, pw);
  std::vector<float> g(size_t(n), -1.0f), r(size_t(n), -1.0f);
  tbb::parallel_for(0, n, [&](int i) {
    const glm::vec3 q = line.at(float(i) / float(n - 1), frame);
    const RayHit h = scene.caster->intersect(q - cam.dir * cam.back, cam.dir, 0.0f, 2.0f * cam.back);
    if (!h.hit) return;
    const glm::uvec3 t = scene.mesh->triangles[h.triangle];
    const glm::vec3 b = h.barycentric;
    g[size_t(i)] = b.x * gold[t.x] + b.y * gold[t.y] + b.z * gold[t.z];
    r[size_t(i)] = b.x * result[t.x] + b.y * result[t.y] + b.z * result[t.z];
  });
  auto plot = [&](const std::vector<float>& v, u8c c, int thickness) {
    for (int i = 1; i < n; ++i) {
      if (v[size_t(i - 1)] < 0.0f || v[size_t(i)] < 0.0f) continue;  // a miss: a gap in the curve
      const float x0 = float(left + (i - 1) * pw / n), x1 = float(left + i * pw / n);
      const float y0 = float(top + ph) - v[size_t(i - 1)] * float(ph), y1 = float(top + ph) - v[size_t(i)] * float(ph);
      draw_line(img, x0, y0 - float(thickness / 2), x1, y1 - float(thickness / 2), c, thickness);
    }
  };
  plot(g, gold_c, 4);
  plot(r, result_c, 2);
  // Where the lip joints sit along the line.
  for (const char* name : {"upper_lip", "lower_lip"}) {
    const int j = find_joint(skin, name);
    if (j < 0 || size_t(j) >= skin.joint_positions.size()) continue;
    const float h = glm::dot(skin.joint_positions[size_t(j)] - line.centre, frame.up);
    const float f = 0.5f * (1.0f - h / line.half);
    if (f < 0.0f || f > 1.0f) continue;
    const int x = left + int(f * float(pw));
    for (int y = top + ph; y < top + ph + 5; ++y) img.set(x, y, text_colour);
    draw_text(img, x - 8, top + ph + 7, name[0] == 'u' ? "UL" : "LL", text_colour);
  }
  draw_text(img, left, top + ph + 18, "TOP", dim_text);
  draw_text(img, left + pw - 6 * 6, top + ph + 18, "BOTTOM", dim_text);
  int x = draw_text(img, left + 4, 6, "GOLD", gold_c);
  draw_text(img, x + 12, 6, "RESULT", result_c);
  return img;
}

void draw_colour_bar(Image& img, int x, int y, int w, int h, Colormap map) {
  for (int i = 0; i < w; ++i) fill_rect(img, x + i, y, 1, h, colormap(float(i) / float(w - 1), map));
}

}  // namespace

Image render_preview_image(const SkinnedMesh& result, const SkinnedMesh* gold, const MaskOverlay* mask,
                           const PreviewOptions& options) {
  if (options.tile < 64 || options.tile > 1024)
    throw Error(ExitCode::usage, "", "--tile", "the tile size must be 64..1024 pixels, got " + std::to_string(options.tile));
  if (options.columns < 2 || options.columns > 8)
    throw Error(ExitCode::usage, "", "--columns", "the sheet must have 2..8 columns, got " + std::to_string(options.columns));
  const auto& facial = facial_bone_names();
  const auto profile_it = std::find(facial.begin(), facial.end(), options.profile_bone);
  if (profile_it == facial.end())
    throw Error(ExitCode::usage, "", "--profile-bone", "'" + options.profile_bone + "' is not a facial bone");
  if (result.mesh.triangles.empty() || result.mesh.positions.empty())
    throw input_error(options.result_file, "meshes", "the skinned mesh has no triangles to render");
  if (result.weights.size() != result.mesh.positions.size() * result.joint_names.size())
    throw input_error(options.result_file, "skins", "the weights are not #V x #J");
  CompareResult scores;
  if (gold) {
    if (gold->mesh.positions.size() != result.mesh.positions.size())
      throw input_error(options.gold_file, "vertices",
                        "has " + std::to_string(gold->mesh.positions.size()) + " vertices, the result " +
                            options.result_file + " has " + std::to_string(result.mesh.positions.size()) +
                            ": not the same mesh");
    scores = compare_skins(*gold, result, options.gold_file, options.result_file);
  }

  const int tile = options.tile, vw = tile, vh = tile - label_band;
  const size_t nv = result.mesh.positions.size();
  const PreviewFrame frame = preview_frame(result);
  const std::vector<double> rg = grouped_weights(result);
  std::vector<double> gg;
  if (gold) gg = grouped_weights(*gold);
  auto column = [&](const std::vector<double>& g, int c) {
    std::vector<float> f(nv);
    for (size_t v = 0; v < nv; ++v) f[v] = float(g[v * 8 + size_t(c)]);
    return f;
  };

  const Scene rest(result.mesh);
  const Camera front_cam = make_camera(frame, PreviewView::front, vw, vh);
  const Camera tq_cam = make_camera(frame, PreviewView::three_quarter, vw, vh);
  const HitBuffer front = cast_view(rest, front_cam), tq = cast_view(rest, tq_cam);
  const int dot = std::max(2, tile / 80);
  std::vector<Section> sections;

  // 1. The face shaded, the joints, the dominant bone, the fitted Maskle.
  {
    Section s;
    s.title = "THE FACE: SHADED WITH THE JOINTS, DOMINANT BONE PER VERTEX" +
              std::string(mask ? ", THE FITTED MASKLE" : "");
    for (size_t b = 0; b < facial.size(); ++b) s.legend.emplace_back(facial[b], to_u8(group_colours[b + 1]));
    s.legend.emplace_back("rest", to_u8(group_colours[0]));
    for (const HitBuffer* hb : {&front, &tq}) {
      Image v = shade_grey(*hb, rest);
      draw_joints(v, hb->cam, result, dot);
      s.cells.push_back(tile_of(v, hb == &front ? "shaded - front" : "shaded - 3/4", tile));
    }
    auto dominant = [&](const glm::uvec3& tri, const glm::vec3& b) {
      // The group with the largest interpolated weight (ties: the first).
      int best = 0;
      double best_w = -1.0;
      for (int c = 0; c < 8; ++c) {
        const double w = b.x * rg[tri.x * 8 + unsigned(c)] + b.y * rg[tri.y * 8 + unsigned(c)] + b.z * rg[tri.z * 8 + unsigned(c)];
        if (w > best_w) best_w = w, best = c;
      }
      return group_colours[size_t(best)];
    };
    s.cells.push_back(tile_of(shade(front, rest, 0.35f, dominant), "dominant bone - front", tile));
    s.cells.push_back(tile_of(shade(tq, rest, 0.35f, dominant), "dominant bone - 3/4", tile));
    if (mask) {
      const float eps = 0.02f * frame.size();
      for (const HitBuffer* hb : {&front, &tq}) {
        Image v = shade_grey(*hb, rest);
        draw_mask(v, *hb, *mask, eps);
        s.cells.push_back(tile_of(v, hb == &front ? "fitted maskle - front" : "fitted maskle - 3/4", tile));
      }
    }
    sections.push_back(std::move(s));
  }

  // 2. One heatmap per facial bone (gold | result side by side with a gold).
  const ProfileLine line = profile_line(result, frame);
  {
    Section s;
    s.title = gold ? "WEIGHT PER FACIAL BONE: GOLD | RESULT" : "WEIGHT PER FACIAL BONE";
    s.colour_bar = int(Colormap::viridis);
    s.colour_bar_label = "WEIGHT 0 .. 1";
    for (size_t b = 0; b < facial.size(); ++b) {
      const bool profiled = gold && facial[b] == options.profile_bone;
      if (gold) {
        Image v = shade_field(front, rest, column(gg, int(b) + 1), Colormap::viridis);
        if (profiled) draw_profile_line(v, front_cam, line, frame);
        s.cells.push_back(tile_of(v, "gold " + facial[b], tile));
      }
      Image v = shade_field(front, rest, column(rg, int(b) + 1), Colormap::viridis);
      if (profiled) draw_profile_line(v, front_cam, line, frame);
      s.cells.push_back(tile_of(v, (gold ? "result " : "") + facial[b], tile));
    }
    sections.push_back(std::move(s));
  }

  // 3. Posed expressions, front row then three-quarter row.
  {
    Section s;
    s.title = "EXPRESSIONS MADE BY MOVING THE RE-CREATED BONES";
    const Expression exprs[] = {Expression::jaw_open, Expression::lip_corners_up, Expression::brows_raised,
                                Expression::lips_apart};
    std::vector<Cell> fronts, tqs;
    for (Expression e : exprs) {
      TriMesh posed;
      posed.positions = posed_positions(result, frame, e, options.pose_amount);
      posed.triangles = result.mesh.triangles;
      const Scene sc(posed);
      fronts.push_back(tile_of(shade_grey(cast_view(sc, front_cam), sc), std::string(expression_label(e)) + " - front", tile));
      tqs.push_back(tile_of(shade_grey(cast_view(sc, tq_cam), sc), std::string(expression_label(e)) + " - 3/4", tile));
    }
    for (Cell& c : fronts) s.cells.push_back(std::move(c));
    // Keep the three-quarter views on their own row.
    const int used = int(s.cells.size()) % options.columns;
    if (used != 0)
      for (int k = used; k < options.columns; ++k) s.cells.push_back(Cell{Image(tile, tile, background), 1});
    for (Cell& c : tqs) s.cells.push_back(std::move(c));
    sections.push_back(std::move(s));
  }

  // 4. With a gold: the error map and the weight profile.
  if (gold) {
    Section s;
    s.title = "GOLD VS RESULT: LARGEST |GOLD - RESULT| OVER THE FACIAL BONES, WEIGHT PROFILE OF " + options.profile_bone;
    s.colour_bar = int(Colormap::magma);
    s.colour_bar_label = "ERROR 0 .. 0.25";
    std::vector<float> err(nv, 0.0f);
    for (size_t v = 0; v < nv; ++v) {
      double worst = 0.0;
      for (int c = 1; c < 8; ++c) worst = std::max(worst, std::abs(gg[v * 8 + size_t(c)] - rg[v * 8 + size_t(c)]));
      err[v] = float(std::min(1.0, worst / 0.25));
    }
    s.cells.push_back(tile_of(shade_field(front, rest, err, Colormap::magma), "error - front", tile));
    s.cells.push_back(tile_of(shade_field(tq, rest, err, Colormap::magma), "error - 3/4", tile));
    const int b = int(profile_it - facial.begin()) + 1;
    const int span = std::max(1, std::min(2, options.columns - 2));
    Image plot = profile_plot(rest, frame, line, column(gg, b), column(rg, b), tile * span, vh, result);
    s.cells.push_back(tile_of(plot, "weight of " + options.profile_bone + " along the white line", tile, span));
    sections.push_back(std::move(s));
  }

  // Layout: header, then per section a title band and rows of tiles.
  const int header = gold ? 40 : 26, title_band = 16;
  const int width = tile * options.columns;
  int height = header;
  for (const Section& s : sections) {
    int rows = 0, in_row = 0;
    for (const Cell& c : s.cells) {
      if (in_row + c.span > options.columns || rows == 0) rows += 1, in_row = 0;
      in_row += c.span;
    }
    height += title_band + rows * tile;
  }
  Image sheet(width, height, background);
  fill_rect(sheet, 0, 0, width, header, band_colour);
  std::string head = "MASKLE PREVIEW  " + base_name(options.result_file) + "  " + std::to_string(nv) + " VERTICES  " +
                     std::to_string(result.joint_names.size()) + " JOINTS";
  std::string missing;
  for (const std::string& f : facial)
    if (find_joint(result, f) < 0) missing += (missing.empty() ? "" : ", ") + f;
  if (!missing.empty()) head += "  MISSING: " + missing;
  draw_text(sheet, 6, 6, head, text_colour, 6 + 2 * glyph_advance * int(head.size()) <= width ? 2 : 1);
  if (gold)
    draw_text(sheet, 6, 26,
              "GOLD " + base_name(options.gold_file) + ": FACIAL MEAN ERROR " + fmt("%.2f", scores.mean_percent) +
                  "%  WORST VERTEX " + std::to_string(scores.worst_vertex) + " (" + fmt("%.3f", scores.max_abs) +
                  ")  DOMINANT AGREEMENT " + fmt("%.1f", 100.0 * scores.dominant_agreement) + "%",
              text_colour);
  int y = header;
  for (const Section& s : sections) {
    fill_rect(sheet, 0, y, width, title_band, u8c(44, 46, 52));
    int x = draw_text(sheet, 6, y + 5, s.title, text_colour);
    x += 18;
    for (const auto& item : s.legend) {
      if (x + 10 + 6 * int(item.first.size()) > width - 4) break;
      fill_rect(sheet, x, y + 4, 8, 8, item.second);
      x = draw_text(sheet, x + 11, y + 5, item.first, text_colour) + 10;
    }
    if (s.colour_bar >= 0) {
      x = draw_text(sheet, x, y + 5, s.colour_bar_label, text_colour) + 8;
      draw_colour_bar(sheet, x, y + 4, std::min(120, std::max(0, width - x - 6)), 8, Colormap(s.colour_bar));
    }
    y += title_band;
    int in_row = 0;
    bool first = true;
    for (const Cell& c : s.cells) {
      if (first) {
        first = false;
      } else if (in_row + c.span > options.columns) {
        y += tile;
        in_row = 0;
      }
      blit(sheet, c.image, in_row * tile, y);
      in_row += c.span;
    }
    y += tile;
  }
  return sheet;
}

std::string encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
    throw std::invalid_argument("encode_png: the image is empty or its buffer is not width x height x 3");
  std::string out;
  auto sink = [](void* context, void* data, int size) {
    static_cast<std::string*>(context)->append(static_cast<const char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(sink, &out, image.width, image.height, 3, image.rgb.data(), image.width * 3))
    throw Error(ExitCode::output, "", "png", "the PNG encoder failed");
  return out;
}

void write_png(const Image& image, const std::string& path) { write_file_atomic(path, encode_png(image)); }

void render_preview(const SkinnedMesh& result, const SkinnedMesh* gold, const MaskOverlay* mask,
                    const PreviewOptions& options, const std::string& png_path) {
  write_png(render_preview_image(result, gold, mask, options), png_path);
}

SkinnedMesh skinned_from_fit(const FaceScene& face, const FitResult& fit) {
  SkinnedMesh s;
  s.mesh = face.mesh;
  s.joint_names = fit.rig.joint_names;
  s.joint_parents = fit.rig.joint_parents;
  s.joint_positions = fit.rig.joint_positions;
  const size_t nj = s.joint_names.size(), nv = s.mesh.positions.size();
  s.weights.assign(nv * nj, 0.0f);
  for (size_t v = 0; v < nv && v < fit.rig.joints.size() && v < fit.rig.weights.size(); ++v)
    for (int k = 0; k < 4; ++k) {
      const size_t j = fit.rig.joints[v][k];
      if (j < nj) s.weights[v * nj + j] += fit.rig.weights[v][k];
    }
  return s;
}

std::string write_fit_preview(const FaceScene& face, const FitResult& fit, const Maskle& maskle, const std::string& dir,
                              PreviewOptions options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(ExitCode::output, dir, "--preview", "cannot create the directory: " + ec.message());
  if (options.result_file.empty()) options.result_file = face.path;
  MaskOverlay mask;
  mask.positions = fit.fitted_mask;
  if (fit.fitted_mask.size() == maskle.positions.size()) mask.triangles = maskle.triangles;
  const std::string path = (std::filesystem::path(dir) / "preview.png").string();
  render_preview(skinned_from_fit(face, fit), nullptr, &mask, options, path);
  return path;
}

}  // namespace maskle
