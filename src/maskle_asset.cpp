// The Maskle asset: triangulation of its polygons, its invariants and the joint anchors.
#include "maskle/maskle_asset.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "maskle/error.h"

namespace maskle {

std::vector<glm::uvec3> triangulate_faces(const std::vector<std::vector<uint32_t>>& faces) {
  std::vector<glm::uvec3> tris;
  tris.reserve(faces.size() * 2);
  for (const auto& f : faces)
    for (size_t k = 1; k + 1 < f.size(); ++k) tris.push_back({f[0], f[k], f[k + 1]});
  return tris;
}

namespace {

constexpr float kSumTolerance = 1e-4f;

std::string str(size_t v) { return std::to_string(v); }

// Position field names of the extras (docs/maskle-format.md).
const std::string kFaces = "extras.maskle.faces";
const std::string kLandmarks = "extras.maskle.landmarks";
const std::string kTongue = "extras.maskle.tongue";

}  // namespace

void validate_maskle(const Maskle& m, const std::string& file) {
  const size_t V = m.positions.size();
  if (V == 0) throw input_error(file, "positions", "the mask mesh has no vertices");
  for (size_t v = 0; v < V; ++v) {
    const glm::vec3& p = m.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw input_error(file, "positions", "vertex " + str(v) + " has a non-finite position");
  }
  if (m.faces.empty()) throw input_error(file, kFaces, "the mask mesh has no faces");
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const auto& face = m.faces[f];
    if (face.size() < 3 || face.size() > 4)
      throw input_error(file, kFaces, "face " + str(f) + " has " + str(face.size()) + " corners (3 or 4 expected)");
    for (uint32_t c : face)
      if (c >= V)
        throw input_error(file, kFaces,
                          "face " + str(f) + " uses vertex " + str(c) + " but the mask has " + str(V) + " vertices");
  }
  const std::vector<glm::uvec3> tris = triangulate_faces(m.faces);
  if (m.triangles.size() != tris.size())
    throw input_error(file, "triangles",
                      "has " + str(m.triangles.size()) + " triangles but the faces split into " + str(tris.size()));
  for (size_t t = 0; t < tris.size(); ++t)
    if (m.triangles[t] != tris[t])
      throw input_error(file, "triangles", "triangle " + str(t) + " does not match the fan split of the faces");

  // Joints.
  const size_t J = m.joint_names.size();
  if (J == 0) throw input_error(file, "joint_names", "the Maskle has no joints");
  for (size_t j = 0; j < J; ++j) {
    if (m.joint_names[j].empty()) throw input_error(file, "joint_names", "joint " + str(j) + " has an empty name");
    for (size_t k = 0; k < j; ++k)
      if (m.joint_names[k] == m.joint_names[j])
        throw input_error(file, "joint_names", "joint name '" + m.joint_names[j] + "' is used twice");
  }
  if (m.joint_parents.size() != J)
    throw input_error(file, "joint_parents",
                      "has " + str(m.joint_parents.size()) + " entries for " + str(J) + " joints");
  if (m.joint_parents[0] != -1)
    throw input_error(file, "joint_parents", "joint 0 ('" + m.joint_names[0] + "') must be the root (parent -1)");
  for (size_t j = 1; j < J; ++j) {
    const int p = m.joint_parents[j];
    if (p < 0 || size_t(p) >= J || size_t(p) == j)
      throw input_error(file, "joint_parents",
                        "joint " + str(j) + " ('" + m.joint_names[j] + "') has parent " + std::to_string(p) +
                            (p == -1 ? "; only joint 0 may be the root" : ", not a joint index"));
  }
  for (size_t j = 1; j < J; ++j) {  // every chain must reach joint 0 in fewer than J steps
    size_t steps = 0;
    int k = int(j);
    while (k != 0 && k != -1 && steps <= J) {
      k = m.joint_parents[size_t(k)];
      ++steps;
    }
    if (k != 0)
      throw input_error(file, "joint_parents",
                        "joint " + str(j) + " ('" + m.joint_names[j] + "') is in a parent cycle");
  }

