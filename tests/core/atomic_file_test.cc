#include "core/atomic_file.h"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

namespace smarl::core {
namespace {

namespace fs = std::filesystem;

// A writer killed in the middle of a write never leaves a torn file behind: readers see the old
// content or the new one.
TEST(AtomicFile, KilledWriterLeavesOldOrNewContent) {
  const fs::path dir = fs::temp_directory_path() / "smarl_atomic_kill_test";
  fs::remove_all(dir);
  const std::string file = (dir / "state.json").string();
  const std::string old_content(1 << 20, 'a');
  const std::string new_content(1 << 20, 'b');
  write_file_atomic(file, old_content);
  for (int attempt = 0; attempt < 5; ++attempt) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (;;) {
        write_file_atomic(file, new_content);
        write_file_atomic(file, old_content);
      }
    }
    ::usleep(20000 + 7000 * attempt);
    ::kill(child, SIGKILL);
    ::waitpid(child, nullptr, 0);
    const std::string seen = read_file(file);
    EXPECT_TRUE(seen == old_content || seen == new_content) << "torn file of " << seen.size();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smarl::core
