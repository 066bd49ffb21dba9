// The weights of a trained NMD model for inference, loaded once from the
// safetensors checkpoint the trainer writes (docs/formats.md, docs/data.md):
// names, shapes, dtypes and the configuration metadata are validated here, so
// no later call has to check them. Immutable after load: one Model may be
// shared by any number of Sessions and Streams on any threads.
// Dimensions: D features (4 J), T window frames, H hidden, C content code,
// S style code, n content segments per window (n divides T).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/kernels/gru.hpp"
#include "nmd/core/kernels/lstm.hpp"
#include "nmd/core/read_file.hpp"
#include "nmd/infer/foot_lock.hpp"
#include "nmd/infer/status.hpp"
#include "nmd/io/safetensors_reader.hpp"

namespace nmd::infer {

using Index = nmd::Index;
using Mat = MatrixT<float>;

// The sizes of the model, from the checkpoint's config.* metadata.
struct ModelConfig {
  Index features = 0;          // D = 4 J + R + K: J unit quaternions (w, x, y, z), then:
  Index root_channels = 0;     // R: 4 root channels (layout.root_channels), or 0
  Index contact_channels = 0;  // K: 0/1 foot contacts (layout.contact_joints), or 0
  Index frames = 0;            // T, frames per window
  Index hidden = 0;            // H
  Index content_dim = 0;       // C
  Index style_dim = 0;         // S
  Index content_segments = 1;  // n: content codes per window (config.content_segments)

  // The quaternion rows, 4 J, and the grounded channels after them.
  Index rotation_features() const noexcept { return features - root_channels - contact_channels; }
  Index joints() const noexcept { return rotation_features() / 4; }
  Index segment_frames() const noexcept { return frames / content_segments; }
};

struct LinearWeights {
  Mat w;  // O x I
  Mat b;  // O x 1
};

struct LstmWeights {
  Mat w_ih, w_hh, b_ih, b_hh;  // 4H x I, 4H x H, 4H x 1, 4H x 1 (gates i, f, g, o)
  kernels::LstmParams<float> params() const noexcept { return {w_ih, w_hh, b_ih, b_hh}; }
};

struct GruWeights {
  Mat w_ih, w_hh, b_ih, b_hh;  // 3H x I, 3H x H, 3H x 1, 3H x 1 (gates r, z, n)
  kernels::GruParams<float> params() const noexcept { return {w_ih, w_hh, b_ih, b_hh}; }
};

class Model {
 public:
  // Reads and validates a checkpoint file. Allocates (the weights); on failure
  // the model is empty and status.message (also error()) says what is wrong.
  Status load_file(const char* path) noexcept {
    clear();
    std::vector<unsigned char> bytes;
    if (path == nullptr) return fail(Code::kInvalidArgument, "checkpoint path is null");
    const Status s = read_file_bytes(path, bytes, io::kMaxSafetensorsBytes);
    if (!s) return fail(Code::kIoError, std::string("checkpoint ") + path + ": " + s.message);
    return load_buffer(bytes.data(), bytes.size());
  }

  // The same from a checkpoint held in memory (e.g. packed in a game's assets);
  // the weights are copied, so the buffer may be freed afterwards.
  Status load_buffer(const void* data, std::size_t size) noexcept {
    clear();
    if (data == nullptr) return fail(Code::kInvalidArgument, "checkpoint buffer is null");
    io::SafetensorsView view;
    const Status s = view.parse(static_cast<const unsigned char*>(data), size);
    if (!s) return fail(Code::kFormatError, std::string("checkpoint: ") + s.message);
    const Status r = load_view(view);
    if (!r) {
      const std::string keep = error_;
      clear();
      error_ = keep;
      return {r.code, error_.c_str()};
    }
    loaded_ = true;
    return Status::success();
  }

  bool loaded() const noexcept { return loaded_; }
  const ModelConfig& config() const noexcept { return config_; }
  // The message of the last failed load ("" after a successful one).
  const std::string& error() const noexcept { return error_; }

