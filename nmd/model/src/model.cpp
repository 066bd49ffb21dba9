// The NMD model's four modules and their forward passes (model.hpp). Modules
// are named as the checkpoint schema (core/checkpoint_schema.hpp) spells them.
// Dimensions: D features, T frames, B batch, H hidden, C content code, S style code.
#include "nmd/model/model.hpp"

#include "nmd/autograd/ops.hpp"
#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"

namespace nmd {
namespace {

const NmdConfig& validated(const NmdConfig& c) {
  c.validate();
  return c;
}

template <typename... Lists>
std::vector<ag::Param*> joined(Lists... lists) {
  std::vector<ag::Param*> all;
  (all.insert(all.end(), lists.begin(), lists.end()), ...);
  return all;
}

void check_clip(ag::Var x, Index batch, const NmdConfig& c, const char* who) {
  if (!x.valid()) throw ValueError(cat(who, ": empty input handle"));
  if (batch < 1 || x.rows() != c.features || x.cols() != c.frames * batch)
    throw ShapeError(cat(who, ": input is ", shape_str(x.value()), ", expected ", c.features,
                         " x (", c.frames, " frames * ", batch, " clips)"));
}

}  // namespace

ContentEncoder::ContentEncoder(const NmdConfig& c, Rng& rng)
    : lstm(schema::kContentLstm, c.features, c.hidden, rng),
      mu(schema::kContentMu, c.hidden, c.content_dim, rng),
      logvar(schema::kContentLogvar, c.hidden, c.content_dim, rng) {}

std::vector<ag::Param*> ContentEncoder::params() {
  return joined(lstm.params(), mu.params(), logvar.params());
}

StyleEncoder::StyleEncoder(const NmdConfig& c, Rng& rng)
    : lstm(schema::kStyleLstm, c.features, c.hidden, rng),
      out(schema::kStyleOut, c.hidden, c.style_dim, rng) {}

std::vector<ag::Param*> StyleEncoder::params() {
  return joined(lstm.params(), out.params());
}

Decoder::Decoder(const std::string& prefix, Index code_dim, const NmdConfig& c, Rng& rng)
    : init(prefix + schema::kDecoderInit, code_dim, c.hidden, rng),
      gru(prefix + schema::kDecoderGru, code_dim, c.hidden, rng),
      out(prefix + schema::kDecoderOut, c.hidden, c.features, rng) {}

std::vector<ag::Param*> Decoder::params() {
  return joined(init.params(), gru.params(), out.params());
}

Nmd::Nmd(const NmdConfig& config, std::uint64_t seed)
    : config_(validated(config)),
      rng_(seed),
      content_encoder_(config_, rng_),
      style_encoder_(config_, rng_),
      main_decoder_(schema::kMainDecoder, config_.content_dim + config_.style_dim, config_, rng_),
      neutral_decoder_(schema::kNeutralDecoder, config_.content_dim, config_, rng_) {
  if (config_.style_classes > 0)
    style_classifier_.emplace(schema::kStyleClassifier,
                              config_.content_segments * config_.content_dim, config_.style_classes,
                              rng_);
}

ContentCode Nmd::encode_content(ag::Var x, Index batch) {
  check_clip(x, batch, config_, "Nmd::encode_content");
  const layers::LstmResult r = content_encoder_.lstm.forward(x, batch);
  const Index n = config_.content_segments, len = config_.segment_frames();
  ag::Var h = r.h;  // H x B, the last step: segment n-1 ends there
  if (n > 1) {
    // The hidden state at the last frame of every segment, H x (n*B).
    std::vector<ag::Var> ends;
    for (Index k = 0; k < n; ++k)
      ends.push_back(ag::slice_cols(r.y, ((k + 1) * len - 1) * batch, batch));
    h = ag::concat_cols(ends);
  }
  return {content_encoder_.mu.forward(h), content_encoder_.logvar.forward(h)};
}

ag::Var Nmd::encode_style(ag::Var x, Index batch) {
  check_clip(x, batch, config_, "Nmd::encode_style");
  const ag::Var h = style_encoder_.lstm.forward(x, batch).h;
  return ag::l2_normalize_cols(style_encoder_.out.forward(h));  // S x B, unit columns
}

ag::Var Nmd::decode(Decoder& d, ag::Var code) {
  const Index n = config_.content_segments, len = config_.segment_frames();
  const Index b = code.cols() / n;
  if (n == 1) {
    const ag::Var h0 = ag::tanh(d.init.forward(code));                     // H x B
    const ag::Var y = d.gru.forward_constant(code, config_.frames, h0).y;  // H x (T*B)
    return d.out.forward(y);                                               // D x (T*B)
  }
  // Step t reads the code of segment t / len: each segment's block repeated len times.
  std::vector<ag::Var> steps;
  for (Index k = 0; k < n; ++k) {
    const ag::Var segment = ag::slice_cols(code, k * b, b);
    for (Index t = 0; t < len; ++t) steps.push_back(segment);
  }
  const ag::Var h0 = ag::tanh(d.init.forward(steps.front()));        // H x B, from segment 0
  const ag::Var y = d.gru.forward(ag::concat_cols(steps), b, h0).y;  // H x (T*B)
  return d.out.forward(y);
}

namespace {

// B from a content code of n*B columns; throws ShapeError naming `who` otherwise.
Index clips_of(ag::Var z_c, const NmdConfig& c, const char* who) {
  const Index n = c.content_segments;
  if (z_c.rows() != c.content_dim || z_c.cols() < n || z_c.cols() % n != 0)
    throw ShapeError(cat(who, ": z_c is ", shape_str(z_c.value()), ", expected ", c.content_dim,
                         " x (", n, " segments * B)"));
  return z_c.cols() / n;
}

}  // namespace

ag::Var Nmd::decode_main(ag::Var z_c, ag::Var z_s) {
  const Index b = clips_of(z_c, config_, "Nmd::decode_main");
  if (z_s.rows() != config_.style_dim || z_s.cols() != b)
    throw ShapeError(cat("Nmd::decode_main: z_c ", shape_str(z_c.value()), " and z_s ",
                         shape_str(z_s.value()), ", expected ", config_.content_dim, " x (",
                         config_.content_segments, " * B) and ", config_.style_dim, " x B"));
  // The same style code on every segment.
  const std::vector<ag::Var> repeated(static_cast<std::size_t>(config_.content_segments), z_s);
  const ag::Var styles = config_.content_segments == 1 ? z_s : ag::concat_cols(repeated);
  return decode(main_decoder_, ag::concat_rows({z_c, styles}));
}

ag::Var Nmd::decode_neutral(ag::Var z_c) {
  clips_of(z_c, config_, "Nmd::decode_neutral");
  return decode(neutral_decoder_, z_c);
}

ag::Var Nmd::flatten_segments(ag::Var z_c) const {
  const Index n = config_.content_segments;
  const Index b = clips_of(z_c, config_, "Nmd::flatten_segments");
  if (n == 1) return z_c;
  std::vector<ag::Var> parts;
  for (Index k = 0; k < n; ++k) parts.push_back(ag::slice_cols(z_c, k * b, b));
  return ag::concat_rows(parts);
}

ag::Var Nmd::classify_style(ag::Var flat_codes) {
  if (!style_classifier_)
    throw ValueError("Nmd::classify_style: the model has no style classifier");
  const Index rows = config_.content_segments * config_.content_dim;
  if (flat_codes.rows() != rows)
    throw ShapeError(cat("Nmd::classify_style: codes ", shape_str(flat_codes.value()),
                         ", expected ", rows, " x B"));
  return style_classifier_->forward(flat_codes);
}

std::vector<ag::Param*> Nmd::params() {
  return joined(coupled_params(), neutral_params(), style_params());
}

std::vector<ag::Param*> Nmd::style_params() {
  if (!style_classifier_) return {};
  return style_classifier_->params();
}

std::vector<ag::Param*> Nmd::coupled_params() {
  return joined(content_encoder_.params(), style_encoder_.params(), main_decoder_.params());
}

std::vector<ag::Param*> Nmd::encoder_params() {
  return joined(content_encoder_.params(), style_encoder_.params());
}

ag::Param& Nmd::param(const std::string& name) {
  for (ag::Param* p : params())
    if (p->name == name) return *p;
  throw ValueError(cat("Nmd: no parameter named '", name, "'"));
}

void Nmd::set_num_threads(int n) {
  content_encoder_.lstm.set_num_threads(n);
  style_encoder_.lstm.set_num_threads(n);
  main_decoder_.gru.set_num_threads(n);
  neutral_decoder_.gru.set_num_threads(n);
  for (layers::Linear* l :
       {&content_encoder_.mu, &content_encoder_.logvar, &style_encoder_.out, &main_decoder_.init,
        &main_decoder_.out, &neutral_decoder_.init, &neutral_decoder_.out})
    l->set_num_threads(n);
  if (style_classifier_) style_classifier_->set_num_threads(n);
}

}  // namespace nmd