  // Weights.
  if (m.weights.size() != V * J)
    throw input_error(
        file, "weights",
        "has " + str(m.weights.size()) + " values, expected " + str(V) + " vertices x " + str(J) + " joints");
  for (size_t v = 0; v < V; ++v) {
    double sum = 0.0;
    for (size_t j = 0; j < J; ++j) {
      const float w = m.weights[v * J + j];
      if (!std::isfinite(w))
        throw input_error(file, "weights",
                          "vertex " + str(v) + " joint '" + m.joint_names[j] + "' weight is not finite");
      if (w < 0.0f)
        throw input_error(
            file, "weights",
            "vertex " + str(v) + " joint '" + m.joint_names[j] + "' weight is negative (" + std::to_string(w) + ")");
      sum += w;
    }
    if (std::abs(sum - 1.0) > kSumTolerance)
      throw input_error(file, "weights", "vertex " + str(v) + " weights sum to " + std::to_string(sum) + ", not 1");
  }

  // Landmarks.
  const auto& names = marker_names();
  for (int i = 0; i < marker_count; ++i) {
    if (m.landmarks[i] >= V)
      throw input_error(
          file, kLandmarks,
          std::string(names[i]) + " is vertex " + str(m.landmarks[i]) + " but the mask has " + str(V) + " vertices");
    for (int k = 0; k < i; ++k)
      if (m.landmarks[k] == m.landmarks[i])
        throw input_error(file, kLandmarks,
                          std::string(names[i]) + " and " + names[k] + " are the same vertex " + str(m.landmarks[i]));
  }

  // Tongue.
  for (size_t i = 0; i < m.tongue.size(); ++i)
    if (m.tongue[i] >= V)
      throw input_error(
          file, kTongue,
          "entry " + str(i) + " is vertex " + str(m.tongue[i]) + " but the mask has " + str(V) + " vertices");

  // Anchors.
  if (m.anchors.size() != J)
    throw input_error(file, "anchors", "has " + str(m.anchors.size()) + " anchors for " + str(J) + " joints");
  for (size_t j = 0; j < J; ++j) {
    const JointAnchor& a = m.anchors[j];
    const std::string field = "anchors." + m.joint_names[j];
    if (a.triangle >= tris.size())
      throw input_error(file, field,
                        "triangle " + str(a.triangle) + " out of range (" + str(tris.size()) + " triangles)");
    const glm::vec3 b = a.barycentric, o = a.offset;
    if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.z) || !std::isfinite(o.x) ||
        !std::isfinite(o.y) || !std::isfinite(o.z))
      throw input_error(file, field, "barycentric or offset is not finite");
    const double s = double(b.x) + double(b.y) + double(b.z);
    if (std::abs(s - 1.0) > kSumTolerance)
      throw input_error(file, field, "barycentric sums to " + std::to_string(s) + ", not 1");
  }
  if (m.fit.smooth && (*m.fit.smooth < 0 || *m.fit.smooth > 1000))
    throw input_error(file, "fit.smooth", "must be 0..1000, not " + std::to_string(*m.fit.smooth));
  if (m.fit.smooth_radius && !(*m.fit.smooth_radius > 0.0 && *m.fit.smooth_radius <= 10.0))
    throw input_error(file, "fit.smooth_radius", "must be in (0, 10], not " + std::to_string(*m.fit.smooth_radius));
  if (m.fit.smooth && m.fit.smooth_radius)
    throw input_error(file, "fit.smooth_radius", "and fit.smooth cannot both be set");
}

