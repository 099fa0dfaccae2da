#include "maskle/placement.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "helpers.h"
#include "maskle/error.h"
#include "maskle/gltf_io.h"

using namespace maskle;

static Maskle landmark_mask() {
  TriMesh m;
  MarkerPoints p = test::canonical_markers();
  MarkerIndices lm;
  for (int k = 0; k < marker_count; ++k) {
    m.positions.push_back(p[k]);
    lm[k] = uint32_t(k);
  }
  m.positions.push_back({0.0f, 0.3f, 0.2f});
  m.triangles = {{0, 1, 10}};
  return test::maskle_from_mesh(
      m, {}, [](const glm::vec3&, uint32_t) { return 0.0f; }, lm);
}

TEST(Placement, RecoversAKnownSimilarityTransform) {
  Maskle mask = landmark_mask();
  const float s = 1.7f;
  const glm::mat3 R = glm::mat3(glm::rotate(glm::mat4(1.0f), 0.6f, glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f))));
  const glm::vec3 t(0.4f, -2.0f, 5.0f);
  MarkerPoints face;
  for (int k = 0; k < marker_count; ++k) face[k] = s * (R * mask.positions[k]) + t;
  PlacementOptions o;
  o.front_offset = 0.0f;
  Placement pl = place_maskle(mask, face, nullptr, o);
  EXPECT_NEAR(pl.scale, s, 1e-4f) << "scale";
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(pl.rotation[c][r], R[c][r], 1e-4f) << "rotation " << c << "," << r;
  EXPECT_LT(pl.landmark_rms, 1e-4f) << "landmarks land on the markers";
  for (const glm::vec3& p : mask.positions) {
    glm::vec3 expected = s * (R * p) + t;
    EXPECT_LT(glm::length(pl.apply(p) - expected), 1e-4f) << "vertex placed like the similarity";
  }
  const glm::vec3 back = -face_frame(test::canonical_markers()).z;
  EXPECT_GT(glm::dot(pl.tongue_direction, R * back), 0.9999f) << "no tongue: beta is the mask's back axis";
}

TEST(Placement, AimsTheTongueAtTheMouthSlit) {
  Maskle mask = landmark_mask();
  MarkerPoints face;
  for (int k = 0; k < marker_count; ++k) face[k] = mask.positions[k];
  // Move only the face's slit markers down: the mask must follow across the tongue direction.
  face[upper_lip_bottom].y -= 0.05f;
  face[lower_lip_top].y -= 0.05f;
  PlacementOptions o;
  o.front_offset = 0.0f;
  Placement pl = place_maskle(mask, face, nullptr, o);
  glm::vec3 slit = 0.5f * (pl.apply(mask.positions[upper_lip_bottom]) + pl.apply(mask.positions[lower_lip_top]));
  glm::vec3 target = 0.5f * (face[upper_lip_bottom] + face[lower_lip_top]);
  glm::vec3 d = slit - target;
  d -= glm::dot(d, pl.tongue_direction) * pl.tongue_direction;
  EXPECT_LT(glm::length(d), 1e-5f) << "the slit lies on the tongue's line";
}

// ---- Face-likeness of the markers (check_face_likeness) ------------------------------------------

namespace {

const std::string kRoot = MASKLE_TEST_DATA;

const Maskle& bundled_maskle(const std::string& name) {
  static std::map<std::string, Maskle> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, load_maskle(kRoot + "/maskles/" + name)).first;
  return it->second;
}

FaceLikeness measures_of(const Maskle& maskle, const std::vector<glm::vec3>& positions, const MarkerIndices& idx) {
  MarkerPoints p;
  for (int k = 0; k < marker_count; ++k) p[k] = positions[idx[k]];
  return face_likeness(p, place_on_face(maskle, p));
}

// The error check_face_likeness throws with the default bounds, or "" when it accepts.
std::string refusal(const FaceLikeness& m) {
  try {
    check_face_likeness(m, FaceCheckOptions{}, "face.glb");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::fit) << "a non-face is a fit error (exit 3)";
    return e.message();
  }
  return "";
}

