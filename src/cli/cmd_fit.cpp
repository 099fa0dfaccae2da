// maskle fit: the whole pipeline on one face.
#include <chrono>
#include <cstdio>

#include "cli.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"
#include "maskle/preview.h"

namespace maskle::cli {

namespace {

struct FitArgs {
  std::string input, markers, output, maskle, mesh, node, parent_joint, report, preview,
      method = "maskle", transfer = "rays", existing_joints = "replace";
  std::vector<std::string> bind;  // MESH=JOINT
  int smooth = -1;
  int max_iterations = -1;
  int threads = 0;
  int reg_iterations = -1;
  float reg_stiffness = -1.0f, reg_decay = -1.0f, reg_normal = -2.0f, reg_feature = -1.0f;
  int reg_feature_rounds = -1;
  std::string reg_one_to_one;  // "on" / "off"; empty: the default, or the Maskle's own setting
  bool force = false;
  bool verbose = false;
  bool quiet = false;
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// One value of the settings as -v prints it: strings as they are, numbers as %g.
std::string setting_text(const nlohmann::ordered_json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return number_text(v.get<double>());
  return v.dump();
}

// "key=value key=value group key=value key=value ...": the settings on one line.
std::string settings_line(const nlohmann::ordered_json& settings) {
  std::string line;
  for (auto it = settings.begin(); it != settings.end(); ++it) {
    line += line.empty() ? "" : " ";
    if (!it->is_object()) {
      line += it.key() + "=" + setting_text(*it);
      continue;
    }
    line += it.key();
    for (auto kv = it->begin(); kv != it->end(); ++kv) line += " " + kv.key() + "=" + setting_text(*kv);
  }
  return line;
}

int run_fit(const FitArgs& a) {
  auto threads = limit_threads(a.threads);
  if (same_file(a.input, a.output))
    throw Error(ExitCode::usage, a.output, "--output", "the output path is the input; choose another file");
  const std::vector<OutputPath> outputs = {{"--output", a.output, true}, {"--report", a.report}};
  check_outputs({a.input, a.markers, a.maskle.empty() ? default_maskle_path() : a.maskle}, outputs, {a.preview});
  RigWriteOptions write_options;
  write_options.parent_joint = a.parent_joint;
  for (const std::string& b : a.bind) {
    const std::string::size_type eq = b.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == b.size())
      throw Error(ExitCode::usage, "", "--bind", "'" + b + "' is not MESH=JOINT");
    write_options.bind.emplace_back(b.substr(0, eq), b.substr(eq + 1));
  }
  FitOptions options = fit_options_for(a.method == "paper" ? Method::paper : Method::maskle);
  options.keep_dense_weights = false;  // the CLI writes the finished skin only (saves #V x #J floats)
  options.transfer = a.transfer == "envelope" ? TransferKind::envelope : TransferKind::rays;
  if (a.max_iterations >= 0) options.shrink.max_iterations = a.max_iterations;
  if (a.reg_iterations >= 0) options.registration.iterations = a.reg_iterations;
  if (a.reg_stiffness >= 0.0f) options.registration.stiffness = a.reg_stiffness;
  if (a.reg_decay >= 0.0f) options.registration.stiffness_decay = a.reg_decay;
  if (a.reg_normal >= -1.0f) options.registration.min_normal_dot = a.reg_normal;
  if (a.reg_feature >= 0.0f) options.registration.normal_weight = a.reg_feature;
  if (a.reg_feature_rounds >= 0) options.registration.feature_rounds = a.reg_feature_rounds;
  options.placement.face_check.enabled = !a.force;
  const std::string maskle_path = a.maskle.empty() ? default_maskle_path() : a.maskle;

