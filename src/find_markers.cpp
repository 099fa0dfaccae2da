// Automatic markers (docs/algorithms/find-markers.md). Evans et al. 2009, section 3.2.1 places
// the Maskle from ten user-picked markers; this stage finds them, by registering the Maskle's mask
// (a template face with the ten landmarks) onto the face:
//  1. Coarse hypotheses in the glTF convention (+Y up, +Z front): for a ladder of face sizes S
//     relative to the mesh's height, the head's crown is the top of the mesh, the eyes 1.7 S below
//     it and the nose tip the most forward point of the band below the eyes; rotations of up to
//     max_rotation_degrees about each axis seed the orientation.
//  2. ICP (Besl & McKay 1992) with point-to-plane error (Chen & Medioni 1992): each mask sample
//     is matched to its nearest face vertex with a compatible normal, the farthest 20% are
//     trimmed, and one linearised Gauss-Newton step of the rotation, translation and (in the fine
//     stage only) uniform scale is taken per round (the similarity of Umeyama 1991, solved for the
//     plane distances instead of point pairs). The coarse starts keep their ladder scale (a free
//     scale lets the mask shrink onto a part of a face it does not match); the best few are refined
//     at scales between the ladder's steps, then with the scale free. The cost of a pose is the
//     truncated squared plane distance over all samples (unmatched samples count the truncation),
//     in S units, so it compares poses of any scale; the best wins, and its residual and unmatched
//     fraction decide whether there is a face at all.
//  3. The upper face (above the lip line) is refitted alone and the lower face gets its own
//     sagittal motion, the jaw's opening angle about a hinge scored before it is refined, so an
//     open mouth is met by an opened mask.
//  4. The posed mask is registered non-rigidly (register.h, the landmarks left free) and each
//     landmark is snapped to the face vertex that best matches its position and normal.
//  5. Mesh coincidence: the fraction of the registered mask's edges that lie on face edges (their
//     ends mutual nearest neighbours). find_markers_among chooses the template by it: a face
//     that shares a template's mesh (a Bento head and the Bento Maskle) scores near 1; or, for a
//     face of another mesh, by the rigid fit's residual: a face with the template's surface
//     (subdivided, smoothed) is fitted with almost none.
#include "maskle/find_markers.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>

#include <Eigen/Dense>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include "maskle/error.h"
#include "maskle/register.h"
#include "maskle/spatial.h"

