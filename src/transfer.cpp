// Weight transfer (Evans et al. 2009, section 3.3). For every face vertex inside the mask's
// bounding sphere, an infinite bidirectional ray along the vertex normal is cast onto the fitted
// mask; the nearest hit's face gives the weights by Shepard inverse-distance interpolation of its
// corners (Amidror 2002) or, in the default method, by the barycentric coordinates of the hit.
// Vertices without a hit stay on the root joint. The default method adds, after Robust Skin
// Weights Transfer (Abdrashitov et al. 2023): a normal-compatibility gate on hits, a closest-point
// fallback gated by distance and normal, and a harmonic inpainting (Laplace equation over the
// face's edges, matched vertices fixed) of the vertices near the mask that are still unmatched.
#include "maskle/transfer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <glm/geometric.hpp>

#include "maskle/raycast.h"
#include "maskle/spatial.h"
#include "maskle/uninitialised.h"

namespace maskle {

namespace {

// What the ray loop did with a vertex: beyond the mask's sphere, inside it but left on the root,
// weighted by a ray hit or the closest-point fallback, or left to the inpainting.
enum class State : uint8_t { outside, root, hit, fallback, unmatched };

// Polygon face of each mask triangle (triangulate_faces splits faces in order).
std::vector<uint32_t> triangle_faces(const Maskle& m) {
  std::vector<uint32_t> out;
  out.reserve(m.triangles.size());
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (size_t k = 2; k < m.faces[f].size(); ++k) out.push_back(uint32_t(f));
  return out;
}

}  // namespace

Ball transfer_sphere(const std::vector<glm::vec3>& mask_positions, const TransferOptions& options) {
  return bounding_ball(mask_positions, options.sphere_scale);
}

WeightRows transfer_weights(const TriMesh& face, const Maskle& maskle, const std::vector<glm::vec3>& mask_positions,
                            const RayCaster& mask_rays, const TriangleTree& mask_tree, float size,
                            const TransferOptions& options, TransferStats* stats_out) {
  const uint32_t nv = uint32_t(face.positions.size());
  const uint32_t nj = maskle.joint_count();
  WeightRows weights(size_t(nv) * nj);  // each row is first written (and touched) by the ray loop
  std::vector<State> state(nv, State::outside);
  // Row of an unmatched vertex in the inpainting, -1 for the others: set to -1 by the ray loop
  // (its first touch, in parallel), numbered after it.
  std::vector<int, UninitialisedAllocator<int>> unknown_id(nv);

  const Ball sphere = transfer_sphere(mask_positions, options);
  const float max_dist = options.max_distance > 0.0f ? options.max_distance * size : 0.0f;
  const std::vector<uint32_t> tri_face = triangle_faces(maskle);
  const bool faces_match = tri_face.size() == maskle.triangles.size();

  std::vector<glm::vec3> tri_normal(maskle.triangles.size());
  for (size_t t = 0; t < maskle.triangles.size(); ++t) {
    const glm::uvec3& f = maskle.triangles[t];
    glm::vec3 n = glm::cross(mask_positions[f.y] - mask_positions[f.x], mask_positions[f.z] - mask_positions[f.x]);
    float len = glm::length(n);
    tri_normal[t] = len > 0 ? n / len : glm::vec3(0.0f);
  }
  // The mask is oriented like the face (front faces out of the face): a hit counts only when the
  // mask faces the same way as the vertex, so the far wall of a narrow gap (the other lip, the
  // other side of the mouth cavity) is not taken.
  auto normal_ok = [&](uint32_t tri, const glm::vec3& n) {
    return options.min_normal_dot <= -1.0f || glm::dot(tri_normal[tri], n) >= options.min_normal_dot;
  };

  auto interpolate = [&](uint32_t tri, const glm::vec3& bary, const glm::vec3& point, float* row) {
    if (options.interpolation == Interpolation::barycentric || !faces_match) {
      const glm::uvec3& f = maskle.triangles[tri];
      for (uint32_t j = 0; j < nj; ++j)
        row[j] = bary.x * maskle.weight(f.x, j) + bary.y * maskle.weight(f.y, j) + bary.z * maskle.weight(f.z, j);
      return;
    }
    // Shepard over the corners of the polygon face (triangle or quad) that was hit.
    const std::vector<uint32_t>& poly = maskle.faces[tri_face[tri]];
    double total = 0.0;
    std::vector<double> acc(nj, 0.0);
    for (uint32_t c : poly) {
      double d = glm::length(mask_positions[c] - point);
      if (d < 1e-9 * size) {  // on a corner: its weights exactly
        for (uint32_t j = 0; j < nj; ++j) row[j] = maskle.weight(c, j);
        return;
      }
      double wc = 1.0 / std::pow(d, double(options.shepard_power));
      total += wc;
      for (uint32_t j = 0; j < nj; ++j) acc[j] += wc * maskle.weight(c, j);
    }
    for (uint32_t j = 0; j < nj; ++j) row[j] = float(acc[j] / total);
  };

  // The bidirectional ray of the paper. Each half starts a little behind the vertex so that a mask
  // lying exactly on the face (t = 0) is still hit; the nearer hit of the two wins.
  const float eps = 1e-4f * size;
  const float reach = max_dist > 0.0f ? max_dist + eps : std::numeric_limits<float>::infinity();
  auto cast_both = [&](const glm::vec3& p, const glm::vec3& n) {
    RayHit fwd = mask_rays.intersect(p - eps * n, n, 0.0f, reach);
    RayHit bwd = mask_rays.intersect(p + eps * n, -n, 0.0f, reach);
    if (fwd.hit) fwd.t -= eps;
    if (bwd.hit) bwd.t = -(bwd.t - eps);
    if (fwd.hit && (!bwd.hit || std::abs(fwd.t) <= std::abs(bwd.t))) return fwd;
    return bwd;
  };

  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, nv, 1024), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t v = r.begin(); v != r.end(); ++v) {
      float* row = &weights[size_t(v) * nj];
      std::fill(row, row + nj, 0.0f);
      unknown_id[v] = -1;
      const glm::vec3& p = face.positions[v];
      if (glm::length(p - sphere.centre) > sphere.radius) {
        row[0] = 1.0f;
        continue;
      }
      const glm::vec3& n = face.normals[v];
      RayHit hit;
      if (glm::length(n) > 0.0f) hit = cast_both(p, glm::normalize(n));
      if (hit.hit && normal_ok(hit.triangle, n)) {
        glm::vec3 point = p + hit.t * glm::normalize(n);
        interpolate(hit.triangle, hit.barycentric, point, row);
        state[v] = State::hit;
        continue;
      }
      if (options.closest_fallback && !mask_tree.empty()) {
        ClosestPoint cp = mask_tree.closest(p);
        if (cp.distance <= options.fallback_distance * size && normal_ok(cp.triangle, n)) {
          interpolate(cp.triangle, cp.barycentric, cp.point, row);
          state[v] = State::fallback;
          continue;
        }
        if (options.inpaint && cp.distance <= options.inpaint_distance * size) {
          state[v] = State::unmatched;
          continue;
        }
      }
      row[0] = 1.0f;
      state[v] = State::root;
    }
  });

  TransferStats stats;
  stats.vertices = nv;
  std::vector<uint32_t> unknown;
  for (uint32_t v = 0; v < nv; ++v) {
    switch (state[v]) {
      case State::outside:
      case State::root:
        ++stats.unweighted;
        break;
      case State::hit:
        ++stats.ray_hits;
        break;
      case State::fallback:
        ++stats.fallback_hits;
        break;
      case State::unmatched:
        unknown_id[v] = int(unknown.size());
        unknown.push_back(v);
        break;
    }
    stats.candidates += state[v] != State::outside;
  }

  if (!unknown.empty()) {
    // Harmonic inpainting: for each unknown vertex, deg * w_v - sum_{neighbours} w_u = 0, the
    // neighbours that are known move to the right-hand side. Unknown vertices with no path to a
    // known one keep the root (the system's rows for them are regularised).
    // Only the rows of unknown vertices are built (row i: the neighbours of unknown[i]).
    const Adjacency adj = vertex_adjacency_rows(face.triangles, unknown_id.data(), uint32_t(unknown.size()));
    // The unknown vertices fall apart into connected parts (the two sides of the head, the mouth,
    // the nostrils...) whose systems are independent: each is solved on its own, in parallel.
    // A part's rows are its vertices in the order of a search from its first vertex in face
    // order, whatever the thread count.
    const int m = int(unknown.size());
    std::vector<int> local_of(m, -1);  // row of an unknown vertex in its part (>= 0 once reached)
    std::vector<std::vector<int>> parts;
    for (int i = 0; i < m; ++i) {
      if (local_of[i] >= 0) continue;
      const int c = int(parts.size());
      parts.emplace_back();
      std::vector<int> stack{i};
      local_of[i] = 0;
      while (!stack.empty()) {
        const int a = stack.back();
        stack.pop_back();
        local_of[a] = int(parts[c].size());
        parts[c].push_back(a);
        for (uint32_t k = adj.offsets[a]; k < adj.offsets[a + 1]; ++k) {
          const int b = unknown_id[adj.neighbours[k]];
          if (b >= 0 && local_of[b] < 0) {
            local_of[b] = 0;
            stack.push_back(b);
          }
        }
      }
    }
    std::vector<int> largest_first(parts.size());
    for (size_t c = 0; c < parts.size(); ++c) largest_first[c] = int(c);
    std::stable_sort(largest_first.begin(), largest_first.end(),
                     [&](int x, int y) { return parts[x].size() > parts[y].size(); });
    std::vector<uint8_t> solved(m, 0);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, parts.size(), 1),
        [&](const tbb::blocked_range<size_t>& r) {
      for (size_t pi = r.begin(); pi != r.end(); ++pi) {
        const std::vector<int>& part = parts[size_t(largest_first[pi])];
        const int pm = int(part.size());
        // Row li of the part gets the weights x(j), clamped at zero and normalised, or the root
        // where they have no weight.
        auto finish = [&](int li, const auto& x) {
          float* row = &weights[size_t(unknown[part[li]]) * nj];
          double sum = 0.0;
          for (uint32_t j = 0; j < nj; ++j) sum += std::max(0.0, double(x(j)));
          if (!(sum > 1e-6)) {
            std::fill(row, row + nj, 0.0f);
            row[0] = 1.0f;
            return;
          }
          for (uint32_t j = 0; j < nj; ++j) row[j] = float(std::max(0.0, double(x(j))) / sum);
          solved[part[li]] = 1;
        };
        // When every known neighbour of the part carries the same row, that row is the solution
        // (a constant satisfies every equation, and the solution is unique): nothing to solve.
        // With no known neighbour at all the solution is zero: the root (the largest parts, beside
        // the mask's edge, often have only root rows around).
        const float* border = nullptr;
        bool constant = true;
        for (int li = 0; li < pm && constant; ++li) {
          const uint32_t row = uint32_t(part[li]);
          for (uint32_t k = adj.offsets[row]; k < adj.offsets[row + 1]; ++k) {
            const uint32_t u = adj.neighbours[k];
            if (unknown_id[u] >= 0) continue;
            const float* known = &weights[size_t(u) * nj];
            if (!border) {
              border = known;
            } else if (!std::equal(known, known + nj, border)) {
              constant = false;
              break;
            }
          }
        }
        if (constant) {
          for (int li = 0; li < pm; ++li) finish(li, [&](uint32_t j) { return border ? border[j] : 0.0f; });
          continue;
        }
        std::vector<Eigen::Triplet<double>> trip;
        Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(pm, nj);
        for (int li = 0; li < pm; ++li) {
          const uint32_t row = uint32_t(part[li]);
          trip.emplace_back(li, li, adj.degree(row) + 1e-9);
          for (uint32_t k = adj.offsets[row]; k < adj.offsets[row + 1]; ++k) {
            const uint32_t u = adj.neighbours[k];
            if (unknown_id[u] >= 0) {
              trip.emplace_back(li, local_of[unknown_id[u]], -1.0);
            } else {
              for (uint32_t j = 0; j < nj; ++j) rhs(li, j) += weights[size_t(u) * nj + j];
            }
          }
        }
        Eigen::SparseMatrix<double> A(pm, pm);
        A.setFromTriplets(trip.begin(), trip.end());
        std::vector<Eigen::Triplet<double>>().swap(trip);
        Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
        const Eigen::MatrixXd x = solver.solve(rhs);
        const bool ok = solver.info() == Eigen::Success;
        for (int li = 0; li < pm; ++li) finish(li, [&](uint32_t j) { return ok ? x(li, j) : 0.0; });
      }
        },
        tbb::simple_partitioner());  // one part per task: the largest ones start first, on their own
    for (int i = 0; i < m; ++i) ++(solved[i] ? stats.inpainted : stats.unweighted);
  }

  // Normalise rows (interpolated rows sum to one up to rounding; keep them exact for smoothing).
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, nv, 1 << 14), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t v = r.begin(); v != r.end(); ++v) {
      float* row = &weights[size_t(v) * nj];
      double sum = 0.0;
      for (uint32_t j = 0; j < nj; ++j) {
        row[j] = std::max(0.0f, row[j]);
        sum += row[j];
      }
      if (sum > 0.0) {
        for (uint32_t j = 0; j < nj; ++j) row[j] = float(row[j] / sum);
      } else {
        row[0] = 1.0f;
      }
    }
  });
  if (stats_out) *stats_out = stats;
  return weights;
}

}  // namespace maskle
