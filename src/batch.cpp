// Batch mode: manifests, shards, skip-existing, the parallel runner and the summary JSON.
#include "maskle/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "maskle/compare.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"

namespace maskle {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

const char* const kFields[] = {"name", "face", "markers", "maskle", "output", "gold"};

bool required_field(const std::string& f) { return f != "maskle" && f != "gold"; }

std::string resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || p[0] == '/' || base_dir.empty()) return p;
  return base_dir + "/" + p;
}

std::string* field_of(BatchEntry& e, const std::string& f) {
  if (f == "name") return &e.name;
  if (f == "face") return &e.face;
  if (f == "markers") return &e.markers;
  if (f == "maskle") return &e.maskle;
  if (f == "output") return &e.output;
  if (f == "gold") return &e.gold;
  return nullptr;
}

// Resolves the paths and checks names and outputs are unique. where(k) names entry k in errors
// ("characters[3]", "line 5"), `sep` joins it to the field.
void finish_manifest(Manifest& m, const std::string& base_dir, const std::function<std::string(size_t)>& where,
                     const std::string& sep) {
  std::map<std::string, size_t> names, outputs;
  auto key = [](const std::string& p) { return fs::path(p).lexically_normal().string(); };
  for (size_t k = 0; k < m.entries.size(); ++k) {
    BatchEntry& e = m.entries[k];
    for (std::string* p : {&e.face, &e.markers, &e.maskle, &e.output, &e.gold}) *p = resolve(base_dir, *p);
    auto n = names.emplace(e.name, k);
    if (!n.second) throw input_error(m.path, where(k) + sep + "name", "'" + e.name + "' is also the name of " + where(n.first->second));
    auto o = outputs.emplace(key(e.output), k);
    if (!o.second) throw input_error(m.path, where(k) + sep + "output", "'" + e.output + "' is also the output of " + where(o.first->second));
  }
  // Jobs run in any order: one character's output must not be another's input.
  for (size_t k = 0; k < m.entries.size(); ++k) {
    const BatchEntry& e = m.entries[k];
    const std::pair<const char*, const std::string*> inputs[] = {
        {"face", &e.face}, {"markers", &e.markers}, {"maskle", &e.maskle}, {"gold", &e.gold}};
    for (const auto& [field, path] : inputs) {
      if (path->empty()) continue;
      auto o = outputs.find(key(*path));
      if (o != outputs.end())
        throw input_error(m.path, where(k) + sep + field, "'" + *path + "' is the output of " + where(o->second));
    }
  }
}

// Splits CSV text into rows of cells (RFC 4180 quotes; CRLF or LF). Records each row's first line.
std::vector<std::pair<size_t, std::vector<std::string>>> csv_rows(const std::string& text, const std::string& file) {
  std::vector<std::pair<size_t, std::vector<std::string>>> rows;
  std::vector<std::string> row;
  std::string cell;
  bool quoted = false, any = false;
  size_t line = 1, row_line = 1;
  size_t i = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // UTF-8 byte order mark
  auto end_row = [&]() {
    if (any || !cell.empty() || !row.empty()) {
      row.push_back(cell);
      rows.emplace_back(row_line, row);
    }
    row.clear();
    cell.clear();
    any = false;
  };
  for (; i < text.size(); ++i) {
    char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') cell += '"', ++i;
      else if (c == '"') quoted = false;
      else {
        if (c == '\n') ++line;
        cell += c;
      }
    } else if (c == '"') {
      quoted = any = true;
    } else if (c == ',') {
      row.push_back(cell);
      cell.clear();
      any = true;
    } else if (c == '\n' || c == '\r') {
      end_row();
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      row_line = ++line;
    } else {
      cell += c;
      any = true;
    }
  }
  if (quoted) throw input_error(file, "line " + std::to_string(row_line), "unterminated quoted cell");
  end_row();
  return rows;
}

