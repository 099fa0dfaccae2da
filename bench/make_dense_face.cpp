// make_dense_face: denser versions of a face for the benchmarks. Reads a face with
// maskle::load_face (world space, all primitives of the face mesh), splits every triangle into
// k x k similar triangles (the flat "1 -> k^2" split; k = 2 is the midpoint 1 -> 4 split) and
// writes face.glb (POSITION, NORMAL, indices) + markers.json into the output directory.
//
// The split is flat: the surface, and so the fit, stays the same at every density, only the
// vertex count grows, which is what a scaling benchmark wants. The original vertices keep their
// indices (they come first, in order), so the markers carry over unchanged. Then the new vertices
// of each edge (edges in first-occurrence order), then the interior vertices of each triangle.
// An edge point is the 2-term sum (n-k) * a + k * b (commutative, so both triangles of an edge,
// and both copies of a seam edge, get bit-identical positions: welding still finds every seam).
//
//   make_dense_face -i face.glb -m markers.json -o DIR [--split K | --times N | --target-vertices V |
//                   --subdivide N]
//
// --times N is K = 2^N (the flat split with the surface of N midpoint 1 -> 4 splits);
// --target-vertices picks the K whose vertex count is closest to V; --subdivide N applies N
// midpoint 1 -> 4 passes one after the other (the same surface as --times N, in the vertex and
// triangle order of repeated subdivision). Prints "vertices <count> triangles <count> split <K>".
//
// bench_stages.cpp includes this file with MASKLE_DENSE_FACE_NO_MAIN for split() and write_glb().
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"
#include "maskle/mesh.h"

