// The differentiable ops: each forward computes its value eagerly into the node
// pushed on the tape, and its backward sits directly under it (micrograd style).
// Shapes: a is R x C (features in rows, samples in columns); g is the gradient of
// the op's output, gA the gradient buffer of input A. Backwards ACCUMULATE (+=)
// and only touch inputs that need a gradient (tape.needs_grad).
//
// Node references: push() may grow the tape, so every op fetches the values of
// its inputs AFTER pushing its own node.
#include "nmd/autograd/ops.hpp"

#include <cmath>
#include <limits>

namespace nmd::ag {
namespace {

// The tape of an op's first input; throws on an empty handle (the other inputs
// are checked by push(), which also rejects Vars of another tape).
Tape& tape_of(Var a, const char* op) {
  if (!a.valid()) throw ValueError(cat(op, ": empty Var handle"));
  return *a.tape;
}

// "add: 3x4 vs 5x1"
[[noreturn]] void throw_shapes(const char* op, const Matrix& a, const Matrix& b,
                               const char* expected) {
  throw ShapeError(cat(op, ": ", shape_str(a), " vs ", shape_str(b), " (", expected, ")"));
}

void require_same_shape(const char* op, const Matrix& a, const Matrix& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) throw_shapes(op, a, b, "shapes must match");
}

void require_nonempty(const char* op, const Matrix& a) {
  if (a.size() == 0) throw ShapeError(cat(op, ": empty input ", shape_str(a)));
}

// How the second operand of an element-wise op is broadcast over the first.
enum Broadcast : Index { kSame = 0, kColumn = 1, kRow = 2 };

Broadcast broadcast_of(const char* op, const Matrix& a, const Matrix& b) {
  if (b.rows() == a.rows() && b.cols() == a.cols()) return kSame;
  if (b.rows() == a.rows() && b.cols() == 1) return kColumn;  // R x 1: one value per row
  if (b.rows() == 1 && b.cols() == a.cols()) return kRow;     // 1 x C: one value per column
  throw_shapes(op, a, b, "b must be RxC, Rx1 or 1xC");
}

// Adds the gradient g of a broadcast operand into gb: summed over the broadcast axis.
template <typename G>
void accumulate_broadcast(Matrix& gb, const G& g, Index mode) {
  if (mode == kSame) {
    gb += g;
  } else if (mode == kColumn) {
    gb.col(0) += g.rowwise().sum();  // d/db_i = sum_j g_ij
  } else {
    gb.row(0) += g.colwise().sum();  // d/db_j = sum_i g_ij
  }
}

// log softmax of one column split as (c - m) - s with m = max(c) and
// s = log(sum(exp(c - m))), evaluated in that order (as torch does) so the top
// class keeps full precision: log_softmax_i = (c_i - m) - s.
struct ShiftedLse {
  Scalar max;
  Scalar log_sum;  // log(sum(exp(c - max)))
};
template <typename Col>
ShiftedLse shifted_lse(const Col& c) {
  const Scalar m = c.maxCoeff();
  return {m, std::log((c.array() - m).exp().sum())};
}

}  // namespace

// ---- linear algebra -------------------------------------------------------------

// y = a b: (M x K) (K x N) -> M x N
static void matmul_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  if (t.needs_grad(ia)) t.grad(ia).noalias() += self.grad * t.value(ib).transpose();  // gA = g b^T
  if (t.needs_grad(ib)) t.grad(ib).noalias() += t.value(ia).transpose() * self.grad;  // gB = a^T g
}
Var matmul(Var a, Var b) {
  Tape& t = tape_of(a, "matmul");
  if (a.cols() != b.rows())
    throw_shapes("matmul", a.value(), b.value(), "a.cols must equal b.rows");
  Var out = t.push("matmul", a.rows(), b.cols(), {a, b}, &matmul_backward);
  t.mutable_value(out).noalias() = t.value(a.id) * t.value(b.id);
  return out;
}

