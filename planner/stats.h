// Mean and 95 % confidence half-width of a sample (Student's t), and the paired difference of
// two planners' trials, for the benchmark tables.
#pragma once

#include <cmath>
#include <vector>

namespace ferret::planner {

struct MeanCi {
  double mean = 0.0;
  double ci95 = 0.0;  // half-width; 0 for fewer than two values
};

// Two-sided 97.5 % quantile of Student's t with `df` degrees of freedom (1.96 beyond 30).
inline double StudentT975(int df) {
  static const double table[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (df < 1) return 0.0;
  return df <= 30 ? table[df - 1] : 1.96;
}

inline MeanCi MeanWithCi95(const std::vector<double>& v) {
  MeanCi s;
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0.0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    const double sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
    s.ci95 =
        StudentT975(static_cast<int>(v.size()) - 1) * sd / std::sqrt(static_cast<double>(v.size()));
  }
  return s;
}

// The difference mine[i] - theirs[i] over the trials both have (NaN marks a trial one lacks):
// for runs whose trial i met the same random draws (the benchmarks' seed + i), a tighter
// comparison than two independent means.
struct PairedDifference {
  MeanCi difference;
  int trials = 0;  // pairs compared
  int higher = 0, lower = 0, equal = 0;
};

inline PairedDifference Paired(const std::vector<double>& mine, const std::vector<double>& theirs) {
  PairedDifference p;
  std::vector<double> d;
  for (std::size_t i = 0; i < mine.size() && i < theirs.size(); ++i) {
    if (std::isnan(mine[i]) || std::isnan(theirs[i])) continue;
    d.push_back(mine[i] - theirs[i]);
    p.higher += d.back() > 0 ? 1 : 0;
    p.lower += d.back() < 0 ? 1 : 0;
    p.equal += d.back() == 0 ? 1 : 0;
  }
  p.trials = static_cast<int>(d.size());
  p.difference = MeanWithCi95(d);
  return p;
}

}  // namespace ferret::planner
