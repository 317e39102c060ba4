#include "core/atomic_file.h"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/errors.h"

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

// A full disk (the injected ENOSPC) during a write: IoError naming the file and the reason, the
// old content stays, no temporary file is left, and the next write (space freed) succeeds. A
// folder written through write_dir_atomic is not created at all.
TEST(AtomicFile, AFullDiskLeavesTheOldFileAndNoTemporaryBehind) {
  const fs::path dir = fs::temp_directory_path() / "smarl_atomic_full_test";
  fs::remove_all(dir);
  const std::string file = (dir / "state.json").string();
  write_file_atomic(file, "old");
  set_write_fault_for_testing([&](const std::string& path) { return path == file; });
  try {
    write_file_atomic(file, std::string(4096, 'n'));
    ADD_FAILURE() << "the injected fault did not fire";
  } catch (const IoError& e) {
    EXPECT_EQ(std::string(e.what()),
              file + ": write failed: No space left on device (injected fault)");
  }
  EXPECT_EQ(read_file(file), "old");
  const fs::path folder = dir / "checkpoint";
  set_write_fault_for_testing(
      [](const std::string& path) { return path.find("trainer_state") != std::string::npos; });
  EXPECT_THROW(write_dir_atomic(folder.string(),
                                [](const std::string& tmp) {
                                  write_file_atomic(tmp + "/actor.pt", "weights");
                                  write_file_atomic(tmp + "/trainer_state.json", "{}");
                                }),
               IoError);
  EXPECT_FALSE(fs::exists(folder));
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(dir)) left.push_back(entry.path().filename());
  EXPECT_EQ(left, std::vector<std::string>{"state.json"});  // no temporaries
  set_write_fault_for_testing({});
  write_file_atomic(file, "new");
  EXPECT_EQ(read_file(file), "new");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smarl::core
