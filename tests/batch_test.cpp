#include "maskle/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "maskle/error.h"
#include "maskle/file_util.h"

using namespace maskle;
namespace fs = std::filesystem;

namespace {

// The Error `f` throws (a failure and ExitCode::ok when it throws none).
template <class F>
Error error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no maskle::Error thrown";
  return Error(ExitCode::ok, "", "", "none");
}

// A fresh directory under MASKLE_TEST_TMP.
std::string tmp_dir(const std::string& name) {
  const fs::path d = fs::path(MASKLE_TEST_TMP) / ("batch_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

void set_age(const std::string& path, int seconds_ago) {
  fs::last_write_time(path, fs::file_time_type::clock::now() - std::chrono::seconds(seconds_ago));
}

const std::string kExample = std::string(MASKLE_TEST_DATA) + "/examples/mh_neutral";

}  // namespace

// ---- JSON manifests --------------------------------------------------------------------------------

TEST(BatchManifestJson, ParsesEntriesAndResolvesRelativePaths) {
  const Manifest m = parse_manifest_json(R"({"characters": [
      {"name": "a", "face": "a/face.glb", "markers": "a/m.json", "output": "out/a.glb"},
      {"name": "b", "face": "/abs/face.glb", "markers": "b/m.json", "maskle": "rigs/x.glb", "output": "/o/b.gltf",
       "gold": "b/gold.glb"},
      {"name": "c", "face": "c.glb", "markers": "c.json", "maskle": null, "gold": null, "output": "c_out.glb"}]})",
                                         "dir/m.json", "dir");
  EXPECT_EQ(m.path, "dir/m.json") << "the manifest path is kept";
  ASSERT_EQ(m.entries.size(), 3u) << "one entry per character";
  EXPECT_EQ(m.entries[0].name, "a") << "the first entry's name";
  EXPECT_EQ(m.entries[0].face, "dir/a/face.glb") << "relative to the manifest's directory";
  EXPECT_EQ(m.entries[0].markers, "dir/a/m.json") << "markers resolved against the manifest's directory";
  EXPECT_EQ(m.entries[0].output, "dir/out/a.glb") << "output resolved against the manifest's directory";
  EXPECT_EQ(m.entries[0].maskle, "") << "absent: the default Maskle";
  EXPECT_EQ(m.entries[0].gold, "") << "absent: not scored";
  EXPECT_EQ(m.entries[1].face, "/abs/face.glb") << "absolute paths are kept";
  EXPECT_EQ(m.entries[1].maskle, "dir/rigs/x.glb") << "a named Maskle is resolved against the manifest's directory";
  EXPECT_EQ(m.entries[1].output, "/o/b.gltf") << "an absolute output is kept";
  EXPECT_EQ(m.entries[1].gold, "dir/b/gold.glb") << "gold resolved against the manifest's directory";
  EXPECT_EQ(m.entries[2].maskle, "") << "null optional fields are absent";
  EXPECT_EQ(m.entries[2].gold, "") << "a null gold is absent";

  const Manifest keep = parse_manifest_json(R"({"characters": [{"name": "a", "face": "f.glb", "markers": "m.json",
      "output": "o.glb"}]})",
                                            "m.json", "");
  EXPECT_EQ(keep.entries[0].face, "f.glb") << "an empty base directory keeps the paths";
  EXPECT_TRUE(parse_manifest_json(R"({"characters": []})", "m.json", "").entries.empty())
      << "an empty manifest is valid";
}

TEST(BatchManifestJson, ErrorsNameTheFileAndTheField) {
  struct Case {
    const char* text;
    const char* field;
  };
  const Case cases[] = {
      {R"({"characters": [)", ""},
      {R"([])", "characters"},
      {R"({})", "characters"},
      {R"({"characters": [], "version": 2})", "version"},
      {R"({"characters": {}})", "characters"},
      {R"({"characters": [3]})", "characters[0]"},
      {R"({"characters": [{"name": "a", "markers": "m.json", "output": "o.glb"}]})", "characters[0].face"},
      {R"({"characters": [{"name": "a", "face": 7, "markers": "m.json", "output": "o.glb"}]})", "characters[0].face"},
      {R"({"characters": [{"name": "a", "face": "f", "markers": "m", "output": "o", "colour": "red"}]})",
       "characters[0].colour"},
      {R"({"characters": [{"name": "a", "face": "f", "markers": "m", "output": ""}]})", "characters[0].output"},
      {R"({"characters": [{"name": 3, "face": "f", "markers": "m", "output": "o"}]})", "characters[0].name"},
      {R"({"characters": [{"face": "f1", "output": "a/x.glb"}, {"face": "f2", "output": "b/x.gltf"}]})",
       "characters[1].name"},
      {R"({"characters": [{"name": "a", "face": "f", "markers": "m", "output": "o", "gold": 1}]})",
       "characters[0].gold"},
      {R"({"characters": [{"name": "a", "face": "f1", "markers": "m", "output": "o1"},
                          {"name": "a", "face": "f2", "markers": "m", "output": "o2"}]})",
       "characters[1].name"},
      {R"({"characters": [{"name": "a", "face": "f1", "markers": "m", "output": "out/x.glb"},
                          {"name": "b", "face": "f2", "markers": "m", "output": "out/./x.glb"}]})",
       "characters[1].output"},
      {R"({"characters": [{"name": "a", "face": "f1", "markers": "m", "output": "o1.glb"},
                          {"name": "b", "face": "o1.glb", "markers": "m", "output": "o2.glb"}]})",
       "characters[1].face"},
  };
  for (const Case& c : cases) {
    const Error e = error_of([&] { parse_manifest_json(c.text, "bad.json", ""); });
    EXPECT_EQ(e.code(), ExitCode::input) << c.text;
    EXPECT_EQ(e.file(), "bad.json") << c.text;
    EXPECT_EQ(e.field(), c.field) << c.text << " -> " << e.message();
  }
}

