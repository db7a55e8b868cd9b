#include "world/rng.h"

#include <array>
#include <cmath>

#include <gtest/gtest.h>

namespace ferret::world {
namespace {

TEST(RngTest, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const auto x = a();
    EXPECT_EQ(x, b());
    differs = differs || x != c();
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, UniformIntStaysInRangeAndCoversIt) {
  Rng rng(7);
  std::array<int, 7> counts{};
  for (int i = 0; i < 70'000; ++i) {
    const std::uint32_t k = rng.UniformInt(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  for (int c : counts) EXPECT_NEAR(c, 10'000, 500);  // > 5 sigma
}

TEST(RngTest, Uniform01MeanAndBounds) {
  Rng rng(9);
  double sum = 0;
  for (int i = 0; i < 100'000; ++i) {
    const double u = rng.Uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / 100'000, 0.5, 0.005);
}

TEST(RngTest, ForkGivesAnIndependentReproducibleStream) {
  Rng a(5), b(5);
  Rng fa = a.Fork(), fb = b.Fork();
  EXPECT_EQ(fa(), fb());
  EXPECT_NE(fa(), a());
}

}  // namespace
}  // namespace ferret::world
