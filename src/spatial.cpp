// Static triangle queries over a CGAL AABB tree. This is the only translation unit that includes
// CGAL. The tree and its distance-query KD-tree are built in the constructor, so the const
// queries afterwards only read shared data and are thread-safe.
#include "maskle/spatial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "maskle/error.h"

namespace maskle {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Segment = K::Segment_3;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Traits = CGAL::AABB_traits<K, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

Point to_point(const glm::vec3& v) { return Point(v.x, v.y, v.z); }

struct Vec {
  double x, y, z;
};
Vec sub(const Point& a, const Point& b) { return {a.x() - b.x(), a.y() - b.y(), a.z() - b.z()}; }
double dot(const Vec& a, const Vec& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Closest point of triangle (a, b, c) to p as barycentric weights (Ericson, Real-Time Collision
// Detection 5.1.5): the Voronoi region is chosen first, so points on edges/vertices get exact zeros.
void closest_barycentric(const Point& p, const Point& a, const Point& b, const Point& c, double w[3]) {
  const Vec ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) { w[0] = 1; w[1] = 0; w[2] = 0; return; }
  const Vec bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) { w[0] = 0; w[1] = 1; w[2] = 0; return; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    w[0] = 1 - v; w[1] = v; w[2] = 0;
    return;
  }
  const Vec cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) { w[0] = 0; w[1] = 0; w[2] = 1; return; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    w[0] = 1 - t; w[1] = 0; w[2] = t;
    return;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    w[0] = 0; w[1] = 1 - t; w[2] = t;
    return;
  }
  const double denom = va + vb + vc;
  if (!(denom > 0)) { w[0] = 1; w[1] = 0; w[2] = 0; return; }  // cannot happen for a non-degenerate triangle
  w[1] = vb / denom;
  w[2] = vc / denom;
  w[0] = 1 - w[1] - w[2];
  // Clamp round-off negatives and renormalise to sum 1.
  double s = 0;
  for (int i = 0; i < 3; ++i) {
    w[i] = std::max(0.0, w[i]);
    s += w[i];
  }
  for (int i = 0; i < 3; ++i) w[i] /= s;
}

}  // namespace

struct TriangleTree::Impl {
  std::vector<Triangle> triangles;  // non-degenerate triangles only; never resized after the build
  std::vector<uint32_t> source;     // triangles[i] is the caller's triangle source[i]
  Tree tree;                        // primitives point into `triangles`

  uint32_t index_of(Iterator it) const { return source[size_t(it - triangles.cbegin())]; }
};

TriangleTree::TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles)
    : impl_(std::make_unique<Impl>()) {
  const size_t nv = positions.size();
  Impl& im = *impl_;
  im.triangles.reserve(triangles.size());
  im.source.reserve(triangles.size());
  for (size_t i = 0; i < triangles.size(); ++i) {
    const glm::uvec3& t = triangles[i];
    if (t.x >= nv || t.y >= nv || t.z >= nv)
      throw Error(ExitCode::fit, "", "spatial", "triangle index out of range of the positions");
    const Point a = to_point(positions[t.x]), b = to_point(positions[t.y]), c = to_point(positions[t.z]);
    if (CGAL::collinear(a, b, c)) continue;  // zero area (exact test): not in the tree
    im.triangles.emplace_back(a, b, c);
    im.source.push_back(uint32_t(i));
  }
  if (!im.triangles.empty()) {
    im.tree.insert(im.triangles.cbegin(), im.triangles.cend());
    im.tree.build();
    im.tree.accelerate_distance_queries();
  }
}

TriangleTree::~TriangleTree() = default;

bool TriangleTree::empty() const { return impl_->triangles.empty(); }

bool TriangleTree::intersects_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) const {
  if (empty()) return false;
  const Point pa = to_point(a), pb = to_point(b), pc = to_point(c);
  const Tree& tree = impl_->tree;
  if (!CGAL::collinear(pa, pb, pc)) return tree.do_intersect(Triangle(pa, pb, pc));
  // Degenerate: the longest edge spans the collinear points; or all three coincide.
  const double ab = CGAL::squared_distance(pa, pb), bc = CGAL::squared_distance(pb, pc),
               ca = CGAL::squared_distance(pc, pa);
  if (pa == pb && pb == pc) return tree.do_intersect(pa);
  if (ab >= bc && ab >= ca) return tree.do_intersect(Segment(pa, pb));
  if (bc >= ca) return tree.do_intersect(Segment(pb, pc));
  return tree.do_intersect(Segment(pc, pa));
}

bool TriangleTree::intersects_segment(const glm::vec3& a, const glm::vec3& b, float* t) const {
  if (empty()) return false;
  const Point pa = to_point(a), pb = to_point(b);
  const Tree& tree = impl_->tree;
  if (pa == pb) {
    const bool hit = tree.do_intersect(pa);
    if (hit && t) *t = 0.0f;
    return hit;
  }
  const Segment seg(pa, pb);
  if (!t) return tree.do_intersect(seg);

  using Intersection = Tree::Intersection_and_primitive_id<Segment>::Type;
  std::vector<Intersection> hits;
  tree.all_intersections(seg, std::back_inserter(hits));
  if (hits.empty()) return false;

  const Vec d = sub(pb, pa);
  const double dd = dot(d, d);
  auto param = [&](const Point& p) { return dot(sub(p, pa), d) / dd; };
  double best = std::numeric_limits<double>::infinity();
  for (const auto& h : hits) {
    if (const Point* p = boost::get<Point>(&h.first)) {
      best = std::min(best, param(*p));
    } else if (const Segment* s = boost::get<Segment>(&h.first)) {
      best = std::min(best, std::min(param(s->source()), param(s->target())));
    }
  }
  if (!std::isfinite(best)) best = 0.0;  // only results of an unexpected kind: report the start
  *t = float(std::clamp(best, 0.0, 1.0));
  return true;
}

ClosestPoint TriangleTree::closest(const glm::vec3& p) const {
  if (empty()) throw Error(ExitCode::fit, "", "spatial", "closest point query on an empty mesh");
  const Point q = to_point(p);
  const auto found = impl_->tree.closest_point_and_primitive(q);
  const Triangle& tri = *found.second;
  // Recompute the closest point on the found triangle from its barycentric weights, so point
  // and weights agree exactly.
  double w[3];
  closest_barycentric(q, tri[0], tri[1], tri[2], w);
  const double x = w[0] * tri[0].x() + w[1] * tri[1].x() + w[2] * tri[2].x();
  const double y = w[0] * tri[0].y() + w[1] * tri[1].y() + w[2] * tri[2].y();
  const double z = w[0] * tri[0].z() + w[1] * tri[1].z() + w[2] * tri[2].z();
  ClosestPoint out;
  out.triangle = impl_->index_of(found.second);
  out.point = glm::vec3(float(x), float(y), float(z));
  out.barycentric = glm::vec3(float(w[0]), float(w[1]), float(w[2]));
  out.distance = float(std::sqrt((q.x() - x) * (q.x() - x) + (q.y() - y) * (q.y() - y) + (q.z() - z) * (q.z() - z)));
  return out;
}

}  // namespace maskle
