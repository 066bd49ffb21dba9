// The NMD model: content encoder E_C, style encoder E_S, main decoder G_M and
// neutral decoder G_N, built from the layers library with the checkpoint's
// PyTorch names (content_encoder.lstm.weight_ih_l0, ..., neutral_decoder.out.bias).
// Dimensions: D features, T frames, B batch, H hidden, C content code, S style code.
// Sequences are D x (T*B), step t in columns [t*B, (t+1)*B); style codes are S x B;
// content codes are C x (n*B) with n = config.content_segments, segment k in
// columns [k*B, (k+1)*B) (the same layout as a sequence of n steps).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/linear.hpp"
#include "nmd/layers/lstm.hpp"
#include "nmd/model/config.hpp"

namespace nmd {

// E_C: LSTM(D -> H) over the clip; its hidden state at the last frame of each of
// the n segments -> mu, logvar (C each per segment).
struct ContentEncoder {
  ContentEncoder(const NmdConfig& c, Rng& rng);
  layers::LSTM lstm;
  layers::Linear mu, logvar;
  std::vector<ag::Param*> params();
};

// E_S: LSTM(D -> H); last hidden state -> Linear(H -> S), L2-normalised per column.
struct StyleEncoder {
  StyleEncoder(const NmdConfig& c, Rng& rng);
  layers::LSTM lstm;
  layers::Linear out;
  std::vector<ag::Param*> params();
};

// G_M / G_N: GRU(I -> H) fed at step t the code of t's segment, h0 = tanh(init(code
// of segment 0)), then Linear(H -> D) on every step's output. I = C + S (main: the
// style code is the same on every segment) or C (neutral).
struct Decoder {
  Decoder(const std::string& prefix, Index code_dim, const NmdConfig& c, Rng& rng);
  layers::Linear init;
  layers::GRU gru;
  layers::Linear out;
  std::vector<ag::Param*> params();
};

struct ContentCode {
  ag::Var mu;      // C x (n*B)
  ag::Var logvar;  // C x (n*B)
};

class Nmd {
 public:
  // Validates the config and initialises every parameter as PyTorch does
  // (U(-1/sqrt(fan), 1/sqrt(fan))), drawn from a generator seeded with `seed`.
  Nmd(const NmdConfig& config, std::uint64_t seed);
  Nmd(const Nmd&) = delete;
  Nmd& operator=(const Nmd&) = delete;

  // x: D x (T*B) -> mu, logvar (C x (n*B)). The encoders throw ShapeError unless x
  // is D x (T*B) with the config's D and T.
  ContentCode encode_content(ag::Var x, Index batch);
  // x: D x (T*B) -> unit style code z_s (S x B).
  ag::Var encode_style(ag::Var x, Index batch);
  // z_c (C x (n*B)), z_s (S x B) -> D x (T*B).
  ag::Var decode_main(ag::Var z_c, ag::Var z_s);
  // z_c (C x (n*B)) -> D x (T*B).
  ag::Var decode_neutral(ag::Var z_c);
  // The n segment codes of each clip stacked into one column: C x (n*B) -> (n*C) x B
  // (what L_cont compares, and what `nmd encode` and the latent plots show).
  ag::Var flatten_segments(ag::Var z_c) const;

  // The style adversary D (config.style_classes = K > 0): a Linear(n*C -> K)
  // on flatten_segments of a content code, (n*C) x B -> K x B logits. Throws
  // ValueError when the model has no classifier.
  ag::Var classify_style(ag::Var flat_codes);

  // Every parameter in checkpoint order (PyTorch's state_dict order), D's last.
  std::vector<ag::Param*> params();
  // G_N (the neutral phase's group) and E_C + E_S + G_M (the coupled phase's group).
  std::vector<ag::Param*> neutral_params() { return neutral_decoder_.params(); }
  std::vector<ag::Param*> coupled_params();
  // E_C + E_S (what the swapped-code term may hold fixed, config.hpp).
  std::vector<ag::Param*> encoder_params();
  // D's weight and bias (the style phase's group); empty without a classifier.
  std::vector<ag::Param*> style_params();
  // The parameter of that name; throws ValueError naming it if there is none.
  ag::Param& param(const std::string& name);

  // Threads of every layer (default 2).
  void set_num_threads(int n);
  const NmdConfig& config() const { return config_; }

 private:
  // code: I x (n*B), one column block per segment.
  ag::Var decode(Decoder& d, ag::Var code);

  NmdConfig config_;
  Rng rng_;  // only for the initialisation; declared before the modules it feeds
  ContentEncoder content_encoder_;
  StyleEncoder style_encoder_;
  Decoder main_decoder_;
  Decoder neutral_decoder_;
  // Drawn after every other module: their initialisation does not depend on it.
  std::optional<layers::Linear> style_classifier_;
};

}  // namespace nmd