namespace maskle {

namespace {

using Clock = std::chrono::steady_clock;

struct Pose {
  float scale = 1.0f;
  glm::mat3 rotation{1.0f};
  glm::vec3 translation{0.0f};
  glm::vec3 apply(const glm::vec3& p) const { return scale * (rotation * p) + translation; }
};

// The points the ICP matches against: positions, unit normals and their kD-tree.
struct Target {
  const std::vector<glm::vec3>* positions = nullptr;
  const std::vector<glm::vec3>* normals = nullptr;
  std::unique_ptr<PointTree> tree;
};

struct Fit {
  Pose pose;
  double cost = std::numeric_limits<double>::infinity();  // mean truncated squared distance / S^2
  float residual = 0.0f;                                  // rms plane distance of matched / S
  float unmatched = 1.0f;
  uint32_t start = 0;
};

// One matching pass of the samples under `pose`: plane distances (face-size units) or -1 when
// unmatched (no face vertex near enough with a compatible normal).
struct Match {
  glm::vec3 target{0.0f};               // projection on the tangent plane of the matched vertex
  glm::vec3 point{0.0f}, normal{0.0f};  // the matched face vertex
  float distance = -1.0f;               // point-to-plane / S, -1 = unmatched
};

void match_samples(const std::vector<glm::vec3>& sp, const std::vector<glm::vec3>& sn, const Pose& pose,
                   const Target& target, float S, float max_distance, float min_dot, std::vector<Match>& out) {
  out.resize(sp.size());
  std::vector<uint32_t> near;
  for (size_t i = 0; i < sp.size(); ++i) {
    const glm::vec3 x = pose.apply(sp[i]);
    const glm::vec3 nx = pose.rotation * sn[i];
    target.tree->nearest(x, 4, near);
    Match m;
    float best = std::numeric_limits<float>::infinity();
    for (uint32_t q : near) {
      const glm::vec3& p = (*target.positions)[q];
      const glm::vec3& n = (*target.normals)[q];
      const float d = glm::length(x - p);
      if (d > max_distance * S || glm::dot(n, nx) < min_dot) continue;
      if (d < best) {
        best = d;
        const float h = glm::dot(x - p, n);
        m.target = x - h * n;
        m.point = p;
        m.normal = n;
        m.distance = std::fabs(h) / S;
      }
    }
    out[i] = m;
  }
}

// Truncated cost of a matching (tau in S units): unmatched samples and farther ones count tau^2.
Fit score(const std::vector<Match>& m, float tau) {
  Fit f;
  double cost = 0.0, sq = 0.0;
  size_t matched = 0;
  for (const Match& x : m) {
    if (x.distance < 0.0f) {
      cost += double(tau) * tau;
      continue;
    }
    const double d = std::min(x.distance, tau);
    cost += d * d;
    sq += double(x.distance) * x.distance;
    ++matched;
  }
  f.cost = cost / double(std::max<size_t>(1, m.size()));
  f.residual = matched ? float(std::sqrt(sq / double(matched))) : 0.0f;
  f.unmatched = 1.0f - float(matched) / float(std::max<size_t>(1, m.size()));
  return f;
}

// One Gauss-Newton step of the point-to-plane similarity (Chen & Medioni 1992 with a scale term):
// minimise sum ((x_i' - q_i) . n_i)^2 over a small rotation w, scale change d and shift u about
// the samples' centroid c, x' = (1 + d) (x - c + w x (x - c)) + c + u; damped toward no motion.
bool plane_step(const std::vector<glm::vec3>& x, const std::vector<glm::vec3>& q, const std::vector<glm::vec3>& n,
                float S, bool fixed_scale, Pose& pose) {
  const size_t m = x.size();
  if (m < 8) return false;
  glm::dvec3 c(0.0);
  for (const glm::vec3& p : x) c += glm::dvec3(p);
  c /= double(m);
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> rhs = Eigen::Matrix<double, 7, 1>::Zero();
  for (size_t i = 0; i < m; ++i) {
    const glm::dvec3 r = (glm::dvec3(x[i]) - c) / double(S);  // lever arms in S units: balanced system
    const glm::dvec3 nn(n[i]);
    const glm::dvec3 rn = glm::cross(r, nn);
    Eigen::Matrix<double, 7, 1> J;
    J << rn.x, rn.y, rn.z, fixed_scale ? 0.0 : glm::dot(r, nn), nn.x, nn.y, nn.z;
    const double e = glm::dot(glm::dvec3(x[i]) - glm::dvec3(q[i]), nn) / double(S);
    A += J * J.transpose();
    rhs -= J * e;
  }
  A /= double(m);
  rhs /= double(m);
  for (int k = 0; k < 7; ++k) A(k, k) += 1e-4;
  const Eigen::Matrix<double, 7, 1> z = A.ldlt().solve(rhs);
  if (!z.allFinite()) return false;
  glm::dvec3 w(z(0), z(1), z(2));
  const double ang = glm::length(w);
  glm::mat3 R(1.0f);
  if (ang > 1e-12) R = glm::mat3(glm::rotate(glm::mat4(1.0f), float(ang), glm::vec3(w / ang)));
  const float d = float(std::clamp(z(3), -0.2, 0.2));
  const glm::vec3 u = glm::vec3(z(4), z(5), z(6)) * S;
  const glm::vec3 cf(c);
  // x' = (1 + d) R (s Rp p + t - c) + c + u
  pose.scale *= 1.0f + d;
  pose.rotation = R * pose.rotation;
  pose.translation = (1.0f + d) * (R * (pose.translation - cf)) + cf + u;
  return true;
}

Fit icp(const std::vector<glm::vec3>& sp, const std::vector<glm::vec3>& sn, Pose pose, const Target& target,
        float template_size, int iterations, float d0, float d1, bool fixed_scale) {
  std::vector<Match> m;
  std::vector<glm::vec3> xs, qs, ns;
  std::vector<std::pair<float, uint32_t>> order;
  for (int it = 0; it < iterations; ++it) {
    const float S = pose.scale * template_size;
    const float t = iterations > 1 ? float(it) / float(iterations - 1) : 1.0f;
    const float dmax = d0 + (d1 - d0) * t;  // shrinking match radius: wide basin first, then exact
    match_samples(sp, sn, pose, target, S, dmax, 0.3f + 0.3f * t, m);
    order.clear();
    for (uint32_t i = 0; i < m.size(); ++i)
      if (m[i].distance >= 0.0f) order.emplace_back(m[i].distance, i);
    if (order.size() < 8) break;
    std::sort(order.begin(), order.end());
    order.resize(std::max<size_t>(8, order.size() * 8 / 10));  // trimmed: the farthest 20% dropped
    xs.clear();
    qs.clear();
    ns.clear();
    for (const auto& o : order) {
      xs.push_back(pose.apply(sp[o.second]));
      qs.push_back(m[o.second].point);
      ns.push_back(m[o.second].normal);
    }
    if (!plane_step(xs, qs, ns, S, fixed_scale, pose)) break;
  }
  match_samples(sp, sn, pose, target, pose.scale * template_size, 0.25f, 0.5f, m);
  Fit f = score(m, 0.1f);
  f.pose = pose;
  return f;
}

// The face's plane of mirror symmetry, refined from (o, n) by mirror ICP (Gauss-Newton): each
// point p is reflected about the plane, matched to the nearest face vertex q whose normal agrees
// with p's reflected normal, and the plane (normal and offset, 3 degrees of freedom) moves to
// minimise the squared distances of the reflected points to the tangent planes at their matches.
// Point-to-plane, since a reflected point may slide along the surface unseen: the sides of the
// nose, the eye sockets and the cheeks fix the plane, the front of the face does not.
void symmetry_plane(const std::vector<glm::vec3>& pts, const std::vector<glm::vec3>& nrm, const Target& target, float S,
                    glm::vec3& o, glm::vec3& n) {
  std::vector<uint32_t> near;
  const glm::vec3 o0 = o, n0 = n;
  for (int round = 0; round < 10; ++round) {
    const glm::vec3 u = glm::normalize(glm::cross(n, std::fabs(n.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0)));
    const glm::vec3 v = glm::cross(n, u);
    glm::dmat3 A(0.0);
    glm::dvec3 b(0.0);
    size_t count = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const glm::vec3 p = pts[i] - o;
      const float h = glm::dot(p, n);
      const glm::vec3 r = p - 2.0f * h * n + o;
      const glm::vec3 rn = nrm[i] - 2.0f * glm::dot(nrm[i], n) * n;
      target.tree->nearest(r, 4, near);
      float best = 0.2f * S;
      int pick = -1;
      for (uint32_t q : near) {
        const float d = glm::length((*target.positions)[q] - r);
        if (d < best && glm::dot((*target.normals)[q], rn) > 0.5f) {
          best = d;
          pick = int(q);
        }
      }
      if (pick < 0) continue;
      const glm::vec3& m = (*target.normals)[pick];
      const float res = glm::dot(r - (*target.positions)[pick], m);
      if (std::fabs(res) > 0.1f * S) continue;
      const float nm = glm::dot(n, m);
      const glm::dvec3 J(2.0f * nm, -2.0f * (glm::dot(u, p) * nm + h * glm::dot(u, m)),
                         -2.0f * (glm::dot(v, p) * nm + h * glm::dot(v, m)));
      A += glm::outerProduct(J, J);
      b -= J * double(res);
      ++count;
    }
    if (count < 16) break;
    // Damping in each unknown's units: the offset's rows are unitless, the angles' lengths.
    A[0][0] += 1e-6 * double(count);
    A[1][1] += 1e-6 * S * S * double(count);
    A[2][2] += 1e-6 * S * S * double(count);
    const glm::dvec3 x = glm::inverse(A) * b;
    if (!std::isfinite(x.x) || !std::isfinite(x.y) || !std::isfinite(x.z)) break;
    // o moves along n by the offset step (the plane n.(y - o) = eps after the step).
    o += float(x.x) * n;
    n = glm::normalize(n + float(x.y) * u + float(x.z) * v);
    if (std::fabs(x.x) < 1e-4 * S && std::fabs(x.y) < 1e-4 && std::fabs(x.z) < 1e-4) break;
  }
  // A plane that turned more than 10 degrees or moved more than 0.1 S from its start is not the
  // face's: the start stays.
  if (!(glm::dot(n, n0) >= std::cos(glm::radians(10.0f))) || !(std::fabs(glm::dot(o0 - o, n)) <= 0.1f * S)) {
    o = o0;
    n = n0;
  }
}

// The lateral ends of the mouth's slit, traced on a depth image of the face seen from the front
// (frame: centre between the lips, left, up, front; E the outer-eye distance, gap the lips' opening):
// each column's slit is the row, near the previous column's, deepest below the highest surface
// within reach above and below it; the end is the first column beyond 0.08 E where that depth is
// below 0.02 E, when the slit beside the midline (0.02 .. 0.08 E) is at least 0.01 E deep. A hole
// (no front-facing surface: an open mouth) takes the depth of the deepest surface in its column;
// a column with no surface at all ends the trace without an end.
struct SlitEnds {
  bool found[2] = {false, false};  // left, right
  glm::vec3 point[2];
};

SlitEnds slit_ends(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& tris, const glm::vec3& centre,
                   const glm::vec3& left, const glm::vec3& up, const glm::vec3& front, float E, float gap) {
  SlitEnds out;
  if (!(E > 0.0f) || !std::isfinite(E) || !std::isfinite(gap)) return out;
  const float h = 0.004f * E;
  // Rows: a quarter of E above and below the lips' opening; an opening wider than E (not a mouth
  // the template fits) is cut there.
  const int nx = 301, ny = 2 * int((0.25f * E + 0.5f * std::min(gap, E)) / h) + 1;
  const float x0 = -0.5f * float(nx - 1) * h, y0 = -0.5f * float(ny - 1) * h;
  const float none = -std::numeric_limits<float>::infinity();
  std::vector<float> Z(size_t(nx) * size_t(ny), none);
  auto local = [&](const glm::vec3& v) {
    const glm::vec3 d = v - centre;
    return glm::vec3(glm::dot(d, left), glm::dot(d, up), glm::dot(d, front));
  };
  for (const glm::uvec3& t : tris) {
    const glm::vec3 a = local(p[t.x]), b = local(p[t.y]), c = local(p[t.z]);
    const float den = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
    if (!(den > 0.0f)) continue;  // back-facing, edge-on or not finite
    // Pixel ranges clamped in float before the conversion (a triangle far off the image).
    auto first = [h](float v, float v0, int n) { return int(std::clamp(std::ceil((v - v0) / h), 0.0f, float(n))); };
    auto last = [h](float v, float v0, int n) {
      return int(std::clamp(std::floor((v - v0) / h), -1.0f, float(n - 1)));
    };
    const int i0 = first(std::min({a.x, b.x, c.x}), x0, nx), i1 = last(std::max({a.x, b.x, c.x}), x0, nx);
    const int j0 = first(std::min({a.y, b.y, c.y}), y0, ny), j1 = last(std::max({a.y, b.y, c.y}), y0, ny);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const float X = x0 + float(i) * h, Y = y0 + float(j) * h;
        const float l1 = ((b.y - c.y) * (X - c.x) + (c.x - b.x) * (Y - c.y)) / den;
        const float l2 = ((c.y - a.y) * (X - c.x) + (a.x - c.x) * (Y - c.y)) / den;
        const float l3 = 1.0f - l1 - l2;
        if (l1 < 0.0f || l2 < 0.0f || l3 < 0.0f) continue;
        float& z = Z[size_t(j) * size_t(nx) + size_t(i)];
        z = std::max(z, l1 * a.z + l2 * b.z + l3 * c.z);
      }
  }
  // A hole takes the depth of the deepest surface seen in its column (the slit's floor).
  std::vector<uint8_t> empty(size_t(nx), 0);
  for (int i = 0; i < nx; ++i) {
    float deepest = std::numeric_limits<float>::infinity();
    for (int j = 0; j < ny; ++j) {
      const float z = Z[size_t(j) * size_t(nx) + size_t(i)];
      if (z != none) deepest = std::min(deepest, z);
    }
    if (!std::isfinite(deepest)) {
      empty[size_t(i)] = 1;
      continue;
    }
    for (int j = 0; j < ny; ++j) {
      float& z = Z[size_t(j) * size_t(nx) + size_t(i)];
      if (z == none) z = deepest;
    }
  }
  const int win = std::max(1, int((0.06f * E + 0.5f * std::min(gap, E)) / h));
  if (ny - 1 - win < win) return out;
  const int mid = nx / 2;
  for (int side = 0; side < 2; ++side) {
    const int step = side == 0 ? 1 : -1;
    int r = ny / 2;
    std::vector<std::pair<int, float>> trace;  // row, depth per column from the midline
    for (int i = mid; i >= 0 && i < nx && !empty[size_t(i)]; i += step) {
      int best = r;
      float bd = -std::numeric_limits<float>::infinity();
      for (int j = std::max(win, r - 3); j <= std::min(ny - 1 - win, r + 3); ++j) {
        float above = none, below = none;
        for (int k = 1; k <= win; ++k) {
          above = std::max(above, Z[size_t(j + k) * size_t(nx) + size_t(i)]);
          below = std::max(below, Z[size_t(j - k) * size_t(nx) + size_t(i)]);
        }
        const float d = std::min(above, below) - Z[size_t(j) * size_t(nx) + size_t(i)];
        if (d > bd || (d == bd && std::abs(j - r) < std::abs(best - r))) {
          bd = d;
          best = j;
        }
      }
      if (bd > 0.1f * E) {
        // Seen through an opening: the middle of the opening's run of deep pixels in this column.
        const float zb = Z[size_t(best) * size_t(nx) + size_t(i)] + 0.05f * E;
        int lo = best, hi = best;
        while (lo > 0 && best - lo < win && Z[size_t(lo - 1) * size_t(nx) + size_t(i)] < zb) --lo;
        while (hi < ny - 1 && hi - best < win && Z[size_t(hi + 1) * size_t(nx) + size_t(i)] < zb) ++hi;
        best = (lo + hi) / 2;
      }
      r = std::clamp(best, win, ny - 1 - win);
      trace.emplace_back(r, bd);
    }
    // The depth beside the midline (the midline itself may be closed where the lips touch).
    const size_t k0 = size_t(0.02f * E / h), k1 = size_t(0.08f * E / h);
    if (trace.size() <= k1) continue;
    std::vector<float> near_mid;
    for (size_t k = k0; k <= k1; ++k) near_mid.push_back(trace[k].second);
    std::nth_element(near_mid.begin(), near_mid.begin() + near_mid.size() / 2, near_mid.end());
    const float d0 = near_mid[near_mid.size() / 2];
    if (d0 < 0.01f * E) continue;
    for (size_t k = k1; k < trace.size(); ++k)
      if (trace[k].second < 0.02f * E) {
        const int i = mid + step * int(k), j = trace[k].first;
        const float X = x0 + float(i) * h, Y = y0 + float(j) * h, z = Z[size_t(j) * size_t(nx) + size_t(i)];
        out.point[side] = centre + X * left + Y * up + z * front;
        out.found[side] =
            std::isfinite(out.point[side].x) && std::isfinite(out.point[side].y) && std::isfinite(out.point[side].z);
        break;
      }
  }
  return out;
}