namespace {

struct TriFrame {
  glm::vec3 e1, e2, e3;
};

// The frame of triangle (p0, p1, p2): e1 along the first edge, e3 the unit normal, e2 = e3 x e1.
// A degenerate triangle gets a frame that is as close to this as possible (never NaN).
TriFrame triangle_frame(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& p2) {
  TriFrame f;
  const glm::vec3 a = p1 - p0, b = p2 - p0;
  const float la = glm::length(a);
  f.e1 = la > 0.0f ? a / la : glm::vec3(1, 0, 0);
  glm::vec3 n = glm::cross(a, b);
  float ln = glm::length(n);
  if (!(ln > 0.0f)) {  // collinear corners: any unit vector perpendicular to e1
    n = glm::cross(f.e1, std::abs(f.e1.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0));
    ln = glm::length(n);
  }
  f.e3 = n / ln;
  f.e2 = glm::cross(f.e3, f.e1);
  return f;
}

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5);
// returns its barycentric coordinates.
glm::dvec3 closest_barycentric(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = (d1 - d3) != 0 ? d1 / (d1 - d3) : 0.0;
    return {1 - v, v, 0};
  }
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = (d2 - d6) != 0 ? d2 / (d2 - d6) : 0.0;
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double den = (d4 - d3) + (d5 - d6);
    const double w = den != 0 ? (d4 - d3) / den : 0.0;
    return {0, 1 - w, w};
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) return {1, 0, 0};  // degenerate triangle
  const double v = vb / sum, w = vc / sum;
  return {1 - v - w, v, w};
}

}  // namespace

glm::vec3 anchor_position(const JointAnchor& a, const std::vector<glm::vec3>& positions,
                          const std::vector<glm::uvec3>& triangles, float size) {
  const glm::uvec3 t = triangles.at(a.triangle);
  const glm::vec3 p0 = positions.at(t.x), p1 = positions.at(t.y), p2 = positions.at(t.z);
  const TriFrame f = triangle_frame(p0, p1, p2);
  const glm::vec3 base = a.barycentric.x * p0 + a.barycentric.y * p1 + a.barycentric.z * p2;
  return base + size * (a.offset.x * f.e1 + a.offset.y * f.e2 + a.offset.z * f.e3);
}

JointAnchor make_anchor(const glm::vec3& joint, const std::vector<glm::vec3>& positions,
                        const std::vector<glm::uvec3>& triangles, float size) {
  if (triangles.empty()) throw input_error("", "anchors", "cannot anchor a joint on a mask without triangles");
  if (!(size > 0.0f) || !std::isfinite(size))
    throw input_error("", "anchors", "the face size must be positive to anchor joints");
  const glm::dvec3 q(joint);
  double best_d2 = std::numeric_limits<double>::infinity();
  JointAnchor best;
  for (size_t t = 0; t < triangles.size(); ++t) {
    const glm::uvec3 tri = triangles[t];
    const glm::dvec3 a(positions.at(tri.x)), b(positions.at(tri.y)), c(positions.at(tri.z));
    const glm::dvec3 bc = closest_barycentric(q, a, b, c);
    const glm::dvec3 cp = bc.x * a + bc.y * b + bc.z * c;
    const glm::dvec3 d = q - cp;
    const double d2 = glm::dot(d, d);
    if (d2 < best_d2) {  // strict: ties keep the lowest index
      best_d2 = d2;
      best.triangle = uint32_t(t);
      best.barycentric = glm::vec3(bc);
    }
  }
  // The offset is the remainder from the float base point (as anchor_position evaluates it), in the
  // float frame, so the round trip is exact to float precision.
  const glm::uvec3 tri = triangles[best.triangle];
  const glm::vec3 p0 = positions[tri.x], p1 = positions[tri.y], p2 = positions[tri.z];
  const TriFrame f = triangle_frame(p0, p1, p2);
  const glm::vec3 base = best.barycentric.x * p0 + best.barycentric.y * p1 + best.barycentric.z * p2;
  const glm::dvec3 r = (q - glm::dvec3(base)) / double(size);
  best.offset = glm::vec3(float(glm::dot(r, glm::dvec3(f.e1))), float(glm::dot(r, glm::dvec3(f.e2))),
                          float(glm::dot(r, glm::dvec3(f.e3))));
  return best;
}

}  // namespace maskle
