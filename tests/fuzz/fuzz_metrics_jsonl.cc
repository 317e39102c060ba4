// libFuzzer target: the run-folder reader of metrics.jsonl (core/metrics.h), which eval, report and
// --resume use. Any content must read as rows or fail with a core::Error naming file:line.
#include <cstddef>
#include <cstdint>

#include "core/errors.h"
#include "core/metrics.h"
#include "tests/fuzz/fuzz_input_dir.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = smarl::fuzz::scratch_dir() / "metrics.jsonl";
  smarl::fuzz::write_bytes(file, reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& row : smarl::core::read_jsonl_metrics(file.string())) {
      for (const auto& item : row.items()) (void)item;
    }
  } catch (const smarl::core::Error&) {
  }
  return 0;
}
