// Preview renderer, the contact sheet: the header, the shaded views with the joints, the dominant
// bone and the fitted Maskle, one heatmap per facial bone, the posed expressions and, with a gold
// rig, gold vs result heatmaps, the error map and the weight profile along a vertical line through
// the lips (the paper's Figure 3), laid out in sections of tiles.
#include "maskle/preview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include <tbb/parallel_for.h>

#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/raycast.h"
#include "preview_internal.h"

namespace maskle {

using namespace preview_detail;

namespace {

// The bones in compare.h order, with a colour each (rest first).
const std::array<glm::vec3, 8> group_colours = {{{175, 175, 175},
                                                 {230, 60, 60},
                                                 {60, 120, 235},
                                                 {245, 160, 40},
                                                 {250, 225, 70},
                                                 {80, 200, 90},
                                                 {40, 205, 205},
                                                 {200, 90, 225}}};

std::string base_name(const std::string& path) {
  const size_t s = path.find_last_of('/');
  return s == std::string::npos ? path : path.substr(s + 1);
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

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
  glm::vec3 at(float f, const PreviewFrame& frame) const {
    return centre + frame.up * (half * (1.0f - 2.0f * f));
  }  // f 0 top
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
    throw Error(ExitCode::usage, "", "--tile",
                "the tile size must be 64..1024 pixels, got " + std::to_string(options.tile));
  if (options.columns < 2 || options.columns > 8)
    throw Error(ExitCode::usage, "", "--columns",
                "the sheet must have 2..8 columns, got " + std::to_string(options.columns));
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
    s.title =
        "THE FACE: SHADED WITH THE JOINTS, DOMINANT BONE PER VERTEX" + std::string(mask ? ", THE FITTED MASKLE" : "");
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
        const double w =
            b.x * rg[tri.x * 8 + unsigned(c)] + b.y * rg[tri.y * 8 + unsigned(c)] + b.z * rg[tri.z * 8 + unsigned(c)];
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
      fronts.push_back(
          tile_of(shade_grey(cast_view(sc, front_cam), sc), std::string(expression_label(e)) + " - front", tile));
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
    s.title =
        "GOLD VS RESULT: LARGEST |GOLD - RESULT| OVER THE FACIAL BONES, WEIGHT PROFILE OF " + options.profile_bone;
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
                  ")  DOMINANT AGREEMENT " + fmt("%.1f", 100.0 * scores.dominant_agreement) + "%  DEFORMATION MEAN " +
                  fmt("%.2f", scores.deformation.mean_mm) + " MM (" + fmt("%.2f", scores.deformation.mean_pct) + "%)",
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

void render_preview(const SkinnedMesh& result, const SkinnedMesh* gold, const MaskOverlay* mask,
                    const PreviewOptions& options, const std::string& png_path) {
  write_png(render_preview_image(result, gold, mask, options), png_path);
}

SkinnedMesh skinned_from_fit(const FaceScene& face, const FitResult& fit) { return skinned_mesh(face.mesh, fit.rig); }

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
