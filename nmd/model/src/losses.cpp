// Column gather and the clustering loss (losses.hpp).
#include "nmd/model/losses.hpp"

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"

namespace nmd {
namespace {

// extra: the index vector. da[:, index[j]] += dout[:, j]  (d out_j / d a_{index j} = I).
void gather_cols_backward(ag::Tape& tape, const ag::Node& self) {
  const auto& index = *static_cast<const std::vector<int>*>(self.extra);
  Matrix& ga = tape.grad(self.inputs[0]);
  for (std::size_t j = 0; j < index.size(); ++j)
    ga.col(index[j]) += self.grad.col(static_cast<Index>(j));
}

}  // namespace

ag::Var gather_cols(ag::Var a, const std::vector<int>& index) {
  if (!a.valid()) throw ValueError("gather_cols: empty input handle");
  ag::Tape& tape = *a.tape;
  const Index rows = a.rows(), cols = a.cols();
  for (std::size_t j = 0; j < index.size(); ++j)
    if (index[j] < 0 || index[j] >= cols)
      throw ValueError(cat("gather_cols: index[", j, "] = ", index[j], " outside the ", cols,
                           " columns of a ", shape_str(rows, cols), " input"));
  const ag::Var out =
      tape.push("gather_cols", rows, static_cast<Index>(index.size()), {a}, &gather_cols_backward);
  tape.mutable_node(out).extra = &index;
  // Values are read only after the push: it may move the tape's node storage.
  const Matrix& av = tape.value(a.id);
  Matrix& ov = tape.mutable_value(out);
  for (std::size_t j = 0; j < index.size(); ++j) ov.col(static_cast<Index>(j)) = av.col(index[j]);
  return out;
}

ag::Var clustering_loss(ag::Var z, const std::vector<int>& pos, const std::vector<int>& neg) {
  const Index b = z.cols();
  if (pos.size() != neg.size() || pos.empty() || static_cast<Index>(pos.size()) % b != 0)
    throw ShapeError(cat("clustering_loss: ", pos.size(), " positives and ", neg.size(),
                         " negatives for a batch of ", b, " (both must be K * B, K >= 1)"));
  // The anchors, repeated K times: column k*B + a is z_a.
  const std::vector<ag::Var> copies(pos.size() / static_cast<std::size_t>(b), z);
  const ag::Var anchor = copies.size() == 1 ? z : ag::concat_cols(copies);
  const ag::Var cp = ag::cosine_similarity_cols(anchor, gather_cols(z, pos));  // 1 x KB
  const ag::Var cn = ag::cosine_similarity_cols(anchor, gather_cols(z, neg));
  return ag::mean_all(ag::sub(cn, cp));
}

ag::Var supervised_contrastive_loss(ag::Var z, const std::vector<int>& labels, double temperature,
                                    Index parts, const std::vector<int>* groups) {
  if (!z.valid()) throw ValueError("supervised_contrastive_loss: empty input handle");
  const Index b = z.cols();
  if (static_cast<Index>(labels.size()) != b)
    throw ShapeError(
        cat("supervised_contrastive_loss: ", labels.size(), " labels for a batch of ", b));
  if (!(temperature > 0))
    throw ValueError(cat("supervised_contrastive_loss: temperature ", temperature, ", needs > 0"));
  if (parts < 1 || b % parts != 0)
    throw ShapeError(
        cat("supervised_contrastive_loss: a batch of ", b, " in ", parts, " equal parts"));
  if (groups != nullptr && static_cast<Index>(groups->size()) != b)
    throw ShapeError(
        cat("supervised_contrastive_loss: ", groups->size(), " groups for a batch of ", b));
  const Index part = b / parts;
  auto label = [&](Index i) { return labels[static_cast<std::size_t>(i)]; };
  auto same_part = [&](Index i, Index j) { return i / part == j / part; };
  // j is left out of a's softmax: a itself, another part, or (with groups) a's own cell.
  auto dropped = [&](Index j, Index a) {
    return j == a || !same_part(j, a) ||
           (groups != nullptr && label(j) == label(a) &&
            (*groups)[static_cast<std::size_t>(j)] == (*groups)[static_cast<std::size_t>(a)]);
  };
  auto positive = [&](Index j, Index a) { return label(j) == label(a) && !dropped(j, a); };
  // weight(p, a) = -1 / (parts |A_g| |P(a)|) for p in P(a), a in part g's anchors A_g:
  // L = sum_pa weight(p, a) log_softmax_a(p) = mean over parts of each part's loss.
  // The anchor itself, every member of another part and (with groups) every
  // other member of the anchor's cell is left out of the anchor's softmax: its
  // logit is lowered by 2 / t + 200, so that it lies 200 under every other
  // (unit codes: logits in [-1/t, 1/t]) and exp of it is 0 in float, under
  // 1e-86 in double. The PyTorch reference lowers the same logits by the same
  // constant.
  Matrix weight = Matrix::Zero(b, b);
  Matrix drop = Matrix::Zero(b, b);
  const Scalar self_drop = static_cast<Scalar>(2.0 / temperature + 200.0);
  for (Index g = 0; g < parts; ++g) {
    Index anchors = 0;
    for (Index a = g * part; a < (g + 1) * part; ++a) {
      Index positives = 0;
      for (Index j = g * part; j < (g + 1) * part; ++j) positives += positive(j, a);
      if (positives == 0) continue;
      ++anchors;
      for (Index j = g * part; j < (g + 1) * part; ++j)
        if (positive(j, a)) weight(j, a) = static_cast<Scalar>(1.0 / positives);
    }
    if (anchors == 0)
      throw ValueError(cat("supervised_contrastive_loss: no member of the ", part,
                           " members of part ", g, " has a positive (a member of its label",
                           groups != nullptr ? " in another group" : "", ")"));
    weight.middleCols(g * part, part) *=
        static_cast<Scalar>(-1.0 / (static_cast<double>(parts) * static_cast<double>(anchors)));
  }
  for (Index a = 0; a < b; ++a)
    for (Index j = 0; j < b; ++j)
      if (dropped(j, a)) drop(j, a) = -self_drop;
  ag::Tape& tape = *z.tape;
  const ag::Var drop_logits = tape.constant(drop);
  const ag::Var w = tape.constant(weight);
  const ag::Var logits = ag::scale(ag::matmul_tn(z, z), static_cast<Scalar>(1.0 / temperature));
  return ag::dot(ag::log_softmax_cols(ag::add(logits, drop_logits)), w);
}

ag::Var velocity_mse(ag::Var x, ag::Var target, Index batch) {
  const Index cols = x.cols();
  if (batch < 1 || cols % batch != 0 || cols / batch < 2 || target.cols() != cols ||
      target.rows() != x.rows())
    throw ShapeError(cat("velocity_mse: ", shape_str(x.rows(), cols), " against ",
                         shape_str(target.rows(), target.cols()), " with batch ", batch,
                         " (needs the same shapes, T B columns, T >= 2)"));
  const Index n = cols - batch;  // (T - 1) B differences
  const ag::Var dx = ag::sub(ag::slice_cols(x, batch, n), ag::slice_cols(x, 0, n));
  const ag::Var dt = ag::sub(ag::slice_cols(target, batch, n), ag::slice_cols(target, 0, n));
  return ag::mse(dx, dt);
}

}  // namespace nmd