namespace dense {

// Unique undirected edges of the triangles in first-occurrence order.
struct Edges {
  std::vector<std::pair<uint32_t, uint32_t>> list;  // (lo, hi) by index
  std::unordered_map<uint64_t, uint32_t> id;
  uint32_t of(uint32_t a, uint32_t b) const {
    const uint64_t key = a < b ? (uint64_t(a) << 32 | b) : (uint64_t(b) << 32 | a);
    return id.at(key);
  }
};

inline Edges edges_of(const std::vector<glm::uvec3>& tris) {
  Edges e;
  e.id.reserve(tris.size() * 2);
  for (const glm::uvec3& t : tris)
    for (int c = 0; c < 3; ++c) {
      uint32_t a = t[c], b = t[(c + 1) % 3];
      if (a > b) std::swap(a, b);
      if (e.id.emplace(uint64_t(a) << 32 | b, uint32_t(e.list.size())).second) e.list.emplace_back(a, b);
    }
  return e;
}

// Vertex count of the k-split: V + E (k-1) + F (k-1)(k-2)/2.
inline uint64_t split_vertex_count(uint64_t v, uint64_t e, uint64_t f, uint32_t k) {
  return v + e * (k - 1) + f * uint64_t(k - 1) * (k - 2) / 2;
}

// Splits every triangle of `in` (positions, normals, triangles) into k*k triangles.
inline maskle::TriMesh split(const maskle::TriMesh& in, uint32_t k) {
  if (k <= 1) return in;
  const uint32_t nv = uint32_t(in.positions.size());
  const Edges edges = edges_of(in.triangles);
  const uint32_t ne = uint32_t(edges.list.size());
  const bool normals = in.normals.size() == in.positions.size();
  maskle::TriMesh out;
  const uint64_t total = split_vertex_count(nv, ne, in.triangles.size(), k);
  if (total > 0xffffffffull) throw std::runtime_error("too many vertices for 32-bit indices");
  out.positions.reserve(total);
  if (normals) out.normals.reserve(total);
  out.positions = in.positions;
  if (normals) out.normals = in.normals;
  const double inv = 1.0 / double(k);
  auto mix2 = [&](const glm::vec3& a, double wa, const glm::vec3& b, double wb) {
    return glm::vec3(float((wa * a.x + wb * b.x) * inv), float((wa * a.y + wb * b.y) * inv),
                     float((wa * a.z + wb * b.z) * inv));
  };
  auto unit = [](glm::vec3 n) {
    float l = glm::length(n);
    return l > 0.0f ? n / l : n;
  };
  // Edge points: vertex nv + e*(k-1) + (s-1) sits at parameter s/k from the edge's lo end.
  for (const auto& [a, b] : edges.list)
    for (uint32_t s = 1; s < k; ++s) {
      out.positions.push_back(mix2(in.positions[a], double(k - s), in.positions[b], double(s)));
      if (normals) out.normals.push_back(unit(mix2(in.normals[a], double(k - s), in.normals[b], double(s))));
    }
  auto edge_vertex = [&](uint32_t u, uint32_t v, uint32_t s) -> uint32_t {  // s/k from u toward v
    const uint32_t e = edges.of(u, v);
    const uint32_t from_lo = u < v ? s : k - s;
    return nv + e * (k - 1) + (from_lo - 1);
  };
  out.triangles.reserve(in.triangles.size() * k * k);
  std::vector<uint32_t> grid(size_t(k + 1) * (k + 1));
  for (const glm::uvec3& t : in.triangles) {
    const uint32_t a = t.x, b = t.y, c = t.z;
    // Lattice point (i, j), i + j <= k: weights a (k-i-j), b i, c j.
    auto at = [&](uint32_t i, uint32_t j) -> uint32_t& { return grid[size_t(j) * (k + 1) + i]; };
    for (uint32_t j = 0; j <= k; ++j)
      for (uint32_t i = 0; i + j <= k; ++i) {
        uint32_t id;
        if (i == 0 && j == 0)
          id = a;
        else if (i == k)
          id = b;
        else if (j == k)
          id = c;
        else if (j == 0)
          id = edge_vertex(a, b, i);
        else if (i == 0)
          id = edge_vertex(a, c, j);
        else if (i + j == k)
          id = edge_vertex(b, c, j);
        else {
          id = uint32_t(out.positions.size());
          const glm::vec3 &pa = in.positions[a], &pb = in.positions[b], &pc = in.positions[c];
          const double wa = double(k - i - j), wb = double(i), wc = double(j);
          out.positions.emplace_back(float((wa * pa.x + wb * pb.x + wc * pc.x) * inv),
                                     float((wa * pa.y + wb * pb.y + wc * pc.y) * inv),
                                     float((wa * pa.z + wb * pb.z + wc * pc.z) * inv));
          if (normals) {
            const glm::vec3 &na = in.normals[a], &nb = in.normals[b], &nc = in.normals[c];
            out.normals.push_back(
                unit(glm::vec3(float(wa * na.x + wb * nb.x + wc * nc.x), float(wa * na.y + wb * nb.y + wc * nc.y),
                               float(wa * na.z + wb * nb.z + wc * nc.z))));
          }
        }
        at(i, j) = id;
      }
    // Same orientation as (a, b, c): (i,j) -> (i+1,j) -> (i,j+1), and the flipped ones.
    for (uint32_t j = 0; j < k; ++j)
      for (uint32_t i = 0; i + j < k; ++i) {
        out.triangles.emplace_back(at(i, j), at(i + 1, j), at(i, j + 1));
        if (i + j + 1 < k) out.triangles.emplace_back(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
      }
  }
  return out;
}

// One 1 -> 4 midpoint subdivision pass, repeated `passes` times (what a DCC's "subdivide" does):
// each pass keeps the vertices, appends one vertex per edge at its midpoint (edges in
// first-occurrence order; 0.5 (a + b) is symmetric, so seam copies stay bit-identical) and
// replaces each triangle (a, b, c) by its four, in place. The surface is the flat split's (K =
// 2^passes), with the vertex and triangle order of repeated subdivision.
inline maskle::TriMesh midpoint_split(const maskle::TriMesh& in, uint32_t passes) {
  maskle::TriMesh m = in;
  const bool normals = m.normals.size() == m.positions.size();
  for (uint32_t pass = 0; pass < passes; ++pass) {
    const uint32_t nv = uint32_t(m.positions.size());
    const Edges edges = edges_of(m.triangles);
    if (uint64_t(nv) + edges.list.size() > 0xffffffffull) throw std::runtime_error("too many vertices for 32-bit indices");
    for (const auto& [a, b] : edges.list) {
      m.positions.push_back(0.5f * (m.positions[a] + m.positions[b]));
      if (normals) {
        const glm::vec3 n = m.normals[a] + m.normals[b];
        const float l = glm::length(n);
        m.normals.push_back(l > 0.0f ? n / l : n);
      }
    }
    std::vector<glm::uvec3> tris;
    tris.reserve(m.triangles.size() * 4);
    for (const glm::uvec3& t : m.triangles) {
      const uint32_t ab = nv + edges.of(t.x, t.y), bc = nv + edges.of(t.y, t.z), ca = nv + edges.of(t.z, t.x);
      tris.emplace_back(t.x, ab, ca);
      tris.emplace_back(ab, t.y, bc);
      tris.emplace_back(ca, bc, t.z);
      tris.emplace_back(ab, bc, ca);
    }
    m.triangles.swap(tris);
  }
  return m;
}

// The K whose split vertex count is closest to `target`.
inline uint32_t split_for_target(const maskle::TriMesh& in, uint64_t target) {
  const Edges e = edges_of(in.triangles);
  uint32_t best = 1;
  double best_err = 1e300;
  for (uint32_t k = 1; k <= 256; ++k) {
    const double n = double(split_vertex_count(in.positions.size(), e.list.size(), in.triangles.size(), k));
    const double err = std::abs(std::log(n / double(target)));
    if (err < best_err) best_err = err, best = k;
    if (n > 4.0 * double(target)) break;
  }
  return best;
}

// A minimal GLB: one node "face", one primitive with POSITION, NORMAL (when present), indices
// (UNSIGNED_SHORT when they fit, else UNSIGNED_INT).
inline void write_glb(const maskle::TriMesh& m, const std::string& path) {
  const size_t nv = m.positions.size();
  const bool normals = m.normals.size() == nv;
  const bool small = nv <= 65535;
  std::string bin;
  auto append = [&](const void* p, size_t n) {
    bin.append(static_cast<const char*>(p), n);
    bin.resize((bin.size() + 3) / 4 * 4, '\0');
  };
  const size_t pos_off = bin.size();
  append(m.positions.data(), nv * sizeof(glm::vec3));
  const size_t nrm_off = bin.size();
  if (normals) append(m.normals.data(), nv * sizeof(glm::vec3));
  const size_t idx_off = bin.size();
  const size_t ni = m.triangles.size() * 3;
  if (small) {
    std::vector<uint16_t> idx;
    idx.reserve(ni);
    for (const glm::uvec3& t : m.triangles) idx.insert(idx.end(), {uint16_t(t.x), uint16_t(t.y), uint16_t(t.z)});
    append(idx.data(), ni * 2);
  } else {
    append(m.triangles.data(), ni * 4);
  }
  const maskle::Bounds b = maskle::bounds_of(m.positions);
  using nlohmann::json;
  json attrs = {{"POSITION", 0}};
  json views = json::array(), accessors = json::array();
  views.push_back({{"buffer", 0}, {"byteOffset", pos_off}, {"byteLength", nv * 12}, {"target", 34962}});
  accessors.push_back({{"bufferView", 0},
                       {"componentType", 5126},
                       {"count", nv},
                       {"type", "VEC3"},
                       {"min", {b.min.x, b.min.y, b.min.z}},
                       {"max", {b.max.x, b.max.y, b.max.z}}});
  if (normals) {
    attrs["NORMAL"] = 1;
    views.push_back({{"buffer", 0}, {"byteOffset", nrm_off}, {"byteLength", nv * 12}, {"target", 34962}});
    accessors.push_back({{"bufferView", 1}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"}});
  }
  const int iv = int(views.size());
  views.push_back({{"buffer", 0}, {"byteOffset", idx_off}, {"byteLength", ni * (small ? 2 : 4)}, {"target", 34963}});
  accessors.push_back({{"bufferView", iv}, {"componentType", small ? 5123 : 5125}, {"count", ni}, {"type", "SCALAR"}});
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "maskle bench make_dense_face"}}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0}}}}},
              {"nodes", {{{"name", "face"}, {"mesh", 0}}}},
              {"meshes", {{{"name", "face"}, {"primitives", {{{"attributes", attrs}, {"indices", iv}, {"mode", 4}}}}}}},
              {"bufferViews", views},
              {"accessors", accessors},
              {"buffers", {{{"byteLength", bin.size()}}}}};
  std::string text = doc.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  std::string glb;
  auto u32 = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  glb.reserve(12 + 8 + text.size() + 8 + bin.size());
  glb.append("glTF", 4);
  u32(2);
  u32(uint32_t(12 + 8 + text.size() + 8 + bin.size()));
  u32(uint32_t(text.size()));
  glb.append("JSON", 4);
  glb += text;
  u32(uint32_t(bin.size()));
  glb.append("BIN\0", 4);
  glb += bin;
  maskle::write_file_atomic(path, glb);
}

}  // namespace dense

