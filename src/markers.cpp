// The ten markers of paper 3.2.1: parsing, geometric checks and the face frame.
#include "maskle/markers.h"

#include <cmath>
#include <set>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "maskle/error.h"
#include "maskle/file_util.h"

namespace maskle {

const std::array<const char*, marker_count>& marker_names() {
  static const std::array<const char*, marker_count> names = {
      "mouth_corner_left", "mouth_corner_right", "upper_lip_top",  "upper_lip_bottom", "lower_lip_top",
      "lower_lip_bottom",  "eye_left_inner",     "eye_left_outer", "eye_right_inner",  "eye_right_outer"};
  return names;
}

static int marker_index(const std::string& name) {
  const auto& names = marker_names();
  for (int i = 0; i < marker_count; ++i)
    if (name == names[i]) return i;
  return -1;
}

MarkerIndices parse_markers(const std::string& json_text, uint32_t vertex_count, const std::string& file) {
  nlohmann::json doc;
  // nlohmann keeps only the last value of a duplicated key: the parser's callback sees each key,
  // and records the first marker name given twice inside the top-level "markers" object.
  std::string top_key, duplicate;
  std::set<std::string> keys;
  int markers_objects = 0;
  auto on_event = [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    if (event != nlohmann::json::parse_event_t::key) return true;
    const std::string key = parsed.get<std::string>();
    if (depth == 1) {
      top_key = key;
      if (key == "markers" && ++markers_objects > 1 && duplicate.empty()) duplicate = "markers";
    } else if (depth == 2 && top_key == "markers" && !keys.insert(key).second && duplicate.empty()) {
      duplicate = "markers." + key;
    }
    return true;
  };
  try {
    doc = nlohmann::json::parse(json_text, on_event);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the position of the error; keep the message on one line.
    throw input_error(file, "", "JSON syntax error at byte " + std::to_string(e.byte));
  } catch (const nlohmann::json::exception&) {
    // Found by fuzz_markers: a number that overflows a double (1e999) is out_of_range.406.
    throw input_error(file, "", "JSON number out of range");
  }
  if (!doc.is_object() || !doc.contains("markers"))
    throw input_error(file, "markers", "missing: expected {\"markers\": {\"mouth_corner_left\": i, ...}}");
  const nlohmann::json& m = doc["markers"];
  if (!m.is_object()) throw input_error(file, "markers", "must be an object of ten name: vertex index pairs");
  if (!duplicate.empty()) throw input_error(file, duplicate, "given more than once");
  MarkerIndices out{};
  std::array<bool, marker_count> seen{};
  for (auto it = m.begin(); it != m.end(); ++it) {
    int k = marker_index(it.key());
    if (k < 0)
      throw input_error(file, "markers." + it.key(), "unknown marker name (expected the ten names of docs/formats.md)");
    const nlohmann::json& v = it.value();
    if (!v.is_number_integer() || v.get<int64_t>() < 0)
      throw input_error(file, "markers." + it.key(), "must be a non-negative integer vertex index");
    int64_t idx = v.get<int64_t>();
    if (idx >= int64_t(vertex_count))
      throw input_error(file, "markers." + it.key(),
                        "vertex index " + std::to_string(idx) + " out of range (the face has " +
                            std::to_string(vertex_count) + " vertices)");
    out[k] = uint32_t(idx);
    seen[k] = true;
  }
  for (int k = 0; k < marker_count; ++k)
    if (!seen[k]) throw input_error(file, std::string("markers.") + marker_names()[k], "missing");
  std::set<uint32_t> distinct(out.begin(), out.end());
  if (distinct.size() != out.size()) {
    for (int a = 0; a < marker_count; ++a)
      for (int b = a + 1; b < marker_count; ++b)
        if (out[a] == out[b])
          throw input_error(file, std::string("markers.") + marker_names()[b],
                            std::string("same vertex as ") + marker_names()[a] + " (" + std::to_string(out[a]) + ")");
  }
  return out;
}

MarkerIndices load_markers(const std::string& path, uint32_t vertex_count) {
  return parse_markers(read_file(path), vertex_count, path);
}

std::string markers_to_json(const MarkerIndices& markers) {
  nlohmann::ordered_json m;
  for (int k = 0; k < marker_count; ++k) m[marker_names()[k]] = markers[k];
  nlohmann::ordered_json doc;
  doc["markers"] = m;
  return doc.dump(2) + "\n";
}

static glm::vec3 mean_of(const MarkerPoints& p, std::initializer_list<int> ids) {
  glm::vec3 s(0.0f);
  for (int i : ids) s += p[i];
  return s / float(ids.size());
}

FaceFrame face_frame(const MarkerPoints& p) {
  FaceFrame f;
  glm::vec3 mouth = mean_of(
      p, {mouth_corner_left, mouth_corner_right, upper_lip_top, upper_lip_bottom, lower_lip_top, lower_lip_bottom});
  glm::vec3 eyes = mean_of(p, {eye_left_inner, eye_left_outer, eye_right_inner, eye_right_outer});
  glm::vec3 left = mean_of(p, {mouth_corner_left, eye_left_inner, eye_left_outer});
  glm::vec3 right = mean_of(p, {mouth_corner_right, eye_right_inner, eye_right_outer});
  f.origin = mouth;
  f.size = glm::length(eyes - mouth);
  glm::vec3 up = eyes - mouth;
  glm::vec3 lateral = left - right;
  // Gram-Schmidt: y up, x lateral orthogonalised, z = x cross y (forward, out of the face).
  float ul = glm::length(up);
  if (ul > 0) f.y = up / ul;
  glm::vec3 x = lateral - glm::dot(lateral, f.y) * f.y;
  float xl = glm::length(x);
  if (xl > 0) f.x = x / xl;
  f.z = glm::cross(f.x, f.y);
  return f;
}

glm::vec3 face_forward(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                       const MarkerPoints& p) {
  glm::vec3 centre = mean_of(p, {mouth_corner_left, mouth_corner_right, upper_lip_top, upper_lip_bottom, lower_lip_top,
                                 lower_lip_bottom, eye_left_inner, eye_left_outer, eye_right_inner, eye_right_outer});
  const float size = face_frame(p).size;
  const float r2 = size * size;
  // Summed in double in triangle order: the same value on any thread count.
  glm::dvec3 sum(0.0);
  for (const glm::uvec3& t : triangles) {
    const glm::vec3 &a = positions[t.x], &b = positions[t.y], &c = positions[t.z];
    const glm::vec3 d = (a + b + c) / 3.0f - centre;
    if (!(glm::dot(d, d) <= r2)) continue;
    sum += glm::dvec3(glm::cross(b - a, c - a));
  }
  return glm::vec3(sum);
}

void check_marker_geometry(const MarkerPoints& p, const glm::vec3& face_forward, const std::string& file) {
  for (int k = 0; k < marker_count; ++k)
    if (!std::isfinite(p[k].x) || !std::isfinite(p[k].y) || !std::isfinite(p[k].z))
      throw input_error(file, std::string("markers.") + marker_names()[k], "the vertex position is not finite");
  glm::vec3 mouth = mean_of(
      p, {mouth_corner_left, mouth_corner_right, upper_lip_top, upper_lip_bottom, lower_lip_top, lower_lip_bottom});
  glm::vec3 eyes = mean_of(p, {eye_left_inner, eye_left_outer, eye_right_inner, eye_right_outer});
  float size = glm::length(eyes - mouth);
  float extent = 0.0f;
  for (int a = 0; a < marker_count; ++a)
    for (int b = a + 1; b < marker_count; ++b) extent = std::max(extent, glm::length(p[a] - p[b]));
  if (!(size > 1e-6f * std::max(extent, 1e-30f)) || extent <= 0.0f)
    throw input_error(file, "markers", "degenerate: the mouth markers and the eye markers coincide");
  // Collinear: all markers within a tiny distance of the line through mouth and eyes.
  glm::vec3 axis = (eyes - mouth) / size;
  float off_line = 0.0f;
  for (int k = 0; k < marker_count; ++k) {
    glm::vec3 d = p[k] - mouth;
    off_line = std::max(off_line, glm::length(d - glm::dot(d, axis) * axis));
  }
  if (off_line < 1e-3f * extent) throw input_error(file, "markers", "degenerate: all ten markers lie on one line");
  float mouth_width = glm::length(p[mouth_corner_left] - p[mouth_corner_right]);
  float eye_span =
      glm::length(mean_of(p, {eye_left_inner, eye_left_outer}) - mean_of(p, {eye_right_inner, eye_right_outer}));
  if (mouth_width < 1e-3f * extent || eye_span < 1e-3f * extent)
    throw input_error(file, "markers", "degenerate: the left and right markers coincide");
  // Left/right: the character's left is x of the face frame when z (= x cross y) looks where the
  // face looks. With the face's forward direction from its surface (face_forward), a swap shows as
  // z pointing back.
  if (glm::length(face_forward) > 0.0f) {
    FaceFrame f = face_frame(p);
    if (glm::dot(f.z, face_forward) < 0.0f)
      throw input_error(file, "markers",
                        "left and right are swapped: the *_left markers lie on the character's right "
                        "(left is the character's own left)");
  }
}

}  // namespace maskle
