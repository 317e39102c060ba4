// Typed errors. `Error` and its subclasses are mistakes a user can make (bad JSON, unknown id,
// out-of-range value, missing checkpoint): the CLI prints their message on one line and exits 2.
// `InternalError` (raised by SMARL_CHECK) is a broken invariant inside smarl or a plugin.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace smarl::core {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A bad configuration value or key. `path` is the JSON path ("algo.lr_actor"), `file` the file it came
// from when known. what() reads "<file>: <path>: <message>".
class ConfigError : public Error {
 public:
  ConfigError(std::string path, std::string message, std::string file = "");
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }
  const std::string& file() const { return file_; }
  // The same error attributed to `file` (kept if a file was already named).
  ConfigError in_file(const std::string& file) const;

 private:
  std::string path_, message_, file_;
};

// An unknown or duplicate id in a registry; the message lists the known ids and the nearest match.
class RegistryError : public Error {
 public:
  using Error::Error;
};

// A missing, incomplete or mismatched checkpoint or run folder.
class CheckpointError : public Error {
 public:
  using Error::Error;
};

// A file that cannot be read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void fail_check(const char* file, int line, const char* condition, const std::string& message);

}  // namespace smarl::core

// SMARL_CHECK(cond, "message " << value): throws InternalError naming file, line and condition.
#define SMARL_CHECK(cond, msg)                                                  \
  do {                                                                          \
    if (!(cond)) {                                                              \
      std::ostringstream smarl_check_stream_;                                   \
      smarl_check_stream_ << msg;                                               \
      ::smarl::core::fail_check(__FILE__, __LINE__, #cond, smarl_check_stream_.str()); \
    }                                                                           \
  } while (false)