// ---- CSV manifests ---------------------------------------------------------------------------------

TEST(BatchManifestCsv, ColumnsInAnyOrderQuotesAndOptionalCells) {
  const std::string text =
      "\xEF\xBB\xBF"
      "output,name,markers,face,gold,maskle\r\n"
      "out/a.glb,a,a.json,a.glb,,\r\n"
      "\"out/b, the second.glb\",\"b \"\"quoted\"\"\",b.json,/abs/b.glb,b_gold.glb,rig.glb\r\n"
      "\"out/c\n.glb\",c,c.json,c.glb,,\n"
      "\n";
  const Manifest m = parse_manifest_csv(text, "d/m.csv", "d");
  ASSERT_EQ(m.entries.size(), 3u) << "trailing blank lines are not rows";
  EXPECT_EQ(m.entries[0].name, "a") << "the byte order mark is not part of the first column";
  EXPECT_EQ(m.entries[0].face, "d/a.glb") << "face resolved against the manifest's directory";
  EXPECT_EQ(m.entries[0].output, "d/out/a.glb") << "output resolved against the manifest's directory";
  EXPECT_EQ(m.entries[0].gold, "") << "empty cells are absent optional values";
  EXPECT_EQ(m.entries[0].maskle, "") << "an empty maskle cell is the default Maskle";
  EXPECT_EQ(m.entries[1].name, "b \"quoted\"") << "doubled quotes inside quotes";
  EXPECT_EQ(m.entries[1].output, "d/out/b, the second.glb") << "a comma inside quotes";
  EXPECT_EQ(m.entries[1].face, "/abs/b.glb") << "an absolute face is kept";
  EXPECT_EQ(m.entries[1].gold, "d/b_gold.glb") << "gold resolved against the manifest's directory";
  EXPECT_EQ(m.entries[1].maskle, "d/rig.glb") << "a named Maskle is resolved against the manifest's directory";
  EXPECT_EQ(m.entries[2].output, "d/out/c\n.glb") << "a newline inside quotes";

  const Manifest minimal = parse_manifest_csv("name,face,markers,output\nx,f.glb,m.json,o.glb", "m.csv", "");
  ASSERT_EQ(minimal.entries.size(), 1u) << "the optional columns may be left out; no final newline needed";
  EXPECT_EQ(minimal.entries[0].face, "f.glb") << "no base directory keeps the path";
}

TEST(BatchManifest, MarkersMayBeLeftOut) {
  const Manifest j = parse_manifest_json(
      R"({"characters": [{"name": "a", "face": "f.glb", "output": "o.glb"}, {"name": "b", "face": "g.glb",
          "markers": "m.json", "output": "p.glb"}]})",
      "m.json", "");
  ASSERT_EQ(j.entries.size(), 2u) << "both JSON entries parsed";
  EXPECT_EQ(j.entries[0].markers, "") << "a JSON entry without the markers key: found automatically";
  EXPECT_EQ(j.entries[1].markers, "m.json") << "given markers kept";
  const Manifest c = parse_manifest_csv("name,face,markers,output\na,f.glb,,o.glb\n", "m.csv", "");
  ASSERT_EQ(c.entries.size(), 1u) << "the CSV row parsed";
  EXPECT_EQ(c.entries[0].markers, "") << "an empty markers cell: found automatically";
  const Manifest n = parse_manifest_csv("name,face,output\na,f.glb,o.glb\n", "n.csv", "");
  ASSERT_EQ(n.entries.size(), 1u) << "a CSV without a markers column parsed";
  EXPECT_EQ(n.entries[0].markers, "") << "no markers column: found automatically";
}

TEST(BatchManifest, ANameLeftOutIsTheOutputsFileStem) {
  const Manifest c = parse_manifest_csv("face,output\nf.glb,out/alice.glb\ng.glb,out/bob.gltf\n", "m.csv", "d");
  ASSERT_EQ(c.entries.size(), 2u) << "a CSV without a name column parsed";
  EXPECT_EQ(c.entries[0].name, "alice") << "no name column: the output's stem";
  EXPECT_EQ(c.entries[1].name, "bob") << "the stem of a .gltf output";
  EXPECT_EQ(c.entries[0].output, "d/out/alice.glb") << "the output is still resolved";
  const Manifest e = parse_manifest_csv("name,face,output\n,f.glb,out/carol.glb\ndan,g.glb,out/x.glb\n", "m.csv", "");
  EXPECT_EQ(e.entries[0].name, "carol") << "an empty name cell: the output's stem";
  EXPECT_EQ(e.entries[1].name, "dan") << "a given name is kept";
  const Manifest j = parse_manifest_json(
      R"({"characters": [{"face": "f.glb", "output": "o/erin.glb"}, {"name": null, "face": "g.glb",
          "output": "o/frank.glb"}]})",
      "m.json", "");
  EXPECT_EQ(j.entries[0].name, "erin") << "a JSON entry without a name: the output's stem";
  EXPECT_EQ(j.entries[1].name, "frank") << "a null name: the output's stem";
  const Error dup = error_of([] { parse_manifest_csv("face,output\nf.glb,a/x.glb\ng.glb,b/x.glb\n", "m.csv", ""); });
  EXPECT_EQ(dup.field(), "line 3: name") << "two outputs with one stem are two entries with one name";
  EXPECT_NE(dup.message().find("file stem"), std::string::npos)
      << "says the name came from the output: " << dup.message();
  const Error clash =
      error_of([] { parse_manifest_csv("name,face,output\nx,f.glb,a.glb\n,g.glb,b/x.glb\n", "m.csv", ""); });
  EXPECT_EQ(clash.field(), "line 3: name") << "a stem that is another entry's given name";
}

