#ifndef BRECCIA_IO_PROGRESS_HPP
#define BRECCIA_IO_PROGRESS_HPP

/// A progress line for long runs: step, simulated time, steps per second and the time left, printed at
/// most every `interval` seconds of wall time.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace breccia::io {

class ProgressLine {
 public:
  using clock = std::chrono::steady_clock;

  /// total_steps: the steps the run will take (0 if unknown); stream: where to print (stderr by default).
  explicit ProgressLine(std::uint64_t total_steps, double interval_seconds = 2.0, std::FILE* stream = stderr)
      : total_(total_steps), interval_(interval_seconds), stream_(stream), start_(clock::now()), last_(start_) {}

  /// Call after every step (cheap: reads the clock only every 64 calls).
  void update(std::uint64_t step, double simulated_time) {
    if ((++calls_ & 63U) != 0 && step != total_) {
      return;
    }
    const auto now = clock::now();
    if (std::chrono::duration<double>(now - last_).count() < interval_ && step != total_) {
      return;
    }
    last_ = now;
    std::fputs(format(step, simulated_time, std::chrono::duration<double>(now - start_).count()).c_str(), stream_);
    std::fputc('\n', stream_);
    std::fflush(stream_);
  }

  /// The line for a given state (exposed for tests and custom printing).
  [[nodiscard]] std::string format(std::uint64_t step, double simulated_time, double elapsed_seconds) const {
    const double rate = elapsed_seconds > 0.0 ? static_cast<double>(step - first_step_) / elapsed_seconds : 0.0;
    char buffer[200];
    if (total_ > 0) {
      const double left = rate > 0.0 ? static_cast<double>(total_ - step) / rate : 0.0;
      std::snprintf(buffer, sizeof buffer, "step %llu/%llu (%.0f%%)  t = %.6g s  %.4g steps/s  %s left",
                    static_cast<unsigned long long>(step), static_cast<unsigned long long>(total_),
                    100.0 * static_cast<double>(step) / static_cast<double>(total_), simulated_time, rate,
                    duration(left).c_str());
    } else {
      std::snprintf(buffer, sizeof buffer, "step %llu  t = %.6g s  %.4g steps/s", static_cast<unsigned long long>(step),
                    simulated_time, rate);
    }
    return buffer;
  }

  /// Steps counted from this one (for runs that resume at a step other than 0).
  void set_first_step(std::uint64_t step) noexcept { first_step_ = step; }

  [[nodiscard]] static std::string duration(double seconds) {
    char buffer[64];
    if (seconds < 60.0) {
      std::snprintf(buffer, sizeof buffer, "%.0f s", seconds);
    } else if (seconds < 3600.0) {
      std::snprintf(buffer, sizeof buffer, "%.0f min %02.0f s", std::floor(seconds / 60.0),
                    seconds - 60.0 * std::floor(seconds / 60.0));
    } else {
      std::snprintf(buffer, sizeof buffer, "%.0f h %02.0f min", std::floor(seconds / 3600.0),
                    std::floor((seconds - 3600.0 * std::floor(seconds / 3600.0)) / 60.0));
    }
    return buffer;
  }

 private:
  std::uint64_t total_;
  double interval_;
  std::FILE* stream_;
  clock::time_point start_;
  clock::time_point last_;
  std::uint64_t calls_ = 0;
  std::uint64_t first_step_ = 0;
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_PROGRESS_HPP
