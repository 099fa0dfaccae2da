#include "maskle/transfer.h"

#include <gtest/gtest.h>

#include "helpers.h"
#include "maskle/fit.h"
#include "maskle/raycast.h"
#include "maskle/spatial.h"

using namespace maskle;

namespace {

// Weights of the test mask: joint 1 linear in x, joint 2 linear in y, the root the remainder.
float linear_weight(const glm::vec3& p, uint32_t j) { return j == 1 ? 0.3f * (p.x + 0.25f) : 0.3f * (p.y + 0.25f); }

// A mask over [-0.25, 1.25]^2 at z = 0 (vertices every 0.25) weighted by linear_weight. The test
// faces lie over [0, 1]^2, inside the mask's border, where rays meet its interior.
Maskle linear_mask() {
  TriMesh g = test::grid(6, 6, -0.25f, 1.25f, -0.25f, 1.25f, 0.0f);
  MarkerIndices lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = uint32_t(k);
  return test::maskle_from_mesh(g, {"a", "b"}, linear_weight, lm);
}

struct TransferRun {
  WeightRows w;
  TransferStats stats;
};

// Rays alone (the stage options these tests were written for): rays bounded at 0.25 face sizes,
// no normal gate, no fallback, no inpainting.
TransferOptions rays_only() {
  TransferOptions o;
  o.max_distance = 0.25f;
  o.min_normal_dot = -1.0f;
  o.closest_fallback = false;
  o.fallback_distance = 0.05f;
  o.inpaint = false;
  o.inpaint_distance = 0.1f;
  return o;
}

// Options under which every vertex whose ray misses is left to the inpainting (the fallback
// reaches almost nowhere, the inpainting everywhere).
TransferOptions inpaint_what_rays_miss(float sphere_scale) {
  TransferOptions o = rays_only();
  o.sphere_scale = sphere_scale;
  o.closest_fallback = true;
  o.fallback_distance = 1e-6f;
  o.inpaint = true;
  o.inpaint_distance = 5.0f;
  return o;
}

TransferRun run(const TriMesh& face, const Maskle& m, TransferOptions o) {
  RayCaster rays(m.positions, m.triangles);
  TriangleTree tree(m.positions, m.triangles);
  TransferRun r;
  r.w = transfer_weights(face, m, m.positions, rays, tree, 1.0f, o, &r.stats);
  return r;
}

}  // namespace

TEST(Transfer, ReproducesTheMaskWeightsAtItsVerticesAndSumsToOne) {
  Maskle m = linear_mask();
  for (Interpolation interp : {Interpolation::barycentric, Interpolation::shepard}) {
    TriMesh face = test::grid(4, 4, 0, 1, 0, 1, 0.02f);  // the mask's vertices, 2 cm in front
    TransferOptions o = rays_only();
    o.interpolation = interp;
    o.sphere_scale = 1.5f;
    TransferRun r = run(face, m, o);
    EXPECT_EQ(r.stats.ray_hits, face.positions.size()) << "every vertex hits the mask";
    for (size_t v = 0; v < face.positions.size(); ++v) {
      float sum = 0.0f;
      const glm::vec3 at(face.positions[v].x, face.positions[v].y, 0.0f);  // the mask vertex it lies on
      const float expected[3] = {1.0f - linear_weight(at, 1) - linear_weight(at, 2), linear_weight(at, 1),
                                 linear_weight(at, 2)};
      for (uint32_t j = 0; j < 3; ++j) {
        EXPECT_NEAR(r.w[v * 3 + j], expected[j], 1e-5f) << "vertex " << v << " joint " << j;
        sum += r.w[v * 3 + j];
      }
      EXPECT_NEAR(sum, 1.0f, 1e-6f) << "row " << v << " sums to one";
    }
  }
}

