// The JSON documents shared by the CLI and the Python module (report.h).
#include "report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "maskle/error.h"
#include "maskle/gltf_io.h"

namespace maskle::cli {

MarkerSearch search_markers(const TriMesh& face, const std::string& file, const Maskle& maskle,
                            std::vector<StageReport>& stages, const Progress& progress,
                            const std::vector<MarkerTemplate>& others) {
  StageTimer st(stages, progress, "markers");
  MarkerSearch s = others.empty() ? find_markers(face, maskle, file) : find_markers_among(face, maskle, others, file);
  float lowest = 1.0f;
  for (float c : s.confidence) lowest = std::min(lowest, c);
  for (const auto& [name, value] : s.counts) st.count(name, value);
  st.count("min_confidence", lowest);
  return s;
}

std::vector<MarkerTemplate> marker_templates(const std::function<std::string(const std::string&)>& locate) {
  std::vector<MarkerTemplate> out;
  for (const char* file : {"bento_ruth2.glb"}) {
    std::string path;
    try {
      path = locate(file);
    } catch (const Error&) {
      continue;  // not bundled with this installation
    }
    out.push_back({path, [path]() { return load_maskle(path); }});
  }
  return out;
}

std::string search_template(const MarkerSearch& s, const std::string& first,
                            const std::vector<MarkerTemplate>& others) {
  return s.template_index == 0 || s.template_index > others.size() ? first : others[s.template_index - 1].name;
}

std::string template_warning(const MarkerSearch& s, const std::string& template_path, const std::string& maskle_path) {
  if (s.template_index == 0) return "";
  char buf[64];
  if (s.shares == 2)
    std::snprintf(buf, sizeof buf, "mesh coincidence %.2f", double(s.coincidence));
  else
    std::snprintf(buf, sizeof buf, "rigid fit residual %.3f", double(s.residual));
  return std::string("the face shares the ") + (s.shares == 2 ? "mesh" : "surface") + " of " + template_path + " (" +
         buf + "): the markers were found with it as template, and it is the Maskle for this head (--maskle " +
         template_path + "); the fit uses " + maskle_path;
}

nlohmann::ordered_json marker_search_json(const MarkerSearch& s, const std::string& template_path) {
  nlohmann::ordered_json j;
  nlohmann::ordered_json markers;
  for (int k = 0; k < marker_count; ++k) {
    const glm::vec3& p = s.points[size_t(k)];
    markers[marker_names()[size_t(k)]] = {
        {"vertex", s.markers[size_t(k)]}, {"position", {p.x, p.y, p.z}}, {"confidence", s.confidence[size_t(k)]}};
  }
  j["markers"] = markers;
  j["residual_face_units"] = s.residual;
  j["unmatched_fraction"] = s.unmatched;
  j["face_size"] = s.face_size;
  nlohmann::ordered_json axes;
  const char* names[] = {"left", "up", "front"};
  for (int c = 0; c < 3; ++c) axes[names[c]] = {s.orientation[c].x, s.orientation[c].y, s.orientation[c].z};
  j["axes"] = axes;
  j["hypotheses"] = s.hypotheses;
  j["template"] = template_path;
  j["coincidence"] = s.coincidence;
  j["shares"] = s.shares == 2 ? "mesh" : s.shares == 1 ? "surface" : "none";
  j["warnings"] = s.warnings;
  return j;
}

void count_loaded(StageTimer& load, const FaceScene& face, const Maskle& maskle) {
  load.count("vertices", double(face.mesh.positions.size()));
  load.count("triangles", double(face.mesh.triangles.size()));
  load.count("normals_from_file", face.normals_from_file ? 1.0 : 0.0);
  load.count("normals_recomputed", double(face.normals_recomputed));
  load.count("maskle_vertices", double(maskle.vertex_count()));
  load.count("maskle_triangles", double(maskle.triangles.size()));
  load.count("joints", double(maskle.joint_count()));
}

nlohmann::ordered_json stages_json(const std::vector<StageReport>& stages) {
  nlohmann::ordered_json arr = nlohmann::ordered_json::array();
  for (const StageReport& s : stages) {
    nlohmann::ordered_json j;
    j["name"] = s.name;
    j["seconds"] = s.seconds;
    nlohmann::ordered_json c = nlohmann::ordered_json::object();
    for (const auto& kv : s.counts) c[kv.first] = kv.second;
    j["counts"] = c;
    arr.push_back(j);
  }
  return arr;
}

nlohmann::ordered_json settings_json(const std::string& method, const std::string& transfer, int threads,
                                     const FitOptions& o) {
  nlohmann::ordered_json s;
  s["method"] = method;
  s["transfer"] = transfer;
  s["interpolation"] = o.transfer_options.interpolation == Interpolation::shepard ? "shepard" : "barycentric";
  s["shrink"] = {{"a", o.shrink.a}, {"b", o.shrink.b}, {"max_iterations", o.shrink.max_iterations}};
  s["registration_iterations"] = o.registration.iterations;
  s["registration_one_to_one"] = o.registration.one_to_one;
  // A radius is resolved to iterations on the face: those are in the smoothing stage's counts.
  if (o.smooth.radius > 0.0f)
    s["smoothing"] = {{"radius", std::round(double(o.smooth.radius) * 1e6) / 1e6}, {"strength", o.smooth.strength}};
  else
    s["smoothing"] = {{"iterations", o.smooth.iterations}, {"strength", o.smooth.strength}};
  s["face_check"] = o.placement.face_check.enabled;  // false: --force
  s["threads"] = threads;
  return s;
}

nlohmann::ordered_json fit_report_json(const FitReportHeader& h, const nlohmann::ordered_json& settings,
                                       const FitResult& result, const std::vector<StageReport>& stages,
                                       const std::vector<std::string>& warnings, double total_seconds) {
  nlohmann::ordered_json doc;
  doc["maskle_version"] = MASKLE_VERSION;
  doc["input"] = h.input;
  if (h.search) {
    doc["markers"] = nullptr;
    doc["marker_search"] = marker_search_json(*h.search, h.search_template);
  } else {
    doc["markers"] = h.markers;
  }
  doc["maskle"] = h.maskle;
  doc["output"] = h.output;
  doc["settings"] = settings;
  const Placement& p = result.placement;
  nlohmann::ordered_json pl;
  pl["scale"] = p.scale;
  nlohmann::ordered_json rot = nlohmann::ordered_json::array();
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) rot.push_back(p.rotation[c][r]);
  pl["rotation_column_major"] = rot;
  pl["translation"] = {p.translation.x, p.translation.y, p.translation.z};
  pl["tongue_direction"] = {p.tongue_direction.x, p.tongue_direction.y, p.tongue_direction.z};
  pl["front_offset"] = p.offset;
  pl["landmark_rms_face_units"] = p.landmark_rms;
  pl["face_size"] = p.face_frame.size;
  doc["placement"] = pl;
  doc["stages"] = stages_json(stages);
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (size_t j = 0; j < result.rig.joint_names.size(); ++j) {
    const glm::vec3& q = result.rig.joint_positions[j];
    joints.push_back({{"name", result.rig.joint_names[j]}, {"position", {q.x, q.y, q.z}}});
  }
  doc["joints"] = joints;
  doc["warnings"] = warnings;
  doc["total_seconds"] = total_seconds;
  return doc;
}

