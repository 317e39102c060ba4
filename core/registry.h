// A registry of named entries (envs, algorithms). A plain value, not a singleton: the built-ins are
// added by explicit `register_builtin_*` functions and plugins add theirs through `smarl_register`.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/errors.h"

namespace smarl::core {

// Edit distance, case-insensitive; used to suggest the nearest known id.
int edit_distance(const std::string& a, const std::string& b);

// "unknown env id 'x'; did you mean 'y'? known: a, b, c"
std::string unknown_id_message(const std::string& kind, const std::string& id,
                               const std::vector<std::string>& known);

template <class Entry>
class Registry {
 public:
  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

  const std::string& kind() const { return kind_; }

  void add(const std::string& id, Entry entry) {
    if (id.empty()) throw RegistryError(kind_ + " id must not be empty");
    if (entries_.count(id)) throw RegistryError(kind_ + " id '" + id + "' is registered twice");
    entries_.emplace(id, std::move(entry));
  }

  bool contains(const std::string& id) const { return entries_.count(id) != 0; }

  const Entry& get(const std::string& id) const {
    auto it = entries_.find(id);
    if (it == entries_.end()) throw RegistryError(unknown_id_message(kind_, id, ids()));
    return it->second;
  }

  // Sorted ids.
  std::vector<std::string> ids() const {
    std::vector<std::string> out;
    for (const auto& [id, entry] : entries_) out.push_back(id);
    return out;
  }

  size_t size() const { return entries_.size(); }

 private:
  std::string kind_;
  std::map<std::string, Entry> entries_;
};

}  // namespace smarl::core
