// Batch mode (docs/batch.md): a manifest of characters, each fitted, written and optionally scored
// against a gold rig, in parallel jobs sharing each Maskle read-only; shards for build farms and
// the summary JSON that records every character's status, reason and stats.
#pragma once
#include <atomic>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "maskle/compare.h"
#include "maskle/find_markers.h"
#include "maskle/fit.h"

namespace maskle {

// One character of a manifest. Paths are resolved against the manifest's directory; `markers`,
// `maskle` and `gold` may be empty (markers found automatically with find_markers; the default
// Maskle; no scoring).
struct BatchEntry {
  std::string name, face, markers, maskle, output, gold;
};

struct Manifest {
  std::string path;                 // the manifest file (names it in errors and in the summary)
  std::vector<BatchEntry> entries;  // in manifest order
};

// {"characters": [{"name"?, "face", "markers"?, "maskle"?, "output", "gold"?}, ...]}; a name left out
// (or null, or empty) is the output's file stem. Throws
// Error(input, file, "characters[3].face") for syntax errors, missing or non-string fields, unknown
// fields, duplicate names or outputs, an output that is another entry's input. `base_dir` is prepended to relative
// paths ("" keeps them).
Manifest parse_manifest_json(const std::string& text, const std::string& file, const std::string& base_dir);
// CSV: a header row naming the columns (face, output required; name, markers, maskle, gold optional,
// a name left out being the output's file stem; any order), one row per character, empty cells for
// absent optional values, RFC 4180 double quotes. Errors name "line N" and the column, e.g.
// Error(input, file, "line 4: face").
Manifest parse_manifest_csv(const std::string& text, const std::string& file, const std::string& base_dir);
// Reads `path` (CSV when it ends in .csv, JSON otherwise), relative paths against its directory.
Manifest load_manifest(const std::string& path);

// --shard i/N: entry k belongs to shard i when k % N == i - 1 (1 <= i <= N).
struct Shard {
  int index = 1;
  int count = 1;
};
// Parses "i/N"; throws Error(usage, "", "--shard") for anything else or i outside 1..N.
Shard parse_shard(const std::string& text);
// The manifest indices of shard `s` of a manifest with `n` entries, ascending.
std::vector<size_t> shard_indices(size_t n, const Shard& s);

// --skip-existing: true when `output` exists and its modification time is later than every input's.
// A missing input gives false (the character runs and reports the problem).
bool output_up_to_date(const std::string& output, const std::vector<std::string>& inputs);

enum class BatchStatus { ok, failed, skipped };
const char* status_name(BatchStatus s);

struct BatchScore {
  double case_mean = 0.0;           // compare's facial mean, %
  double rest = 0.0;                // the rest group's mean, %
  double max_abs_diff = 0.0;        // worst vertex's largest facial difference (0..1)
  double dominant_agreement = 0.0;  // 0..1
  unsigned scored_vertices = 0;
  Deformation deformation;  // compare's deformation error over the four standard poses
};

struct BatchItem {
  size_t index = 0;  // position in the manifest
  BatchEntry entry;  // as resolved (maskle: the file actually used)
  BatchStatus status = BatchStatus::failed;
  std::string reason;  // one line; empty when ok
  int exit_code = 0;   // the code `maskle fit`/`compare` would have exited with
  unsigned vertices = 0;
  bool markers_found = false;  // the entry has no markers: found automatically (find_markers)
  MarkerIndices found_markers{};
  std::vector<std::pair<std::string, double>> stages;  // stage name -> seconds, in order
  double total_seconds = 0.0;
  bool has_score = false;
  BatchScore score;
  bool gate_exceeded = false;  // score.case_mean > max_mean or score.deformation.mean_mm > max_mm
  std::vector<std::string> warnings;
};

struct BatchSummary {
  std::string manifest;
  size_t manifest_entries = 0;  // entries in the whole manifest
  std::string shard;            // "i/N", or "merged"
  std::string method = "maskle";
  int jobs = 1;
  double max_mean = -1.0;        // < 0: no gate
  double max_mm = -1.0;          // < 0: no deformation gate
  double wall_seconds = 0.0;     // merged: the longest shard
  std::vector<BatchItem> items;  // ascending manifest index
  std::vector<size_t> missing;   // merged: manifest indices no shard reported
};

// The gates of a scored item (< 0: that gate is off).
struct Gates {
  double max_mean = -1.0;  // on score.case_mean, %
  double max_mm = -1.0;    // on score.deformation.mean_mm
};
// Judges one scored item: gate_exceeded is score.case_mean > max_mean or the deformation mean >
// max_mm (never without a score), and each exceeded gate's message ("facial mean 3.21% exceeds
// --max-mean 3.00%", "deformation mean 0.512 mm exceeds --max-mm 0.500 mm") ends the reason.
// `previous` are the gates the item was judged by before: their messages are taken out of the
// reason first, so that a merge can judge shards by other gates.
void apply_gate(BatchItem& item, const Gates& gates, const Gates& previous = {});
// Judges every item of `s` by `gates` instead of s.max_mean / s.max_mm, and records them there.
void apply_gate(BatchSummary& s, const Gates& gates);

// 6 (ExitCode::batch) if any item failed or any entry is missing, else 5 (ExitCode::gate) if any
// exceeded the gate, else 0.
int batch_exit_code(const BatchSummary& s);

struct BatchOptions {
  int jobs = 0;  // parallel characters; 0 = hardware cores
  Shard shard;
  bool skip_existing = false;
  double max_mean = -1.0;  // < 0: no gate
  double max_mm = -1.0;    // < 0: no gate on the deformation mean (mm)
  Method method = Method::maskle;
  std::string method_name = "maskle";
  bool force = false;  // fit --force: no face-likeness check of the markers (FaceCheckOptions)
  // Maskle for entries without one; called at most once, only when some entry needs it (may throw).
  std::function<std::string()> default_maskle;
  // Entries without markers that take default_maskle: the other templates their marker search may
  // choose (find_markers_among; the CLI gives the bundled ones when no --maskle is given). Empty:
  // the search uses the entry's Maskle only.
  std::vector<MarkerTemplate> marker_templates;
  // Called after each character finishes (serialised; from a worker thread): the item, how many are
  // done (including skipped), failed, and the number of characters in this run.
  std::function<void(const BatchItem&, size_t done, size_t failed, size_t total)> on_finished;
  // When set and true (e.g. from a SIGINT/SIGTERM handler), characters not yet started are recorded
  // as failed ("not run: the batch was interrupted"); running ones finish and write atomically.
  const std::atomic<bool>* cancel = nullptr;
};

// Runs the shard of the manifest. Never throws for a character's failure: it is recorded in its
// item. An output's missing directories are created; with a gold rig the written (or, skipped, the
// existing) output is scored like `maskle compare`, with gold_weights.f32 beside the gold when present. Each Maskle
// file is loaded once and shared read-only by all jobs. While it runs, the inner parallelism of each fit is limited to
// max(1, cores / jobs) threads (process-wide).
BatchSummary run_batch(const Manifest& manifest, const BatchOptions& options);

// The summary JSON (docs/batch.md) and back. parse_summary throws Error(input, file, field).
std::string summary_to_json(const BatchSummary& s);
BatchSummary parse_summary(const std::string& text, const std::string& file);
// Merges shard summaries of one manifest: items by manifest index, `missing` the indices none has.
// Throws Error(input, files[k], ...) when the manifests differ or two summaries report one entry.
BatchSummary merge_summaries(const std::vector<BatchSummary>& summaries, const std::vector<std::string>& files);

}  // namespace maskle
