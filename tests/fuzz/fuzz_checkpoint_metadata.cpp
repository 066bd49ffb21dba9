// libFuzzer target of the checkpoint validators: the tiny checkpoint
// (tiny_model.hpp) with its metadata and tensor entries changed by the input,
// then read by the readers of the inference side: nmd::infer's Model and the
// tools' load_clip_model (infer + io::read_model_data: layout, skeleton,
// labels, rig); a model both accept then runs a transfer. A refusal is a
// status or an nmd::Error with a message; any other exception, a crash or a
// non-finite result is a finding. (The training side's load_checkpoint is
// held by the hostile corpus, tests/tools/hostile_corpus.py: this build
// links no training code.)
//
// Input: lines of edits, applied in order.
//   key=value        set metadata key (in value, \n is a newline, \\ a backslash)
//   -key             remove metadata key
//   @name:i=number   set element i (row-major) of tensor name (F32, F64 or I64)
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"
#include "nmd/infer/model.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/safetensors.hpp"
#include "nmd/transfer/stylizer.hpp"
#include "tiny_model.hpp"

namespace {

using nmd::io::DType;

std::string unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size()) {
      out += s[i + 1] == 'n' ? '\n' : s[i + 1];
      ++i;
    } else {
      out += s[i];
    }
  }
  return out;
}

struct Tensor {
  DType dtype;
  std::vector<std::uint64_t> shape;
  std::vector<double> f;        // F32 and F64, row-major
  std::vector<std::int64_t> i;  // I64
};

// The tiny checkpoint as editable parts.
struct Parts {
  std::map<std::string, std::string> metadata;
  std::map<std::string, Tensor> tensors;
};

const Parts& tiny_parts() {
  static const Parts parts = [] {
    Parts p;
    const std::vector<unsigned char>& bytes = nmd::fuzz::tiny_checkpoint();
    nmd::io::SafetensorsView v;
    if (!v.parse(bytes.data(), bytes.size())) __builtin_trap();
    for (const auto& [k, value] : v.metadata()) p.metadata[k] = value;
    for (const nmd::io::TensorInfo& t : v.tensors()) {
      Tensor x{t.dtype, t.shape, {}, {}};
      const auto n = static_cast<std::size_t>(t.numel());
      if (t.dtype == DType::I64) {
        x.i.resize(n);
        if (!v.copy_int(t, x.i.data(), n)) __builtin_trap();
      } else {
        x.f.resize(n);
        if (!v.copy_float(t, x.f.data(), n, false)) __builtin_trap();
      }
      p.tensors[t.name] = std::move(x);
    }
    return p;
  }();
  return parts;
}

std::vector<unsigned char> serialise(const Parts& p) {
  nmd::io::SafetensorsWriter w;
  for (const auto& [k, v] : p.metadata) w.set_metadata(k, v);
  for (const auto& [name, t] : p.tensors) {
    if (t.dtype == DType::I64) {
      w.add_i64(name, t.i, t.shape);
      continue;
    }
    const auto rows = static_cast<nmd::Index>(t.shape.empty() ? 1 : t.shape[0]);
    const auto cols = static_cast<nmd::Index>(t.shape.size() == 2 ? t.shape[1] : 1);
    nmd::MatrixD m(rows, cols);
    for (nmd::Index r = 0; r < rows; ++r)
      for (nmd::Index c = 0; c < cols; ++c) m(r, c) = t.f[static_cast<std::size_t>(r * cols + c)];
    if (t.dtype == DType::F64) {
      w.add_f64(name, m);
    } else if (t.shape.size() == 2) {
      w.add(name, m);
    } else {
      w.add_vector(name, nmd::VectorT<double>(m.col(0)));
    }
  }
  return w.serialise();
}

void edit(Parts& p, const std::string& line) {
  if (line.empty()) return;
  if (line[0] == '-') {
    p.metadata.erase(line.substr(1));
    return;
  }
  const std::size_t eq = line.find('=');
  if (eq == std::string::npos) return;
  if (line[0] != '@') {
    p.metadata[line.substr(0, eq)] = unescape(line.substr(eq + 1));
    return;
  }
  const std::size_t colon = line.rfind(':', eq);
  if (colon == std::string::npos || colon < 1) return;
  auto t = p.tensors.find(line.substr(1, colon - 1));
  if (t == p.tensors.end()) return;
  const std::string index = line.substr(colon + 1, eq - colon - 1);
  const std::string value = line.substr(eq + 1);
  char* end = nullptr;
  const unsigned long long k = std::strtoull(index.c_str(), &end, 10);
  const std::size_t n = t->second.dtype == DType::I64 ? t->second.i.size() : t->second.f.size();
  if (index.empty() || *end != '\0' || k >= n) return;
  if (t->second.dtype == DType::I64)
    t->second.i[k] = std::strtoll(value.c_str(), nullptr, 10);
  else
    t->second.f[k] = std::strtod(value.c_str(), nullptr);  // nan and inf included
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Parts parts = tiny_parts();
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (std::size_t at = 0; at < text.size();) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    edit(parts, text.substr(at, end - at));
    at = end + 1;
  }
  std::vector<unsigned char> bytes = serialise(parts);

  nmd::infer::Model infer_model;
  const nmd::infer::Status s = infer_model.load_buffer(bytes.data(), bytes.size());
  if (!s && (s.message == nullptr || s.message[0] == '\0')) __builtin_trap();

  std::unique_ptr<nmd::ClipModel> clip_model;
  try {
    clip_model = nmd::load_clip_model_bytes(std::move(bytes), "fuzz.safetensors");
  } catch (const nmd::Error& e) {
    if (e.what()[0] == '\0') __builtin_trap();
    return 0;
  }
  if (!s) __builtin_trap();  // the tools accepted what the inference library refused
  // The tiny clip (the unedited skeleton): an accepted model runs it or
  // refuses it with a message (another skeleton, a layout it cannot use).
  static const nmd::io::Motion clip = nmd::io::parse_bvh(nmd::fuzz::tiny_bvh(24), "tiny.bvh");
  nmd::Stylizer stylizer(*clip_model);
  nmd::TransferOptions options;
  options.foot_lock = (size & 1) != 0;
  nmd::io::Motion out;
  try {
    out = stylizer.transfer(clip, clip, options);
  } catch (const nmd::Error& e) {
    if (e.what()[0] == '\0') __builtin_trap();
    return 0;
  }
  if (out.num_frames() != clip.num_frames() || !out.values.allFinite()) __builtin_trap();
  return 0;
}
