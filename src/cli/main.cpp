// maskle: the command line. A thin layer over the core library: parse flags into options, call the
// library, print, and map failures to the documented exit codes (docs/cli.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <sys/stat.h>
#include <unistd.h>

#include <glm/geometric.hpp>

#include "cli.h"
#include "maskle/error.h"
#include "maskle/file_util.h"

namespace maskle::cli {

std::string program_path;

static bool exists(const std::string& p) { return access(p.c_str(), R_OK) == 0; }

std::string default_maskle_path(const std::string& file) {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("MASKLE_MASKLES")) candidates.push_back(std::string(env) + "/" + file);
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  std::string exe = n > 0 ? std::string(buf, size_t(n)) : program_path;
  std::string dir = exe.find('/') != std::string::npos ? exe.substr(0, exe.find_last_of('/')) : ".";
  candidates.push_back(dir + "/maskles/" + file);
  candidates.push_back(dir + "/../share/maskle/maskles/" + file);
#ifdef MASKLE_SOURCE_MASKLES
  candidates.push_back(std::string(MASKLE_SOURCE_MASKLES) + "/" + file);
#endif
  for (const std::string& c : candidates)
    if (exists(c)) return c;
  throw input_error(file, "",
                    "the bundled Maskle was not found (looked in $MASKLE_MASKLES, next to the binary, "
                    "../share/maskle/maskles); pass --maskle FILE");
}

Progress terminal_progress(bool enabled) {
  if (!enabled || !isatty(fileno(stderr))) return {};
  return [](const std::string& stage, double fraction) {
    if (fraction >= 1.0)
      std::fprintf(stderr, "\r\033[K");
    else
      std::fprintf(stderr, "\r\033[K%s ...", stage.c_str());
    std::fflush(stderr);
  };
}

void print_stages(const std::vector<StageReport>& stages) {
  for (const StageReport& s : stages) {
    std::string line = s.name + ":";
    for (size_t i = 0; i < s.counts.size(); ++i) {
      char num[64];
      double v = s.counts[i].second;
      if (v == double(int64_t(v)))
        std::snprintf(num, sizeof num, "%lld", (long long)v);
      else
        std::snprintf(num, sizeof num, "%.4g", v);
      line += (i ? ", " : " ") + s.counts[i].first + "=" + num;
    }
    char t[32];
    std::snprintf(t, sizeof t, " (%.3f s)", s.seconds);
    std::fprintf(stderr, "%s%s\n", line.c_str(), t);
  }
}

std::string number_text(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", value);
  return buf;
}

void check_outputs(const std::vector<std::string>& inputs, const std::vector<OutputPath>& outputs,
                   const std::vector<std::string>& made_dirs) {
  std::vector<std::pair<std::string, std::string>> files;  // (option, file), every file written
  for (const OutputPath& o : outputs) {
    if (o.path.empty()) continue;
    refuse_output_over_inputs(o.path, o.gltf, inputs, o.option);
    const std::vector<std::string> written = o.gltf ? output_files(o.path) : std::vector<std::string>{o.path};
    for (const std::string& f : written) {
      const std::string what = f == o.path ? std::string("the output path") : "'" + f + "' (the .gltf's buffer)";
      for (const auto& [option, other] : files)
        if (same_file(other, f))
          throw Error(ExitCode::usage, o.path, o.option, what + " is also written for " + option);
      files.emplace_back(o.option, f);
    }
    const std::string::size_type slash = o.path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : o.path.substr(0, slash);
    struct stat st {};
    const bool made = std::any_of(made_dirs.begin(), made_dirs.end(), [&](const std::string& m) {
      if (m.empty()) return false;
      const std::filesystem::path d = normalised_path(dir), r = normalised_path(m);
      const auto mismatch = std::mismatch(r.begin(), r.end(), d.begin(), d.end());
      return !d.empty() && !r.empty() && mismatch.first == r.end();  // dir is m or inside it
    });
    if (!made && (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)))
      throw Error(ExitCode::output, o.path, o.option, "the directory " + dir + " does not exist");
  }
}

void write_json(const std::string& path, const nlohmann::ordered_json& doc) {
  write_file_atomic(path, doc.dump(2) + "\n");
}

}  // namespace maskle::cli

int main(int argc, char** argv) {
  using namespace maskle;
  cli::program_path = argc > 0 ? argv[0] : "maskle";
  CLI::App app{"maskle " MASKLE_VERSION
               ": automatic facial rigging with the Maskle (Evans et al. 2009)\n"
               "Exit codes: 0 ok, 1 usage, 2 bad input, 3 could not fit, 4 cannot write output, 5 score gate exceeded, "
               "6 a batch character failed"};
  app.require_subcommand(1);
  app.set_version_flag("--version", MASKLE_VERSION);
  std::vector<cli::Command> commands = {cli::add_fit(app),   cli::add_compare(app), cli::add_bake(app),
                                        cli::add_batch(app), cli::add_preview(app), cli::add_markers(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "maskle: error: %s\n", e.what());
    if (argc <= 1) std::fprintf(stderr, "%s", app.help().c_str());
    return int(ExitCode::usage);
  }
  try {
    for (cli::Command& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const Error& e) {
    std::fprintf(stderr, "maskle: error: %s\n", e.message().c_str());
    return int(e.code());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "maskle: error: out of memory\n");
    return int(ExitCode::fit);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maskle: error: internal: %s\n", e.what());
    return int(ExitCode::fit);
  }
  return int(ExitCode::usage);
}