// y = a^T b (a: K x M, b: K x N -> M x N; a Gram matrix when b is a).
// dL/da = b g^T  (y_ij = sum_k a_ki b_kj: dy_ij/da_ki = b_kj), dL/db = a g.
static void matmul_tn_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  if (t.needs_grad(ia)) t.grad(ia).noalias() += t.value(ib) * self.grad.transpose();
  if (t.needs_grad(ib)) t.grad(ib).noalias() += t.value(ia) * self.grad;
}
Var matmul_tn(Var a, Var b) {
  Tape& t = tape_of(a, "matmul_tn");
  if (a.rows() != b.rows())
    throw_shapes("matmul_tn", a.value(), b.value(), "a.rows must equal b.rows");
  Var out = t.push("matmul_tn", a.cols(), b.cols(), {a, b}, &matmul_tn_backward);
  t.mutable_value(out).noalias() = t.value(a.id).transpose() * t.value(b.id);
  return out;
}

// ---- element-wise with broadcasting ---------------------------------------------

// y = a + s b (add: s = 1, sub: s = -1), b broadcast per iattr[0].
static void add_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  if (t.needs_grad(ia)) t.grad(ia) += self.grad;  // dy/da = 1
  if (t.needs_grad(ib)) {
    if (self.attr[0] > 0) {
      accumulate_broadcast(t.grad(ib), self.grad, self.iattr[0]);  // dy/db = 1
    } else {
      accumulate_broadcast(t.grad(ib), -self.grad, self.iattr[0]);  // dy/db = -1
    }
  }
}
namespace {
Var add_signed(const char* op, Var a, Var b, Scalar sign) {
  Tape& t = tape_of(a, op);
  const Broadcast mode = broadcast_of(op, a.value(), b.value());
  Var out = t.push(op, a.rows(), a.cols(), {a, b}, &add_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = sign;
  n.iattr[0] = mode;
  const Matrix& x = t.value(a.id);
  const Matrix& y = t.value(b.id);
  // Broadcast operands stay plain blocks: colwise() + (s * col) would evaluate
  // the scaled column into a heap temporary on every call.
  if (mode == kSame) {
    if (sign > 0)
      n.value.noalias() = x + y;
    else
      n.value.noalias() = x - y;
  } else if (mode == kColumn) {
    if (sign > 0)
      n.value.noalias() = x.colwise() + y.col(0);
    else
      n.value.noalias() = x.colwise() - y.col(0);
  } else {
    if (sign > 0)
      n.value.noalias() = x.rowwise() + y.row(0);
    else
      n.value.noalias() = x.rowwise() - y.row(0);
  }
  return out;
}
}  // namespace
Var add(Var a, Var b) {
  return add_signed("add", a, b, Scalar(1));
}
Var sub(Var a, Var b) {
  return add_signed("sub", a, b, Scalar(-1));
}

// y = a .* b, b broadcast per iattr[0].
static void mul_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  const Matrix& a = t.value(ia);
  const Matrix& b = t.value(ib);
  const Index mode = self.iattr[0];
  if (t.needs_grad(ia)) {  // gA = g .* b (b broadcast)
    Matrix& ga = t.grad(ia);
    if (mode == kSame) {
      ga.array() += self.grad.array() * b.array();
    } else if (mode == kColumn) {
      ga.array() += self.grad.array().colwise() * b.col(0).array();
    } else {
      ga.array() += self.grad.array().rowwise() * b.row(0).array();
    }
  }
  if (t.needs_grad(ib))  // gB = g .* a, summed over the broadcast axis
    accumulate_broadcast(t.grad(ib), (self.grad.array() * a.array()).matrix(), mode);
}
Var mul(Var a, Var b) {
  Tape& t = tape_of(a, "mul");
  const Broadcast mode = broadcast_of("mul", a.value(), b.value());
  Var out = t.push("mul", a.rows(), a.cols(), {a, b}, &mul_backward);
  Node& n = t.mutable_node(out);
  n.iattr[0] = mode;
  const Matrix& x = t.value(a.id);
  const Matrix& y = t.value(b.id);
  if (mode == kSame) {
    n.value.array() = x.array() * y.array();
  } else if (mode == kColumn) {
    n.value.array() = x.array().colwise() * y.col(0).array();
  } else {
    n.value.array() = x.array().rowwise() * y.row(0).array();
  }
  return out;
}

