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

}  // namespace nmd