// Geodesic distance along the mask's edges from vertex `from` (Dijkstra).
std::vector<float> edge_distances(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& tris, uint32_t from) {
  std::vector<std::vector<uint32_t>> adj(p.size());
  for (const glm::uvec3& t : tris)
    for (int e = 0; e < 3; ++e) {
      adj[t[e]].push_back(t[(e + 1) % 3]);
      adj[t[(e + 1) % 3]].push_back(t[e]);
    }
  std::vector<float> d(p.size(), std::numeric_limits<float>::infinity());
  std::vector<std::pair<float, uint32_t>> heap{{0.0f, from}};
  d[from] = 0.0f;
  auto cmp = [](const std::pair<float, uint32_t>& a, const std::pair<float, uint32_t>& b) { return a.first > b.first; };
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), cmp);
    const auto [dv, v] = heap.back();
    heap.pop_back();
    if (dv > d[v]) continue;
    for (uint32_t u : adj[v]) {
      const float du = dv + glm::length(p[u] - p[v]);
      if (du < d[u]) {
        d[u] = du;
        heap.emplace_back(du, u);
        std::push_heap(heap.begin(), heap.end(), cmp);
      }
    }
  }
  return d;
}

// A rigid motion of the lower face in the sagittal plane (rotation about `left`, shift along
// `up` and `front`): the jaw opening. x -> rotation * x + translation, world space.
struct Motion {
  glm::mat3 rotation{1.0f};
  glm::vec3 translation{0.0f};
  glm::vec3 apply(const glm::vec3& p) const { return rotation * p + translation; }
};

