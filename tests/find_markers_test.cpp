// The automatic marker search (find_markers.h) on heads with known landmark positions, moved out
// of the glTF convention, and on shapes that are not faces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/find_markers.h"
#include "maskle/gltf_io.h"

using namespace maskle;

namespace {

const std::string root = MASKLE_TEST_DATA;

const Maskle& default_maskle() {
  static const Maskle m = load_maskle(root + "/maskles/default.glb");
  return m;
}

glm::mat3 rotation(float x_deg, float y_deg, float z_deg) {
  auto r = [](float d, glm::vec3 a) { return glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(d), a)); };
  return r(z_deg, {0, 0, 1}) * r(y_deg, {0, 1, 0}) * r(x_deg, {1, 0, 0});
}

// x -> scale * r * x + shift, normals recomputed.
TriMesh moved(TriMesh m, const glm::mat3& r, float scale, const glm::vec3& shift) {
  for (glm::vec3& p : m.positions) p = scale * (r * p) + shift;
  m.normals = vertex_normals(m.positions, m.triangles);
  return m;
}

void append(TriMesh& to, const TriMesh& add) {
  const uint32_t base = uint32_t(to.positions.size());
  to.positions.insert(to.positions.end(), add.positions.begin(), add.positions.end());
  for (const glm::uvec3& t : add.triangles) to.triangles.push_back(t + glm::uvec3(base));
}

// A head made in code: the default Maskle's mask (its vertices first, so the landmarks are its
// marker vertices) and a ball as the crown above and behind the forehead, the top of the head
// 1.7 S above the eyes as on the MakeHuman heads.
TriMesh mask_head(const Maskle& m) {
  TriMesh head;
  head.positions = m.positions;
  head.triangles = m.triangles;
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = m.positions[m.landmarks[k]];
  const FaceFrame f = face_frame(lm);
  const float eye_y =
      0.25f * (lm[eye_left_inner].y + lm[eye_left_outer].y + lm[eye_right_inner].y + lm[eye_right_outer].y);
  const float r = 0.6f * f.size;
  append(head, test::icosphere(3, r, glm::vec3(f.origin.x, eye_y + 1.7f * f.size - r, f.origin.z - 1.2f * f.size)));
  head.normals = vertex_normals(head.positions, head.triangles);
  return head;
}

float outer_eye_distance(const MarkerPoints& p) { return glm::length(p[eye_left_outer] - p[eye_right_outer]); }

// The positions of a case folder's markers.json on its face.
MarkerPoints given_points(const FaceScene& f, const std::string& dir) {
  const MarkerIndices mk = load_markers(dir + "/markers.json", uint32_t(f.mesh.positions.size()));
  MarkerPoints p;
  for (int k = 0; k < marker_count; ++k) p[k] = f.mesh.positions[mk[k]];
  return p;
}

