// maskle batch: many characters from a manifest in parallel jobs (docs/batch.md), or the merge of
// shard summaries.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>

#include <unistd.h>

#include "cli.h"
#include "maskle/batch.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/fit.h"

namespace maskle::cli {

namespace {

struct BatchArgs {
  std::string manifest, summary, shard = "1/1", method = "maskle", maskle;
  std::vector<std::string> merge;
  int jobs = 0;
  double max_mean = -1.0;
  double max_mm = -1.0;
  bool skip_existing = false;
  bool force = false;
  bool quiet = false;
};

// SIGINT/SIGTERM (Ctrl-C, scancel, a farm's pre-emption): no new character starts, the running ones
// finish and write atomically, the summary records the rest as not run. A second signal kills.
std::atomic<bool> interrupted{false};

extern "C" void on_signal(int) {
  interrupted.store(true);
  const char msg[] = "\nmaskle batch: interrupted: finishing the running characters (signal again to abort)\n";
  ssize_t ignored = write(STDERR_FILENO, msg, sizeof msg - 1);
  (void)ignored;
}

void install_signal_handlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sa.sa_flags = SA_RESETHAND;  // the next signal takes the default action
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::string bar(size_t done, size_t failed, size_t total, int width = 24) {
  std::string b(size_t(width), '.');
  if (total == 0) return b;
  const size_t ok = (done - failed) * size_t(width) / total, all = done * size_t(width) / total;
  for (size_t k = 0; k < all; ++k) b[k] = k < ok ? '#' : 'x';
  return b;
}

std::string clock_text(double seconds) {
  const long s = long(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

void print_table(const BatchSummary& s) {
  std::printf("%-24s %-8s %8s %9s %8s  %s\n", "name", "status", "vertices", "seconds", "mean %", "reason");
  size_t counts[3] = {0, 0, 0}, gated = 0;
  for (const BatchItem& i : s.items) {
    ++counts[int(i.status)];
    gated += i.gate_exceeded ? 1 : 0;
    char mean[16] = "-";
    if (i.has_score) std::snprintf(mean, sizeof mean, "%.2f", i.score.case_mean);
    std::printf("%-24s %-8s %8u %9.2f %8s  %s\n", i.entry.name.c_str(), status_name(i.status), i.vertices,
                i.total_seconds, mean, i.reason.c_str());
  }
  std::printf("%zu ok, %zu failed, %zu skipped", counts[0], counts[1], counts[2]);
  if (gated > 0) {
    std::printf(", %zu over", gated);
    if (s.max_mean >= 0.0) std::printf(" --max-mean %.2f%%", s.max_mean);
    if (s.max_mm >= 0.0) std::printf("%s --max-mm %.3f mm", s.max_mean >= 0.0 ? " or" : "", s.max_mm);
  }
  if (!s.missing.empty()) std::printf(", %zu missing from every shard", s.missing.size());
  std::printf(" (%.1f s)\n", s.wall_seconds);
}

int finish(const BatchSummary& s, const std::string& summary_path) {
  if (!summary_path.empty()) write_file_atomic(summary_path, summary_to_json(s));
  print_table(s);
  return batch_exit_code(s);
}

int run_merge(const BatchArgs& a) {
  if (!a.manifest.empty())
    throw Error(ExitCode::usage, "", "--merge-summaries", "takes summaries, not a manifest ('" + a.manifest + "')");
  if (a.summary.empty()) throw Error(ExitCode::usage, "", "--summary", "--merge-summaries needs --summary OUT.json");
  if (a.shard != "1/1" || a.jobs != 0 || a.skip_existing || !a.maskle.empty() || a.method != "maskle" || a.force)
    throw Error(ExitCode::usage, "", "--merge-summaries",
                "only takes --summary, --max-mean and --max-mm (the shards' --shard, -j, --skip-existing, --maskle, "
                "--method and --force belong to the shards)");
  std::vector<BatchSummary> parts;
  for (const std::string& f : a.merge) {
    if (same_file(f, a.summary))
      throw Error(ExitCode::usage, a.summary, "--summary", "the merged summary would overwrite an input");
    parts.push_back(parse_summary(read_file(f), f));
  }
  BatchSummary merged = merge_summaries(parts, a.merge);
  // A gate given to the merge judges every scored character again; a gate not given stays the shards'.
  if (a.max_mean >= 0.0 || a.max_mm >= 0.0)
    apply_gate(merged, {a.max_mean >= 0.0 ? a.max_mean : merged.max_mean, a.max_mm >= 0.0 ? a.max_mm : merged.max_mm});
  return finish(merged, a.summary);
}

int run_batch_command(const BatchArgs& a) {
  if (!a.merge.empty()) return run_merge(a);
  if (a.manifest.empty()) throw Error(ExitCode::usage, "", "MANIFEST", "a manifest (.json or .csv) is required");
  BatchOptions o;
  o.shard = parse_shard(a.shard);
  o.jobs = a.jobs;
  o.skip_existing = a.skip_existing;
  o.max_mean = a.max_mean;
  o.max_mm = a.max_mm;
  o.method = a.method == "paper" ? Method::paper : Method::maskle;
  o.method_name = a.method;
  o.force = a.force;
  const std::string maskle = a.maskle;
  o.default_maskle = [maskle]() { return maskle.empty() ? default_maskle_path() : maskle; };
  // No --maskle: entries without markers on the default Maskle choose their marker template among
  // the bundled Maskles, as `fit` without -m does.
  if (maskle.empty()) o.marker_templates = bundled_marker_templates();
  const Manifest manifest = load_manifest(a.manifest);
  if (!a.summary.empty()) {
    if (same_file(a.summary, a.manifest))
      throw Error(ExitCode::usage, a.summary, "--summary", "the summary would overwrite the manifest");
    for (const BatchEntry& e : manifest.entries)
      for (const std::string* p : {&e.face, &e.markers, &e.maskle, &e.gold, &e.output})
        if (!p->empty() && same_file(a.summary, *p))
          throw Error(ExitCode::usage, a.summary, "--summary",
                      "the summary would overwrite a file of '" + e.name + "'");
  }

  const bool tty = !a.quiet && isatty(fileno(stderr));
  if (!a.quiet) {
    const size_t n = shard_indices(manifest.entries.size(), o.shard).size();
    const int jobs = a.jobs > 0 ? a.jobs : available_cores();
    std::fprintf(stderr, "maskle batch: %s: %zu entries, shard %s: %zu characters, %d jobs, method %s, maskle %s%s\n",
                 a.manifest.c_str(), manifest.entries.size(), a.shard.c_str(), n, jobs, a.method.c_str(),
                 a.maskle.empty() ? "default" : a.maskle.c_str(), a.skip_existing ? ", skip existing" : "");
  }
  const auto t0 = std::chrono::steady_clock::now();
  o.on_finished = [&](const BatchItem& i, size_t done, size_t failed, size_t total) {
    if (a.quiet) return;
    if (!tty) {
      std::fprintf(stderr, "maskle batch: [%zu/%zu] %s: %s%s%s\n", done, total, i.entry.name.c_str(),
                   status_name(i.status), i.reason.empty() ? "" : ": ", i.reason.c_str());
      return;
    }
    if (i.status == BatchStatus::failed)  // failures stay on screen above the bar
      std::fprintf(stderr, "\r\033[Kmaskle batch: %s: failed: %s\n", i.entry.name.c_str(), i.reason.c_str());
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = done < total ? elapsed / double(done) * double(total - done) : 0.0;
    std::fprintf(stderr, "\r\033[K[%s] %zu/%zu done, %zu failed, %zu remaining, %s elapsed, ETA %s",
                 bar(done, failed, total).c_str(), done, total, failed, total - done, clock_text(elapsed).c_str(),
                 clock_text(eta).c_str());
    if (done == total) std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
  };
  if (tty && !manifest.entries.empty()) {
    const size_t n = shard_indices(manifest.entries.size(), o.shard).size();
    if (n > 0) std::fprintf(stderr, "\r\033[K[%s] 0/%zu done", bar(0, 0, n).c_str(), n);
    std::fflush(stderr);
  }
  install_signal_handlers();
  o.cancel = &interrupted;
  return finish(run_batch(manifest, o), a.summary);
}

}  // namespace

Command add_batch(CLI::App& root) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* c = root.add_subcommand(
      "batch",
      "Rig every character of a manifest in parallel jobs; summary JSON, CI gate, shards (docs/batch.md)\n"
      "Exit codes: 0 all ok, 1 usage, 2 bad manifest, 4 cannot write the summary, 5 --max-mean or --max-mm exceeded, "
      "6 a character failed");
  c->add_option("manifest", args->manifest, "Manifest: .json {\"characters\": [...]} or .csv (docs/batch.md)")
      ->group("Input");
  c->add_option("--maskle", args->maskle, "Maskle for entries without one; default: the bundled maskles/default.glb")
      ->group("Input");
  c->add_option("--summary", args->summary, "Write every character's status, reason, stats and score as JSON")
      ->group("Output");
  c->add_flag("-q,--quiet", args->quiet, "No progress on stderr (the table is still printed)")->group("Output");
  c->add_option("--method", args->method, "maskle (default) or paper, for every character")
      ->check(CLI::IsMember({"maskle", "paper"}))
      ->group("Algorithm");
  c->add_flag("--force", args->force,
              "Rig every character even when its markers do not describe a face (as fit --force)")
      ->group("Algorithm");
  c->add_option("--max-mean", args->max_mean, "Exit 5 when any character's facial mean against its gold exceeds PCT")
      ->check(CLI::Range(0.0, 100.0))
      ->group("Gate");
  c->add_option("--max-mm", args->max_mm,
                "Exit 5 when any character's deformation mean against its gold exceeds MM millimetres")
      ->check(CLI::NonNegativeNumber)
      ->group("Gate");
  c->add_option("-j,--jobs", args->jobs, "Characters in parallel (default: the cores this process may use); results do not depend on it")
      ->check(CLI::Range(0, 4096))
      ->group("Performance");
  c->add_flag("--skip-existing", args->skip_existing, "Skip characters whose output is newer than all its inputs")
      ->group("Performance");
  c->add_option("--shard", args->shard,
                "Run only slice i of N (default " + args->shard + "): entries with index % N == i - 1")
      ->group("Farm");
  c->add_option("--merge-summaries", args->merge,
                "Merge shard summaries into --summary instead of running (--max-mean judges them by another gate)")
      ->expected(1, -1)
      ->group("Farm");
  return {c, [args]() { return run_batch_command(*args); }};
}

}  // namespace maskle::cli
