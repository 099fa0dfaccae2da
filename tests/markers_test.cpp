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
  EXPECT_EQ(m[mouth_corner_left], 1u);
  EXPECT_EQ(m[eye_right_outer], 10u);
  EXPECT_EQ(parse_markers(markers_to_json(m), 100, "x"), m) << "round trip through markers_to_json";
}

TEST(Markers, RejectsBadFilesNamingTheField) {
  std::string j = good_json();
  EXPECT_NE(error_of("{").find("m.json: JSON syntax error"), std::string::npos) << error_of("{");
  EXPECT_NE(error_of("{}").find("markers"), std::string::npos);
  std::string missing = j;
  missing.replace(missing.find("\"eye_right_outer\": 10"), 21, "\"nose\": 10");
  EXPECT_NE(error_of(missing).find("markers.nose"), std::string::npos) << "extra name: " << error_of(missing);
  std::string dup = j;
  dup.replace(dup.find("\"eye_right_outer\": 10"), 21, "\"eye_right_outer\": 10, \"eye_right_outer\": 11");
  EXPECT_NE(error_of(dup).find("more than once"), std::string::npos) << error_of(dup);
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

TEST(Markers, FaceFrameOfCanonicalMarkers) {
  FaceFrame f = face_frame(test::canonical_markers());
  EXPECT_NEAR(f.x.x, 1.0f, 1e-3f) << "x is the character's left";
  EXPECT_GT(f.y.y, 0.99f) << "y is up (mouth to eyes)";
  EXPECT_GT(f.z.z, 0.99f) << "z is forward";
  EXPECT_GT(f.size, 0.6f);
  EXPECT_LT(f.size, 0.8f);
}

TEST(Markers, DetectsSwappedAndDegenerateMarkers) {
  MarkerPoints p = test::canonical_markers();
  EXPECT_NO_THROW(check_marker_geometry(p, {0, 0, 1}, "m.json"));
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
