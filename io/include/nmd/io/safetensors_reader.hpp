// The checkpoint reader core: parses and validates a safetensors file held in
// memory. Header-only, standard library only, noexcept, no RTTI: an inference
// library built with -fno-exceptions -fno-rtti includes it as it is. Memory is
// allocated while loading only (the tensor table and metadata); reading a
// tensor copies into a buffer the caller sized. One file of about 600 lines on
// purpose: a single-header reader (its JSON subset, UTF-8 check and tiling
// check) that an embedder installs or copies as one file.
//
// Format (https://github.com/huggingface/safetensors): an 8-byte little-endian
// header length N, N bytes of UTF-8 JSON
//   {"<name>": {"dtype": "F32", "shape": [r, c], "data_offsets": [begin, end]}, ...,
//    "__metadata__": {"<key>": "<string value>", ...}}
// (possibly padded with trailing spaces), then the data area: the tensors' raw
// little-endian bytes in row-major (C) order. Offsets are relative to the data
// area; the tensors must cover it exactly, without gaps or overlaps.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "nmd/core/read_file.hpp"
#include "nmd/core/status.hpp"

namespace nmd::io {

using nmd::Code;
using nmd::Status;

// Files larger than this are refused before they are read (the data set cache,
// the largest safetensors file the project writes, is about 100 MB).
inline constexpr std::uint64_t kMaxSafetensorsBytes = std::uint64_t(4) << 30;

enum class DType : std::uint8_t {
  BOOL,
  U8,
  I8,
  F8_E5M2,
  F8_E4M3,
  I16,
  U16,
  F16,
  BF16,
  I32,
  U32,
  F32,
  F64,
  I64,
  U64
};

struct DTypeInfo {
  DType dtype;
  const char* name;
  std::size_t size;  // bytes per element
};

// Every dtype of the safetensors specification; a file may hold any of them,
// the conversion helpers below read the ones NMD writes (F32, F64, I64).
inline constexpr DTypeInfo kDTypes[] = {
    {DType::BOOL, "BOOL", 1},       {DType::U8, "U8", 1},           {DType::I8, "I8", 1},
    {DType::F8_E5M2, "F8_E5M2", 1}, {DType::F8_E4M3, "F8_E4M3", 1}, {DType::I16, "I16", 2},
    {DType::U16, "U16", 2},         {DType::F16, "F16", 2},         {DType::BF16, "BF16", 2},
    {DType::I32, "I32", 4},         {DType::U32, "U32", 4},         {DType::F32, "F32", 4},
    {DType::F64, "F64", 8},         {DType::I64, "I64", 8},         {DType::U64, "U64", 8},
};

inline const DTypeInfo& dtype_info(DType d) noexcept {
  for (const DTypeInfo& i : kDTypes)
    if (i.dtype == d) return i;
  return kDTypes[0];  // unreachable: every enumerator is in the table
}
inline const char* dtype_name(DType d) noexcept {
  return dtype_info(d).name;
}
inline std::size_t dtype_size(DType d) noexcept {
  return dtype_info(d).size;
}

// "[124,128]": a shape as it appears in messages.
inline std::string shape_string(const std::vector<std::uint64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ",";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

struct TensorInfo {
  std::string name;
  DType dtype = DType::F32;
  std::vector<std::uint64_t> shape;  // outermost first (row-major)
  std::uint64_t begin = 0, end = 0;  // byte range in the data area

  std::uint64_t numel() const noexcept {
    std::uint64_t n = 1;
    for (std::uint64_t d : shape) n *= d;  // validated against overflow at load
    return n;
  }
};

namespace detail {

// Headers larger than this are refused (the reference implementation's limit).
inline constexpr std::uint64_t kMaxHeaderBytes = 100u << 20;
// Nesting in the header is at most 3 deep ({ { [ ); anything deeper is an error
// long before recursion could matter, and the parser does not recurse anyway.

inline std::uint64_t load_u64_le(const unsigned char* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// True when [s, s+n) is well-formed UTF-8 (no overlong forms, no surrogates).
inline bool valid_utf8(const unsigned char* s, std::size_t n) noexcept {
  std::size_t i = 0;
  while (i < n) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t len = 0;
    std::uint32_t cp = 0, min = 0;
    if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1Fu, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0Fu, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07u, min = 0x10000;
    } else {
      return false;
    }
    if (n - i < len) return false;
    for (std::size_t k = 1; k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (s[i + k] & 0x3Fu);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

inline void append_utf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

// A JSON reader restricted to what a safetensors header holds: objects whose
// values are objects, strings or arrays of non-negative integers. Anything
// else (numbers outside arrays, floats, true/false/null, nesting) is an error.
class JsonCursor {
 public:
  JsonCursor(const char* p, std::size_t n) noexcept : p_(p), end_(p + n), begin_(p) {}

  void skip_ws() noexcept {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\n' || *p_ == '\r')) ++p_;
  }
  bool at_end() noexcept {
    skip_ws();
    return p_ == end_;
  }
  bool peek(char c) noexcept {
    skip_ws();
    return p_ < end_ && *p_ == c;
  }
  bool consume(char c) noexcept {
    if (!peek(c)) return false;
    ++p_;
    return true;
  }
  std::size_t offset() const noexcept { return static_cast<std::size_t>(p_ - begin_); }

  Status expect(char c) {
    if (consume(c)) return Status::success();
    return error(std::string("expected '") + c + "'");
  }

  Status error(const std::string& what) const {
    std::string got = p_ < end_ ? std::string("'") + *p_ + "'" : std::string("end of header");
    return Status::failure(Code::kFormatError, "header JSON at byte " + std::to_string(offset()) +
                                                   ": " + what + ", found " + got);
  }

  Status string(std::string& out) {
    out.clear();
    if (!consume('"')) return error("expected a string");
    while (p_ < end_) {
      const char c = *p_++;
      if (c == '"') return Status::success();
      if (static_cast<unsigned char>(c) < 0x20) return error("control character in a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (p_ == end_) break;
      const char e = *p_++;
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          std::uint32_t cp = 0;
          if (!hex4(cp)) return error("bad \\u escape");
          if (cp >= 0xD800 && cp <= 0xDBFF) {  // high surrogate: a low one must follow
            std::uint32_t lo = 0;
            if (end_ - p_ < 2 || p_[0] != '\\' || p_[1] != 'u')
              return error("lone surrogate in \\u escape");
            p_ += 2;
            if (!hex4(lo) || lo < 0xDC00 || lo > 0xDFFF)
              return error("bad surrogate pair in \\u escape");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
            return error("lone surrogate in \\u escape");
          }
          append_utf8(out, cp);
          break;
        }
        default:
          return error(std::string("unknown escape '\\") + e + "'");
      }
    }
    return error("unterminated string");
  }

  // A JSON non-negative integer (no sign, no fraction, no exponent, no leading zero).
  Status uint(std::uint64_t& out) {
    skip_ws();
    if (p_ == end_ || *p_ < '0' || *p_ > '9') return error("expected a non-negative integer");
    if (*p_ == '0' && end_ - p_ > 1 && p_[1] >= '0' && p_[1] <= '9')
      return error("leading zero in an integer");
    std::uint64_t v = 0;
    while (p_ < end_ && *p_ >= '0' && *p_ <= '9') {
      const std::uint64_t d = static_cast<std::uint64_t>(*p_ - '0');
      if (v > (UINT64_MAX - d) / 10) return error("integer overflows 64 bits");
      v = v * 10 + d;
      ++p_;
    }
    if (p_ < end_ && (*p_ == '.' || *p_ == 'e' || *p_ == 'E')) return error("expected an integer");
    out = v;
    return Status::success();
  }

  Status uint_array(std::vector<std::uint64_t>& out) {
    out.clear();
    if (!consume('[')) return error("expected '['");
    if (consume(']')) return Status::success();
    for (;;) {
      std::uint64_t v = 0;
      Status s = uint(v);
      if (!s) return s;
      out.push_back(v);
      if (consume(']')) return Status::success();
      if (!consume(',')) return error("expected ',' or ']' in an array");
    }
  }

 private:
  bool hex4(std::uint32_t& out) noexcept {
    if (end_ - p_ < 4) return false;
    out = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = *p_++;
      std::uint32_t d;
      if (c >= '0' && c <= '9')
        d = static_cast<std::uint32_t>(c - '0');
      else if (c >= 'a' && c <= 'f')
        d = static_cast<std::uint32_t>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F')
        d = static_cast<std::uint32_t>(c - 'A' + 10);
      else
        return false;
      out = (out << 4) | d;
    }
    return true;
  }

  const char* p_;
  const char* end_;
  const char* begin_;
};

}  // namespace detail

// A parsed view of a safetensors buffer. The buffer must outlive the view.
class SafetensorsView {
 public:
  // Parses and validates the whole buffer; on failure the view is empty.
  Status parse(const unsigned char* data, std::size_t size) noexcept {
    tensors_.clear();
    metadata_.clear();
    data_ = nullptr;
    data_size_ = 0;
    Status s = parse_impl(data, size);
    if (!s) {
      tensors_.clear();
      metadata_.clear();
    }
    return s;
  }

  const std::vector<TensorInfo>& tensors() const noexcept { return tensors_; }
  const std::vector<std::pair<std::string, std::string>>& metadata() const noexcept {
    return metadata_;
  }

  // Tensors are sorted by name after parsing: binary search.
  const TensorInfo* find(const std::string& name) const noexcept {
    auto it =
        std::lower_bound(tensors_.begin(), tensors_.end(), name,
                         [](const TensorInfo& t, const std::string& n) { return t.name < n; });
    return it != tensors_.end() && it->name == name ? &*it : nullptr;
  }
  const std::string* find_metadata(const std::string& key) const noexcept {
    for (const auto& kv : metadata_)
      if (kv.first == key) return &kv.second;
    return nullptr;
  }

  // The raw little-endian bytes of a tensor.
  const unsigned char* bytes(const TensorInfo& t) const noexcept { return data_ + t.begin; }

  // Copies a floating-point tensor (F32 or F64) into dst of t.numel() elements,
  // converting to T. With col_major, a 2-D [r, c] tensor is transposed into
  // column-major order (our Matrix layout); 0-D and 1-D tensors are the same
  // either way.
  template <typename T>
  Status copy_float(const TensorInfo& t, T* dst, std::size_t count, bool col_major) const noexcept {
    if (t.dtype != DType::F32 && t.dtype != DType::F64)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "' has dtype " +
                                                     dtype_name(t.dtype) + ", expected F32 or F64");
    if (count != t.numel())
      return Status::failure(Code::kFormatError,
                             "tensor '" + t.name + "' has " + std::to_string(t.numel()) +
                                 " elements, the destination " + std::to_string(count));
    if (col_major && t.shape.size() > 2)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "' has shape " +
                                                     shape_string(t.shape) +
                                                     ", expected at most 2 dimensions");
    const std::size_t rows = t.shape.size() == 2 ? static_cast<std::size_t>(t.shape[0]) : count;
    const std::size_t cols = t.shape.size() == 2 ? static_cast<std::size_t>(t.shape[1]) : 1;
    const unsigned char* src = bytes(t);
    for (std::size_t i = 0; i < rows; ++i)
      for (std::size_t j = 0; j < cols; ++j) {
        const std::size_t k = i * cols + j;  // row-major index in the file
        const std::size_t out = col_major ? j * rows + i : k;
        dst[out] =
            static_cast<T>(t.dtype == DType::F32 ? load_f32(src + 4 * k) : load_f64(src + 8 * k));
      }
    return Status::success();
  }

