#include <dlib/optimization/max_cost_assignment.h>

#include <cmath>
#include <evmocap/core/assignment.hpp>
#include <evmocap/core/error.hpp>

namespace evmocap {

std::vector<int> min_cost_assignment(const AssignmentProblem& problem) {
  const std::size_t rows = problem.rows;
  const std::size_t cols = problem.cols;
  if (problem.cost.size() != rows * cols)
    throw ConfigError("cost", "holds " + std::to_string(problem.cost.size()) +
                                  " entries, not rows x cols = " + std::to_string(rows * cols));
  if (!(std::isfinite(problem.max_cost) && problem.max_cost >= 0.0))
    throw ConfigError("max_cost", "must be finite and at least 0");
  std::vector<int> assigned(rows, -1);
  if (rows == 0 || cols == 0) return assigned;
  // dlib's Hungarian method maximises integer profits over a square matrix. The square is
  // [cost, leave row i alone; leave column j alone, 0]: rows + cols on each side, so that any
  // set of rows and columns can be left alone, each at max_cost / 2.
  const std::size_t n = rows + cols;
  const double scale = 1e6 / std::max(problem.max_cost, 1e-9);
  const auto to_units = [&](double cost) { return static_cast<long>(std::llround(cost * scale)); };
  const long forbidden = to_units(problem.max_cost) * 4 + 4;
  const long alone = to_units(problem.max_cost / 2.0);
  dlib::matrix<long> profit(static_cast<long>(n), static_cast<long>(n));
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t c = 0; c < n; ++c) {
      long cost = 0;
      if (r < rows && c < cols) {
        const double value = problem.cost[r * cols + c];
        if (!(std::isfinite(value) && value >= 0.0))
          throw ConfigError("cost", "entry (" + std::to_string(r) + ", " + std::to_string(c) +
                                        ") is negative or not finite");
        cost = value > problem.max_cost ? forbidden : to_units(value);
      } else if (r < rows) {
        cost = c - cols == r ? alone : forbidden;
      } else if (c < cols) {
        cost = r - rows == c ? alone : forbidden;
      }
      profit(static_cast<long>(r), static_cast<long>(c)) = forbidden - cost;
    }
  const std::vector<long> columns = dlib::max_cost_assignment(profit);
  for (std::size_t r = 0; r < rows; ++r) {
    const auto c = static_cast<std::size_t>(columns[r]);
    if (c < cols && problem.cost[r * cols + c] <= problem.max_cost)
      assigned[r] = static_cast<int>(c);
  }
  return assigned;
}

}  // namespace evmocap
