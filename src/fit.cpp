// The Maskle pipeline (Evans et al. 2009, sections 3.2 and 3.3), stage by stage:
// weld -> markers -> placement (3.2.1) -> shrinking (3.2.2) or registration -> bones (3.3) ->
// transfer (3.3) or envelope (section 4 baseline) -> smoothing (3.3) -> skin weights.
#include "maskle/fit.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/task_group.h>

#include "maskle/bones.h"
#include "maskle/error.h"
#include "maskle/raycast.h"
#include "maskle/register.h"
#include "maskle/skin_weights.h"
#include "maskle/spatial.h"
#include "maskle/weight_rows.h"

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
  }
  return o;
}

FitOptions with_maskle_settings(FitOptions options, const Maskle& maskle) {
  // The paper method keeps the paper's settings and the envelope baseline does not use the
  // Maskle's weights, which the carried settings are chosen for.
  if (options.method != Method::maskle || options.transfer != TransferKind::rays) return options;
  if (maskle.fit.smooth) options.smooth.iterations = *maskle.fit.smooth;
  if (maskle.fit.smooth_radius) options.smooth.radius = float(*maskle.fit.smooth_radius);
  if (maskle.fit.one_to_one) options.registration.one_to_one = *maskle.fit.one_to_one;
  return options;
}

void set_smoothing_iterations(FitOptions& options, int iterations) {
  options.smooth.iterations = iterations;
  options.smooth.radius = 0.0f;
}

StageTimer::StageTimer(std::vector<StageReport>& out, const Progress& progress, const std::string& name)
    : out_(out), progress_(progress), start_(std::chrono::steady_clock::now()) {
  report_.name = name;
  if (progress_) progress_(name, 0.0);
}

StageTimer::~StageTimer() {
  report_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (progress_) progress_(report_.name, 1.0);
  out_.push_back(report_);
}

void StageTimer::count(const std::string& name, double value) { report_.counts.emplace_back(name, value); }

namespace {

MarkerPoints marker_points(const std::vector<glm::vec3>& positions, const MarkerIndices& markers) {
  MarkerPoints p;
  for (int k = 0; k < marker_count; ++k) p[k] = positions[markers[k]];
  return p;
}

// How far (face-size units) the face tree's queries reach from the mask's placed vertices: the
// registration's matching distance and its motion. Farther queries stay exact (spatial.h).
constexpr float reach = 0.25f;

// The mask's vertices placed on the face and, for a placement in front, copies moved back along
// the tongue every `reach` up to the front offset and a step more.
std::vector<glm::vec3> mask_reach(const Maskle& maskle, const Placement& at_face, const FaceFrame& frame,
                                  const FitOptions& options) {
  const std::vector<glm::vec3> placed = placed_positions(maskle, at_face);
  std::vector<glm::vec3> out = placed;
  const float front = options.placement.front_offset;
  for (int k = 1; front > 0.0f && float(k - 1) * reach <= front; ++k)
    for (const glm::vec3& p : placed) out.push_back(p - float(k) * reach * frame.size * at_face.tongue_direction);
  return out;
}

}  // namespace