  std::vector<StageReport> stages;
  auto t0 = std::chrono::steady_clock::now();
  Progress progress = terminal_progress(!a.quiet && !a.verbose);
  FaceScene face;
  MarkerIndices markers;
  Maskle maskle;
  {
    StageTimer st(stages, progress, "load");
    face = load_face(a.input, FaceLoadOptions{a.mesh, a.node});
    check_outputs(face.files, outputs, {a.preview});  // and the face's external buffers and images
    if (!a.markers.empty()) markers = load_markers(a.markers, uint32_t(face.mesh.positions.size()));
    maskle = load_maskle(maskle_path);
    replace_existing_joints(face, maskle.joint_names,
                            a.existing_joints == "error" ? ExistingJoints::error : ExistingJoints::replace);
    check_rig_write_options(face, maskle.joint_names, write_options);
    count_loaded(st, face, maskle);
  }
  options = with_maskle_settings(options, maskle);
  // The command line overrides the Maskle's settings.
  if (a.smooth >= 0) set_smoothing_iterations(options, a.smooth);
  if (!a.reg_one_to_one.empty()) options.registration.one_to_one = a.reg_one_to_one == "on";
  MarkerSearch search;
  std::string search_template_path = maskle_path;
  std::string choice_warning;
  if (a.markers.empty()) {
    // No --maskle: the marker template is chosen among the bundled Maskles (find_markers_among); the
    // fit keeps the default Maskle, with a warning when the face shares another bundled one's mesh
    // or surface.
    const std::vector<MarkerTemplate> others =
        a.maskle.empty() ? bundled_marker_templates() : std::vector<MarkerTemplate>{};
    search = search_markers(face.mesh, face.path, maskle, stages, progress, others);
    markers = search.markers;
    search_template_path = search_template(search, maskle_path, others);
    choice_warning = cli::template_warning(search, search_template_path, maskle_path);
  }
  const nlohmann::ordered_json settings = settings_json(a.method, a.transfer, a.threads, options);
  if (a.verbose) {
    std::fprintf(
        stderr, "maskle fit: input %s (mesh '%s', node %d), markers %s, maskle %s\n", a.input.c_str(),
        face.mesh_name.c_str(), face.node,
        a.markers.empty() ? ("found automatically, template " + search_template_path).c_str() : a.markers.c_str(),
        maskle_path.c_str());
    if (a.markers.empty()) print_marker_search(search);
    std::fprintf(stderr, "settings: %s\n", settings_line(settings).c_str());
  }
  // Warnings are printed once the rigged face is written: a run that fails prints its one error line.
  std::vector<std::string> warnings = face.warnings;
  warnings.insert(warnings.end(), search.warnings.begin(), search.warnings.end());

  FitResult result = fit_face(face.mesh, face.path, markers, maskle, options, progress);
  if (!choice_warning.empty()) result.warnings.insert(result.warnings.begin(), choice_warning);
  stages.insert(stages.end(), result.stages.begin(), result.stages.end());
  warnings.insert(warnings.end(), result.warnings.begin(), result.warnings.end());

