#include "maskle/error.h"

namespace maskle {

static std::string join_message(const std::string& file, const std::string& field, const std::string& message) {
  std::string s;
  if (!file.empty()) s += file + ": ";
  if (!field.empty()) s += field + ": ";
  s += message;
  return s;
}

Error::Error(ExitCode code, std::string file, std::string field, const std::string& message)
    : std::runtime_error(message),
      code_(code),
      file_(std::move(file)),
      field_(std::move(field)),
      full_(join_message(file_, field_, message)) {}

}  // namespace maskle
