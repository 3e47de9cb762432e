#pragma once

/// @file
/// @brief Optimal one-to-one assignment of rows to columns (the Hungarian method), for matching
/// tracks to detections and tracks to ground truth.

#include <cstddef>
#include <vector>

namespace evmocap {

/// @brief A rows x cols cost matrix, row-major.
struct AssignmentProblem {
  std::size_t rows{0};
  std::size_t cols{0};
  std::vector<double> cost;  ///< rows * cols, row-major, each finite and at least 0
  double max_cost{1.0};      ///< a pair costing more is never taken
};

/// @return for each row the column it is given, or -1. Each row gets at most one column and
/// each column at most one row; among such assignments, the one that minimises the costs of the
/// pairs taken plus max_cost / 2 for each row and each column left alone (so a pair is taken
/// when that is cheaper than leaving both alone).
/// @throws ConfigError for a cost matrix of the wrong size, a negative or non-finite cost or
/// max_cost.
[[nodiscard]] std::vector<int> min_cost_assignment(const AssignmentProblem& problem);

}  // namespace evmocap