TEST(BatchManifestCsv, ErrorsNameTheLineAndTheColumn) {
  struct Case {
    const char* text;
    const char* field;
  };
  const Case cases[] = {
      {"", "line 1"},
      {"name,face,markers,output,colour\n", "line 1"},
      {"name,face,markers,output,face\n", "line 1"},
      {"name,face,markers\nx,f,m\n", "line 1"},    // no output column
      {"name,markers,output\nx,m,o\n", "line 1"},  // no face column
      {"name,face,markers,output\nx,f,m,o\ny,f,m\n", "line 3"},
      {"name,face,markers,output\nx,f,m,o\ny,,m,o2\n", "line 3: face"},
      {"name,face,markers,output\nx,\"f\nf\",m,o\ny,,m,o2\n", "line 4: face"},  // line numbers count quoted newlines
      {"name,face,markers,output\nx,f,m,\"o\n", "line 2"},
      {"name,face,markers,output\nx,f,m,o\ny,f2,m,o\n", "line 3: output"},
  };
  for (const Case& c : cases) {
    const Error e = error_of([&] { parse_manifest_csv(c.text, "bad.csv", ""); });
    EXPECT_EQ(e.code(), ExitCode::input) << c.text;
    EXPECT_EQ(e.file(), "bad.csv") << c.text;
    EXPECT_EQ(e.field(), c.field) << c.text << " -> " << e.message();
  }
}

TEST(BatchManifest, LoadPicksTheFormatByExtensionAndResolvesAgainstItsDirectory) {
  const std::string d = tmp_dir("load");
  fs::create_directories(d + "/sub");
  write_text(d + "/sub/m.csv", "name,face,markers,output\nx,f.glb,m.json,o.glb\n");
  write_text(d + "/sub/m.json",
             R"({"characters": [{"name": "y", "face": "f.glb", "markers": "m.json", "output": "o.glb"}]})");
  const Manifest csv = load_manifest(d + "/sub/m.csv");
  ASSERT_EQ(csv.entries.size(), 1u) << "the CSV manifest has one entry";
  EXPECT_EQ(csv.entries[0].name, "x") << "the CSV entry's name";
  EXPECT_EQ(csv.entries[0].face, d + "/sub/f.glb") << "the CSV face resolved against the manifest's own directory";
  const Manifest js = load_manifest(d + "/sub/m.json");
  ASSERT_EQ(js.entries.size(), 1u) << "the JSON manifest has one entry";
  EXPECT_EQ(js.entries[0].output, d + "/sub/o.glb") << "the JSON output resolved against the manifest's own directory";
  const Error missing = error_of([&] { load_manifest(d + "/nope.json"); });
  EXPECT_EQ(missing.code(), ExitCode::input) << "a missing manifest is an input error";
  EXPECT_EQ(missing.file(), d + "/nope.json") << "the error names the missing manifest";
  write_text(d + "/sub/wrong.csv", R"({"characters": []})");
  EXPECT_EQ(error_of([&] { load_manifest(d + "/sub/wrong.csv"); }).field(), "line 1") << ".csv is read as CSV";
}

// ---- shards ----------------------------------------------------------------------------------------

TEST(BatchShard, ShardsAreDisjointAndCoverTheManifest) {
  for (size_t n = 0; n <= 40; ++n) {
    for (int count = 1; count <= 13; ++count) {
      std::vector<int> owner(n, 0);
      size_t smallest = n, largest = 0;
      for (int i = 1; i <= count; ++i) {
        const std::vector<size_t> k = shard_indices(n, Shard{i, count});
        EXPECT_TRUE(std::is_sorted(k.begin(), k.end())) << "n=" << n << " shard " << i << "/" << count;
        for (size_t x : k) {
          ASSERT_LT(x, n) << "shard " << i << "/" << count;
          EXPECT_EQ(owner[x], 0) << "entry " << x << " of " << n << " is in shards " << owner[x] << " and " << i
                                 << " of " << count;
          owner[x] = i;
          EXPECT_EQ(int(x % size_t(count)), i - 1) << "the documented rule: index % N == i - 1";
        }
        smallest = std::min(smallest, k.size());
        largest = std::max(largest, k.size());
      }
      for (size_t x = 0; x < n; ++x)
        EXPECT_NE(owner[x], 0) << "entry " << x << " of " << n << " in no shard of " << count;
      EXPECT_LE(largest - std::min(smallest, largest), 1u) << "balanced: n=" << n << " N=" << count;
    }
  }
  EXPECT_EQ(shard_indices(5, Shard{1, 1}), (std::vector<size_t>{0, 1, 2, 3, 4})) << "1/1 is the whole manifest";
  EXPECT_EQ(shard_indices(7, Shard{2, 3}), (std::vector<size_t>{1, 4}))
      << "shard 2/3 of 7: every third entry from the second";
  EXPECT_TRUE(shard_indices(2, Shard{3, 4}).empty()) << "more shards than entries: some are empty";
}