json score_json(const BatchScore& s) {
  return {{"case_mean", s.case_mean}, {"rest", s.rest}, {"max_abs_diff", s.max_abs_diff},
          {"dominant_agreement", s.dominant_agreement}, {"scored_vertices", s.scored_vertices}};
}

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
void score(BatchItem& item, double max_mean) {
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
  item.score = {r.mean_percent, r.rest_percent, r.max_abs, r.dominant_agreement, r.scored};
  if (max_mean >= 0.0 && r.mean_percent > max_mean) {
    item.gate_exceeded = true;
    char buf[128];
    std::snprintf(buf, sizeof buf, "facial mean %.2f%% exceeds --max-mean %.2f%%", r.mean_percent, max_mean);
    item.reason = item.reason.empty() ? std::string(buf) : item.reason + "; " + buf;
  }
}

void run_one(BatchItem& item, const Maskle* maskle, const FitOptions& fit_options, double max_mean) {
  auto t0 = std::chrono::steady_clock::now();
  const BatchEntry& e = item.entry;
  try {
    if (item.status != BatchStatus::skipped) {
      for (const std::string* in : {&e.face, &e.markers, &e.maskle, &e.gold})
        if (!in->empty() && same_file(*in, e.output))
          throw Error(ExitCode::usage, e.output, "output", "the output path is one of the inputs");
      FaceScene face = load_face(e.face);
      MarkerIndices markers = load_markers(e.markers, uint32_t(face.mesh.positions.size()));
      item.vertices = unsigned(face.mesh.positions.size());
      item.warnings = face.warnings;
      item.stages.emplace_back("load", seconds_since(t0));
      FitResult r = fit_face(face.mesh, face.path, markers, *maskle, fit_options);
      for (const StageReport& s : r.stages) item.stages.emplace_back(s.name, s.seconds);
      item.warnings.insert(item.warnings.end(), r.warnings.begin(), r.warnings.end());
      auto tw = std::chrono::steady_clock::now();
      const fs::path dir = fs::path(e.output).parent_path();
      std::error_code ec;
      if (!dir.empty() && !fs::is_directory(dir, ec) && !fs::create_directories(dir, ec) && ec)
        throw Error(ExitCode::output, e.output, "", "cannot create the directory " + dir.string() + ": " + ec.message());
      write_rigged_face(face, r.rig, e.output);
      item.stages.emplace_back("write", seconds_since(tw));
      item.status = BatchStatus::ok;
    }
    if (!e.gold.empty()) score(item, max_mean);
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

// ---- manifests ---------------------------------------------------------------------------------

Manifest parse_manifest_json(const std::string& text, const std::string& file, const std::string& base_dir) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw input_error(file, "", std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("characters")) throw input_error(file, "characters", "missing");
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (it.key() != "characters") throw input_error(file, it.key(), "unknown field (expected only \"characters\")");
  const json& chars = doc["characters"];
  if (!chars.is_array()) throw input_error(file, "characters", "not an array");
  Manifest m;
  m.path = file;
  for (size_t k = 0; k < chars.size(); ++k) {
    const std::string at = "characters[" + std::to_string(k) + "]";
    const json& c = chars[k];
    if (!c.is_object()) throw input_error(file, at, "not an object");
    BatchEntry e;
    for (auto it = c.begin(); it != c.end(); ++it) {
      std::string* dst = field_of(e, it.key());
      if (!dst) throw input_error(file, at + "." + it.key(), "unknown field");
      if (it->is_null() && !required_field(it.key())) continue;
      if (!it->is_string()) throw input_error(file, at + "." + it.key(), "not a string");
      *dst = it->get<std::string>();
    }
    for (const char* f : kFields)
      if (required_field(f) && field_of(e, f)->empty())
        throw input_error(file, at + "." + f, c.contains(f) ? "empty" : "missing");
    m.entries.push_back(e);
  }
  finish_manifest(m, base_dir, [](size_t k) { return "characters[" + std::to_string(k) + "]"; }, ".");
  return m;
}

Manifest parse_manifest_csv(const std::string& text, const std::string& file, const std::string& base_dir) {
  auto rows = csv_rows(text, file);
  if (rows.empty()) throw input_error(file, "line 1", "no header row (expected name,face,markers,maskle,output,gold)");
  const std::vector<std::string>& header = rows[0].second;
  std::vector<std::string> columns;
  for (const std::string& h : header) {
    BatchEntry probe;
    if (!field_of(probe, h)) throw input_error(file, "line 1", "unknown column '" + h + "'");
    if (std::find(columns.begin(), columns.end(), h) != columns.end())
      throw input_error(file, "line 1", "column '" + h + "' appears twice");
    columns.push_back(h);
  }
  for (const char* f : kFields)
    if (required_field(f) && std::find(columns.begin(), columns.end(), f) == columns.end())
      throw input_error(file, "line 1", std::string("no column '") + f + "'");
  Manifest m;
  m.path = file;
  std::vector<size_t> lines;
  for (size_t r = 1; r < rows.size(); ++r) {
    const std::string at = "line " + std::to_string(rows[r].first);
    const std::vector<std::string>& cells = rows[r].second;
    if (cells.size() != columns.size())
      throw input_error(file, at, std::to_string(cells.size()) + " cells, the header has " + std::to_string(columns.size()));
    BatchEntry e;
    for (size_t c = 0; c < cells.size(); ++c) *field_of(e, columns[c]) = cells[c];
    for (const char* f : kFields)
      if (required_field(f) && field_of(e, f)->empty()) throw input_error(file, at + ": " + f, "missing");
    m.entries.push_back(e);
    lines.push_back(rows[r].first);
  }
  finish_manifest(m, base_dir, [&](size_t k) { return "line " + std::to_string(lines[k]); }, ": ");
  return m;
}

Manifest load_manifest(const std::string& path) {
  const std::string text = read_file(path);
  const std::string::size_type slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : (slash == 0 ? "/" : path.substr(0, slash));
  const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  return csv ? parse_manifest_csv(text, path, dir) : parse_manifest_json(text, path, dir);
}

// ---- shards and skip-existing ------------------------------------------------------------------

Shard parse_shard(const std::string& text) {
  Shard s;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &s.index, &s.count, &tail) != 2 || s.count < 1 || s.index < 1 ||
      s.index > s.count)
    throw Error(ExitCode::usage, "", "--shard", "'" + text + "' is not i/N with 1 <= i <= N");
  return s;
}

