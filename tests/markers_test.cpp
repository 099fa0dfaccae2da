#include "maskle/markers.h"

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/error.h"

using namespace maskle;

static std::string good_json() {
  return R"({"markers": {"mouth_corner_left": 1, "mouth_corner_right": 2, "upper_lip_top": 3,
    "upper_lip_bottom": 4, "lower_lip_top": 5, "lower_lip_bottom": 6, "eye_left_inner": 7,
    "eye_left_outer": 8, "eye_right_inner": 9, "eye_right_outer": 10}})";
}

static std::string error_of(const std::string& text, uint32_t n = 100) {
  try {
    parse_markers(text, n, "m.json");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << e.message();
    return e.message();
  }
  return "";
}

TEST(Markers, ParsesTheBenchFormat) {
  MarkerIndices m = parse_markers(good_json(), 100, "m.json");
  EXPECT_EQ(m[mouth_corner_left], 1u) << "mouth_corner_left read from the file";
  EXPECT_EQ(m[eye_right_outer], 10u) << "eye_right_outer read from the file";
  EXPECT_EQ(parse_markers(markers_to_json(m), 100, "x"), m) << "round trip through markers_to_json";
}

TEST(Markers, RejectsBadFilesNamingTheField) {
  std::string j = good_json();
  EXPECT_NE(error_of("{").find("m.json: JSON syntax error"), std::string::npos) << error_of("{");
  EXPECT_NE(error_of("{}").find("markers"), std::string::npos) << "a file without markers names the markers field";
  std::string missing = j;
  missing.replace(missing.find("\"eye_right_outer\": 10"), 21, "\"nose\": 10");
  EXPECT_NE(error_of(missing).find("markers.nose"), std::string::npos) << "extra name: " << error_of(missing);
  std::string dup = j;
  dup.replace(dup.find("\"eye_right_outer\": 10"), 21, "\"eye_right_outer\": 10, \"eye_right_outer\": 11");
  EXPECT_NE(error_of(dup).find("markers.eye_right_outer: given more than once"), std::string::npos) << error_of(dup);
  const std::string twice = "{\"markers\": {}, " + j.substr(1);
  EXPECT_NE(error_of(twice).find("m.json: markers: given more than once"), std::string::npos) << error_of(twice);
  std::string same = j;
  same.replace(same.find("\"eye_right_outer\": 10"), 21, "\"eye_right_outer\": 9");
  EXPECT_NE(error_of(same).find("same vertex as eye_right_inner"), std::string::npos) << error_of(same);
  EXPECT_NE(error_of(j, 10).find("markers.eye_right_outer: vertex index 10 out of range"), std::string::npos)
      << error_of(j, 10);
  std::string neg = j;
  neg.replace(neg.find("\"eye_right_outer\": 10"), 21, "\"eye_right_outer\": -1");
  EXPECT_NE(error_of(neg).find("non-negative integer"), std::string::npos) << error_of(neg);
  std::string drop = j;
  drop.replace(drop.find(", \"eye_right_outer\": 10"), 22, "");
  EXPECT_NE(error_of(drop).find("markers.eye_right_outer: missing"), std::string::npos) << error_of(drop);
}

// A marker name elsewhere in the file (a value, a key of another object) is not a second marker.
TEST(Markers, NamesOutsideTheMarkersObjectAreNotDuplicates) {
  const std::string j = good_json();
  const std::string noted = R"({"note": "mouth_corner_left", "by": {"mouth_corner_left": 3}, )" + j.substr(1);
  EXPECT_EQ(parse_markers(noted, 100, "m.json"), parse_markers(j, 100, "m.json")) << error_of(noted);
}

TEST(Markers, FaceFrameOfCanonicalMarkers) {
  FaceFrame f = face_frame(test::canonical_markers());
  EXPECT_NEAR(f.x.x, 1.0f, 1e-3f) << "x is the character's left";
  EXPECT_GT(f.y.y, 0.99f) << "y is up (mouth to eyes)";
  EXPECT_GT(f.z.z, 0.99f) << "z is forward";
  EXPECT_GT(f.size, 0.6f) << "face size of the canonical markers is above 0.6";
  EXPECT_LT(f.size, 0.8f) << "face size of the canonical markers is below 0.8";
}

