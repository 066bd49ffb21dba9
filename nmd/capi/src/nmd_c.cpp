// The C ABI (nmd_c.h) over nmd/infer.hpp. Built with -fno-exceptions -fno-rtti
// and hidden visibility: only the nmd_* functions are exported. Errors are kept
// per thread (a thread_local buffer), so concurrent callers never race on them.
#define NMD_C_BUILDING 1
#include "nmd_c.h"

#include <cstdio>
#include <memory>
#include <new>
#include <vector>

#include "nmd/infer.hpp"

struct nmd_model {
  nmd::infer::Model model;
};
struct nmd_session {
  nmd::infer::Session session;
};
struct nmd_stream {
  nmd::infer::Stream stream;
  nmd::infer::FootLockStream lock;  // ready when the model has a rig
};
struct nmd_stream_batch {
  nmd::infer::StreamBatch batch;
  std::unique_ptr<bool[]> stylised;  // characters: push's flags
};

namespace {

thread_local char g_error[512] = "";

int report(const nmd::infer::Status& s) noexcept {
  if (s.ok()) return NMD_OK;
  std::snprintf(g_error, sizeof g_error, "%s", s.message);
  return static_cast<int>(s.code);
}

int invalid(const char* what) noexcept {
  return report(nmd::infer::Status::failure(nmd::infer::Code::kInvalidArgument, what));
}

// An error whose message is "name: what" (name the C function).
int failed(nmd::infer::Code code, const char* name, const char* what) noexcept {
  std::snprintf(g_error, sizeof g_error, "%s: %s", name, what);
  return static_cast<int>(code);
}

// The streams and the foot lock run on frames of 4 J quaternions; a model
// with grounded channels (root and contacts after them) runs in a session.
bool grounded(const nmd::infer::Model& m) noexcept {
  return m.config().rotation_features() != m.config().features;
}

int finish_model(nmd_model* m, const nmd::infer::Status& s, nmd_model** out) noexcept {
  if (!s) {
    const int code = report(s);
    delete m;
    return code;
  }
  *out = m;
  return NMD_OK;
}

// nmd_stream_push_locked and nmd_stream_push_locked_root: root_out null keeps
// the caller's root (the content's), else receives the lowered one.
int stream_push_locked(const char* name, nmd_stream* stream, const float* frame,
                       const float* root_position, float* out, float* root_out,
                       int32_t* stylised) noexcept {
  using nmd::infer::Code;
  if (stylised != nullptr) *stylised = 0;
  if (stream == nullptr) return failed(Code::kInvalidArgument, name, "stream is null");
  if (frame == nullptr || root_position == nullptr || out == nullptr)
    return failed(Code::kInvalidArgument, name, "null argument");
  nmd::infer::FootLockStream& lock = stream->lock;
  if (!lock.ready())
    return failed(Code::kNotReady, name, "this checkpoint has no rig; re-save it with nmd export");
  if (lock.frames() != stream->stream.frames())
    return failed(Code::kNotReady, name,
                  "frames were pushed without the lock since the last reset (nmd_stream_reset "
                  "first)");
  // The lock takes the root's local translation (its BVH position channels);
  // the caller gives the world position: t = R_above^-1 (p - t_above).
  const nmd::infer::Rig& rig = lock.rig();
  const Eigen::Vector3f p(root_position[0], root_position[1], root_position[2]);
  const Eigen::Vector3f t = rig.above_rotation.conjugate() * (p - rig.above_translation);
  bool done = false;
  int code = report(stream->stream.push_frame(frame, out, &done));
  if (code != NMD_OK) return code;
  bool locked = false;
  // The stream's output is frame t - delay; before the lock's lookahead fills
  // it is the warm-up pass-through, left as it is (and root_out too).
  Eigen::Vector3f lowered;
  code = report(lock.push(t.data(), frame, out, out, &locked,
                          root_out != nullptr ? lowered.data() : nullptr));
  if (code == NMD_OK && locked && root_out != nullptr) {
    const Eigen::Vector3f world = rig.above_rotation * lowered + rig.above_translation;
    std::copy(world.data(), world.data() + 3, root_out);
  }
  if (stylised != nullptr) *stylised = done ? 1 : 0;
  return code;
}

}  // namespace

