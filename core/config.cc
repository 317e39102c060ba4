#include "core/config.h"

#include <filesystem>
#include <set>

#include "core/atomic_file.h"
#include "core/install_paths.h"

namespace smarl::core {

namespace fs = std::filesystem;

std::string join_path(const std::string& path, const std::string& key) {
  if (path.empty()) return key;
  if (!key.empty() && key[0] == '[') return path + key;
  return path + "." + key;
}

std::string describe_json(const Json& value) {
  // replace: a string that is not UTF-8 is shown with U+FFFD instead of throwing.
  std::string text = value.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

void ConfigReader::reject_unknown_keys() const {
  for (const auto& item : source_.items()) {
    if (std::find(allowed_.begin(), allowed_.end(), item.key()) != allowed_.end()) continue;
    std::string allowed;
    for (const auto& name : allowed_) allowed += (allowed.empty() ? "" : ", ") + name;
    if (allowed.empty()) allowed = "(none)";
    throw ConfigError(join_path(path_, item.key()), "unknown key; allowed: " + allowed);
  }
}

void ConfigReader::check_value(const std::string& path, const std::string& field,
                               const OneOf& one_of) {
  if (std::find(one_of.values.begin(), one_of.values.end(), field) != one_of.values.end()) return;
  std::string allowed;
  for (const auto& v : one_of.values) allowed += (allowed.empty() ? "" : ", ") + v;
  throw ConfigError(path, "\"" + field + "\" is not one of: " + allowed);
}

int64_t ConfigReader::read_integer(const Json& value, const std::string& path, long double lo,
                                   long double hi) {
  long double number = 0;
  if (value.is_number_integer()) {
    number = value.is_number_unsigned() ? static_cast<long double>(value.get<uint64_t>())
                                        : static_cast<long double>(value.get<int64_t>());
  } else if (value.is_number_float()) {
    const double d = value.get<double>();
    if (!std::isfinite(d) || std::floor(d) != d) type_error(path, "an integer", value);
    number = d;
  } else {
    type_error(path, "an integer", value);
  }
  if (number < lo || number > hi) {
    throw ConfigError(path, describe_json(value) + " does not fit the field's integer type");
  }
  return static_cast<int64_t>(number);
}

void ConfigReader::type_error(const std::string& path, const char* expected, const Json& value) {
  throw ConfigError(path, std::string("expected ") + expected + ", got " + describe_json(value));
}

Json read_json_file(const std::string& file) {
  // read_file refuses folders (which open as streams on Linux and throw std::ios_base::failure
  // when read: a fuzz finding) and turns read errors into IoError.
  const std::string text = read_file(file);
  try {
    return Json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const Json::exception& e) {
    // parse_error, and out_of_range for a number too large for a double (found by fuzzing:
    // tests/data/fuzz/experiment_reader/regression_number_overflow.txt).
    std::string what = e.what();
    auto pos = what.find("parse error");
    if (pos == std::string::npos) pos = what.find("number overflow");
    throw ConfigError("", pos == std::string::npos ? what : what.substr(pos), file);
  }
}

void deep_merge(Json& base, const Json& patch) {
  if (!base.is_object() || !patch.is_object()) {
    base = patch;
    return;
  }
  for (const auto& item : patch.items()) {
    auto it = base.find(item.key());
    if (it != base.end() && it->is_object() && item.value().is_object()) {
      deep_merge(*it, item.value());
    } else {
      base[item.key()] = item.value();
    }
  }
}

namespace {
Json read_with_extends(const fs::path& file, std::vector<fs::path>& chain) {
  const fs::path canonical = fs::weakly_canonical(file);
  if (std::find(chain.begin(), chain.end(), canonical) != chain.end()) {
    throw ConfigError("extends", "cycle through " + canonical.string(), chain.front().string());
  }
  chain.push_back(canonical);
  Json doc = read_json_file(file.string());
  if (!doc.is_object()) throw ConfigError("<root>", "expected a JSON object", file.string());
  Json merged = Json::object();
  auto it = doc.find("extends");
  if (it != doc.end()) {
    std::vector<std::string> bases;
    if (it->is_string()) {
      bases.push_back(it->get<std::string>());
    } else if (it->is_array() && std::all_of(it->begin(), it->end(),
                                             [](const Json& v) { return v.is_string(); })) {
      for (const auto& v : *it) bases.push_back(v.get<std::string>());
    } else {
      throw ConfigError("extends", "expected a path or an array of paths", file.string());
    }
    for (const auto& base : bases) {
      // "smarl:base/recipe.json": a file of smarl's own experiments folder (installed or the
      // source tree's, core/install_paths.h), for experiment files that live outside it.
      const std::string shipped = "smarl:";
      const fs::path base_path =
          base.rfind(shipped, 0) == 0
              ? fs::path(data_path("experiments")) / base.substr(shipped.size())
              : file.parent_path() / base;
      if (!fs::is_regular_file(base_path)) {
        throw ConfigError("extends", "no such file: " + base_path.string(), file.string());
      }
      deep_merge(merged, read_with_extends(base_path, chain));
    }
    doc.erase("extends");
  }
  deep_merge(merged, doc);
  chain.pop_back();
  return merged;
}
}  // namespace

Json read_json_with_extends(const std::string& file) {
  std::vector<fs::path> chain;
  return read_with_extends(fs::path(file), chain);
}

void apply_override(Json& doc, const std::string& assignment) {
  // JSON text is UTF-8: a key or string value that is not could not be written back (the run's
  // resolved_config.json), so it is refused here, where the user can see which --set it was.
  try {
    (void)Json(assignment).dump();
  } catch (const Json::type_error&) {
    throw ConfigError("--set", "not valid UTF-8: " + Json(assignment).dump(
                                   -1, ' ', false, Json::error_handler_t::replace));
  }
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set", "expected key.path=value, got \"" + assignment + "\"");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  Json value = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;

  Json* node = &doc;
  std::string walked;
  size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? dot : dot - start);
    if (part.empty()) throw ConfigError("--set", "empty component in \"" + key + "\"");
    walked = join_path(walked, part);
    if (!node->is_object()) {
      throw ConfigError(walked, "--set cannot descend into a non-object value");
    }
    if (dot == std::string::npos) {
      (*node)[part] = value;
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = Json::object();
    start = dot + 1;
  }
}

}  // namespace smarl::core
