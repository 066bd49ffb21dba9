// The error hierarchy of the training side. Messages name the shape, value, file
// or option at fault. (The inference path never throws; it returns a Status.)
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

#include "nmd/core/types.hpp"

namespace nmd {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Two operands (or an operand and an expectation) of incompatible shapes.
class ShapeError : public Error {
 public:
  using Error::Error;
};

// A value out of range: a NaN loss, a negative count, an unknown label.
class ValueError : public Error {
 public:
  using Error::Error;
};

// A file that cannot be read, parsed or written.
class IoError : public Error {
 public:
  using Error::Error;
};

// The command line or a configuration asks for something that does not exist.
class UsageError : public Error {
 public:
  using Error::Error;
};

// "3x4": the shape of a matrix as it appears in messages.
inline std::string shape_str(Index rows, Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}
template <typename M>
std::string shape_str(const M& m) {
  return shape_str(m.rows(), m.cols());
}

// Builds a message from streamable parts: throw ShapeError(cat("matmul: ", a, " vs ", b)).
template <typename... Parts>
std::string cat(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

}  // namespace nmd