// ICP of the posed lower-face samples `xp` (normals `xn`) under a sagittal motion; the match
// radius shrinks from d0 to d1 (S units).
Motion jaw_icp(const std::vector<glm::vec3>& xp, const std::vector<glm::vec3>& xn, const Target& target, float S,
               const glm::vec3& left, const glm::vec3& up, const glm::vec3& front, int iterations, float d0, float d1,
               Motion mo, double* cost) {
  Pose id;
  std::vector<Match> m;
  std::vector<glm::vec3> xs, ns, qs;
  std::vector<std::pair<float, uint32_t>> order;
  for (int it = 0; it < iterations; ++it) {
    const float t = iterations > 1 ? float(it) / float(iterations - 1) : 1.0f;
    const float dmax = d0 + (d1 - d0) * t;
    xs.resize(xp.size());
    ns.resize(xp.size());
    for (size_t i = 0; i < xp.size(); ++i) {
      xs[i] = mo.apply(xp[i]);
      ns[i] = mo.rotation * xn[i];
    }
    match_samples(xs, ns, id, target, S, dmax, 0.3f + 0.3f * t, m);
    order.clear();
    for (uint32_t i = 0; i < m.size(); ++i)
      if (m[i].distance >= 0.0f) order.emplace_back(m[i].distance, i);
    if (order.size() < 8) break;
    std::sort(order.begin(), order.end());
    order.resize(std::max<size_t>(8, order.size() * 8 / 10));
    glm::dvec3 c(0.0);
    for (const auto& o : order) c += glm::dvec3(xs[o.second]);
    c /= double(order.size());
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (const auto& o : order) {
      const glm::dvec3 r = (glm::dvec3(xs[o.second]) - c) / double(S);
      const glm::dvec3 n(m[o.second].normal);
      Eigen::Vector3d J(glm::dot(glm::dvec3(left), glm::cross(r, n)), glm::dot(n, glm::dvec3(up)),
                        glm::dot(n, glm::dvec3(front)));
      const double e = glm::dot(glm::dvec3(xs[o.second]) - glm::dvec3(m[o.second].point), n) / double(S);
      A += J * J.transpose();
      rhs -= J * e;
    }
    A /= double(order.size());
    rhs /= double(order.size());
    for (int k = 0; k < 3; ++k) A(k, k) += 1e-4;
    const Eigen::Vector3d z = A.ldlt().solve(rhs);
    if (!z.allFinite()) break;
    const glm::mat3 R = glm::mat3(glm::rotate(glm::mat4(1.0f), float(z(0)), left));
    const glm::vec3 u = (float(z(1)) * up + float(z(2)) * front) * S;
    const glm::vec3 cf(c);
    mo.rotation = R * mo.rotation;
    mo.translation = R * (mo.translation - cf) + cf + u;
  }
  xs.resize(xp.size());
  ns.resize(xp.size());
  for (size_t i = 0; i < xp.size(); ++i) {
    xs[i] = mo.apply(xp[i]);
    ns[i] = mo.rotation * xn[i];
  }
  match_samples(xs, ns, id, target, S, 0.25f, 0.5f, m);
  *cost = score(m, 0.1f).cost;
  return mo;
}

// Mean length of the edges at each vertex (0 for a vertex on no edge).
std::vector<float> mean_edge_lengths(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& tris) {
  std::vector<double> sum(p.size(), 0.0);
  std::vector<uint32_t> n(p.size(), 0);
  for (const glm::uvec3& t : tris)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], c = t[(e + 1) % 3];
      const double l = glm::length(p[a] - p[c]);
      sum[a] += l;
      sum[c] += l;
      ++n[a];
      ++n[c];
    }
  std::vector<float> out(p.size(), 0.0f);
  for (size_t v = 0; v < p.size(); ++v)
    if (n[v]) out[v] = float(sum[v] / double(n[v]));
  return out;
}

float median_of(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Mesh coincidence of the registered mask `x` (its `surface` vertices and the template's triangles)
// with the face region (positions `rp`, their tree and edges `adjacent`): the fraction of the mask's
// edges (a, b) whose ends are mutual nearest neighbours of two face vertices that are joined by a face
// edge. A face that shares the template's mesh, however warped, scores near 1 (the registration
// lands each mask vertex within half an edge of its own vertex); a face of another topology scores
// low, denser or coarser alike (a denser face's nearest vertices are not neighbours, a coarser one's
// are not mutual). `face_edge`: the median, over the mask's vertices, of the mean edge length at the
// nearest face vertex, in units of S.
float mesh_coincidence(const std::vector<glm::vec3>& x, const std::vector<uint32_t>& surface,
                       const std::vector<glm::uvec3>& tris, const std::vector<glm::vec3>& rp,
                       const PointTree& face_tree, const std::vector<std::vector<uint32_t>>& adjacent, float S,
                       float* face_edge) {
  *face_edge = 0.0f;
  if (surface.empty() || rp.empty()) return 0.0f;
  std::vector<uint32_t> slot(x.size(), ~0u);
  std::vector<glm::vec3> sx;
  for (uint32_t v : surface) {
    slot[v] = uint32_t(sx.size());
    sx.push_back(x[v]);
  }
  const PointTree mask_tree(sx);
  std::vector<uint32_t> mate(x.size(), ~0u), near, back;
  std::vector<float> lengths;
  for (uint32_t v : surface) {
    face_tree.nearest(x[v], 1, near);
    if (near.empty()) continue;
    const uint32_t q = near[0];
    double sum = 0.0;
    for (uint32_t r : adjacent[q]) sum += glm::length(rp[r] - rp[q]);
    if (!adjacent[q].empty()) lengths.push_back(float(sum / double(adjacent[q].size())) / S);
    mask_tree.nearest(rp[q], 1, back);
    if (!back.empty() && surface[back[0]] == v) mate[v] = q;
  }
  *face_edge = median_of(std::move(lengths));
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  for (const glm::uvec3& t : tris)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], c = t[(e + 1) % 3];
      if (slot[a] != ~0u && slot[c] != ~0u) edges.emplace_back(std::min(a, c), std::max(a, c));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  size_t kept = 0;
  for (const auto& [a, c] : edges) {
    if (mate[a] == ~0u || mate[c] == ~0u) continue;
    const std::vector<uint32_t>& adj = adjacent[mate[a]];
    if (std::find(adj.begin(), adj.end(), mate[c]) != adj.end()) ++kept;
  }
  return edges.empty() ? 0.0f : float(double(kept) / double(edges.size()));
}

glm::mat3 axis_rotation(int axis, float degrees) {
  glm::vec3 a(0.0f);
  a[axis] = 1.0f;
  return glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(degrees), a));
}

