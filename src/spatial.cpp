// Static triangle queries over a CGAL AABB tree. This is the only translation unit that includes
// CGAL. The tree and its distance-query KD-tree are built in the constructor (the optional
// outside-the-region tree under a once-flag on first need), so the const queries afterwards only
// read shared data and are thread-safe.
//
// Memory: the primitives are triangle ids; the CGAL triangle (9 doubles) of an id is made on the
// fly from the float positions (the same doubles as a stored one, so the tree, the hints and
// every answer are the same as with stored triangles), about 100 bytes per triangle less.
#include "maskle/spatial.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <vector>

#include <CGAL/AABB_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <boost/iterator/counting_iterator.hpp>
#include <glm/geometric.hpp>

#include "maskle/error.h"
#include "maskle/mesh.h"

#include <tbb/parallel_for.h>

namespace maskle {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Segment = K::Segment_3;
using Triangle = K::Triangle_3;

Point to_point(const glm::vec3& v) { return Point(v.x, v.y, v.z); }

// Id -> CGAL triangle / its first corner (the reference point CGAL's triangle primitive uses).
struct TriangleMap {
  const glm::vec3* positions = nullptr;
  const glm::uvec3* triangles = nullptr;
  using key_type = uint32_t;
  using value_type = Triangle;
  using reference = Triangle;
  using category = boost::readable_property_map_tag;
  friend Triangle get(const TriangleMap& m, uint32_t id) {
    const glm::uvec3& t = m.triangles[id];
    return Triangle(to_point(m.positions[t.x]), to_point(m.positions[t.y]), to_point(m.positions[t.z]));
  }
};
struct CornerMap {
  const glm::vec3* positions = nullptr;
  const glm::uvec3* triangles = nullptr;
  using key_type = uint32_t;
  using value_type = Point;
  using reference = Point;
  using category = boost::readable_property_map_tag;
  friend Point get(const CornerMap& m, uint32_t id) { return to_point(m.positions[m.triangles[id].x]); }
};
using Primitive = CGAL::AABB_primitive<uint32_t, TriangleMap, CornerMap, CGAL::Tag_true, CGAL::Tag_false>;
using Traits = CGAL::AABB_traits<K, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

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
  if (d1 <= 0 && d2 <= 0) {
    w[0] = 1;
    w[1] = 0;
    w[2] = 0;
    return;
  }
  const Vec bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    w[0] = 0;
    w[1] = 1;
    w[2] = 0;
    return;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    w[0] = 1 - v;
    w[1] = v;
    w[2] = 0;
    return;
  }
  const Vec cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    w[0] = 0;
    w[1] = 0;
    w[2] = 1;
    return;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    w[0] = 1 - t;
    w[1] = 0;
    w[2] = t;
    return;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    w[0] = 0;
    w[1] = 1 - t;
    w[2] = t;
    return;
  }
  const double denom = va + vb + vc;
  if (!(denom > 0)) {
    w[0] = 1;
    w[1] = 0;
    w[2] = 0;
    return;
  }  // cannot happen for a non-degenerate triangle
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

namespace {

// One set of triangles and its AABB tree. Ids index `triangles`; `source` maps them to the
// caller's triangle indices.
struct Part {
  std::vector<glm::uvec3> triangles;
  std::vector<uint32_t> source;
  CGAL::Bbox_3 bounds;  // of the part's corners
  Tree tree;

