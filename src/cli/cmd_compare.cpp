// maskle compare: a result's weights against a gold-standard rig (the paper's Table 1 measure) and
// its deformation error (the vertices of both rigs in the standard poses, in millimetres).
#include <cstdio>

#include "cli.h"
#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/gltf_io.h"

namespace maskle::cli {

namespace {

struct CompareArgs {
  std::string gold, result, gold_weights;
  double max_mean = -1.0;
  double max_mm = -1.0;
  bool json = false;
};

int run_compare(const CompareArgs& a) {
  const CompareRun run = compare_files(a.gold, a.result, a.gold_weights);
  const CompareResult& r = run.result;
  if (a.json) {
    std::printf("%s\n", compare_json(run, a.gold, a.result).dump(2).c_str());
  } else {
    std::printf("%-16s %8s %8s\n", "bone", "mean %", "max");
    for (const BoneScore& s : r.bones) std::printf("%-16s %8.2f %8.3f\n", s.name.c_str(), s.mean_percent, s.max_abs);
    std::printf("%-16s %8.2f\n", "rest", r.rest_percent);
    std::printf("facial mean %.2f%% | worst vertex %u (%.3f) | dominant agreement %.1f%% | scored %u of %u vertices\n",
                r.mean_percent, r.worst_vertex, r.max_abs, 100.0 * r.dominant_agreement, r.scored, r.vertices);
    std::printf("\n%-16s %8s %8s %8s %8s\n", "pose", "mean mm", "p95 mm", "max mm", "mean %");
    auto row = [](const std::string& name, const Deformation& d) {
      std::printf("%-16s %8.3f %8.3f %8.3f %8.3f\n", name.c_str(), d.mean_mm, d.p95_mm, d.max_mm, d.mean_pct);
    };
    for (const PoseDeformation& p : r.poses) row(p.pose, p.error);
    std::printf("deformation mean %.3f mm (%.3f%% of the face size %.1f mm) | p95 %.3f mm | max %.3f mm, all poses\n",
                r.deformation.mean_mm, r.deformation.mean_pct, r.face_size_mm, r.deformation.p95_mm,
                r.deformation.max_mm);
  }
  if (!r.missing_joints.empty()) {
    std::string list;
    for (const std::string& m : r.missing_joints) list += (list.empty() ? "" : ", ") + m;
    std::fprintf(stderr, "maskle: error: %s: skins: no joint named %s (scored as zero weight)\n", a.result.c_str(),
                 list.c_str());
    return int(ExitCode::input);
  }
  bool gated = false;
  if (a.max_mean >= 0.0 && r.mean_percent > a.max_mean) {
    std::fprintf(stderr, "maskle: gate: %s: facial mean %.2f%% exceeds --max-mean %.2f%%\n", a.result.c_str(),
                 r.mean_percent, a.max_mean);
    gated = true;
  }
  if (a.max_mm >= 0.0 && r.deformation.mean_mm > a.max_mm) {
    std::fprintf(stderr, "maskle: gate: %s: deformation mean %.3f mm exceeds --max-mm %.3f mm\n", a.result.c_str(),
                 r.deformation.mean_mm, a.max_mm);
    gated = true;
  }
  if (gated) return int(ExitCode::gate);
  return 0;
}

}  // namespace

Command add_compare(CLI::App& root) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* c = root.add_subcommand(
      "compare",
      "Score a rigged face against a gold-standard rig (mean weight error per bone, deformation error in mm)");
  c->add_option("--gold", args->gold, "Gold-standard rigged face (.glb/.gltf)")->required();
  c->add_option("--result", args->result, "Rigged result to score (same vertices, same order)")->required();
  c->add_option("--gold-weights", args->gold_weights,
                "Untruncated gold weights (#V x 8 float32); default: gold_weights.f32 beside the gold file if present");
  c->add_option("--max-mean", args->max_mean, "Fail with exit code 5 when the facial mean exceeds PCT")
      ->check(CLI::Range(0.0, 100.0));
  c->add_option("--max-mm", args->max_mm,
                "Fail with exit code 5 when the deformation mean (all four poses) exceeds MM millimetres")
      ->check(CLI::NonNegativeNumber);
  c->add_flag("--json", args->json, "Print the scores as JSON");
  return {c, [args]() { return run_compare(*args); }};
}

}  // namespace maskle::cli