TEST(Transfer, InterpolatesBetweenVerticesAndCastsBothWays) {
  Maskle m = linear_mask();
  TriMesh face = test::grid(7, 7, 0.05f, 0.95f, 0.05f, 0.95f, -0.03f);  // behind the mask: the -normal ray hits
  TransferOptions o = rays_only();
  o.sphere_scale = 1.5f;
  TransferRun r = run(face, m, o);
  EXPECT_EQ(r.stats.ray_hits, face.positions.size()) << "every face vertex behind the mask is hit by its ray";
  for (size_t v = 0; v < face.positions.size(); ++v)
    EXPECT_NEAR(r.w[v * 3 + 1], linear_weight(face.positions[v], 1), 1e-5f)
        << "barycentric reproduces a linear field, vertex " << v;
}

TEST(Transfer, VerticesWithoutAHitStayOnTheRoot) {
  Maskle m = linear_mask();
  TriMesh face = test::grid(2, 2, 3, 4, 3, 4, 0.0f);  // beside the mask: outside the sphere
  TransferRun r = run(face, m, rays_only());
  for (size_t v = 0; v < face.positions.size(); ++v) EXPECT_EQ(r.w[v * 3], 1.0f) << "vertex " << v << " on the root";
  EXPECT_EQ(r.stats.ray_hits, 0u) << "no ray hits a face beside the mask";
  EXPECT_EQ(r.stats.unweighted, face.positions.size()) << "every vertex beside the mask is left unweighted";
}

TEST(Transfer, RobustFallbackAndInpainting) {
  Maskle m = linear_mask();
  // A face grid a bit larger than the mask: border vertices' rays miss.
  TriMesh face = test::grid(16, 16, -0.4f, 1.4f, -0.4f, 1.4f, 0.01f);
  TransferOptions o = rays_only();
  o.sphere_scale = 2.0f;
  o.min_normal_dot = 0.5f;
  o.closest_fallback = true;
  o.fallback_distance = 0.05f;
  o.inpaint = true;
  o.inpaint_distance = 0.2f;
  TransferRun r = run(face, m, o);
  EXPECT_GT(r.stats.ray_hits, 0u) << "the face over the mask is hit by rays";
  EXPECT_GT(r.stats.fallback_hits + r.stats.inpainted, 0u) << "the border is filled";
  for (size_t v = 0; v < face.positions.size(); ++v) {
    float sum = r.w[v * 3] + r.w[v * 3 + 1] + r.w[v * 3 + 2];
    EXPECT_NEAR(sum, 1.0f, 1e-5f) << "row " << v;
    for (int j = 0; j < 3; ++j) EXPECT_GE(r.w[v * 3 + j], 0.0f) << "row " << v;
  }
}

// Two strips beside the mask whose rays miss (the fallback is off by distance) are two separate
// parts of the inpainting: each is solved on its own and takes the constant value of the column it
// borders (the mask's weight depends on x only), whatever the thread count.
TEST(Transfer, InpaintsSeparatePartsIndependently) {
  TriMesh g = test::grid(6, 6, -0.25f, 1.25f, -0.25f, 1.25f, 0.0f);
  MarkerIndices lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = uint32_t(k);
  auto in_x = [](const glm::vec3& p, uint32_t j) { return j == 1 ? 0.3f * (p.x + 0.25f) : 0.0f; };
  Maskle m = test::maskle_from_mesh(g, {"a", "b"}, in_x, lm);
  const int nx = 20, ny = 10;
  const float x0 = -1.13f, x1 = 2.13f, step = (x1 - x0) / nx;
  TriMesh face = test::grid(nx, ny, x0, x1, 0.0f, 1.0f, 0.01f);  // columns 6..14 over the mask
  const TransferOptions o = inpaint_what_rays_miss(2.5f);
  WeightRows w1, w2;
  TransferRun r;
  {
    auto limit = limit_threads(1);
    w1 = run(face, m, o).w;
  }
  {
    auto limit = limit_threads(2);
    r = run(face, m, o);
    w2 = r.w;
  }
  EXPECT_EQ(w1, w2) << "the same weights with 1 and 2 threads";
  EXPECT_EQ(r.stats.ray_hits, uint32_t(9 * (ny + 1))) << "the 9 columns over the mask are ray hits";
  EXPECT_EQ(r.stats.inpainted, uint32_t(12 * (ny + 1))) << "6 columns on each side";
  const float left = in_x({x0 + 6 * step, 0, 0}, 1), right = in_x({x0 + 14 * step, 0, 0}, 1);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      if (i >= 6 && i <= 14) continue;
      const size_t v = size_t(j * (nx + 1) + i);
      EXPECT_NEAR(r.w[v * 3 + 1], i < 6 ? left : right, 1e-5f) << "column " << i << " row " << j;
      EXPECT_NEAR(r.w[v * 3 + 2], 0.0f, 1e-6f) << "column " << i << " row " << j << ": joint b gets no weight";
    }
}

