#include "core/metrics.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"

namespace smarl::core {

namespace fs = std::filesystem;

MetricsRow& MetricsRow::set(const std::string& key, double value) {
  for (auto& item : items_) {
    if (item.first == key) {
      item.second = value;
      return *this;
    }
  }
  items_.emplace_back(key, value);
  return *this;
}

bool MetricsRow::has(const std::string& key) const {
  for (const auto& item : items_) {
    if (item.first == key) return true;
  }
  return false;
}

double MetricsRow::get(const std::string& key) const {
  for (const auto& item : items_) {
    if (item.first == key) return item.second;
  }
  SMARL_CHECK(false, "metrics row has no key '" << key << "'");
}

nlohmann::json MetricsRow::to_json() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, value] : items_) {
    out[key] = std::isfinite(value) ? nlohmann::json(value) : nlohmann::json();
  }
  return out;
}

namespace {
std::string format_number(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  if (value == std::floor(value) && std::abs(value) < 1e15) {
    return std::to_string(static_cast<long long>(value));
  }
  std::ostringstream out;
  out << std::setprecision(9) << value;
  return out.str();
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

void open_for_append(std::ofstream& out, const std::string& path) {
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
  out.open(path, std::ios::app);
  if (!out) throw IoError(path + ": cannot open for writing");
}
}  // namespace

JsonlSink::JsonlSink(const std::string& path) : path_(path) { open_for_append(out_, path); }

void JsonlSink::write(const MetricsRow& row) {
  out_ << row.to_json().dump() << "\n";
  out_.flush();
  if (!out_) throw IoError(path_ + ": write failed: " + std::strerror(errno));
}

CsvSink::CsvSink(const std::string& path) : path_(path) {
  if (fs::exists(path)) {
    std::ifstream in(path);
    std::string line;
    if (std::getline(in, line)) columns_ = split_csv_line(line);
    while (std::getline(in, line)) {
      if (!line.empty()) rows_.push_back(split_csv_line(line));
    }
  }
  open_for_append(out_, path);
}

std::string CsvSink::format_row(const std::vector<std::string>& cells) const {
  std::string line;
  for (size_t i = 0; i < columns_.size(); ++i) {
    if (i) line += ",";
    if (i < cells.size()) line += cells[i];
  }
  return line + "\n";
}

void CsvSink::rewrite() {
  std::string content = format_row(columns_);
  for (const auto& cells : rows_) content += format_row(cells);
  out_.close();
  write_file_atomic(path_, content);
  open_for_append(out_, path_);
}

void CsvSink::write(const MetricsRow& row) {
  bool widened = false;
  for (const auto& [key, value] : row.items()) {
    SMARL_CHECK(key.find(',') == std::string::npos, "metric name '" << key << "' has a comma");
    if (std::find(columns_.begin(), columns_.end(), key) == columns_.end()) {
      columns_.push_back(key);
      widened = true;
    }
  }
  std::vector<std::string> cells(columns_.size());
  for (const auto& [key, value] : row.items()) {
    const auto index = std::find(columns_.begin(), columns_.end(), key) - columns_.begin();
    cells[index] = format_number(value);
  }
  rows_.push_back(cells);
  if (widened) {
    rewrite();
  } else {
    out_ << format_row(cells);
    out_.flush();
  }
  if (!out_) throw IoError(path_ + ": write failed");
}

void MultiSink::write(const MetricsRow& row) {
  for (auto& sink : sinks_) sink->write(row);
}

std::vector<MetricsRow> read_jsonl_metrics(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open metrics file");
  std::vector<MetricsRow> rows;
  std::string line;
  int64_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    auto doc = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (doc.is_discarded() || !doc.is_object()) {
      // A row is one write ending in a newline: a crash can only tear the last line, which then
      // has none (and the next --resume rewrites the file without it). Anything else is damage.
      if (in.eof()) continue;
      throw Error(path + ":" + std::to_string(number) +
                  ": not a metrics row (a JSON object on one line): the file is damaged");
    }
    MetricsRow row;
    for (const auto& item : doc.items()) {
      row.set(item.key(), item.value().is_number() ? item.value().get<double>()
                                                   : std::numeric_limits<double>::quiet_NaN());
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace smarl::core
