// The training-side forward of whole-clip transfer on the tape (nmd::Nmd in
// no-grad mode, all windows of a clip as one batch), with its own windowing
// and blend: the reference the inference library (and through it nmd transfer)
// is held to. Test code only; the product runs a trained model through
// nmd::infer alone. Clips at 30 fps.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "nmd/autograd/ops.hpp"
#include "nmd/autograd/tape.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/features.hpp"
#include "nmd/train/checkpoint.hpp"

namespace nmd::test {

struct TapeOptions {
  Index hop = 8;
  double strength = 1.0;
};

class TapeReference {
 public:
  TapeReference(Nmd& model, const ModelData& data) : model_(model), data_(data) {
    if (data.layout.dim() != model.config().features)
      throw ShapeError(cat("Stylizer: feature layout of ", data.layout.dim(),
                           " features for a model of ", model.config().features));
  }

  Matrix features(const io::Motion& motion) const {
    const io::Motion& m = motion;  // 30 fps clips only
    MatrixD raw = io::motion_to_features(m, data_.layout);
    if (data_.layout.canonical()) {  // the training data's conventions (io::Dataset)
      MatrixT<float> f = raw.cast<float>();
      io::canonicalize_take(f, data_.layout);
      raw = f.cast<double>();
    }
    const Eigen::ArrayXd mean = data_.mean.cast<double>().array();
    const Eigen::ArrayXd sd = data_.stddev.cast<double>().array();
    return ((raw.array().colwise() - mean).colwise() / sd).matrix().cast<Scalar>();
  }

  Matrix windows(const Matrix& features, Index hop, std::vector<Index>& starts) const {
    const Index t = model_.config().frames;
    if (hop < 1) throw UsageError(cat("transfer: the window hop must be at least 1, got ", hop));
    const Index d = features.rows();
    Matrix clip = features;
    if (clip.cols() == 0) throw ValueError("transfer: the clip has no frames");
    if (clip.cols() < t) {
      // Reflection padding (..., 2, 1, 0, 1, 2, ... at the end): frame f >= F maps
      // to 2(F-1) - f, bouncing back and forth for very short clips.
      const Index f = clip.cols();
      clip.resize(d, t);
      for (Index i = 0; i < t; ++i) {
        Index k = i;
        if (f > 1) {
          const Index period = 2 * (f - 1);
          k = i % period;
          if (k >= f) k = period - k;
        } else {
          k = 0;
        }
        clip.col(i) = features.col(k);
      }
    }
    const Index frames = clip.cols();
    starts.clear();
    for (Index s = 0; s + t <= frames; s += hop) starts.push_back(s);
    if (starts.back() + t < frames) starts.push_back(frames - t);
    const Index b = static_cast<Index>(starts.size());
    Matrix x(d, t * b);  // step k of window w in column k*B + w
    for (Index w = 0; w < b; ++w)
      for (Index k = 0; k < t; ++k)
        x.col(k * b + w) = clip.col(starts[static_cast<std::size_t>(w)] + k);
    return x;
  }

  Vector style_code(const io::Motion& motion, Index hop = 8) {
    std::vector<Index> starts;
    const Matrix x = windows(features(motion), hop, starts);
    tape_.clear();
    ag::NoGradGuard no_grad(tape_);
    const Matrix z =
        model_.encode_style(tape_.constant(x), static_cast<Index>(starts.size())).value();
    Vector mean = z.rowwise().mean();
    const Scalar n = mean.norm();
    if (!(n > Scalar(1e-12))) throw ValueError("style_code: the window codes cancel out");
    return mean / n;
  }

  Matrix content_codes(const io::Motion& motion, Index hop, std::vector<Index>* starts) {
    std::vector<Index> s;
    const Matrix x = windows(features(motion), hop, s);
    tape_.clear();
    ag::NoGradGuard no_grad(tape_);
    const ag::Var mu = model_.encode_content(tape_.constant(x), static_cast<Index>(s.size())).mu;
    if (starts != nullptr) *starts = s;
    return model_.flatten_segments(mu).value();
  }

  Matrix transfer_features(const Matrix& content_features, const Vector& style,
                           const TapeOptions& options) {
    const NmdConfig& c = model_.config();
    if (style.size() != c.style_dim)
      throw ShapeError(cat("transfer: a style code of ", style.size(), " entries, the model's has ",
                           c.style_dim));
    if (!(options.strength >= 0.0 && options.strength <= 1.0))
      throw UsageError(cat("transfer: strength must be in [0, 1], got ", options.strength));
    std::vector<Index> starts;
    const Matrix x = windows(content_features, options.hop, starts);
    const Index b = static_cast<Index>(starts.size());
    const Index t = c.frames, d = c.features;

    tape_.clear();
    ag::NoGradGuard no_grad(tape_);
    const ag::Var input = tape_.constant(x);
    const ag::Var mu = model_.encode_content(input, b).mu;
    Matrix zs(style.size(), b);
    if (options.strength < 1.0) {
      // The content clip's own style, as the mean of its windows' unit codes.
      const Matrix own = model_.encode_style(input, b).value();
      Vector mean = own.rowwise().mean();
      mean /= std::max(mean.norm(), Scalar(1e-12));
      Vector z = static_cast<Scalar>(1.0 - options.strength) * mean +
                 static_cast<Scalar>(options.strength) * style;
      zs.colwise() = z / z.norm();
    } else {
      zs.colwise() = style;
    }
    const Matrix y = model_.decode_main(mu, tape_.constant(zs)).value();  // D x (T*B)

    // Blend the windows back into one clip, in raw (de-normalised) features.
    const Index frames = std::max(content_features.cols(), t);
    const Eigen::ArrayXf mean = data_.mean.array();
    const Eigen::ArrayXf sd = data_.stddev.array();
    Matrix acc = Matrix::Zero(d, frames);
    Eigen::VectorXf weight = Eigen::VectorXf::Zero(frames);
    for (Index w = 0; w < b; ++w) {
      for (Index k = 0; k < t; ++k) {
        const Index f = starts[static_cast<std::size_t>(w)] + k;
        // Triangular weight, never zero, so a frame covered once keeps its value.
        const Scalar wk = static_cast<Scalar>(std::min(k + 1, t - k));
        Vector q = (y.col(k * b + w).array() * sd + mean).matrix();
        for (Index j = 0; j + 3 < d; j += 4) {
          // Hemisphere alignment with what is accumulated so far.
          if (acc.col(f).segment<4>(j).dot(q.segment<4>(j)) < 0) q.segment<4>(j) *= -1;
        }
        acc.col(f) += wk * q;
        weight(f) += wk;
      }
    }
    for (Index f = 0; f < frames; ++f) {
      acc.col(f) /= weight(f);
      for (Index j = 0; j + 3 < d; j += 4) {
        const Scalar n = acc.col(f).segment<4>(j).norm();
        if (n > Scalar(1e-8))
          acc.col(f).segment<4>(j) /= n;
        else
          acc.col(f).segment<4>(j) << 1, 0, 0, 0;
      }
    }
    // Back to z-scores (the callers' currency), cropped to the clip's length.
    Matrix out = ((acc.array().colwise() - mean).colwise() / sd).matrix();
    return out.leftCols(content_features.cols());
  }

 private:
  Nmd& model_;
  const ModelData& data_;
  ag::Tape tape_;
};

}  // namespace nmd::test