  void add(const glm::uvec3& t, uint32_t index, const std::vector<glm::vec3>& positions) {
    triangles.push_back(t);
    source.push_back(index);
    for (int k = 0; k < 3; ++k) {
      const glm::vec3& p = positions[t[k]];
      bounds += CGAL::Bbox_3(p.x, p.y, p.z, p.x, p.y, p.z);
    }
  }
  void build(const std::vector<glm::vec3>& positions, bool accelerate) {
    if (triangles.empty()) return;
    triangles.shrink_to_fit();
    source.shrink_to_fit();
    tree.insert(boost::counting_iterator<uint32_t>(0), boost::counting_iterator<uint32_t>(uint32_t(triangles.size())),
                TriangleMap{positions.data(), triangles.data()}, CornerMap{positions.data(), triangles.data()});
    tree.build();
    if (accelerate)
      tree.accelerate_distance_queries();  // CGAL's kd-tree of hints for closest points
    else
      tree.do_not_accelerate_distance_queries();
  }
  Triangle triangle(uint32_t id, const std::vector<glm::vec3>& positions) const {
    return get(TriangleMap{positions.data(), triangles.data()}, id);
  }
};

// Triangles in one or several parts. A large set is cut into parts of at most `part_size`
// triangles (median cuts of the first corners along the longest axis, a deterministic order)
// whose trees are built in parallel; queries visit the parts their bounds allow.
struct Set {
  std::vector<std::unique_ptr<Part>> parts;
  CGAL::Bbox_3 bounds;
  size_t size = 0;

  void build(Part& all, const std::vector<glm::vec3>& positions, bool accelerate, size_t part_size) {
    size = all.triangles.size();
    bounds = all.bounds;
    if (size == 0) return;
    if (size <= part_size) {
      parts.push_back(std::make_unique<Part>());
      parts.back()->triangles = std::move(all.triangles);
      parts.back()->source = std::move(all.source);
      parts.back()->bounds = all.bounds;
    } else {
      std::vector<uint32_t> ids(size);
      for (size_t i = 0; i < size; ++i) ids[i] = uint32_t(i);
      split(all, positions, ids.begin(), ids.end(), part_size);
      std::vector<glm::uvec3>().swap(all.triangles);
      std::vector<uint32_t>().swap(all.source);
    }
    tbb::parallel_for(size_t(0), parts.size(), [&](size_t i) { parts[i]->build(positions, accelerate); });
  }

  void split(const Part& all, const std::vector<glm::vec3>& positions, std::vector<uint32_t>::iterator first,
             std::vector<uint32_t>::iterator last, size_t part_size) {
    auto corner = [&](uint32_t id) -> const glm::vec3& { return positions[all.triangles[id].x]; };
    const size_t n = size_t(last - first);
    if (n <= part_size) {
      std::sort(first, last);  // the caller's order inside a part
      auto part = std::make_unique<Part>();
      part->triangles.reserve(n);
      part->source.reserve(n);
      for (auto it = first; it != last; ++it) part->add(all.triangles[*it], all.source[*it], positions);
      parts.push_back(std::move(part));
      return;
    }
    glm::vec3 lo = corner(*first), hi = lo;
    for (auto it = first; it != last; ++it) {
      lo = glm::min(lo, corner(*it));
      hi = glm::max(hi, corner(*it));
    }
    const glm::vec3 ext = hi - lo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : ext.y >= ext.z ? 1 : 2;
    auto mid = first + std::ptrdiff_t(n / 2);
    std::nth_element(first, mid, last, [&](uint32_t a, uint32_t b) {
      const float ca = corner(a)[axis], cb = corner(b)[axis];
      return ca < cb || (ca == cb && a < b);
    });
    split(all, positions, first, mid, part_size);
    split(all, positions, mid, last, part_size);
  }
};

// Closest point on one part: caller's triangle index, point and barycentric weights in double.
struct Found {
  bool ok = false;
  uint32_t triangle = 0;
  double w[3] = {1, 0, 0};
  double p[3] = {0, 0, 0};
  double distance = std::numeric_limits<double>::infinity();
};

Found closest_in(const Part& part, const Point& q, const std::vector<glm::vec3>& positions) {
  Found f;
  if (part.triangles.empty()) return f;
  const auto hit = part.tree.closest_point_and_primitive(q);
  const Triangle tri = part.triangle(hit.second, positions);
  // Recompute the closest point on the found triangle from its barycentric weights, so point
  // and weights agree exactly.
  closest_barycentric(q, tri[0], tri[1], tri[2], f.w);
  for (int c = 0; c < 3; ++c) f.p[c] = f.w[0] * tri[0][c] + f.w[1] * tri[1][c] + f.w[2] * tri[2][c];
  f.ok = true;
  f.triangle = part.source[hit.second];
  f.distance = std::sqrt((q.x() - f.p[0]) * (q.x() - f.p[0]) + (q.y() - f.p[1]) * (q.y() - f.p[1]) +
                         (q.z() - f.p[2]) * (q.z() - f.p[2]));
  return f;
}

double distance_to(const CGAL::Bbox_3& b, const Point& q) {
  double s = 0.0;
  for (int c = 0; c < 3; ++c) {
    const double d = std::max({b.min(c) - q[c], 0.0, q[c] - b.max(c)});
    s += d * d;
  }
  return std::sqrt(s);
}

// Closest point over the parts of a set nearer than `best` (ties keep the earlier answer).
void closest_in(const Set& set, const Point& q, const std::vector<glm::vec3>& positions, Found& best) {
  if (set.parts.size() == 1) {
    const Found f = closest_in(*set.parts[0], q, positions);
    if (f.ok && f.distance < best.distance) best = f;
    return;
  }
  std::vector<std::pair<double, size_t>> order;
  order.reserve(set.parts.size());
  for (size_t i = 0; i < set.parts.size(); ++i) order.emplace_back(distance_to(set.parts[i]->bounds, q), i);
  std::sort(order.begin(), order.end());
  for (const auto& [d, i] : order) {
    if (!(d < best.distance)) break;
    const Found f = closest_in(*set.parts[i], q, positions);
    if (f.ok && f.distance < best.distance) best = f;
  }
}

// Cells of a regular grid marked where they come within `distance` of a point of a set: the
// region of a region-first tree. A box "reaches" the region when it overlaps a marked cell and
// "stays in" it when every cell it overlaps is marked (cells beyond the grid are unmarked).
struct Grid {
  double origin[3] = {0, 0, 0};
  double h = 1.0;
  int n[3] = {0, 0, 0};
  std::vector<uint8_t> marked;

