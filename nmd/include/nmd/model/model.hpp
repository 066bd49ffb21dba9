// The NMD model: content encoder E_C, style encoder E_S, main decoder G_M and
// neutral decoder G_N, built from the layers library with the checkpoint's
// PyTorch names (content_encoder.lstm.weight_ih_l0, ..., neutral_decoder.out.bias).
// Dimensions: D features, T frames, B batch, H hidden, C content code, S style code.
// Sequences are D x (T*B), step t in columns [t*B, (t+1)*B); codes are C x B, S x B.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/linear.hpp"
#include "nmd/layers/lstm.hpp"
#include "nmd/model/config.hpp"

namespace nmd {

// E_C: LSTM(D -> H) over the clip; its last hidden state -> mu, logvar (C each).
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

// G_M / G_N: GRU(I -> H) fed the code at every step, h0 = tanh(init(code)), then
// Linear(H -> D) on every step's output. I = C + S (main) or C (neutral).
struct Decoder {
  Decoder(const std::string& prefix, Index code_dim, const NmdConfig& c, Rng& rng);
  layers::Linear init;
  layers::GRU gru;
  layers::Linear out;
  std::vector<ag::Param*> params();
};

struct ContentCode {
  ag::Var mu;      // C x B
  ag::Var logvar;  // C x B
};

class Nmd {
 public:
  // Validates the config and initialises every parameter as PyTorch does
  // (U(-1/sqrt(fan), 1/sqrt(fan))), drawn from a generator seeded with `seed`.
  Nmd(const NmdConfig& config, std::uint64_t seed);
  Nmd(const Nmd&) = delete;
  Nmd& operator=(const Nmd&) = delete;

  // x: D x (T*B) -> mu, logvar (C x B). The encoders throw ShapeError unless x is
  // D x (T*B) with the config's D and T.
  ContentCode encode_content(ag::Var x, Index batch);
  // x: D x (T*B) -> unit style code z_s (S x B).
  ag::Var encode_style(ag::Var x, Index batch);
  // [z_c; z_s] ((C+S) x B) -> D x (T*B).
  ag::Var decode_main(ag::Var z_c, ag::Var z_s);
  // z_c (C x B) -> D x (T*B).
  ag::Var decode_neutral(ag::Var z_c);

  // Every parameter in checkpoint order (PyTorch's state_dict order).
  std::vector<ag::Param*> params();
  // G_N (the neutral phase's group) and E_C + E_S + G_M (the coupled phase's group).
  std::vector<ag::Param*> neutral_params() { return neutral_decoder_.params(); }
  std::vector<ag::Param*> rest_params();
  // The parameter of that name; throws ValueError naming it if there is none.
  ag::Param& param(const std::string& name);

  // Threads of every layer (default 2).
  void set_num_threads(int n);
  const NmdConfig& config() const { return config_; }

 private:
  static ag::Var decode(Decoder& d, ag::Var code, Index frames);

  NmdConfig config_;
  Rng rng_;  // only for the initialisation; declared before the modules it feeds
  ContentEncoder content_encoder_;
  StyleEncoder style_encoder_;
  Decoder main_decoder_;
  Decoder neutral_decoder_;
};

}  // namespace nmd