// y = s a (s = attr[0]); also the backward of gradient_reversal (s = -lambda).
static void scale_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia)) t.grad(ia) += self.attr[0] * self.grad;  // dy/da = s
}
Var scale(Var a, Scalar s) {
  Tape& t = tape_of(a, "scale");
  Var out = t.push("scale", a.rows(), a.cols(), {a}, &scale_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = s;
  n.value.noalias() = s * t.value(a.id);
  return out;
}

// y = a + s
static void add_scalar_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia)) t.grad(ia) += self.grad;  // dy/da = 1
}
Var add_scalar(Var a, Scalar s) {
  Tape& t = tape_of(a, "add_scalar");
  Var out = t.push("add_scalar", a.rows(), a.cols(), {a}, &add_scalar_backward);
  t.mutable_value(out).array() = t.value(a.id).array() + s;
  return out;
}

// y = 1 / (1 + exp(-a))
static void sigmoid_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia))  // dy/da = y (1 - y)
    t.grad(ia).array() += self.grad.array() * self.value.array() * (1 - self.value.array());
}
Var sigmoid(Var a) {
  Tape& t = tape_of(a, "sigmoid");
  Var out = t.push("sigmoid", a.rows(), a.cols(), {a}, &sigmoid_backward);
  t.mutable_value(out).array() = (1 + (-t.value(a.id).array()).exp()).inverse();
  return out;
}

// y = tanh(a)
static void tanh_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia))  // dy/da = 1 - y^2
    t.grad(ia).array() += self.grad.array() * (1 - self.value.array().square());
}
Var tanh(Var a) {
  Tape& t = tape_of(a, "tanh");
  Var out = t.push("tanh", a.rows(), a.cols(), {a}, &tanh_backward);
  t.mutable_value(out).array() = t.value(a.id).array().tanh();
  return out;
}

// y = exp(a)
static void exp_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia)) t.grad(ia).array() += self.grad.array() * self.value.array();  // dy/da = y
}
Var exp(Var a) {
  Tape& t = tape_of(a, "exp");
  Var out = t.push("exp", a.rows(), a.cols(), {a}, &exp_backward);
  t.mutable_value(out).array() = t.value(a.id).array().exp();
  return out;
}

// y = log(a), a > 0
static void log_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia))  // dy/da = 1 / a
    t.grad(ia).array() += self.grad.array() / t.value(ia).array();
}
Var log(Var a) {
  Tape& t = tape_of(a, "log");
  const Matrix& x = a.value();
  if (!(x.array() > 0).all()) {  // also catches NaN
    for (Index j = 0; j < x.cols(); ++j)
      for (Index i = 0; i < x.rows(); ++i)
        if (!(x(i, j) > 0))
          throw ValueError(cat("log: entry (", i, ", ", j, ") of the ", shape_str(x), " input is ",
                               x(i, j), "; log needs positive values"));
  }
  Var out = t.push("log", a.rows(), a.cols(), {a}, &log_backward);
  t.mutable_value(out).array() = t.value(a.id).array().log();
  return out;
}

// y = a^2
static void square_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia))  // dy/da = 2 a
    t.grad(ia).array() += 2 * self.grad.array() * t.value(ia).array();
}
Var square(Var a) {
  Tape& t = tape_of(a, "square");
  Var out = t.push("square", a.rows(), a.cols(), {a}, &square_backward);
  t.mutable_value(out).array() = t.value(a.id).array().square();
  return out;
}

