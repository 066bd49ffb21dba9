// Whole-clip style transfer: windowing, batched encoding and decoding on a
// no-grad tape, overlap blending of the windows, and the way back to BVH.
#include "nmd/model/transfer.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/resample.hpp"

namespace nmd {
namespace {

constexpr double kFps = 30.0;

io::Motion at_model_rate(const io::Motion& m) {
  return std::abs(m.fps() - kFps) < 1e-6 ? m : io::resample(m, kFps);
}

}  // namespace

Vector blend_style(const Vector& x, const Vector& y, double a) {
  if (x.size() != y.size())
    throw ShapeError(cat("blend_style: codes of ", x.size(), " and ", y.size(), " entries"));
  Vector z = static_cast<Scalar>(1.0 - a) * x + static_cast<Scalar>(a) * y;
  const Scalar n = z.norm();
  if (!(n > Scalar(1e-12)))
    throw ValueError("blend_style: the blended code is zero (opposite codes blended half-way)");
  return z / n;
}

Stylizer::Stylizer(Nmd& model, const ModelData& data) : model_(model), data_(data) {
  if (data.layout.dim() != model.config().features)
    throw ShapeError(cat("Stylizer: feature layout of ", data.layout.dim(),
                         " features for a model of ", model.config().features));
}

void Stylizer::check_skeleton(const io::Motion& motion, const std::string& what) const {
  const io::Skeleton& want = data_.layout.skeleton;
  const io::Skeleton& got = motion.skeleton;
  std::string diff;
  int shown = 0;
  auto note = [&](const std::string& s) {
    if (shown++ < 8) diff += (diff.empty() ? "" : "; ") + s;
  };
  const int n = std::max(want.num_joints(), got.num_joints());
  for (int j = 0; j < n; ++j) {
    if (j >= want.num_joints()) {
      note(cat("extra joint '", got.joint(j).name, "'"));
      continue;
    }
    if (j >= got.num_joints()) {
      note(cat("missing joint '", want.joint(j).name, "'"));
      continue;
    }
    const io::Joint& a = want.joint(j);
    const io::Joint& b = got.joint(j);
    if (a.name != b.name) {
      note(cat("joint ", j, " is '", b.name, "', the model expects '", a.name, "'"));
    } else if (a.parent != b.parent) {
      note(cat("joint '", a.name, "' has another parent"));
    } else if (a.channels != b.channels) {
      note(cat("joint '", a.name, "' has other channels"));
    }
  }
  if (!diff.empty()) {
    if (shown > 8) diff += cat("; and ", shown - 8, " more");
    throw ValueError(cat(what, ": the skeleton differs from the model's: ", diff));
  }
}

Matrix Stylizer::features(const io::Motion& motion) const {
  const io::Motion m = at_model_rate(motion);
  const MatrixD raw = io::motion_to_features(m, data_.layout);
  const Eigen::ArrayXd mean = data_.mean.cast<double>().array();
  const Eigen::ArrayXd sd = data_.stddev.cast<double>().array();
  return ((raw.array().colwise() - mean).colwise() / sd).matrix().cast<Scalar>();
}

Matrix Stylizer::windows(const Matrix& features, Index hop, std::vector<Index>& starts) const {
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

Vector Stylizer::style_code(const io::Motion& motion, Index hop) {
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

Matrix Stylizer::content_codes(const io::Motion& motion, Index hop, std::vector<Index>* starts) {
  std::vector<Index> s;
  const Matrix x = windows(features(motion), hop, s);
  tape_.clear();
  ag::NoGradGuard no_grad(tape_);
  const ag::Var mu = model_.encode_content(tape_.constant(x), static_cast<Index>(s.size())).mu;
  if (starts != nullptr) *starts = s;
  return model_.flatten_segments(mu).value();
}

Matrix Stylizer::transfer_features(const Matrix& content_features, const Vector& style,
                                   const TransferOptions& options) {
  const NmdConfig& c = model_.config();
  if (style.size() != c.style_dim)
    throw ShapeError(
        cat("transfer: a style code of ", style.size(), " entries, the model's has ", c.style_dim));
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
    zs.colwise() = blend_style(mean, style, options.strength);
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

io::Motion Stylizer::transfer(const io::Motion& content, const Vector& style,
                              const TransferOptions& options) {
  check_skeleton(content, "content clip");
  const io::Motion content30 = at_model_rate(content);
  const Matrix z = transfer_features(features(content30), style, options);
  const MatrixD raw = ((z.array().colwise() * data_.stddev.array()).colwise() + data_.mean.array())
                          .matrix()
                          .cast<double>();
  io::Motion out = io::features_to_motion(raw, data_.layout, content30);
  if (std::abs(content.fps() - kFps) >= 1e-6) {
    // Back to the content clip's rate, with its own trajectory frame for frame.
    io::Motion back = io::resample(out, content.fps());
    const Index frames = std::min(back.num_frames(), content.num_frames());
    io::Motion result = content;
    const io::FeatureLayout& l = data_.layout;
    for (int j : l.rotating) {
      const io::Joint& joint = l.skeleton.joint(j);
      for (int r = 0; r < joint.num_rotations; ++r) {
        const int col = joint.rotation_column[static_cast<std::size_t>(r)];
        result.values.col(col).head(frames) = back.values.col(col).head(frames);
      }
    }
    return result;
  }
  return out;
}

io::Motion Stylizer::transfer(const io::Motion& content, const io::Motion& style_clip,
                              const TransferOptions& options) {
  check_skeleton(style_clip, "style clip");
  return transfer(content, style_code(style_clip, options.hop), options);
}

}  // namespace nmd
