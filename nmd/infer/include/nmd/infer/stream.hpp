// Live stylisation of one character: push_frame(frame) -> the stylised frame
// `delay` frames back. A Stream is a StreamBatch (stream_batch.hpp, where the
// algorithm is described) of one character: the same windows, schedule and
// blend, at one column, where its products are Eigen's matrix-vector products.
//
// Frames are laid out as in session.hpp (J unit quaternions, w x y z). The
// first T - 1 pushes are the warm-up: no window has ended, and push_frame
// passes the (delayed) input frame through with stylised = false.
// One Stream per character; it is not shared, its Model may be. For many
// characters on one thread, one StreamBatch steps them all at a lower cost
// per character (docs/embedding.md).
#pragma once

#include "nmd/infer/stream_batch.hpp"

namespace nmd::infer {

class Stream {
 public:
  // Sizes the buffers (allocates; the model must outlive the stream). The
  // style starts unset: push_frame refuses frames until set_style.
  Status init(const Model& model, const StreamOptions& options = {}) noexcept {
    return batch_.init(model, 1, options);
  }

  // The style code (S floats) used from the next window on; may change at any time.
  Status set_style(const float* code) noexcept { return batch_.set_style(0, code); }

  // Takes frame t (D floats) and writes frame t - delay() into out (D floats):
  // stylised once warm, else the input frame itself (frame 0 while t < delay).
  // *stylised (optional) tells which.
  Status push_frame(const float* frame, float* out, bool* stylised = nullptr) noexcept {
    return batch_.push(frame, out, stylised);
  }

  // Starts a new stream (a cut, a new character): forgets every frame, keeps the style.
  void reset() noexcept { batch_.reset(0); }

  Index delay() const noexcept { return batch_.delay(0); }
  Index hop() const noexcept { return batch_.hop(); }
  // Bytes of this stream's buffers (the model's weights not included).
  std::size_t memory_bytes() const noexcept { return batch_.memory_bytes(); }
  // Frames pushed since init or reset.
  Index frames() const noexcept { return batch_.frames(0); }
  // Decoder segments (L = T / n frames each) the last push_frame ran.
  Index segments_decoded() const noexcept { return batch_.segments_decoded(); }

 private:
  StreamBatch batch_;
};

}  // namespace nmd::infer
