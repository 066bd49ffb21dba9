// The numbers of the protocol: confusion matrices (true label x predicted
// label), accuracies, and the mean and sample standard deviation over trials.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "nmd/core/types.hpp"

namespace nmd::eval {

class Confusion {
 public:
  explicit Confusion(int classes = 0);
  // Throws ValueError for a label outside [0, classes).
  void add(int truth, int predicted);
  void merge(const Confusion& other);  // same number of classes

  int classes() const { return static_cast<int>(counts_.rows()); }
  Index count(int truth, int predicted) const { return counts_(truth, predicted); }
  Index total() const { return counts_.sum(); }
  Index correct() const { return counts_.diagonal().sum(); }
  // correct / total; 0 for an empty matrix.
  double accuracy() const;
  // Rows: true label, columns: predicted.
  const Eigen::Matrix<Index, Eigen::Dynamic, Eigen::Dynamic>& counts() const { return counts_; }

 private:
  Eigen::Matrix<Index, Eigen::Dynamic, Eigen::Dynamic> counts_;
};

// Mean and SAMPLE standard deviation (divisor n - 1; 0 for a single value).
struct MeanStd {
  double mean = 0;
  double std = 0;
};
// Throws ValueError for no values.
MeanStd mean_std(const std::vector<double>& values);

}  // namespace nmd::eval
