#include "core/install_paths.h"

#include <dlfcn.h>

#include <filesystem>

#include "core/build_info.h"

namespace smarl::core {

namespace fs = std::filesystem;

std::string installed_data_dir() {
  Dl_info info{};
  // The address of this function names the shared object it lives in (libsmarl_core).
  if (::dladdr(reinterpret_cast<void*>(&installed_data_dir), &info) == 0 || !info.dli_fname) {
    return "";
  }
  std::error_code error;
  const fs::path library = fs::canonical(info.dli_fname, error);
  if (error) return "";
  // <prefix>/lib/libsmarl_core.so or <prefix>/lib/<multiarch>/libsmarl_core.so.
  for (fs::path dir = library.parent_path(); dir.has_relative_path(); dir = dir.parent_path()) {
    const fs::path candidate = dir.parent_path() / "share" / "smarl";
    if (fs::is_directory(candidate / "experiments")) return candidate.string();
    if (dir.filename() == "lib") break;
  }
  return "";
}

std::string data_path(const std::string& relative) {
  const std::string installed = installed_data_dir();
  if (!installed.empty() && fs::exists(fs::path(installed) / relative)) {
    return (fs::path(installed) / relative).string();
  }
  return (fs::path(kSourceDir) / relative).string();
}

}  // namespace smarl::core
