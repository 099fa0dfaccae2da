// markers_bench: the automatic marker search (find_markers.h) against the given markers.
//
//   maskle_markers_bench [--cases DIR] [--maskles DIR] [--extra DIR]... [--no-fit] [--no-variants]
//                        [--only NAME]... [--own-template] [--template FILE] [--choose] [--coincidence]
//
// The search uses the default Maskle as template on every face; --own-template searches the
// Bento heads (names starting with "bento") with maskles/bento_ruth2.glb, as `maskle fit --maskle
// maskles/bento_ruth2.glb` without -m does; --template FILE searches every face with FILE;
// --choose chooses the template among the default and maskles/bento_ruth2.glb by mesh
// coincidence (find_markers_among), as `maskle markers` without --maskle does; --coincidence
// prints a line per row with the search's coincidence counts.
//
// For every case DIR/<name>/ (face.glb + markers.json, and gold.glb for the fit columns) and for
// each of its variants (rot: vertices rotated by 15/-10/12 degrees about x/y/z; cm: scaled x100
// and translated; both applied to the mesh and, for the fit, to the gold mesh alike), it prints
// one Markdown row: the worst and median marker error in mm (of the face as given, i.e. /100 for
// cm) and in % of the outer-eye distance, the search time, the fit's mean facial error with the
// given and with the found markers (fit_face + compare_skins, the 4-influence rig as written) and
// their difference. --extra DIR: a face without gold (marker columns only), e.g. a dense face from
// maskle_make_dense_face. Refusals are printed as rows with the message.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/find_markers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"

using namespace maskle;
namespace fs = std::filesystem;

namespace {

struct Variant {
  std::string name;
  glm::mat3 linear{1.0f};
  glm::vec3 shift{0.0f};
  float unit = 1.0f;  // world units per metre of the original
};

glm::mat3 rot(int axis, float deg) {
  glm::vec3 a(0.0f);
  a[axis] = 1.0f;
  return glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(deg), a));
}

void apply(const Variant& v, TriMesh& m) {
  for (glm::vec3& p : m.positions) p = v.linear * p + v.shift;
  const glm::mat3 r = v.linear / v.unit;
  for (glm::vec3& n : m.normals) n = glm::normalize(r * n);
}

double fit_score(const FaceScene& face, const MarkerIndices& mk, const Maskle& maskle, const SkinnedMesh& gold,
                 const std::string& gold_file) {
  const FitOptions o = with_maskle_settings(fit_options_for(Method::maskle), maskle);
  FitResult r = fit_face(face.mesh, face.path, mk, maskle, o);
  return compare_skins(gold, skinned_mesh(face.mesh, r.rig), gold_file, "result").mean_percent;
}

}  // namespace

