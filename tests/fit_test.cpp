// The pipeline on the bundled example faces (CC0, copies of benchmark cases: MASKLE_BENCH_DIR/cases).
#include "maskle/fit.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "maskle/compare.h"
#include "maskle/gltf_io.h"

using namespace maskle;

namespace {

const std::string root = MASKLE_TEST_DATA;

struct Example {
  FaceScene face;
  MarkerIndices markers;
};

Example load_example(const std::string& name) {
  Example e;
  e.face = load_face(root + "/examples/" + name + "/face.glb");
  e.markers = load_markers(root + "/examples/" + name + "/markers.json", uint32_t(e.face.mesh.positions.size()));
  return e;
}

int joint_index(const FitResult& r, const std::string& name) {
  auto it = std::find(r.rig.joint_names.begin(), r.rig.joint_names.end(), name);
  return it == r.rig.joint_names.end() ? -1 : int(it - r.rig.joint_names.begin());
}

// The vertices within `radius` of a marker vertex.
std::vector<uint32_t> near(const FaceScene& f, uint32_t v, float radius) {
  std::vector<uint32_t> out;
  for (uint32_t i = 0; i < f.mesh.positions.size(); ++i)
    if (glm::length(f.mesh.positions[i] - f.mesh.positions[v]) < radius) out.push_back(i);
  return out;
}

int dominant(const FitResult& r, uint32_t v) {
  const uint32_t nj = uint32_t(r.rig.joint_names.size());
  const float* row = &r.dense_weights[size_t(v) * nj];
  return int(std::max_element(row, row + nj) - row);
}

// Weights land where the bones' names say: the lips' markers are dominated by their lip, never
// the other; the mouth corners carry their corner bone.
void expect_lips_right(const Example& e, const FitResult& r, float radius) {
  const int up = joint_index(r, "upper_lip"), lo = joint_index(r, "lower_lip");
  ASSERT_GE(up, 0) << "the rig has an upper_lip joint";
  ASSERT_GE(lo, 0) << "the rig has a lower_lip joint";
  for (uint32_t v : near(e.face, e.markers[upper_lip_top], radius)) {
    EXPECT_EQ(dominant(r, v), up) << "vertex " << v << " near upper_lip_top";
    EXPECT_NE(dominant(r, v), lo) << "vertex " << v << " near upper_lip_top";
  }
  for (uint32_t v : near(e.face, e.markers[lower_lip_bottom], radius)) {
    EXPECT_EQ(dominant(r, v), lo) << "vertex " << v << " near lower_lip_bottom";
  }
  const uint32_t nj = uint32_t(r.rig.joint_names.size());
  const int cl = joint_index(r, "mouth_corner_L"), cr = joint_index(r, "mouth_corner_R");
  EXPECT_GT(r.dense_weights[size_t(e.markers[mouth_corner_left]) * nj + cl], 0.2f) << "left corner";
  EXPECT_GT(r.dense_weights[size_t(e.markers[mouth_corner_right]) * nj + cr], 0.2f) << "right corner";
  EXPECT_LT(r.dense_weights[size_t(e.markers[mouth_corner_left]) * nj + cr], 0.05f)
      << "left corner has no right weight";
}

}  // namespace

TEST(Fit, PaperMethodPaperMaskleOnTheNeutralFace) {
  Example e = load_example("mh_neutral");
  Maskle m = load_maskle(root + "/maskles/paper.glb");
  FitResult r = fit_face(e.face.mesh, e.face.path, e.markers, m, fit_options_for(Method::paper));
  ASSERT_EQ(r.rig.joints.size(), e.face.mesh.positions.size()) << "one influence set per vertex, order kept";
  auto shrink = std::find_if(r.stages.begin(), r.stages.end(), [](const StageReport& s) { return s.name == "shrink"; });
  ASSERT_NE(shrink, r.stages.end()) << "the paper method shrinks";
  expect_lips_right(e, r, 0.002f);
}

TEST(Fit, DefaultMaskleIsAccurateOnAnotherFace) {
  Example e = load_example("mh_caricature");
  Maskle m = load_maskle(root + "/maskles/default.glb");
  FitResult r = fit_face(e.face.mesh, e.face.path, e.markers, m, fit_options_for(Method::maskle));
  expect_lips_right(e, r, 0.003f);
  SkinnedMesh gold = load_skinned(root + "/examples/mh_caricature/gold.glb");
  SkinnedMesh res;
  res.mesh = e.face.mesh;
  res.joint_names = r.rig.joint_names;
  res.weights = r.dense_weights;
  CompareResult c = compare_skins(gold, res, "gold", "result");
  EXPECT_LT(c.mean_percent, 1.0) << "accuracy regression on mh_caricature (0.78% when written)";
  EXPECT_GT(c.dominant_agreement, 0.92) << "dominant-group agreement regression on mh_caricature";
}

TEST(Fit, ResultsDoNotDependOnTheThreadCount) {
  Example e = load_example("mh_caricature");
  Maskle m = load_maskle(root + "/maskles/default.glb");
  std::vector<float> one, two;
  {
    auto limit = limit_threads(1);
    one = fit_face(e.face.mesh, e.face.path, e.markers, m, fit_options_for(Method::maskle)).dense_weights;
  }
  {
    auto limit = limit_threads(2);
    two = fit_face(e.face.mesh, e.face.path, e.markers, m, fit_options_for(Method::maskle)).dense_weights;
  }
  EXPECT_TRUE(one == two) << "bit-identical weights with 1 and 2 threads";
}

