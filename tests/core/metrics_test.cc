#include "core/metrics.h"

#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "tests/testing/test_dir.h"

namespace smarl::core {
namespace {

namespace fs = std::filesystem;

class MetricsFiles : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::fresh_test_dir("smarl_metrics_test"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST(MetricsRow, KeepsInsertionOrderAndOverwrites) {
  MetricsRow row;
  row.set("b", 1).set("a", 2).set("b", 3);
  ASSERT_EQ(row.items().size(), 2u);
  EXPECT_EQ(row.items()[0].first, "b");
  EXPECT_EQ(row.get("b"), 3);
  EXPECT_TRUE(row.has("a"));
  EXPECT_FALSE(row.has("c"));
  row.set("nan", std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(row.to_json().dump(), R"({"a":2.0,"b":3.0,"nan":null})");
}

TEST_F(MetricsFiles, JsonlWritesOneFlushedRowPerCallAndAppends) {
  const auto path = (dir_ / "m.jsonl").string();
  {
    JsonlSink sink(path);
    sink.write(MetricsRow().set("iteration", 1).set("loss", 0.5));
    // Flushed: visible before the sink closes.
    EXPECT_EQ(read_file(path), "{\"iteration\":1.0,\"loss\":0.5}\n");
  }
  {
    JsonlSink sink(path);
    sink.write(MetricsRow().set("iteration", 2).set("loss", 0.25));
  }
  std::ofstream(path, std::ios::app) << "{\"iteration\": 3, \"lo";  // a torn last line
  const auto rows = read_jsonl_metrics(path);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].get("iteration"), 2);
  EXPECT_EQ(rows[1].get("loss"), 0.25);
}

// Only a last line without its newline can be torn by a crash; a bad line before it is damage,
// named by file and line (smarl eval, report and --resume then exit 2 with it).
TEST_F(MetricsFiles, ADamagedLineIsNamedByFileAndLineButATornLastLineIsSkipped) {
  const auto path = (dir_ / "m.jsonl").string();
  core::write_file_atomic(path, "{\"iteration\":0}\n{\"iteration\": 1, \"lo\n{\"iteration\":2}\n");
  try {
    read_jsonl_metrics(path);
    ADD_FAILURE() << "read a damaged file";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ":2: not a metrics row (a JSON object on one line): the file is damaged");
  }
  core::write_file_atomic(path, "{\"iteration\":0}\n[1, 2]\n");
  EXPECT_THROW(read_jsonl_metrics(path), Error);                          // valid JSON, not a row
  core::write_file_atomic(path, "{\"iteration\":0}\n{\"iteration\":1}");  // whole, no newline
  EXPECT_EQ(read_jsonl_metrics(path).size(), 2u);
}

TEST_F(MetricsFiles, CsvWidensHeaderAndLeavesMissingCellsEmpty) {
  const auto path = (dir_ / "m.csv").string();
  {
    CsvSink sink(path);
    sink.write(MetricsRow().set("iteration", 1).set("loss", 0.5));
    EXPECT_EQ(read_file(path), "iteration,loss\n1,0.5\n");
    sink.write(MetricsRow().set("iteration", 2).set("eval_reward", -1.25).set("loss", 0.125));
    sink.write(MetricsRow().set("iteration", 3).set("loss", std::nan("")));
  }
  EXPECT_EQ(read_file(path), "iteration,loss,eval_reward\n1,0.5,\n2,0.125,-1.25\n3,nan,\n");
  {
    CsvSink resumed(path);  // a resumed run keeps the rows and the header
    EXPECT_EQ(resumed.columns(), (std::vector<std::string>{"iteration", "loss", "eval_reward"}));
    resumed.write(MetricsRow().set("iteration", 4).set("eval_reward", 2));
  }
  EXPECT_EQ(read_file(path), "iteration,loss,eval_reward\n1,0.5,\n2,0.125,-1.25\n3,nan,\n4,,2\n");
}

TEST_F(MetricsFiles, AtomicFileAndFolderReplaceWholly) {
  const auto file = (dir_ / "sub" / "a.txt").string();
  write_file_atomic(file, "first");
  write_file_atomic(file, "second");
  EXPECT_EQ(read_file(file), "second");
  const auto folder = (dir_ / "ckpt").string();
  write_dir_atomic(folder, [](const std::string& tmp) {
    write_file_atomic(tmp + "/x", "1");
    write_file_atomic(tmp + "/y", "2");
  });
  write_dir_atomic(folder, [](const std::string& tmp) { write_file_atomic(tmp + "/z", "3"); });
  EXPECT_FALSE(fs::exists(folder + "/x"));
  EXPECT_EQ(read_file(folder + "/z"), "3");
  // A fill that fails leaves the old folder in place and no temporary behind.
  EXPECT_THROW(write_dir_atomic(folder,
                                [](const std::string& tmp) {
                                  write_file_atomic(tmp + "/partial", "p");
                                  throw IoError("disk full");
                                }),
               IoError);
  EXPECT_EQ(read_file(folder + "/z"), "3");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 2);  // sub/ and ckpt/
  EXPECT_THROW(read_file((dir_ / "missing").string()), IoError);
}

}  // namespace
}  // namespace smarl::core
