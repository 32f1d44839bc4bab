#ifndef BRECCIA_IO_CSV_HPP
#define BRECCIA_IO_CSV_HPP

/// CSV time series: a header line of column names, then one row of numbers per call. Every row is
/// flushed as it is written, so a run that stops keeps every row before the stop.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace breccia::io {

class CsvWriter {
 public:
  CsvWriter(const std::filesystem::path& path, std::vector<std::string> columns)
      : path_(path), columns_(std::move(columns)) {
    if (columns_.empty()) {
      throw std::invalid_argument("breccia: CsvWriter for " + path.string() + " needs at least one column");
    }
    if (path.has_parent_path()) {
      std::filesystem::create_directories(path.parent_path());
    }
    out_.open(path, std::ios::trunc);
    if (!out_) {
      throw std::runtime_error("breccia: cannot open " + path.string() + " for writing");
    }
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      out_ << (c == 0 ? "" : ",") << columns_[c];
    }
    out_ << '\n';
    out_.flush();
  }

  /// Writes one row; it must have one value per column.
  void write_row(std::span<const double> values) {
    if (values.size() != columns_.size()) {
      throw std::invalid_argument("breccia: CSV row for " + path_.string() + " has " + std::to_string(values.size()) +
                                  " values, expected " + std::to_string(columns_.size()));
    }
    std::string line;
    char buffer[32];
    for (std::size_t c = 0; c < values.size(); ++c) {
      std::snprintf(buffer, sizeof buffer, "%.12g", values[c]);
      if (c > 0) {
        line += ',';
      }
      line += buffer;
    }
    line += '\n';
    out_ << line;
    out_.flush();
    if (!out_) {
      throw std::runtime_error("breccia: writing " + path_.string() + " failed (disk full?)");
    }
  }
  void write_row(std::initializer_list<double> values) { write_row(std::span<const double>(values.begin(), values.size())); }

  [[nodiscard]] const std::vector<std::string>& columns() const noexcept { return columns_; }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::ofstream out_;
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_CSV_HPP
