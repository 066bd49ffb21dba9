// The Linear layer: one stateless node y = W x + b; wide inputs split between threads.
#include "nmd/layers/linear.hpp"

#include <cmath>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/kernels/linear.hpp"
#include "threads.hpp"

namespace nmd::layers {
namespace {

// Below this many columns a second thread costs more than it saves.
constexpr Index kMinColsPerThread = 32;

int threads_for(Index cols, int threads) {
  return static_cast<int>(std::max<Index>(1, std::min<Index>(threads, cols / kMinColsPerThread)));
}

// inputs: x, W, b; iattr[0]: the thread count.
void linear_backward(ag::Tape& tape, const ag::Node& self) {
  const Matrix& x = tape.value(self.inputs[0]);
  const Matrix& w = tape.value(self.inputs[1]);
  const Matrix& dy = self.grad;
  const bool want_dx = tape.needs_grad(self.inputs[0]);
  const bool want_dw = tape.needs_grad(self.inputs[1]);
  const bool want_db = tape.needs_grad(self.inputs[2]);
  Matrix* dx = want_dx ? &tape.grad(self.inputs[0]) : nullptr;
  Matrix* dw = want_dw ? &tape.grad(self.inputs[1]) : nullptr;
  Matrix* db = want_db ? &tape.grad(self.inputs[2]) : nullptr;
  const int nt = static_cast<int>(self.iattr[0]);
  // Thread k: rows of dW and db (dy's rows), columns of dx: disjoint writes.
  detail::run_threads(nt, [&](int k) {
    const detail::Range rows = detail::split(w.rows(), nt, k);
    if (dw != nullptr || db != nullptr) {
      Matrix scratch_w, scratch_b;  // only when one of the two is frozen (rare)
      if (dw == nullptr) scratch_w = Matrix::Zero(rows.size, w.cols());
      if (db == nullptr) scratch_b = Matrix::Zero(rows.size, 1);
      kernels::linear_backward_weights<Scalar>(
          x, dy.middleRows(rows.begin, rows.size),
          dw ? MatRef<Scalar>(dw->middleRows(rows.begin, rows.size)) : MatRef<Scalar>(scratch_w),
          db ? MatRef<Scalar>(db->middleRows(rows.begin, rows.size)) : MatRef<Scalar>(scratch_b));
    }
    if (dx != nullptr) {
      const detail::Range cols = detail::split(x.cols(), nt, k);
      kernels::linear_backward_input<Scalar>(w, dy.middleCols(cols.begin, cols.size),
                                             dx->middleCols(cols.begin, cols.size));
    }
  });
}

}  // namespace

Linear::Linear(const std::string& prefix, Index in_features, Index out_features, Rng& rng)
    : weight(schema::param(prefix, schema::kWeight), out_features, in_features),
      bias(schema::param(prefix, schema::kBias), out_features, 1) {
  if (in_features < 1 || out_features < 1)
    throw ValueError(cat("Linear '", prefix, "': sizes must be positive, got ", in_features, " -> ",
                         out_features));
  // PyTorch: kaiming_uniform(a=sqrt(5)) on the weight gives U(-1/sqrt(in), 1/sqrt(in)), as the
  // bias.
  const double bound = 1.0 / std::sqrt(static_cast<double>(in_features));
  rng.fill_uniform(weight.value, -bound, bound);
  rng.fill_uniform(bias.value, -bound, bound);
}

void Linear::set_num_threads(int n) {
  if (n < 1)
    throw ValueError(cat("Linear '", weight.name, "': thread count must be >= 1, got ", n));
  threads_ = n;
}

ag::Var Linear::forward(ag::Var x) {
  if (!x.valid()) throw ValueError(cat("Linear '", weight.name, "': empty input handle"));
  if (x.rows() != in_features())
    throw ShapeError(cat("Linear '", weight.name, "': input is ", shape_str(x.rows(), x.cols()),
                         ", expected ", in_features(), " rows"));
  ag::Tape& tape = *x.tape;
  const Index n = x.cols();
  const ag::Var y = tape.push("linear", out_features(), n,
                              {x, tape.param(weight), tape.param(bias)}, &linear_backward);
  const int nt = threads_for(n, threads_);
  tape.mutable_node(y).iattr[0] = nt;
  const Matrix& xv = tape.value(x.id);
  Matrix& yv = tape.mutable_value(y);
  detail::run_threads(nt, [&](int k) {  // thread k: a column range of y
    const detail::Range cols = detail::split(n, nt, k);
    kernels::linear_forward<Scalar>(weight.value, bias.value, xv.middleCols(cols.begin, cols.size),
                                    yv.middleCols(cols.begin, cols.size));
  });
  return y;
}

}  // namespace nmd::layers