  RigWriteReport written;
  {
    StageTimer st(stages, progress, "write");
    written = write_rigged_face(face, result.rig, a.output, write_options);
    if (!a.preview.empty()) {
      PreviewOptions po;
      po.result_file = a.output;
      const std::string png = write_fit_preview(face, result, maskle, a.preview, po);
      if (a.verbose) std::fprintf(stderr, "preview: %s\n", png.c_str());
    }
    st.count("vertices", double(face.mesh.positions.size()));
    st.count("joints", double(result.rig.joint_names.size()));
    st.count("existing_skin_joints", double(face.skin_joint_names.size()));
    st.count("dropped_influences", double(written.dropped_influences));
  }
  warnings.insert(warnings.end(), written.warnings.begin(), written.warnings.end());
  result.warnings.insert(result.warnings.end(), written.warnings.begin(), written.warnings.end());
  const double total = seconds_since(t0);
  if (a.verbose) {
    print_stages(stages);
    std::fprintf(stderr, "total: %.3f s\n", total);
  }
  if (!a.report.empty()) {
    FitReportHeader header;
    header.input = a.input;
    header.markers = a.markers;
    header.search = a.markers.empty() ? &search : nullptr;
    header.search_template = search_template_path;
    header.maskle = maskle_path;
    header.output = a.output;
    write_json(a.report, fit_report_json(header, settings, result, stages, result.warnings, total));
  }
  for (const std::string& w : warnings) std::fprintf(stderr, "maskle: warning: %s\n", w.c_str());
  return 0;
}

}  // namespace

Command add_fit(CLI::App& root) {
  auto args = std::make_shared<FitArgs>();
  const FitOptions d = fit_options_for(Method::maskle), paper = fit_options_for(Method::paper);
  const auto dflt = [](double v) { return " (default " + number_text(v) + ")"; };
  CLI::App* c = root.add_subcommand(
      "fit", "Rig a face: place, shrink and fit the Maskle, transfer its weights, write a skinned glTF");
  c->add_option("-i,--input", args->input, "Face to rig (.glb or .gltf)")->required()->group("Input");
  c->add_option("-m,--markers", args->markers,
                "Markers JSON: ten vertex indices (docs/formats.md); default: found automatically (maskle markers)")
      ->group("Input");
  c->add_option("--maskle", args->maskle, "Maskle (.glb/.gltf); default: the bundled maskles/default.glb")
      ->group("Input");
  CLI::Option* mesh =
      c->add_option("--mesh", args->mesh, "Name of the face mesh; default: the largest triangle mesh")->group("Input");
  c->add_option("--node", args->node, "Name of the face's node (instead of --mesh)")->excludes(mesh)->group("Input");
  c->add_option("--parent-joint", args->parent_joint,
                "Face with a skin: the joint the facial joints go under; default: the joint that dominates the face")
      ->group("Input");
  c->add_option("--existing-joints", args->existing_joints,
                "Face whose skin has joints named like the Maskle's (rigged before): replace (default: their "
                "weights return to their parent joint) or error (exit 2)")
      ->check(CLI::IsMember({"replace", "error"}))
      ->group("Input");
  c->add_option("--bind", args->bind,
                "MESH=JOINT: bind a separate mesh (eyeball, teeth) rigidly to a joint; repeatable")
      ->group("Input");
  c->add_flag("--force", args->force,
              "Rig even when the markers do not describe a face (exit 3 otherwise; docs/algorithms/placement.md)")
      ->group("Input");
  c->add_option("-o,--output", args->output, "Rigged face (.glb, or .gltf with a .bin beside it)")
      ->required()
      ->group("Output");
  c->add_option("--report", args->report, "Write the settings, placement and per-stage counts and times as JSON")
      ->group("Output");
  c->add_option("--preview", args->preview,
                "Write DIR/preview.png: a contact sheet of the rig with the fitted Maskle (docs/preview.md)")
      ->group("Output");
  c->add_flag("-v,--verbose", args->verbose, "Print the resolved settings and one line per stage")->group("Output");
  c->add_flag("-q,--quiet", args->quiet, "No progress line")->group("Output");
  c->add_option("--method", args->method,
                "maskle (default: registration + robust transfer) or paper (the paper exactly)")
      ->check(CLI::IsMember({"maskle", "paper"}))
      ->group("Algorithm");
  c->add_option("--transfer", args->transfer, "rays (Maskle weight transfer) or envelope (the baseline)")
      ->check(CLI::IsMember({"rays", "envelope"}))
      ->group("Algorithm");
  c->add_option("--smooth", args->smooth,
                "Weight smoothing iterations (default: " + number_text(d.smooth.iterations) +
                    ", or the Maskle's own setting if it carries one, iterations or a radius; paper: " +
                    number_text(paper.smooth.iterations) + "); replaces a carried radius")
      ->check(CLI::Range(0, 1000))
      ->group("Algorithm");
  c->add_option("--max-iterations", args->max_iterations,
                "Bound of the shrinking iterations" + dflt(d.shrink.max_iterations))
      ->check(CLI::Range(0, 1000000))
      ->group("Algorithm");
  c->add_option("--reg-iterations", args->reg_iterations, "Registration rounds" + dflt(d.registration.iterations))
      ->check(CLI::Range(0, 1000))
      ->group("Algorithm");
  c->add_option("--reg-stiffness", args->reg_stiffness,
                "Registration stiffness of the first round" + dflt(d.registration.stiffness))
      ->check(CLI::Range(0.0, 1e9))
      ->group("Algorithm");
  c->add_option("--reg-decay", args->reg_decay,
                "Registration stiffness factor per round" + dflt(d.registration.stiffness_decay))
      ->check(CLI::Range(0.0, 1.0))
      ->group("Algorithm");
  c->add_option("--reg-normal", args->reg_normal,
                "Registration: minimum normal agreement of a match" + dflt(d.registration.min_normal_dot))
      ->check(CLI::Range(-1.0, 1.0))
      ->group("Algorithm");
  c->add_option("--reg-feature", args->reg_feature,
                "Registration: weight of normals in matching, face-size units (default " +
                    number_text(d.registration.normal_weight) + "; 0 = closest point)")
      ->check(CLI::Range(0.0, 100.0))
      ->group("Algorithm");
  c->add_option(
       "--reg-feature-rounds", args->reg_feature_rounds,
       "Registration: rounds using feature-aware matching before closest point" + dflt(d.registration.feature_rounds))
      ->check(CLI::Range(0, 1000))
      ->group("Algorithm");
  c->add_option("--reg-one-to-one", args->reg_one_to_one,
                std::string("Registration: one mask vertex per face vertex in feature-aware matching (default ") +
                    (d.registration.one_to_one ? "on" : "off") + ", or the Maskle's own setting if it carries one)")
      ->check(CLI::IsMember({"on", "off"}))
      ->group("Algorithm");
  c->add_option("-j,--threads", args->threads, "Worker threads (default: all cores); results do not depend on it")
      ->check(CLI::Range(0, 4096))
      ->group("Performance");
  return {c, [args]() { return run_fit(*args); }};
}

}  // namespace maskle::cli