extern "C" {

const char* nmd_last_error(void) {
  return g_error;
}

int nmd_model_create_from_file(const char* path, nmd_model** out) {
  if (out == nullptr) return invalid("nmd_model_create_from_file: out is null");
  *out = nullptr;
  auto* m = new (std::nothrow) nmd_model;
  if (m == nullptr) return invalid("nmd_model_create_from_file: out of memory");
  return finish_model(m, m->model.load_file(path), out);
}

int nmd_model_create_from_memory(const void* data, size_t size, nmd_model** out) {
  if (out == nullptr) return invalid("nmd_model_create_from_memory: out is null");
  *out = nullptr;
  auto* m = new (std::nothrow) nmd_model;
  if (m == nullptr) return invalid("nmd_model_create_from_memory: out of memory");
  return finish_model(m, m->model.load_buffer(data, size), out);
}

void nmd_model_destroy(nmd_model* model) {
  delete model;
}

int nmd_model_get_info(const nmd_model* model, nmd_model_info* info) {
  if (model == nullptr || info == nullptr) return invalid("nmd_model_get_info: null argument");
  const nmd::infer::ModelConfig& c = model->model.config();
  info->features = static_cast<int32_t>(c.features);
  info->joints = static_cast<int32_t>(c.joints());
  info->window_frames = static_cast<int32_t>(c.frames);
  info->style_dim = static_cast<int32_t>(c.style_dim);
  info->content_segments = static_cast<int32_t>(c.content_segments);
  info->weight_bytes = static_cast<int64_t>(model->model.weight_bytes());
  return NMD_OK;
}

const char* nmd_model_joint_name(const nmd_model* model, int32_t j) {
  if (model == nullptr || j < 0 || static_cast<std::size_t>(j) >= model->model.joint_names().size())
    return nullptr;
  return model->model.joint_names()[static_cast<std::size_t>(j)].c_str();
}

int nmd_session_create(const nmd_model* model, int32_t hop, nmd_session** out) {
  if (model == nullptr || out == nullptr) return invalid("nmd_session_create: null argument");
  *out = nullptr;
  auto* s = new (std::nothrow) nmd_session;
  if (s == nullptr) return invalid("nmd_session_create: out of memory");
  nmd::infer::SessionOptions options;
  if (hop != 0) options.hop = hop;
  const nmd::infer::Status st = s->session.init(model->model, options);
  if (!st) {
    delete s;
    return report(st);
  }
  *out = s;
  return NMD_OK;
}

void nmd_session_destroy(nmd_session* session) {
  delete session;
}

int nmd_encode_style(nmd_session* session, const float* clip, int64_t frames, float* code) {
  if (session == nullptr) return invalid("nmd_encode_style: session is null");
  return report(session->session.encode_style(clip, frames, code));
}

int nmd_transfer(nmd_session* session, const float* content, int64_t frames, const float* code,
                 float* out) {
  if (session == nullptr) return invalid("nmd_transfer: session is null");
  return report(session->session.transfer(content, frames, code, out));
}

int nmd_blend_styles(const float* x, const float* y, float a, int32_t style_dim, float* out) {
  return report(nmd::infer::blend_styles(x, y, a, style_dim, out));
}

int nmd_blend_motions(const float* p, const float* q, float a, int64_t floats, float* out) {
  if (floats < 4 || floats % 4 != 0)
    return report(nmd::infer::Status::failure(
        nmd::infer::Code::kInvalidArgument,
        "nmd_blend_motions: floats must be a positive multiple of 4 (frames * D)"));
  return report(nmd::infer::blend_motions(p, q, a, floats / 4, out));
}

int nmd_model_has_rig(const nmd_model* model) {
  return model != nullptr && model->model.has_rig() ? 1 : 0;
}

namespace {

// nmd_foot_lock and nmd_foot_lock_root: `name` heads the error messages;
// root_out (frames * 3, world positions) is null for the lock alone, else it
// receives the root lowered by FootLockT::ground_root before the lock.
int foot_lock_clip(const char* name, const nmd_model* model, const float* content,
                   const float* root_positions, int64_t frames, float* out, float* root_out,
                   bool want_root) {
  using nmd::infer::Code;
  using nmd::infer::Status;
  if (model == nullptr || content == nullptr || root_positions == nullptr || out == nullptr ||
      (want_root && root_out == nullptr))
    return failed(Code::kInvalidArgument, name, "null argument");
  // 2^22 frames (39 hours at 30 fps): the buffers below are sized by it.
  if (frames < 1 || frames > (int64_t(1) << 22))
    return failed(Code::kInvalidArgument, name, "frames must be in [1, 2^22]");
  const nmd::infer::Model& m = model->model;
  if (grounded(m))
    return failed(Code::kInvalidArgument, name,
                  "this checkpoint has grounded channels (root and contacts); the C ABI's foot "
                  "lock takes models without them");
  if (!m.has_rig())
    return failed(Code::kNotReady, name, "this checkpoint has no rig; re-save it with nmd export");
  // In double, as nmd transfer locks (nmd::Stylizer): the contact labels
  // threshold speeds and heights, and the same arithmetic gives the same
  // labels, so the two agree to float rounding of the inputs.
  using RigD = nmd::infer::RigT<double>;
  const nmd::infer::Rig& rf = m.rig();
  RigD rig;
  rig.parents = rf.parents;
  for (const auto& o : rf.offsets) rig.offsets.push_back(o.cast<double>());
  for (const auto& q : rf.pre) rig.pre.push_back(q.cast<double>());
  rig.above_rotation = rf.above_rotation.cast<double>();
  rig.above_translation = rf.above_translation.cast<double>();
  rig.up = rf.up;
  rig.unit_scale = static_cast<double>(rf.unit_scale);
  for (const auto& l : rf.legs) rig.legs.push_back({l.upper, l.lower, l.foot, l.toe});
  const std::size_t F = static_cast<std::size_t>(frames);
  const std::size_t D = static_cast<std::size_t>(m.config().features);
  std::vector<double> x, y, root;
  nmd::infer::FootLockT<double> lock;
  Status s = Status::success();
  // Without exceptions a failed allocation ends the process; sizes are bounded above.
  x.assign(content, content + F * D);
  y.assign(out, out + F * D);
  root.resize(3 * F);
  // FootLock takes the root's local translation (its BVH position channels);
  // the caller gives world positions: t = R_above^-1 (p - t_above).
  const Eigen::Quaterniond inverse = rig.above_rotation.conjugate();
  for (std::size_t f = 0; f < F; ++f) {
    const Eigen::Vector3d p(root_positions[3 * f], root_positions[3 * f + 1],
                            root_positions[3 * f + 2]);
    const Eigen::Vector3d t = inverse * (p - rig.above_translation);
    for (int a = 0; a < 3; ++a) root[3 * f + static_cast<std::size_t>(a)] = t[a];
  }
  if (!(s = lock.init(rig, frames))) return report(s);
  std::vector<double> lowered;
  if (want_root) {
    lowered.resize(3 * F);
    if (!(s = lock.ground_root(root.data(), x.data(), y.data(), frames, 1.0 / 30.0,
                               lowered.data())))
      return report(s);
  }
  if (!(s = lock.apply(root.data(), x.data(), y.data(), frames, 1.0 / 30.0, y.data(), nullptr,
                       want_root ? lowered.data() : nullptr)))
    return report(s);
  for (std::size_t i = 0; i < F * D; ++i) out[i] = static_cast<float>(y[i]);
  if (want_root)  // back to world positions: p = R_above t + t_above
    for (std::size_t f = 0; f < F; ++f) {
      const Eigen::Vector3d t(lowered[3 * f], lowered[3 * f + 1], lowered[3 * f + 2]);
      const Eigen::Vector3d p = rig.above_rotation * t + rig.above_translation;
      for (int a = 0; a < 3; ++a)
        root_out[3 * f + static_cast<std::size_t>(a)] = static_cast<float>(p[a]);
    }
  return NMD_OK;
}

}  // namespace

int nmd_foot_lock(const nmd_model* model, const float* content, const float* root_positions,
                  int64_t frames, float* out) {
  return foot_lock_clip("nmd_foot_lock", model, content, root_positions, frames, out, nullptr,
                        false);
}

int nmd_foot_lock_root(const nmd_model* model, const float* content, const float* root_positions,
                       int64_t frames, float* out, float* root_out) {
  return foot_lock_clip("nmd_foot_lock_root", model, content, root_positions, frames, out, root_out,
                        true);
}

int nmd_stream_create(const nmd_model* model, int32_t hop, int32_t delay, nmd_stream** out) {
  if (model == nullptr || out == nullptr) return invalid("nmd_stream_create: null argument");
  *out = nullptr;
  if (grounded(model->model))
    return invalid(
        "nmd_stream_create: this checkpoint has grounded channels (root and contacts); streams "
        "take models without them (a session runs it)");
  auto* s = new (std::nothrow) nmd_stream;
  if (s == nullptr) return invalid("nmd_stream_create: out of memory");
  nmd::infer::StreamOptions options;
  if (hop != 0) options.hop = hop;
  options.delay = delay;
  nmd::infer::Status st = s->stream.init(model->model, options);
  // The lock's lookahead is the stream's delay: it adds no latency. 30 fps,
  // the model's rate.
  if (st && model->model.has_rig()) {
    st = s->lock.init(model->model.rig(), s->stream.delay(), 1.0 / 30.0);
  }
  if (!st) {
    delete s;
    return report(st);
  }
  *out = s;
  return NMD_OK;
}

void nmd_stream_destroy(nmd_stream* stream) {
  delete stream;
}

int nmd_stream_set_style(nmd_stream* stream, const float* code) {
  if (stream == nullptr) return invalid("nmd_stream_set_style: stream is null");
  return report(stream->stream.set_style(code));
}

int nmd_stream_push(nmd_stream* stream, const float* frame, float* out, int32_t* stylised) {
  if (stream == nullptr) return invalid("nmd_stream_push: stream is null");
  bool done = false;
  const int code = report(stream->stream.push_frame(frame, out, &done));
  if (stylised != nullptr) *stylised = done ? 1 : 0;
  return code;
}

int nmd_stream_push_locked(nmd_stream* stream, const float* frame, const float* root_position,
                           float* out, int32_t* stylised) {
  return stream_push_locked("nmd_stream_push_locked", stream, frame, root_position, out, nullptr,
                            stylised);
}

int nmd_stream_push_locked_root(nmd_stream* stream, const float* frame, const float* root_position,
                                float* out, float* root_out, int32_t* stylised) {
  if (root_out == nullptr) return invalid("nmd_stream_push_locked_root: null argument");
  return stream_push_locked("nmd_stream_push_locked_root", stream, frame, root_position, out,
                            root_out, stylised);
}

int nmd_stream_reset(nmd_stream* stream) {
  if (stream == nullptr) return invalid("nmd_stream_reset: stream is null");
  stream->stream.reset();
  stream->lock.reset();
  return NMD_OK;
}

int32_t nmd_stream_delay(const nmd_stream* stream) {
  return stream == nullptr ? -1 : static_cast<int32_t>(stream->stream.delay());
}

int nmd_stream_batch_create(const nmd_model* model, int32_t characters, int32_t hop,
                            const int32_t* delays, nmd_stream_batch** out) {
  if (model == nullptr || out == nullptr) return invalid("nmd_stream_batch_create: null argument");
  *out = nullptr;
  if (characters < 1) return invalid("nmd_stream_batch_create: characters must be at least 1");
  if (grounded(model->model))
    return invalid(
        "nmd_stream_batch_create: this checkpoint has grounded channels (root and contacts); "
        "streams take models without them (a session runs it)");
  auto* b = new (std::nothrow) nmd_stream_batch;
  if (b == nullptr) return invalid("nmd_stream_batch_create: out of memory");
  nmd::infer::StreamOptions options;
  if (hop != 0) options.hop = hop;
  std::vector<nmd::infer::Index> d;
  if (delays != nullptr) d.assign(delays, delays + characters);
  b->stylised.reset(new (std::nothrow) bool[static_cast<std::size_t>(characters)]);
  if (b->stylised == nullptr) {
    delete b;
    return invalid("nmd_stream_batch_create: out of memory");
  }
  const nmd::infer::Status st =
      b->batch.init(model->model, characters, options, delays != nullptr ? d.data() : nullptr);
  if (!st) {
    delete b;
    return report(st);
  }
  *out = b;
  return NMD_OK;
}

void nmd_stream_batch_destroy(nmd_stream_batch* batch) {
  delete batch;
}

int nmd_stream_batch_set_style(nmd_stream_batch* batch, int32_t character, const float* code) {
  if (batch == nullptr) return invalid("nmd_stream_batch_set_style: batch is null");
  return report(batch->batch.set_style(character, code));
}

int nmd_stream_batch_push(nmd_stream_batch* batch, const float* frames, float* out,
                          int32_t* stylised) {
  if (batch == nullptr) return invalid("nmd_stream_batch_push: batch is null");
  bool* flags = batch->stylised.get();
  const int code = report(batch->batch.push(frames, out, flags));
  if (stylised != nullptr)
    for (nmd::infer::Index i = 0; i < batch->batch.size(); ++i) stylised[i] = flags[i] ? 1 : 0;
  return code;
}

int nmd_stream_batch_reset(nmd_stream_batch* batch, int32_t character) {
  if (batch == nullptr) return invalid("nmd_stream_batch_reset: batch is null");
  return report(batch->batch.reset(character));
}

int32_t nmd_stream_batch_delay(const nmd_stream_batch* batch, int32_t character) {
  if (batch == nullptr || character < 0 || character >= batch->batch.size()) return -1;
  return static_cast<int32_t>(batch->batch.delay(character));
}

}  // extern "C"
