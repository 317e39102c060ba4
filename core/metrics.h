// Metrics rows and the files they go to: one row per call, flushed at once, so a killed run keeps
// every row it reported.
#pragma once

#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace smarl::core {

// Named scalars in insertion order. Setting an existing key overwrites it in place.
class MetricsRow {
 public:
  MetricsRow& set(const std::string& key, double value);
  bool has(const std::string& key) const;
  double get(const std::string& key) const;  // throws InternalError if missing
  const std::vector<std::pair<std::string, double>>& items() const { return items_; }
  // Non-finite values become null.
  nlohmann::json to_json() const;

 private:
  std::vector<std::pair<std::string, double>> items_;
};

class MetricsSink {
 public:
  virtual ~MetricsSink() = default;
  virtual void write(const MetricsRow& row) = 0;
};

// One JSON object per line. Opening appends to an existing file (a resumed run).
class JsonlSink : public MetricsSink {
 public:
  explicit JsonlSink(const std::string& path);
  void write(const MetricsRow& row) override;

 private:
  std::string path_;
  std::ofstream out_;
};

// A CSV table whose columns are every key seen so far, in order of first appearance; a row lacking
// a column leaves it empty. A new column rewrites the file (atomically) with the wider header.
// Opening an existing file keeps its rows (a resumed run).
class CsvSink : public MetricsSink {
 public:
  explicit CsvSink(const std::string& path);
  void write(const MetricsRow& row) override;
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  std::string format_row(const std::vector<std::string>& cells) const;
  void rewrite();

  std::string path_;
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;  // cells aligned with columns_ (shorter = empty)
  std::ofstream out_;
};

// Writes every row to several sinks.
class MultiSink : public MetricsSink {
 public:
  void add(std::unique_ptr<MetricsSink> sink) { sinks_.push_back(std::move(sink)); }
  void write(const MetricsRow& row) override;

 private:
  std::vector<std::unique_ptr<MetricsSink>> sinks_;
};

// Reads a metrics.jsonl file back (null values become NaN); a torn last line is ignored.
std::vector<MetricsRow> read_jsonl_metrics(const std::string& path);

}  // namespace smarl::core
