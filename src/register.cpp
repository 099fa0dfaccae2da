// Non-rigid final fit of the placed Maskle (the default method's replacement for the constant
// tongue force of Evans et al. 2009, section 3.2.2; documented in docs/algorithms/register.md).
//
// The paper's active surface moves every mask vertex by a smoothing force (alpha, eq. 3) plus a
// push along the tongue (beta), and freezes it on contact. A mask that already lies on the face
// after placement needs the push toward the *closest face point* instead, and the smoothing as a
// regulariser of the motion. Each round solves for a displacement field u of the mask vertices:
//   minimise  sum_i w_i |x_i + u_i - p_i|^2  +  lambda |L u|^2
// where p_i is the target of vertex i (round 0: only the ten landmarks, pulled to the markers,
// giving a smooth marker-driven warp; later rounds: also the closest face point of every vertex
// whose normal agrees and that is near enough), w_i = 1 (landmarks: marker_weight), L the
// uniform graph Laplacian of the mask's edges, lambda decreasing each round (stiff first, then
// follow the face). Sparse Cholesky (Eigen SimplicialLDLT), three right-hand sides.
// In feature-aware rounds a face vertex picked by several mask vertices is the target of the best
// of them only (one_to_one); the others get the point-to-plane target of its tangent plane (the
// uniqueness rule of Zinsser et al. 2003, "A refined ICP algorithm for robust 3-D correspondence
// estimation"; point-to-plane as Chen and Medioni 1992).
// Coverage, the backward half of the matching: the face samples no mask vertex picked pull their
// nearest mask vertices along the surface, shared by a Gaussian of the matching cost (the soft
// assignment of coherent point drift, Myronenko and Song 2010, "Point set registration: coherent
// point drift"), so the mask spreads over the face it left uncovered.
// settle_markers runs the same fit with the landmark pin fading (marker_decay) so the face's
// features place the landmarks, and moves the markers that are far from them: a marker is a hint.
#include "maskle/register.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <unordered_set>

#include <tbb/parallel_for.h>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <glm/geometric.hpp>

#include "maskle/error.h"
#include "maskle/spatial.h"

namespace maskle {

using SpMat = Eigen::SparseMatrix<double>;

static SpMat graph_laplacian(const Adjacency& adj) {
  const int n = int(adj.offsets.size()) - 1;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(adj.neighbours.size() + n);
  for (int i = 0; i < n; ++i) {
    uint32_t deg = adj.degree(uint32_t(i));
    if (deg == 0) continue;
    trip.emplace_back(i, i, 1.0);
    for (uint32_t k = adj.offsets[i]; k < adj.offsets[i + 1]; ++k)
      trip.emplace_back(i, int(adj.neighbours[k]), -1.0 / deg);
  }
  SpMat L(n, n);
  L.setFromTriplets(trip.begin(), trip.end());
  return L;
}

// The face vertices that feature-aware matching may pick: those of triangles touching the sphere
// the mask can reach (so a 2M-vertex scan does not put its whole body in the kD-tree), with their
// normals. (Denser surface samples on coarse faces were measured and hurt more than they helped:
// docs/algorithms/register.md.)
static MatchSamples surface_samples(const TriMesh& face, const glm::vec3& centre, float radius) {
  const size_t nv = face.positions.size();
  std::vector<uint8_t> inside(nv), taken(nv, 0);
  const float r2 = radius * radius;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t v = r.begin(); v != r.end(); ++v) {
      glm::vec3 d = face.positions[v] - centre;
      inside[v] = glm::dot(d, d) <= r2;
    }
  });
  size_t count = 0;
  for (const glm::uvec3& f : face.triangles) {
    if (!inside[f.x] && !inside[f.y] && !inside[f.z]) continue;
    for (int k = 0; k < 3; ++k)
      if (!taken[f[k]]) {
        taken[f[k]] = 1;
        ++count;
      }
  }
  MatchSamples s;
  s.positions.reserve(count);
  s.normals.reserve(count);
  for (size_t v = 0; v < nv; ++v)  // in face order
    if (taken[v]) {
      s.positions.push_back(face.positions[v]);
      s.normals.push_back(face.normals[v]);
    }
  return s;
}