// Markers each moved to a random vertex exactly `rings` edge rings away (bench/noisy_markers.py's
// draw), kept distinct.
MarkerIndices jittered(const MarkerIndices& given, const Adjacency& adj, int rings, std::mt19937& rng) {
  MarkerIndices out{};
  std::set<uint32_t> taken;
  for (int k = 0; k < marker_count; ++k) {
    std::set<uint32_t> seen{given[k]}, front{given[k]};
    for (int r = 0; r < rings; ++r) {
      std::set<uint32_t> next;
      for (uint32_t v : front)
        for (uint32_t i = adj.offsets[v]; i < adj.offsets[v + 1]; ++i)
          if (seen.insert(adj.neighbours[i]).second) next.insert(adj.neighbours[i]);
      front = next;
    }
    std::vector<uint32_t> ring;
    for (uint32_t v : front)
      if (!taken.count(v)) ring.push_back(v);
    out[k] = ring.empty() ? given[k] : ring[std::uniform_int_distribution<size_t>(0, ring.size() - 1)(rng)];
    taken.insert(out[k]);
  }
  return out;
}

struct Extremes {
  float rms = 0.0f, eye_height = 1e9f, ratio_low = 1e9f, ratio_high = 0.0f;
  void add(const FaceLikeness& m) {
    rms = std::max(rms, m.landmark_rms);
    eye_height = std::min(eye_height, m.eye_height);
    ratio_low = std::min(ratio_low, m.mouth_eye_ratio);
    ratio_high = std::max(ratio_high, m.mouth_eye_ratio);
  }
};

// Every face of `dir`/<case>/{face.glb, markers.json}, with its markers and with them one and two
// rings off (8 draws each), under both bundled Maskles: accepted. Prints the extreme measures
// (docs/algorithms/placement.md lists them).
void expect_faces_accepted(const std::string& dir, const std::vector<std::string>& cases) {
  for (const std::string& maskle_file : {std::string("default.glb"), std::string("paper.glb")}) {
    const Maskle& maskle = bundled_maskle(maskle_file);
    Extremes given, ring1, ring2;
    for (const std::string& c : cases) {
      const FaceScene face = load_face(dir + "/" + c + "/face.glb");
      const MarkerIndices idx = load_markers(dir + "/" + c + "/markers.json", uint32_t(face.mesh.positions.size()));
      const FaceLikeness m = measures_of(maskle, face.mesh.positions, idx);
      given.add(m);
      EXPECT_EQ(refusal(m), "") << c << " with " << maskle_file << ": a real face with its markers is accepted";
      const Adjacency adj = vertex_adjacency(uint32_t(face.mesh.positions.size()), face.mesh.triangles);
      for (int rings : {1, 2}) {
        std::mt19937 rng(uint32_t(1000 * rings + c.size()));
        for (int draw = 0; draw < 8; ++draw) {
          const FaceLikeness j = measures_of(maskle, face.mesh.positions, jittered(idx, adj, rings, rng));
          (rings == 1 ? ring1 : ring2).add(j);
          EXPECT_EQ(refusal(j), "") << c << " with " << maskle_file << ", markers " << rings << " rings off (draw "
                                    << draw << "): accepted";
        }
      }
    }
    for (const auto& [name, e] :
         {std::pair<const char*, Extremes>{"given", given}, {"1 ring", ring1}, {"2 rings", ring2}})
      std::printf("%s, %s markers: max landmark_rms %.3f, min eye_height %.3f, mouth_eye_ratio %.3f .. %.3f\n",
                  maskle_file.c_str(), name, e.rms, e.eye_height, e.ratio_low, e.ratio_high);
  }
}

}  // namespace

TEST(FaceLikeness, TheExamplesAreAcceptedAlsoWithMarkersRingsOff) {
  expect_faces_accepted(kRoot + "/examples", {"mh_neutral", "mh_caricature"});
}

