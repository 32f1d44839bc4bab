// A test's threads: the thread count and the parallel threshold the test sets, put back as they were
// when it ends (also when an assertion ends it early).
#ifndef BRECCIA_TESTS_THREADS_HPP
#define BRECCIA_TESTS_THREADS_HPP

#include "breccia/core/parallel.hpp"

#include <cstddef>

namespace breccia::testing {

class ThreadSettings {
 public:
  /// Keeps the present settings; `threshold`: the parallel threshold while the object lives (0: every
  /// loop parallel, however short).
  explicit ThreadSettings(std::size_t threshold) : ThreadSettings() { set_parallel_threshold(threshold); }
  ThreadSettings() : threads_(thread_count()), threshold_(parallel_threshold()) {}
  ThreadSettings(const ThreadSettings&) = delete;
  ThreadSettings& operator=(const ThreadSettings&) = delete;
  ~ThreadSettings() {
    set_thread_count(threads_);
    set_parallel_threshold(threshold_);
  }

 private:
  int threads_;
  std::size_t threshold_;
};

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_THREADS_HPP