  Grid() = default;
  Grid(const std::vector<glm::vec3>& points, double distance) {
    CGAL::Bbox_3 b;
    for (const glm::vec3& p : points) b += CGAL::Bbox_3(p.x, p.y, p.z, p.x, p.y, p.z);
    h = std::max(distance * 0.5, 1e-9);
    for (;;) {  // at most 2^24 cells
      double cells = 1.0;
      for (int c = 0; c < 3; ++c) cells *= std::floor((b.max(c) - b.min(c) + 2 * distance) / h) + 1;
      if (cells <= double(1 << 24)) break;
      h *= 1.5;
    }
    for (int c = 0; c < 3; ++c) {
      origin[c] = b.min(c) - distance;
      n[c] = int(std::floor((b.max(c) - b.min(c) + 2 * distance) / h)) + 1;
    }
    marked.assign(size_t(n[0]) * n[1] * n[2], 0);
    const double d2 = distance * distance;
    for (const glm::vec3& p : points) {
      const double q[3] = {p.x, p.y, p.z};
      int lo[3], hi[3];
      cell_range(CGAL::Bbox_3(q[0] - distance, q[1] - distance, q[2] - distance, q[0] + distance, q[1] + distance,
                              q[2] + distance),
                 lo, hi);
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int x = lo[0]; x <= hi[0]; ++x) {
            const int i[3] = {x, y, z};
            double s = 0.0;
            for (int c = 0; c < 3; ++c) {
              const double a = origin[c] + i[c] * h, e = a + h;
              const double t = std::max({a - q[c], 0.0, q[c] - e});
              s += t * t;
            }
            if (s <= d2) marked[(size_t(z) * n[1] + y) * n[0] + x] = 1;
          }
    }
  }
  // Cells overlapped by b, clamped to the grid; false when b lies partly beyond the grid.
  bool cell_range(const CGAL::Bbox_3& b, int lo[3], int hi[3]) const {
    bool within = true;
    for (int c = 0; c < 3; ++c) {
      const double a = std::floor((b.min(c) - origin[c]) / h), e = std::floor((b.max(c) - origin[c]) / h);
      if (a < 0 || e > n[c] - 1) within = false;
      lo[c] = int(std::clamp(a, 0.0, double(n[c] - 1)));
      hi[c] = int(std::clamp(e, 0.0, double(n[c] - 1)));
      if (e < 0 || a > n[c] - 1) hi[c] = lo[c] - 1;  // no overlap at all on this axis
    }
    return within;
  }
  bool reaches(const CGAL::Bbox_3& b) const {
    int lo[3], hi[3];
    cell_range(b, lo, hi);
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y)
        for (int x = lo[0]; x <= hi[0]; ++x)
          if (marked[(size_t(z) * n[1] + y) * n[0] + x]) return true;
    return false;
  }
  bool stays_in(const CGAL::Bbox_3& b) const {
    int lo[3], hi[3];
    if (!cell_range(b, lo, hi)) return false;
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y)
        for (int x = lo[0]; x <= hi[0]; ++x)
          if (!marked[(size_t(z) * n[1] + y) * n[0] + x]) return false;
    return true;
  }
};