TEST(FaceLikeness, EveryBenchFaceIsAcceptedAlsoWithMarkersRingsOff) {
  const std::string cases = test::bench_dir() + "/cases";
  std::vector<std::string> names;
  for (const char* c : {"mh_neutral", "mh_african_female", "mh_asian_male_old", "mh_child", "mh_heavy", "mh_caricature",
                        "mh_mouth_open", "mh_fullbody", "bento_ruth2", "mh_remeshed", "mh_remeshed_dense"})
    if (std::ifstream(cases + "/" + c + "/face.glb")) names.push_back(c);
  if (names.empty()) GTEST_SKIP() << "benchmark cases not found in " << cases << " (set MASKLE_BENCH_DIR)";
  EXPECT_EQ(names.size(), 11u) << "all eleven benchmark cases are present";
  expect_faces_accepted(cases, names);
}

TEST(FaceLikeness, ACubeAndASphereAreRefused) {
  // The 24-vertex cube of a textured box (four vertices per side, sides +x, -x, +y, -y, +z, -z)
  // with markers 0..9, as `maskle fit -m` with the first ten vertices would take them.
  TriMesh cube;
  const glm::vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int side = 0; side < 6; ++side) {
    const glm::vec3 n = axes[side / 2] * (side % 2 ? -1.0f : 1.0f);
    const glm::vec3 u = axes[(side / 2 + 1) % 3], v = glm::cross(n, u);
    for (glm::vec2 c : {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)})
      cube.positions.push_back(0.5f * (n + c.x * u + c.y * v));
  }
  const TriMesh sphere = test::icosphere(2, 0.1f);
  MarkerIndices first{};
  for (int k = 0; k < marker_count; ++k) first[k] = uint32_t(k);
  for (const std::string& maskle_file : {std::string("default.glb"), std::string("paper.glb")}) {
    const Maskle& maskle = bundled_maskle(maskle_file);
    for (const auto& [name, mesh] : {std::pair<const char*, const TriMesh*>{"cube", &cube}, {"sphere", &sphere}}) {
      const FaceLikeness m = measures_of(maskle, mesh->positions, first);
      std::printf("%s, %s with markers 0..9: landmark_rms %.3f, eye_height %.3f, mouth_eye_ratio %.3f\n",
                  maskle_file.c_str(), name, m.landmark_rms, m.eye_height, m.mouth_eye_ratio);
      const std::string why = refusal(m);
      EXPECT_NE(why, "") << name << " with markers 0..9 (" << maskle_file << "): refused";
      EXPECT_NE(why.find("do not describe a face"), std::string::npos) << "the refusal says why: " << why;
      EXPECT_NE(why.find("--force"), std::string::npos) << "the refusal names the override: " << why;
    }
  }
}

TEST(FaceLikeness, EachMeasureRefusesOnItsOwnAndTheOverrideAccepts) {
  FaceLikeness ok{0.05f, 0.8f, 0.8f};
  EXPECT_EQ(refusal(ok), "") << "face-like measures pass";
  FaceLikeness rms = ok, low = ok, narrow = ok, wide = ok;
  rms.landmark_rms = FaceCheckOptions{}.max_landmark_rms * 1.01f;
  low.eye_height = FaceCheckOptions{}.min_eye_height * 0.99f;
  narrow.mouth_eye_ratio = FaceCheckOptions{}.min_mouth_eye_ratio * 0.99f;
  wide.mouth_eye_ratio = FaceCheckOptions{}.max_mouth_eye_ratio * 1.01f;
  EXPECT_NE(refusal(rms).find("similarity fit's residual"), std::string::npos) << "residual above its bound";
  EXPECT_NE(refusal(low).find("eye markers"), std::string::npos) << "eyes not above the mouth";
  EXPECT_NE(refusal(narrow).find("mouth width"), std::string::npos) << "mouth too narrow for the eyes";
  EXPECT_NE(refusal(wide).find("mouth width"), std::string::npos) << "mouth too wide for the eyes";
  FaceLikeness nan = ok;
  nan.landmark_rms = std::nanf("");
  EXPECT_NE(refusal(nan), "") << "a NaN measure is refused, not passed";
  FaceCheckOptions forced;
  forced.enabled = false;
  EXPECT_NO_THROW(check_face_likeness(rms, forced, "face.glb")) << "--force (enabled = false) accepts";
}
