// Where a report comes from: the command that made it, when (UTC) and on what machine, written at
// the top of report.md so that a committed report says how to remake it and where its wall times
// were measured (machines of one kind differ by about 2x in speed).
#pragma once

#include <string>

namespace smarl::experiments {

struct ReportOrigin {
  std::string command;  // e.g. "smarl report runs/compare_LidarSpread"
  std::string made_at;  // "2026-12-18 01:20 UTC"
  std::string machine;  // "AMD EPYC 7B13, 2 logical CPUs" (from /proc/cpuinfo)
};

// The origin of a report made now on this machine by `command`.
ReportOrigin report_origin_now(const std::string& command);

// "AMD EPYC 7B13, 2 logical CPUs"; "unknown CPU, N logical CPUs" where /proc/cpuinfo has no model.
std::string machine_description();

}  // namespace smarl::experiments