  // Names of the J rotating joints, in feature order: quaternion j of a frame
  // is entries [4j, 4j+4) and belongs to joint_names()[j].
  const std::vector<std::string>& joint_names() const noexcept { return joint_names_; }

  // Bytes of the weights and statistics kept in memory (the unused neutral
  // decoder and log-variance head are validated but not kept).
  std::size_t weight_bytes() const noexcept {
    std::size_t n = 0;
    for (const Mat* m : all_matrices()) n += static_cast<std::size_t>(m->size()) * sizeof(float);
    return n;
  }

  // The weights, with the checkpoint's (PyTorch's) semantics.
  const LstmWeights& content_lstm() const noexcept { return content_lstm_; }
  const LinearWeights& content_mu() const noexcept { return content_mu_; }
  const LstmWeights& style_lstm() const noexcept { return style_lstm_; }
  const LinearWeights& style_out() const noexcept { return style_out_; }
  const LinearWeights& decoder_init() const noexcept { return decoder_init_; }
  const GruWeights& decoder_gru() const noexcept { return decoder_gru_; }
  const LinearWeights& decoder_out() const noexcept { return decoder_out_; }
  // The z-score statistics of the training set (D x 1 each; stddev > 0).
  const Mat& mean() const noexcept { return mean_; }
  const Mat& stddev() const noexcept { return stddev_; }

  // The feature conventions (io/feature_convention.hpp). A model trained on
  // the canonical features has a per-joint sign reference (D x 1) and a
  // heading-free root: heading_joint() >= 0, with the root-local side axis
  // (3 x 1). Checkpoints of the legacy features have neither and run as
  // they always did (references (1, 0, 0, 0), the root's world yaw kept).
  const float* sign_reference() const noexcept {
    return sign_reference_.size() > 0 ? sign_reference_.data() : nullptr;
  }
  Index heading_joint() const noexcept { return heading_joint_; }
  const float* side_axis() const noexcept { return side_axis_.data(); }

  // The rig of the rotating joints at rest (rig.* in checkpoint_schema.hpp),
  // what FootLock runs on without a BVH skeleton. Checkpoints written before
  // it (or of a skeleton without recognised legs) have none: has_rig() is
  // false and they load as before; `nmd export IN OUT` re-saves one with it.
  bool has_rig() const noexcept { return has_rig_; }
  const Rig& rig() const noexcept { return rig_; }

 private:
  std::vector<const Mat*> all_matrices() const {
    return {&content_lstm_.w_ih,
            &content_lstm_.w_hh,
            &content_lstm_.b_ih,
            &content_lstm_.b_hh,
            &content_mu_.w,
            &content_mu_.b,
            &style_lstm_.w_ih,
            &style_lstm_.w_hh,
            &style_lstm_.b_ih,
            &style_lstm_.b_hh,
            &style_out_.w,
            &style_out_.b,
            &decoder_init_.w,
            &decoder_init_.b,
            &decoder_gru_.w_ih,
            &decoder_gru_.w_hh,
            &decoder_gru_.b_ih,
            &decoder_gru_.b_hh,
            &decoder_out_.w,
            &decoder_out_.b,
            &mean_,
            &stddev_,
            &sign_reference_,
            &side_axis_};
  }

  void clear() noexcept { *this = Model(); }

  Status fail(Code code, std::string message) noexcept {
    error_ = std::move(message);
    return {code, error_.c_str()};
  }

  // config.<key> as an integer in [1, max]; `fallback` when absent (0: required).
  Status config_int(const io::SafetensorsView& v, const char* key, Index fallback, Index max,
                    Index& out) {
    const std::string name = schema::config_key(key);
    const std::string* text = v.find_metadata(name);
    if (text == nullptr) {
      if (fallback > 0) {
        out = fallback;
        return Status::success();
      }
      return fail(Code::kFormatError, "checkpoint: missing metadata '" + name + "'");
    }
    char* end = nullptr;
    const long long value = std::strtoll(text->c_str(), &end, 10);
    if (text->empty() || end != text->c_str() + text->size() || value < 1 || value > max)
      return fail(Code::kFormatError, "checkpoint: metadata '" + name + "' is '" + *text +
                                          "', expected an integer in [1, " + std::to_string(max) +
                                          "]");
    out = static_cast<Index>(value);
    return Status::success();
  }

