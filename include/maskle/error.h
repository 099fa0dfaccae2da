// The one error model of maskle: every failure the user can cause is a maskle::Error carrying the
// file, the field and the exit code. Library code throws, never exits; the CLI catches once in main.
#pragma once
#include <stdexcept>
#include <string>

namespace maskle {

// Exit codes of the maskle tool (documented in docs/cli.md). Stable: scripts depend on them.
enum class ExitCode : int {
  ok = 0,
  usage = 1,   // bad command line
  input = 2,   // an input file is missing, unreadable or invalid (face, markers, Maskle, gold)
  fit = 3,     // the algorithm could not fit (e.g. degenerate placement, no vertex weighted)
  output = 4,  // the output could not be written
  gate = 5,    // compare/batch: a score exceeded --max-mean
  batch = 6,   // batch: at least one character failed
};

class Error : public std::runtime_error {
 public:
  // file: the path the problem is in (may be empty); field: the glTF/JSON field or the stage.
  Error(ExitCode code, std::string file, std::string field, const std::string& message);
  ExitCode code() const { return code_; }
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  // "file: field: message" on one line (parts that are empty are left out).
  const std::string& message() const { return full_; }
  const char* what() const noexcept override { return full_.c_str(); }

 private:
  ExitCode code_;
  std::string file_, field_, full_;
};

inline Error input_error(const std::string& file, const std::string& field, const std::string& msg) {
  return Error(ExitCode::input, file, field, msg);
}

}  // namespace maskle
