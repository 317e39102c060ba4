#include "experiments/registries.h"

#include <dlfcn.h>

#include "algos/builtin_algos.h"
#include "envs/builtin_envs.h"

namespace smarl::experiments {

Registries make_builtin_registries() {
  Registries registries;
  envs::register_builtin_envs(registries.envs);
  algos::register_builtin_algos(registries.algos);
  return registries;
}

void load_plugin(const std::string& path, Registries& registries) {
  // Plugins stay loaded for the life of the process: their code backs the registered entries.
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) throw core::Error("plugin " + path + ": cannot load: " + ::dlerror());
  using RegisterFn = void (*)(Registries&);
  auto fn = reinterpret_cast<RegisterFn>(::dlsym(handle, "smarl_register"));
  if (!fn) {
    throw core::Error("plugin " + path +
                      ": has no extern \"C\" smarl_register(smarl::Registries&) function");
  }
  fn(registries);
}

}  // namespace smarl::experiments
