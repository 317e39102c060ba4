#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/errors.h"

namespace smarl::core {

namespace fs = std::filesystem;

namespace {
// Temporaries are named ".<name>.tmp.<pid>.<ticks>.<counter>" (remove_interrupted_writes).
constexpr const char* kTempMark = ".tmp.";

std::string temp_sibling(const fs::path& path) {
  static std::atomic<uint64_t> counter{0};
  const auto ticks = std::chrono::steady_clock::now().time_since_epoch().count();
  return (path.parent_path() /
          ("." + path.filename().string() + kTempMark + std::to_string(::getpid()) + "." +
           std::to_string(ticks) + "." + std::to_string(counter++)))
      .string();
}

// fsync; the errno of a failure (a full disk or an I/O error may only show here), or 0.
int fsync_path(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return errno;
  const int error = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return error;
}

std::function<bool(const std::string&)>& write_fault() {
  static std::function<bool(const std::string&)> fail;
  return fail;
}

// Writes content to a new file `tmp`; the errno of a failure, or 0.
int write_new_file(const std::string& tmp, const std::string& content, bool inject_fault) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return errno;
  const size_t length = inject_fault ? content.size() / 2 : content.size();
  size_t done = 0;
  int error = 0;
  while (done < length) {
    const ssize_t n = ::write(fd, content.data() + done, length - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (error == 0 && inject_fault) error = ENOSPC;
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (::close(fd) != 0 && error == 0) error = errno;
  return error;
}
}  // namespace

void remove_interrupted_writes(const std::string& dir) {
  if (!fs::is_directory(dir)) return;
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 1 && name[0] == '.' && name.find(kTempMark) != std::string::npos) {
      stale.push_back(entry.path());
    }
  }
  for (const auto& path : stale) fs::remove_all(path);
}

void set_write_fault_for_testing(std::function<bool(const std::string& path)> fail) {
  write_fault() = std::move(fail);
}

void write_file_atomic(const std::string& path, const std::string& content) {
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const std::string tmp = temp_sibling(target);
  const bool inject = write_fault() && write_fault()(path);
  if (const int error = write_new_file(tmp, content, inject)) {
    std::error_code ignored;
    fs::remove(tmp, ignored);  // nothing half-written stays behind
    throw IoError(path + ": write failed: " + std::strerror(error) +
                  (inject ? " (injected fault)" : ""));
  }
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
  // A folder opens as a stream on Linux, and reading it throws std::ios_base::failure from
  // inside the stream buffer (found by the experiment reader's fuzz target: "extends": "").
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw IoError(path + ": is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open file");
  std::ostringstream content;
  try {
    content << in.rdbuf();
  } catch (const std::ios_base::failure& e) {
    throw IoError(path + ": cannot read file: " + e.what());
  }
  return content.str();
}

}  // namespace smarl::core
