#include "planner/domains/tiger.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace ferret::planner::domains {

TigerValues TigerValueIteration(int heard, double discount, int max_count, int iterations) {
  const double p = Tiger::kAccuracy;
  const int n = 2 * max_count + 1;  // k in [-max_count, max_count]
  auto belief_left = [&](int k) {
    // P(tiger left | k) with odds (p / (1 - p))^k.
    const double log_odds = k * std::log(p / (1.0 - p));
    return 1.0 / (1.0 + std::exp(-log_odds));
  };
  auto q_values = [&](int k, const std::vector<double>& v) {
    const double b = belief_left(k);
    const double open_left = b * -100.0 + (1.0 - b) * 10.0;
    const double open_right = (1.0 - b) * -100.0 + b * 10.0;
    const double hear_left = b * p + (1.0 - b) * (1.0 - p);
    const int up = std::min(k + 1, max_count), down = std::max(k - 1, -max_count);
    const double listen =
        -1.0 + discount * (hear_left * v[static_cast<std::size_t>(up + max_count)] +
                           (1.0 - hear_left) * v[static_cast<std::size_t>(down + max_count)]);
    return TigerValues{listen, open_left, open_right};
  };
  std::vector<double> v(static_cast<std::size_t>(n), 0.0);
  for (int it = 0; it < iterations; ++it) {
    std::vector<double> next(v.size());
    for (int k = -max_count; k <= max_count; ++k) {
      const TigerValues q = q_values(k, v);
      next[static_cast<std::size_t>(k + max_count)] =
          std::max({q.listen, q.open_left, q.open_right});
    }
    v.swap(next);
  }
  return q_values(std::clamp(heard, -max_count, max_count), v);
}

}  // namespace ferret::planner::domains
