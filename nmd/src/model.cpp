// The NMD model's four modules and their forward passes (model.hpp).
// Dimensions: D features, T frames, B batch, H hidden, C content code, S style code.
#include "nmd/model/model.hpp"

#include "nmd/autograd/ops.hpp"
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
    : lstm("content_encoder.lstm", c.features, c.hidden, rng),
      mu("content_encoder.mu", c.hidden, c.content_dim, rng),
      logvar("content_encoder.logvar", c.hidden, c.content_dim, rng) {}

std::vector<ag::Param*> ContentEncoder::params() {
  return joined(lstm.params(), mu.params(), logvar.params());
}

StyleEncoder::StyleEncoder(const NmdConfig& c, Rng& rng)
    : lstm("style_encoder.lstm", c.features, c.hidden, rng),
      out("style_encoder.out", c.hidden, c.style_dim, rng) {}

std::vector<ag::Param*> StyleEncoder::params() {
  return joined(lstm.params(), out.params());
}

Decoder::Decoder(const std::string& prefix, Index code_dim, const NmdConfig& c, Rng& rng)
    : init(prefix + ".init", code_dim, c.hidden, rng),
      gru(prefix + ".gru", code_dim, c.hidden, rng),
      out(prefix + ".out", c.hidden, c.features, rng) {}

std::vector<ag::Param*> Decoder::params() {
  return joined(init.params(), gru.params(), out.params());
}

Nmd::Nmd(const NmdConfig& config, std::uint64_t seed)
    : config_(validated(config)),
      rng_(seed),
      content_encoder_(config_, rng_),
      style_encoder_(config_, rng_),
      main_decoder_("main_decoder", config_.content_dim + config_.style_dim, config_, rng_),
      neutral_decoder_("neutral_decoder", config_.content_dim, config_, rng_) {}

ContentCode Nmd::encode_content(ag::Var x, Index batch) {
  check_clip(x, batch, config_, "Nmd::encode_content");
  const ag::Var h = content_encoder_.lstm.forward(x, batch).h;  // H x B, the last step
  return {content_encoder_.mu.forward(h), content_encoder_.logvar.forward(h)};
}

ag::Var Nmd::encode_style(ag::Var x, Index batch) {
  check_clip(x, batch, config_, "Nmd::encode_style");
  const ag::Var h = style_encoder_.lstm.forward(x, batch).h;
  return ag::l2_normalize_cols(style_encoder_.out.forward(h));  // S x B, unit columns
}

ag::Var Nmd::decode(Decoder& d, ag::Var code, Index frames) {
  const ag::Var h0 = ag::tanh(d.init.forward(code));             // H x B
  const ag::Var y = d.gru.forward_constant(code, frames, h0).y;  // H x (T*B)
  return d.out.forward(y);                                       // D x (T*B)
}

ag::Var Nmd::decode_main(ag::Var z_c, ag::Var z_s) {
  if (z_c.rows() != config_.content_dim || z_s.rows() != config_.style_dim ||
      z_c.cols() != z_s.cols())
    throw ShapeError(cat("Nmd::decode_main: z_c ", shape_str(z_c.value()), " and z_s ",
                         shape_str(z_s.value()), ", expected ", config_.content_dim, " x B and ",
                         config_.style_dim, " x B"));
  return decode(main_decoder_, ag::concat_rows({z_c, z_s}), config_.frames);
}

ag::Var Nmd::decode_neutral(ag::Var z_c) {
  if (z_c.rows() != config_.content_dim)
    throw ShapeError(cat("Nmd::decode_neutral: z_c is ", shape_str(z_c.value()), ", expected ",
                         config_.content_dim, " x B"));
  return decode(neutral_decoder_, z_c, config_.frames);
}

std::vector<ag::Param*> Nmd::params() {
  return joined(rest_params(), neutral_params());
}

std::vector<ag::Param*> Nmd::rest_params() {
  return joined(content_encoder_.params(), style_encoder_.params(), main_decoder_.params());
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
}

}  // namespace nmd
