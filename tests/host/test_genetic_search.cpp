// The GA on objectives whose maximum is known in closed form, and against the grid.
#include "host/plan/genetic_search.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace coweld::plan {
namespace {

const SearchBox kBox{SearchPoint(0.3, -1.0, 0.2), SearchPoint(0.8, -0.5, 0.7)};

// A smooth bump with its peak value 1 at c, plus a zero "infeasible" region like the planner's.
double bump(const SearchPoint& p) {
  const SearchPoint c(0.52, -0.71, 0.43);
  if (p.x() > 0.75) return 0.0;
  return std::exp(-((p - c).squaredNorm()) / (2.0 * 0.08 * 0.08));
}

TEST(GeneticSearch, FindsKnownMaximum) {
  const SearchResult r = genetic_search(bump, kBox, GaOptions{});
  EXPECT_GT(r.best_value, 0.99);
  EXPECT_LT((r.best - SearchPoint(0.52, -0.71, 0.43)).norm(), 0.02);
  EXPECT_EQ(r.evaluations, 24 + 30 * (24 - 2));
  ASSERT_EQ(r.best_per_generation.size(), 30u);
  for (std::size_t g = 1; g < r.best_per_generation.size(); ++g) {
    EXPECT_GE(r.best_per_generation[g], r.best_per_generation[g - 1]);  // elitism: monotone
  }
}

TEST(GeneticSearch, SameSeedSameResultOtherSeedOtherPath) {
  GaOptions o;
  o.seed = 42;
  const SearchResult a = genetic_search(bump, kBox, o);
  const SearchResult b = genetic_search(bump, kBox, o);
  EXPECT_EQ(a.best, b.best);
  EXPECT_EQ(a.best_value, b.best_value);
  o.seed = 43;
  const SearchResult c = genetic_search(bump, kBox, o);
  EXPECT_NE(a.best, c.best);
}

TEST(GeneticSearch, WithinOnePercentOfGridWithTenPercentOfEvaluations) {
  const SearchResult grid = grid_search(bump, kBox, 21);
  EXPECT_EQ(grid.evaluations, 21 * 21 * 21);
  const SearchResult ga = genetic_search(bump, kBox, GaOptions{});
  EXPECT_LE(ga.evaluations * 10, grid.evaluations);
  EXPECT_GE(ga.best_value, 0.99 * grid.best_value);
}

TEST(GeneticSearch, StaysInsideTheBox) {
  // Maximum outside the box: the optimum is the nearest corner.
  auto f = [](const SearchPoint& p) { return p.x() + p.y() + p.z(); };
  const SearchResult r = genetic_search(f, kBox, GaOptions{});
  EXPECT_LE(r.best.x(), 0.8);
  EXPECT_LE(r.best.y(), -0.5);
  EXPECT_LE(r.best.z(), 0.7);
  EXPECT_NEAR(r.best_value, 0.8 - 0.5 + 0.7, 1e-3);
}

TEST(GeneticSearch, NonFiniteObjectiveNeverWins) {
  auto f = [](const SearchPoint& p) { return p.x() > 0.6 ? std::nan("") : p.x(); };
  const SearchResult r = genetic_search(f, kBox, GaOptions{});
  EXPECT_TRUE(std::isfinite(r.best_value));
  EXPECT_LE(r.best.x(), 0.6);
}

TEST(GeneticSearch, RejectsDegenerateInput) {
  SearchBox flat = kBox;
  flat.upper.y() = flat.lower.y();
  EXPECT_THROW(genetic_search(bump, flat, GaOptions{}), std::invalid_argument);
  GaOptions tiny;
  tiny.population = 2;
  EXPECT_THROW(genetic_search(bump, kBox, tiny), std::invalid_argument);
  EXPECT_THROW(grid_search(bump, kBox, 1), std::invalid_argument);
}

}  // namespace
}  // namespace coweld::plan
