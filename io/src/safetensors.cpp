// Training-side safetensors: the throwing checkpoint reader over the noexcept
// core, and the atomic writer.
#include "nmd/io/safetensors.hpp"

#include "nmd/core/write_file.hpp"

#include <cerrno>
#include <cstring>

namespace nmd::io {

// ---- reading -------------------------------------------------------------------

Checkpoint Checkpoint::load(const std::string& path) {
  Checkpoint c;
  c.path_ = path;
  c.file_ = std::make_shared<SafetensorsFile>();
  const Status s = c.file_->load(path);
  if (!s) c.fail(s.message);
  return c;
}

Checkpoint Checkpoint::from_bytes(std::vector<unsigned char> bytes, const std::string& label) {
  Checkpoint c;
  c.path_ = label;
  c.file_ = std::make_shared<SafetensorsFile>();
  const Status s = c.file_->load_buffer(std::move(bytes));
  if (!s) c.fail(s.message);
  return c;
}

void Checkpoint::fail(const std::string& what) const {
  throw IoError("checkpoint " + path_ + ": " + what);
}

std::vector<std::string> Checkpoint::names() const {
  std::vector<std::string> out;
  for (const TensorInfo& t : file_->view().tensors()) out.push_back(t.name);
  return out;
}

const TensorInfo& Checkpoint::info(const std::string& name) const {
  const TensorInfo* t = file_->view().find(name);
  if (!t) fail("missing tensor '" + name + "'");
  return *t;
}

const TensorInfo& Checkpoint::checked(const std::string& name,
                                      const std::vector<std::uint64_t>& shape) const {
  const TensorInfo& t = info(name);
  if (t.shape != shape)
    fail("tensor '" + name + "' has shape " + shape_string(t.shape) + ", expected " +
         shape_string(shape));
  return t;
}

template <typename T>
MatrixT<T> Checkpoint::read_matrix(const std::string& name, Index rows, Index cols) const {
  if (rows < 0 || cols < 0)
    fail(cat("tensor '", name, "' requested with negative shape ", shape_str(rows, cols)));
  const TensorInfo& t =
      checked(name, {static_cast<std::uint64_t>(rows), static_cast<std::uint64_t>(cols)});
  MatrixT<T> m(rows, cols);
  const Status s = file_->view().copy_float(t, m.data(), static_cast<std::size_t>(m.size()), true);
  if (!s) fail(s.message);
  return m;
}

Matrix Checkpoint::matrix(const std::string& name, Index rows, Index cols) const {
  return read_matrix<Scalar>(name, rows, cols);
}
MatrixD Checkpoint::matrix_f64(const std::string& name, Index rows, Index cols) const {
  return read_matrix<double>(name, rows, cols);
}

Vector Checkpoint::vector(const std::string& name, Index n) const {
  if (n < 0) fail(cat("tensor '", name, "' requested with negative length ", n));
  const TensorInfo& t = checked(name, {static_cast<std::uint64_t>(n)});
  Vector v(n);
  const Status s = file_->view().copy_float(t, v.data(), static_cast<std::size_t>(n), true);
  if (!s) fail(s.message);
  return v;
}

void Checkpoint::read_flat(const std::string& name, float* dst, std::size_t count) const {
  const Status s = file_->view().copy_float(info(name), dst, count, false);
  if (!s) fail(s.message);
}

std::vector<std::int64_t> Checkpoint::int64s(const std::string& name, Index n) const {
  const TensorInfo& t = info(name);
  if (n >= 0 && t.numel() != static_cast<std::uint64_t>(n))
    fail(cat("tensor '", name, "' has shape ", shape_string(t.shape), " (", t.numel(),
             " elements), expected ", n));
  std::vector<std::int64_t> out(static_cast<std::size_t>(t.numel()));
  const Status s = file_->view().copy_int(t, out.data(), out.size());
  if (!s) fail(s.message);
  return out;
}

const std::string& Checkpoint::metadata(const std::string& key) const {
  const std::string* v = file_->view().find_metadata(key);
  if (!v) fail("missing metadata key '" + key + "'");
  return *v;
}

std::map<std::string, std::string> Checkpoint::all_metadata() const {
  std::map<std::string, std::string> out;
  for (const auto& kv : file_->view().metadata()) out.insert(kv);
  return out;
}

// ---- writing -------------------------------------------------------------------

namespace {

void put_le(std::vector<unsigned char>& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
}
void put_f32(std::vector<unsigned char>& out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put_le(out, u, 4);
}
void put_f64(std::vector<unsigned char>& out, double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, 8);
  put_le(out, u, 8);
}

}  // namespace

std::string join_metadata_list(const std::vector<std::string>& items, const std::string& what) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (items[i].find(',') != std::string::npos)
      throw ValueError(cat(what, ": label '", items[i], "' contains a comma"));
    out += (i ? "," : "") + items[i];
  }
  return out;
}

