#ifndef BRECCIA_IO_CSV_HPP
#define BRECCIA_IO_CSV_HPP

/// CSV time series: a header line of column names, then one row of numbers per call.
///
/// The file is only ever written whole, under a temporary name renamed into place (io/atomic_file.hpp),
/// so that it never holds half a row: the rows are kept in memory and the file is rewritten when
/// flush() is called, when the writer is destroyed (also while an exception unwinds: a run that stops
/// keeps every row before the stop), and during a run whenever flush_interval() seconds have passed
/// since the last write (default 2 s; a write that takes long spaces the next ones out, so the cost
/// stays under a few per cent of the run). A program that checkpoints flushes first, records rows(),
/// and on resuming opens the writer with that count to continue the series.

#include "breccia/io/atomic_file.hpp"

#include <algorithm>
#include <chrono>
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
  /// A new series; the file (with its header) is written at once.
  CsvWriter(const std::filesystem::path& path, std::vector<std::string> columns)
      : path_(path), columns_(std::move(columns)) {
    check_columns();
    text_ = header();
    flush();
  }

  /// Continues the series already in path, keeping its first keep_rows rows (a run resumed from a
  /// checkpoint taken after that many). Throws std::runtime_error if the file is missing, its header
  /// names other columns, or it holds fewer rows.
  CsvWriter(const std::filesystem::path& path, std::vector<std::string> columns, std::size_t keep_rows)
      : path_(path), columns_(std::move(columns)) {
    check_columns();
    std::ifstream in(path);
    if (!in) {
      throw std::runtime_error("breccia: cannot resume the CSV series " + path.string() + ": it cannot be read");
    }
    std::string line;
    std::getline(in, line);
    if (line + '\n' != header()) {
      throw std::runtime_error("breccia: cannot resume the CSV series " + path.string() +
                               ": its header is not the columns this run writes");
    }
    text_ = header();
    while (rows_ < keep_rows && std::getline(in, line)) {
      text_ += line;
      text_ += '\n';
      ++rows_;
    }
    if (rows_ < keep_rows) {
      throw std::runtime_error("breccia: cannot resume the CSV series " + path.string() + ": it holds " +
                               std::to_string(rows_) + " rows, the checkpoint was taken after " +
                               std::to_string(keep_rows));
    }
    flush();
  }

  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  CsvWriter(CsvWriter&& other) noexcept
      : path_(std::move(other.path_)),
        columns_(std::move(other.columns_)),
        text_(std::exchange(other.text_, std::string())),
        rows_(other.rows_),
        interval_(other.interval_),
        next_wait_(other.next_wait_),
        written_at_(other.written_at_) {}
  CsvWriter& operator=(CsvWriter&&) = delete;
  ~CsvWriter() {
    if (!text_.empty()) {
      try {
        flush();
      } catch (...) {  // a destructor must not throw; the last automatic write stays on disk
      }
    }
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
    text_ += line;
    ++rows_;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - written_at_).count() >= next_wait_) {
      flush();
    }
  }

  /// Writes the file now (through a temporary name).
  void flush() {
    const auto start = std::chrono::steady_clock::now();
    write_atomically(path_, [this](std::ostream& out) { out << text_; });
    written_at_ = std::chrono::steady_clock::now();
    // At most about 2 % of the time in writing: a slow write spaces the next ones out.
    next_wait_ = interval_ > 0.0 ? std::max(interval_, 50.0 * std::chrono::duration<double>(written_at_ - start).count()) : 0.0;
  }

  /// Seconds between automatic writes, >= 0 (0: after every row).
  void set_flush_interval(double seconds) {
    if (!(seconds >= 0.0)) {
      throw std::invalid_argument("breccia: CsvWriter flush interval = " + std::to_string(seconds) +
                                  " s is outside the allowed range [0, inf)");
    }
    interval_ = seconds;
    next_wait_ = seconds;
  }
  [[nodiscard]] double flush_interval() const noexcept { return interval_; }
  /// Rows written so far (not counting the header).
  [[nodiscard]] std::size_t rows() const noexcept { return rows_; }
  void write_row(std::initializer_list<double> values) { write_row(std::span<const double>(values.begin(), values.size())); }

  [[nodiscard]] const std::vector<std::string>& columns() const noexcept { return columns_; }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  void check_columns() const {
    if (columns_.empty()) {
      throw std::invalid_argument("breccia: CsvWriter for " + path_.string() + " needs at least one column");
    }
  }
  [[nodiscard]] std::string header() const {
    std::string line;
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      line += (c == 0 ? "" : ",") + columns_[c];
    }
    return line + '\n';
  }

  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::string text_;
  std::size_t rows_ = 0;
  double interval_ = 2.0;
  double next_wait_ = 2.0;
  std::chrono::steady_clock::time_point written_at_ = std::chrono::steady_clock::now();
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_CSV_HPP