// The query of intersects_triangle: a triangle, or the segment / point a degenerate one spans.
struct Query {
  enum Kind { triangle, segment, point } kind = triangle;
  Triangle tri;
  Segment seg;
  Point pt;
  CGAL::Bbox_3 bbox() const { return kind == triangle ? tri.bbox() : kind == segment ? seg.bbox() : pt.bbox(); }
  bool hits(const Tree& tree) const {
    return kind == triangle ? tree.do_intersect(tri) : kind == segment ? tree.do_intersect(seg) : tree.do_intersect(pt);
  }
  bool hits(const Set& set) const {
    const CGAL::Bbox_3 b = bbox();
    for (const auto& part : set.parts)
      if (CGAL::do_overlap(b, part->bounds) && hits(part->tree)) return true;
    return false;
  }
};

}  // namespace

Ball bounding_ball(const std::vector<glm::vec3>& points, float scale, float margin) {
  Ball b;
  if (points.empty()) return b;
  const Bounds box = bounds_of(points);
  b.centre = 0.5f * (box.min + box.max);
  float r = 0.0f;
  for (const glm::vec3& p : points) r = std::max(r, glm::length(p - b.centre));
  b.radius = r * scale + margin;
  return b;
}

struct TriangleTree::Impl {
  std::vector<glm::vec3> own;                // the caller's positions, copied (whole-mesh trees)
  const std::vector<glm::vec3>* pos = &own;  // what the parts' triangles index
  Set region;                                // the triangles reaching the region (all without one); built now
  Part outside_list;                         // the others, until their set is needed
  Set outside;
  bool cropped = false;
  bool accelerate = true;
  Grid grid;
  mutable std::once_flag once;
  mutable std::atomic<bool> built{false};

  // Can a query confined to `box` need a triangle outside the region?
  bool needs_outside(const CGAL::Bbox_3& box) const {
    return cropped && !grid.stays_in(box) && CGAL::do_overlap(box, outside_list.bounds);
  }
  // The outside set, built on first need.
  const Set& outer() const {
    std::call_once(once, [this] {
      auto* self = const_cast<Impl*>(this);
      self->outside.build(self->outside_list, *pos, accelerate, part_size);
      built = true;
    });
    return outside;
  }
  static constexpr size_t part_size = size_t(1) << 18;
};

TriangleTree::TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles)
    : TriangleTree(positions, triangles, {}, 0.0f) {}

