// Tests of the preview renderer (src/preview/) on small faces made in code.
#include "maskle/preview.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/fit.h"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace maskle {
namespace {

// A flat "face" in the plane z = 0 (looking +Z, left +X, up +Y), 2 x 2 units, with the seven facial
// joints: the upper band is the upper lip, the lower half the jaw and lower lip, the top the brows.
SkinnedMesh face_like_skin(int n = 24) {
  SkinnedMesh s;
  s.mesh = test::grid(n, n, -1.0f, 1.0f, -1.0f, 1.0f);
  s.joint_names = {"root", "upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"};
  s.joint_parents = {-1, 0, 7, 0, 0, 0, 0, 0};  // lower_lip under the jaw
  s.joint_positions = {{0, 0, -1},    {0, 0.1f, 0},    {0, -0.1f, 0},    {0.4f, 0, 0},
                       {-0.4f, 0, 0}, {0.4f, 0.7f, 0}, {-0.4f, 0.7f, 0}, {0, 0, -1}};
  const size_t nj = s.joint_names.size();
  s.weights.assign(s.mesh.positions.size() * nj, 0.0f);
  for (size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const glm::vec3 p = s.mesh.positions[v];
    float* w = &s.weights[v * nj];
    if (p.y < -0.05f) {
      w[7] = 0.5f;
      w[2] = 0.5f;
    } else if (p.y > 0.05f && p.y < 0.3f) {
      w[1] = 1.0f;
    } else if (p.y > 0.5f) {
      w[p.x > 0.0f ? 5 : 6] = 1.0f;
    } else if (std::abs(p.y) <= 0.05f && std::abs(p.x) > 0.3f) {
      w[p.x > 0.0f ? 3 : 4] = 1.0f;
    } else {
      w[0] = 1.0f;
    }
  }
  return s;
}

float luminance(glm::u8vec3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

TEST(Preview, ColormapEndpointsAndMonotoneLuminance) {
  EXPECT_EQ(colormap(0.0f, Colormap::viridis), glm::u8vec3(68, 1, 84)) << "viridis(0)";
  EXPECT_EQ(colormap(1.0f, Colormap::viridis), glm::u8vec3(253, 231, 37)) << "viridis(1)";
  EXPECT_EQ(colormap(-3.0f, Colormap::viridis), colormap(0.0f, Colormap::viridis)) << "t is clamped below";
  EXPECT_EQ(colormap(7.0f, Colormap::magma), colormap(1.0f, Colormap::magma)) << "t is clamped above";
  for (Colormap m : {Colormap::viridis, Colormap::magma})
    for (int i = 1; i <= 100; ++i)
      EXPECT_GT(luminance(colormap(i / 100.0f, m)), luminance(colormap((i - 1) / 100.0f, m)) - 0.5f)
          << "luminance must grow with the weight, t = " << i / 100.0f;
}

TEST(Preview, HeatmapColoursMapWeights) {
  // Weight 0 on the left half (x < 0), 1 on the right half: a front view shows the character's left
  // (+X) on the image's right.
  const SkinnedMesh s = face_like_skin();
  std::vector<float> field(s.mesh.positions.size());
  for (size_t v = 0; v < field.size(); ++v) field[v] = s.mesh.positions[v].x > 0.0f ? 1.0f : 0.0f;
  PreviewFrame f;
  f.min = {-1.5f, -1.5f, 0};  // the plane fills the middle two thirds of the view
  f.max = {1.5f, 1.5f, 0};
  f.scene_diagonal = 3.0f;
  const Image img = render_field(s.mesh, field, f, PreviewView::front, 64, 64, Colormap::viridis);
  ASSERT_EQ(img.width, 64) << "the view's width";
  ASSERT_EQ(img.height, 64) << "the view's height";
  auto close_to = [](glm::u8vec3 px, glm::u8vec3 ref) {
    // px = ref * k for one shading factor k in (0.4, 1]: compare directions of the colours.
    const glm::vec3 a(px), b(ref);
    const float k = glm::dot(a, b) / glm::dot(b, b);
    return k > 0.4f && k <= 1.01f && glm::length(a - k * b) < 6.0f;
  };
  const glm::u8vec3 low = colormap(0.0f, Colormap::viridis), high = colormap(1.0f, Colormap::viridis);
  EXPECT_EQ(img.at(1, 1), glm::u8vec3(30, 32, 36)) << "the background";
  EXPECT_TRUE(close_to(img.at(16, 32), low)) << "weight 0 is viridis(0), got " << int(img.at(16, 32).x) << ","
                                             << int(img.at(16, 32).y) << "," << int(img.at(16, 32).z);
  EXPECT_TRUE(close_to(img.at(48, 32), high)) << "weight 1 is viridis(1), got " << int(img.at(48, 32).x) << ","
                                              << int(img.at(48, 32).y) << "," << int(img.at(48, 32).z);
  EXPECT_FALSE(close_to(img.at(16, 32), high)) << "the two halves must differ";
  // The same flat plane shaded and seen from the front lights both halves alike.
  const Image grey = render_shaded(s.mesh, f, PreviewView::front, 64, 64);
  EXPECT_EQ(grey.at(16, 32), grey.at(48, 32)) << "a flat plane facing the camera shades uniformly";
  EXPECT_NE(grey.at(16, 32), grey.at(0, 0)) << "the plane is not the background";
}

TEST(Preview, FrameAxesFromTheJoints) {
  const PreviewFrame f = preview_frame(face_like_skin());
  EXPECT_NEAR(f.left.x, 1.0f, 1e-5f) << "left from mouth_corner_R to mouth_corner_L";
  EXPECT_NEAR(f.up.y, 1.0f, 1e-5f) << "up from the lips to the brows";
  EXPECT_NEAR(f.forward.z, 1.0f, 1e-5f) << "forward = left x up";
  EXPECT_GT(f.size(), 1.9f) << "the facial vertices span the whole grid";
}

TEST(Preview, PosesMoveTheBonesVertices) {
  const SkinnedMesh s = face_like_skin();
  const PreviewFrame f = preview_frame(s);
  const auto rest = posed_positions(s, f, Expression::rest);
  const auto jaw = posed_positions(s, f, Expression::jaw_open);
  const auto lips = posed_positions(s, f, Expression::lips_apart);
  const auto brows = posed_positions(s, f, Expression::brows_raised);
  size_t lower = 0, upper = 0;
  for (size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const glm::vec3 p = s.mesh.positions[v];
    EXPECT_EQ(rest[v], p) << "the rest pose is the bind pose, vertex " << v;
    if (p.y < -0.05f) {
      ++lower;
      EXPECT_LT(jaw[v].y, p.y - 0.01f) << "jaw open moves the chin down, vertex " << v;
      EXPECT_LT(lips[v].y, p.y) << "lips apart moves the lower lip down, vertex " << v;
    }
    if (p.y > 0.05f && p.y < 0.3f) {
      ++upper;
      EXPECT_EQ(jaw[v], p) << "jaw open leaves the upper lip, vertex " << v;
      EXPECT_GT(lips[v].y, p.y) << "lips apart moves the upper lip up, vertex " << v;
    }
    if (p.y > 0.5f) EXPECT_GT(brows[v].y, p.y) << "brows raised, vertex " << v;
    if (p.y < 0.5f) EXPECT_EQ(brows[v], p) << "brows raised moves only the brows, vertex " << v;
  }
  EXPECT_GT(lower, 10u) << "the grid has lower-face vertices to check";
  EXPECT_GT(upper, 10u) << "the grid has upper-lip vertices to check";
  // lower_lip is a child of the jaw: opening the jaw carries the lower lip's vertices along; in a
  // flat rig (lower_lip under the root, as maskle writes) the jaw-open pose drives the lower lip too.
  for (int lip_parent : {7, 0}) {
    SkinnedMesh only_lip = s;
    only_lip.joint_parents[2] = lip_parent;
    const size_t nj = s.joint_names.size();
    for (size_t v = 0; v < s.mesh.positions.size(); ++v)
      if (s.mesh.positions[v].y < -0.05f) only_lip.weights[v * nj + 7] = 0.0f, only_lip.weights[v * nj + 2] = 1.0f;
    const auto carried = posed_positions(only_lip, f, Expression::jaw_open);
    size_t checked = 0;
    for (size_t v = 0; v < s.mesh.positions.size(); ++v)
      if (s.mesh.positions[v].y < -0.05f) {
        EXPECT_NEAR(glm::length(carried[v] - jaw[v]), 0.0f, 1e-5f)
            << "the lower lip follows the jaw (lower_lip parent " << lip_parent << "), vertex " << v;
        ++checked;
      }
    EXPECT_GT(checked, 10u) << "the grid has lower-lip vertices to check";
  }
}

TEST(Preview, SheetIsDeterministicAndThreadIndependent) {
  const SkinnedMesh result = face_like_skin(16);
  SkinnedMesh gold = result;
  for (float& w : gold.weights) w = w * 0.5f;  // rows renormalise to the same values ...
  gold.weights[0] = 1.0f;                      // ... but one vertex differs
  PreviewOptions o;
  o.tile = 96;
  o.result_file = "result.glb";
  o.gold_file = "gold.glb";
  MaskOverlay mask;
  mask.positions = {{-0.5f, -0.5f, 0.01f}, {0.5f, -0.5f, 0.01f}, {0.0f, 0.5f, 0.01f}};
  mask.triangles = {{0, 1, 2}};
  const std::string a = encode_png(render_preview_image(result, &gold, &mask, o));
  const std::string b = encode_png(render_preview_image(result, &gold, &mask, o));
  EXPECT_EQ(a, b) << "two renders of the same input give the same bytes";
  std::string c;
  {
    auto one = limit_threads(1);
    c = encode_png(render_preview_image(result, &gold, &mask, o));
  }
  EXPECT_EQ(a, c) << "one thread gives the same bytes as all";
  ASSERT_GT(a.size(), 8u) << "the PNG has at least its signature";
  EXPECT_EQ(a.substr(1, 3), "PNG") << "PNG signature";

  const Image plain = render_preview_image(result, nullptr, nullptr, o);
  EXPECT_EQ(plain.width, 4 * o.tile) << "columns x tile";
  const Image with_gold = render_preview_image(result, &gold, nullptr, o);
  EXPECT_GT(with_gold.height, plain.height) << "the gold adds heatmaps, the error map and the profile";
  const Image with_mask = render_preview_image(result, nullptr, &mask, o);
  EXPECT_GT(with_mask.height, plain.height) << "the mask adds its tiles";
  int orange = 0;
  for (int y = 0; y < with_mask.height; ++y)
    for (int x = 0; x < with_mask.width; ++x) orange += with_mask.at(x, y) == glm::u8vec3(255, 150, 30);
  EXPECT_GT(orange, 20) << "the mask's edges are drawn over the face";
}

TEST(Preview, PngRoundTrips) {
  Image img(7, 5, glm::u8vec3(10, 20, 30));
  img.set(3, 2, {255, 0, 128});
  img.set(-1, 0, {1, 2, 3});  // outside: ignored
  const std::string png = encode_png(img);
  int w = 0, h = 0, n = 0;
  unsigned char* data =
      stbi_load_from_memory(reinterpret_cast<const unsigned char*>(png.data()), int(png.size()), &w, &h, &n, 3);
  ASSERT_NE(data, nullptr) << "stb_image decodes what we wrote";
  EXPECT_EQ(w, 7) << "the decoded width";
  EXPECT_EQ(h, 5) << "the decoded height";
  EXPECT_TRUE(std::equal(img.rgb.begin(), img.rgb.end(), data)) << "the pixels survive the round trip";
  stbi_image_free(data);
}

TEST(Preview, ErrorPaths) {
  const SkinnedMesh result = face_like_skin(8);
  PreviewOptions o;
  o.tile = 64;
  o.result_file = "result.glb";
  o.gold_file = "gold.glb";
  SkinnedMesh other = face_like_skin(6);
  try {
    render_preview_image(result, &other, nullptr, o);
    ADD_FAILURE() << "a gold with other vertices must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << "a gold with other vertices is an input error";
    EXPECT_EQ(e.file(), "gold.glb") << "the error names the gold file";
    EXPECT_EQ(e.field(), "vertices") << "the error names the vertices";
  }
  PreviewOptions bad = o;
  bad.tile = 10;
  try {
    render_preview_image(result, nullptr, nullptr, bad);
    ADD_FAILURE() << "a tile of 10 pixels must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::usage) << "a bad tile size is a usage error";
    EXPECT_EQ(e.field(), "--tile") << "the error names --tile";
  }
  bad = o;
  bad.profile_bone = "nose";
  try {
    render_preview_image(result, nullptr, nullptr, bad);
    ADD_FAILURE() << "an unknown profile bone must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::usage) << "an unknown profile bone is a usage error";
    EXPECT_EQ(e.field(), "--profile-bone") << "the error names --profile-bone";
  }
  SkinnedMesh empty = result;
  empty.mesh.triangles.clear();
  try {
    render_preview_image(empty, nullptr, nullptr, o);
    ADD_FAILURE() << "a mesh without triangles must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::input) << "a mesh without triangles is an input error";
    EXPECT_EQ(e.file(), "result.glb") << "the error names the result file";
    EXPECT_EQ(e.field(), "meshes") << "the error names the meshes";
  }
  const PreviewFrame f = preview_frame(result);
  EXPECT_THROW(render_field(result.mesh, std::vector<float>(3, 0.0f), f, PreviewView::front, 8, 8),
               std::invalid_argument)
      << "a field that is not #V";
  EXPECT_THROW(render_shaded(result.mesh, f, PreviewView::front, 0, 8), std::invalid_argument) << "an empty view";
  try {
    write_png(Image(4, 4), std::string(MASKLE_TEST_TMP) + "/no/such/dir/x.png");
    ADD_FAILURE() << "an unwritable path must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::output) << "an unwritable path is an output error";
  }
}

TEST(Preview, FitPreviewOnTheExample) {
  // The real thing, small: the bundled face rigged through the library, written as DIR/preview.png.
  const std::string root = MASKLE_TEST_DATA;
  FaceScene face = load_face(root + "/examples/mh_neutral/face.glb");
  MarkerIndices markers =
      load_markers(root + "/examples/mh_neutral/markers.json", uint32_t(face.mesh.positions.size()));
  Maskle mk = load_maskle(root + "/maskles/default.glb");
  FitResult fit = fit_face(face.mesh, face.path, markers, mk, fit_options_for(Method::maskle));
  const SkinnedMesh skin = skinned_from_fit(face, fit);
  ASSERT_EQ(skin.weights.size(), face.mesh.positions.size() * fit.rig.joint_names.size())
      << "dense weights are #V x #J";
  for (size_t v = 0; v < face.mesh.positions.size(); v += 97) {
    float sum = 0.0f;
    for (size_t j = 0; j < fit.rig.joint_names.size(); ++j) sum += skin.weights[v * fit.rig.joint_names.size() + j];
    EXPECT_NEAR(sum, 1.0f, 1e-5f) << "dense weights of vertex " << v;
  }
  PreviewOptions o;
  o.tile = 128;
  const std::string dir = std::string(MASKLE_TEST_TMP) + "/preview_fit";
  const std::string path = write_fit_preview(face, fit, mk, dir, o);
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in.good()) << path;
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  int w = 0, h = 0, n = 0;
  unsigned char* data =
      stbi_load_from_memory(reinterpret_cast<const unsigned char*>(bytes.data()), int(bytes.size()), &w, &h, &n, 3);
  ASSERT_NE(data, nullptr) << "stb_image decodes the written preview";
  EXPECT_EQ(w, 4 * o.tile) << "the preview is columns x tile wide";
  // The jaw-open front view differs from the rest view: the bones move the face.
  stbi_image_free(data);
  const PreviewFrame f = preview_frame(skin);
  TriMesh posed = skin.mesh;
  posed.positions = posed_positions(skin, f, Expression::jaw_open);
  posed.normals.clear();
  TriMesh still = skin.mesh;
  still.normals.clear();
  EXPECT_NE(render_shaded(posed, f, PreviewView::front, 64, 64).rgb,
            render_shaded(still, f, PreviewView::front, 64, 64).rgb)
      << "opening the jaw changes the picture";
}

}  // namespace
}  // namespace maskle