[[noreturn]] void refuse(const std::string& file, const std::string& what) {
  throw Error(ExitCode::fit, file, "markers", "no face found: " + what);
}

std::string fmt(const char* f, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

MarkerSearch find_markers(const TriMesh& face, const Maskle& maskle, const std::string& file,
                          const MarkerSearchOptions& options) {
  const Clock::time_point start = Clock::now();
  MarkerSearch out;
  if (face.positions.empty() || face.triangles.empty()) refuse(file, "the mesh has no triangles");

  // The template: the mask without its tongue (inside the mouth), its normals and landmarks.
  const std::vector<glm::vec3> mask_normals = vertex_normals(maskle.positions, maskle.triangles);
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = maskle.positions[maskle.landmarks[k]];
  const FaceFrame tf = face_frame(lm);
  const float St = tf.size;
  std::vector<uint8_t> is_tongue(maskle.vertex_count(), 0);
  for (uint32_t v : maskle.tongue) is_tongue[v] = 1;
  std::vector<uint32_t> surface;
  for (uint32_t v = 0; v < maskle.vertex_count(); ++v)
    if (!is_tongue[v] && glm::length(mask_normals[v]) > 0.5f) surface.push_back(v);
  auto samples = [&](size_t want, std::vector<glm::vec3>& p, std::vector<glm::vec3>& n) {
    const size_t step = std::max<size_t>(1, surface.size() / want);
    for (size_t i = 0; i < surface.size(); i += step) {
      p.push_back(maskle.positions[surface[i]]);
      n.push_back(mask_normals[surface[i]]);
    }
  };
  std::vector<glm::vec3> coarse_p, coarse_n, fine_p, fine_n, mid_p, mid_n;
  samples(100, coarse_p, coarse_n);
  samples(1000, fine_p, fine_n);
  samples(500, mid_p, mid_n);
  // The jaw weight: the mask's lower face (below the lip line: nearer, along the mask's edges, to
  // the lower lip than to the upper lip; the slit separates them), blended across the mouth corners
  // and cheeks. The lower face gets its own sagittal motion after the rigid fit, so an open mouth
  // is met by an opened mask.
  const std::vector<float> du = edge_distances(maskle.positions, maskle.triangles, maskle.landmarks[upper_lip_bottom]);
  const std::vector<float> dl = edge_distances(maskle.positions, maskle.triangles, maskle.landmarks[lower_lip_top]);
  std::vector<float> w(maskle.vertex_count(), 0.0f);
  for (uint32_t v = 0; v < maskle.vertex_count(); ++v) {
    if (!std::isfinite(du[v]) || !std::isfinite(dl[v])) continue;
    const float t = std::clamp(0.5f + (du[v] - dl[v]) / (0.5f * St), 0.0f, 1.0f);
    w[v] = t * t * (3.0f - 2.0f * t);
  }
  std::vector<glm::vec3> upper_p, upper_n;
  for (size_t i = 0, step = std::max<size_t>(1, surface.size() / 700); i < surface.size(); i += step)
    if (w[surface[i]] < 0.25f) {
      upper_p.push_back(maskle.positions[surface[i]]);
      upper_n.push_back(mask_normals[surface[i]]);
    }
  // The template's nose tip: found as on the face (most forward point of the band below the eyes
  // near the midline), in the mask's own frame (+Z front, +Y up).
  const float eye_t =
      0.25f * (lm[eye_left_inner].y + lm[eye_left_outer].y + lm[eye_right_inner].y + lm[eye_right_outer].y);
  glm::vec3 nose_t(0.0f, 0.0f, -std::numeric_limits<float>::infinity());
  for (uint32_t v : surface) {
    const glm::vec3& p = maskle.positions[v];
    if (std::fabs(p.x - tf.origin.x) < 0.5f * St && p.y > eye_t - 1.1f * St && p.y < eye_t + 0.1f * St &&
        p.z > nose_t.z)
      nose_t = p;
  }

  // The welded face and a point subset for the coarse search.
  const Weld weld = weld_by_position(face.positions);
  const TriMesh mesh = welded_mesh(face, weld);
  const uint32_t nv = weld.count;
  std::vector<uint32_t> first(nv, ~0u);  // welded id -> first input vertex
  for (uint32_t v = uint32_t(face.positions.size()); v-- > 0;) first[weld.rep[v]] = v;
  const size_t coarse_cap = 40000;
  const size_t stride = std::max<size_t>(1, (nv + coarse_cap - 1) / coarse_cap);
  std::vector<glm::vec3> cp, cn;
  for (size_t v = 0; v < nv; v += stride)
    if (glm::length(mesh.normals[v]) > 0.5f) {
      cp.push_back(mesh.positions[v]);
      cn.push_back(mesh.normals[v]);
    }
  if (cp.size() < 16) refuse(file, "too few vertices");
  Target coarse;
  coarse.positions = &cp;
  coarse.normals = &cn;
  coarse.tree = std::make_unique<PointTree>(cp);

  // Coarse hypotheses (convention first: +Y up, +Z front).
  const Bounds b = bounds_of(cp);
  const float height = b.max.y - b.min.y;
  std::vector<Pose> starts;
  const float a = 0.75f * options.max_rotation_degrees;
  const std::vector<glm::mat3> seeds = {glm::mat3(1.0f),     axis_rotation(1, a),  axis_rotation(1, -a),
                                        axis_rotation(0, a), axis_rotation(0, -a), axis_rotation(2, a),
                                        axis_rotation(2, -a)};
  for (float rel = 0.03f; rel < 0.45f; rel *= 1.2f) {
    const float S = rel * height;
    const float eye_y = b.max.y - 1.7f * S;
    glm::vec3 cap(0.0f);
    int ncap = 0;
    for (const glm::vec3& p : cp)
      if (p.y > b.max.y - 0.8f * S) {
        cap += p;
        ++ncap;
      }
    if (ncap == 0) continue;
    cap /= float(ncap);
    for (const glm::mat3& r : seeds) {
      // The nose tip: the most forward point, along the seed's front, of the band below the eyes.
      const glm::vec3 front = r[2];
      glm::vec3 nose(0.0f);
      float most = -std::numeric_limits<float>::infinity();
      for (const glm::vec3& p : cp)
        if (p.y > eye_y - 1.1f * S && p.y < eye_y + 0.1f * S && std::fabs(p.x - cap.x) < 1.0f * S &&
            glm::dot(p, front) > most) {
          most = glm::dot(p, front);
          nose = p;
        }
      if (!std::isfinite(most)) continue;
      Pose p;
      p.scale = S / St;
      p.rotation = r;
      p.translation = nose - p.scale * (r * nose_t);
      starts.push_back(p);
    }
  }
  if (starts.empty()) refuse(file, "no head at the top of the mesh");
  out.hypotheses = uint32_t(starts.size());

  std::vector<Fit> fits;
  for (const Pose& p : starts) {
    fits.push_back(icp(coarse_p, coarse_n, p, coarse, St, 10, 0.6f, 0.25f, true));
    fits.back().start = uint32_t(fits.size() - 1);
  }
  std::sort(fits.begin(), fits.end(), [](const Fit& x, const Fit& y) { return x.cost < y.cost; });

  // Fine: the face region around the best poses, all of its vertices, more samples.
  Fit best;
  std::vector<glm::vec3> rp, rn;
  std::vector<uint32_t> region;  // region vertex -> welded id
  const size_t keep = std::min<size_t>(3, fits.size());
  {
    std::vector<glm::vec3> reach;
    for (size_t i = 0; i < keep; ++i)
      for (const glm::vec3& p : coarse_p) reach.push_back(fits[i].pose.apply(p));
    const Ball ball = bounding_ball(reach, 1.3f);
    for (uint32_t v = 0; v < nv; ++v)
      if (glm::length(mesh.positions[v] - ball.centre) <= ball.radius && glm::length(mesh.normals[v]) > 0.5f) {
        region.push_back(v);
        rp.push_back(mesh.positions[v]);
        rn.push_back(mesh.normals[v]);
      }
  }
  if (rp.size() < 16) refuse(file, "too few vertices where the face should be");
  Target fine;
  fine.positions = &rp;
  fine.normals = &rn;
  fine.tree = std::make_unique<PointTree>(rp);
  // Per kept pose: the scale between the ladder's steps at fixed scale (a free scale lets the mask
  // shrink onto a part of a face it does not match), then the similarity from the best of them.
  for (size_t i = 0; i < keep; ++i) {
    Fit bi;
    for (float f : {0.85f, 0.92f, 1.0f, 1.08f, 1.17f}) {
      Pose p = fits[i].pose;
      p.scale *= f;
      p.translation = fits[i].pose.translation + (1.0f - f) * fits[i].pose.scale * (fits[i].pose.rotation * nose_t);
      Fit r = icp(mid_p, mid_n, p, fine, St, 8, 0.4f, 0.25f, true);
      if (r.cost < bi.cost) bi = r;
    }
    Fit r = icp(fine_p, fine_n, bi.pose, fine, St, 12, 0.3f, 0.2f, false);
    if (r.cost < best.cost) best = r;
  }
  out.residual = best.residual;
  out.unmatched = best.unmatched;
  out.scale = best.pose.scale;
  out.orientation = best.pose.rotation;  // the mask's own frame is left, up, front
  out.translation = best.pose.translation;
  out.counts.emplace_back("hypotheses", double(out.hypotheses));
  out.counts.emplace_back("region_vertices", double(rp.size()));
  out.counts.emplace_back("residual", best.residual);
  out.counts.emplace_back("unmatched", best.unmatched);
  if (best.residual > options.max_residual)
    refuse(file, fmt("fit residual %.3f above %.3f (face-size units)", best.residual, options.max_residual));
  if (best.unmatched > options.max_unmatched)
    refuse(file, fmt("unmatched fraction %.3f above %.3f", best.unmatched, options.max_unmatched));

  // The posed mask, registered non-rigidly onto the face region.
  const float S = best.pose.scale * St;
  // The upper face alone (the lower face moves with the jaw), refined from the whole mask's pose.
  Pose upper = best.pose;
  if (upper_p.size() >= 64) upper = icp(upper_p, upper_n, best.pose, fine, St, 10, 0.25f, 0.2f, false).pose;
  std::vector<glm::vec3> x(maskle.vertex_count());
  for (uint32_t v = 0; v < maskle.vertex_count(); ++v) x[v] = upper.apply(maskle.positions[v]);
  {
    std::vector<glm::vec3> jp, jn;
    for (uint32_t v : surface)
      if (w[v] > 0.75f) {
        jp.push_back(x[v]);
        jn.push_back(upper.rotation * mask_normals[v]);
      }
    if (jp.size() > 400) {
      const size_t step = jp.size() / 400 + 1;
      size_t k = 0;
      for (size_t i = 0; i < jp.size(); i += step, ++k) {
        jp[k] = jp[i];
        jn[k] = jn[i];
      }
      jp.resize(k);
      jn.resize(k);
    }
    if (jp.size() >= 16) {
      const glm::mat3& R = upper.rotation;
      // The hinge: behind and above the mouth (S units), as on a head.
      Motion jaw;
      double jaw_cost = std::numeric_limits<double>::infinity();
      const glm::vec3 hinge = x[maskle.landmarks[upper_lip_bottom]] + S * (0.3f * R[1] - 1.2f * R[2]);
      // The opening angle about the hinge scored first (a jaw opens about a hinge; the free
      // motion from a wrong start slides into the mouth), then the motion refined near it.
      for (float deg = 0.0f; deg <= 36.0f; deg += 3.0f) {
        Motion s0;
        s0.rotation = glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(deg), R[0]));
        s0.translation = hinge - s0.rotation * hinge;
        double c = 0.0;
        jaw_icp(jp, jn, fine, S, R[0], R[1], R[2], 0, 0.2f, 0.2f, s0, &c);
        if (c < jaw_cost) {
          jaw_cost = c;
          jaw = s0;
        }
      }
      jaw = jaw_icp(jp, jn, fine, S, R[0], R[1], R[2], 8, 0.2f, 0.15f, jaw, &jaw_cost);
      for (uint32_t v = 0; v < maskle.vertex_count(); ++v) x[v] = (1.0f - w[v]) * x[v] + w[v] * jaw.apply(x[v]);
    }
  }
  if (options.refine) {
    TriMesh part;
    std::vector<uint32_t> index(nv, ~0u);
    for (uint32_t i = 0; i < region.size(); ++i) index[region[i]] = i;
    part.positions = rp;
    part.normals = rn;
    for (const glm::uvec3& t : mesh.triangles)
      if (index[t.x] != ~0u && index[t.y] != ~0u && index[t.z] != ~0u)
        part.triangles.emplace_back(index[t.x], index[t.y], index[t.z]);
    MarkerPoints mp;
    for (int k = 0; k < marker_count; ++k) mp[k] = x[maskle.landmarks[k]];
    RegisterOptions ro;
    ro.marker_weight = 1e-3f;  // the landmarks follow the face, not the rigid guess
    // The search was measured and set without the one-to-one rule (docs/algorithms/find-markers.md);
    // with it, one face of the bench's variants lost a marker by 6.6 % of the eye distance.
    ro.one_to_one = false;
    RegisterStats rs = register_maskle(x, maskle, mp, part, nullptr, S, ro);
    out.counts.emplace_back("registered_matched", rs.matched);
    out.counts.emplace_back("match_distance_after", rs.match_distance_after);
  }

  // Each landmark snapped to the face vertex best matching its position and normal.
  const std::vector<glm::vec3> xn = vertex_normals(x, maskle.triangles);
  std::vector<uint32_t> near;
  const float nw = 0.3f * S;
  // The normal compared is the registered landmark's, unless the registration folded the mask there
  // (turned it more than acos(snap_fold_dot) from the rigidly posed template's: it may fold near a
  // landmark it pulls far) or the landmark is at the slit: then the rigid one. The eyes first: they
  // start the face's symmetry plane (through the outer eyes' midpoint, normal to the line between
  // them), which mirror ICP then fits to the face, and on which the four lip markers lie: those are
  // snapped near the landmark projected onto the plane, a vertex off the plane costing (its
  // distance / 0.05 S)^2 S^2.
  static constexpr int order[marker_count] = {eye_left_inner,    eye_left_outer,     eye_right_inner, eye_right_outer,
                                              mouth_corner_left, mouth_corner_right, upper_lip_top,   upper_lip_bottom,
                                              lower_lip_top,     lower_lip_bottom};
  glm::vec3 sym_o(0.0f), sym_n(1.0f, 0.0f, 0.0f);
  const glm::vec3 front = upper.rotation[2];
  const glm::vec3 up = upper.rotation[1];
  // The region's triangles (for the slit's depth image) and edges (for the lip walk).
  std::vector<std::vector<uint32_t>> adjacent(region.size());
  std::vector<glm::uvec3> region_triangles;
  {
    std::vector<uint32_t> index(nv, ~0u);
    for (uint32_t i = 0; i < region.size(); ++i) index[region[i]] = i;
    for (const glm::uvec3& t : mesh.triangles) {
      const glm::uvec3 r(index[t.x], index[t.y], index[t.z]);
      if (r.x != ~0u && r.y != ~0u && r.z != ~0u) region_triangles.push_back(r);
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = r[e], c = r[(e + 1) % 3];
        if (a == ~0u || c == ~0u) continue;
        adjacent[a].push_back(c);
        adjacent[c].push_back(a);
      }
    }
  }
  // Does the face share the template's mesh? (find_markers_among chooses the template by it.)
  out.coincidence = mesh_coincidence(x, surface, maskle.triangles, rp, *fine.tree, adjacent, S, &out.face_edge);
  out.counts.emplace_back("coincidence", out.coincidence);
  out.counts.emplace_back("face_edge", out.face_edge);
  for (int k : order) {
    const uint32_t l = maskle.landmarks[k];
    const bool lip = k == upper_lip_top || k == upper_lip_bottom || k == lower_lip_top || k == lower_lip_bottom;
    if (k == mouth_corner_left) {
      sym_o = 0.5f * (out.points[eye_left_outer] + out.points[eye_right_outer]);
      const glm::vec3 d = out.points[eye_left_outer] - out.points[eye_right_outer];
      if (glm::length(d) > 0.0f) sym_n = glm::normalize(d);
      std::vector<glm::vec3> pts, nrm;
      for (uint32_t v : surface) {
        pts.push_back(x[v]);
        nrm.push_back(xn[v]);
      }
      symmetry_plane(pts, nrm, fine, S, sym_o, sym_n);
    }
    const glm::vec3 xl = lip ? x[l] - glm::dot(x[l] - sym_o, sym_n) * sym_n : x[l];
    fine.tree->nearest(xl, lip ? 24 : 8, near);
    float bestc = std::numeric_limits<float>::infinity();
    uint32_t pick = near.empty() ? 0 : near[0];
    const glm::vec3 rigid_n = upper.rotation * mask_normals[l];
    // The slit's two markers keep the rigid normal: the face's normals flip there between the lip's
    // front and its lining, and the registered one took the lining on mh_remeshed_dense.
    const bool slit = k == upper_lip_bottom || k == lower_lip_top;
    const glm::vec3 ln = !slit && glm::dot(xn[l], rigid_n) >= options.snap_fold_dot ? xn[l] : rigid_n;
    for (uint32_t q : near) {
      const glm::vec3 dn = rn[q] - ln;
      const glm::vec3 dp = rp[q] - xl;
      const float lat = lip ? glm::dot(rp[q] - sym_o, sym_n) / (0.05f * S) : 0.0f;
      const float c = glm::dot(dp, dp) + nw * nw * glm::dot(dn, dn) + S * S * lat * lat;
      if (c < bestc) {
        bestc = c;
        pick = q;
      }
    }
    if (k == lower_lip_top) {
      // The lower lip's top at the slit: up along the midline while the surface still faces
      // forward (the lining behind the slit faces up or back).
      for (int step = 0; step < 32; ++step) {
        uint32_t next = pick;
        float gain = 0.0f;
        for (uint32_t q : adjacent[pick]) {
          const float g = glm::dot(rp[q] - rp[pick], up);
          if (g > gain && std::fabs(glm::dot(rp[q] - sym_o, sym_n)) < 0.04f * S && glm::dot(rn[q], front) > 0.5f) {
            gain = g;
            next = q;
          }
        }
        if (next == pick) break;
        pick = next;
      }
    }
    out.markers[k] = first[region[pick]];
    out.points[k] = face.positions[out.markers[k]];
    float plane = std::fabs(glm::dot(x[l] - rp[pick], rn[pick])) / S;
    for (uint32_t q : near) plane = std::min(plane, std::fabs(glm::dot(x[l] - rp[q], rn[q])) / S);
    const float off = glm::length(x[l] - rp[pick]) / S;
    // Confidence: the rigid fit's quality and how well the fitted landmark lies on the face.
    const float c = (1.0f - best.unmatched) * std::exp(-(plane / 0.05f) * (plane / 0.05f)) *
                    std::exp(-(off / 0.25f) * (off / 0.25f));
    out.confidence[k] = std::clamp(c, 0.0f, 1.0f);
  }
  {
    // The mouth corners at the lateral ends of the slit, where the slit is seen and the end lies
    // near the registered corner.
    const float E = glm::length(out.points[eye_left_outer] - out.points[eye_right_outer]);
    const glm::vec3 left = glm::dot(sym_n, upper.rotation[0]) < 0.0f ? -sym_n : sym_n;
    const glm::vec3 upl = glm::normalize(up - glm::dot(up, left) * left);
    const glm::vec3 frontl = glm::cross(left, upl);
    const glm::vec3 lips_u = out.points[upper_lip_bottom], lips_l = out.points[lower_lip_top];
    const bool frame_ok = E > 0.1f * S && std::isfinite(upl.x) && std::isfinite(upl.y) && std::isfinite(upl.z) &&
                          std::isfinite(frontl.x) && std::isfinite(frontl.y) && std::isfinite(frontl.z);
    const SlitEnds ends = frame_ok ? slit_ends(rp, region_triangles, 0.5f * (lips_u + lips_l), left, upl, frontl, E,
                                               glm::length(lips_u - lips_l))
                                   : SlitEnds{};
    for (int side = 0; side < 2; ++side) {
      const int k = side == 0 ? mouth_corner_left : mouth_corner_right;
      if (!ends.found[side] || !(glm::length(ends.point[side] - out.points[k]) <= 0.15f * E)) continue;
      const float ratio = std::fabs(glm::dot(ends.point[side] - sym_o, sym_n)) /
                          std::max(1e-12f, std::fabs(glm::dot(out.points[k] - sym_o, sym_n)));
      if (!(ratio >= 0.75f && ratio <= 1.33f)) continue;
      fine.tree->nearest(ends.point[side], 1, near);
      if (near.empty()) continue;
      out.markers[k] = first[region[near[0]]];
      out.points[k] = face.positions[out.markers[k]];
    }
  }
  out.face_size = face_frame(out.points).size;
  float worst = 1.0f;
  int worst_k = 0;
  for (int k = 0; k < marker_count; ++k)
    if (out.confidence[k] < worst) {
      worst = out.confidence[k];
      worst_k = k;
    }
  if (worst < options.min_confidence)
    refuse(file, std::string("marker ") + marker_names()[worst_k] +
                     fmt(" confidence %.2f below %.2f", worst, options.min_confidence));
  try {
    check_marker_geometry(out.points, out.orientation[2], file);
  } catch (const Error& e) {
    refuse(file, "the markers found fail the marker checks (" + std::string(e.what()) + ")");
  }
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