int main(int argc, char** argv) {
  const char* bench_env = std::getenv("MASKLE_BENCH_DIR");
  std::string cases = std::string(bench_env ? bench_env : MASKLE_SOURCE_DIR "/../shared/bench") + "/cases";
  std::string maskles = MASKLE_SOURCE_DIR "/maskles";
  std::vector<std::string> extra, only;
  std::string template_file;
  bool fit = true, variants = true, dump = false, own_template = false, show_coincidence = false, choose = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--cases" && i + 1 < argc)
      cases = argv[++i];
    else if (a == "--maskles" && i + 1 < argc)
      maskles = argv[++i];
    else if (a == "--extra" && i + 1 < argc)
      extra.push_back(argv[++i]);
    else if (a == "--only" && i + 1 < argc)
      only.push_back(argv[++i]);
    else if (a == "--no-fit")
      fit = false;
    else if (a == "--no-variants")
      variants = false;
    else if (a == "--dump")
      dump = true;
    else if (a == "--own-template")
      own_template = true;
    else if (a == "--template" && i + 1 < argc)
      template_file = argv[++i];
    else if (a == "--coincidence")
      show_coincidence = true;
    else if (a == "--choose")
      choose = true;
    else {
      std::fprintf(stderr,
                   "usage: %s [--cases DIR] [--maskles DIR] [--extra DIR]... [--only NAME]... [--no-fit] "
                   "[--no-variants] [--dump] [--own-template] [--template FILE] [--choose] [--coincidence]\n",
                   argv[0]);
      return 1;
    }
  }
  const Maskle templ = load_maskle(template_file.empty() ? maskles + "/default.glb" : template_file);
  // --own-template: Bento heads searched with the Bento Maskle, as `maskle fit --maskle` does.
  const Maskle bento_templ = own_template ? load_maskle(maskles + "/bento_ruth2.glb") : Maskle{};
  // --choose: the template chosen among the bundled Maskles as `maskle markers` without --maskle does.
  const std::vector<MarkerTemplate> bundled_others = {
      {maskles + "/bento_ruth2.glb", [maskles]() { return load_maskle(maskles + "/bento_ruth2.glb"); }}};
  std::vector<std::string> dirs;
  if (!cases.empty() && fs::exists(cases))
    for (const auto& e : fs::directory_iterator(cases))
      if (fs::exists(e.path() / "face.glb")) dirs.push_back(e.path().string());
  std::sort(dirs.begin(), dirs.end());
  for (const std::string& e : extra) dirs.push_back(e);

  std::vector<Variant> vs = {{"", glm::mat3(1.0f), glm::vec3(0.0f), 1.0f}};
  if (variants) {
    vs.push_back({"rot", rot(2, 12.0f) * rot(1, -10.0f) * rot(0, 15.0f), glm::vec3(0.0f), 1.0f});
    vs.push_back({"cm", glm::mat3(100.0f), glm::vec3(30.0f, -120.0f, 55.0f), 100.0f});
    vs.push_back({"rot20cm", 100.0f * (rot(0, -20.0f) * rot(1, 18.0f)), glm::vec3(-7.0f, 150.0f, 0.0f), 100.0f});
  }

  std::printf(
      "| face | vertices | max err mm | median err mm | max err %% eye | median err %% eye | worst marker | min conf | "
      "residual | unmatched | search s | fit given %% | fit found %% | diff pp |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<double> all_pct;
  for (const std::string& dir : dirs) {
    const std::string name = fs::path(dir).filename().string();
    if (!only.empty() && std::find(only.begin(), only.end(), name) == only.end()) continue;
    const FaceScene base = load_face(dir + "/face.glb");
    const MarkerIndices given = load_markers(dir + "/markers.json", uint32_t(base.mesh.positions.size()));
    const bool bento = name.rfind("bento", 0) == 0;
    const bool has_gold = fs::exists(dir + "/gold.glb");
    Maskle fit_maskle;
    if (fit && has_gold) fit_maskle = load_maskle(maskles + (bento ? "/bento_ruth2.glb" : "/default.glb"));
    const bool dense = base.mesh.positions.size() > 100000;
    for (const Variant& v : vs) {
      if (dense && !v.name.empty()) continue;
      FaceScene face = base;
      apply(v, face.mesh);
      const std::string label = v.name.empty() ? name : name + "/" + v.name;
      MarkerSearch ms;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        if (choose)
          ms = find_markers_among(face.mesh, templ, bundled_others, face.path);
        else
          ms = find_markers(face.mesh, own_template && bento ? bento_templ : templ, face.path);
      } catch (const Error& e) {
        std::printf("| %s | %zu | refused: %s |\n", label.c_str(), face.mesh.positions.size(), e.what());
        std::fflush(stdout);
        continue;
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const float eye =
          glm::length(face.mesh.positions[given[eye_left_outer]] - face.mesh.positions[given[eye_right_outer]]);
      std::vector<double> err(marker_count);
      int worst = 0;
      float minc = 1.0f;
      for (int k = 0; k < marker_count; ++k) {
        err[k] = glm::length(face.mesh.positions[given[k]] - face.mesh.positions[ms.markers[k]]);
        if (err[k] > err[worst]) worst = k;
        minc = std::min(minc, ms.confidence[k]);
        all_pct.push_back(100.0 * err[k] / eye);
      }
      if (dump) {
        // Per marker: given and found position in the given markers' face frame (mm of the face as given).
        MarkerPoints gp;
        for (int k = 0; k < marker_count; ++k) gp[k] = face.mesh.positions[given[k]];
        const FaceFrame ff = face_frame(gp);
        for (int k = 0; k < marker_count; ++k) {
          const glm::vec3 a = gp[k] - ff.origin, b = ms.points[k] - ff.origin;
          const float s = 1000.0f / v.unit;
          std::printf("  %-18s given %7.2f %7.2f %7.2f  found %7.2f %7.2f %7.2f  conf %.2f\n", marker_names()[k],
                      s * glm::dot(a, ff.x), s * glm::dot(a, ff.y), s * glm::dot(a, ff.z), s * glm::dot(b, ff.x),
                      s * glm::dot(b, ff.y), s * glm::dot(b, ff.z), ms.confidence[k]);
        }
      }
      std::vector<double> sorted = err;
      std::sort(sorted.begin(), sorted.end());
      const double med = 0.5 * (sorted[4] + sorted[5]);
      std::string fitcols = " | | |";
      if (fit && has_gold) {
        SkinnedMesh gold = load_skinned(dir + "/gold.glb", uint32_t(face.mesh.positions.size()));
        use_gold_weights_f32(gold, gold_weights_for(dir + "/gold.glb"));
        apply(v, gold.mesh);
        try {
          const double g = fit_score(face, given, fit_maskle, gold, dir + "/gold.glb");
          const double f = fit_score(face, ms.markers, fit_maskle, gold, dir + "/gold.glb");
          char buf[128];
          std::snprintf(buf, sizeof buf, " %.3f | %.3f | %+.3f |", g, f, f - g);
          fitcols = buf;
        } catch (const Error& e) {
          fitcols = std::string(" fit failed: ") + e.what() + " | | |";
        }
      }
      std::printf("| %s | %zu | %.2f | %.2f | %.2f | %.2f | %s | %.2f | %.3f | %.3f | %.3f |%s\n", label.c_str(),
                  face.mesh.positions.size(), 1000.0 * sorted.back() / v.unit, 1000.0 * med / v.unit,
                  100.0 * sorted.back() / eye, 100.0 * med / eye, marker_names()[worst], minc, ms.residual,
                  ms.unmatched, secs, fitcols.c_str());
      if (show_coincidence) {
        std::printf("  coincidence %s:", label.c_str());
        for (const auto& [n, val] : ms.counts)
          if (n.rfind("coincidence", 0) == 0 || n.rfind("edge_ratio", 0) == 0 || n == "face_edge" ||
              n.rfind("template", 0) == 0)
            std::printf(" %s=%.3f", n.c_str(), val);
        std::printf("\n");
      }
      std::fflush(stdout);
    }
  }
  std::sort(all_pct.begin(), all_pct.end());
  if (!all_pct.empty())
    std::printf("\nmedian over all markers of all faces: %.2f %% of the outer-eye distance (%zu markers)\n",
                all_pct[all_pct.size() / 2], all_pct.size());
  return 0;
}