TEST(BatchShard, ParseShard) {
  const Shard a = parse_shard("3/4");
  EXPECT_EQ(a.index, 3) << "the shard index";
  EXPECT_EQ(a.count, 4) << "the shard count";
  EXPECT_EQ(parse_shard("1/1").count, 1) << "1/1 parses";
  EXPECT_EQ(parse_shard("100/100").index, 100) << "large i/N parse";
  for (const char* bad : {"", "1", "0/3", "4/3", "1/0", "-1/2", "a/b", "1/2x", "1/2/3", "1//2", "/2", "2/"}) {
    const Error e = error_of([&] { parse_shard(bad); });
    EXPECT_EQ(e.code(), ExitCode::usage) << "'" << bad << "'";
    EXPECT_EQ(e.field(), "--shard") << "'" << bad << "'";
  }
}

// ---- skip-existing ---------------------------------------------------------------------------------

TEST(BatchSkipExisting, OutputUpToDateOnlyWhenNewerThanEveryInput) {
  const std::string d = tmp_dir("uptodate");
  const std::string in1 = d + "/face.glb", in2 = d + "/markers.json", out = d + "/out.glb";
  write_text(in1, "f");
  write_text(in2, "m");
  EXPECT_FALSE(output_up_to_date(out, {in1, in2})) << "no output yet";
  write_text(out, "o");
  set_age(in1, 100);
  set_age(in2, 50);
  set_age(out, 10);
  EXPECT_TRUE(output_up_to_date(out, {in1, in2})) << "an output newer than every input is up to date";
  EXPECT_TRUE(output_up_to_date(out, {in1, "", in2})) << "empty inputs (no gold) are ignored";
  set_age(in2, 5);
  EXPECT_FALSE(output_up_to_date(out, {in1, in2})) << "an input changed after the output";
  fs::last_write_time(in2, fs::last_write_time(out));
  EXPECT_FALSE(output_up_to_date(out, {in1, in2})) << "equal times are not 'newer'";
  set_age(in2, 50);
  EXPECT_FALSE(output_up_to_date(out, {in1, in2, d + "/gone.glb"})) << "a missing input: run and report it";
  EXPECT_FALSE(output_up_to_date(d, {in1})) << "a directory is not an output";
}

// ---- exit codes ------------------------------------------------------------------------------------

TEST(BatchExitCode, FailedBeatsGateBeatsOk) {
  BatchSummary s;
  EXPECT_EQ(batch_exit_code(s), 0) << "an empty shard is fine";
  BatchItem ok;
  ok.status = BatchStatus::ok;
  BatchItem skipped;
  skipped.status = BatchStatus::skipped;
  s.items = {ok, skipped};
  EXPECT_EQ(batch_exit_code(s), 0) << "ok and skipped characters give exit 0";
  s.items[1].gate_exceeded = true;
  EXPECT_EQ(batch_exit_code(s), int(ExitCode::gate)) << "a skipped character is still gated";
  BatchItem failed;
  failed.status = BatchStatus::failed;
  s.items.push_back(failed);
  EXPECT_EQ(batch_exit_code(s), int(ExitCode::batch)) << "a failed character gives the batch exit code, over the gate";
  s.items = {ok};
  s.missing = {3};
  EXPECT_EQ(batch_exit_code(s), int(ExitCode::batch)) << "a merged summary with entries no shard ran";
  EXPECT_NE(int(ExitCode::batch), int(ExitCode::usage)) << "the batch exit code is distinct from the usage one";
}

// ---- the summary JSON ------------------------------------------------------------------------------

namespace {

BatchItem item(size_t index, const std::string& name, BatchStatus status) {
  BatchItem i;
  i.index = index;
  i.entry = {name, "f/" + name + ".glb", "m/" + name + ".json", "rig.glb", "out/" + name + ".glb", ""};
  i.status = status;
  return i;
}

BatchSummary sample_summary() {
  BatchSummary s;
  s.manifest = "chars/manifest.json";
  s.manifest_entries = 6;
  s.shard = "2/3";
  s.method = "paper";
  s.jobs = 3;
  s.max_mean = 2.5;
  s.max_mm = 0.75;
  s.wall_seconds = 12.25;
  BatchItem a = item(1, "alice", BatchStatus::ok);
  a.vertices = 4491;
  a.stages = {{"load", 0.125}, {"registration", 1.5}, {"compare", 0.0625}};
  a.total_seconds = 1.6875;
  a.entry.gold = "g/alice.glb";
  a.has_score = true;
  a.score = {3.125, 0.5, 0.75, 0.96875, 1666, {0.875, 2.25, 4.5, 0.375, 1.0, 2.0}};
  a.gate_exceeded = true;
  a.reason = "facial mean 3.12% exceeds --max-mean 2.50%";
  a.warnings = {"shrink: stopped at the iteration bound", "second \"quoted\" warning"};
  BatchItem b = item(4, "bob", BatchStatus::failed);
  b.reason = "f/bob.glb: cannot open: No such file or directory";
  b.exit_code = 2;
  BatchItem c = item(7, "carol", BatchStatus::skipped);
  c.reason = "output newer than its inputs";
  s.items = {a, b, c};
  return s;
}

}  // namespace