MatchSamples match_samples(const TriMesh& face, const std::vector<glm::vec3>& x, float size,
                           const RegisterOptions& options) {
  if (!(options.normal_weight > 0.0f && options.feature_rounds > 0) || x.empty()) return {};
  glm::vec3 centre(0.0f);
  for (const glm::vec3& p : x) centre += p;
  centre /= float(x.size());
  float radius = 0.0f;
  for (const glm::vec3& p : x) radius = std::max(radius, glm::length(p - centre));
  MatchSamples samples = surface_samples(face, centre, 1.25f * radius + options.max_distance * size);
  if (!samples.positions.empty()) samples.tree = std::make_shared<const PointTree>(samples.positions);
  return samples;
}

static float mean_edge_length(const std::vector<glm::vec3>& x, const Adjacency& adj) {
  double sum = 0.0;
  size_t count = 0;
  for (uint32_t i = 0; i + 1 < adj.offsets.size(); ++i)
    for (uint32_t k = adj.offsets[i]; k < adj.offsets[i + 1]; ++k) {
      sum += double(glm::length(x[i] - x[adj.neighbours[k]]));
      ++count;
    }
  return count ? float(sum / double(count)) : 0.0f;
}

// The samples the coverage term draws from: all of them, or, on a face with more than
// `per_vertex` samples per mask vertex, the first sample (in face order) of every cube of side
// `cell`, so the term's cost follows the mask's size rather than the face's.
static std::vector<uint32_t> coverage_subset(const MatchSamples& s, size_t mask_vertices, uint32_t per_vertex,
                                             float cell) {
  const size_t ns = s.positions.size();
  std::vector<uint32_t> subset;
  if (ns <= size_t(per_vertex) * mask_vertices || !(cell > 0.0f)) {
    subset.resize(ns);
    for (size_t q = 0; q < ns; ++q) subset[q] = uint32_t(q);
    return subset;
  }
  glm::vec3 lo(std::numeric_limits<float>::max());
  for (const glm::vec3& p : s.positions) lo = glm::min(lo, p);
  std::unordered_set<uint64_t> seen;
  seen.reserve(size_t(per_vertex) * mask_vertices);
  for (size_t q = 0; q < ns; ++q) {
    const glm::vec3 c = (s.positions[q] - lo) / cell;
    const uint64_t key = (uint64_t(c.x) & 0x1fffff) | ((uint64_t(c.y) & 0x1fffff) << 21) |
                         ((uint64_t(c.z) & 0x1fffff) << 42);
    if (seen.insert(key).second) subset.push_back(uint32_t(q));
  }
  return subset;
}

bool uses_face_tree(const RegisterOptions& options) {
  const bool feature = options.normal_weight > 0.0f && options.feature_rounds > 0;
  return !feature || options.iterations > options.feature_rounds;
}

