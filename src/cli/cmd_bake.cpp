// maskle bake: a Maskle from an already rigged hero face.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cli.h"
#include "maskle/bake.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"

namespace maskle::cli {

namespace {

struct BakeArgs {
  std::vector<std::string> golds, markers;  // paired by order
  std::string maskle, output, name = BakeOptions{}.name, method = "maskle";
  int margin = BakeOptions{}.margin_rings;
  int fit_smooth = -1;         // -1: the Maskle carries no smoothing setting
  std::string fit_one_to_one;  // "on" / "off"; empty: the Maskle carries none
  double fit_smooth_radius = 0.0;  // 0: none
  bool verbose = false;
};

// A gold's mesh as the fit reads it (world space, normals); the skin must be on its largest mesh.
TriMesh fit_mesh(const SkinnedMesh& gold, const std::string& file, const char* why) {
  FaceScene scene = load_face(file);
  if (scene.mesh.positions.size() != gold.mesh.positions.size())
    throw input_error(file, "meshes", std::string("the skinned mesh is not the largest triangle mesh; cannot ") + why);
  return std::move(scene.mesh);
}

int run_bake(const BakeArgs& a) {
  if (a.golds.size() != a.markers.size())
    throw Error(ExitCode::usage, "", a.golds.size() < a.markers.size() ? "--gold" : "--markers",
                "--gold and -m/--markers come in pairs: " + std::to_string(a.golds.size()) + " --gold, " +
                    std::to_string(a.markers.size()) + " --markers");
  std::vector<std::string> inputs = a.golds;
  inputs.insert(inputs.end(), a.markers.begin(), a.markers.end());
  inputs.push_back(a.maskle);
  check_outputs(inputs, {{"--output", a.output, true}});
  const FitOptions fit_options = fit_options_for(a.method == "paper" ? Method::paper : Method::maskle);
  SkinnedMesh gold = load_skinned(a.golds[0]);
  MarkerIndices markers = load_markers(a.markers[0], uint32_t(gold.mesh.positions.size()));
  // The other faces are read before the first is baked: a bad input fails before any fitting.
  std::vector<BakeFace> more;
  for (size_t i = 1; i < a.golds.size(); ++i) {
    BakeFace f;
    f.file = a.golds[i];
    f.gold = load_skinned(f.file);
    f.markers = load_markers(a.markers[i], uint32_t(f.gold.mesh.positions.size()));
    f.face = fit_mesh(f.gold, f.file, "bake from several faces");
    more.push_back(std::move(f));
  }
  std::vector<std::string> read = gold.files;  // and the golds' external buffers and images
  for (const BakeFace& f : more) read.insert(read.end(), f.gold.files.begin(), f.gold.files.end());
  check_outputs(read, {{"--output", a.output, true}});
  Maskle m;
  if (a.maskle.empty()) {
    BakeOptions o;
    o.margin_rings = a.margin;
    o.name = a.name;
    m = bake_from_face(gold, markers, o, a.golds[0]);
  } else {
    const TriMesh face = fit_mesh(gold, a.golds[0], "bake onto a template");
    Maskle templ = load_maskle(a.maskle);
    m = bake_onto_template(gold, face, markers, templ, fit_options, a.golds[0]);
    if (a.name != BakeOptions{}.name) m.name = a.name;
  }
  m = bake_average(m, more, fit_options);
  // A smoothing setting given replaces the template's, iterations or radius.
  if (a.fit_smooth >= 0) {
    m.fit.smooth = a.fit_smooth;
    m.fit.smooth_radius.reset();
  }
  if (a.fit_smooth_radius > 0.0) {
    m.fit.smooth_radius = a.fit_smooth_radius;
    m.fit.smooth.reset();
  }
  if (!a.fit_one_to_one.empty()) m.fit.one_to_one = a.fit_one_to_one == "on";
  write_maskle(m, a.output);
  if (a.verbose)
    std::fprintf(stderr, "bake: %zu face%s, %u vertices, %zu faces, %u joints, %zu tongue vertices -> %s\n",
                 a.golds.size(), a.golds.size() == 1 ? "" : "s", m.vertex_count(), m.faces.size(), m.joint_count(),
                 m.tongue.size(), a.output.c_str());
  return 0;
}

}  // namespace

Command add_bake(CLI::App& root) {
  auto args = std::make_shared<BakeArgs>();
  CLI::App* c = root.add_subcommand("bake", "Bake a Maskle from a rigged hero face (its weights and joints)");
  c->add_option("--gold", args->golds,
                "Rigged face (.glb/.gltf) whose skin is the rig to carry; repeatable, paired with -m by order: the "
                "mask is the first face's, the weights and joints the mean over the faces")
      ->required()
      ->expected(1)
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c->add_option("-m,--markers", args->markers, "Markers JSON of that face; one per --gold, in the same order")
      ->required()
      ->expected(1)
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c->add_option("--maskle", args->maskle, "Template Maskle to fit and bake onto; default: cut the mask from the face");
  c->add_option("--method", args->method,
                "Fit method for the template and for fitting the other faces: maskle or paper")
      ->check(CLI::IsMember({"maskle", "paper"}));
  c->add_option("--margin", args->margin, "Rings of neighbours around the weighted region (cut mode)")
      ->check(CLI::Range(0, 20));
  c->add_option("--name", args->name, "Name of the baked Maskle");
  c->add_option("--fit-smooth", args->fit_smooth,
                "Weight smoothing iterations the Maskle asks its fits for (stored in extras.maskle.fit; "
                "a fit's --smooth overrides it)")
      ->check(CLI::Range(0, 1000));
  c->add_option("--fit-smooth-radius", args->fit_smooth_radius,
                "Weight smoothing radius (face-size units) the Maskle asks its fits for, as iterations resolved on "
                "each face's edges (stored in extras.maskle.fit; a fit's --smooth overrides it)")
      ->check(CLI::Range(1e-6, 10.0))
      ->excludes("--fit-smooth");
  c->add_option("--fit-one-to-one", args->fit_one_to_one,
                "Registration's one-mask-vertex-per-face-vertex rule the Maskle asks its fits for (stored in "
                "extras.maskle.fit; a fit's --reg-one-to-one overrides it)")
      ->check(CLI::IsMember({"on", "off"}));
  c->add_option("-o,--output", args->output, "Baked Maskle (.glb/.gltf)")->required();
  c->add_flag("-v,--verbose", args->verbose, "Print what was baked");
  return {c, [args]() { return run_bake(*args); }};
}

}  // namespace maskle::cli