// y = min(max(a, lo), hi), lo = attr[0], hi = attr[1]
static void clamp_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  const auto x = t.value(ia).array();
  // dy/da = 1 where lo <= a <= hi (bounds included, as torch.clamp), else 0
  t.grad(ia).array() +=
      (x >= self.attr[0] && x <= self.attr[1]).select(self.grad.array(), Scalar(0));
}
Var clamp(Var a, Scalar lo, Scalar hi) {
  Tape& t = tape_of(a, "clamp");
  if (!(lo <= hi))
    throw ValueError(cat("clamp: the bounds must satisfy lo <= hi, got [", lo, ", ", hi, "]"));
  Var out = t.push("clamp", a.rows(), a.cols(), {a}, &clamp_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = lo;
  n.attr[1] = hi;
  n.value.array() = t.value(a.id).array().max(lo).min(hi);
  return out;
}

// ---- reductions -------------------------------------------------------------------

// y = s sum(a) -> 1 x 1 (sum_all: s = 1, mean_all: s = 1/(R C))
static void sum_all_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (t.needs_grad(ia)) t.grad(ia).array() += self.attr[0] * self.grad(0, 0);  // dy/da_ij = s
}
namespace {
Var sum_all_scaled(const char* op, Var a, bool mean) {
  Tape& t = tape_of(a, op);
  if (mean) require_nonempty(op, a.value());
  Var out = t.push(op, 1, 1, {a}, &sum_all_backward);
  Node& n = t.mutable_node(out);
  const Matrix& x = t.value(a.id);
  n.attr[0] = mean ? Scalar(1) / static_cast<Scalar>(x.size()) : Scalar(1);
  n.value(0, 0) = n.attr[0] * x.sum();
  return out;
}
}  // namespace
Var sum_all(Var a) {
  return sum_all_scaled("sum_all", a, false);
}
Var mean_all(Var a) {
  return sum_all_scaled("mean_all", a, true);
}

// y_j = s sum_i a_ij -> 1 x C (sum_rows: s = 1, mean_rows: s = 1/R)
static void sum_rows_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  Matrix& ga = t.grad(ia);
  for (Index j = 0; j < ga.cols();
       ++j)  // dy_j/da_ij = s (a loop: rowwise() += (s * row) allocates)
    ga.col(j).array() += self.attr[0] * self.grad(0, j);
}
namespace {
Var sum_rows_scaled(const char* op, Var a, bool mean) {
  Tape& t = tape_of(a, op);
  if (mean) require_nonempty(op, a.value());
  Var out = t.push(op, 1, a.cols(), {a}, &sum_rows_backward);
  Node& n = t.mutable_node(out);
  const Matrix& x = t.value(a.id);
  n.attr[0] = mean ? Scalar(1) / static_cast<Scalar>(x.rows()) : Scalar(1);
  n.value.noalias() = n.attr[0] * x.colwise().sum();
  return out;
}
}  // namespace
Var sum_rows(Var a) {
  return sum_rows_scaled("sum_rows", a, false);
}
Var mean_rows(Var a) {
  return sum_rows_scaled("mean_rows", a, true);
}

// y_i = s sum_j a_ij -> R x 1 (sum_cols: s = 1, mean_cols: s = 1/C)
static void sum_cols_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  Matrix& ga = t.grad(ia);
  for (Index j = 0; j < ga.cols(); ++j)
    ga.col(j) += self.attr[0] * self.grad.col(0);  // dy_i/da_ij = s
}
namespace {
Var sum_cols_scaled(const char* op, Var a, bool mean) {
  Tape& t = tape_of(a, op);
  if (mean) require_nonempty(op, a.value());
  Var out = t.push(op, a.rows(), 1, {a}, &sum_cols_backward);
  Node& n = t.mutable_node(out);
  const Matrix& x = t.value(a.id);
  n.attr[0] = mean ? Scalar(1) / static_cast<Scalar>(x.cols()) : Scalar(1);
  n.value.noalias() = n.attr[0] * x.rowwise().sum();
  return out;
}
}  // namespace
Var sum_cols(Var a) {
  return sum_cols_scaled("sum_cols", a, false);
}
Var mean_cols(Var a) {
  return sum_cols_scaled("mean_cols", a, true);
}

// y = sum_ij a_ij b_ij -> 1 x 1
static void dot_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  const Scalar g = self.grad(0, 0);
  if (t.needs_grad(ia)) t.grad(ia) += g * t.value(ib);  // dy/da = b
  if (t.needs_grad(ib)) t.grad(ib) += g * t.value(ia);  // dy/db = a
}
Var dot(Var a, Var b) {
  Tape& t = tape_of(a, "dot");
  require_same_shape("dot", a.value(), b.value());
  Var out = t.push("dot", 1, 1, {a, b}, &dot_backward);
  t.mutable_value(out)(0, 0) = (t.value(a.id).array() * t.value(b.id).array()).sum();
  return out;
}