float template_edge_length(const Maskle& maskle) {
  MarkerPoints lm;
  for (int k = 0; k < marker_count; ++k) lm[k] = maskle.positions[maskle.landmarks[k]];
  const float St = face_frame(lm).size;
  std::vector<uint8_t> is_tongue(maskle.vertex_count(), 0);
  for (uint32_t v : maskle.tongue) is_tongue[v] = 1;
  const std::vector<float> e = mean_edge_lengths(maskle.positions, maskle.triangles);
  std::vector<float> l;
  for (uint32_t v = 0; v < maskle.vertex_count(); ++v)
    if (!is_tongue[v] && e[v] > 0.0f) l.push_back(e[v] / St);
  return median_of(std::move(l));
}

MarkerSearch find_markers_among(const TriMesh& face, const Maskle& first, const std::vector<MarkerTemplate>& others,
                                const std::string& file, const MarkerSearchOptions& options) {
  const Clock::time_point start = Clock::now();
  MarkerSearch best;
  bool found = false;
  std::exception_ptr refused;
  try {
    best = find_markers(face, first, file, options);
    found = true;
  } catch (const Error& e) {
    if (e.code() != ExitCode::fit || others.empty()) throw;
    refused = std::current_exception();
  }
  // Does the face share the template's mesh (2), only its surface (1), or neither (0)?
  auto shares = [&](const MarkerSearch& s) {
    if (s.coincidence >= options.min_coincidence) return 2;
    return s.residual <= options.max_shape_residual && s.unmatched <= options.max_shape_unmatched ? 1 : 0;
  };
  std::vector<std::pair<std::string, double>> tried;
  size_t searched = 1;
  std::vector<std::string> unusable;  // other templates that could not be searched, and why
  if (found) {
    tried.emplace_back("coincidence_0", best.coincidence);
    tried.emplace_back("residual_0", best.residual);
  }
  // The first template's face edge: every other template's edge ratio is taken against it.
  const float face_edge0 = found ? best.face_edge : 0.0f;
  if (!found || shares(best) == 0) {
    bool chosen = false;
    for (size_t i = 0; i < others.size(); ++i) {
      const std::string tag = std::to_string(i + 1);
      // Another template is optional: whatever stops its search (a refusal, an unreadable or
      // outdated file, an allocation) leaves the first template's result, recorded as refused_i.
      MarkerSearch s;
      try {
        const Maskle other = others[i].load();
        // A face much denser or coarser than the template is not searched with it: the edge ratio
        // bounds the time (a refused first search measured no edge length: every other template
        // is tried).
        if (face_edge0 > 0.0f) {
          const float r = face_edge0 / std::max(1e-12f, template_edge_length(other));
          tried.emplace_back("edge_ratio_" + tag, r);
          if (!(r <= options.max_edge_ratio && r >= 1.0f / options.max_edge_ratio)) continue;
        }
        ++searched;
        s = find_markers(face, other, file, options);
      } catch (const Error& e) {
        tried.emplace_back("refused_" + tag, 1.0);
        if (e.code() != ExitCode::fit) unusable.push_back(others[i].name + ": " + e.what());
        continue;
      } catch (const std::exception& e) {
        tried.emplace_back("refused_" + tag, 1.0);
        unusable.push_back(others[i].name + ": " + e.what());
        continue;
      }
      tried.emplace_back("coincidence_" + tag, s.coincidence);
      tried.emplace_back("residual_" + tag, s.residual);
      const int share = shares(s);
      const int best_share = chosen ? shares(best) : 0;
      const bool better = share > best_share || (share == 2 && best_share == 2 && s.coincidence > best.coincidence) ||
                          (share == 1 && best_share == 1 && s.residual < best.residual);
      if (share > 0 && better) {
        best = std::move(s);
        best.template_index = uint32_t(i + 1);
        chosen = found = true;
      }
    }
  }
  if (!found) std::rethrow_exception(refused);
  best.shares = uint32_t(shares(best));
  for (const std::string& u : unusable) best.warnings.push_back("marker template not searched (" + u + ")");
  best.counts.emplace_back("templates_searched", double(searched));
  best.counts.insert(best.counts.end(), tried.begin(), tried.end());
  best.counts.emplace_back("template", double(best.template_index));
  best.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return best;
}

}  // namespace maskle
