// Typed configuration. A config struct holds its defaults in default member initialisers (the only
// place a default is written) and lists its fields once in a `visit` method:
//
//   struct TrainConfig {
//     int iterations = 1000;
//     double lr = 3e-4;
//     template <class V> void visit(V& v) {
//       v("iterations", iterations, core::Range<int>{1, 10'000'000});
//       v("lr", lr, core::Range<double>{0.0, 1.0});
//     }
//   };
//
// `read_config` applies a JSON object onto such a struct: every key must name a field (unknown keys are
// rejected with the allowed keys listed), every value must have the field's type and pass its check.
// `config_to_json` writes the struct back, which is how defaults are listed and configs resolved.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/errors.h"

namespace smarl::core {

using Json = nlohmann::json;

// Inclusive numeric range check.
template <class T>
struct Range {
  T lo = std::numeric_limits<T>::lowest();
  T hi = std::numeric_limits<T>::max();
};
template <class T>
Range<T> at_least(T lo) {
  return Range<T>{lo, std::numeric_limits<T>::max()};
}

// The value must be one of a fixed set of strings.
struct OneOf {
  std::vector<std::string> values;
};

// "a.b" + "c" -> "a.b.c"; "" + "c" -> "c"; "a" + "[2]" -> "a[2]".
std::string join_path(const std::string& path, const std::string& key);
std::string describe_json(const Json& value);  // short rendering of a value for messages

class ConfigReader;
template <class T, class = void>
struct is_config : std::false_type {};
template <class T>
struct is_config<T, std::void_t<decltype(std::declval<T&>().visit(std::declval<ConfigReader&>()))>>
    : std::true_type {};

template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

// Applies one JSON object to a config struct through its visit method.
class ConfigReader {
 public:
  ConfigReader(const Json& source, std::string path) : source_(source), path_(std::move(path)) {
    if (!source_.is_object()) {
      throw ConfigError(path_.empty() ? "<root>" : path_,
                        "expected an object, got " + describe_json(source_));
    }
  }

  template <class T>
  void operator()(const char* name, T& field) {
    allowed_.emplace_back(name);
    auto it = source_.find(name);
    if (it != source_.end()) read_value(*it, join_path(path_, name), field);
  }

  template <class T, class Check>
  void operator()(const char* name, T& field, const Check& check) {
    (*this)(name, field);
    check_value(join_path(path_, name), field, check);
  }

  // Throws for the first key of the source that no field consumed.
  void reject_unknown_keys() const;

 private:
  template <class T>
  static void read_value(const Json& value, const std::string& path, T& field) {
    if constexpr (std::is_same_v<T, bool>) {
      if (!value.is_boolean()) type_error(path, "true or false", value);
      field = value.get<bool>();
    } else if constexpr (std::is_integral_v<T>) {
      field = static_cast<T>(read_integer(value, path, std::numeric_limits<T>::lowest(),
                                          std::numeric_limits<T>::max()));
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!value.is_number()) type_error(path, "a number", value);
      field = value.get<T>();
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!value.is_string()) type_error(path, "a string", value);
      field = value.get<std::string>();
    } else if constexpr (is_vector<T>::value) {
      if (!value.is_array()) type_error(path, "an array", value);
      T out;
      out.resize(value.size());
      for (size_t i = 0; i < value.size(); ++i) {
        read_value(value[i], path + "[" + std::to_string(i) + "]", out[i]);
      }
      field = std::move(out);
    } else if constexpr (is_config<T>::value) {
      ConfigReader nested(value, path);
      field.visit(nested);
      nested.reject_unknown_keys();
    } else if constexpr (std::is_same_v<T, Json>) {
      field = value;
    } else {
      static_assert(sizeof(T) == 0, "unsupported config field type");
    }
  }

  template <class T>
  static void check_value(const std::string& path, const T& field, const Range<T>& range) {
    if (field < range.lo || field > range.hi) {
      std::ostringstream out;
      out << Json(field).dump() << " is out of range [" << Json(range.lo).dump() << ", "
          << Json(range.hi).dump() << "]";
      throw ConfigError(path, out.str());
    }
  }
  template <class T>
  static void check_value(const std::string& path, const std::vector<T>& field,
                          const Range<T>& range) {
    for (size_t i = 0; i < field.size(); ++i) {
      check_value(path + "[" + std::to_string(i) + "]", field[i], range);
    }
  }
  static void check_value(const std::string& path, const std::string& field, const OneOf& one_of);

  static int64_t read_integer(const Json& value, const std::string& path, long double lo,
                              long double hi);
  [[noreturn]] static void type_error(const std::string& path, const char* expected,
                                      const Json& value);

  const Json& source_;
  std::string path_;
  std::vector<std::string> allowed_;
};

// Writes a config struct's fields, in declaration order, into a JSON object.
class ConfigWriter {
 public:
  template <class T>
  void operator()(const char* name, const T& field) {
    out_[name] = to_json(field);
  }
  template <class T, class Check>
  void operator()(const char* name, const T& field, const Check&) {
    (*this)(name, field);
  }
  Json take() { return std::move(out_); }

 private:
  template <class T>
  static Json to_json(const T& field) {
    if constexpr (is_vector<T>::value) {
      Json array = Json::array();
      for (const auto& item : field) array.push_back(to_json(item));
      return array;
    } else if constexpr (is_config<T>::value) {
      ConfigWriter nested;
      const_cast<T&>(field).visit(nested);  // visit does not modify; it is shared with the reader
      return nested.take();
    } else {
      return Json(field);
    }
  }
  Json out_ = Json::object();
};

// Applies `source` (a JSON object) onto `config`; `path` prefixes every error ("algo").
template <class T>
void read_config(const Json& source, const std::string& path, T& config) {
  ConfigReader reader(source, path);
  config.visit(reader);
  reader.reject_unknown_keys();
}

// Defaults of T overridden by `source`.
template <class T>
T parse_config(const Json& source, const std::string& path) {
  T config;
  read_config(source, path, config);
  return config;
}

template <class T>
Json config_to_json(const T& config) {
  ConfigWriter writer;
  const_cast<T&>(config).visit(writer);
  return writer.take();
}

// ---- JSON documents: files, "extends", --set overrides ----

// Parses a JSON file; parse errors name the file, line and column.
Json read_json_file(const std::string& file);

// Recursively merges `patch` into `base`: objects merge key by key, anything else replaces.
void deep_merge(Json& base, const Json& patch);

// Reads `file` and resolves its "extends" chain (a path relative to the file that names it, or an
// array of such paths, merged in order, the extending file last). "smarl:base/recipe.json" names
// a file of smarl's shipped experiments folder (core::data_path). Cycles are an error.
Json read_json_with_extends(const std::string& file);

// Applies one override "a.b.c=value" to `doc`. The value is parsed as JSON when it is valid JSON
// (numbers, true/false, arrays, objects, quoted strings) and taken as a plain string otherwise.
void apply_override(Json& doc, const std::string& assignment);

}  // namespace smarl::core
