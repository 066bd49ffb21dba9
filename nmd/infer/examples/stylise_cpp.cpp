// Example host in C++ (built with -fno-exceptions -fno-rtti, as many engines
// are): one Model shared by two characters, each stylised live on its own
// thread by its own Stream, and a whole clip through a Session. The clips are
// the model's mean pose with every joint swinging a little. Exits 1 if a call
// fails or an output is not a unit quaternion.
// Usage: nmd_example_cpp MODEL.safetensors
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "nmd/infer.hpp"

namespace {

using nmd::infer::Index;

// frames x D floats: the mean pose of the training set, each joint turned by
// amplitude * sin(speed f + phase_j) about one of the axes.
std::vector<float> make_clip(const nmd::infer::Model& model, Index frames, float speed,
                             float amplitude) {
  const Index J = model.config().joints();
  std::vector<float> clip(static_cast<std::size_t>(frames * 4 * J));
  for (Index f = 0; f < frames; ++f)
    for (Index j = 0; j < J; ++j) {
      Eigen::Quaternionf rest(model.mean()(4 * j), model.mean()(4 * j + 1), model.mean()(4 * j + 2),
                              model.mean()(4 * j + 3));
      rest.normalize();
      const float angle =
          amplitude * std::sin(speed * static_cast<float>(f) + 0.7f * static_cast<float>(j));
      const Eigen::Quaternionf q =
          rest * Eigen::Quaternionf(Eigen::AngleAxisf(angle, Eigen::Vector3f::Unit(j % 3)));
      float* out = clip.data() + (f * J + j) * 4;
      out[0] = q.w(), out[1] = q.x(), out[2] = q.y(), out[3] = q.z();
    }
  return clip;
}

bool all_unit(const float* x, std::size_t quaternions) {
  for (std::size_t i = 0; i < quaternions; ++i) {
    const float* q = x + 4 * i;
    if (!(std::abs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0f) <
          1e-4f))
      return false;
  }
  return true;
}

bool ok(const nmd::infer::Status& s, const char* what) {
  if (!s) std::fprintf(stderr, "nmd_example_cpp: %s: %s\n", what, s.message);
  return s.ok();
}

// One character: its own Stream over the shared model, frames pushed as a game
// loop would, one per tick. Returns the number of stylised frames, -1 on failure.
int run_character(const nmd::infer::Model& model, const std::vector<float>& code,
                  const std::vector<float>& motion) {
  nmd::infer::Stream stream;
  if (!ok(stream.init(model), "Stream::init") || !ok(stream.set_style(code.data()), "set_style"))
    return -1;
  const Index D = model.config().features;
  const Index frames = static_cast<Index>(motion.size()) / D;
  std::vector<float> out(static_cast<std::size_t>(D));
  int stylised_frames = 0;
  for (Index f = 0; f < frames; ++f) {
    bool stylised = false;
    if (!ok(stream.push_frame(motion.data() + f * D, out.data(), &stylised), "push_frame"))
      return -1;
    if (!all_unit(out.data(), static_cast<std::size_t>(D / 4))) return -1;
    stylised_frames += stylised ? 1 : 0;
  }
  return stylised_frames;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: nmd_example_cpp MODEL.safetensors\n");
    return 2;
  }
  nmd::infer::Model model;
  if (!ok(model.load_file(argv[1]), "Model::load_file")) return 1;
  const nmd::infer::ModelConfig& c = model.config();
  std::printf("model: %lld joints, windows of %lld frames, %lld content segment(s), %.2f MB\n",
              static_cast<long long>(c.joints()), static_cast<long long>(c.frames),
              static_cast<long long>(c.content_segments), model.weight_bytes() / 1e6);

  const std::vector<float> lively = make_clip(model, 96, 0.4f, 0.5f);
  const std::vector<float> calm = make_clip(model, 150, 0.1f, 0.15f);
  const Index calm_frames = static_cast<Index>(calm.size()) / c.features;
  std::vector<float> code(static_cast<std::size_t>(c.style_dim));
  std::vector<float> out(calm.size());

  nmd::infer::Session session;
  if (!ok(session.init(model), "Session::init") ||
      !ok(session.encode_style(lively.data(), 96, code.data()), "encode_style") ||
      !ok(session.transfer(calm.data(), calm_frames, code.data(), out.data()), "transfer"))
    return 1;
  if (!all_unit(out.data(), out.size() / 4)) {
    std::fprintf(stderr, "nmd_example_cpp: the transfer's output is not unit quaternions\n");
    return 1;
  }

  // Two characters on two threads share the model; each owns its stream.
  int results[2] = {0, 0};
  std::thread first([&] { results[0] = run_character(model, code, calm); });
  std::thread second([&] { results[1] = run_character(model, code, lively); });
  first.join();
  second.join();
  if (results[0] <= 0 || results[1] <= 0) {
    std::fprintf(stderr, "nmd_example_cpp: a stream failed\n");
    return 1;
  }
  std::printf("transfer of %lld frames ok; two streams on two threads: %d and %d frames stylised\n",
              static_cast<long long>(calm_frames), results[0], results[1]);
  return 0;
}
