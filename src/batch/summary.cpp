// Batch mode, the summary: statuses and the batch's exit code, the summary JSON (docs/batch.md) and
// back, and the merge of shard summaries of one manifest.
#include "maskle/batch.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maskle/error.h"

namespace maskle {

namespace {

using json = nlohmann::ordered_json;

json score_json(const BatchScore& s) {
  return {{"case_mean", s.case_mean},
          {"rest", s.rest},
          {"max_abs_diff", s.max_abs_diff},
          {"dominant_agreement", s.dominant_agreement},
          {"scored_vertices", s.scored_vertices},
          {"deformation",
           {{"mean_mm", s.deformation.mean_mm},
            {"p95_mm", s.deformation.p95_mm},
            {"max_mm", s.deformation.max_mm},
            {"mean_pct", s.deformation.mean_pct},
            {"p95_pct", s.deformation.p95_pct},
            {"max_pct", s.deformation.max_pct}}}};
}

}  // namespace

// ---- statuses, the gate and the exit code -------------------------------------------------------

const char* status_name(BatchStatus s) {
  return s == BatchStatus::ok ? "ok" : s == BatchStatus::skipped ? "skipped" : "failed";
}

namespace {

std::string mean_gate_message(double mean, double max_mean) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "facial mean %.2f%% exceeds --max-mean %.2f%%", mean, max_mean);
  return buf;
}

std::string mm_gate_message(double mm, double max_mm) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "deformation mean %.3f mm exceeds --max-mm %.3f mm", mm, max_mm);
  return buf;
}

// Takes `message` out of `reason` (the whole reason, or its "; "-separated part).
void remove_message(std::string& reason, const std::string& message) {
  if (reason == message) {
    reason.clear();
    return;
  }
  const std::string part = "; " + message;
  const std::string::size_type at = reason.find(part);
  if (at != std::string::npos) reason.erase(at, part.size());
}

void add_message(std::string& reason, const std::string& message) {
  reason = reason.empty() ? message : reason + "; " + message;
}

}  // namespace

void apply_gate(BatchItem& item, const Gates& gates, const Gates& previous) {
  if (item.gate_exceeded) {  // take the previous gates' words out of the reason
    if (previous.max_mean >= 0.0)
      remove_message(item.reason, mean_gate_message(item.score.case_mean, previous.max_mean));
    if (previous.max_mm >= 0.0)
      remove_message(item.reason, mm_gate_message(item.score.deformation.mean_mm, previous.max_mm));
  }
  const bool over_mean = item.has_score && gates.max_mean >= 0.0 && item.score.case_mean > gates.max_mean;
  const bool over_mm = item.has_score && gates.max_mm >= 0.0 && item.score.deformation.mean_mm > gates.max_mm;
  item.gate_exceeded = over_mean || over_mm;
  if (over_mean) add_message(item.reason, mean_gate_message(item.score.case_mean, gates.max_mean));
  if (over_mm) add_message(item.reason, mm_gate_message(item.score.deformation.mean_mm, gates.max_mm));
}

void apply_gate(BatchSummary& s, const Gates& gates) {
  for (BatchItem& i : s.items) apply_gate(i, gates, {s.max_mean, s.max_mm});
  s.max_mean = gates.max_mean;
  s.max_mm = gates.max_mm;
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
  doc["max_mm"] = s.max_mm >= 0.0 ? json(s.max_mm) : json(nullptr);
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
    if (i.markers_found) {
      json found;
      for (int k = 0; k < marker_count; ++k) found[marker_names()[size_t(k)]] = i.found_markers[size_t(k)];
      c["markers_found"] = found;
    }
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
  doc["totals"] = {{"characters", s.items.size()}, {"ok", counts[0]},        {"failed", counts[1]},
                   {"skipped", counts[2]},         {"gate_exceeded", gated}, {"missing", s.missing.size()}};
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
    const json& mmm = get(doc, "max_mm", "");
    s.max_mm = mmm.is_null() ? -1.0 : mmm.get<double>();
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
      if (status == "ok")
        i.status = BatchStatus::ok;
      else if (status == "skipped")
        i.status = BatchStatus::skipped;
      else if (status == "failed")
        i.status = BatchStatus::failed;
      else
        throw input_error(file, field, "'" + status + "' is not ok, failed or skipped");
      i.reason = get(c, "reason", at).get<std::string>();
      i.exit_code = get(c, "exit_code", at).get<int>();
      i.entry.face = get(c, "face", at).get<std::string>();
      i.entry.markers = get(c, "markers", at).get<std::string>();
      if (c.contains("markers_found")) {
        i.markers_found = true;
        for (int k = 0; k < marker_count; ++k)
          i.found_markers[size_t(k)] =
              get(c["markers_found"], marker_names()[size_t(k)], at + "markers_found.").get<uint32_t>();
      }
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
        i.score.case_mean = get(sc, "case_mean", sp).get<double>();
        i.score.rest = get(sc, "rest", sp).get<double>();
        i.score.max_abs_diff = get(sc, "max_abs_diff", sp).get<double>();
        i.score.dominant_agreement = get(sc, "dominant_agreement", sp).get<double>();
        i.score.scored_vertices = get(sc, "scored_vertices", sp).get<unsigned>();
        const json& d = get(sc, "deformation", sp);
        const std::string dp = sp + "deformation.";
        Deformation& e = i.score.deformation;
        e = {get(d, "mean_mm", dp).get<double>(), get(d, "p95_mm", dp).get<double>(),
             get(d, "max_mm", dp).get<double>(),  get(d, "mean_pct", dp).get<double>(),
             get(d, "p95_pct", dp).get<double>(), get(d, "max_pct", dp).get<double>()};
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
      throw input_error(file, "manifest",
                        "'" + s.manifest + "' (" + std::to_string(s.manifest_entries) +
                            " entries) is not the manifest of " + name(0) + " ('" + m.manifest + "', " +
                            std::to_string(m.manifest_entries) + " entries)");
    if (s.method != m.method || s.max_mean != m.max_mean || s.max_mm != m.max_mm)
      throw input_error(
          file,
          s.method != m.method       ? "method"
          : s.max_mean != m.max_mean ? "max_mean"
                                     : "max_mm",
          "differs from " + name(0) + ": shards of one batch run with the same --method, --max-mean and --max-mm");
    for (const BatchItem& i : s.items) {
      if (i.index >= m.manifest_entries)
        throw input_error(file, "characters", "index " + std::to_string(i.index) + " is outside the manifest");
      auto o = owner.emplace(i.index, f);
      if (!o.second)
        throw input_error(
            file, "characters",
            "entry " + std::to_string(i.index) + " ('" + i.entry.name + "') is also in " + name(o.first->second));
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
