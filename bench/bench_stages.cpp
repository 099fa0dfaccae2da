// Google Benchmark of the stages of `maskle fit` on the bundled example face
// (examples/mh_neutral, 4491 vertices) and denser versions of it made in memory with the flat
// 1 -> k^2 split of make_dense_face.cpp (same surface, same markers, k^2 times the triangles).
//
//   maskle_bench_stages [google-benchmark flags]
//   MASKLE_BENCH_SPLITS=1,3,10,21 maskle_bench_stages   # k per size (default 1,3,10: 4.5k, 40k, 446k vertices)
//
// Each benchmark is named <stage>/k:<k>[/threads:<j>]; counters: vertices (of the face, unwelded),
// items_per_second = vertices per second. The stages are the ones fit_face runs (src/fit.cpp), in
// its order, called the same way: load, weld (+ welded normals), normals (alone), face_tree (all
// triangles in one tree) and face_tree_region (the region-first tree fit_face builds),
// point_tree (a kd-tree over all face vertices),
// placement, registration (default method), shrink (--method paper: placement in front, then
// shrinking; counters iterations and collision_queries), bones, transfer (rays, default
// options, over the whole welded face: fit_face runs it on the part the mask can reach, which
// gives the same rows), adjacency (the smoothing stage's edge list), smoothing (2 Jacobi
// iterations, the paper's setting; the default method runs 0), skin (dense copy + 4
// influences), write (write_rigged_face) and write_unchanged (the I/O floor's writer).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#define MASKLE_DENSE_FACE_NO_MAIN
#include "make_dense_face.cpp"

#include "maskle/bones.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/raycast.h"
#include "maskle/skin_weights.h"
#include "maskle/spatial.h"

namespace {

namespace fs = std::filesystem;
using namespace maskle;

const std::string kSource = MASKLE_SOURCE_DIR;

fs::path temp_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("maskle_bench_stages_" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

const Maskle& default_maskle() {
  static const Maskle m = load_maskle(kSource + "/maskles/default.glb");
  return m;
}

// Everything a stage needs as input, computed once per size by running the stages before it.
struct Prepared {
  uint32_t k = 1;
  std::string path;  // the face .glb of this size
  FaceScene face;
  MarkerIndices markers{};
  Weld weld;
  TriMesh mesh;  // welded
  MarkerPoints points{};
  FaceFrame frame;
  std::vector<glm::vec3> region;  // the face tree's region points, as fit_face chooses them
  std::unique_ptr<TriangleTree> tree;
  FitOptions options = fit_options_for(Method::maskle);
  FitOptions paper = fit_options_for(Method::paper);
  Placement placement, paper_placement;
  std::vector<glm::vec3> placed, fitted;
  float fitted_size = 0.0f;
  std::vector<glm::vec3> joints;
  WeightRows weights;  // transfer output
  Adjacency adjacency;
  FaceRig rig;
};

// The region of the face tree as fit_face (src/fit.cpp) chooses it for the default method: the
// mask's vertices placed on the face, within 0.25 face sizes.
std::vector<glm::vec3> face_region(const Maskle& mk, const MarkerPoints& points, const FitOptions& o) {
  return placed_positions(mk, place_maskle(mk, points, nullptr, o.placement));
}
constexpr float kReach = 0.25f;

const Prepared& prepared(uint32_t k) {
  static std::map<uint32_t, std::unique_ptr<Prepared>> cache;
  auto& slot = cache[k];
  if (slot) return *slot;
  auto p = std::make_unique<Prepared>();
  p->k = k;
  const std::string example = kSource + "/examples/mh_neutral/";
  const FaceScene original = load_face(example + "face.glb");
  p->markers = load_markers(example + "markers.json", uint32_t(original.mesh.positions.size()));
  const fs::path dir = temp_dir() / ("k" + std::to_string(k));
  fs::create_directories(dir);
  p->path = (dir / "face.glb").string();
  dense::write_glb(dense::split(original.mesh, k), p->path);
  p->face = load_face(p->path);
  p->weld = weld_by_position(p->face.mesh.positions);
  p->mesh = welded_mesh(p->face.mesh, p->weld);
  MarkerIndices wm;
  for (int i = 0; i < marker_count; ++i) wm[i] = p->weld.rep[p->markers[i]];
  for (int i = 0; i < marker_count; ++i) p->points[i] = p->mesh.positions[wm[i]];
  p->frame = face_frame(p->points);
  const Maskle& mk = default_maskle();
  p->region = face_region(mk, p->points, p->options);
  p->tree = std::make_unique<TriangleTree>(p->mesh.positions, p->mesh.triangles, p->region, kReach * p->frame.size);
  p->placement = place_maskle(mk, p->points, p->tree.get(), p->options.placement);
  p->paper_placement = place_maskle(mk, p->points, p->tree.get(), p->paper.placement);
  p->placed = placed_positions(mk, p->placement);
  p->fitted = p->placed;
  register_maskle(p->fitted, mk, p->points, p->mesh, p->tree.get(), p->frame.size, p->options.registration);
  MarkerPoints fl;
  for (int i = 0; i < marker_count; ++i) fl[i] = p->fitted[mk.landmarks[i]];
  p->fitted_size = face_frame(fl).size;
  p->joints = recreate_joints(mk, p->fitted, p->fitted_size);
  {
    RayCaster rays(p->fitted, mk.triangles);
    TriangleTree mask_tree(p->fitted, mk.triangles);
    p->weights = transfer_weights(p->mesh, mk, p->fitted, rays, mask_tree, p->frame.size, p->options.transfer_options);
  }
  p->adjacency = vertex_adjacency(p->weld.count, p->mesh.triangles);
  const size_t nv = p->face.mesh.positions.size();
  const uint32_t nj = mk.joint_count();
  std::vector<float> dense(nv * nj);
  for (size_t v = 0; v < nv; ++v) std::copy_n(&p->weights[size_t(p->weld.rep[v]) * nj], nj, &dense[v * nj]);
  limit_skin_weights(dense, nj, p->rig.joints, p->rig.weights);
  p->rig.joint_names = mk.joint_names;
  p->rig.joint_parents = mk.joint_parents;
  p->rig.joint_positions = p->joints;
  slot = std::move(p);
  return *slot;
}

void finish(benchmark::State& state, const Prepared& p) {
  const double nv = double(p.face.mesh.positions.size());
  state.counters["vertices"] = nv;
  state.SetItemsProcessed(int64_t(state.iterations() * nv));
}

void BM_Load(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) benchmark::DoNotOptimize(load_face(p.path));
  finish(state, p);
}

void BM_Weld(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) {
    Weld w = weld_by_position(p.face.mesh.positions);
    TriMesh m = welded_mesh(p.face.mesh, w);
    benchmark::DoNotOptimize(m.normals.data());
  }
  finish(state, p);
}