TEST(BatchSummaryJson, RoundTripsEveryField) {
  const BatchSummary s = sample_summary();
  const std::string text = summary_to_json(s);
  const BatchSummary r = parse_summary(text, "s.json");
  EXPECT_EQ(r.manifest, s.manifest) << "manifest survives the round trip";
  EXPECT_EQ(r.manifest_entries, s.manifest_entries) << "manifest_entries survives the round trip";
  EXPECT_EQ(r.shard, s.shard) << "shard survives the round trip";
  EXPECT_EQ(r.method, s.method) << "method survives the round trip";
  EXPECT_EQ(r.jobs, s.jobs) << "jobs survives the round trip";
  EXPECT_DOUBLE_EQ(r.max_mean, s.max_mean) << "max_mean survives the round trip";
  EXPECT_DOUBLE_EQ(r.max_mm, s.max_mm) << "max_mm survives the round trip";
  EXPECT_DOUBLE_EQ(r.wall_seconds, s.wall_seconds) << "wall_seconds survives the round trip";
  ASSERT_EQ(r.items.size(), s.items.size()) << "every item survives the round trip";
  for (size_t k = 0; k < s.items.size(); ++k) {
    const BatchItem &x = s.items[k], &y = r.items[k];
    EXPECT_EQ(y.index, x.index) << k;
    EXPECT_EQ(y.entry.name, x.entry.name) << k;
    EXPECT_EQ(y.entry.face, x.entry.face) << k;
    EXPECT_EQ(y.entry.markers, x.entry.markers) << k;
    EXPECT_EQ(y.entry.maskle, x.entry.maskle) << k;
    EXPECT_EQ(y.entry.output, x.entry.output) << k;
    EXPECT_EQ(y.entry.gold, x.entry.gold) << k;
    EXPECT_EQ(y.status, x.status) << k;
    EXPECT_EQ(y.reason, x.reason) << k;
    EXPECT_EQ(y.exit_code, x.exit_code) << k;
    EXPECT_EQ(y.vertices, x.vertices) << k;
    EXPECT_EQ(y.stages, x.stages) << k;
    EXPECT_DOUBLE_EQ(y.total_seconds, x.total_seconds) << k;
    EXPECT_EQ(y.has_score, x.has_score) << k;
    EXPECT_DOUBLE_EQ(y.score.case_mean, x.score.case_mean) << k;
    EXPECT_DOUBLE_EQ(y.score.rest, x.score.rest) << k;
    EXPECT_DOUBLE_EQ(y.score.max_abs_diff, x.score.max_abs_diff) << k;
    EXPECT_DOUBLE_EQ(y.score.dominant_agreement, x.score.dominant_agreement) << k;
    EXPECT_EQ(y.score.scored_vertices, x.score.scored_vertices) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.mean_mm, x.score.deformation.mean_mm) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.p95_mm, x.score.deformation.p95_mm) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.max_mm, x.score.deformation.max_mm) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.mean_pct, x.score.deformation.mean_pct) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.p95_pct, x.score.deformation.p95_pct) << k;
    EXPECT_DOUBLE_EQ(y.score.deformation.max_pct, x.score.deformation.max_pct) << k;
    EXPECT_EQ(y.gate_exceeded, x.gate_exceeded) << k;
    EXPECT_EQ(y.warnings, x.warnings) << k;
  }
  EXPECT_EQ(summary_to_json(r), text) << "to JSON, back and to JSON again gives the same text";

  BatchSummary nogate = s;
  nogate.max_mean = -1.0;
  nogate.max_mm = -1.0;
  EXPECT_LT(parse_summary(summary_to_json(nogate), "s.json").max_mean, 0.0) << "no gate survives the round trip";
  EXPECT_LT(parse_summary(summary_to_json(nogate), "s.json").max_mm, 0.0) << "no mm gate survives the round trip";
}

TEST(BatchSummaryJson, CarriesTotalsAndTheExitCode) {
  const nlohmann::json doc = nlohmann::json::parse(summary_to_json(sample_summary()));
  EXPECT_EQ(doc["totals"]["characters"], 3) << "totals count every character";
  EXPECT_EQ(doc["totals"]["ok"], 1) << "totals count the ok characters";
  EXPECT_EQ(doc["totals"]["failed"], 1) << "totals count the failed characters";
  EXPECT_EQ(doc["totals"]["skipped"], 1) << "totals count the skipped characters";
  EXPECT_EQ(doc["totals"]["gate_exceeded"], 1) << "totals count the gated characters";
  EXPECT_EQ(doc["exit_code"], int(ExitCode::batch)) << "the summary carries the batch exit code";
  EXPECT_EQ(doc["characters"][0]["status"], "ok") << "a character's status as text";
  EXPECT_EQ(doc["characters"][0]["score"]["case_mean"], 3.125) << "a scored character's facial mean";
  EXPECT_EQ(doc["characters"][0]["score"]["deformation"]["mean_mm"], 0.875) << "a scored character's deformation";
  EXPECT_EQ(doc["max_mm"], 0.75) << "the summary carries the --max-mm gate";
  EXPECT_TRUE(doc["characters"][1]["score"].is_null()) << "unscored";
  EXPECT_TRUE(doc["characters"][1]["gold"].is_null()) << "no gold";
  EXPECT_EQ(doc["characters"][2]["status"], "skipped") << "a skipped character's status as text";
}