  // Copies an integer tensor (I64, I32) into dst of t.numel() elements.
  Status copy_int(const TensorInfo& t, std::int64_t* dst, std::size_t count) const noexcept {
    if (t.dtype != DType::I64 && t.dtype != DType::I32)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "' has dtype " +
                                                     dtype_name(t.dtype) + ", expected I64 or I32");
    if (count != t.numel())
      return Status::failure(Code::kFormatError,
                             "tensor '" + t.name + "' has " + std::to_string(t.numel()) +
                                 " elements, the destination " + std::to_string(count));
    const unsigned char* src = bytes(t);
    for (std::size_t k = 0; k < count; ++k) {
      if (t.dtype == DType::I64) {
        dst[k] = static_cast<std::int64_t>(detail::load_u64_le(src + 8 * k));
      } else {
        std::uint32_t u = 0;
        for (int b = 3; b >= 0; --b) u = (u << 8) | src[4 * k + static_cast<std::size_t>(b)];
        dst[k] = static_cast<std::int32_t>(u);
      }
    }
    return Status::success();
  }

 private:
  static float load_f32(const unsigned char* p) noexcept {
    std::uint32_t u = 0;
    for (int b = 3; b >= 0; --b) u = (u << 8) | p[b];
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  static double load_f64(const unsigned char* p) noexcept {
    const std::uint64_t u = detail::load_u64_le(p);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }

  Status parse_impl(const unsigned char* data, std::size_t size) {
    if (size < 8)
      return Status::failure(
          Code::kFormatError,
          "file of " + std::to_string(size) + " bytes is too short for the 8-byte header length");
    const std::uint64_t n = detail::load_u64_le(data);
    if (n > detail::kMaxHeaderBytes)
      return Status::failure(Code::kFormatError,
                             "header length " + std::to_string(n) + " exceeds the limit of " +
                                 std::to_string(detail::kMaxHeaderBytes) + " bytes");
    if (n > size - 8)
      return Status::failure(Code::kFormatError, "header length " + std::to_string(n) +
                                                     " runs past the end of the file (" +
                                                     std::to_string(size - 8) +
                                                     " bytes after the length)");
    const char* header = reinterpret_cast<const char*>(data + 8);
    if (!detail::valid_utf8(data + 8, static_cast<std::size_t>(n)))
      return Status::failure(Code::kFormatError, "header is not valid UTF-8");
    data_ = data + 8 + n;
    data_size_ = size - 8 - static_cast<std::size_t>(n);

    detail::JsonCursor js(header, static_cast<std::size_t>(n));
    if (!js.consume('{')) return js.error("expected '{' opening the header");
    bool seen_metadata = false;
    std::string key;
    if (!js.consume('}')) {
      for (;;) {
        Status s = js.string(key);
        if (!s) return s;
        if (!(s = js.expect(':'))) return s;
        if (key == "__metadata__") {
          if (seen_metadata)
            return Status::failure(Code::kFormatError, "header has two '__metadata__' entries");
          seen_metadata = true;
          if (!(s = parse_metadata(js))) return s;
        } else {
          TensorInfo t;
          t.name = key;
          if (!(s = parse_tensor(js, t))) return s;
          tensors_.push_back(std::move(t));
        }
        if (js.consume('}')) break;
        if (!js.consume(',')) return js.error("expected ',' or '}' after an entry");
      }
    }
    if (!js.at_end()) return js.error("unexpected text after the header object");
    return validate();
  }

  Status parse_metadata(detail::JsonCursor& js) {
    Status s = js.expect('{');
    if (!s) return s;
    if (js.consume('}')) return Status::success();
    std::string k, v;
    for (;;) {
      if (!(s = js.string(k))) return s;
      if (!(s = js.expect(':'))) return s;
      if (!js.peek('"')) return js.error("metadata value of '" + k + "' must be a string");
      if (!(s = js.string(v))) return s;
      if (find_metadata(k))
        return Status::failure(Code::kFormatError, "metadata key '" + k + "' appears twice");
      metadata_.emplace_back(k, v);
      if (js.consume('}')) return Status::success();
      if (!js.consume(',')) return js.error("expected ',' or '}' in __metadata__");
    }
  }

  Status parse_tensor(detail::JsonCursor& js, TensorInfo& t) {
    Status s = js.expect('{');
    if (!s) return s;
    bool has_dtype = false, has_shape = false, has_offsets = false;
    std::string k, v;
    std::vector<std::uint64_t> offsets;
    if (!js.consume('}')) {
      for (;;) {
        if (!(s = js.string(k))) return s;
        if (!(s = js.expect(':'))) return s;
        bool* seen = nullptr;
        if (k == "dtype") {
          seen = &has_dtype;
          if (!(s = js.string(v))) return s;
          bool known = false;
          for (const DTypeInfo& d : kDTypes)
            if (v == d.name) t.dtype = d.dtype, known = true;
          if (!known)
            return Status::failure(Code::kFormatError,
                                   "tensor '" + t.name + "': unknown dtype '" + v + "'");
        } else if (k == "shape") {
          seen = &has_shape;
          if (!(s = js.uint_array(t.shape))) return s;
        } else if (k == "data_offsets") {
          seen = &has_offsets;
          if (!(s = js.uint_array(offsets))) return s;
          if (offsets.size() != 2)
            return Status::failure(Code::kFormatError,
                                   "tensor '" + t.name +
                                       "': data_offsets must hold 2 integers, not " +
                                       std::to_string(offsets.size()));
          t.begin = offsets[0];
          t.end = offsets[1];
        } else {
          return Status::failure(Code::kFormatError,
                                 "tensor '" + t.name + "': unknown field '" + k + "'");
        }
        if (*seen)
          return Status::failure(Code::kFormatError,
                                 "tensor '" + t.name + "': field '" + k + "' appears twice");
        *seen = true;
        if (js.consume('}')) break;
        if (!js.consume(',')) return js.error("expected ',' or '}' in tensor '" + t.name + "'");
      }
    }
    if (!has_dtype)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "': missing dtype");
    if (!has_shape)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "': missing shape");
    if (!has_offsets)
      return Status::failure(Code::kFormatError, "tensor '" + t.name + "': missing data_offsets");
    return Status::success();
  }

  // Byte lengths agree with shapes; the ranges tile the data area exactly.
  Status validate() {
    for (const TensorInfo& t : tensors_) {
      if (t.end < t.begin)
        return Status::failure(Code::kFormatError,
                               "tensor '" + t.name + "': data_offsets [" + std::to_string(t.begin) +
                                   "," + std::to_string(t.end) + "] end before they begin");
      std::uint64_t bytes = dtype_size(t.dtype);
      for (std::uint64_t d : t.shape) {
        if (d != 0 && bytes > UINT64_MAX / d)
          return Status::failure(Code::kFormatError, "tensor '" + t.name + "': shape " +
                                                         shape_string(t.shape) + " overflows");
        bytes *= d;
      }
      if (bytes != t.end - t.begin)
        return Status::failure(Code::kFormatError,
                               "tensor '" + t.name + "': shape " + shape_string(t.shape) + " of " +
                                   dtype_name(t.dtype) + " needs " + std::to_string(bytes) +
                                   " bytes, data_offsets give " + std::to_string(t.end - t.begin));
    }
    std::vector<const TensorInfo*> by_offset;
    by_offset.reserve(tensors_.size());
    for (const TensorInfo& t : tensors_) by_offset.push_back(&t);
    std::sort(by_offset.begin(), by_offset.end(), [](const TensorInfo* a, const TensorInfo* b) {
      return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
    });
    std::uint64_t pos = 0;
    for (const TensorInfo* t : by_offset) {
      if (t->begin != pos)
        return Status::failure(Code::kFormatError, "tensor '" + t->name + "' starts at byte " +
                                                       std::to_string(t->begin) + ", expected " +
                                                       std::to_string(pos) +
                                                       (t->begin < pos ? " (overlap)" : " (gap)"));
      pos = t->end;
    }
    if (pos != data_size_)
      return Status::failure(Code::kFormatError,
                             "tensors cover " + std::to_string(pos) + " bytes of a data area of " +
                                 std::to_string(data_size_) +
                                 (pos < data_size_ ? " (trailing bytes)" : " (truncated file)"));
    std::sort(tensors_.begin(), tensors_.end(),
              [](const TensorInfo& a, const TensorInfo& b) { return a.name < b.name; });
    for (std::size_t i = 1; i < tensors_.size(); ++i)
      if (tensors_[i].name == tensors_[i - 1].name)
        return Status::failure(Code::kFormatError,
                               "tensor '" + tensors_[i].name + "' appears twice");
    return Status::success();
  }

  std::vector<TensorInfo> tensors_;
  std::vector<std::pair<std::string, std::string>> metadata_;
  const unsigned char* data_ = nullptr;
  std::size_t data_size_ = 0;
};

// A safetensors file loaded into memory and parsed: owns its bytes.
class SafetensorsFile {
 public:
  SafetensorsFile() = default;
  SafetensorsFile(const SafetensorsFile&) = delete;  // the view points into bytes_
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;

  Status load(const std::string& path) noexcept {
    Status s = read_file_bytes(path, bytes_, kMaxSafetensorsBytes);
    if (s) s = view_.parse(bytes_.data(), bytes_.size());
    if (!s) {
      bytes_.clear();
      view_ = SafetensorsView();
    }
    return s;
  }
  Status load_buffer(std::vector<unsigned char> bytes) noexcept {
    bytes_ = std::move(bytes);
    return view_.parse(bytes_.data(), bytes_.size());
  }

  const SafetensorsView& view() const noexcept { return view_; }

 private:
  std::vector<unsigned char> bytes_;
  SafetensorsView view_;
};

}  // namespace nmd::io
