// Reader of the committed test fixtures written by tests/reference/fixture_io.py:
// a text file of named 2-D tensors, each as a header line
//   tensor <name> <rows> <cols>
// followed by rows*cols numbers in row-major order (as the tensor prints in
// PyTorch; a 1-D tensor of n entries is stored as n x 1). Lines starting with
// '#' are comments. Values are printed with 17 significant digits, so float32 and
// float64 tensors survive the round trip exactly.
#pragma once

#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "nmd/core/error.hpp"
#include "nmd/core/types.hpp"

namespace nmd::test {

class Fixture {
 public:
  explicit Fixture(const std::string& path) : path_(path) {
    std::ifstream in(path);
    if (!in) throw IoError("fixture: cannot open " + path);
    std::string word;
    while (in >> word) {
      if (word[0] == '#') {
        std::string rest;
        std::getline(in, rest);
        continue;
      }
      if (word != "tensor")
        throw IoError(cat("fixture ", path, ": expected 'tensor', got '", word, "'"));
      std::string name;
      Index rows = 0, cols = 0;
      if (!(in >> name >> rows >> cols))
        throw IoError(cat("fixture ", path, ": bad tensor header"));
      MatrixD m(rows, cols);
      for (Index i = 0; i < rows; ++i)
        for (Index j = 0; j < cols; ++j)
          if (!(in >> m(i, j)))
            throw IoError(cat("fixture ", path, ": tensor ", name, " is truncated"));
      tensors_[name] = std::move(m);
    }
  }

  bool has(const std::string& name) const { return tensors_.count(name) != 0; }

  // The tensor in double, as stored (rows x cols).
  const MatrixD& get(const std::string& name) const {
    auto it = tensors_.find(name);
    if (it == tensors_.end()) throw IoError(cat("fixture ", path_, ": no tensor '", name, "'"));
    return it->second;
  }
  // The tensor converted to the project's float Matrix.
  Matrix getf(const std::string& name) const { return get(name).cast<Scalar>(); }
  double scalar(const std::string& name) const { return get(name)(0, 0); }

  const std::map<std::string, MatrixD>& all() const { return tensors_; }

 private:
  std::string path_;
  std::map<std::string, MatrixD> tensors_;
};

// The path of a committed fixture: tests/fixtures/<relative>.
inline std::string fixture_path(const std::string& relative) {
  return std::string(NMD_FIXTURE_DIR) + "/" + relative;
}

// Largest |a - b| / max(|b|, floor) over all entries: a relative error that does
// not blow up on entries near zero.
template <typename A, typename B>
double max_rel_error(const A& a, const B& b, double floor = 1e-3) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    throw ShapeError(cat("max_rel_error: ", shape_str(a), " vs ", shape_str(b)));
  double worst = 0;
  for (Index j = 0; j < a.cols(); ++j)
    for (Index i = 0; i < a.rows(); ++i) {
      const double x = static_cast<double>(a(i, j)), y = static_cast<double>(b(i, j));
      const double e = std::abs(x - y) / std::max(std::abs(y), floor);
      worst = std::max(worst, e);
    }
  return worst;
}

}  // namespace nmd::test
