// See infer_noexcept.hpp. Compiled with -fno-exceptions -fno-rtti
// (tests/infer/CMakeLists.txt); the guard's macros come before any Eigen header.
#define EIGEN_RUNTIME_NO_MALLOC 1
namespace nmd::test {
inline long g_eigen_violations = 0;
}
// Counted instead of aborting, and active although NDEBUG is defined.
#define eigen_assert(x)                          \
  do {                                           \
    if (!(x)) ++::nmd::test::g_eigen_violations; \
  } while (false)

#include "infer_noexcept.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "nmd/infer.hpp"

namespace nmd::test {
namespace {

using nmd::infer::Code;
using nmd::infer::Index;

// frames x D floats of unit quaternions that wander smoothly (signs flipping
// now and then, as an engine's may).
std::vector<float> wandering_clip(Index frames, Index joints, float speed) {
  std::vector<float> clip(static_cast<std::size_t>(frames * joints * 4));
  for (Index f = 0; f < frames; ++f)
    for (Index j = 0; j < joints; ++j) {
      float* q = clip.data() + (f * joints + j) * 4;
      const float a = speed * static_cast<float>(f) + 0.3f * static_cast<float>(j);
      q[0] = std::cos(a), q[1] = 0.5f * std::sin(a), q[2] = 0.5f * std::sin(0.7f * a),
      q[3] = 0.3f * std::cos(1.3f * a);
      const float n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      const float sign = (f / 17 + j) % 2 ? -1.0f : 1.0f;
      for (int i = 0; i < 4; ++i) q[i] *= sign / n;
    }
  return clip;
}

}  // namespace

NoAllocReport run_without_allocation(const std::vector<unsigned char>& checkpoint_bytes,
                                     void (*begin)(), void (*end)()) {
  NoAllocReport r;
  nmd::infer::Model model;
  nmd::infer::Status s = model.load_buffer(checkpoint_bytes.data(), checkpoint_bytes.size());
  if (!s) {
    r.error = s.message;
    return r;
  }
  nmd::infer::Session session;
  nmd::infer::Stream stream;
  // A batch large enough that every product is a tiled GEMM (40 characters:
  // 160 encoder columns, about 40 segments a decoding round), delays of its own.
  constexpr Index kBatch = 40;
  std::vector<Index> delays(kBatch);
  for (Index i = 0; i < kBatch; ++i) delays[static_cast<std::size_t>(i)] = 7 + i % 25;
  nmd::infer::StreamBatch batch;
  if (!session.init(model) || !stream.init(model) ||
      !batch.init(model, kBatch, {}, delays.data())) {
    r.error = "init failed";
    return r;
  }
  // The foot lock on the checkpoint's rig, sized for the longest clip below.
  nmd::infer::FootLock lock;
  nmd::infer::FootLockStream stream_lock;
  if (model.has_rig() && (!lock.init(model.rig(), 200) ||
                          !stream_lock.init(model.rig(), stream.delay(), 1.0 / 30.0))) {
    r.error = "foot lock init failed";
    return r;
  }
  const Index J = model.config().joints(), D = model.config().features;
  const Index S = model.config().style_dim, C = model.config().content_dim;
  const Index n = model.config().content_segments;
  const std::vector<float> style_clip = wandering_clip(120, J, 0.2f);
  const std::vector<float> content = wandering_clip(200, J, 0.05f);
  std::vector<float> code(static_cast<std::size_t>(S)), blended(code.size());
  std::vector<float> codes(static_cast<std::size_t>(C * n));
  std::vector<float> out(content.size()), frame(static_cast<std::size_t>(D));
  std::vector<float> batch_in(static_cast<std::size_t>(D * kBatch)), batch_out(batch_in.size());
  bool batch_stylised[kBatch];
  r.transfer.assign(content.size(), 0.0f);
  std::vector<float> bad(static_cast<std::size_t>(D), std::numeric_limits<float>::quiet_NaN());
  // A root walking forward at 1.2 m/s at hip height (cm), 30 fps.
  std::vector<float> root(3 * 200);
  for (std::size_t f = 0; f < 200; ++f) {
    root[3 * f] = 0.0f;
    root[3 * f + 1] = 90.0f;
    root[3 * f + 2] = 4.0f * static_cast<float>(f);
  }

  auto expect = [&](const nmd::infer::Status& st, Code want) {
    ++r.calls;
    if (st.code != want) ++r.failed_calls;
  };
  g_eigen_violations = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  begin();
  expect(session.encode_style(style_clip.data(), 120, code.data()), Code::kOk);
  expect(session.encode_style(style_clip.data(), 7, blended.data()), Code::kOk);
  expect(nmd::infer::blend_styles(code.data(), blended.data(), 0.3f, S, blended.data()), Code::kOk);
  expect(nmd::infer::blend_motions(content.data(), content.data() + D, 0.3f, 4 * J, out.data()),
         Code::kOk);
  for (const Index frames : {Index(1), Index(20), Index(32), Index(77), Index(200)})
    expect(session.transfer(content.data(), frames, blended.data(), out.data()), Code::kOk);
  expect(session.content_codes(content.data(), 200, 50, codes.data()), Code::kOk);
  expect(stream.set_style(code.data()), Code::kOk);
  for (Index t = 0; t < 200; ++t) {
    expect(stream.push_frame(content.data() + t * D, frame.data()), Code::kOk);
    if (t == 100) expect(stream.set_style(blended.data()), Code::kOk);
  }
  stream.reset();
  expect(stream.push_frame(content.data(), frame.data()), Code::kOk);
  // The batch: every character its own stretch of the clip, one reset and
  // one style change half-way, then a frame with a NaN (refused).
  for (Index i = 0; i < kBatch; ++i)
    expect(batch.set_style(i, i % 2 ? code.data() : blended.data()), Code::kOk);
  for (Index t = 0; t < 100; ++t) {
    for (Index i = 0; i < kBatch; ++i)
      std::memcpy(batch_in.data() + i * D, content.data() + ((t + 2 * i) % 200) * D,
                  sizeof(float) * static_cast<std::size_t>(D));
    if (t == 50) {
      expect(batch.reset(3), Code::kOk);
      expect(batch.set_style(4, code.data()), Code::kOk);
    }
    expect(batch.push(batch_in.data(), batch_out.data(), batch_stylised), Code::kOk);
  }
  std::memcpy(batch_in.data() + 5 * D, bad.data(), sizeof(float) * static_cast<std::size_t>(D));
  expect(batch.push(batch_in.data(), batch_out.data(), batch_stylised), Code::kNumericError);
  if (model.has_rig()) {
    // After the transfer of 200 frames above: the lock in place, and on a
    // shorter clip into another buffer.
    for (const Index frames : {Index(200), Index(37)})
      expect(lock.apply(root.data(), content.data(), out.data(), frames, 1.0 / 30.0, out.data()),
             Code::kOk);
    std::vector<float>& other = r.transfer;  // sized before the guard
    expect(lock.apply(root.data(), content.data(), out.data(), 5, 1.0 / 30.0, other.data()),
           Code::kOk);
    expect(lock.apply(root.data(), bad.data(), out.data(), 1, 1.0 / 30.0, out.data()),
           Code::kNumericError);
    expect(lock.apply(root.data(), content.data(), out.data(), 201, 1.0 / 30.0, out.data()),
           Code::kInvalidArgument);
    // The stream's lock, frame by frame behind the stream, and after a reset.
    for (Index t = 0; t < 200; ++t) {
      expect(stream.push_frame(content.data() + t * D, frame.data()), Code::kOk);
      expect(
          stream_lock.push(root.data() + 3 * t, content.data() + t * D, frame.data(), frame.data()),
          Code::kOk);
    }
    // And with the root lowered (out_root).
    stream_lock.reset();
    float lowered[3];
    for (Index t = 0; t < 40; ++t)
      expect(stream_lock.push(root.data() + 3 * t, content.data() + t * D, frame.data(),
                              frame.data(), nullptr, lowered),
             Code::kOk);
    stream_lock.reset();
    expect(stream_lock.push(root.data(), bad.data(), frame.data(), frame.data()),
           Code::kNumericError);
    r.foot_lock = true;
  }
  // Failures cost no allocation either.
  expect(session.transfer(nullptr, 10, code.data(), out.data()), Code::kInvalidArgument);
  expect(session.transfer(content.data(), 0, code.data(), out.data()), Code::kInvalidArgument);
  expect(session.transfer(bad.data(), 1, code.data(), out.data()), Code::kNumericError);
  expect(stream.push_frame(bad.data(), frame.data()), Code::kNumericError);
  expect(stream.set_style(bad.data()), Code::kNumericError);
  end();
  Eigen::internal::set_is_malloc_allowed(true);
  r.guard_violations = g_eigen_violations;
  session.transfer(content.data(), 200, blended.data(), out.data());
  if (model.has_rig())
    lock.apply(root.data(), content.data(), out.data(), 200, 1.0 / 30.0, out.data());
  r.transfer = out;

  // The guard is live: a fresh matrix while forbidden is counted.
  g_eigen_violations = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  {
    Eigen::MatrixXf fresh(64, 64);
    fresh.setZero();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  r.guard_detects = g_eigen_violations > 0;
  return r;
}

}  // namespace nmd::test
