#include <gtest/gtest.h>

#include <algorithm>
#include <evmocap/core/assignment.hpp>
#include <evmocap/core/error.hpp>
#include <numeric>
#include <random>

namespace evmocap {
namespace {

/// The objective min_cost_assignment promises, for checking it against brute force.
double objective(const AssignmentProblem& p, const std::vector<int>& assigned) {
  double total = 0.0;
  std::vector<char> column_taken(p.cols, 0);
  for (std::size_t r = 0; r < p.rows; ++r) {
    if (assigned[r] < 0) {
      total += p.max_cost / 2.0;
      continue;
    }
    const auto c = static_cast<std::size_t>(assigned[r]);
    total += p.cost[r * p.cols + c];
    column_taken[c] = 1;
  }
  for (const char taken : column_taken) total += taken ? 0.0 : p.max_cost / 2.0;
  return total;
}

/// Every assignment of rows to distinct columns or none, by recursion.
void best_by_search(const AssignmentProblem& p, std::size_t row, std::vector<int>& current,
                    std::vector<char>& taken, double& best) {
  if (row == p.rows) {
    best = std::min(best, objective(p, current));
    return;
  }
  current[row] = -1;
  best_by_search(p, row + 1, current, taken, best);
  for (std::size_t c = 0; c < p.cols; ++c) {
    if (taken[c] || p.cost[row * p.cols + c] > p.max_cost) continue;
    taken[c] = 1;
    current[row] = static_cast<int>(c);
    best_by_search(p, row + 1, current, taken, best);
    taken[c] = 0;
  }
  current[row] = -1;
}

TEST(Assignment, TakesTheCheapestPairingNotTheGreedyOne) {
  // Greedy takes (0, 0) at 1 and must then pay 9 for (1, 1); the optimum is 2 + 2.
  AssignmentProblem p{2, 2, {1.0, 2.0, 2.0, 9.0}, 20.0};
  EXPECT_EQ(min_cost_assignment(p), (std::vector<int>{1, 0}));
}

TEST(Assignment, NeverTakesAPairAboveTheMaximum) {
  AssignmentProblem p{2, 2, {1.0, 50.0, 50.0, 50.0}, 10.0};
  EXPECT_EQ(min_cost_assignment(p), (std::vector<int>{0, -1}));
}

TEST(Assignment, MoreRowsThanColumnsAndEmptySides) {
  AssignmentProblem p{3, 1, {5.0, 1.0, 3.0}, 10.0};
  EXPECT_EQ(min_cost_assignment(p), (std::vector<int>{-1, 0, -1}));
  EXPECT_EQ(min_cost_assignment({2, 0, {}, 1.0}), (std::vector<int>{-1, -1}));
  EXPECT_TRUE(min_cost_assignment({0, 3, {}, 1.0}).empty());
}

TEST(Assignment, MatchesAnExhaustiveSearchOnRandomProblems) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> cost(0.0, 10.0);
  for (int trial = 0; trial < 200; ++trial) {
    AssignmentProblem p;
    p.rows = 1 + random() % 5;
    p.cols = 1 + random() % 5;
    p.max_cost = 1.0 + cost(random);
    for (std::size_t i = 0; i < p.rows * p.cols; ++i) p.cost.push_back(cost(random));
    const std::vector<int> assigned = min_cost_assignment(p);
    std::vector<int> current(p.rows, -1);
    std::vector<char> taken(p.cols, 0);
    double best = 1e300;
    best_by_search(p, 0, current, taken, best);
    EXPECT_NEAR(objective(p, assigned), best, 1e-4) << "trial " << trial;
    std::vector<int> columns;
    for (const int c : assigned)
      if (c >= 0) columns.push_back(c);
    std::sort(columns.begin(), columns.end());
    EXPECT_EQ(std::adjacent_find(columns.begin(), columns.end()), columns.end());
  }
}

TEST(Assignment, RefusesAMatrixOfTheWrongSizeOrABadCost) {
  EXPECT_THROW((void)min_cost_assignment({2, 2, {1.0, 2.0, 3.0}, 5.0}), ConfigError);
  EXPECT_THROW((void)min_cost_assignment({1, 2, {1.0, -2.0}, 5.0}), ConfigError);
  EXPECT_THROW((void)min_cost_assignment({1, 1, {1.0}, -1.0}), ConfigError);
}

}  // namespace
}  // namespace evmocap