FitResult fit_face(const TriMesh& face, const std::string& face_file, const MarkerIndices& markers,
                   const Maskle& maskle, const FitOptions& options, const Progress& progress) {
  FitResult result;
  const uint32_t nj = maskle.joint_count();

  // Weld by position: seam duplicates are one vertex for every computation (and get equal weights).
  Weld weld;
  TriMesh mesh;
  {
    StageTimer st(result.stages, progress, "weld");
    weld = weld_by_position(face.positions);
    mesh = welded_mesh(face, weld);
    st.count("vertices", double(face.positions.size()));
    st.count("welded", double(weld.count));
    st.count("triangles", double(mesh.triangles.size()));
  }
  MarkerIndices welded_markers;
  for (int k = 0; k < marker_count; ++k) welded_markers[k] = weld.rep[markers[k]];
  MarkerPoints points = marker_points(mesh.positions, welded_markers);
  check_marker_geometry(points, face_forward(mesh.positions, mesh.triangles, points), face_file);
  FaceFrame frame = face_frame(points);
  // The similarity part of the placement does not depend on the face's triangles: it is computed
  // once, sizes the face tree's region, and is then moved in front when the method asks for it.
  Placement at_face = place_on_face(maskle, points);
  check_face_likeness(face_likeness(points, at_face), options.placement.face_check, face_file);

  // The face's tree (collision of the paper's shrinking, stepping back a placement in front, the
  // closest-point rounds of registration) is built once for the run, region first: the triangles
  // near where the mask goes (placed on the face, and for a placement in front the way back to
  // it), the rest only if a query reaches out there (spatial.h). The default method's
  // registration matches face vertices (its own kD-tree) and needs no triangle tree.
  std::unique_ptr<TriangleTree> face_tree;
  if (options.method == Method::paper || options.placement.front_offset > 0.0f ||
      uses_face_tree(options.registration)) {
    StageTimer st(result.stages, progress, "face_tree");
    face_tree = std::make_unique<TriangleTree>(mesh.positions, mesh.triangles,
                                               mask_reach(maskle, at_face, frame, options), reach * frame.size);
    st.count("triangles", double(mesh.triangles.size()));
    st.count("region_triangles", double(face_tree->region_triangles()));
  }

  // Markers as a hint (the default method): a registration whose pin fades lets the face's
  // features place each landmark; a marker farther from it than the tolerance is moved there, and
  // the placement is made again from the settled markers.
  // When no marker moves, the registration starts from the same placed mask and reuses the
  // settling's match samples (at millions of face vertices, their kD-tree is most of a round's cost).
  // That registration does not wait for the settling: it runs beside it, from the given markers,
  // and is kept when no marker moved (its inputs are then exactly those it would have had after
  // the settling, so the result is the same, bit for bit). The two registrations' sparse
  // factorisations run on one thread each, so on two cores they overlap.
  MatchSamples samples;
  std::vector<glm::vec3> fitted;
  bool registered = false;  // `fitted` already holds the registration run beside the settling
  RegisterStats registered_stats;
  if (options.method != Method::paper && options.hint.tolerance > 0.0f) {
    StageTimer st(result.stages, progress, "settle_markers");
    uint32_t moved = 0;
    const std::vector<glm::vec3> placed = placed_positions(maskle, at_face);
    samples = match_samples(mesh, placed, frame.size, options.registration);
    // Beside the settling only when the registration's inputs cannot depend on it otherwise than
    // through the markers (no face tree: no placement in front, no closest-point rounds), and only
    // with a second thread to run it: on one, a marker that moves would cost a third registration.
    const bool beside =
        face_tree == nullptr && samples.tree != nullptr &&
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism) > 1;
    MarkerPoints settled;
    std::exception_ptr beside_error;
    auto settle = [&] {  // beside: no face tree, by the condition above
      settled = settle_markers(placed, maskle, points, mesh, face_tree.get(), frame.size, options.registration,
                               options.hint, &moved, &samples);
    };
    if (beside) {
      tbb::task_group g;
      g.run([&] {
        try {
          fitted = placed;
          registered_stats =
              register_maskle(fitted, maskle, points, mesh, nullptr, frame.size, options.registration, &samples);
        } catch (...) {
          beside_error = std::current_exception();  // rethrown only if its result is used
        }
      });
      g.run_and_wait(settle);
    } else {
      settle();
    }
    if (moved > 0) {
      points = settled;
      frame = face_frame(points);
      at_face = place_on_face(maskle, points);
      samples = MatchSamples{};
    } else if (beside) {
      if (beside_error) std::rethrow_exception(beside_error);
      registered = true;
    }
    st.count("moved", moved);
  }

  {
    StageTimer st(result.stages, progress, "placement");
    result.placement = at_face;
    if (face_tree) move_in_front(result.placement, maskle, *face_tree, options.placement);
    if (!registered) fitted = placed_positions(maskle, result.placement);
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
    st.count("face_tree_outside", face_tree->outside_built() ? 1.0 : 0.0);
    if (!s.converged)
      result.warnings.push_back("shrink: stopped at the iteration bound (" + std::to_string(s.iterations) + ") with " +
                                std::to_string(s.vertex_count - s.frozen) + " of " + std::to_string(s.vertex_count) +
                                " mask vertices not touching the face");
  } else {
    StageTimer st(result.stages, progress, "registration");
    RegisterStats s = registered_stats;
    if (!registered) {
      const bool reuse = samples.tree != nullptr && result.placement.offset == 0.0f;
      s = register_maskle(fitted, maskle, points, mesh, face_tree.get(), frame.size, options.registration,
                          reuse ? &samples : nullptr);
    }
    st.count("iterations", s.iterations);
    st.count("matched", s.matched);
    st.count("match_distance_before", s.match_distance_before);
    st.count("match_distance_after", s.match_distance_after);
    st.count("beside_settling", registered ? 1.0 : 0.0);
    if (face_tree) st.count("face_tree_outside", face_tree->outside_built() ? 1.0 : 0.0);
  }
  face_tree.reset();  // not needed any more
  result.fitted_mask = fitted;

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

  // Weights are computed on the part of the face they can reach: the vertices inside the
  // transfer's sphere (as transfer_weights tests them) grown by one edge ring per smoothing
  // iteration. Every vertex outside stays on the root joint: transfer and smoothing on this part
  // give the same rows as on the whole face, bit for bit (smoothing changes a row only next to a
  // row that is not pure root; see docs/performance.md).
  // A smoothing radius (a Maskle's setting) becomes iterations on this face's edges: those within
  // the fitted mask's reach from its centroid (a ball that turns with the face, unlike the
  // transfer's sphere around the axis-aligned bounds).
  SmoothOptions smooth = options.smooth;
  if (smooth.radius > 0.0f) {
    Ball reach;
    for (const glm::vec3& p : fitted) reach.centre += p;
    reach.centre /= float(std::max<size_t>(1, fitted.size()));
    for (const glm::vec3& p : fitted) reach.radius = std::max(reach.radius, glm::length(p - reach.centre));
    smooth.iterations = smoothing_iterations_for_radius(mesh, reach, frame.size, smooth);
    if (smooth.iterations > smooth.max_radius_iterations) {
      char radius[32];
      std::snprintf(radius, sizeof radius, "%g", double(smooth.radius));
      result.warnings.push_back(std::string("smoothing: the Maskle's radius of ") + radius +
                                " face sizes needs " + std::to_string(smooth.iterations) +
                                " iterations on this mesh; smoothing " + std::to_string(smooth.max_radius_iterations) +
                                " (a narrower radius)");
      smooth.iterations = smooth.max_radius_iterations;
    }
  }
  const int smooth_rings = std::max(0, smooth.iterations);
  MeshPart part;
  WeightRows w;  // #part vertices x #J
  if (options.transfer == TransferKind::envelope) {
    StageTimer st(result.stages, progress, "envelope");
    std::vector<glm::vec3> tails(nj);
    for (uint32_t j = 0; j < nj; ++j) {
      JointAnchor a = maskle.anchors[j];
      a.offset = glm::vec3(0.0f);
      tails[j] = anchor_position(a, fitted, maskle.triangles, fitted_size);
    }
    part.mesh = std::move(mesh);  // the envelope weights every vertex
    part.index.resize(weld.count);
    for (uint32_t v = 0; v < weld.count; ++v) part.index[v] = v;
    w = envelope_weights(part.mesh.positions, joints, tails, frame.size, options.envelope);
    st.count("vertices", part.mesh.positions.size());
  } else {
    StageTimer st(result.stages, progress, "transfer");
    // The mask's BVHs: built once per run.
    RayCaster rays(fitted, maskle.triangles);
    TriangleTree mask_tree(fitted, maskle.triangles);
    // The whole welded face is not needed any more: it becomes the part.
    part = mesh_part_in_ball(std::move(mesh), transfer_sphere(fitted, options.transfer_options), smooth_rings);
    TransferStats ts;
    w = transfer_weights(part.mesh, maskle, fitted, rays, mask_tree, frame.size, options.transfer_options, &ts);
    ts.unweighted += weld.count - uint32_t(part.mesh.positions.size());  // the root rows outside the part
    st.count("candidates", ts.candidates);
    st.count("ray_hits", ts.ray_hits);
    st.count("fallback_hits", ts.fallback_hits);
    st.count("inpainted", ts.inpainted);
    st.count("unweighted", ts.unweighted);
    st.count("region_vertices", double(part.mesh.positions.size()));
    if (ts.ray_hits + ts.fallback_hits == 0) {
      std::string why = "no face vertex received weights from the Maskle (check the markers";
      for (const std::string& w : result.warnings) why += "; " + w;  // e.g. shrinking never touched the face
      throw Error(ExitCode::fit, face_file, "transfer", why + ")");
    }
  }

  {
    StageTimer st(result.stages, progress, "smoothing");
    if (smooth.iterations > 0) {
      Adjacency adj = vertex_adjacency(uint32_t(part.mesh.positions.size()), part.mesh.triangles);
      smooth_weights(w, nj, adj, smooth);
    }
    st.count("iterations", smooth.iterations);
    if (smooth.radius > 0.0f) st.count("radius", smooth.radius);
  }
  part.mesh = TriMesh();

  {
    StageTimer st(result.stages, progress, "skin");
    const size_t nv = face.positions.size();
    finish_skin_weights(w, nj, weld.rep, part.index.data(), result.rig.joints, result.rig.weights,
                        options.keep_dense_weights ? &result.dense_weights : nullptr);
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

std::shared_ptr<void> limit_threads(int threads) {
  if (threads <= 0) return nullptr;
  return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
}

int available_cores() { return std::max(1, tbb::info::default_concurrency()); }

}  // namespace maskle