// A gap between two mask patches with different weights: the vertices over the gap are inpainted
// by solving the Laplace equation (their border is not one constant row), so at every one of them
// each weight is the mean of its edge neighbours' and lies between the border's extremes.
TEST(Transfer, InpaintingBetweenDifferentBordersIsHarmonic) {
  TriMesh left = test::grid(4, 12, -0.25f, 0.25f, -0.1f, 1.1f, 0.0f);
  TriMesh right = test::grid(4, 12, 0.75f, 1.25f, -0.1f, 1.1f, 0.0f);
  TriMesh mask = left;
  const uint32_t offset = uint32_t(mask.positions.size());
  mask.positions.insert(mask.positions.end(), right.positions.begin(), right.positions.end());
  mask.normals.insert(mask.normals.end(), right.normals.begin(), right.normals.end());
  for (const glm::uvec3& t : right.triangles) mask.triangles.push_back(t + offset);
  MarkerIndices lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = uint32_t(k);
  auto weight = [](const glm::vec3& p, uint32_t j) { return j == 1 ? (p.x < 0.5f ? 0.8f : 0.2f) : 0.1f + 0.1f * p.y; };
  Maskle m = test::maskle_from_mesh(mask, {"a", "b"}, weight, lm);
  const int nx = 14, ny = 10;  // x every 0.1 from -0.2: columns 5..9 (x 0.3..0.7) over the gap
  TriMesh face = test::grid(nx, ny, -0.2f, 1.2f, 0.0f, 1.0f, 0.01f);
  TransferRun r = run(face, m, inpaint_what_rays_miss(2.0f));
  EXPECT_EQ(r.stats.inpainted, uint32_t(5 * (ny + 1))) << "the 5 columns over the gap are inpainted";
  const Adjacency adj = vertex_adjacency(uint32_t(face.positions.size()), face.triangles);
  for (int j = 0; j <= ny; ++j)
    for (int i = 5; i <= 9; ++i) {
      const uint32_t v = uint32_t(j * (nx + 1) + i);
      for (uint32_t k = 0; k < 3; ++k) {
        double mean = 0.0;
        for (uint32_t e = adj.offsets[v]; e < adj.offsets[v + 1]; ++e) mean += r.w[size_t(adj.neighbours[e]) * 3 + k];
        mean /= adj.degree(v);
        EXPECT_NEAR(r.w[size_t(v) * 3 + k], mean, 1e-5) << "vertex " << v << " joint " << k;
      }
      const float a = r.w[size_t(v) * 3 + 1];
      EXPECT_GT(a, 0.2f + 1e-3f) << "column " << i << " row " << j;
      EXPECT_LT(a, 0.8f - 1e-3f) << "column " << i << " row " << j;
      if (i > 5) EXPECT_LT(a, r.w[size_t(v - 1) * 3 + 1]) << "falls from the left patch's 0.8 to the right's 0.2";
    }
}
