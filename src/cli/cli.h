// Shared pieces of the maskle subcommands: the default Maskle's location, progress, reports.
#pragma once
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "maskle/find_markers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "report.h"

namespace maskle::cli {

// Registers each subcommand; `run` is called after parsing when that subcommand was chosen.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};
Command add_fit(CLI::App& root);
Command add_compare(CLI::App& root);
Command add_bake(CLI::App& root);
Command add_batch(CLI::App& root);
Command add_preview(CLI::App& root);
Command add_markers(CLI::App& root);

// One line on stderr for -v: "markers found: name=vertex (confidence) ...".
void print_marker_search(const MarkerSearch& search);

// The bundled default Maskle: $MASKLE_MASKLES/default.glb, then maskles/ next to the executable,
// then ../share/maskle/maskles/ (installed), then the source tree. Throws Error(input) if none.
std::string default_maskle_path(const std::string& file = "default.glb");

// The other bundled Maskles that `markers` and `fit` without -m try as the marker template when the
// user gave no --maskle and the face shares neither the default Maskle's mesh nor its surface
// (report.h marker_templates, found by default_maskle_path).
std::vector<MarkerTemplate> bundled_marker_templates();

// A progress line on stderr when it is a terminal (overwritten in place); nothing otherwise.
Progress terminal_progress(bool enabled);

// Stage report lines for -v ("stage: k=v, k=v (0.123 s)"); their JSON form is in report.h.
void print_stages(const std::vector<StageReport>& stages);

// A number as printf's %g writes it: help texts state the options' defaults with it.
std::string number_text(double value);

// An output of a command: its option, its path (empty: not given), and whether a glTF is written
// there (a .glb, or a .gltf with its .bin beside it).
struct OutputPath {
  std::string option, path;
  bool gltf = false;
};
// Refuses, before any work, with Error(usage) (exit 1): a glTF output that does not end in .glb or
// .gltf, an output that is one of `inputs` (a .gltf's .bin included), two outputs that are the
// same file; and with Error(output) (exit 4) an output whose directory does not exist.
// `made_dirs`: directories the command creates before it writes into them (fit --preview DIR).
void check_outputs(const std::vector<std::string>& inputs, const std::vector<OutputPath>& outputs,
                   const std::vector<std::string>& made_dirs = {});

// Writes JSON to a file atomically (Error(output) on failure).
void write_json(const std::string& path, const nlohmann::ordered_json& doc);

extern std::string program_path;  // argv[0], to find the default Maskle next to the binary

}  // namespace maskle::cli