TriangleTree::TriangleTree(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                           const std::vector<glm::vec3>& near, float distance)
    : impl_(std::make_unique<Impl>()) {
  const size_t nv = positions.size();
  Impl& im = *impl_;
  const bool use_region = !near.empty() && distance > 0.0f;
  if (use_region)
    im.pos = &positions;  // a view: the caller keeps the positions (spatial.h)
  else
    im.own = positions;
  // A region tree serves few closest-point queries (and exact intersection tests): it is cut in
  // parts built in parallel and skips CGAL's kd-tree of hints. A whole-mesh tree stays one
  // accelerated tree (the Maskle's, queried per face vertex).
  im.accelerate = !use_region;
  if (use_region) im.grid = Grid(near, double(distance));
  for (const glm::uvec3& t : triangles)
    if (t.x >= nv || t.y >= nv || t.z >= nv)
      throw Error(ExitCode::fit, "", "spatial", "triangle index out of range of the positions");
  // Each triangle's place (0: zero area, exact test, not in the tree; 1: region; 2: outside), in
  // parallel; then the lists in the caller's order.
  std::vector<uint8_t> place(triangles.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, triangles.size(), 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const glm::uvec3& t = triangles[i];
      const Point a = to_point(positions[t.x]), b = to_point(positions[t.y]), c = to_point(positions[t.z]);
      place[i] = CGAL::collinear(a, b, c) ? 0 : !use_region || im.grid.reaches(a.bbox() + b.bbox() + c.bbox()) ? 1 : 2;
    }
  });
  Part in_list;
  in_list.triangles.reserve(triangles.size());
  in_list.source.reserve(triangles.size());
  for (size_t i = 0; i < triangles.size(); ++i)
    if (place[i]) (place[i] == 1 ? in_list : im.outside_list).add(triangles[i], uint32_t(i), positions);
  im.cropped = !im.outside_list.triangles.empty();
  im.region.build(in_list, *im.pos, im.accelerate, use_region ? Impl::part_size : ~size_t(0));
}

TriangleTree::~TriangleTree() = default;

bool TriangleTree::empty() const { return impl_->region.size == 0 && impl_->outside_list.triangles.empty(); }

size_t TriangleTree::region_triangles() const { return impl_->region.size; }

bool TriangleTree::outside_built() const { return impl_->built; }

bool TriangleTree::intersects_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) const {
  if (empty()) return false;
  const Impl& im = *impl_;
  const Point pa = to_point(a), pb = to_point(b), pc = to_point(c);
  Query q;
  if (!CGAL::collinear(pa, pb, pc)) {
    q.tri = Triangle(pa, pb, pc);
  } else if (pa == pb && pb == pc) {
    // Degenerate: the longest edge spans the collinear points; or all three coincide.
    q.kind = Query::point;
    q.pt = pa;
  } else {
    q.kind = Query::segment;
    const double ab = CGAL::squared_distance(pa, pb), bc = CGAL::squared_distance(pb, pc),
                 ca = CGAL::squared_distance(pc, pa);
    q.seg = ab >= bc && ab >= ca ? Segment(pa, pb) : bc >= ca ? Segment(pb, pc) : Segment(pc, pa);
  }
  if (q.hits(im.region)) return true;
  return im.needs_outside(q.bbox()) && q.hits(im.outer());
}

