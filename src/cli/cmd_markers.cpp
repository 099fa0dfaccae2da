// maskle markers: the ten markers found on a face without a person (find_markers), written in the
// markers format so that a person can check or edit them; and the pieces `fit` without -m shares.
#include <cstdio>

#include "cli.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/preview.h"

namespace maskle::cli {

void print_marker_search(const MarkerSearch& s) {
  std::string line = "markers found:";
  for (int k = 0; k < marker_count; ++k) {
    char buf[96];
    std::snprintf(buf, sizeof buf, " %s=%u (%.2f)", marker_names()[size_t(k)], s.markers[size_t(k)],
                  double(s.confidence[size_t(k)]));
    line += buf;
  }
  std::fprintf(stderr, "%s\n", line.c_str());
}

std::vector<MarkerTemplate> bundled_marker_templates() {
  return marker_templates([](const std::string& file) { return default_maskle_path(file); });
}

namespace {

struct MarkersArgs {
  std::string input, output, maskle, mesh, node, report, preview;
  int threads = 0;
  bool verbose = false, quiet = false;
};

int run_markers(const MarkersArgs& a) {
  auto threads = limit_threads(a.threads);
  const std::string maskle_path = a.maskle.empty() ? default_maskle_path() : a.maskle;
  const std::vector<OutputPath> outputs = {{"--output", a.output}, {"--report", a.report}, {"--preview", a.preview}};
  check_outputs({a.input, maskle_path}, outputs);
  std::vector<StageReport> stages;
  const Progress progress = terminal_progress(!a.quiet && !a.verbose);
  const auto t0 = std::chrono::steady_clock::now();
  FaceScene face;
  Maskle maskle;
  {
    StageTimer st(stages, progress, "load");
    face = load_face(a.input, FaceLoadOptions{a.mesh, a.node});
    check_outputs(face.files, outputs);  // and the face's external buffers and images
    maskle = load_maskle(maskle_path);
    count_loaded(st, face, maskle);
  }
  // No --maskle: the template is chosen among the bundled Maskles (find_markers_among).
  const std::vector<MarkerTemplate> others =
      a.maskle.empty() ? bundled_marker_templates() : std::vector<MarkerTemplate>{};
  const MarkerSearch s = search_markers(face.mesh, face.path, maskle, stages, progress, others);
  const std::string used = search_template(s, maskle_path, others);
  // Warnings are printed once the markers are written: a run that fails prints its one error line.
  std::vector<std::string> warnings = face.warnings;
  warnings.insert(warnings.end(), s.warnings.begin(), s.warnings.end());
  {
    StageTimer st(stages, progress, "write");
    write_file_atomic(a.output, markers_to_json(s.markers));
    if (!a.preview.empty()) {
      PreviewOptions po;
      po.result_file = a.input;
      write_marker_preview(face.mesh, s.points, &s.confidence, po, a.preview);
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (a.verbose) {
    std::fprintf(stderr, "maskle markers: input %s (mesh '%s', node %d), template %s (mesh coincidence %.3f%s)\n",
                 a.input.c_str(), face.mesh_name.c_str(), face.node, used.c_str(), double(s.coincidence),
                 s.template_index == 0 ? ""
                 : s.shares == 2       ? "; chosen: the face shares its mesh"
                                       : "; chosen: the face shares its surface");
    print_marker_search(s);
    print_stages(stages);
    std::fprintf(stderr, "total: %.3f s\n", total);
  }
  if (!a.report.empty()) {
    nlohmann::ordered_json doc;
    doc["maskle_version"] = MASKLE_VERSION;
    doc["input"] = a.input;
    doc["maskle"] = maskle_path;
    doc["output"] = a.output;
    doc["marker_search"] = marker_search_json(s, used);
    doc["stages"] = stages_json(stages);
    doc["total_seconds"] = total;
    write_json(a.report, doc);
  }
  for (const std::string& w : warnings) std::fprintf(stderr, "maskle: warning: %s\n", w.c_str());
  return 0;
}

}  // namespace

Command add_markers(CLI::App& root) {
  auto args = std::make_shared<MarkersArgs>();
  const MarkerSearchOptions d;
  CLI::App* c = root.add_subcommand(
      "markers", "Find the ten markers on a face automatically and write them as markers JSON (docs/formats.md)");
  c->add_option("-i,--input", args->input, "Face (.glb or .gltf)")->required()->group("Input");
  c->add_option("--maskle", args->maskle,
                "Maskle whose mask and landmarks are the template; default: the bundled maskles/default.glb, or "
                "another bundled Maskle whose mesh the face shares (maskles/bento_ruth2.glb)")
      ->group("Input");
  CLI::Option* mesh =
      c->add_option("--mesh", args->mesh, "Name of the face mesh; default: the largest triangle mesh")->group("Input");
  c->add_option("--node", args->node, "Name of the face's node (instead of --mesh)")->excludes(mesh)->group("Input");
  c->add_option("-o,--output", args->output, "Markers JSON to write")->required()->group("Output");
  c->add_option("--preview", args->preview,
                "Write this PNG: the face front and three-quarter with the markers labelled")
      ->group("Output");
  c->add_option("--report", args->report,
                "Write the markers with their confidence, the search's measures and times as JSON (a face is "
                "refused, exit 3, when a marker's confidence is below " +
                    number_text(d.min_confidence) + ")")
      ->group("Output");
  c->add_flag("-v,--verbose", args->verbose, "Print the markers found and one line per stage")->group("Output");
  c->add_flag("-q,--quiet", args->quiet, "No progress line")->group("Output");
  c->add_option("-j,--threads", args->threads, "Worker threads (default: all cores); results do not depend on it")
      ->check(CLI::Range(0, 4096))
      ->group("Performance");
  return {c, [args]() { return run_markers(*args); }};
}

}  // namespace maskle::cli
