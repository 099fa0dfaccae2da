// maskle preview: a contact sheet of a rigged face (shaded, heatmaps, expressions; with --gold the
// comparison and the weight profile), rendered on the CPU and written as PNG.
#include <cstdio>

#include "cli.h"
#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/preview.h"

namespace maskle::cli {

namespace {

struct PreviewArgs {
  std::string input, output, gold, gold_weights, profile_bone = PreviewOptions{}.profile_bone;
  int tile = PreviewOptions{}.tile;
  int columns = PreviewOptions{}.columns;
  int threads = 0;
  bool verbose = false;
  bool quiet = false;
};

int run_preview(const PreviewArgs& a) {
  auto threads = limit_threads(a.threads);
  check_outputs({a.input, a.gold, a.gold_weights}, {{"--output", a.output}});
  Progress progress = terminal_progress(!a.quiet && !a.verbose);
  std::vector<StageReport> stages;
  SkinnedMesh gold, result;
  std::string f32 = a.gold_weights;
  {
    StageTimer st(stages, progress, "load");
    if (!a.gold.empty()) {
      gold = load_skinned(a.gold);
      // As compare does: the benchmark keeps the untruncated gold weights beside gold.glb.
      f32 = gold_weights_for(a.gold, a.gold_weights);
      if (!f32.empty()) use_gold_weights_f32(gold, f32);
    } else if (!a.gold_weights.empty()) {
      throw Error(ExitCode::usage, a.gold_weights, "--gold-weights", "needs --gold");
    }
    result = load_skinned(a.input, a.gold.empty() ? 0u : uint32_t(gold.mesh.positions.size()));
    std::vector<std::string> read = result.files;  // and the inputs' external buffers and images
    read.insert(read.end(), gold.files.begin(), gold.files.end());
    check_outputs(read, {{"--output", a.output}});
    st.count("vertices", double(result.mesh.positions.size()));
    st.count("triangles", double(result.mesh.triangles.size()));
  }

  PreviewOptions o;
  o.tile = a.tile;
  o.columns = a.columns;
  o.profile_bone = a.profile_bone;
  o.result_file = a.input;
  o.gold_file = a.gold;
  if (a.verbose)
    std::fprintf(stderr, "maskle preview: input %s (%zu vertices, %zu joints)%s%s%s%s, tile %d, columns %d%s%s\n",
                 a.input.c_str(), result.mesh.positions.size(), result.joint_names.size(),
                 a.gold.empty() ? "" : ", gold ", a.gold.c_str(), f32.empty() ? "" : ", gold weights ", f32.c_str(),
                 o.tile, o.columns, a.gold.empty() ? "" : ", profile ", a.gold.empty() ? "" : o.profile_bone.c_str());
  Image sheet;
  {
    StageTimer st(stages, progress, "render");
    sheet = render_preview_image(result, a.gold.empty() ? nullptr : &gold, nullptr, o);
    st.count("width", sheet.width);
    st.count("height", sheet.height);
  }
  {
    StageTimer st(stages, progress, "write");
    const std::string png = encode_png(sheet);
    write_file_atomic(a.output, png);
    st.count("bytes", double(png.size()));
  }
  if (a.verbose) print_stages(stages);
  return 0;
}

}  // namespace

Command add_preview(CLI::App& root) {
  auto args = std::make_shared<PreviewArgs>();
  CLI::App* c = root.add_subcommand(
      "preview",
      "Render a contact sheet of a rigged face: shaded, weight heatmaps, expressions; with --gold the comparison");
  c->add_option("-i,--input", args->input, "Rigged face (.glb/.gltf), e.g. the output of maskle fit")
      ->required()
      ->group("Input");
  c->add_option("--gold", args->gold,
                "Gold-standard rig of the same face: side-by-side heatmaps, error map, weight profile")
      ->group("Input");
  c->add_option("--gold-weights", args->gold_weights,
                "Untruncated gold weights (#V x 8 float32); default: gold_weights.f32 beside the gold file if present")
      ->group("Input");
  c->add_option("-o,--output", args->output, "The contact sheet (PNG)")->required()->group("Output");
  c->add_flag("-v,--verbose", args->verbose, "Print the inputs, the settings and one line per stage")->group("Output");
  c->add_flag("-q,--quiet", args->quiet, "No progress line")->group("Output");
  c->add_option("--tile", args->tile,
                "Size of one view in pixels, its label included (default " + std::to_string(args->tile) + ")")
      ->check(CLI::Range(64, 1024))
      ->group("Sheet");
  c->add_option("--columns", args->columns, "Views per row (default " + std::to_string(args->columns) + ")")
      ->check(CLI::Range(2, 8))
      ->group("Sheet");
  c->add_option("--profile-bone", args->profile_bone,
                "Bone of the weight profile with --gold (default " + args->profile_bone + ")")
      ->check(CLI::IsMember(facial_bone_names()))
      ->group("Sheet");
  c->add_option("-j,--threads", args->threads, "Worker threads (default: all cores); the image does not depend on it")
      ->check(CLI::Range(0, 4096))
      ->group("Performance");
  return {c, [args]() { return run_preview(*args); }};
}

}  // namespace maskle::cli
