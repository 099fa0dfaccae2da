// The Maskle pipeline (Evans et al. 2009, sections 3.2 and 3.3), stage by stage:
// weld -> markers -> placement (3.2.1) -> shrinking (3.2.2) or registration -> bones (3.3) ->
// transfer (3.3) or envelope (section 4 baseline) -> smoothing (3.3) -> skin weights.
#include "maskle/fit.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <cstdio>
#include <cstdlib>
#include <cmath>

#include <glm/geometric.hpp>

#include "maskle/bones.h"
#include "maskle/error.h"
#include "maskle/raycast.h"
#include "maskle/skin_weights.h"
#include "maskle/spatial.h"

namespace maskle {

FitOptions fit_options_for(Method method) {
  FitOptions o;
  o.method = method;
  if (method == Method::paper) {
    o.placement.front_offset = 0.3f;
    o.transfer_options.interpolation = Interpolation::shepard;
    o.transfer_options.max_distance = 0.0f;  // the paper's rays are infinite
    o.transfer_options.min_normal_dot = -1.0f;
    o.transfer_options.closest_fallback = false;
    o.transfer_options.inpaint = false;
    o.smooth.iterations = 2;
  } else {
    o.placement.front_offset = 0.0f;
    o.transfer_options.interpolation = Interpolation::barycentric;
    o.transfer_options.max_distance = 0.1f;
    o.transfer_options.min_normal_dot = 0.5f;
    o.transfer_options.closest_fallback = true;
    o.transfer_options.fallback_distance = 0.05f;
    o.transfer_options.inpaint = true;
    o.transfer_options.inpaint_distance = 0.15f;
    o.smooth.iterations = 1;
  }
  return o;
}

namespace {

using Clock = std::chrono::steady_clock;

struct StageTimer {
  std::vector<StageReport>& out;
  const Progress& progress;
  StageReport report;
  Clock::time_point start = Clock::now();
  StageTimer(std::vector<StageReport>& o, const Progress& p, const std::string& name) : out(o), progress(p) {
    report.name = name;
    if (progress) progress(name, 0.0);
  }
  void count(const std::string& k, double v) { report.counts.emplace_back(k, v); }
  ~StageTimer() {
    report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (progress) progress(report.name, 1.0);
    out.push_back(report);
  }
};

MarkerPoints marker_points(const std::vector<glm::vec3>& positions, const MarkerIndices& markers) {
  MarkerPoints p;
  for (int k = 0; k < marker_count; ++k) p[k] = positions[markers[k]];
  return p;
}

}  // namespace

FitResult fit_face(const FaceScene& face, const MarkerIndices& markers, const Maskle& maskle, FitOptions options,
                   const Progress& progress) {
  FitResult result;
  const uint32_t nj = maskle.joint_count();

  // Weld by position: seam duplicates are one vertex for every computation (and get equal weights).
  Weld weld;
  TriMesh mesh;
  {
    StageTimer st(result.stages, progress, "weld");
    weld = weld_by_position(face.mesh.positions);
    mesh = welded_mesh(face.mesh, weld);
    st.count("vertices", double(face.mesh.positions.size()));
    st.count("welded", double(weld.count));
    st.count("triangles", double(mesh.triangles.size()));
  }
  MarkerIndices welded_markers;
  for (int k = 0; k < marker_count; ++k) welded_markers[k] = weld.rep[markers[k]];
  const MarkerPoints points = marker_points(mesh.positions, welded_markers);
  glm::vec3 forward(0.0f);
  for (int k = 0; k < marker_count; ++k) forward += mesh.normals[welded_markers[k]];
  check_marker_geometry(points, forward, face.path);
  const FaceFrame frame = face_frame(points);

  std::unique_ptr<TriangleTree> face_tree;
  {
    StageTimer st(result.stages, progress, "face_tree");
    face_tree = std::make_unique<TriangleTree>(mesh.positions, mesh.triangles);
    st.count("triangles", double(mesh.triangles.size()));
  }

  std::vector<glm::vec3> fitted;
  {
    StageTimer st(result.stages, progress, "placement");
    result.placement = place_maskle(maskle, points, face_tree.get(), options.placement);
    fitted = placed_positions(maskle, result.placement);
    st.count("scale", result.placement.scale);
    st.count("landmark_rms", result.placement.landmark_rms);
    st.count("front_offset", result.placement.offset / frame.size);
    st.count("face_size_m", frame.size);
  }

  if (options.method == Method::paper) {
    StageTimer st(result.stages, progress, "shrink");
    Adjacency adj = polygon_adjacency(maskle.vertex_count(), maskle.faces);
    ShrinkStats s = shrink_maskle(fitted, maskle.triangles, adj, *face_tree, result.placement.tongue_direction,
                                  frame.size, options.shrink);
    st.count("iterations", s.iterations);
    st.count("frozen", s.frozen);
    st.count("vertices", s.vertex_count);
    st.count("collision_queries", double(s.collision_queries));
    if (!s.converged)
      result.warnings.push_back("shrink: stopped at the iteration bound (" + std::to_string(s.iterations) + ") with " +
                                std::to_string(s.vertex_count - s.frozen) + " of " + std::to_string(s.vertex_count) +
                                " mask vertices not touching the face");
  } else {
    StageTimer st(result.stages, progress, "registration");
    RegisterStats s = register_maskle(fitted, maskle, points, mesh, *face_tree, frame.size, options.registration);
    st.count("iterations", s.iterations);
    st.count("matched", s.matched);
    st.count("mean_distance_before", s.mean_distance_before);
    st.count("mean_distance_after", s.mean_distance_after);
  }
  result.fitted_mask = fitted;
  if (const char* dump = std::getenv("MASKLE_DUMP_MASK")) {  // TEMP debug
    FILE* f = std::fopen(dump, "w");
    for (auto& p : fitted) std::fprintf(f, "%.7f %.7f %.7f\n", p.x, p.y, p.z);
    std::fclose(f);
  }

  // The fitted mask's own face size scales the joint anchors' offsets.
  MarkerPoints fitted_landmarks;
  for (int k = 0; k < marker_count; ++k) fitted_landmarks[k] = fitted[maskle.landmarks[k]];
  const float fitted_size = face_frame(fitted_landmarks).size;
  std::vector<glm::vec3> joints;
  {
    StageTimer st(result.stages, progress, "bones");
    joints = recreate_joints(maskle, fitted, fitted_size);
    st.count("joints", nj);
  }

  std::vector<float> w;
  if (options.transfer == TransferKind::envelope) {
    StageTimer st(result.stages, progress, "envelope");
    std::vector<glm::vec3> tails(nj);
    for (uint32_t j = 0; j < nj; ++j) {
      JointAnchor a = maskle.anchors[j];
      a.offset = glm::vec3(0.0f);
      tails[j] = anchor_position(a, fitted, maskle.triangles, fitted_size);
    }
    w = envelope_weights(mesh.positions, joints, tails, frame.size, options.envelope);
    st.count("vertices", mesh.positions.size());
  } else {
    StageTimer st(result.stages, progress, "transfer");
    RayCaster rays(fitted, maskle.triangles);
    TriangleTree mask_tree(fitted, maskle.triangles);
    TransferStats ts;
    w = transfer_weights(mesh, maskle, fitted, rays, mask_tree, frame.size, options.transfer_options, &ts);
    st.count("candidates", ts.candidates);
    st.count("ray_hits", ts.ray_hits);
    st.count("fallback_hits", ts.fallback_hits);
    st.count("inpainted", ts.inpainted);
    st.count("unweighted", ts.unweighted);
    if (ts.ray_hits + ts.fallback_hits == 0)
      throw Error(ExitCode::fit, face.path, "transfer", "no face vertex received weights from the Maskle (check the markers)");
  }

  {
    StageTimer st(result.stages, progress, "smoothing");
    Adjacency adj = vertex_adjacency(weld.count, mesh.triangles);
    smooth_weights(w, nj, adj, options.smooth);
    st.count("iterations", options.smooth.iterations);
  }

  {
    StageTimer st(result.stages, progress, "skin");
    const size_t nv = face.mesh.positions.size();
    result.dense_weights.resize(nv * nj);
    for (size_t v = 0; v < nv; ++v)
      std::copy_n(&w[size_t(weld.rep[v]) * nj], nj, &result.dense_weights[v * nj]);
    limit_skin_weights(result.dense_weights, nj, result.rig.joints, result.rig.weights);
    result.rig.joint_names = maskle.joint_names;
    result.rig.joint_parents = maskle.joint_parents;
    result.rig.joint_positions = joints;
    uint32_t weighted = 0;
    for (size_t v = 0; v < nv; ++v)
      if (result.rig.weights[v].x < 1.0f || result.rig.joints[v].x != 0) ++weighted;
    st.count("vertices", double(nv));
    st.count("facially_weighted", weighted);
  }
  return result;
}

}  // namespace maskle

#include <tbb/global_control.h>

namespace maskle {

std::shared_ptr<void> limit_threads(int threads) {
  if (threads <= 0) return nullptr;
  return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
}

}  // namespace maskle
