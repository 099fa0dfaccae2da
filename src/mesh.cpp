#include "maskle/mesh.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <glm/geometric.hpp>

#include "maskle/spatial.h"

namespace maskle {

std::vector<glm::vec3> vertex_normals(const std::vector<glm::vec3>& positions,
                                      const std::vector<glm::uvec3>& triangles) {
  std::vector<glm::dvec3> acc(positions.size(), glm::dvec3(0.0));
  for (const glm::uvec3& t : triangles) {
    glm::dvec3 a(positions[t.x]), b(positions[t.y]), c(positions[t.z]);
    glm::dvec3 n = glm::cross(b - a, c - a);  // |n| = 2 * area: area weighting
    acc[t.x] += n;
    acc[t.y] += n;
    acc[t.z] += n;
  }
  std::vector<glm::vec3> normals(positions.size(), glm::vec3(0.0f));
  for (size_t i = 0; i < acc.size(); ++i) {
    double len = glm::length(acc[i]);
    if (len > 0.0) normals[i] = glm::vec3(acc[i] / len);
  }
  return normals;
}

Weld weld_by_position(const std::vector<glm::vec3>& positions) {
  // Sort (position bits, index) in parallel: equal positions become runs, each headed by its
  // smallest index; then ids in first-occurrence order. Keys are unique (the index is part of
  // them), so the sorted order, and the result, do not depend on the thread count.
  struct Key {
    uint32_t x, y, z, i;
    bool operator<(const Key& o) const {
      if (x != o.x) return x < o.x;
      if (y != o.y) return y < o.y;
      if (z != o.z) return z < o.z;
      return i < o.i;
    }
  };
  auto bits = [](float f) {  // +0.0f and -0.0f compare equal: key them alike
    if (f == 0.0f) f = 0.0f;
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
  };
  const size_t n = positions.size();
  Weld w;
  w.rep.resize(n);
  {
    std::vector<Key> keys(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 15), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) {
        const glm::vec3& p = positions[i];
        keys[i] = Key{bits(p.x), bits(p.y), bits(p.z), uint32_t(i)};
      }
    });
    tbb::parallel_sort(keys.begin(), keys.end());
    // rep[i] = the first (smallest) index with i's position.
    for (size_t a = 0; a < n;) {
      size_t b = a + 1;
      while (b < n && keys[b].x == keys[a].x && keys[b].y == keys[a].y && keys[b].z == keys[a].z) ++b;
      for (size_t k = a; k < b; ++k) w.rep[keys[k].i] = keys[a].i;
      a = b;
    }
  }
  for (size_t i = 0; i < n; ++i) {  // the first of each position gets the next id; later ones its id
    const uint32_t first = w.rep[i];
    w.rep[i] = first == i ? w.count++ : w.rep[first];
  }
  return w;
}

TriMesh welded_mesh(const TriMesh& mesh, const Weld& weld) {
  TriMesh out;
  out.positions.resize(weld.count);
  std::vector<bool> seen(weld.count, false);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    uint32_t r = weld.rep[i];
    if (!seen[r]) {
      seen[r] = true;
      out.positions[r] = mesh.positions[i];
    }
  }
  out.triangles.reserve(mesh.triangles.size());
  for (const glm::uvec3& t : mesh.triangles) {
    glm::uvec3 u(weld.rep[t.x], weld.rep[t.y], weld.rep[t.z]);
    if (u.x == u.y || u.y == u.z || u.x == u.z) continue;
    out.triangles.push_back(u);
  }
  out.normals = vertex_normals(out.positions, out.triangles);
  return out;
}

static Adjacency adjacency_from_edges(uint32_t n, std::vector<std::pair<uint32_t, uint32_t>>& edges) {
  tbb::parallel_sort(edges.begin(), edges.end());  // equal pairs are alike: any order is the same result
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  Adjacency adj;
  adj.offsets.assign(size_t(n) + 1, 0);
  for (auto& e : edges) ++adj.offsets[e.first + 1];
  for (uint32_t v = 0; v < n; ++v) adj.offsets[v + 1] += adj.offsets[v];
  adj.neighbours.resize(edges.size());
  std::vector<uint32_t> fill(adj.offsets.begin(), adj.offsets.end() - 1);
  for (auto& e : edges) adj.neighbours[fill[e.first]++] = e.second;  // edges sorted: rows sorted
  return adj;
}

