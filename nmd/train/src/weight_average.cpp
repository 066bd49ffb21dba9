// Weight averaging (weight_average.hpp).
#include "nmd/train/weight_average.hpp"

#include <algorithm>
#include <utility>

#include "nmd/core/error.hpp"

namespace nmd {
namespace {

void check_matches(const std::vector<Matrix>& average, const std::vector<ag::Param*>& params) {
  if (average.size() != params.size())
    throw ValueError(
        cat("weight average: ", average.size(), " tensors for ", params.size(), " parameters"));
  for (std::size_t i = 0; i < params.size(); ++i)
    if (average[i].rows() != params[i]->rows() || average[i].cols() != params[i]->cols())
      throw ValueError(cat("weight average: tensor ", i, " is ", average[i].rows(), " x ",
                           average[i].cols(), ", parameter '", params[i]->name, "' ",
                           params[i]->rows(), " x ", params[i]->cols()));
}

}  // namespace

double average_decay(double decay, std::int64_t t) {
  const double warm = (1.0 + static_cast<double>(t)) / (10.0 + static_cast<double>(t));
  return std::min(decay, warm);
}

void update_average(std::vector<Matrix>& average, const std::vector<ag::Param*>& params,
                    double decay, std::int64_t t) {
  if (average.empty()) {
    for (const ag::Param* p : params) average.push_back(p->value);
    return;
  }
  check_matches(average, params);
  // avg + (1 - d)(w - avg) = d avg + (1 - d) w, with one rounding of the step.
  const auto step = static_cast<Scalar>(1.0 - average_decay(decay, t));
  for (std::size_t i = 0; i < params.size(); ++i)
    average[i] += step * (params[i]->value - average[i]);
}

AveragedWeights::AveragedWeights(const std::vector<ag::Param*>& params,
                                 const std::vector<Matrix>& average)
    : params_(params) {
  check_matches(average, params);
  trained_.reserve(params.size());
  for (std::size_t i = 0; i < params.size(); ++i) {
    trained_.push_back(std::move(params[i]->value));
    params[i]->value = average[i];
  }
}

AveragedWeights::~AveragedWeights() {
  for (std::size_t i = 0; i < params_.size(); ++i) params_[i]->value = std::move(trained_[i]);
}

}  // namespace nmd