  // Checks tensor `name` is rows x cols of floats (a column also as [rows]) and
  // finite; copies it into dst (column-major) unless dst is null.
  Status tensor(const io::SafetensorsView& v, const std::string& name, Index rows, Index cols,
                Mat* dst) {
    const io::TensorInfo* t = v.find(name);
    if (t == nullptr) return fail(Code::kFormatError, "checkpoint: missing tensor '" + name + "'");
    const auto r = static_cast<std::uint64_t>(rows), c = static_cast<std::uint64_t>(cols);
    const bool shape_ok = (t->shape.size() == 2 && t->shape[0] == r && t->shape[1] == c) ||
                          (cols == 1 && t->shape.size() == 1 && t->shape[0] == r);
    if (!shape_ok)
      return fail(Code::kFormatError, "checkpoint: tensor '" + name + "' has shape " +
                                          io::shape_string(t->shape) + ", expected [" +
                                          std::to_string(rows) + "," + std::to_string(cols) + "]");
    Mat scratch;
    Mat& m = dst != nullptr ? *dst : scratch;
    m.resize(rows, cols);
    const Status s =
        v.copy_float(*t, m.data(), static_cast<std::size_t>(m.size()), /*col_major=*/true);
    if (!s) return fail(Code::kFormatError, std::string("checkpoint: ") + s.message);
    if (!m.allFinite())
      return fail(Code::kFormatError, "checkpoint: tensor '" + name + "' has non-finite entries");
    return Status::success();
  }

  Status lstm(const io::SafetensorsView& v, const std::string& prefix, LstmWeights* w) {
    const Index D = config_.features, H = config_.hidden;
    Status s;
    using namespace schema;
    if (!(s = tensor(v, param(prefix, kWeightIh), 4 * H, D, w ? &w->w_ih : nullptr))) return s;
    if (!(s = tensor(v, param(prefix, kWeightHh), 4 * H, H, w ? &w->w_hh : nullptr))) return s;
    if (!(s = tensor(v, param(prefix, kBiasIh), 4 * H, 1, w ? &w->b_ih : nullptr))) return s;
    return tensor(v, param(prefix, kBiasHh), 4 * H, 1, w ? &w->b_hh : nullptr);
  }

  Status linear(const io::SafetensorsView& v, const std::string& prefix, Index in, Index out,
                LinearWeights* w) {
    Status s;
    if (!(s = tensor(v, schema::param(prefix, schema::kWeight), out, in, w ? &w->w : nullptr)))
      return s;
    return tensor(v, schema::param(prefix, schema::kBias), out, 1, w ? &w->b : nullptr);
  }

  // G_M with w, or G_N validated only (w null).
  Status decoder(const io::SafetensorsView& v, const std::string& prefix, Index code,
                 LinearWeights* init, GruWeights* gru, LinearWeights* out) {
    const Index D = config_.features, H = config_.hidden;
    Status s;
    using namespace schema;
    if (!(s = linear(v, prefix + kDecoderInit, code, H, init))) return s;
    const std::string g = prefix + kDecoderGru;
    if (!(s = tensor(v, param(g, kWeightIh), 3 * H, code, gru ? &gru->w_ih : nullptr))) return s;
    if (!(s = tensor(v, param(g, kWeightHh), 3 * H, H, gru ? &gru->w_hh : nullptr))) return s;
    if (!(s = tensor(v, param(g, kBiasIh), 3 * H, 1, gru ? &gru->b_ih : nullptr))) return s;
    if (!(s = tensor(v, param(g, kBiasHh), 3 * H, 1, gru ? &gru->b_hh : nullptr))) return s;
    return linear(v, prefix + kDecoderOut, H, D, out);
  }

