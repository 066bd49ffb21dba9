// Confusion matrices and statistics over trials.
#include "nmd/eval/metrics.hpp"

#include <cmath>

#include "nmd/core/error.hpp"

namespace nmd::eval {

Confusion::Confusion(int classes) {
  if (classes < 0) throw ValueError(cat("Confusion: ", classes, " classes"));
  counts_.setZero(classes, classes);
}

void Confusion::add(int truth, int predicted) {
  if (truth < 0 || truth >= classes() || predicted < 0 || predicted >= classes())
    throw ValueError(
        cat("Confusion::add: labels ", truth, " and ", predicted, " outside [0, ", classes(), ")"));
  ++counts_(truth, predicted);
}

void Confusion::merge(const Confusion& other) {
  if (other.classes() != classes())
    throw ValueError(cat("Confusion::merge: ", other.classes(), " classes into ", classes()));
  counts_ += other.counts_;
}

double Confusion::accuracy() const {
  const Index n = total();
  return n == 0 ? 0.0 : static_cast<double>(correct()) / static_cast<double>(n);
}

MeanStd mean_std(const std::vector<double>& values) {
  if (values.empty()) throw ValueError("mean_std: no values");
  const double n = static_cast<double>(values.size());
  double sum = 0;
  for (double v : values) sum += v;
  MeanStd r;
  r.mean = sum / n;
  if (values.size() > 1) {
    double sq = 0;
    for (double v : values) sq += (v - r.mean) * (v - r.mean);
    r.std = std::sqrt(sq / (n - 1));
  }
  return r;
}

}  // namespace nmd::eval
