// Preview renderer, the raster: the image type, drawing primitives, a 5x7 bitmap font, the colour
// maps and the PNG encoder (the only file that sees stb_image_write).
#include "maskle/preview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "preview_internal.h"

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

// ---- images ------------------------------------------------------------------------------------

Image::Image(int w, int h, glm::u8vec3 fill)
    : width(w), height(h), rgb(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * 3) {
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

namespace preview_detail {

void fill_rect(Image& img, int x0, int y0, int w, int h, u8c c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y0 + h); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x0 + w); ++x) img.set(x, y, c);
}

void blit(Image& dst, const Image& src, int x0, int y0) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) dst.set(x0 + x, y0 + y, src.at(x, y));
}

namespace {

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

}  // namespace

int draw_text(Image& img, int x, int y, const std::string& text, u8c c, int scale) {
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

void draw_line(Image& img, float x0, float y0, float x1, float y1, u8c c, int thickness) {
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
      if (d <= radius)
        img.set(x, y, fill);
      else if (d <= radius + 1.2f)
        img.set(x, y, outline);
    }
}

namespace {

// ---- colour maps (matplotlib's viridis and magma at nine stops, linearly interpolated) ---------

const std::array<glm::vec3, 9> viridis_stops = {{{68, 1, 84},
                                                 {71, 45, 123},
                                                 {59, 82, 139},
                                                 {44, 114, 142},
                                                 {33, 145, 140},
                                                 {40, 174, 128},
                                                 {94, 201, 98},
                                                 {173, 220, 48},
                                                 {253, 231, 37}}};
const std::array<glm::vec3, 9> magma_stops = {{{0, 0, 4},
                                               {28, 16, 68},
                                               {79, 18, 123},
                                               {129, 37, 129},
                                               {181, 54, 122},
                                               {229, 80, 100},
                                               {251, 135, 97},
                                               {254, 194, 135},
                                               {252, 253, 191}}};

}  // namespace

glm::vec3 colormap_linear(float t, Colormap map) {
  const auto& s = map == Colormap::viridis ? viridis_stops : magma_stops;
  if (!(t > 0.0f)) t = 0.0f;  // NaN too
  if (t > 1.0f) t = 1.0f;
  const float f = t * 8.0f;
  const int i = std::min(7, int(f));
  const float u = f - float(i);
  return s[size_t(i)] * (1.0f - u) + s[size_t(i) + 1] * u;
}

u8c to_u8(glm::vec3 c) {
  auto q = [](float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 255.0f))); };
  return {q(c.x), q(c.y), q(c.z)};
}

}  // namespace preview_detail

using namespace preview_detail;

glm::u8vec3 colormap(float t, Colormap map) { return to_u8(colormap_linear(t, map)); }

// ---- PNG ---------------------------------------------------------------------------------------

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

}  // namespace maskle