TEST(BatchSummaryJson, ParseErrorsNameTheField) {
  const Error syntax = error_of([] { parse_summary("{", "s.json"); });
  EXPECT_EQ(syntax.code(), ExitCode::input) << "invalid JSON is an input error";
  EXPECT_EQ(syntax.file(), "s.json") << "the error names the summary file";
  nlohmann::json doc = nlohmann::json::parse(summary_to_json(sample_summary()));
  nlohmann::json no_shard = doc;
  no_shard.erase("shard");
  EXPECT_EQ(error_of([&] { parse_summary(no_shard.dump(), "s.json"); }).field(), "shard")
      << "a missing top-level field is named";
  nlohmann::json bad_status = doc;
  bad_status["characters"][1]["status"] = "exploded";
  EXPECT_EQ(error_of([&] { parse_summary(bad_status.dump(), "s.json"); }).field(), "characters[1].status")
      << "an unknown status is named with its character";
  nlohmann::json bad_type = doc;
  bad_type["characters"][2]["index"] = "seven";
  const Error t = error_of([&] { parse_summary(bad_type.dump(), "s.json"); });
  EXPECT_EQ(t.field(), "characters[2].index") << "a wrong type is named with its character";
  EXPECT_EQ(t.code(), ExitCode::input) << "a wrong type is an input error";
  nlohmann::json no_score_field = doc;
  no_score_field["characters"][0]["score"].erase("rest");
  EXPECT_EQ(error_of([&] { parse_summary(no_score_field.dump(), "s.json"); }).field(), "characters[0].score.rest")
      << "a missing score field is named with its path";
}

// ---- the gate --------------------------------------------------------------------------------------

TEST(BatchGate, AMergeJudgesTheItemsByItsOwnGate) {
  BatchSummary s = sample_summary();  // max_mean 2.5: alice (3.125 %) exceeds it
  BatchItem skipped = item(9, "dave", BatchStatus::skipped);
  skipped.reason = "output newer than its inputs";
  skipped.has_score = true;
  skipped.score.case_mean = 1.0;
  s.items.push_back(skipped);
  ASSERT_EQ(batch_exit_code(s), int(ExitCode::batch)) << "bob failed";
  s.items.erase(s.items.begin() + 1);  // without bob: the gate decides
  ASSERT_EQ(batch_exit_code(s), int(ExitCode::gate)) << "alice exceeds 2.5 %";

  apply_gate(s, Gates{5.0});
  EXPECT_DOUBLE_EQ(s.max_mean, 5.0) << "the summary records the new gate";
  EXPECT_FALSE(s.items[0].gate_exceeded) << "3.125 % is under 5 %";
  EXPECT_EQ(s.items[0].reason, "") << "the old gate's message is taken out of the reason";
  EXPECT_EQ(batch_exit_code(s), 0) << "nothing exceeds the new gate";

  apply_gate(s, Gates{0.5});
  EXPECT_TRUE(s.items[0].gate_exceeded) << "3.125 % exceeds 0.5 %";
  EXPECT_EQ(s.items[0].reason, "facial mean 3.12% exceeds --max-mean 0.50%") << "the new gate's message";
  EXPECT_TRUE(s.items[2].gate_exceeded) << "a skipped character is judged from its score";
  EXPECT_EQ(s.items[2].reason, "output newer than its inputs; facial mean 1.00% exceeds --max-mean 0.50%")
      << "the gate's message follows the skip reason";
  EXPECT_FALSE(s.items[1].gate_exceeded) << "carol has no score";
  EXPECT_EQ(batch_exit_code(s), int(ExitCode::gate)) << "the new gate is exceeded";

  apply_gate(s, Gates{2.0});
  EXPECT_EQ(s.items[2].reason, "output newer than its inputs") << "only the gate's part of the reason goes";
  EXPECT_FALSE(s.items[2].gate_exceeded) << "1 % is under 2 %";
  apply_gate(s, Gates{});
  EXPECT_LT(s.max_mean, 0.0) << "no gate";
  EXPECT_FALSE(s.items[0].gate_exceeded) << "without a gate nothing exceeds";
  EXPECT_EQ(s.items[0].reason, "") << "without a gate no gate message";
  EXPECT_EQ(batch_exit_code(s), 0) << "ok without a gate";

  // Both gates: each exceeded gate adds its message; re-judging takes out exactly those.
  s.items[2].score.deformation.mean_mm = 0.25;
  apply_gate(s, Gates{0.5, 0.1});
  EXPECT_DOUBLE_EQ(s.max_mm, 0.1) << "the summary records the deformation gate";
  EXPECT_EQ(s.items[2].reason,
            "output newer than its inputs; facial mean 1.00% exceeds --max-mean 0.50%; deformation mean 0.250 mm "
            "exceeds --max-mm 0.100 mm")
      << "both gates' messages, mean first";
  apply_gate(s, Gates{-1.0, 0.2});
  EXPECT_TRUE(s.items[2].gate_exceeded) << "0.25 mm exceeds 0.2 mm";
  EXPECT_EQ(s.items[2].reason, "output newer than its inputs; deformation mean 0.250 mm exceeds --max-mm 0.200 mm")
      << "the mean gate's message goes with the mean gate, the mm gate's is the new one";
  apply_gate(s, Gates{-1.0, 0.3});
  EXPECT_FALSE(s.items[2].gate_exceeded) << "0.25 mm is under 0.3 mm";
  EXPECT_EQ(s.items[2].reason, "output newer than its inputs") << "no gate message is left";
}

// ---- merging shard summaries -----------------------------------------------------------------------

namespace {

BatchSummary shard_summary(int i, int count, size_t n, double wall) {
  BatchSummary s;
  s.manifest = "m.json";
  s.manifest_entries = n;
  s.shard = std::to_string(i) + "/" + std::to_string(count);
  s.jobs = 2;
  s.wall_seconds = wall;
  for (size_t k : shard_indices(n, Shard{i, count}))
    s.items.push_back(item(k, "c" + std::to_string(k), k == 4 ? BatchStatus::failed : BatchStatus::ok));
  return s;
}

}  // namespace