bool TriangleTree::intersects_segment(const glm::vec3& a, const glm::vec3& b, float* t) const {
  if (empty()) return false;
  const Impl& im = *impl_;
  const Point pa = to_point(a), pb = to_point(b);
  const CGAL::Bbox_3 box = pa.bbox() + pb.bbox();
  std::vector<const Part*> parts;  // those whose bounds the query meets
  auto gather = [&](const Set& set) {
    for (const auto& part : set.parts)
      if (CGAL::do_overlap(box, part->bounds)) parts.push_back(part.get());
  };
  gather(im.region);
  if (im.needs_outside(box)) gather(im.outer());
  if (pa == pb) {
    for (const Part* part : parts)
      if (part->tree.do_intersect(pa)) {
        if (t) *t = 0.0f;
        return true;
      }
    return false;
  }
  const Segment seg(pa, pb);
  if (!t) {
    for (const Part* part : parts)
      if (part->tree.do_intersect(seg)) return true;
    return false;
  }

  using Intersection = Tree::Intersection_and_primitive_id<Segment>::Type;
  std::vector<Intersection> hits;
  for (const Part* part : parts) part->tree.all_intersections(seg, std::back_inserter(hits));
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
  const Impl& im = *impl_;
  const Point q = to_point(p);
  Found best;
  closest_in(im.region, q, *im.pos, best);
  if (im.cropped) {
    // Exact when the ball around q through the found point stays in the region; otherwise the
    // triangles outside may hold a nearer point (only if their bounds are nearer).
    const double r = best.distance;
    const CGAL::Bbox_3 reach = best.ok ? CGAL::Bbox_3(q.x() - r, q.y() - r, q.z() - r, q.x() + r, q.y() + r, q.z() + r)
                                       : im.outside_list.bounds;
    if ((!best.ok || im.needs_outside(reach)) && distance_to(im.outside_list.bounds, q) < best.distance)
      closest_in(im.outer(), q, *im.pos, best);
  }
  ClosestPoint out;
  out.triangle = best.triangle;
  out.point = glm::vec3(float(best.p[0]), float(best.p[1]), float(best.p[2]));
  out.barycentric = glm::vec3(float(best.w[0]), float(best.w[1]), float(best.w[2]));
  out.distance = float(best.distance);
  return out;
}

}  // namespace maskle

namespace maskle {

// ---- PointTree: CGAL's kd-tree over point indices (Search_traits_adapter with a property map).
namespace {
using PKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using PPoint = PKernel::Point_3;
struct IndexedPoints {
  const std::vector<PPoint>* points;
  using key_type = uint32_t;
  using value_type = PPoint;
  using reference = const PPoint&;
  using category = boost::readable_property_map_tag;
  friend reference get(const IndexedPoints& m, uint32_t i) { return (*m.points)[i]; }
};
using PTraits = CGAL::Search_traits_adapter<uint32_t, IndexedPoints, CGAL::Search_traits_3<PKernel>>;
using PDistance = CGAL::Distance_adapter<uint32_t, IndexedPoints, CGAL::Euclidean_distance<CGAL::Search_traits_3<PKernel>>>;
using PSplitter = CGAL::Sliding_midpoint<PTraits>;
// The points' coordinates cached in the tree's order (EnablePointsCache): a leaf's distances are
// computed from contiguous memory instead of through the property map. The tree, the distances
// and so the neighbours and their order are the same as without the cache.
using PKdTree = CGAL::Kd_tree<PTraits, PSplitter, CGAL::Tag_true, CGAL::Tag_true>;
using PSearch = CGAL::Orthogonal_k_neighbor_search<PTraits, PDistance, PSplitter, PKdTree>;

}  // namespace

// The points and their kd-tree.
struct PointTree::Impl {
  std::vector<PPoint> points;
  std::unique_ptr<PSearch::Tree> tree;
};

PointTree::PointTree(const std::vector<glm::vec3>& pts) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.points.reserve(pts.size());
  for (const glm::vec3& p : pts) im.points.emplace_back(p.x, p.y, p.z);
  if (im.points.empty()) return;  // no tree over nothing (CGAL's build reads its first point); nearest() checks
  im.tree = std::make_unique<PSearch::Tree>(boost::counting_iterator<uint32_t>(0),
                                            boost::counting_iterator<uint32_t>(uint32_t(im.points.size())),
                                            PSearch::Splitter(), PTraits(IndexedPoints{&im.points}));
  im.tree->build();  // build now: later const queries are then thread-safe
}

PointTree::~PointTree() = default;

void PointTree::nearest(const glm::vec3& p, uint32_t k, std::vector<uint32_t>& out) const {
  out.clear();
  const Impl& im = *impl_;
  if (k == 0 || im.points.empty()) return;
  PDistance dist(IndexedPoints{&im.points});
  PSearch search(*im.tree, PPoint(p.x, p.y, p.z), k, 0, true, dist);  // nearest first
  for (auto it = search.begin(); it != search.end(); ++it) out.push_back(it->first);
}

}  // namespace maskle
