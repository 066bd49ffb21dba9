// Loading checks everything once: a missing file, a truncated or corrupt one,
// a missing tensor, a wrong shape, bad metadata each give a status naming the
// fault; and calls with bad arguments are refused with a status, not a crash.
#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>
#include <limits>

#include "checkpoint_bytes.hpp"
#include "io/motion_data.hpp"
#include "nmd/infer.hpp"

namespace {

using nmd::infer::Code;
using nmd::infer::Index;

std::string shipped_path() {
  return nmd::test::repo_dir() + "/docs/models/nmd-bandai2.safetensors";
}

std::vector<unsigned char> shipped_bytes() {
  std::ifstream in(shipped_path(), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The bytes with the first `from` replaced by `to` (same length: offsets stay valid).
std::vector<unsigned char> replaced(std::vector<unsigned char> bytes, const std::string& from,
                                    const std::string& to) {
  REQUIRE(from.size() == to.size());
  const std::string text(bytes.begin(), bytes.end());
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  std::copy(to.begin(), to.end(), bytes.begin() + static_cast<std::ptrdiff_t>(at));
  return bytes;
}

struct Rejected {
  Code code;
  std::string message;
};

Rejected load_bytes(const std::vector<unsigned char>& bytes) {
  nmd::infer::Model m;
  const nmd::infer::Status s = m.load_buffer(bytes.data(), bytes.size());
  CHECK(!m.loaded());
  CHECK(m.error() == s.message);
  return {s.code, s.message};
}

}  // namespace

TEST_CASE("the shipped model loads from a file and from memory alike", "[infer][load]") {
  nmd::infer::Model file, memory;
  REQUIRE(file.load_file(shipped_path().c_str()).ok());
  const std::vector<unsigned char> bytes = shipped_bytes();
  REQUIRE(memory.load_buffer(bytes.data(), bytes.size()).ok());
  const nmd::infer::ModelConfig& c = file.config();
  CHECK(c.features == 84);
  CHECK(c.frames == 32);
  CHECK(c.hidden == 128);
  CHECK(c.style_dim == 128);
  CHECK(c.content_segments == 8);  // the shipped model's 8 codes per window (docs/training.md)
  REQUIRE(file.joint_names().size() == 21);
  CHECK(file.joint_names().front() == "Hips");  // joint_Root is static, not a feature
  CHECK(file.decoder_gru().w_hh == memory.decoder_gru().w_hh);
  CHECK(file.mean() == memory.mean());
  // Weights kept: everything but the log-variance head and the neutral decoder.
  CHECK(file.weight_bytes() > 1'700'000);
  CHECK(file.weight_bytes() < 1'900'000);
}

TEST_CASE("a bad checkpoint is refused with a status naming the fault", "[infer][load]") {
  nmd::infer::Model m;
  const nmd::infer::Status missing = m.load_file("/nonexistent/model.safetensors");
  CHECK(missing.code == Code::kIoError);
  CHECK_THAT(missing.message, Catch::Contains("/nonexistent/model.safetensors"));

  const std::vector<unsigned char> good = shipped_bytes();
  const std::vector<unsigned char> truncated(good.begin(), good.end() - 100);
  Rejected r = load_bytes(truncated);
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("truncated"));

  r = load_bytes(replaced(good, "\"main_decoder.out.bias\"", "\"main_decoder.out.biaX\""));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("missing tensor 'main_decoder.out.bias'"));