// The bench data's MakeHuman case folders (mh_*), sorted; empty without the bench data.
std::vector<std::string> makehuman_bench_cases() {
  std::vector<std::string> out;
  const std::string dir = test::bench_dir();
  if (dir.empty() || !std::filesystem::exists(dir + "/cases/mh_asian_male_old")) return out;
  for (const auto& entry : std::filesystem::directory_iterator(dir + "/cases"))
    if (entry.path().filename().string().rfind("mh_", 0) == 0) out.push_back(entry.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

void expect_found(const TriMesh& face, const MarkerPoints& truth, float tolerance, const std::string& what) {
  MarkerSearch s;
  try {
    s = find_markers(face, default_maskle(), what);
  } catch (const Error& e) {
    FAIL() << what << ": " << e.what();
  }
  const float eye = outer_eye_distance(truth);
  for (int k = 0; k < marker_count; ++k) {
    EXPECT_LE(glm::length(face.positions[s.markers[k]] - truth[k]), tolerance * eye)
        << what << ": " << marker_names()[k];
    EXPECT_EQ(s.points[k], face.positions[s.markers[k]])
        << what << ": " << marker_names()[k] << ": the point is the marker vertex's position";
    EXPECT_GE(s.confidence[k], MarkerSearchOptions().min_confidence) << marker_names()[k];
    EXPECT_LE(s.confidence[k], 1.0f) << marker_names()[k] << ": confidence is at most 1";
  }
  std::printf("%s: residual %.3f unmatched %.3f\n", what.c_str(), s.residual, s.unmatched);
}

void expect_refused(const TriMesh& shape, const std::string& what) {
  try {
    MarkerSearch s = find_markers(shape, default_maskle(), what);
    ADD_FAILURE() << what << ": markers found on a shape that is no face (residual " << s.residual << ", unmatched "
                  << s.unmatched << ")";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::fit) << e.what();
    EXPECT_EQ(e.file(), what) << "the error names the face file";
    EXPECT_EQ(e.field(), "markers") << "the error names the markers field";
    EXPECT_NE(std::string(e.what()).find("no face found: "), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
    std::printf("%s: %s\n", what.c_str(), e.what());
  }
}

MarkerPoints moved_points(const MarkerPoints& p, const glm::mat3& r, float scale, const glm::vec3& shift) {
  MarkerPoints out;
  for (int k = 0; k < marker_count; ++k) out[k] = scale * (r * p[k]) + shift;
  return out;
}

struct Example {
  TriMesh mesh;
  MarkerPoints truth;
};
const Example& neutral_example() {
  static const Example e = [] {
    Example x;
    FaceScene f = load_face(root + "/examples/mh_neutral/face.glb");
    MarkerIndices mk = load_markers(root + "/examples/mh_neutral/markers.json", uint32_t(f.mesh.positions.size()));
    x.mesh = f.mesh;
    for (int k = 0; k < marker_count; ++k) x.truth[k] = f.mesh.positions[mk[k]];
    return x;
  }();
  return e;
}

// The example face and its true markers moved by `warp` (normals recomputed).
template <class Warp>
Example warped_example(const Warp& warp) {
  Example x = neutral_example();
  for (glm::vec3& p : x.mesh.positions) p = warp(p);
  x.mesh.normals = vertex_normals(x.mesh.positions, x.mesh.triangles);
  for (int k = 0; k < marker_count; ++k) x.truth[k] = warp(x.truth[k]);
  return x;
}

}  // namespace

TEST(FindMarkers, MaskHeadInTheConvention) {
  const Maskle& m = default_maskle();
  const TriMesh head = mask_head(m);
  MarkerPoints truth;
  for (int k = 0; k < marker_count; ++k) truth[k] = m.positions[m.landmarks[k]];
  expect_found(head, truth, 0.02f, "mask head");
}

TEST(FindMarkers, MaskHeadRotatedScaledMoved) {
  const Maskle& m = default_maskle();
  MarkerPoints truth;
  for (int k = 0; k < marker_count; ++k) truth[k] = m.positions[m.landmarks[k]];
  const struct {
    glm::vec3 deg;
    float scale;
    glm::vec3 shift;
  } cases[] = {{{15, -12, 10}, 100.0f, {20, -300, 7}},
               {{-18, 8, -14}, 1.0f, {0.5f, 1.2f, -0.3f}},
               {{0, 20, 0}, 0.01f, {0, 0, 0}}};
  for (const auto& c : cases) {
    const glm::mat3 r = rotation(c.deg.x, c.deg.y, c.deg.z);
    const TriMesh head = moved(mask_head(m), r, c.scale, c.shift);
    expect_found(head, moved_points(truth, r, c.scale, c.shift), 0.02f,
                 "mask head rotated " + std::to_string(int(c.deg.x)) + "/" + std::to_string(int(c.deg.y)) + "/" +
                     std::to_string(int(c.deg.z)));
  }
}

TEST(FindMarkers, ExampleFaceRotatedInCentimetres) {
  const Example& e = neutral_example();
  const glm::mat3 r = rotation(-14, 17, 9);
  const TriMesh face = moved(e.mesh, r, 100.0f, {12, 140, -30});
  expect_found(face, moved_points(e.truth, r, 100.0f, {12, 140, -30}), 0.05f, "mh_neutral rotated, cm");
}

TEST(FindMarkers, OrientationAndScaleOfTheFace) {
  const Example& e = neutral_example();
  const glm::mat3 r = rotation(10, -15, 0);
  const TriMesh face = moved(e.mesh, r, 2.0f, {0, 0, 0});
  const MarkerSearch s = find_markers(face, default_maskle(), "face");
  EXPECT_GT(glm::dot(s.orientation[2], r * glm::vec3(0, 0, 1)), std::cos(glm::radians(5.0f))) << "front";
  EXPECT_GT(glm::dot(s.orientation[1], r * glm::vec3(0, 1, 0)), std::cos(glm::radians(5.0f))) << "up";
  EXPECT_NEAR(s.scale, 2.0f, 0.1f) << "the default Maskle is the neutral face's own region";
  EXPECT_NEAR(s.face_size, 2.0f * face_frame(e.truth).size, 0.1f * face_frame(e.truth).size)
      << "the face size is twice the unscaled face's";
}

TEST(FindMarkers, SphereIsNoFace) { expect_refused(test::icosphere(4, 0.12f, {0, 1.6f, 0}), "sphere"); }

TEST(FindMarkers, BoxIsNoFace) {
  // A hand-sized box: six grids, outward normals.
  TriMesh box;
  const float h = 0.05f;
  for (int axis = 0; axis < 3; ++axis)
    for (float side : {-1.0f, 1.0f}) {
      TriMesh g = test::grid(12, 12, -h, h, -h, h, side * h);
      for (glm::vec3& p : g.positions) {
        glm::vec3 q = p;
        if (side < 0) q.x = -q.x;  // keep the winding outward
        p = axis == 2 ? q : axis == 0 ? glm::vec3(q.z, q.x, q.y) : glm::vec3(q.y, q.z, q.x);
      }
      append(box, g);
    }
  box.normals = vertex_normals(box.positions, box.triangles);
  expect_refused(box, "box");
}

TEST(FindMarkers, FaceSeenFromBehindIsRefused) {
  const Example& e = neutral_example();
  expect_refused(moved(e.mesh, rotation(0, 180, 0), 1.0f, {0, 0, 0}), "face from behind");
}

TEST(FindMarkers, EmptyMeshIsRefused) { expect_refused(TriMesh{}, "empty"); }

// The example face with its mouth widened by 35% (stretched sideways, most at the lip line, fading
// within about half a face size above and below): every marker, the corners with the lips, is
// found where the stretch put it.
TEST(FindMarkers, WidenedMouthIsFound) {
  const Example& e = neutral_example();
  const FaceFrame f = face_frame(e.truth);
  const glm::vec3 mouth = 0.5f * (e.truth[upper_lip_bottom] + e.truth[lower_lip_top]);
  auto widen = [&](glm::vec3 p) {
    const float dy = (p.y - mouth.y) / (0.25f * f.size);
    p.x = mouth.x + (p.x - mouth.x) * (1.0f + 0.35f * std::exp(-dy * dy));
    return p;
  };
  const Example w = warped_example(widen);
  expect_found(w.mesh, w.truth, 0.05f, "mh_neutral, mouth widened");
}

// The example face with its left eye lifted by 0.1 S (a bump of radius 0.3 S): the line between
// the outer eyes tilts, the face's midline does not. The symmetry plane is fitted to the face, so
// the four lip markers stay on the midline (started from the eyes alone they were 6-9% of the eye
// distance beside it).
TEST(FindMarkers, LiftedEyeDoesNotTiltTheMidline) {
  const Example& e = neutral_example();
  const FaceFrame f = face_frame(e.truth);
  const glm::vec3 c = e.truth[eye_left_outer];
  const float A = 0.1f * f.size, r = 0.3f * f.size;
  auto lift = [&](glm::vec3 p) {
    const glm::vec3 d = p - c;
    p.y += A * std::exp(-glm::dot(d, d) / (r * r));
    return p;
  };
  const Example w = warped_example(lift);
  expect_found(w.mesh, w.truth, 0.05f, "mh_neutral, left eye lifted");
  const MarkerSearch s = find_markers(w.mesh, default_maskle(), "lifted eye");
  const float eye = outer_eye_distance(w.truth);
  for (int k : {upper_lip_top, upper_lip_bottom, lower_lip_top, lower_lip_bottom})
    EXPECT_LE(glm::length(s.points[k] - w.truth[k]), 0.02f * eye) << marker_names()[k];
}

// The bundled mh_asian_male_old (CC0, a copy of the bench case): the registration puts its mouth
// corners 12.8% of the eye distance off (too wide and too deep); read off the slit's ends they
// are within 4%, every marker within 5%.
TEST(FindMarkers, OldFacesCornersAtTheSlitsEnds) {
  const std::string dir = root + "/examples/mh_asian_male_old";
  const FaceScene f = load_face(dir + "/face.glb");
  const MarkerPoints truth = given_points(f, dir);
  expect_found(f.mesh, truth, 0.05f, "mh_asian_male_old");
}

// Pursed lips (examples/mh_pursed_lips): the lower lip is pushed forward and curls. Compared
// with the rigidly posed template's normal the snap took the lip's front for lower_lip_bottom
// (5.1% of the eye distance off); with the registered normal, used unless the registration folded
// the mask there (MarkerSearchOptions::snap_fold_dot), the lip's lower edge (the given vertex).
TEST(FindMarkers, PursedLipsLowerEdgeWithTheRegisteredNormal) {
  const std::string dir = root + "/examples/mh_pursed_lips";
  const FaceScene f = load_face(dir + "/face.glb");
  const MarkerPoints truth = given_points(f, dir);
  expect_found(f.mesh, truth, 0.05f, "mh_pursed_lips");
  const MarkerSearch s = find_markers(f.mesh, default_maskle(), "pursed");
  EXPECT_LE(glm::length(s.points[lower_lip_bottom] - truth[lower_lip_bottom]), 0.02f * outer_eye_distance(truth))
      << "the lip's lower edge, not its front";
}

// The Bento head of the bench data (skipped without it), searched with the default (MakeHuman)
// template: accepted, every lip marker on its midline and within 5% of the eye distance, the median
// marker error under 5%. The mouth corners, 15% off, are the known miss (docs/algorithms/find-markers.md).
TEST(FindMarkers, BentoHeadWithTheDefaultTemplate) {
  const std::string dir = test::bench_dir() + "/cases/bento_ruth2";
  if (test::bench_dir().empty() || !std::filesystem::exists(dir))
    GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  const FaceScene f = load_face(dir + "/face.glb");
  const MarkerIndices mk = load_markers(dir + "/markers.json", uint32_t(f.mesh.positions.size()));
  MarkerSearch s;
  try {
    s = find_markers(f.mesh, default_maskle(), dir);
  } catch (const Error& e) {
    FAIL() << e.what();
  }
  MarkerPoints truth;
  for (int k = 0; k < marker_count; ++k) truth[k] = f.mesh.positions[mk[k]];
  const float eye = outer_eye_distance(truth);
  std::vector<float> err;
  for (int k = 0; k < marker_count; ++k) err.push_back(glm::length(f.mesh.positions[s.markers[k]] - truth[k]) / eye);
  for (int k : {upper_lip_top, upper_lip_bottom, lower_lip_top, lower_lip_bottom})
    EXPECT_LE(err[k], 0.05f) << marker_names()[k];
  std::sort(err.begin(), err.end());
  EXPECT_LE(0.5f * (err[4] + err[5]), 0.05f) << "median marker error";
}

// The MakeHuman faces of the bench data (skipped without it): every marker within 5% of the outer-eye
// distance of the given one. On mh_asian_male_old the registered mouth corners are 12.8% off (too
// wide and deep); read off the slit's ends they are within 4%.
TEST(FindMarkers, EveryMakeHumanBenchFaceWithinFivePercent) {
  const std::vector<std::string> cases = makehuman_bench_cases();
  if (cases.empty()) GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  for (const std::string& dir : cases) {
    const std::string name = std::filesystem::path(dir).filename().string();
    const FaceScene f = load_face(dir + "/face.glb");
    const MarkerIndices mk = load_markers(dir + "/markers.json", uint32_t(f.mesh.positions.size()));
    MarkerPoints truth;
    for (int k = 0; k < marker_count; ++k) truth[k] = f.mesh.positions[mk[k]];
    expect_found(f.mesh, truth, 0.05f, name);
  }
  EXPECT_GE(cases.size(), 10u) << "the bench's ten MakeHuman faces";
}

namespace {

// One 1 -> 4 midpoint subdivision (the example's vertices kept, one new vertex per edge): the same
// surface as another mesh, whose edges no longer join the template's vertices.
TriMesh subdivided(const TriMesh& m) {
  TriMesh out;
  out.positions = m.positions;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
  auto middle = [&](uint32_t a, uint32_t b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    const auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    out.positions.push_back(0.5f * (m.positions[a] + m.positions[b]));
    return mid[key] = uint32_t(out.positions.size() - 1);
  };
  for (const glm::uvec3& t : m.triangles) {
    const uint32_t ab = middle(t.x, t.y), bc = middle(t.y, t.z), ca = middle(t.z, t.x);
    out.triangles.push_back({t.x, ab, ca});
    out.triangles.push_back({ab, t.y, bc});
    out.triangles.push_back({ca, bc, t.z});
    out.triangles.push_back({ab, bc, ca});
  }
  out.normals = vertex_normals(out.positions, out.triangles);
  return out;
}

MarkerTemplate bundled_template(const std::string& file, int* loads = nullptr) {
  const std::string path = root + "/maskles/" + file;
  return {path, [path, loads]() {
            if (loads) ++*loads;
            return load_maskle(path);
          }};
}

}  // namespace

// The mesh coincidence (find_markers.h) with the default template: the MakeHuman examples share its
// mesh (the neutral face, and the caricature's other shape of it), the neutral face subdivided
// once (the same surface, another mesh) does not.
TEST(FindMarkers, MeshCoincidenceSeesTheTemplatesMesh) {
  const FaceScene neutral = load_face(root + "/examples/mh_neutral/face.glb");
  const FaceScene caricature = load_face(root + "/examples/mh_caricature/face.glb");
  const float shared = find_markers(neutral.mesh, default_maskle(), "neutral").coincidence;
  const float shape = find_markers(caricature.mesh, default_maskle(), "caricature").coincidence;
  const float other = find_markers(subdivided(neutral.mesh), default_maskle(), "subdivided").coincidence;
  std::printf("coincidence: neutral %.3f caricature %.3f subdivided %.3f\n", shared, shape, other);
  EXPECT_GE(shared, 0.9f) << "the template's own mesh";
  EXPECT_GE(shape, MarkerSearchOptions().min_coincidence) << "the template's mesh in another shape";
  EXPECT_LE(other, 0.2f) << "the same surface as another (denser) mesh";
}

// The template chosen among several: a face that shares the default template's mesh, searched with
// the paper Maskle (90 vertices, another mesh) first, gets the default as template, and its markers.
TEST(FindMarkers, AmongTemplatesTheOneWhoseMeshTheFaceShares) {
  const std::string dir = root + "/examples/mh_neutral";
  const FaceScene f = load_face(dir + "/face.glb");
  const MarkerIndices mk = load_markers(dir + "/markers.json", uint32_t(f.mesh.positions.size()));
  const Maskle paper = load_maskle(root + "/maskles/paper.glb");
  MarkerSearchOptions o;
  o.max_edge_ratio = 100.0f;  // the paper Maskle's few vertices are far coarser than any face
  MarkerSearch s;
  try {
    s = find_markers_among(f.mesh, paper, {bundled_template("default.glb")}, dir, o);
  } catch (const Error& e) {
    FAIL() << e.what();
  }
  EXPECT_EQ(s.template_index, 1u) << "the default template (the face shares its mesh)";
  EXPECT_GE(s.coincidence, o.min_coincidence);
  const MarkerSearch d = find_markers(f.mesh, default_maskle(), dir);
  for (int k = 0; k < marker_count; ++k) {
    EXPECT_EQ(s.markers[k], d.markers[k]) << marker_names()[k] << ": as the default template finds it";
    EXPECT_LE(glm::length(f.mesh.positions[s.markers[k]] - f.mesh.positions[mk[k]]),
              0.05f * glm::length(f.mesh.positions[mk[eye_left_outer]] - f.mesh.positions[mk[eye_right_outer]]))
        << marker_names()[k];
  }
}

// A face that shares the first template's mesh or surface: the others are not even loaded, and the
// markers are the first template's. A face of another mesh and surface far denser than the other
// template (the old face subdivided against the paper Maskle) skips it by the edge ratio: the first
// template's markers.
TEST(FindMarkers, AmongTemplatesTheFirstStandsUnlessAnotherCoincides) {
  const FaceScene f = load_face(root + "/examples/mh_caricature/face.glb");
  int loads = 0;
  const MarkerSearch s = find_markers_among(f.mesh, default_maskle(), {bundled_template("paper.glb", &loads)}, "car");
  EXPECT_EQ(loads, 0) << "the face shares the first template's mesh: no other is tried";
  EXPECT_EQ(s.template_index, 0u);
  EXPECT_EQ(s.markers, find_markers(f.mesh, default_maskle(), "car").markers);

  // The neutral face subdivided: another mesh, the first template's own surface (no residual).
  const TriMesh same = subdivided(load_face(root + "/examples/mh_neutral/face.glb").mesh);
  const MarkerSearch u = find_markers_among(same, default_maskle(), {bundled_template("paper.glb", &loads)}, "same");
  EXPECT_EQ(loads, 0) << "the face shares the first template's surface: no other is tried";
  EXPECT_LT(u.coincidence, MarkerSearchOptions{}.min_coincidence);
  EXPECT_EQ(u.template_index, 0u);
  EXPECT_EQ(u.shares, 1u) << "the surface";

  // The old face subdivided: neither the first template's mesh nor its surface, and far denser
  // than the paper Maskle.
  const TriMesh dense = subdivided(load_face(root + "/examples/mh_asian_male_old/face.glb").mesh);
  const MarkerSearch t = find_markers_among(dense, default_maskle(), {bundled_template("paper.glb", &loads)}, "dense");
  EXPECT_EQ(t.template_index, 0u);
  EXPECT_EQ(t.markers, find_markers(dense, default_maskle(), "dense").markers);
  double searched = 0.0, ratio = 0.0;
  bool searched_other = false;
  for (const auto& [name, value] : t.counts) {
    if (name == "templates_searched") searched = value;
    if (name == "edge_ratio_1") ratio = value;
    if (name == "coincidence_1" || name == "refused_1") searched_other = true;
  }
  EXPECT_EQ(loads, 1) << "loaded for its edge length";
  ASSERT_GT(ratio, 0.0) << "edge_ratio_1 recorded";
  EXPECT_EQ(t.shares, 0u);
  EXPECT_GT(1.0 / ratio, double(MarkerSearchOptions{}.max_edge_ratio)) << "the edge ratio decides";
  EXPECT_FALSE(searched_other) << "the paper Maskle's edges are far longer than the face's: not searched";
  EXPECT_EQ(searched, 1.0);
}

// Another template never makes the search fail: one that cannot be loaded (a broken file) leaves the
// first template's markers, recorded as refused_1 and named in a warning.
TEST(FindMarkers, AmongTemplatesABrokenOtherLeavesTheFirstsResult) {
  const FaceScene f = load_face(root + "/examples/mh_asian_male_old/face.glb");
  const MarkerSearch alone = find_markers(f.mesh, default_maskle(), "old");
  ASSERT_LT(alone.coincidence, MarkerSearchOptions{}.min_coincidence) << "the case needs the other template tried";
  const MarkerTemplate broken{"broken.glb",
                              []() -> Maskle { throw Error(ExitCode::input, "broken.glb", "skins", "no skin"); }};
  const MarkerSearch s = find_markers_among(f.mesh, default_maskle(), {broken}, "old");
  EXPECT_EQ(s.markers, alone.markers);
  EXPECT_EQ(s.template_index, 0u);
  bool refused = false;
  for (const auto& [name, value] : s.counts) refused = refused || name == "refused_1";
  EXPECT_TRUE(refused);
  ASSERT_FALSE(s.warnings.empty());
  EXPECT_NE(s.warnings.back().find("broken.glb"), std::string::npos) << s.warnings.back();
}

// The Bento head of the bench data (skipped without it) and the template chosen among the bundled
// Maskles: it shares the mesh of maskles/bento_ruth2.glb, which finds its markers (the default
// template puts the mouth corners 15% off, BentoHeadWithTheDefaultTemplate); every marker within
// 10% of the eye distance. Rotated and in centimetres alike.
TEST(FindMarkers, BentoHeadChoosesTheBentoTemplate) {
  const std::string dir = test::bench_dir() + "/cases/bento_ruth2";
  if (test::bench_dir().empty() || !std::filesystem::exists(dir))
    GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  const FaceScene f = load_face(dir + "/face.glb");
  const MarkerIndices mk = load_markers(dir + "/markers.json", uint32_t(f.mesh.positions.size()));
  // As given and moved: the template's mesh. Subdivided once: another mesh (no coincidence) on the
  // Ruth2 surface, so the Bento Maskle's rigid fit has no residual and it is chosen by the surface
  // (the default template puts the corners 14 % off); the subdivision keeps the original vertices
  // first, so the given markers' indices still hold.
  for (const std::string variant : {"as given", "moved", "subdivided"}) {
    const TriMesh face = variant == "moved"        ? moved(f.mesh, rotation(-20, 18, 0), 100.0f, {-7, 150, 0})
                         : variant == "subdivided" ? subdivided(f.mesh)
                                                   : f.mesh;
    MarkerSearch s;
    try {
      s = find_markers_among(face, default_maskle(), {bundled_template("bento_ruth2.glb")}, dir);
    } catch (const Error& e) {
      FAIL() << variant << ": " << e.what();
    }
    EXPECT_EQ(s.template_index, 1u) << variant << ": the Bento Maskle";
    if (variant == "subdivided") {
      EXPECT_EQ(s.shares, 1u) << "its surface";
      EXPECT_LT(s.coincidence, MarkerSearchOptions().min_coincidence) << "another mesh";
      EXPECT_LE(s.residual, MarkerSearchOptions().max_shape_residual);
    } else {
      EXPECT_EQ(s.shares, 2u) << variant << ": its mesh";
      EXPECT_GE(s.coincidence, MarkerSearchOptions().min_coincidence) << variant;
    }
    const float eye = glm::length(face.positions[mk[eye_left_outer]] - face.positions[mk[eye_right_outer]]);
    for (int k = 0; k < marker_count; ++k)
      EXPECT_LE(glm::length(face.positions[s.markers[k]] - face.positions[mk[k]]), 0.10f * eye)
          << variant << ": " << marker_names()[k];
  }
}

// The MakeHuman faces of the bench data (skipped without it) with the Bento Maskle as the other
// template: none shares its mesh, each keeps the default template's markers.
TEST(FindMarkers, MakeHumanBenchFacesKeepTheDefaultTemplate) {
  const std::vector<std::string> cases = makehuman_bench_cases();
  if (cases.empty()) GTEST_SKIP() << "bench data not found (MASKLE_BENCH_DIR)";
  for (const std::string& dir : cases) {
    const std::string name = std::filesystem::path(dir).filename().string();
    const FaceScene f = load_face(dir + "/face.glb");
    const MarkerSearch s = find_markers_among(f.mesh, default_maskle(), {bundled_template("bento_ruth2.glb")}, name);
    EXPECT_EQ(s.template_index, 0u) << name;
    EXPECT_EQ(s.markers, find_markers(f.mesh, default_maskle(), name).markers) << name;
  }
  EXPECT_GE(cases.size(), 10u);
}
