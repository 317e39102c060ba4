#include "core/errors.h"

namespace smarl::core {
namespace {
std::string compose(const std::string& file, const std::string& path, const std::string& message) {
  std::string out;
  if (!file.empty()) out += file + ": ";
  if (!path.empty()) out += path + ": ";
  return out + message;
}
}  // namespace

ConfigError::ConfigError(std::string path, std::string message, std::string file)
    : Error(compose(file, path, message)),
      path_(std::move(path)),
      message_(std::move(message)),
      file_(std::move(file)) {}

ConfigError ConfigError::in_file(const std::string& file) const {
  return ConfigError(path_, message_, file_.empty() ? file : file_);
}

void fail_check(const char* file, int line, const char* condition, const std::string& message) {
  std::ostringstream out;
  out << file << ":" << line << ": check failed: " << condition;
  if (!message.empty()) out << ": " << message;
  throw InternalError(out.str());
}

}  // namespace smarl::core