// ---- structure ----------------------------------------------------------------------

// y = [p_0; p_1; ...] (iattr[0] = 1) or [p_0, p_1, ...] (iattr[0] = 0): each part's
// gradient is its block of g.
static void concat_backward(Tape& t, const Node& self) {
  const bool along_rows = self.iattr[0] != 0;
  Index offset = 0;
  for (int k = 0; k < self.num_inputs; ++k) {
    const int ip = self.input(k);
    const Matrix& p = t.value(ip);
    if (along_rows) {
      if (t.needs_grad(ip)) t.grad(ip) += self.grad.middleRows(offset, p.rows());
      offset += p.rows();
    } else {
      if (t.needs_grad(ip)) t.grad(ip) += self.grad.middleCols(offset, p.cols());
      offset += p.cols();
    }
  }
}
namespace {
// parts[0, count): a pointer and a count so braced lists and vectors both work without copies.
Var concat(const char* op, const Var* parts, std::size_t count, bool along_rows) {
  if (count == 0) throw ValueError(cat(op, ": no parts to concatenate"));
  Tape& t = tape_of(parts[0], op);
  const Matrix& first = parts[0].value();
  Index total = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const Matrix& v = parts[k].value();
    if (along_rows ? v.cols() != first.cols() : v.rows() != first.rows())
      throw_shapes(op, first, v,
                   along_rows ? "parts must have the same cols" : "parts must have the same rows");
    total += along_rows ? v.rows() : v.cols();
  }
  Var out = along_rows ? t.push_many(op, total, first.cols(), parts, count, &concat_backward)
                       : t.push_many(op, first.rows(), total, parts, count, &concat_backward);
  Node& n = t.mutable_node(out);
  n.iattr[0] = along_rows ? 1 : 0;
  Index offset = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const Matrix& v = t.value(parts[k].id);
    if (along_rows) {
      n.value.middleRows(offset, v.rows()) = v;
      offset += v.rows();
    } else {
      n.value.middleCols(offset, v.cols()) = v;
      offset += v.cols();
    }
  }
  return out;
}
}  // namespace
Var concat_rows(const std::vector<Var>& parts) {
  return concat("concat_rows", parts.data(), parts.size(), true);
}
Var concat_cols(const std::vector<Var>& parts) {
  return concat("concat_cols", parts.data(), parts.size(), false);
}
Var concat_rows(std::initializer_list<Var> parts) {
  return concat("concat_rows", parts.begin(), parts.size(), true);
}
Var concat_cols(std::initializer_list<Var> parts) {
  return concat("concat_cols", parts.begin(), parts.size(), false);
}

// y = a[start : start + count, :] (iattr[0] = start, iattr[1] = 1 for rows) or the
// same over columns (iattr[1] = 0): the gradient goes into that block of gA.
static void slice_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  if (self.iattr[1] != 0) {
    t.grad(ia).middleRows(self.iattr[0], self.grad.rows()) += self.grad;
  } else {
    t.grad(ia).middleCols(self.iattr[0], self.grad.cols()) += self.grad;
  }
}
namespace {
Var slice(const char* op, Var a, Index start, Index count, bool rows) {
  Tape& t = tape_of(a, op);
  const Index extent = rows ? a.rows() : a.cols();
  if (start < 0 || count < 0 || start + count > extent)
    throw ShapeError(cat(op, ": ", rows ? "rows" : "cols", " [", start, ", ", start + count,
                         ") out of range for a ", shape_str(a.value()), " input"));
  Var out = rows ? t.push(op, count, a.cols(), {a}, &slice_backward)
                 : t.push(op, a.rows(), count, {a}, &slice_backward);
  Node& n = t.mutable_node(out);
  n.iattr[0] = start;
  n.iattr[1] = rows ? 1 : 0;
  const Matrix& x = t.value(a.id);
  if (rows) {
    n.value = x.middleRows(start, count);
  } else {
    n.value = x.middleCols(start, count);
  }
  return out;
}
}  // namespace
Var slice_rows(Var a, Index start, Index count) {
  return slice("slice_rows", a, start, count, true);
}
Var slice_cols(Var a, Index start, Index count) {
  return slice("slice_cols", a, start, count, false);
}

