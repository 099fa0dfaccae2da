// maskle bake: a Maskle from an already rigged hero face.
#include <cstdio>

#include "cli.h"
#include "maskle/bake.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"

namespace maskle::cli {

namespace {

struct BakeArgs {
  std::string gold, markers, maskle, output, name = BakeOptions{}.name, method = "maskle";
  int margin = BakeOptions{}.margin_rings;
  bool verbose = false;
};

int run_bake(const BakeArgs& a) {
  if (same_file(a.gold, a.output)) throw Error(ExitCode::usage, a.output, "--output", "the output path is the input");
  SkinnedMesh gold = load_skinned(a.gold);
  MarkerIndices markers = load_markers(a.markers, uint32_t(gold.mesh.positions.size()));
  Maskle m;
  if (a.maskle.empty()) {
    BakeOptions o;
    o.margin_rings = a.margin;
    o.name = a.name;
    m = bake_from_face(gold, markers, o, a.gold);
  } else {
    FaceScene scene = load_face(a.gold);
    if (scene.mesh.positions.size() != gold.mesh.positions.size())
      throw input_error(a.gold, "meshes",
                        "the skinned mesh is not the largest triangle mesh; cannot bake onto a template");
    Maskle templ = load_maskle(a.maskle);
    m = bake_onto_template(gold, scene.mesh, markers, templ,
                           fit_options_for(a.method == "paper" ? Method::paper : Method::maskle), a.gold);
    if (a.name != BakeOptions{}.name) m.name = a.name;
  }
  write_maskle(m, a.output);
  if (a.verbose)
    std::fprintf(stderr, "bake: %u vertices, %zu faces, %u joints, %zu tongue vertices -> %s\n", m.vertex_count(),
                 m.faces.size(), m.joint_count(), m.tongue.size(), a.output.c_str());
  return 0;
}

}  // namespace

Command add_bake(CLI::App& root) {
  auto args = std::make_shared<BakeArgs>();
  CLI::App* c = root.add_subcommand("bake", "Bake a Maskle from a rigged hero face (its weights and joints)");
  c->add_option("--gold", args->gold, "Rigged face (.glb/.gltf) whose skin is the rig to carry")->required();
  c->add_option("-m,--markers", args->markers, "Markers JSON of that face")->required();
  c->add_option("--maskle", args->maskle, "Template Maskle to fit and bake onto; default: cut the mask from the face");
  c->add_option("--method", args->method, "Fit method for the template: maskle or paper")
      ->check(CLI::IsMember({"maskle", "paper"}));
  c->add_option("--margin", args->margin, "Rings of neighbours around the weighted region (cut mode)")
      ->check(CLI::Range(0, 20));
  c->add_option("--name", args->name, "Name of the baked Maskle");
  c->add_option("-o,--output", args->output, "Baked Maskle (.glb/.gltf)")->required();
  c->add_flag("-v,--verbose", args->verbose, "Print what was baked");
  return {c, [args]() { return run_bake(*args); }};
}

}  // namespace maskle::cli
