// Checkpoint files in the safetensors format, training side: a reader that
// throws nmd::IoError naming the file and the tensor at fault, and a writer of
// named Eigen tensors with a string metadata map, written atomically. The
// parsing itself is the noexcept core in safetensors_reader.hpp.
//
// Layout: our Matrix is column-major with D x N shapes; safetensors (PyTorch) is
// row-major. A Matrix of r x c is stored as shape [r, c] with its rows
// contiguous, so torch sees the same matrix; a vector of n is stored as [n].
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"
#include "nmd/core/types.hpp"
#include "nmd/io/safetensors_reader.hpp"

namespace nmd::io {

// A loaded checkpoint. Every accessor checks name, dtype and shape.
class Checkpoint {
 public:
  // Throws IoError("checkpoint <path>: <what is wrong>").
  static Checkpoint load(const std::string& path);
  // The same from bytes in memory; `label` names the source in messages.
  static Checkpoint from_bytes(std::vector<unsigned char> bytes, const std::string& label);

  const std::string& path() const { return path_; }
  bool has(const std::string& name) const { return file_->view().find(name) != nullptr; }
  std::vector<std::string> names() const;
  const TensorInfo& info(const std::string& name) const;  // throws "missing tensor"

  // A 2-D tensor of shape [rows, cols] as a column-major rows x cols matrix.
  Matrix matrix(const std::string& name, Index rows, Index cols) const;
  MatrixD matrix_f64(const std::string& name, Index rows, Index cols) const;
  // A 1-D tensor of shape [n].
  Vector vector(const std::string& name, Index n) const;
  // A float tensor of any shape copied in file (row-major) order into dst of
  // count elements: [N, D] lands as a column-major D x N matrix, uncopied.
  void read_flat(const std::string& name, float* dst, std::size_t count) const;
  // An integer tensor of any shape whose element count is n (n < 0: any).
  std::vector<std::int64_t> int64s(const std::string& name, Index n = -1) const;

  bool has_metadata(const std::string& key) const {
    return file_->view().find_metadata(key) != nullptr;
  }
  const std::string& metadata(const std::string& key) const;  // throws when missing
  std::map<std::string, std::string> all_metadata() const;

 private:
  Checkpoint() = default;
  [[noreturn]] void fail(const std::string& what) const;
  const TensorInfo& checked(const std::string& name, const std::vector<std::uint64_t>& shape) const;
  template <typename T>
  MatrixT<T> read_matrix(const std::string& name, Index rows, Index cols) const;

  std::string path_;
  std::shared_ptr<SafetensorsFile> file_;  // shared: a Checkpoint is cheap to copy
};

// Collects named tensors and metadata, then writes them as one file.
class SafetensorsWriter {
 public:
  // F32 tensors. A matrix r x c becomes shape [r, c]; a vector becomes [n].
  void add(const std::string& name, const Eigen::Ref<const MatrixT<float>>& m);
  void add(const std::string& name,
           const Eigen::Ref<const MatrixT<double>>& m);  // converted to F32
  void add_vector(const std::string& name, const Eigen::Ref<const VectorT<float>>& v);
  void add_vector(const std::string& name, const Eigen::Ref<const VectorT<double>>& v);
  // F64 (exact optimiser state) and I64 (step counters, label ids).
  void add_f64(const std::string& name, const Eigen::Ref<const MatrixD>& m);
  void add_i64(const std::string& name, const std::vector<std::int64_t>& values,
               const std::vector<std::uint64_t>& shape);
  void set_metadata(const std::string& key, const std::string& value) { metadata_[key] = value; }

  // The whole file in memory (header padded with spaces to a multiple of 8, so
  // the data area is 8-byte aligned).
  std::vector<unsigned char> serialise() const;
  // Writes atomically (nmd::write_file_atomic, core/write_file.hpp): on failure
  // the previous file at `path` is intact; throws IoError naming the path.
  void write(const std::string& path) const;

 private:
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<std::uint64_t> shape;
    std::vector<unsigned char> bytes;  // little-endian, row-major
  };
  Entry& push(const std::string& name, DType dtype, std::vector<std::uint64_t> shape);
  template <typename T>
  void add_matrix_f32(const std::string& name, const Eigen::Ref<const MatrixT<T>>& m);

  std::vector<Entry> entries_;
  std::map<std::string, std::string> metadata_;
};

// A list of names as one metadata string, comma-separated (labels, joint
// names), and back ("" is the empty list). Throws ValueError("<what>: label
// '...' contains a comma") for a name that cannot be listed.
std::string join_metadata_list(const std::vector<std::string>& items, const std::string& what);
std::vector<std::string> split_metadata_list(const std::string& text);

// JSON string literal of s (quotes included), escaping what JSON requires.
std::string json_quote(const std::string& s);

}  // namespace nmd::io