// ---- normalisation and similarity along columns ----------------------------------------

// y_j = a_j / max(||a_j||, eps) for each column j (eps = attr[0]).
static void l2_normalize_cols_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  const Matrix& x = t.value(ia);
  Matrix& ga = t.grad(ia);
  const Scalar eps = self.attr[0];
  for (Index j = 0; j < x.cols(); ++j) {
    const Scalar norm = x.col(j).norm();
    if (norm >= eps) {  // the clamp passes the norm through (inclusive, as torch's clamp_min)
      // y = a/n, dn/da = y  =>  gA = (g - y (y . g)) / n
      const Scalar yg = self.value.col(j).dot(self.grad.col(j));
      ga.col(j) += (self.grad.col(j) - yg * self.value.col(j)) / norm;
    } else {
      ga.col(j) += self.grad.col(j) / eps;  // y = a / eps: gA = g / eps
    }
  }
}
Var l2_normalize_cols(Var a, Scalar eps) {
  Tape& t = tape_of(a, "l2_normalize_cols");
  if (!(eps >= 0)) throw ValueError(cat("l2_normalize_cols: eps must be >= 0, got ", eps));
  Var out = t.push("l2_normalize_cols", a.rows(), a.cols(), {a}, &l2_normalize_cols_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = eps;
  const Matrix& x = t.value(a.id);
  for (Index j = 0; j < x.cols(); ++j) n.value.col(j) = x.col(j) / std::max(x.col(j).norm(), eps);
  return out;
}

// y_j = a_j . b_j / (na_j nb_j) with na = sqrt(max(||a||^2, eps^2)), nb likewise (eps = attr[0]).
// torch 1.13 clamps the squared norms in place under no_grad, so its backward is the
// unclamped formula evaluated with the clamped norms; we do the same (checked against
// torch below eps in the tests), which is the true derivative whenever ||a||, ||b|| >= eps.
static void cosine_similarity_cols_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0], ib = self.inputs[1];
  const Matrix& a = t.value(ia);
  const Matrix& b = t.value(ib);
  const Scalar eps2 = self.attr[0] * self.attr[0];
  const bool need_a = t.needs_grad(ia), need_b = t.needs_grad(ib);
  for (Index j = 0; j < a.cols(); ++j) {
    const Scalar na2 = std::max(a.col(j).squaredNorm(), eps2);
    const Scalar nb2 = std::max(b.col(j).squaredNorm(), eps2);
    const Scalar inv = Scalar(1) / std::sqrt(na2 * nb2);
    const Scalar g = self.grad(0, j), y = self.value(0, j);
    if (need_a)
      t.grad(ia).col(j) +=
          g * (inv * b.col(j) - (y / na2) * a.col(j));  // dy/da = b/(na nb) - y a/na^2
    if (need_b)
      t.grad(ib).col(j) +=
          g * (inv * a.col(j) - (y / nb2) * b.col(j));  // dy/db = a/(na nb) - y b/nb^2
  }
}
Var cosine_similarity_cols(Var a, Var b, Scalar eps) {
  Tape& t = tape_of(a, "cosine_similarity_cols");
  require_same_shape("cosine_similarity_cols", a.value(), b.value());
  if (!(eps >= 0)) throw ValueError(cat("cosine_similarity_cols: eps must be >= 0, got ", eps));
  Var out = t.push("cosine_similarity_cols", 1, a.cols(), {a, b}, &cosine_similarity_cols_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = eps;
  const Matrix& x = t.value(a.id);
  const Matrix& y = t.value(b.id);
  const Scalar eps2 = eps * eps;
  for (Index j = 0; j < x.cols(); ++j) {
    const Scalar na2 = std::max(x.col(j).squaredNorm(), eps2);
    const Scalar nb2 = std::max(y.col(j).squaredNorm(), eps2);
    n.value(0, j) = x.col(j).dot(y.col(j)) / std::sqrt(na2 * nb2);
  }
  return out;
}

// ---- losses ---------------------------------------------------------------------------------

// y = sum (p - t)^2 / N, N = R C
static void mse_backward(Tape& t, const Node& self) {
  const int ip = self.inputs[0], it = self.inputs[1];
  const auto diff = t.value(ip) - t.value(it);
  const Scalar c = 2 * self.grad(0, 0) / static_cast<Scalar>(diff.size());
  if (t.needs_grad(ip)) t.grad(ip) += c * diff;  // dy/dp = 2 (p - t) / N
  if (t.needs_grad(it)) t.grad(it) -= c * diff;  // dy/dt = -2 (p - t) / N
}
Var mse(Var prediction, Var target) {
  Tape& t = tape_of(prediction, "mse");
  require_same_shape("mse", prediction.value(), target.value());
  require_nonempty("mse", prediction.value());
  Var out = t.push("mse", 1, 1, {prediction, target}, &mse_backward);
  const Matrix& p = t.value(prediction.id);
  t.mutable_value(out)(0, 0) =
      (p - t.value(target.id)).squaredNorm() / static_cast<Scalar>(p.size());
  return out;
}

// y = -0.5 / B sum_ij (1 + lv_ij - mu_ij^2 - exp(lv_ij)), B = columns
static void kl_normal_backward(Tape& t, const Node& self) {
  const int im = self.inputs[0], il = self.inputs[1];
  const Scalar c = self.grad(0, 0) / static_cast<Scalar>(t.value(im).cols());
  if (t.needs_grad(im)) t.grad(im) += c * t.value(im);  // dy/dmu = mu / B
  if (t.needs_grad(il))                                 // dy/dlv = 0.5 (exp(lv) - 1) / B
    t.grad(il).array() += (c / 2) * (t.value(il).array().exp() - 1);
}
Var kl_normal(Var mu, Var logvar) {
  Tape& t = tape_of(mu, "kl_normal");
  require_same_shape("kl_normal", mu.value(), logvar.value());
  require_nonempty("kl_normal", mu.value());
  Var out = t.push("kl_normal", 1, 1, {mu, logvar}, &kl_normal_backward);
  const Matrix& m = t.value(mu.id);
  const Matrix& lv = t.value(logvar.id);
  t.mutable_value(out)(0, 0) = Scalar(-0.5) / static_cast<Scalar>(m.cols()) *
                               (1 + lv.array() - m.array().square() - lv.array().exp()).sum();
  return out;
}

// z = mu + eps .* exp(lv / 2)
static void reparameterize_backward(Tape& t, const Node& self) {
  const int im = self.inputs[0], il = self.inputs[1], ie = self.inputs[2];
  if (t.needs_grad(im)) t.grad(im) += self.grad;    // dz/dmu = 1
  const auto sd = (t.value(il).array() / 2).exp();  // the standard deviation exp(lv / 2)
  if (t.needs_grad(il))                             // dz/dlv = eps .* exp(lv / 2) / 2
    t.grad(il).array() += self.grad.array() * t.value(ie).array() * sd / 2;
  if (t.needs_grad(ie)) t.grad(ie).array() += self.grad.array() * sd;  // dz/deps = exp(lv / 2)
}
Var reparameterize(Var mu, Var logvar, Var eps) {
  Tape& t = tape_of(mu, "reparameterize");
  require_same_shape("reparameterize (mu vs logvar)", mu.value(), logvar.value());
  require_same_shape("reparameterize (mu vs eps)", mu.value(), eps.value());
  Var out =
      t.push("reparameterize", mu.rows(), mu.cols(), {mu, logvar, eps}, &reparameterize_backward);
  t.mutable_value(out).array() =
      t.value(mu.id).array() + t.value(eps.id).array() * (t.value(logvar.id).array() / 2).exp();
  return out;
}

// y_ij = a_ij - log sum_k exp(a_kj)
static void log_softmax_cols_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  Matrix& ga = t.grad(ia);
  for (Index j = 0; j < ga.cols(); ++j)  // gA_j = g_j - softmax_j sum_i g_ij, softmax = exp(y)
    ga.col(j) +=
        self.grad.col(j) - self.grad.col(j).sum() * self.value.col(j).array().exp().matrix();
}
Var log_softmax_cols(Var logits) {
  Tape& t = tape_of(logits, "log_softmax_cols");
  if (logits.rows() == 0)
    throw ShapeError(
        cat("log_softmax_cols: no classes in a ", shape_str(logits.value()), " input"));
  Var out = t.push("log_softmax_cols", logits.rows(), logits.cols(), {logits},
                   &log_softmax_cols_backward);
  Matrix& y = t.mutable_value(out);
  const Matrix& x = t.value(logits.id);
  for (Index j = 0; j < x.cols(); ++j) {
    const ShiftedLse l = shifted_lse(x.col(j));
    y.col(j).array() = (x.col(j).array() - l.max) - l.log_sum;
  }
  return out;
}

