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
// settle_markers runs the same fit with the landmark pin fading (marker_decay) so the face's
// features place the landmarks, and moves the markers that are far from them: a marker is a hint.
#include "maskle/register.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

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
          w[i] = 1.0;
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