TEST(BatchMerge, MergesShardsIntoManifestOrder) {
  const size_t n = 10;
  // Given in an order other than the shards', as a farm may deliver them.
  const std::vector<BatchSummary> parts = {shard_summary(3, 3, n, 4.0), shard_summary(1, 3, n, 9.0),
                                           shard_summary(2, 3, n, 6.0)};
  const BatchSummary m = merge_summaries(parts, {"s3.json", "s1.json", "s2.json"});
  EXPECT_EQ(m.shard, "merged") << "the merged summary's shard";
  EXPECT_EQ(m.manifest, "m.json") << "the manifest of the shards";
  EXPECT_EQ(m.manifest_entries, n) << "the manifest's entry count";
  EXPECT_DOUBLE_EQ(m.wall_seconds, 9.0) << "the longest shard";
  ASSERT_EQ(m.items.size(), n) << "every entry of the manifest is merged";
  for (size_t k = 0; k < n; ++k) {
    EXPECT_EQ(m.items[k].index, k) << "items in manifest index order";
    EXPECT_EQ(m.items[k].entry.name, "c" + std::to_string(k)) << "each item is its own entry";
  }
  EXPECT_TRUE(m.missing.empty()) << "no entry is missing when every shard reported";
  EXPECT_EQ(batch_exit_code(m), int(ExitCode::batch)) << "entry 4 failed in shard 2";
  const BatchSummary again = parse_summary(summary_to_json(m), "merged.json");
  EXPECT_EQ(again.shard, "merged") << "a merged summary reads back";
  EXPECT_EQ(again.items.size(), n) << "every item reads back";
}

TEST(BatchMerge, ReportsMissingEntries) {
  const BatchSummary m = merge_summaries({shard_summary(1, 3, 10, 1.0), shard_summary(3, 3, 10, 1.0)}, {"a", "b"});
  EXPECT_EQ(m.missing, (std::vector<size_t>{1, 4, 7})) << "shard 2/3 never reported";
  EXPECT_EQ(m.items.size(), 7u) << "the items of the two shards that reported";
  EXPECT_EQ(batch_exit_code(m), int(ExitCode::batch)) << "missing entries give the batch exit code";
  const nlohmann::json doc = nlohmann::json::parse(summary_to_json(m));
  EXPECT_EQ(doc["totals"]["missing"], 3) << "totals count the missing entries";
  EXPECT_EQ(doc["missing"], nlohmann::json::parse("[1, 4, 7]")) << "the summary lists the missing indices";
}

TEST(BatchMerge, RejectsDuplicatesAndOtherManifests) {
  const BatchSummary s1 = shard_summary(1, 2, 6, 1.0), s2 = shard_summary(2, 2, 6, 1.0);
  const Error dup = error_of([&] { merge_summaries({s1, s2, s1}, {"a.json", "b.json", "c.json"}); });
  EXPECT_EQ(dup.code(), ExitCode::input) << "a repeated entry is an input error";
  EXPECT_EQ(dup.file(), "c.json") << "the summary that repeats an entry";
  EXPECT_NE(dup.message().find("a.json"), std::string::npos) << "names where it was first: " << dup.message();

  const BatchSummary overlap = shard_summary(1, 3, 6, 1.0);  // entries 0 and 3: 0 is also in 1/2
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, overlap}, {"a.json", "b.json"});
            }).file(),
            "b.json")
      << "an overlapping shard is named";

  BatchSummary other = s2;
  other.manifest = "other.json";
  const Error m = error_of([&] { merge_summaries({s1, other}, {"a.json", "b.json"}); });
  EXPECT_EQ(m.file(), "b.json") << "the summary of another manifest is named";
  EXPECT_EQ(m.field(), "manifest") << "another manifest is reported on the manifest field";
  BatchSummary longer = s2;
  longer.manifest_entries = 7;
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, longer}, {"a.json", "b.json"});
            }).field(),
            "manifest")
      << "another entry count is another manifest";
  BatchSummary gated = s2;
  gated.max_mean = 1.0;
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, gated}, {"a.json", "b.json"});
            }).field(),
            "max_mean")
      << "another --max-mean is rejected";
  BatchSummary mm_gated = s2;
  mm_gated.max_mm = 1.0;
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, mm_gated}, {"a.json", "b.json"});
            }).field(),
            "max_mm")
      << "another --max-mm is rejected";
  BatchSummary paper = s2;
  paper.method = "paper";
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, paper}, {"a.json", "b.json"});
            }).field(),
            "method")
      << "another --method is rejected";
  BatchSummary outside = s2;
  outside.items.push_back(item(9, "ghost", BatchStatus::ok));
  EXPECT_EQ(error_of([&] {
              merge_summaries({s1, outside}, {"a.json", "b.json"});
            }).field(),
            "characters")
      << "an index outside the manifest is rejected";
}

// ---- the runner, on failures that need no fit ------------------------------------------------------