  Status load_view(const io::SafetensorsView& v) {
    using namespace schema;
    const std::string* format = v.find_metadata(kFormatKey);
    if (format == nullptr || *format != kFormat)
      return fail(Code::kFormatError, std::string("checkpoint: not an NMD checkpoint (metadata '") +
                                          kFormatKey + "' is not '" + kFormat + "')");
    ModelConfig& c = config_;
    Status s;
    if (!(s = config_int(v, kFeatures, 0, kMaxFeatures, c.features))) return s;
    if (!(s = config_int(v, kFrames, 0, kMaxFrames, c.frames))) return s;
    if (!(s = config_int(v, kHidden, 0, kMaxHidden, c.hidden))) return s;
    if (!(s = config_int(v, kContentDim, 0, kMaxCode, c.content_dim))) return s;
    if (!(s = config_int(v, kStyleDim, 0, kMaxCode, c.style_dim))) return s;
    if (!(s = config_int(v, kContentSegments, 1, kMaxFrames, c.content_segments))) return s;
    if (!(s = read_grounded(v))) return s;
    if (c.rotation_features() < 4 || c.rotation_features() % 4 != 0)
      return fail(Code::kFormatError,
                  "checkpoint: config.features = " + std::to_string(c.features) + " less " +
                      std::to_string(c.root_channels + c.contact_channels) +
                      " grounded channels is not 4 x joints (quaternion features)");
    if (c.frames % c.content_segments != 0)
      return fail(Code::kFormatError,
                  "checkpoint: config.content_segments = " + std::to_string(c.content_segments) +
                      " does not divide config.frames = " + std::to_string(c.frames));
    const Index C = c.content_dim, S = c.style_dim, H = c.hidden, D = c.features;
    if (!(s = lstm(v, kContentLstm, &content_lstm_))) return s;
    if (!(s = linear(v, kContentMu, H, C, &content_mu_))) return s;
    if (!(s = linear(v, kContentLogvar, H, C, nullptr))) return s;
    if (!(s = lstm(v, kStyleLstm, &style_lstm_))) return s;
    if (!(s = linear(v, kStyleOut, H, S, &style_out_))) return s;
    if (!(s = decoder(v, kMainDecoder, C + S, &decoder_init_, &decoder_gru_, &decoder_out_)))
      return s;
    if (!(s = decoder(v, kNeutralDecoder, C, nullptr, nullptr, nullptr))) return s;
    if (!(s = tensor(v, kMean, D, 1, &mean_))) return s;
    if (!(s = tensor(v, kStd, D, 1, &stddev_))) return s;
    if (!(stddev_.array() > 0.0f).all())
      return fail(Code::kFormatError, "checkpoint: normalization.std has a non-positive entry");
    if (!(s = read_conventions(v))) return s;
    if (c.root_channels > 0 && heading_joint_ < 0)
      return fail(Code::kFormatError, std::string("checkpoint: metadata '") +
                                          schema::kRootChannels + "' without '" +
                                          schema::kHeadingJoint + "' (a heading-free root)");
    if (!(s = read_rig(v))) return s;
    return read_joint_names(v);
  }

  // The optional canonical-feature fields (checkpoint_schema.hpp).
  Status read_conventions(const io::SafetensorsView& v) {
    using namespace schema;
    Status s;
    if (v.find(kSignReference) != nullptr &&
        !(s = tensor(v, kSignReference, config_.rotation_features(), 1, &sign_reference_)))
      return s;
    const std::string* k = v.find_metadata(kHeadingJoint);
    if (k == nullptr) return Status::success();
    char* end = nullptr;
    const long long value = std::strtoll(k->c_str(), &end, 10);
    if (k->empty() || end != k->c_str() + k->size() || value < 0 || value >= config_.joints())
      return fail(Code::kFormatError, std::string("checkpoint: metadata '") + kHeadingJoint +
                                          "' is '" + *k + "', expected a joint in [0, " +
                                          std::to_string(config_.joints()) + ")");
    heading_joint_ = static_cast<Index>(value);
    if (!(s = tensor(v, kSideAxis, 3, 1, &side_axis_))) return s;
    if (!(side_axis_.norm() > 0.0f))
      return fail(Code::kFormatError, std::string("checkpoint: ") + kSideAxis + " is zero");
    return Status::success();
  }