namespace {

// The rows of the vertices that `row_of` gives a row (row_of(v) < rows): every corner lists its two
// triangle neighbours (counted, then filled), then each row is sorted and made unique on its own:
// the same rows as sorting all edge pairs, in linear time. The triangles are counted and filled in
// parallel: the order in which a row's entries arrive depends on the threads, but every row is
// sorted afterwards, so the result does not.
template <class RowOf>
Adjacency adjacency_rows(const std::vector<glm::uvec3>& triangles, uint32_t rows, RowOf row_of) {
  // for_corners(f): f(row, vertex, next, previous) for each triangle corner that has a row.
  auto for_corners = [&](auto&& f) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, triangles.size(), 1 << 14),
                      [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) {
        const glm::uvec3& t = triangles[i];
        for (int k = 0; k < 3; ++k) {
          const uint32_t row = row_of(t[k]);
          if (row < rows) f(row, t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        }
      }
    });
  };
  std::vector<std::atomic<uint32_t>> cursor(rows);  // value-initialised: zero
  for_corners([&](uint32_t row, uint32_t v, uint32_t a, uint32_t b) {
    cursor[row].fetch_add((a != v) + (b != v), std::memory_order_relaxed);
  });
  std::vector<uint32_t> offsets(size_t(rows) + 1, 0);
  for (uint32_t v = 0; v < rows; ++v) {
    offsets[v + 1] = offsets[v] + cursor[v].load(std::memory_order_relaxed);
    cursor[v].store(offsets[v], std::memory_order_relaxed);
  }
  // Allocated without zero-filling and first touched in row order, in parallel: the fill below
  // scatters over the whole array from every thread (a row's triangles are anywhere), and its
  // pages are better mapped here, each thread a range of its own.
  std::vector<uint32_t, UninitialisedAllocator<uint32_t>> raw(offsets.back());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, raw.size(), 1 << 16), [&](const tbb::blocked_range<size_t>& r) {
    std::fill(raw.begin() + r.begin(), raw.begin() + r.end(), 0u);
  });
  for_corners([&](uint32_t row, uint32_t v, uint32_t a, uint32_t b) {
    uint32_t at = cursor[row].fetch_add((a != v) + (b != v), std::memory_order_relaxed);
    if (a != v) raw[at++] = a;
    if (b != v) raw[at] = b;
  });
  std::vector<uint32_t> unique_count(rows, 0);
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, rows, 1 << 12), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t v = r.begin(); v != r.end(); ++v) {
      auto first = raw.begin() + offsets[v], last = raw.begin() + offsets[v + 1];
      std::sort(first, last);
      unique_count[v] = uint32_t(std::unique(first, last) - first);
    }
  });
  // The unique entries move down in place, row after row (a row never moves up): no second array
  // to allocate and first touch. The neighbours keep raw's capacity, about twice their size.
  Adjacency adj;
  adj.offsets.assign(size_t(rows) + 1, 0);
  for (uint32_t v = 0; v < rows; ++v) {
    adj.offsets[v + 1] = adj.offsets[v] + unique_count[v];
    std::copy_n(raw.begin() + offsets[v], unique_count[v], raw.begin() + adj.offsets[v]);
  }
  raw.resize(adj.offsets.back());
  adj.neighbours = std::move(raw);
  return adj;
}

}  // namespace

Adjacency vertex_adjacency(uint32_t vertex_count, const std::vector<glm::uvec3>& triangles) {
  return adjacency_rows(triangles, vertex_count, [](uint32_t v) { return v; });
}

Adjacency vertex_adjacency_rows(const std::vector<glm::uvec3>& triangles, const int* row_of, uint32_t rows) {
  return adjacency_rows(triangles, rows, [&](uint32_t v) { return row_of[v] < 0 ? rows : uint32_t(row_of[v]); });
}

Adjacency polygon_adjacency(uint32_t vertex_count, const std::vector<std::vector<uint32_t>>& faces) {
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  for (const auto& f : faces) {
    for (size_t k = 0; k < f.size(); ++k) {
      uint32_t a = f[k], b = f[(k + 1) % f.size()];
      if (a == b) continue;
      edges.emplace_back(a, b);
      edges.emplace_back(b, a);
    }
  }
  return adjacency_from_edges(vertex_count, edges);
}

float Bounds::diagonal() const { return glm::length(max - min); }

Bounds bounds_of(const std::vector<glm::vec3>& positions) {
  Bounds b;
  if (positions.empty()) return b;
  b.min = b.max = positions[0];
  for (const glm::vec3& p : positions) {
    b.min = glm::min(b.min, p);
    b.max = glm::max(b.max, p);
  }
  return b;
}

MeshPart mesh_part_in_ball(TriMesh&& mesh, const Ball& ball, int rings) {
  const size_t nv = mesh.positions.size();
  std::vector<uint8_t> core(nv, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t v = r.begin(); v != r.end(); ++v)
      core[v] = !(glm::length(mesh.positions[v] - ball.centre) > ball.radius);
  });
  for (int it = 0; it < rings; ++it) {  // one edge ring per sweep (marks 2 = added in this sweep)
    for (const glm::uvec3& t : mesh.triangles)
      if (core[t.x] == 1 || core[t.y] == 1 || core[t.z] == 1)
        for (int k = 0; k < 3; ++k)
          if (!core[t[k]]) core[t[k]] = 2;
    for (uint8_t& c : core) c = c ? 1 : 0;
  }
  // The part's vertices: the core and the rim (found per block in parallel; marking it is the
  // same in any order).
  std::vector<uint8_t> used(core);
  tbb::enumerable_thread_specific<std::vector<uint32_t>> rim;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.triangles.size(), 1 << 14),
                    [&](const tbb::blocked_range<size_t>& r) {
    std::vector<uint32_t>& mine = rim.local();
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const glm::uvec3& t = mesh.triangles[i];
      if ((core[t.x] || core[t.y] || core[t.z]) && !(core[t.x] && core[t.y] && core[t.z]))
        for (int k = 0; k < 3; ++k)
          if (!core[t[k]]) mine.push_back(t[k]);
    }
  });
  for (const std::vector<uint32_t>& mine : rim)
    for (uint32_t v : mine) used[v] = 1;
  MeshPart out;
  out.index.resize(nv);  // every entry is written here
  uint32_t n = 0;
  for (size_t v = 0; v < nv; ++v) out.index[v] = used[v] ? n++ : MeshPart::none;
  // Compacted in place (the new index of a vertex or triangle is never above its old one).
  for (size_t v = 0; v < nv; ++v)
    if (used[v]) {
      mesh.positions[out.index[v]] = mesh.positions[v];
      mesh.normals[out.index[v]] = mesh.normals[v];
    }
  mesh.positions.resize(n);
  mesh.normals.resize(n);
  size_t nt = 0;
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const glm::uvec3 t = mesh.triangles[i];
    if (core[t.x] || core[t.y] || core[t.z])
      mesh.triangles[nt++] = glm::uvec3(out.index[t.x], out.index[t.y], out.index[t.z]);
  }
  mesh.triangles.resize(nt);
  out.mesh = std::move(mesh);
  return out;
}

}  // namespace maskle