#ifndef MASKLE_DENSE_FACE_NO_MAIN
int main(int argc, char** argv) {
  std::string input, markers_path, out_dir;
  uint32_t k = 0;
  uint64_t target = 0;
  uint32_t passes = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "make_dense_face: %s needs a value\n", a.c_str());
        std::exit(1);
      }
      return argv[++i];
    };
    if (a == "-i")
      input = next();
    else if (a == "-m")
      markers_path = next();
    else if (a == "-o")
      out_dir = next();
    else if (a == "--split")
      k = uint32_t(std::stoul(next()));
    else if (a == "--times")
      k = 1u << std::stoul(next());
    else if (a == "--target-vertices")
      target = std::stoull(next());
    else if (a == "--subdivide")
      passes = uint32_t(std::stoul(next()));
    else {
      std::fprintf(stderr,
                   "usage: make_dense_face -i face.glb -m markers.json -o DIR [--split K | --times N | "
                   "--target-vertices V | --subdivide N]\n");
      return 1;
    }
  }
  if (input.empty() || markers_path.empty() || out_dir.empty()) {
    std::fprintf(stderr, "make_dense_face: -i, -m and -o are required\n");
    return 1;
  }
  try {
    const maskle::FaceScene face = maskle::load_face(input);
    const maskle::MarkerIndices markers = maskle::load_markers(markers_path, uint32_t(face.mesh.positions.size()));
    if (passes > 0) k = 1u << passes;
    if (k == 0) k = target > 0 ? dense::split_for_target(face.mesh, target) : 2;
    const maskle::TriMesh out = passes > 0 ? dense::midpoint_split(face.mesh, passes) : dense::split(face.mesh, k);
    if (!out_dir.empty() && out_dir.back() != '/') out_dir += '/';
    dense::write_glb(out, out_dir + "face.glb");
    // The original vertices come first with their indices: the markers are unchanged.
    maskle::write_file_atomic(out_dir + "markers.json", maskle::markers_to_json(markers));
    std::printf("vertices %zu triangles %zu split %u\n", out.positions.size(), out.triangles.size(), k);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_dense_face: %s\n", e.what());
    return 2;
  }
  return 0;
}
#endif