std::vector<size_t> shard_indices(size_t n, const Shard& s) {
  std::vector<size_t> out;
  for (size_t k = size_t(s.index - 1); k < n; k += size_t(s.count)) out.push_back(k);
  return out;
}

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

const char* status_name(BatchStatus s) {
  return s == BatchStatus::ok ? "ok" : s == BatchStatus::skipped ? "skipped" : "failed";
}

int batch_exit_code(const BatchSummary& s) {
  bool gate = false;
  for (const BatchItem& i : s.items) {
    if (i.status == BatchStatus::failed) return int(ExitCode::batch);
    gate = gate || i.gate_exceeded;
  }
  if (!s.missing.empty()) return int(ExitCode::batch);
  return gate ? int(ExitCode::gate) : 0;
}

// ---- the runner --------------------------------------------------------------------------------

BatchSummary run_batch(const Manifest& manifest, const BatchOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int cores = std::max(1, int(std::thread::hardware_concurrency()));
  const int jobs = options.jobs > 0 ? options.jobs : cores;
  BatchSummary summary;
  summary.manifest = manifest.path;
  summary.manifest_entries = manifest.entries.size();
  summary.shard = std::to_string(options.shard.index) + "/" + std::to_string(options.shard.count);
  summary.method = options.method_name;
  summary.jobs = jobs;
  summary.max_mean = options.max_mean;

  // The items of this shard, their Maskle and the skip decision, in manifest order.
  std::string default_path, default_error;
  int default_code = int(ExitCode::input);
  bool default_resolved = false;
  std::map<std::string, CachedMaskle> maskles;
  std::vector<BatchItem>& items = summary.items;
  std::vector<char> settled;  // decided before running: failed (no Maskle) or skipped
  for (size_t k : shard_indices(manifest.entries.size(), options.shard)) {
    BatchItem item;
    item.index = k;
    item.entry = manifest.entries[k];
    if (item.entry.maskle.empty()) {
      if (!default_resolved) {
        default_resolved = true;
        try {
          if (!options.default_maskle) throw input_error("", "maskle", "the entry names no Maskle and there is no default");
          default_path = options.default_maskle();
          if (default_path.empty()) throw input_error("", "maskle", "the entry names no Maskle and there is no default");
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
  const FitOptions fit_options = fit_options_for(options.method);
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
        run_one(item, nullptr, fit_options, options.max_mean);  // scores the existing output
      } else {
        const CachedMaskle& cached = maskles.at(item.entry.maskle);
        if (cached.maskle)
          run_one(item, cached.maskle.get(), fit_options, options.max_mean);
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

// ---- the summary JSON --------------------------------------------------------------------------

std::string summary_to_json(const BatchSummary& s) {
  json doc;
  doc["maskle_version"] = MASKLE_VERSION;
  doc["manifest"] = s.manifest;
  doc["manifest_entries"] = s.manifest_entries;
  doc["shard"] = s.shard;
  doc["method"] = s.method;
  doc["jobs"] = s.jobs;
  doc["max_mean"] = s.max_mean >= 0.0 ? json(s.max_mean) : json(nullptr);
  size_t counts[3] = {0, 0, 0}, gated = 0;
  json chars = json::array();
  for (const BatchItem& i : s.items) {
    ++counts[int(i.status)];
    gated += i.gate_exceeded ? 1 : 0;
    json c;
    c["index"] = i.index;
    c["name"] = i.entry.name;
    c["status"] = status_name(i.status);
    c["reason"] = i.reason;
    c["exit_code"] = i.exit_code;
    c["face"] = i.entry.face;
    c["markers"] = i.entry.markers;
    c["maskle"] = i.entry.maskle;
    c["output"] = i.entry.output;
    c["gold"] = i.entry.gold.empty() ? json(nullptr) : json(i.entry.gold);
    c["vertices"] = i.vertices;
    json st = json::array();
    for (const auto& [name, sec] : i.stages) st.push_back({{"name", name}, {"seconds", sec}});
    c["stages"] = st;
    c["total_seconds"] = i.total_seconds;
    c["score"] = i.has_score ? score_json(i.score) : json(nullptr);
    c["gate_exceeded"] = i.gate_exceeded;
    c["warnings"] = i.warnings;
    chars.push_back(c);
  }
  doc["totals"] = {{"characters", s.items.size()}, {"ok", counts[0]}, {"failed", counts[1]},
                   {"skipped", counts[2]}, {"gate_exceeded", gated}, {"missing", s.missing.size()}};
  doc["missing"] = s.missing;
  doc["exit_code"] = batch_exit_code(s);
  doc["wall_seconds"] = s.wall_seconds;
  doc["characters"] = chars;
  return doc.dump(2) + "\n";
}

BatchSummary parse_summary(const std::string& text, const std::string& file) {
  std::string field;
  try {
    const json doc = json::parse(text);
    BatchSummary s;
    auto get = [&](const json& j, const char* key, const std::string& prefix) -> const json& {
      field = prefix + key;
      if (!j.contains(key)) throw input_error(file, field, "missing");
      return j[key];
    };
    s.manifest = get(doc, "manifest", "").get<std::string>();
    s.manifest_entries = get(doc, "manifest_entries", "").get<size_t>();
    s.shard = get(doc, "shard", "").get<std::string>();
    s.method = get(doc, "method", "").get<std::string>();
    s.jobs = get(doc, "jobs", "").get<int>();
    const json& mm = get(doc, "max_mean", "");
    s.max_mean = mm.is_null() ? -1.0 : mm.get<double>();
    s.wall_seconds = get(doc, "wall_seconds", "").get<double>();
    s.missing = get(doc, "missing", "").get<std::vector<size_t>>();
    const json& chars = get(doc, "characters", "");
    for (size_t k = 0; k < chars.size(); ++k) {
      const json& c = chars[k];
      const std::string at = "characters[" + std::to_string(k) + "].";
      BatchItem i;
      i.index = get(c, "index", at).get<size_t>();
      i.entry.name = get(c, "name", at).get<std::string>();
      const std::string status = get(c, "status", at).get<std::string>();
      if (status == "ok") i.status = BatchStatus::ok;
      else if (status == "skipped") i.status = BatchStatus::skipped;
      else if (status == "failed") i.status = BatchStatus::failed;
      else throw input_error(file, field, "'" + status + "' is not ok, failed or skipped");
      i.reason = get(c, "reason", at).get<std::string>();
      i.exit_code = get(c, "exit_code", at).get<int>();
      i.entry.face = get(c, "face", at).get<std::string>();
      i.entry.markers = get(c, "markers", at).get<std::string>();
      i.entry.maskle = get(c, "maskle", at).get<std::string>();
      i.entry.output = get(c, "output", at).get<std::string>();
      const json& gold = get(c, "gold", at);
      i.entry.gold = gold.is_null() ? "" : gold.get<std::string>();
      i.vertices = get(c, "vertices", at).get<unsigned>();
      for (const json& st : get(c, "stages", at))
        i.stages.emplace_back(st.at("name").get<std::string>(), st.at("seconds").get<double>());
      i.total_seconds = get(c, "total_seconds", at).get<double>();
      const json& sc = get(c, "score", at);
      if (!sc.is_null()) {
        i.has_score = true;
        const std::string sp = at + "score.";
        i.score = {get(sc, "case_mean", sp).get<double>(), get(sc, "rest", sp).get<double>(),
                   get(sc, "max_abs_diff", sp).get<double>(), get(sc, "dominant_agreement", sp).get<double>(),
                   get(sc, "scored_vertices", sp).get<unsigned>()};
      }
      i.gate_exceeded = get(c, "gate_exceeded", at).get<bool>();
      i.warnings = get(c, "warnings", at).get<std::vector<std::string>>();
      s.items.push_back(std::move(i));
    }
    return s;
  } catch (const json::parse_error& e) {
    throw input_error(file, "", std::string("not valid JSON: ") + e.what());
  } catch (const json::exception& e) {
    throw input_error(file, field, std::string("wrong type: ") + e.what());
  }
}

BatchSummary merge_summaries(const std::vector<BatchSummary>& summaries, const std::vector<std::string>& files) {
  BatchSummary m;
  if (summaries.empty()) return m;
  m = summaries[0];
  m.items.clear();
  m.missing.clear();
  m.shard = "merged";
  m.wall_seconds = 0.0;
  std::map<size_t, size_t> owner;  // manifest index -> summary it came from
  auto name = [&](size_t f) { return f < files.size() ? files[f] : "summary " + std::to_string(f + 1); };
  for (size_t f = 0; f < summaries.size(); ++f) {
    const BatchSummary& s = summaries[f];
    const std::string file = name(f);
    if (s.manifest != m.manifest || s.manifest_entries != m.manifest_entries)
      throw input_error(file, "manifest", "'" + s.manifest + "' (" + std::to_string(s.manifest_entries) +
                                              " entries) is not the manifest of " + name(0) + " ('" + m.manifest +
                                              "', " + std::to_string(m.manifest_entries) + " entries)");
    if (s.method != m.method || s.max_mean != m.max_mean)
      throw input_error(file, s.method != m.method ? "method" : "max_mean",
                        "differs from " + name(0) + ": shards of one batch run with the same --method and --max-mean");
    for (const BatchItem& i : s.items) {
      if (i.index >= m.manifest_entries)
        throw input_error(file, "characters", "index " + std::to_string(i.index) + " is outside the manifest");
      auto o = owner.emplace(i.index, f);
      if (!o.second)
        throw input_error(file, "characters", "entry " + std::to_string(i.index) + " ('" + i.entry.name +
                                                  "') is also in " + name(o.first->second));
      m.items.push_back(i);
    }
    m.wall_seconds = std::max(m.wall_seconds, s.wall_seconds);
  }
  std::sort(m.items.begin(), m.items.end(), [](const BatchItem& a, const BatchItem& b) { return a.index < b.index; });
  for (size_t k = 0; k < m.manifest_entries; ++k)
    if (!owner.count(k)) m.missing.push_back(k);
  return m;
}

}  // namespace maskle