RegisterStats register_maskle(std::vector<glm::vec3>& x, const Maskle& maskle, const MarkerPoints& face_markers,
                              const TriMesh& face, const TriangleTree* face_tree, float size,
                              const RegisterOptions& options, const MatchSamples* given) {
  RegisterStats stats;
  const int n = int(x.size());
  if (n == 0) return stats;
  if (uses_face_tree(options) && face_tree == nullptr)
    throw Error(ExitCode::fit, "", "registration", "closest-point rounds need the face's triangle tree");
  const Adjacency adj = polygon_adjacency(uint32_t(n), maskle.faces);
  const SpMat L = graph_laplacian(adj);
  const SpMat LtL = SpMat(L.transpose()) * L;
  const float max_dist = options.max_distance * size;

  auto triangle_normal = [&](uint32_t t) {
    const glm::uvec3& f = face.triangles[t];
    glm::vec3 nrm = glm::cross(face.positions[f.y] - face.positions[f.x], face.positions[f.z] - face.positions[f.x]);
    float len = glm::length(nrm);
    return len > 0 ? nrm / len : glm::vec3(0.0f);
  };

  const float feature2 = (options.normal_weight * size) * (options.normal_weight * size);
  const MatchSamples built = given ? MatchSamples{} : match_samples(face, x, size, options);
  const MatchSamples& samples = given ? *given : built;
  const PointTree* points = samples.tree.get();
  const bool have_face = points != nullptr || (face_tree != nullptr && !face_tree->empty());

  // The target of every mask vertex in a round (feature-aware face vertex, or closest surface
  // point), or none. Each vertex on its own: in parallel, the same result on any thread count.
  std::vector<glm::vec3> target(n);
  std::vector<uint8_t> has_target(n);
  std::vector<int> pick_of(n, -1);  // feature-aware rounds: the face sample picked, and its cost
  std::vector<float> cost_of(n, 0.0f);
  std::vector<int> owner;
  // Coverage: the samples it draws from (fixed for the registration), and per round the weight of
  // each mask vertex's target (1, plus its coverage target's weight).
  const bool coverage = options.coverage > 0.0f && points != nullptr && options.coverage_neighbours > 0;
  const std::vector<uint32_t> cover =
      coverage ? coverage_subset(samples, size_t(n), options.coverage_samples_per_vertex, 0.5f * mean_edge_length(x, adj))
               : std::vector<uint32_t>{};
  stats.coverage_samples = uint32_t(cover.size());
  std::vector<double> target_weight(n, 1.0);
  std::vector<uint8_t> claimed;
  std::vector<float> share;
  std::vector<uint32_t> share_vertex;
  const uint32_t kc = std::min<uint32_t>(options.coverage_neighbours, 16);
  // A sample pulls only when its nearest mask vertex carries facial weight: the Maskle's margin
  // (weighted region plus a few rings, docs/algorithms/bake.md) is not meant to cover the face
  // past it, and without this rule an exact fit would not stay exact.
  std::vector<uint8_t> weighted(coverage ? size_t(n) : 0, 0);
  for (size_t i = 0; i < weighted.size(); ++i)
    for (uint32_t j = 1; j < maskle.joint_count(); ++j)
      if (maskle.weight(uint32_t(i), j) > 0.0f) weighted[i] = 1;
  auto match = [&](int round) {
    const std::vector<glm::vec3> normals = vertex_normals(x, maskle.triangles);
    const bool feature = points && round <= options.feature_rounds;
    const bool closest = !feature && face_tree != nullptr && !face_tree->empty();
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 64), [&](const tbb::blocked_range<int>& r) {
      std::vector<uint32_t> near;
      for (int i = r.begin(); i != r.end(); ++i) {
        has_target[i] = 0;
        pick_of[i] = -1;
        if (feature) {
          points->nearest(x[i], options.neighbours, near);
          float best = std::numeric_limits<float>::infinity();
          int pick = -1;
          for (uint32_t q : near) {
            glm::vec3 dp = samples.positions[q] - x[i];
            glm::vec3 dn = samples.normals[q] - normals[i];
            float cost = glm::dot(dp, dp) + feature2 * glm::dot(dn, dn);
            if (cost < best && glm::dot(samples.normals[q], normals[i]) >= options.min_normal_dot &&
                glm::length(dp) <= max_dist) {
              best = cost;
              pick = int(q);
            }
          }
          if (pick < 0) continue;
          target[i] = samples.positions[pick];
          pick_of[i] = pick;
          cost_of[i] = best;
        } else if (closest) {
          ClosestPoint cp = face_tree->closest(x[i]);
          if (cp.distance > max_dist) continue;
          if (glm::dot(normals[i], triangle_normal(cp.triangle)) < options.min_normal_dot) continue;
          target[i] = cp.point;
        } else {
          continue;
        }
        has_target[i] = 1;
      }
    });
    if (feature && options.one_to_one) {
      // In mask order, so the owner of a face vertex does not depend on the thread count.
      owner.assign(samples.positions.size(), -1);
      for (int i = 0; i < n; ++i) {
        const int q = pick_of[i];
        if (q >= 0 && (owner[q] < 0 || cost_of[i] < cost_of[owner[q]])) owner[q] = i;
      }
      for (int i = 0; i < n; ++i) {
        const int q = pick_of[i];
        if (q < 0 || owner[q] == i) continue;
        const glm::vec3 nq = samples.normals[q];
        target[i] = x[i] - glm::dot(x[i] - samples.positions[q], nq) * nq;
      }
    }
    std::fill(target_weight.begin(), target_weight.end(), 1.0);
    if (feature && coverage && !cover.empty()) {
      claimed.assign(samples.positions.size(), 0);
      for (int i = 0; i < n; ++i)
        if (pick_of[i] >= 0) claimed[size_t(pick_of[i])] = 1;
      const float sigma = options.coverage_sigma * mean_edge_length(x, adj);
      const float inv2s2 = sigma > 0.0f ? 1.0f / (2.0f * sigma * sigma) : 0.0f;
      const PointTree mask_tree(x);
      // Each unclaimed sample's shares of its nearest mask vertices, in parallel, one sample at a
      // time; summed below in sample order, so the sums do not depend on the thread count.
      share.assign(cover.size() * kc, 0.0f);
      share_vertex.assign(cover.size() * kc, 0);
      tbb::parallel_for(tbb::blocked_range<size_t>(0, cover.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
        std::vector<uint32_t> near;
        for (size_t c = r.begin(); c != r.end(); ++c) {
          const uint32_t q = cover[c];
          if (claimed[q]) continue;
          mask_tree.nearest(samples.positions[q], kc, near);
          if (near.empty() || !weighted[near[0]]) continue;
          float sum = 0.0f;
          for (size_t k = 0; k < near.size(); ++k) {
            const uint32_t m = near[k];
            const glm::vec3 dp = samples.positions[q] - x[m];
            if (glm::dot(samples.normals[q], normals[m]) < options.min_normal_dot || glm::length(dp) > max_dist)
              continue;
            const glm::vec3 dn = samples.normals[q] - normals[m];
            const float e = std::exp(-(glm::dot(dp, dp) + feature2 * glm::dot(dn, dn)) * inv2s2);
            share[c * kc + k] = e;
            share_vertex[c * kc + k] = m;
            sum += e;
          }
          for (size_t k = 0; k < kc; ++k) share[c * kc + k] = sum > 0.0f ? share[c * kc + k] / sum : 0.0f;
        }
      });
      std::vector<float> pulled(n, 0.0f);
      std::vector<glm::vec3> pull(n, glm::vec3(0.0f));
      for (size_t c = 0; c < cover.size(); ++c)
        for (size_t k = 0; k < kc; ++k) {
          const float a = share[c * kc + k];
          if (a <= 0.0f) continue;
          const uint32_t m = share_vertex[c * kc + k];
          pulled[m] += a;
          pull[m] += a * samples.positions[cover[c]];
        }
      stats.covered = 0;
      for (int i = 0; i < n; ++i) {
        if (!(pulled[i] > 1e-6f)) continue;
        glm::vec3 b = pull[i] / pulled[i];
        b -= glm::dot(b - x[i], normals[i]) * normals[i];  // along the surface only
        const float wb = options.coverage * std::min(pulled[i], 1.0f);
        if (has_target[i]) {
          target[i] = (target[i] + wb * b) / (1.0f + wb);
        } else {
          target[i] = b;
          has_target[i] = 1;
        }
        target_weight[i] = has_target[i] && pick_of[i] >= 0 ? 1.0 + wb : wb;
        ++stats.covered;
      }
    }
    uint32_t matched = 0;
    double distance = 0.0;
    for (int i = 0; i < n; ++i)
      if (has_target[i]) {
        ++matched;
        distance += glm::length(target[i] - x[i]);
      }
    return std::pair<uint32_t, float>(matched, matched ? float(distance / matched / size) : 0.0f);
  };

  // The system's pattern (lambda L^T L + a diagonal) is the same every round: ordered once.
  Eigen::SimplicialLDLT<SpMat> solver;
  SpMat A = LtL;
  for (int i = 0; i < n; ++i) A.coeffRef(i, i) += 1.0;
  solver.analyzePattern(A);
  double lambda = options.stiffness;
  for (int round = 0; round < options.iterations + 1; ++round) {
    std::vector<double> w(n, 0.0);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
    if (round > 0 && have_face) {
      const std::pair<uint32_t, float> m = match(round);
      if (round == 1) stats.match_distance_before = m.second;
      stats.matched = m.first;
      for (int i = 0; i < n; ++i)
        if (has_target[i]) {
          glm::vec3 d = target[i] - x[i];
          w[i] = target_weight[i];
          rhs.row(i) << d.x, d.y, d.z;
        }
    }
    for (int k = 0; k < marker_count; ++k) {
      int i = int(maskle.landmarks[k]);
      glm::vec3 d = face_markers[k] - x[i];
      double wk =
          std::max(double(options.marker_floor), options.marker_weight * std::pow(double(options.marker_decay), round));
      rhs.row(i) = (w[i] * rhs.row(i) + wk * Eigen::RowVector3d(d.x, d.y, d.z)) / (w[i] + wk);
      w[i] += wk;
    }
    for (int i = 0; i < n; ++i) rhs.row(i) *= w[i];
    A = lambda * LtL;
    // A small identity term keeps the system definite for mask parts without any target.
    for (int i = 0; i < n; ++i) A.coeffRef(i, i) += w[i] + 1e-8;
    solver.factorize(A);
    if (solver.info() != Eigen::Success)
      throw Error(ExitCode::fit, "", "registration", "the displacement system could not be factorised");
    Eigen::MatrixXd u = solver.solve(rhs);
    for (int i = 0; i < n; ++i) x[i] += glm::vec3(float(u(i, 0)), float(u(i, 1)), float(u(i, 2)));
    stats.iterations = round;
    if (round > 0) lambda *= options.stiffness_decay;
  }
  // How far the registered mask is from the face: the last round's matching once more.
  if (options.iterations > 0 && have_face) stats.match_distance_after = match(options.iterations).second;
  return stats;
}

MarkerPoints settle_markers(std::vector<glm::vec3> x, const Maskle& maskle, const MarkerPoints& face_markers,
                            const TriMesh& face, const TriangleTree* face_tree, float size,
                            const RegisterOptions& options, const MarkerHintOptions& hint, uint32_t* moved,
                            const MatchSamples* samples) {
  RegisterOptions o = options;
  o.marker_decay = hint.decay;
  o.marker_floor = hint.floor;
  // Without coverage: with the pin fading, its pull slides landmarks along the surface, and
  // precise clicks then move (2 markers on 6 of the 11 bench faces; docs/algorithms/register.md).
  o.coverage = 0.0f;
  register_maskle(x, maskle, face_markers, face, face_tree, size, o, samples);
  MarkerPoints out = face_markers;
  uint32_t count = 0;
  for (int k = 0; k < marker_count; ++k) {
    const glm::vec3 l = x[maskle.landmarks[k]];
    if (glm::length(l - face_markers[k]) > hint.tolerance * size) {
      out[k] = l;
      ++count;
    }
  }
  if (moved) *moved = count;
  return out;
}

}  // namespace maskle
