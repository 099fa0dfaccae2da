// Batch mode, the manifest: JSON and CSV manifests parsed and checked (unique names and outputs, no
// output that is another entry's input), paths resolved against the manifest's directory, and the
// --shard selection of its entries.
#include "maskle/batch.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "maskle/error.h"
#include "maskle/file_util.h"

namespace maskle {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

const char* const kFields[] = {"name", "face", "markers", "maskle", "output", "gold"};

// Only face and output are required: a name left out is the output's file stem, markers left out are
// found automatically, no maskle is the default Maskle, no gold no score.
bool required_field(const std::string& f) { return f == "face" || f == "output"; }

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

// Names the entries without a name after their output's file stem, resolves the paths and checks
// names and outputs are unique. where(k) names entry k in errors ("characters[3]", "line 5"), `sep`
// joins it to the field.
void finish_manifest(Manifest& m, const std::string& base_dir, const std::function<std::string(size_t)>& where,
                     const std::string& sep) {
  std::map<std::string, size_t> names, outputs;
  auto key = [](const std::string& p) { return fs::path(p).lexically_normal().string(); };
  for (size_t k = 0; k < m.entries.size(); ++k) {
    BatchEntry& e = m.entries[k];
    const bool unnamed = e.name.empty();
    if (unnamed) e.name = fs::path(e.output).stem().string();
    for (std::string* p : {&e.face, &e.markers, &e.maskle, &e.output, &e.gold}) *p = resolve(base_dir, *p);
    auto n = names.emplace(e.name, k);
    if (!n.second)
      throw input_error(m.path, where(k) + sep + "name",
                        "'" + e.name + "'" + (unnamed ? " (the output's file stem)" : "") + " is also the name of " +
                            where(n.first->second));
    auto o = outputs.emplace(key(e.output), k);
    if (!o.second)
      throw input_error(m.path, where(k) + sep + "output",
                        "'" + e.output + "' is also the output of " + where(o.first->second));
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
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"')
        cell += '"', ++i;
      else if (c == '"')
        quoted = false;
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
  finish_manifest(
      m, base_dir, [](size_t k) { return "characters[" + std::to_string(k) + "]"; }, ".");
  return m;
}

Manifest parse_manifest_csv(const std::string& text, const std::string& file, const std::string& base_dir) {
  auto rows = csv_rows(text, file);
  if (rows.empty())
    throw input_error(file, "line 1", "no header row (expected face,output and any of name,markers,maskle,gold)");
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
      throw input_error(file, at,
                        std::to_string(cells.size()) + " cells, the header has " + std::to_string(columns.size()));
    BatchEntry e;
    for (size_t c = 0; c < cells.size(); ++c) *field_of(e, columns[c]) = cells[c];
    for (const char* f : kFields)
      if (required_field(f) && field_of(e, f)->empty()) throw input_error(file, at + ": " + f, "missing");
    m.entries.push_back(e);
    lines.push_back(rows[r].first);
  }
  finish_manifest(
      m, base_dir, [&](size_t k) { return "line " + std::to_string(lines[k]); }, ": ");
  return m;
}

Manifest load_manifest(const std::string& path) {
  const std::string text = read_file(path);
  const std::string::size_type slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : (slash == 0 ? "/" : path.substr(0, slash));
  const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  return csv ? parse_manifest_csv(text, path, dir) : parse_manifest_json(text, path, dir);
}

// ---- shards ------------------------------------------------------------------------------------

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

}  // namespace maskle