  // The config no longer matches the weights.
  r = load_bytes(replaced(good, "\"config.hidden\":\"128\"", "\"config.hidden\":\"127\""));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("has shape [512,84], expected [508,84]"));

  r = load_bytes(replaced(good, "\"config.frames\":\"32\"", "\"config.frames\":\"3x\""));
  CHECK_THAT(r.message, Catch::Contains("config.frames"));
  // A window length that would size gigabytes of buffers is refused before any allocation.
  r = load_bytes(nmd::test::with_metadata(good, "config.frames", "1000000000"));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message,
             Catch::Contains("config.frames' is '1000000000', expected an integer in [1, 1024]"));

  r = load_bytes(replaced(good, "nmd-checkpoint-1", "nmd-checkpoint-9"));
  CHECK_THAT(r.message, Catch::Contains("not an NMD checkpoint"));

  // The joint names: one per feature joint, and a file written before the key
  // existed is told how to re-save it.
  r = load_bytes(nmd::test::with_metadata(good, "layout.rotating_names", "Hips,Spine"));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("layout.rotating_names names 2 joints"));
  r = load_bytes(replaced(good, "\"layout.rotating_names\"", "\"layout.rotating_nameX\""));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("re-save it with `nmd export IN OUT`"));

  r = load_bytes(nmd::test::with_metadata(good, "config.content_segments", "3"));
  CHECK(r.code == Code::kFormatError);
  CHECK_THAT(r.message, Catch::Contains("content_segments = 3 does not divide config.frames = 32"));
  nmd::infer::Model four;
  const std::vector<unsigned char> n4 =
      nmd::test::with_metadata(good, "config.content_segments", "4");
  REQUIRE(four.load_buffer(n4.data(), n4.size()).ok());
  CHECK(four.config().content_segments == 4);
}

TEST_CASE("calls with bad arguments return a status", "[infer][errors]") {
  nmd::infer::Model empty;
  nmd::infer::Session session;
  nmd::infer::Stream stream;
  CHECK(session.init(empty).code == Code::kNotReady);
  CHECK(stream.init(empty).code == Code::kNotReady);
  std::vector<float> frame(84, 0.0f), code(128, 0.0f), out(84 * 40);
  CHECK(session.transfer(frame.data(), 1, code.data(), out.data()).code == Code::kNotReady);
  CHECK(stream.push_frame(frame.data(), out.data()).code == Code::kNotReady);

  nmd::infer::Model model;
  REQUIRE(model.load_file(shipped_path().c_str()).ok());
  CHECK(session.init(model, {0}).code == Code::kInvalidArgument);
  CHECK(session.init(model, {33}).code == Code::kInvalidArgument);
  CHECK(stream.init(model, {8, 6}).code == Code::kInvalidArgument);   // delay < hop - 1
  CHECK(stream.init(model, {8, 32}).code == Code::kInvalidArgument);  // delay > T - 1
  REQUIRE(session.init(model).ok());
  REQUIRE(stream.init(model, {4, 3}).ok());
  CHECK(stream.push_frame(frame.data(), out.data()).code == Code::kNotReady);  // no style yet

  for (Index j = 0; j < 84; j += 4) frame[static_cast<std::size_t>(j)] = 1;  // identity pose
  REQUIRE(session.encode_style(frame.data(), 1, code.data()).ok());
  CHECK(session.transfer(nullptr, 1, code.data(), out.data()).code == Code::kInvalidArgument);
  CHECK(session.transfer(frame.data(), 1, nullptr, out.data()).code == Code::kInvalidArgument);
  CHECK(session.transfer(frame.data(), 0, code.data(), out.data()).code == Code::kInvalidArgument);
  CHECK(session.content_codes(frame.data(), 1, 0, out.data()).code == Code::kInvalidArgument);
  std::vector<float> nan_frame = frame;
  nan_frame[5] = std::numeric_limits<float>::quiet_NaN();
  CHECK(session.transfer(nan_frame.data(), 1, code.data(), out.data()).code == Code::kNumericError);
  CHECK(stream.set_style(code.data()).ok());
  CHECK(stream.push_frame(nan_frame.data(), out.data()).code == Code::kNumericError);
  CHECK(stream.frames() == 0);  // a refused frame is not taken
  CHECK(stream.push_frame(frame.data(), out.data()).ok());

  std::vector<float> opposite(code.size());
  for (std::size_t i = 0; i < code.size(); ++i) opposite[i] = -code[i];
  CHECK(nmd::infer::blend_styles(code.data(), opposite.data(), 0.5f, 128, out.data()).code ==
        Code::kNumericError);
}