  // The optional grounded channels (checkpoint_schema.hpp): "4" root
  // channels, and K contact joints. Checkpoints before them have neither.
  Status read_grounded(const io::SafetensorsView& v) {
    using namespace schema;
    if (const std::string* r = v.find_metadata(kRootChannels)) {
      if (*r != "4")
        return fail(Code::kFormatError, std::string("checkpoint: metadata '") + kRootChannels +
                                            "' is '" + *r + "', expected '4'");
      config_.root_channels = 4;
    }
    if (const io::TensorInfo* t = v.find(kContactJoints)) {
      if (t->shape.size() != 1 || t->shape[0] < 1 || t->shape[0] > 64)
        return fail(Code::kFormatError, std::string("checkpoint: tensor '") + kContactJoints +
                                            "' is not [K] with 1 <= K <= 64");
      config_.contact_channels = static_cast<Index>(t->shape[0]);
    }
    if (config_.root_channels + config_.contact_channels >= config_.features)
      return fail(Code::kFormatError, "checkpoint: more grounded channels than features");
    return Status::success();
  }

  // An integer tensor of exactly `shape` into out, every entry in [lo, hi].
  Status int_tensor(const io::SafetensorsView& v, const char* name,
                    const std::vector<std::uint64_t>& shape, std::int64_t lo, std::int64_t hi,
                    std::vector<std::int64_t>& out) {
    const io::TensorInfo* t = v.find(name);
    if (t == nullptr)
      return fail(Code::kFormatError, std::string("checkpoint: missing tensor '") + name + "'");
    if (t->shape != shape)
      return fail(Code::kFormatError, std::string("checkpoint: tensor '") + name + "' has shape " +
                                          io::shape_string(t->shape) + ", expected " +
                                          io::shape_string(shape));
    out.assign(static_cast<std::size_t>(t->numel()), 0);
    const Status s = v.copy_int(*t, out.data(), out.size());
    if (!s) return fail(Code::kFormatError, std::string("checkpoint: ") + s.message);
    for (std::int64_t x : out)
      if (x < lo || x > hi)
        return fail(Code::kFormatError, std::string("checkpoint: tensor '") + name +
                                            "' has entry " + std::to_string(x) + " outside [" +
                                            std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return Status::success();
  }

  // The optional rig (checkpoint_schema.hpp, rig.*): all of it or none, its
  // indices in range, its numbers finite, its quaternions non-zero (stored
  // normalised), and a rig FootLock can run (RigT::check).
  Status read_rig(const io::SafetensorsView& v) {
    using namespace schema;
    if (v.find(kRigParents) == nullptr) {
      if (v.find(kRigOffsets) != nullptr || v.find(kRigPre) != nullptr ||
          v.find(kRigRootTransform) != nullptr || v.find(kRigLegs) != nullptr ||
          v.find_metadata(kRigUp) != nullptr)
        return fail(Code::kFormatError,
                    std::string("checkpoint: rig entries without '") + kRigParents + "'");
      return Status::success();
    }
    const Index J = config_.joints();
    const auto j = static_cast<std::uint64_t>(J);
    Status s;
    std::vector<std::int64_t> parents, legs;
    if (!(s = int_tensor(v, kRigParents, {j}, -1, J - 1, parents))) return s;
    const io::TensorInfo* lt = v.find(kRigLegs);
    if (lt == nullptr || lt->shape.size() != 2 || lt->shape[1] != 4 || lt->shape[0] < 1 ||
        lt->shape[0] > j)
      return fail(Code::kFormatError, std::string("checkpoint: tensor '") + kRigLegs +
                                          "' is missing or not [L,4] with 1 <= L <= J");
    if (!(s = int_tensor(v, kRigLegs, lt->shape, 1, J - 1, legs))) return s;
    Mat offsets, pre, root;
    if (!(s = tensor(v, kRigOffsets, J, 3, &offsets))) return s;
    if (!(s = tensor(v, kRigPre, J, 4, &pre))) return s;
    if (!(s = tensor(v, kRigRootTransform, 7, 1, &root))) return s;
    const std::string* up = v.find_metadata(kRigUp);
    if (up == nullptr || up->size() != 1 || (*up)[0] < '0' || (*up)[0] > '2')
      return fail(Code::kFormatError,
                  std::string("checkpoint: metadata '") + kRigUp + "' is missing or not 0, 1 or 2");
    Rig r;
    r.up = (*up)[0] - '0';
    // Optional (checkpoint_schema.hpp): checkpoints before it were all
    // Bandai-Namco centimetres, unit 1.
    if (const std::string* scale = v.find_metadata(kRigUnitScale)) {
      char* end = nullptr;
      const double value = std::strtod(scale->c_str(), &end);
      if (scale->empty() || end != scale->c_str() + scale->size() || !(value > 0) ||
          !std::isfinite(value))
        return fail(Code::kFormatError, std::string("checkpoint: metadata '") + kRigUnitScale +
                                            "' is not a positive number");
      r.unit_scale = static_cast<float>(value);
    }
    for (Index k = 0; k < J; ++k) {
      r.parents.push_back(static_cast<int>(parents[static_cast<std::size_t>(k)]));
      r.offsets.emplace_back(offsets(k, 0), offsets(k, 1), offsets(k, 2));
      const Rig::Quat q(pre(k, 0), pre(k, 1), pre(k, 2), pre(k, 3));
      if (!(q.norm() > 1e-3f))
        return fail(Code::kFormatError,
                    std::string("checkpoint: ") + kRigPre + " has a zero quaternion");
      r.pre.push_back(q.normalized());
    }
    r.above_translation = Rig::Vec3(root(0), root(1), root(2));
    const Rig::Quat above(root(3), root(4), root(5), root(6));
    if (!(above.norm() > 1e-3f))
      return fail(Code::kFormatError,
                  std::string("checkpoint: ") + kRigRootTransform + " has a zero rotation");
    r.above_rotation = above.normalized();
    for (std::size_t l = 0; l + 3 < legs.size(); l += 4)
      r.legs.push_back({static_cast<int>(legs[l]), static_cast<int>(legs[l + 1]),
                        static_cast<int>(legs[l + 2]), static_cast<int>(legs[l + 3])});
    const Status c = r.check();
    if (!c) return fail(Code::kFormatError, std::string("checkpoint: ") + c.message);
    rig_ = std::move(r);
    has_rig_ = true;
    return Status::success();
  }

  // The rotating joints' names, in feature order (metadata layout.rotating_names,
  // comma-separated; checkpoints written before it are re-saved by nmd export).
  Status read_joint_names(const io::SafetensorsView& v) {
    const std::string* names = v.find_metadata(schema::kRotatingNames);
    if (names == nullptr)
      return fail(Code::kFormatError,
                  std::string("checkpoint: missing metadata '") + schema::kRotatingNames +
                      "' (a checkpoint written before it: re-save it with `nmd export IN OUT`)");
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = names->find(',', start);
      joint_names_.push_back(names->substr(start, comma - start));
      if (joint_names_.back().empty())
        return fail(Code::kFormatError,
                    "checkpoint: an empty joint name in " + std::string(schema::kRotatingNames));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (static_cast<Index>(joint_names_.size()) != config_.joints())
      return fail(Code::kFormatError, std::string("checkpoint: ") + schema::kRotatingNames +
                                          " names " + std::to_string(joint_names_.size()) +
                                          " joints, the model has " +
                                          std::to_string(config_.joints()));
    return Status::success();
  }

  bool loaded_ = false;
  ModelConfig config_;
  std::string error_;
  std::vector<std::string> joint_names_;
  LstmWeights content_lstm_, style_lstm_;
  LinearWeights content_mu_, style_out_, decoder_init_, decoder_out_;
  GruWeights decoder_gru_;
  Mat mean_, stddev_;
  Mat sign_reference_;  // D x 1, or empty (legacy features)
  Mat side_axis_;       // 3 x 1, when heading_joint_ >= 0
  Index heading_joint_ = -1;
  Rig rig_;  // valid when has_rig_
  bool has_rig_ = false;
};

}  // namespace nmd::infer
