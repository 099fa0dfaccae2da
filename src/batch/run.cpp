// Batch mode, the runner: the shard's characters in parallel jobs, each Maskle file loaded once and
// shared read-only, --skip-existing, a failure recorded in its character's item (never thrown) and
// the optional score against a gold rig like `maskle compare`.
#include "maskle/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/find_markers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"

#include "../cli/report.h"  // template_warning: the same words as fit's

namespace maskle {

namespace {

namespace fs = std::filesystem;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// A Maskle loaded once for the whole batch, or the reason it could not be.
struct CachedMaskle {
  std::unique_ptr<Maskle> maskle;
  std::string error;
  int code = 0;
};

// Reasons are one line in the table and the summary: newlines and tabs become spaces.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  return s;
}

void fail(BatchItem& item, int code, const std::string& reason) {
  item.status = BatchStatus::failed;
  item.exit_code = code;
  item.reason = one_line(reason);
}

// A .gltf output has its buffer in a .bin beside it (gltf_io.cpp names it after the .gltf).
std::string bin_beside(const std::string& output) {
  const std::string ext = ".gltf";
  if (output.size() <= ext.size() || output.compare(output.size() - ext.size(), ext.size(), ext) != 0) return "";
  return output.substr(0, output.size() - ext.size()) + ".bin";
}

// Scores the written output against the gold rig like `maskle compare`; sets the gate.
void score(BatchItem& item, double max_mean, double max_mm) {
  auto t = std::chrono::steady_clock::now();
  SkinnedMesh gold = load_skinned(item.entry.gold);
  // Like `maskle compare`: the untruncated gold weights beside the gold rig, when present.
  const std::string f32 = gold_weights_for(item.entry.gold);
  if (!f32.empty()) use_gold_weights_f32(gold, f32);
  SkinnedMesh result = load_skinned(item.entry.output, uint32_t(gold.mesh.positions.size()));
  CompareResult r = compare_skins(gold, result, item.entry.gold, item.entry.output);
  item.stages.emplace_back("compare", seconds_since(t));
  if (!r.missing_joints.empty()) {
    std::string list;
    for (const std::string& m : r.missing_joints) list += (list.empty() ? "" : ", ") + m;
    throw input_error(item.entry.output, "skins", "no joint named " + list);
  }
  item.has_score = true;
  if (item.vertices == 0) item.vertices = r.vertices;
  item.score = {r.mean_percent, r.rest_percent, r.max_abs, r.dominant_agreement, r.scored, r.deformation};
  apply_gate(item, {max_mean, max_mm});
}

// templates: the other marker templates the search may choose (an entry on the default Maskle), or null.
void run_one(BatchItem& item, const Maskle* maskle, const FitOptions& fit_options, double max_mean, double max_mm,
             const std::vector<MarkerTemplate>* templates = nullptr) {
  auto t0 = std::chrono::steady_clock::now();
  const BatchEntry& e = item.entry;
  try {
    if (item.status != BatchStatus::skipped) {
      // Before any work: the output's format, and the files it writes (a .gltf's .bin too) against
      // the inputs, the face's own buffers included.
      refuse_output_over_inputs(e.output, true, {e.face, e.markers, e.maskle, e.gold}, "output");
      FaceScene face = load_face(e.face);
      refuse_output_over_inputs(e.output, true, face.files, "output");
      replace_existing_joints(face, maskle->joint_names);
      item.vertices = unsigned(face.mesh.positions.size());
      item.warnings = face.warnings;
      MarkerIndices markers;
      if (!e.markers.empty()) {
        markers = load_markers(e.markers, uint32_t(face.mesh.positions.size()));
        item.stages.emplace_back("load", seconds_since(t0));
      } else {
        item.stages.emplace_back("load", seconds_since(t0));
        const auto ts = std::chrono::steady_clock::now();
        const MarkerSearch found = templates ? find_markers_among(face.mesh, *maskle, *templates, face.path)
                                             : find_markers(face.mesh, *maskle, face.path);
        markers = found.markers;
        item.warnings.insert(item.warnings.end(), found.warnings.begin(), found.warnings.end());
        if (templates && found.template_index > 0)
          item.warnings.push_back(cli::template_warning(
              found, cli::search_template(found, e.maskle, *templates), e.maskle));
        item.markers_found = true;
        item.found_markers = markers;
        item.stages.emplace_back("markers", seconds_since(ts));
      }
      FitResult r = fit_face(face.mesh, face.path, markers, *maskle, with_maskle_settings(fit_options, *maskle));
      for (const StageReport& s : r.stages) item.stages.emplace_back(s.name, s.seconds);
      item.warnings.insert(item.warnings.end(), r.warnings.begin(), r.warnings.end());
      auto tw = std::chrono::steady_clock::now();
      const fs::path dir = fs::path(e.output).parent_path();
      std::error_code ec;
      if (!dir.empty() && !fs::is_directory(dir, ec) && !fs::create_directories(dir, ec) && ec)
        throw Error(ExitCode::output, e.output, "",
                    "cannot create the directory " + dir.string() + ": " + ec.message());
      write_rigged_face(face, r.rig, e.output);
      item.stages.emplace_back("write", seconds_since(tw));
      item.status = BatchStatus::ok;
    }
    if (!e.gold.empty()) score(item, max_mean, max_mm);
  } catch (const Error& err) {
    fail(item, int(err.code()), err.message());
  } catch (const std::bad_alloc&) {
    fail(item, int(ExitCode::fit), "out of memory");
  } catch (const std::exception& err) {
    fail(item, int(ExitCode::fit), std::string("internal: ") + err.what());
  }
  item.total_seconds = seconds_since(t0);
}

}  // namespace

