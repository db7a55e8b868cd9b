// Mean and 95 % confidence half-width of a sample (Student's t), for the benchmark tables.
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

}  // namespace ferret::planner