void BM_Normals(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) benchmark::DoNotOptimize(vertex_normals(p.mesh.positions, p.mesh.triangles));
  finish(state, p);
}

void BM_FaceTree(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) {
    TriangleTree t(p.mesh.positions, p.mesh.triangles);
    benchmark::DoNotOptimize(&t);
  }
  finish(state, p);
}

void BM_FaceTreeRegion(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) {
    TriangleTree t(p.mesh.positions, p.mesh.triangles, p.region, kReach * p.frame.size);
    benchmark::DoNotOptimize(&t);
  }
  state.counters["region_triangles"] = double(p.tree->region_triangles());
  finish(state, p);
}

// A kd-tree over the face vertices (the registration's feature matching).
void BM_PointTree(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) {
    PointTree t(p.mesh.positions);
    benchmark::DoNotOptimize(&t);
  }
  finish(state, p);
}

void BM_Placement(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) {
    Placement pl = place_maskle(default_maskle(), p.points, p.tree.get(), p.options.placement);
    benchmark::DoNotOptimize(placed_positions(default_maskle(), pl));
  }
  finish(state, p);
}

void BM_Registration(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  RegisterStats s;
  for (auto _ : state) {
    std::vector<glm::vec3> x = p.placed;
    s = register_maskle(x, default_maskle(), p.points, p.mesh, p.tree.get(), p.frame.size, p.options.registration);
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["iterations"] = s.iterations;
  state.counters["matched"] = s.matched;
  finish(state, p);
}

void BM_Shrink(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  const Maskle& mk = default_maskle();
  const Adjacency adj = polygon_adjacency(mk.vertex_count(), mk.faces);
  ShrinkStats s;
  for (auto _ : state) {
    std::vector<glm::vec3> x = placed_positions(mk, p.paper_placement);
    s = shrink_maskle(x, mk.triangles, adj, *p.tree, p.paper_placement.tongue_direction, p.frame.size, p.paper.shrink);
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["iterations"] = s.iterations;
  state.counters["collision_queries"] = double(s.collision_queries);
  finish(state, p);
}

void BM_Bones(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) benchmark::DoNotOptimize(recreate_joints(default_maskle(), p.fitted, p.fitted_size));
  finish(state, p);
}

void BM_Transfer(benchmark::State& state, uint32_t k, int threads) {
  const Prepared& p = prepared(k);
  const Maskle& mk = default_maskle();
  auto limit = limit_threads(threads);
  TransferStats ts;
  for (auto _ : state) {  // as fit_face: the mask's BVHs are part of the stage
    RayCaster rays(p.fitted, mk.triangles);
    TriangleTree mask_tree(p.fitted, mk.triangles);
    benchmark::DoNotOptimize(
        transfer_weights(p.mesh, mk, p.fitted, rays, mask_tree, p.frame.size, p.options.transfer_options, &ts));
  }
  state.counters["candidates"] = ts.candidates;
  state.counters["ray_hits"] = ts.ray_hits;
  state.counters["inpainted"] = ts.inpainted;
  finish(state, p);
}

void BM_Adjacency(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  for (auto _ : state) benchmark::DoNotOptimize(vertex_adjacency(p.weld.count, p.mesh.triangles));
  finish(state, p);
}

void BM_Smoothing(benchmark::State& state, uint32_t k, int threads) {
  const Prepared& p = prepared(k);
  auto limit = limit_threads(threads);
  SmoothOptions o;
  o.iterations = 2;  // the paper's setting (the default method runs 0 iterations)
  for (auto _ : state) {
    state.PauseTiming();
    WeightRows w = p.weights;
    state.ResumeTiming();
    smooth_weights(w, default_maskle().joint_count(), p.adjacency, o);
    benchmark::DoNotOptimize(w.data());
  }
  finish(state, p);
}

void BM_Skin(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  const uint32_t nj = default_maskle().joint_count();
  const size_t nv = p.face.mesh.positions.size();
  for (auto _ : state) {
    std::vector<float> dense(nv * nj);
    for (size_t v = 0; v < nv; ++v) std::copy_n(&p.weights[size_t(p.weld.rep[v]) * nj], nj, &dense[v * nj]);
    std::vector<glm::u16vec4> j;
    std::vector<glm::vec4> w;
    limit_skin_weights(dense, nj, j, w);
    benchmark::DoNotOptimize(w.data());
  }
  finish(state, p);
}

void BM_Write(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  const std::string out = (temp_dir() / ("k" + std::to_string(k)) / "rigged.glb").string();
  for (auto _ : state) write_rigged_face(p.face, p.rig, out);
  finish(state, p);
}

void BM_WriteUnchanged(benchmark::State& state, uint32_t k) {
  const Prepared& p = prepared(k);
  const std::string out = (temp_dir() / ("k" + std::to_string(k)) / "unchanged.glb").string();
  for (auto _ : state) write_unchanged(p.face, out);
  finish(state, p);
}

std::vector<uint32_t> splits() {
  const char* env = std::getenv("MASKLE_BENCH_SPLITS");
  std::stringstream in(env && *env ? env : "1,3,10");
  std::vector<uint32_t> out;
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(uint32_t(std::stoul(item)));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  for (uint32_t k : splits()) {
    const std::string s = "/k:" + std::to_string(k);
    auto reg = [&](const std::string& name, auto fn) {
      return benchmark::RegisterBenchmark((name + s).c_str(), fn, k)->Unit(benchmark::kMillisecond)->UseRealTime();
    };
    reg("load", BM_Load);
    reg("weld", BM_Weld);
    reg("normals", BM_Normals);
    reg("face_tree", BM_FaceTree);
    reg("face_tree_region", BM_FaceTreeRegion);
    reg("point_tree", BM_PointTree);
    reg("placement", BM_Placement);
    reg("registration", BM_Registration);
    reg("shrink", BM_Shrink)->Iterations(1);
    reg("bones", BM_Bones);
    for (int j : {1, 2})
      benchmark::RegisterBenchmark(("transfer" + s + "/threads:" + std::to_string(j)).c_str(), BM_Transfer, k, j)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    reg("adjacency", BM_Adjacency);
    for (int j : {1, 2})
      benchmark::RegisterBenchmark(("smoothing" + s + "/threads:" + std::to_string(j)).c_str(), BM_Smoothing, k, j)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    reg("skin", BM_Skin);
    reg("write", BM_Write);
    reg("write_unchanged", BM_WriteUnchanged);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(temp_dir(), ec);
  return 0;
}
