// The JSON documents the CLI writes and the Python module returns (the fit report, the marker
// search, the compare scores): built in one place so that both give the same keys in the same order.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maskle/compare.h"
#include "maskle/find_markers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"

namespace maskle::cli {

// The automatic marker search as `maskle markers` and `maskle fit` without -m run it: inside a
// "markers" stage (its counts: the search's measures and the lowest confidence). With `others`
// (the other bundled Maskles, when the user gave no Maskle) the template is chosen among `maskle`
// and them (find_markers_among). Throws Error(fit) when no face is found (find_markers.h). `file`
// names the face in errors.
MarkerSearch search_markers(const TriMesh& face, const std::string& file, const Maskle& maskle,
                            std::vector<StageReport>& stages, const Progress& progress,
                            const std::vector<MarkerTemplate>& others = {});
// The other bundled Maskles the marker search tries as template when no Maskle is given
// (find_markers_among): maskles/bento_ruth2.glb, as `locate(file)` finds it (name: its path; a
// locate that throws Error means not bundled here). The CLI and the Python module each pass their
// own way of finding bundled Maskles.
std::vector<MarkerTemplate> marker_templates(const std::function<std::string(const std::string&)>& locate);
// The template a search used: `first` (the Maskle's path) for template 0, else the other's name.
std::string search_template(const MarkerSearch& search, const std::string& first,
                            const std::vector<MarkerTemplate>& others);
// `fit` without -m when the search chose another template than the fit's Maskle (template_index > 0):
// the warning that the face shares that template's mesh or surface and it is the head's Maskle;
// "" otherwise.
std::string template_warning(const MarkerSearch& search, const std::string& template_path,
                             const std::string& maskle_path);
// The markers found (vertex, position, confidence), the search's measures and the template used
// (a path), for --report.
nlohmann::ordered_json marker_search_json(const MarkerSearch& search, const std::string& template_path);

// The counts of the load stage of a fit: the face's vertices, triangles and normals, the Maskle's
// vertices, triangles and joints.
void count_loaded(StageTimer& load, const FaceScene& face, const Maskle& maskle);

// The stages' JSON form for --report: name, seconds, counts.
nlohmann::ordered_json stages_json(const std::vector<StageReport>& stages);

// The resolved settings of a fit, in order: --report writes them as they are, -v prints them on one
// line. `method` and `transfer` as the user named them.
nlohmann::ordered_json settings_json(const std::string& method, const std::string& transfer, int threads,
                                     const FitOptions& options);

// What a fit report says about the run besides the fit itself: the input, markers, Maskle and
// output as given (strings, or null), and the marker search when the markers were found
// automatically (then "markers" is null and "marker_search" follows it).
struct FitReportHeader {
  nlohmann::ordered_json input, markers, maskle, output;
  const MarkerSearch* search = nullptr;
  std::string search_template;  // the template the search used (search_template)
};
// The --report document: maskle_version, input, markers, [marker_search], maskle, output, settings,
// placement, stages, joints, warnings, total_seconds.
nlohmann::ordered_json fit_report_json(const FitReportHeader& header, const nlohmann::ordered_json& settings,
                                       const FitResult& result, const std::vector<StageReport>& stages,
                                       const std::vector<std::string>& warnings, double total_seconds);

// `maskle compare`: the gold (with its untruncated weights when present, gold_weights_for) and the
// result loaded and scored. Throws Error(input) as load_skinned and compare_skins do.
struct CompareRun {
  CompareResult result;
  std::string gold_weights;  // the untruncated gold weights used, or ""
};
CompareRun compare_files(const std::string& gold, const std::string& result, const std::string& gold_weights = "");
// The --json document: the weight scores, the deformation error ("deformation": mean_mm, p95_mm,
// max_mm, mean_pct, p95_pct, max_pct, face_size_mm, poses: {pose: the six figures}), then the gold,
// result and gold-weights paths.
nlohmann::ordered_json compare_json(const CompareRun& run, const std::string& gold, const std::string& result);

}  // namespace maskle::cli
