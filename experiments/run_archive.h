// `smarl archive DIR DEST`: the part of each finished run under DIR that `smarl report` reads, kept
// small enough to commit beside a report, so that a comparison spanning several sessions (and
// machines whose runs/ is gone) is reported from every run it ever finished.
//
// An archived run is DEST/<the run's path under DIR>/ holding
//   resolved_config.json, done.json   copied byte for byte
//   metrics.jsonl                     the run's evaluation rows (eval/reward, eval/violation or
//                                     eval/safe_rate: the final figures and the curves' points) and
//                                     its last row (env steps, wall time), each with only iteration,
//                                     env_steps, trained_env_steps, wall_time and its eval/* keys
// and no checkpoint: it cannot be resumed or evaluated again, only reported. `smarl report DEST`
// reads it as it reads the run.
#pragma once

#include <string>
#include <vector>

namespace smarl::experiments {

struct ArchiveOutcome {
  std::vector<std::string> archived;    // runs written now (paths under DIR)
  std::vector<std::string> unchanged;   // runs already in DEST with the same files
  std::vector<std::string> unfinished;  // runs without done.json: left out
};

// Archives every finished run under `dir` into `dest`. A run already in DEST is left as is when its
// files equal what would be written; otherwise archive throws core::Error naming the run (nothing of
// that run is overwritten). Files are written atomically, resolved_config.json last.
ArchiveOutcome archive_runs(const std::string& dir, const std::string& dest);

// The rows of a metrics.jsonl that the archive keeps (see above), reduced, as JSON lines. Throws core::Error
// "<file>:LINE: ..." on a line that is not a JSON object.
std::vector<std::string> archived_metrics_lines(const std::string& metrics_jsonl);

}  // namespace smarl::experiments