std::vector<std::string> split_metadata_list(const std::string& text) {
  std::vector<std::string> out;
  if (text.empty()) return out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    out.push_back(text.substr(start, comma - start));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

std::string json_quote(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '"') {
      out += "\\\"";
    } else if (c == '\\') {
      out += "\\\\";
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

SafetensorsWriter::Entry& SafetensorsWriter::push(const std::string& name, DType dtype,
                                                  std::vector<std::uint64_t> shape) {
  if (name.empty()) throw ValueError("safetensors writer: empty tensor name");
  if (name == "__metadata__")
    throw ValueError("safetensors writer: '__metadata__' is not a tensor name");
  for (const Entry& e : entries_)
    if (e.name == name) throw ValueError("safetensors writer: tensor '" + name + "' added twice");
  if (!detail::valid_utf8(reinterpret_cast<const unsigned char*>(name.data()), name.size()))
    throw ValueError("safetensors writer: tensor name is not valid UTF-8");
  entries_.push_back({name, dtype, std::move(shape), {}});
  return entries_.back();
}

template <typename T>
void SafetensorsWriter::add_matrix_f32(const std::string& name,
                                       const Eigen::Ref<const MatrixT<T>>& m) {
  Entry& e = push(name, DType::F32,
                  {static_cast<std::uint64_t>(m.rows()), static_cast<std::uint64_t>(m.cols())});
  e.bytes.reserve(static_cast<std::size_t>(m.size()) * 4);
  for (Index i = 0; i < m.rows(); ++i)  // row-major: rows contiguous, as torch stores them
    for (Index j = 0; j < m.cols(); ++j) put_f32(e.bytes, static_cast<float>(m(i, j)));
}

void SafetensorsWriter::add(const std::string& name, const Eigen::Ref<const MatrixT<float>>& m) {
  add_matrix_f32<float>(name, m);
}
void SafetensorsWriter::add(const std::string& name, const Eigen::Ref<const MatrixT<double>>& m) {
  add_matrix_f32<double>(name, m);
}
void SafetensorsWriter::add_vector(const std::string& name,
                                   const Eigen::Ref<const VectorT<float>>& v) {
  Entry& e = push(name, DType::F32, {static_cast<std::uint64_t>(v.size())});
  for (Index i = 0; i < v.size(); ++i) put_f32(e.bytes, v(i));
}
void SafetensorsWriter::add_vector(const std::string& name,
                                   const Eigen::Ref<const VectorT<double>>& v) {
  Entry& e = push(name, DType::F32, {static_cast<std::uint64_t>(v.size())});
  for (Index i = 0; i < v.size(); ++i) put_f32(e.bytes, static_cast<float>(v(i)));
}
void SafetensorsWriter::add_f64(const std::string& name, const Eigen::Ref<const MatrixD>& m) {
  Entry& e = push(name, DType::F64,
                  {static_cast<std::uint64_t>(m.rows()), static_cast<std::uint64_t>(m.cols())});
  for (Index i = 0; i < m.rows(); ++i)
    for (Index j = 0; j < m.cols(); ++j) put_f64(e.bytes, m(i, j));
}
void SafetensorsWriter::add_i64(const std::string& name, const std::vector<std::int64_t>& values,
                                const std::vector<std::uint64_t>& shape) {
  std::uint64_t n = 1;
  for (std::uint64_t d : shape) n *= d;
  if (n != values.size())
    throw ShapeError(cat("safetensors writer: tensor '", name, "' has ", values.size(),
                         " values for shape ", shape_string(shape)));
  Entry& e = push(name, DType::I64, shape);
  for (std::int64_t v : values) put_le(e.bytes, static_cast<std::uint64_t>(v), 8);
}

std::vector<unsigned char> SafetensorsWriter::serialise() const {
  std::string header = "{";
  if (!metadata_.empty()) {
    header += "\"__metadata__\":{";
    bool first = true;
    for (const auto& kv : metadata_) {
      if (!first) header += ",";
      first = false;
      header += json_quote(kv.first) + ":" + json_quote(kv.second);
    }
    header += "}";
  }
  std::uint64_t offset = 0;
  for (const Entry& e : entries_) {
    if (header.size() > 1) header += ",";
    header += json_quote(e.name) + ":{\"dtype\":\"" + dtype_name(e.dtype) + "\",\"shape\":[";
    for (std::size_t i = 0; i < e.shape.size(); ++i)
      header += (i ? "," : "") + std::to_string(e.shape[i]);
    header += "],\"data_offsets\":[" + std::to_string(offset) + "," +
              std::to_string(offset + e.bytes.size()) + "]}";
    offset += e.bytes.size();
  }
  header += "}";
  while (header.size() % 8 != 0) header += ' ';  // keeps the data area 8-byte aligned

  std::vector<unsigned char> out;
  out.reserve(8 + header.size() + offset);
  put_le(out, header.size(), 8);
  out.insert(out.end(), header.begin(), header.end());
  for (const Entry& e : entries_) out.insert(out.end(), e.bytes.begin(), e.bytes.end());
  return out;
}

void SafetensorsWriter::write(const std::string& path) const {
  const std::vector<unsigned char> bytes = serialise();
  nmd::write_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace nmd::io