TEST(Markers, DetectsSwappedAndDegenerateMarkers) {
  MarkerPoints p = test::canonical_markers();
  EXPECT_NO_THROW(check_marker_geometry(p, {0, 0, 1}, "m.json"))
      << "canonical markers facing +Z pass the geometry check";
  MarkerPoints swapped = p;
  std::swap(swapped[mouth_corner_left], swapped[mouth_corner_right]);
  std::swap(swapped[eye_left_inner], swapped[eye_right_inner]);
  std::swap(swapped[eye_left_outer], swapped[eye_right_outer]);
  try {
    check_marker_geometry(swapped, {0, 0, 1}, "m.json");
    ADD_FAILURE() << "swapped markers accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.message()).find("swapped"), std::string::npos) << e.message();
  }
  MarkerPoints line;
  for (int k = 0; k < marker_count; ++k) line[k] = glm::vec3(0, float(k), 0);
  EXPECT_THROW(check_marker_geometry(line, {0, 0, 1}, "m.json"), Error) << "collinear markers";
  MarkerPoints same;
  same.fill(glm::vec3(1, 2, 3));
  EXPECT_THROW(check_marker_geometry(same, {0, 0, 1}, "m.json"), Error) << "coincident markers";
}

// Regression (fuzz_markers): a number overflowing a double made nlohmann throw out_of_range,
// which escaped parse_markers (the CLI said "internal error", exit 3, instead of bad input).
TEST(Markers, NumberOverflowIsABadFile) {
  const std::string text = R"({"markers": {"mouth_corner_left": 45e531}})";
  EXPECT_NE(error_of(text).find("out of range"), std::string::npos) << "input error naming the problem";
  EXPECT_NE(error_of(text).find("m.json"), std::string::npos) << "names the file";
}

// Markers clicked a few edges off land inside the mouth slit and the eye pockets, where the surface
// faces backward: the face's forward direction comes from the surface around them, so they are not
// refused, while markers whose left and right really are swapped still are.
TEST(Markers, NoisyMarkersInPocketsAreNotSwappedButARealSwapIs) {
  TriMesh face = test::grid(40, 40, -1.0f, 1.0f, -0.6f, 1.4f);
  // Backward-facing pockets (the slit's inner lips, the eyes' inner lids) just behind the front.
  auto pocket = [&](float x0, float x1, float y0, float y1) {
    TriMesh p = test::grid(6, 2, x0, x1, y0, y1, -0.03f);
    const uint32_t base = uint32_t(face.positions.size());
    for (const glm::vec3& q : p.positions) face.positions.push_back(q);
    for (const glm::uvec3& t : p.triangles) face.triangles.push_back({base + t.x, base + t.z, base + t.y});
  };
  pocket(-0.3f, 0.3f, -0.03f, 0.03f);
  pocket(0.15f, 0.5f, 0.68f, 0.74f);
  pocket(-0.5f, -0.15f, 0.68f, 0.74f);
  face.normals = vertex_normals(face.positions, face.triangles);
  auto nearest = [&](const glm::vec3& p, bool in_pocket) {
    uint32_t best = 0;
    float bd = 1e30f;
    for (uint32_t v = 0; v < face.positions.size(); ++v) {
      if ((face.normals[v].z < 0.0f) != in_pocket) continue;
      glm::vec3 d = face.positions[v] - p;
      d.z = 0.0f;
      if (glm::dot(d, d) < bd) bd = glm::dot(d, d), best = v;
    }
    return best;
  };
  const MarkerPoints canonical = test::canonical_markers();
  MarkerPoints p;
  glm::vec3 marker_normals(0.0f);
  for (int k = 0; k < marker_count; ++k) {
    const bool in_pocket = k != mouth_corner_left && k != mouth_corner_right && k != upper_lip_top &&
                           k != lower_lip_bottom;  // the slit's lips and all four eye corners
    const uint32_t v = nearest(canonical[k], in_pocket);
    p[k] = face.positions[v];
    marker_normals += face.normals[v];
  }
  ASSERT_LT(marker_normals.z, 0.0f) << "the markers' own normals point backward (the old forward direction)";
  const glm::vec3 forward = face_forward(face.positions, face.triangles, p);
  EXPECT_GT(glm::normalize(forward).z, 0.9f) << "the surface around the markers faces +Z";
  EXPECT_NO_THROW(check_marker_geometry(p, forward, "m.json"))
      << "the markers pass the check with the surface's forward direction";
  MarkerPoints swapped = p;
  std::swap(swapped[mouth_corner_left], swapped[mouth_corner_right]);
  std::swap(swapped[eye_left_inner], swapped[eye_right_inner]);
  std::swap(swapped[eye_left_outer], swapped[eye_right_outer]);
  try {
    check_marker_geometry(swapped, face_forward(face.positions, face.triangles, swapped), "m.json");
    ADD_FAILURE() << "swapped markers accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.message()).find("swapped"), std::string::npos) << e.message();
  }
  EXPECT_EQ(face_forward(face.positions, {}, p), glm::vec3(0.0f)) << "no surface: no direction";
}