// A count of a fit's stage (-1 when absent).
double stage_count(const FitResult& r, const std::string& stage, const std::string& name) {
  for (const StageReport& s : r.stages)
    if (s.name == stage)
      for (const auto& c : s.counts)
        if (c.first == name) return c.second;
  return -1.0;
}

// The registration runs beside the settling of the markers when a second thread can take it, and
// is kept only when no marker moved: with a marker that moves and with none, the result equals
// the one-thread run, which settles first and registers after.
TEST(Fit, RegistrationBesideTheSettlingIsKeptOnlyWhenNoMarkerMoves) {
  Example e = load_example("mh_caricature");
  Maskle m = load_maskle(root + "/maskles/default.glb");
  FitOptions o = fit_options_for(Method::maskle);
  // A click 0.08 face sizes off (twice the hint's tolerance): the settling moves that marker.
  MarkerIndices off = e.markers;
  MarkerPoints points;
  for (int k = 0; k < marker_count; ++k) points[k] = e.face.mesh.positions[e.markers[k]];
  const float size = face_frame(points).size;
  const glm::vec3 at = e.face.mesh.positions[e.markers[2]];
  float best = 1e30f;
  for (uint32_t v = 0; v < e.face.mesh.positions.size(); ++v) {
    const float d = std::abs(glm::length(e.face.mesh.positions[v] - at) - 0.08f * size);
    if (d < best) best = d, off[2] = v;
  }
  for (const bool clicked_off : {false, true}) {
    const MarkerIndices& markers = clicked_off ? off : e.markers;
    FitResult one, two;
    {
      auto limit = limit_threads(1);
      one = fit_face(e.face.mesh, e.face.path, markers, m, o);
    }
    {
      auto limit = limit_threads(2);
      two = fit_face(e.face.mesh, e.face.path, markers, m, o);
    }
    const bool moved = stage_count(two, "settle_markers", "moved") > 0;
    EXPECT_EQ(moved, clicked_off) << "the clicked-off marker is moved, the given ones are not";
    EXPECT_EQ(stage_count(one, "registration", "beside_settling"), 0.0) << "one thread: settle, then register";
    EXPECT_EQ(stage_count(two, "registration", "beside_settling"), moved ? 0.0 : 1.0)
        << "two threads: the registration run beside is kept only when no marker moved";
    EXPECT_TRUE(one.dense_weights == two.dense_weights) << "bit-identical weights, moved=" << moved;
    EXPECT_TRUE(one.fitted_mask == two.fitted_mask) << "bit-identical fitted mask, moved=" << moved;
  }
}

// The settings a Maskle carries sit between the default method's defaults and the caller's
// overrides; the paper method and the envelope baseline do not take them.
TEST(Fit, MaskleSettingsOverTheMethodsDefaults) {
  Maskle m;
  EXPECT_EQ(with_maskle_settings(fit_options_for(Method::maskle), m).smooth.iterations,
            fit_options_for(Method::maskle).smooth.iterations)
      << "no setting: the method's default";
  m.fit.smooth = 15;
  EXPECT_EQ(with_maskle_settings(fit_options_for(Method::maskle), m).smooth.iterations, 15);
  EXPECT_EQ(with_maskle_settings(fit_options_for(Method::paper), m).smooth.iterations,
            fit_options_for(Method::paper).smooth.iterations)
      << "the paper method keeps the paper's two iterations";
  FitOptions envelope = fit_options_for(Method::maskle);
  envelope.transfer = TransferKind::envelope;
  EXPECT_EQ(with_maskle_settings(envelope, m).smooth.iterations, envelope.smooth.iterations)
      << "the envelope baseline keeps its own";
  EXPECT_TRUE(with_maskle_settings(fit_options_for(Method::maskle), m).registration.one_to_one)
      << "no one_to_one setting: the default (on)";
  m.fit.one_to_one = false;
  EXPECT_FALSE(with_maskle_settings(fit_options_for(Method::maskle), m).registration.one_to_one);
  Maskle r;
  r.fit.smooth_radius = 0.22;
  EXPECT_FLOAT_EQ(with_maskle_settings(fit_options_for(Method::maskle), r).smooth.radius, 0.22f);
  EXPECT_EQ(with_maskle_settings(fit_options_for(Method::paper), r).smooth.radius, 0.0f) << "not for the paper";
  FitOptions o = fit_options_for(Method::maskle);
  o.transfer_options.max_distance = 0.5f;
  EXPECT_EQ(with_maskle_settings(o, m).transfer_options.max_distance, 0.5f) << "other settings untouched";
}

// A carried radius is resolved on the face; one that would need more than max_radius_iterations
// smooths that many and says so.
TEST(Fit, SmoothingRadiusIsResolvedAndBounded) {
  Example e = load_example("mh_caricature");
  Maskle m = load_maskle(root + "/maskles/default.glb");
  m.fit.smooth_radius = 0.1;
  FitResult small = fit_face(e.face.mesh, e.face.path, e.markers, m, with_maskle_settings(fit_options_for(Method::maskle), m));
  const double n = stage_count(small, "smoothing", "iterations");
  EXPECT_GT(n, 0.0);
  EXPECT_LT(n, 64.0);
  EXPECT_TRUE(small.warnings.empty());
  m.fit.smooth_radius = 1.0;  // 100 x the iterations of 0.1
  FitResult big = fit_face(e.face.mesh, e.face.path, e.markers, m, with_maskle_settings(fit_options_for(Method::maskle), m));
  EXPECT_EQ(stage_count(big, "smoothing", "iterations"), 64.0);
  ASSERT_EQ(big.warnings.size(), 1u);
  EXPECT_NE(big.warnings[0].find("smoothing 64 (a narrower radius)"), std::string::npos) << big.warnings[0];
}