// y = -1/B sum_b (a_{l_b, b} - log sum_k exp(a_kb)); the labels are input 1, a 1 x B
// constant node (so nothing the backward reads can dangle).
static void cross_entropy_backward(Tape& t, const Node& self) {
  const int ia = self.inputs[0];
  if (!t.needs_grad(ia)) return;
  const Matrix& x = t.value(ia);
  const Matrix& labels = t.value(self.inputs[1]);
  Matrix& ga = t.grad(ia);
  const Scalar c = self.grad(0, 0) / static_cast<Scalar>(x.cols());
  for (Index j = 0; j < x.cols(); ++j) {
    const ShiftedLse l = shifted_lse(x.col(j));
    // dy/da_kb = (softmax_kb - [k = l_b]) / B
    ga.col(j).array() += c * ((x.col(j).array() - l.max) - l.log_sum).exp();
    ga(static_cast<Index>(labels(0, j)), j) -= c;
  }
}
Var cross_entropy(Var logits, const std::vector<int>& labels) {
  Tape& t = tape_of(logits, "cross_entropy");
  const Index K = logits.rows(), B = logits.cols();
  if (static_cast<Index>(labels.size()) != B)
    throw ShapeError(cat("cross_entropy: ", labels.size(), " labels for ",
                         shape_str(logits.value()), " logits (one label per column)"));
  if (B == 0) throw ShapeError(cat("cross_entropy: empty batch ", shape_str(logits.value())));
  for (Index j = 0; j < B; ++j) {
    const int l = labels[static_cast<std::size_t>(j)];
    if (l < 0 || l >= K)
      throw ValueError(
          cat("cross_entropy: label ", l, " of column ", j, " is out of range [0, ", K, ")"));
  }
  Var label_node = t.push("cross_entropy_labels", 1, B, {}, nullptr);
  Matrix& lv = t.mutable_value(label_node);
  for (Index j = 0; j < B; ++j) lv(0, j) = static_cast<Scalar>(labels[static_cast<std::size_t>(j)]);
  Var out = t.push("cross_entropy", 1, 1, {logits, label_node}, &cross_entropy_backward);
  const Matrix& x = t.value(logits.id);
  Scalar total = 0;
  for (Index j = 0; j < B; ++j) {
    const ShiftedLse l = shifted_lse(x.col(j));
    total += l.log_sum -
             (x(labels[static_cast<std::size_t>(j)], j) - l.max);  // -log_softmax at the label
  }
  t.mutable_value(out)(0, 0) = total / static_cast<Scalar>(B);
  return out;
}

// ---- gradient control -------------------------------------------------------------------------

// y = a; a constant node (no input), so no gradient can flow back.
Var stop_gradient(Var a) {
  Tape& t = tape_of(a, "stop_gradient");
  t.check(a, "stop_gradient");
  Var out = t.push("stop_gradient", a.rows(), a.cols(), {}, nullptr);
  t.mutable_value(out) = t.value(a.id);
  return out;
}

// y = a forward; gA = -lambda g backward (scale_backward with s = -lambda).
Var gradient_reversal(Var a, Scalar lambda) {
  Tape& t = tape_of(a, "gradient_reversal");
  Var out = t.push("gradient_reversal", a.rows(), a.cols(), {a}, &scale_backward);
  Node& n = t.mutable_node(out);
  n.attr[0] = -lambda;
  n.value = t.value(a.id);
  return out;
}

}  // namespace nmd::ag