TEST(BatchRun, EveryCharacterGetsAStatusAndNoFailureStopsTheOthers) {
  const std::string d = tmp_dir("run");
  write_text(d + "/not_a_maskle.glb", "not a glTF");
  write_text(d + "/existing.glb", "rigged earlier");  // newer than the example inputs
  set_age(d + "/not_a_maskle.glb", 100);
  Manifest m;
  m.path = d + "/m.json";
  m.entries = {
      {"no_face", d + "/missing.glb", kExample + "/markers.json", "", d + "/o1.glb", ""},
      {"bad_maskle_1", kExample + "/face.glb", kExample + "/markers.json", d + "/not_a_maskle.glb", d + "/o2.glb", ""},
      {"bad_maskle_2", kExample + "/face.glb", kExample + "/markers.json", d + "/not_a_maskle.glb", d + "/o3.glb", ""},
      {"up_to_date", kExample + "/face.glb", kExample + "/markers.json", d + "/not_a_maskle.glb", d + "/existing.glb",
       ""},
      {"no_markers", kExample + "/face.glb", d + "/missing.json", "", d + "/o5.glb", ""},
  };
  BatchOptions o;
  o.jobs = 3;
  o.skip_existing = true;
  int default_calls = 0;
  o.default_maskle = [&]() {
    ++default_calls;
    return std::string(MASKLE_TEST_DATA) + "/maskles/default.glb";
  };
  std::vector<size_t> done_counts;
  size_t last_failed = 0;
  o.on_finished = [&](const BatchItem& i, size_t done, size_t failed, size_t total) {
    EXPECT_EQ(total, 5u) << i.entry.name;
    done_counts.push_back(done);
    last_failed = failed;
  };
  const BatchSummary s = run_batch(m, o);
  EXPECT_EQ(default_calls, 1) << "the default Maskle is resolved once";
  ASSERT_EQ(s.items.size(), 5u) << "one item per entry";
  for (size_t k = 0; k < 5; ++k) EXPECT_EQ(s.items[k].index, k) << "items in manifest order";
  EXPECT_EQ(s.items[0].status, BatchStatus::failed) << "a missing face fails";
  EXPECT_EQ(s.items[0].exit_code, int(ExitCode::input)) << "a missing face is an input error";
  EXPECT_NE(s.items[0].reason.find("missing.glb"), std::string::npos) << s.items[0].reason;
  EXPECT_EQ(s.items[0].entry.maskle, std::string(MASKLE_TEST_DATA) + "/maskles/default.glb") << "the Maskle used";
  EXPECT_EQ(s.items[1].status, BatchStatus::failed) << "an unreadable Maskle fails";
  EXPECT_EQ(s.items[1].exit_code, int(ExitCode::input)) << "an unreadable Maskle is an input error";
  EXPECT_NE(s.items[1].reason.find("not_a_maskle.glb"), std::string::npos) << s.items[1].reason;
  EXPECT_EQ(s.items[2].reason, s.items[1].reason) << "one Maskle, loaded once, one reason";
  EXPECT_EQ(s.items[3].status, BatchStatus::skipped) << "up to date: not even its Maskle is needed";
  EXPECT_EQ(s.items[4].status, BatchStatus::failed) << "missing markers fail";
  EXPECT_NE(s.items[4].reason.find("missing.json"), std::string::npos) << s.items[4].reason;
  for (const BatchItem& i : s.items) EXPECT_EQ(i.reason.find('\n'), std::string::npos) << "one line: " << i.reason;
  EXPECT_EQ(done_counts, (std::vector<size_t>{1, 2, 3, 4, 5})) << "progress is serialised";
  EXPECT_EQ(last_failed, 4u) << "four of the five characters failed";
  EXPECT_EQ(s.jobs, 3) << "the summary records the jobs";
  EXPECT_EQ(s.shard, "1/1") << "no --shard is shard 1/1";
  EXPECT_EQ(batch_exit_code(s), int(ExitCode::batch)) << "any failure gives the batch exit code";
  for (const char* out : {"/o1.glb", "/o2.glb", "/o3.glb", "/o5.glb"}) EXPECT_FALSE(fs::exists(d + out)) << out;
  EXPECT_EQ(read_file(d + "/existing.glb"), "rigged earlier") << "a skipped output is not touched";
}

TEST(BatchRun, ShardRunsOnlyItsEntriesAndCancelStopsNewOnes) {
  const std::string d = tmp_dir("cancel");
  Manifest m;
  m.path = d + "/m.json";
  for (int k = 0; k < 7; ++k) {
    const std::string n = std::to_string(k);
    m.entries.push_back({"c" + n, d + "/f" + n + ".glb", d + "/m.json", d + "/rig.glb", d + "/o" + n + ".glb", ""});
  }
  BatchOptions o;
  o.jobs = 1;
  o.shard = Shard{2, 3};
  const BatchSummary s = run_batch(m, o);
  ASSERT_EQ(s.items.size(), 2u) << "shard 2/3 of 7 entries has two";
  EXPECT_EQ(s.items[0].index, 1u) << "shard 2/3's first entry is index 1";
  EXPECT_EQ(s.items[1].index, 4u) << "shard 2/3's second entry is index 4";
  EXPECT_EQ(s.shard, "2/3") << "the summary records the shard";
  EXPECT_EQ(s.manifest_entries, 7u) << "the summary records the whole manifest's size";

  std::atomic<bool> cancel{false};
  o.shard = Shard{};
  o.cancel = &cancel;
  o.on_finished = [&](const BatchItem&, size_t, size_t, size_t) { cancel = true; };
  const BatchSummary c = run_batch(m, o);
  ASSERT_EQ(c.items.size(), 7u) << "every entry is recorded, run or not";
  EXPECT_EQ(c.items[0].exit_code, int(ExitCode::input)) << "the first ran (and failed on its missing Maskle)";
  for (size_t k = 1; k < 7; ++k) {
    EXPECT_EQ(c.items[k].status, BatchStatus::failed) << k;
    EXPECT_EQ(c.items[k].reason, "not run: the batch was interrupted") << k;
  }
}
