#pragma once

// A one-line progress bar on stderr, shown only on a terminal and only for work that has
// already taken longer than a second.

#include <chrono>
#include <cstdint>
#include <string>

namespace evmocap::cli {

class ProgressBar {
 public:
  /// @param label what is being done ("reading", "converting").
  explicit ProgressBar(std::string label);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// @brief Reports progress; cheap to call often (redraws at most 10 times a second).
  void update(std::uint64_t done, std::uint64_t total);
  /// @brief Clears the line.
  void finish();

 private:
  std::string label_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  bool enabled_;
  bool drawn_{false};
};

}  // namespace evmocap::cli