// ---- skip-existing -----------------------------------------------------------------------------

bool output_up_to_date(const std::string& output, const std::vector<std::string>& inputs) {
  std::error_code ec;
  if (!fs::is_regular_file(output, ec)) return false;
  const fs::file_time_type out = fs::last_write_time(output, ec);
  if (ec) return false;
  for (const std::string& in : inputs) {
    if (in.empty()) continue;
    const fs::file_time_type t = fs::last_write_time(in, ec);
    if (ec || !(out > t)) return false;
  }
  return true;
}

// ---- the runner --------------------------------------------------------------------------------

BatchSummary run_batch(const Manifest& manifest, const BatchOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int cores = available_cores();
  const int jobs = options.jobs > 0 ? options.jobs : cores;
  BatchSummary summary;
  summary.manifest = manifest.path;
  summary.manifest_entries = manifest.entries.size();
  summary.shard = std::to_string(options.shard.index) + "/" + std::to_string(options.shard.count);
  summary.method = options.method_name;
  summary.jobs = jobs;
  summary.max_mean = options.max_mean;
  summary.max_mm = options.max_mm;

  // The items of this shard, their Maskle and the skip decision, in manifest order.
  std::string default_path, default_error;
  int default_code = int(ExitCode::input);
  bool default_resolved = false;
  std::map<std::string, CachedMaskle> maskles;
  std::vector<BatchItem>& items = summary.items;
  std::vector<char> settled;  // decided before running: failed (no Maskle) or skipped
  std::vector<uint8_t> by_default;  // per item: the entry takes the default Maskle
  for (size_t k : shard_indices(manifest.entries.size(), options.shard)) {
    BatchItem item;
    item.index = k;
    item.entry = manifest.entries[k];
    by_default.push_back(item.entry.maskle.empty() ? 1 : 0);
    if (item.entry.maskle.empty()) {
      if (!default_resolved) {
        default_resolved = true;
        try {
          if (!options.default_maskle)
            throw input_error("", "maskle", "the entry names no Maskle and there is no default");
          default_path = options.default_maskle();
          if (default_path.empty())
            throw input_error("", "maskle", "the entry names no Maskle and there is no default");
        } catch (const Error& e) {
          default_error = e.message();
          default_code = int(e.code());
        } catch (const std::exception& e) {
          default_error = std::string("default Maskle: ") + e.what();
        }
      }
      item.entry.maskle = default_path;
    }
    const BatchEntry& e = item.entry;
    const std::string bin = bin_beside(e.output);
    bool decided = true;
    if (options.skip_existing && !e.maskle.empty() &&
        output_up_to_date(e.output, {e.face, e.markers, e.maskle, e.gold}) &&
        (bin.empty() || output_up_to_date(bin, {e.face, e.markers, e.maskle, e.gold}))) {
      item.status = BatchStatus::skipped;
      item.reason = "output newer than its inputs";
    } else if (e.maskle.empty()) {
      fail(item, default_code, default_error);
    } else {
      maskles.emplace(e.maskle, CachedMaskle{});
      decided = false;
    }
    settled.push_back(decided && item.status == BatchStatus::failed ? 1 : 0);
    items.push_back(std::move(item));
  }
  for (auto& [path, cached] : maskles) {  // each Maskle file once, shared read-only below
    try {
      cached.maskle = std::make_unique<Maskle>(load_maskle(path));
    } catch (const Error& e) {
      cached.error = e.message();
      cached.code = int(e.code());
    } catch (const std::bad_alloc&) {
      cached.error = path + ": out of memory";
      cached.code = int(ExitCode::fit);
    } catch (const std::exception& e) {
      cached.error = path + ": internal: " + e.what();
      cached.code = int(ExitCode::fit);
    }
  }

  // Workers take the items in manifest order; each item is written only by its worker. The inner
  // parallelism is limited so that jobs x inner threads does not exceed the cores.
  std::shared_ptr<void> limit = jobs > 1 ? limit_threads(std::max(1, cores / jobs)) : nullptr;
  FitOptions fit_options = fit_options_for(options.method);
  fit_options.placement.face_check.enabled = !options.force;
  std::atomic<size_t> next{0};
  std::mutex report_mutex;
  size_t done = 0, failed = 0;
  auto worker = [&]() {
    for (size_t i; (i = next.fetch_add(1)) < items.size();) {
      BatchItem& item = items[i];
      if (settled[i]) {
      } else if (options.cancel && options.cancel->load()) {
        fail(item, int(ExitCode::batch), "not run: the batch was interrupted");
      } else if (item.status == BatchStatus::skipped) {
        run_one(item, nullptr, fit_options, options.max_mean, options.max_mm);  // scores the existing output
      } else {
        const CachedMaskle& cached = maskles.at(item.entry.maskle);
        if (cached.maskle)
          run_one(item, cached.maskle.get(), fit_options, options.max_mean, options.max_mm,
                  by_default[i] && !options.marker_templates.empty() ? &options.marker_templates : nullptr);
        else
          fail(item, cached.code, cached.error);
      }
      std::lock_guard<std::mutex> lock(report_mutex);
      ++done;
      if (item.status == BatchStatus::failed) ++failed;
      if (options.on_finished) options.on_finished(item, done, failed, items.size());
    }
  };
  std::vector<std::thread> threads;
  const size_t n_threads = std::min(size_t(jobs), items.size());
  for (size_t t = 1; t < n_threads; ++t) threads.emplace_back(worker);
  if (n_threads > 0) worker();
  for (std::thread& t : threads) t.join();
  summary.wall_seconds = seconds_since(t0);
  return summary;
}

}  // namespace maskle