CompareRun compare_files(const std::string& gold_file, const std::string& result_file,
                         const std::string& gold_weights) {
  SkinnedMesh gold = load_skinned(gold_file);
  // The benchmark keeps the untruncated gold weights beside gold.glb: score against those.
  CompareRun run;
  run.gold_weights = gold_weights_for(gold_file, gold_weights);
  if (!run.gold_weights.empty()) use_gold_weights_f32(gold, run.gold_weights);
  SkinnedMesh result = load_skinned(result_file, uint32_t(gold.mesh.positions.size()));
  run.result = compare_skins(gold, result, gold_file, result_file);
  return run;
}

nlohmann::ordered_json compare_json(const CompareRun& run, const std::string& gold, const std::string& result) {
  const CompareResult& r = run.result;
  nlohmann::ordered_json j;
  j["case_mean"] = r.mean_percent;
  nlohmann::ordered_json b = nlohmann::ordered_json::object();
  for (const BoneScore& s : r.bones) b[s.name] = s.mean_percent;
  j["per_bone"] = b;
  j["rest"] = r.rest_percent;
  j["max_abs_diff"] = r.max_abs;
  j["worst_vertex"] = r.worst_vertex;
  j["dominant_agreement"] = r.dominant_agreement;
  j["scored_vertices"] = r.scored;
  j["n_vertices"] = r.vertices;
  j["missing_joints"] = r.missing_joints;
  auto deformation = [](const Deformation& d) {
    return nlohmann::ordered_json{{"mean_mm", d.mean_mm},   {"p95_mm", d.p95_mm},   {"max_mm", d.max_mm},
                                  {"mean_pct", d.mean_pct}, {"p95_pct", d.p95_pct}, {"max_pct", d.max_pct}};
  };
  nlohmann::ordered_json def = deformation(r.deformation);
  def["face_size_mm"] = r.face_size_mm;
  nlohmann::ordered_json poses = nlohmann::ordered_json::object();
  for (const PoseDeformation& p : r.poses) poses[p.pose] = deformation(p.error);
  def["poses"] = poses;
  j["deformation"] = def;
  j["gold"] = gold;
  j["result"] = result;
  j["gold_weights"] = run.gold_weights;
  return j;
}

}  // namespace maskle::cli
