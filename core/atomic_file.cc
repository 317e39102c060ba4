#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/errors.h"

namespace smarl::core {

namespace fs = std::filesystem;

namespace {
std::string temp_sibling(const fs::path& path) {
  static std::atomic<uint64_t> counter{0};
  const auto ticks = std::chrono::steady_clock::now().time_since_epoch().count();
  return (path.parent_path() / ("." + path.filename().string() + ".tmp." +
                                std::to_string(::getpid()) + "." + std::to_string(ticks) + "." +
                                std::to_string(counter++)))
      .string();
}

void fsync_path(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}
}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) {
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const std::string tmp = temp_sibling(target);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path + ": cannot write (temporary file " + tmp + ")");
    out << content;
    out.flush();
    if (!out) throw IoError(path + ": write failed");
  }
  fsync_path(tmp, O_RDONLY);
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp);
    throw IoError(path + ": cannot rename into place: " + ec.message());
  }
  if (target.has_parent_path()) fsync_path(target.parent_path().string(), O_RDONLY | O_DIRECTORY);
}

void write_dir_atomic(const std::string& path,
                      const std::function<void(const std::string&)>& fill) {
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const std::string tmp = temp_sibling(target);
  fs::create_directories(tmp);
  try {
    fill(tmp);
  } catch (...) {
    fs::remove_all(tmp);
    throw;
  }
  std::error_code ec;
  if (fs::exists(target)) {
    const std::string old = temp_sibling(target) + ".old";
    fs::rename(target, old, ec);
    if (ec) throw IoError(path + ": cannot move the old folder aside: " + ec.message());
    fs::rename(tmp, target, ec);
    fs::remove_all(old);
  } else {
    fs::rename(tmp, target, ec);
  }
  if (ec) {
    fs::remove_all(tmp);
    throw IoError(path + ": cannot rename folder into place: " + ec.message());
  }
  if (target.has_parent_path()) fsync_path(target.parent_path().string(), O_RDONLY | O_DIRECTORY);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open file");
  std::ostringstream content;
  content << in.rdbuf();
  return content.str();
}

}  // namespace smarl::core
