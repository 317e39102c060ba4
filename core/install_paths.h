// Where smarl's data files (the shipped experiments, the plot scripts) are: beside an installed
// libsmarl_core at <prefix>/share/smarl/, else in the source tree this build came from. The
// lookup goes through the library's own location, so a program that embeds the installed
// libraries (a robot controller, an out-of-tree plugin's tests) finds them as `smarl` does.
#pragma once

#include <string>

namespace smarl::core {

// <prefix>/share/smarl when libsmarl_core sits in an install tree that has it, else the empty
// string (a build tree).
std::string installed_data_dir();

// `relative` ("experiments", "tools/report_plots.py") under installed_data_dir() when it exists
// there, else under the source tree (core::kSourceDir).
std::string data_path(const std::string& relative);

}  // namespace smarl::core
