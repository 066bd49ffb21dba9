// Safetensors checkpoints: round trips, the row-major layout PyTorch expects,
// files written by an independent Python writer, strict rejection of broken
// files with messages naming the fault, and atomic writes.
#include <sys/resource.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "common/fixture.hpp"
#include "io/safetensors_noexcept.hpp"
#include "io/scratch.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/safetensors.hpp"

using Catch::Matchers::Contains;
using nmd::Index;
using nmd::io::Checkpoint;
using nmd::io::SafetensorsView;
using nmd::io::SafetensorsWriter;

namespace {

using nmd::test::scratch_dir;

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A file of the given header text (not padded) followed by `data` bytes.
std::vector<unsigned char> raw_file(const std::string& header, std::size_t data_bytes) {
  std::vector<unsigned char> out;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>(header.size() >> (8 * i)));
  out.insert(out.end(), header.begin(), header.end());
  out.resize(out.size() + data_bytes, 0);
  return out;
}

std::string parse_error(const std::vector<unsigned char>& bytes) {
  SafetensorsView v;
  const nmd::io::Status s = v.parse(bytes.data(), bytes.size());
  return s ? std::string() : s.message;
}

nmd::Matrix ramp(Index rows, Index cols, float scale, float shift) {
  nmd::Matrix m(rows, cols);
  for (Index i = 0; i < rows; ++i)
    for (Index j = 0; j < cols; ++j) m(i, j) = scale * static_cast<float>(i * cols + j) + shift;
  return m;
}

}  // namespace

TEST_CASE("safetensors round trip of F32, F64, I64 tensors and metadata", "[io][safetensors]") {
  nmd::Rng rng(3);
  const Index rows = GENERATE(1, 3, 8);
  nmd::Matrix w(rows, 5);
  rng.fill_normal(w);
  nmd::Vector b(rows);
  rng.fill_normal(b);
  nmd::MatrixD m2(2, rows);
  rng.fill_normal(m2);

  SafetensorsWriter out;
  out.add("layer.weight", w);
  out.add_vector("layer.bias", b);
  out.add_f64("adam.m", m2);
  out.add_i64("step", {42, -7}, {2});
  out.add("empty", nmd::Matrix(0, 4));
  out.set_metadata("config", "{\"hidden\": 128, \"tab\":\"\t\"}");
  out.set_metadata("styles", "normal,caf\xc3\xa9");
  const std::vector<unsigned char> bytes = out.serialise();
  REQUIRE((bytes.size() - 8) % 8 == 0);  // header padded, data area aligned

  const Checkpoint c = Checkpoint::from_bytes(bytes, "mem.safetensors");
  REQUIRE(c.matrix("layer.weight", rows, 5) == w);
  REQUIRE(c.vector("layer.bias", rows) == b);
  REQUIRE(c.matrix_f64("adam.m", 2, rows) == m2);
  REQUIRE(c.int64s("step", 2) == std::vector<std::int64_t>{42, -7});
  REQUIRE(c.matrix("empty", 0, 4).size() == 0);
  REQUIRE(c.metadata("config") == "{\"hidden\": 128, \"tab\":\"\t\"}");
  REQUIRE(c.metadata("styles") == "normal,caf\xc3\xa9");
  REQUIRE(c.names() ==
          std::vector<std::string>{"adam.m", "empty", "layer.bias", "layer.weight", "step"});
}

TEST_CASE("safetensors stores a column-major Matrix in PyTorch's row-major order",
          "[io][safetensors]") {
  SafetensorsWriter out;
  out.add("m", ramp(2, 3, 1.0f, 0.0f));  // m(i, j) = 3 i + j
  const std::vector<unsigned char> bytes = out.serialise();
  SafetensorsView v;
  REQUIRE(v.parse(bytes.data(), bytes.size()).ok());
  const nmd::io::TensorInfo* t = v.find("m");
  REQUIRE(t != nullptr);
  REQUIRE(t->shape == std::vector<std::uint64_t>{2, 3});
  // Row-major copy: element k of the file is m(k / 3, k % 3) = k.
  std::vector<float> flat(6);
  REQUIRE(v.copy_float(*t, flat.data(), 6, false).ok());
  for (int k = 0; k < 6; ++k) REQUIRE(flat[static_cast<std::size_t>(k)] == static_cast<float>(k));
  // And the raw bytes of element 1 are 1.0f little-endian (0x3f800000).
  const unsigned char* p = v.bytes(*t) + 4;
  REQUIRE((p[0] == 0x00 && p[1] == 0x00 && p[2] == 0x80 && p[3] == 0x3f));
}

TEST_CASE("safetensors reads the file written by the Python writer", "[io][safetensors]") {
  const Checkpoint c = Checkpoint::load(nmd::test::fixture_path("io/torch_written.safetensors"));
  const nmd::test::Fixture want(nmd::test::fixture_path("io/torch_written.txt"));
  REQUIRE(c.matrix("content_encoder.lstm.weight_ih_l0", 12, 5) ==
          want.getf("content_encoder.lstm.weight_ih_l0"));
  REQUIRE(c.vector("content_encoder.lstm.bias_hh_l0", 12) ==
          want.getf("content_encoder.lstm.bias_hh_l0"));
  REQUIRE(c.matrix("main_decoder.out.weight", 3, 4) == want.getf("main_decoder.out.weight"));
  REQUIRE(c.matrix_f64("stats.std", 1, 6) == want.get("stats.std"));
  REQUIRE(c.int64s("step") == std::vector<std::int64_t>{123456789012LL, -1});
  REQUIRE(c.metadata("format") == "pt");
  REQUIRE(c.metadata("note") == "caf\xc3\xa9 \xe2\x98\x83 \"q\"\ttab");
}

TEST_CASE("safetensors files written by C++ read in Python", "[io][safetensors][python]") {
  const std::string dir = scratch_dir("py");
  SafetensorsWriter out;
  out.add("main_decoder.out.weight", ramp(5, 3, 0.25f, -1.0f));
  nmd::Vector bias(5);
  for (Index i = 0; i < 5; ++i) bias(i) = -0.5f * static_cast<float>(i);
  out.add_vector("main_decoder.out.bias", bias);
  nmd::MatrixD mean(2, 4);
  for (Index i = 0; i < 2; ++i)
    for (Index j = 0; j < 4; ++j) mean(i, j) = static_cast<double>(i * 4 + j) / 3.0;
  out.add_f64("stats.mean", mean);
  out.add_i64("step", {7, -3, 1LL << 40}, {3});
  out.set_metadata("config", "{\"hidden\": 128}");
  out.set_metadata("styles", "normal,\xc3\xa9l\xc3\xa9gant\n\"quoted\"");
  const std::string path = dir + "/model.safetensors";
  out.write(path);
  const std::string script = std::string(NMD_FIXTURE_DIR) + "/../reference/read_safetensors.py";
  const int rc = std::system(("/usr/bin/python3 '" + script + "' '" + path + "'").c_str());
  REQUIRE(rc == 0);
}

TEST_CASE("the reader core works without exceptions and RTTI", "[io][safetensors]") {
  SafetensorsWriter out;
  out.add("w", ramp(3, 2, 2.0f, 1.0f));
  std::vector<float> got;
  REQUIRE(nmd::test::noexcept_read_f32(out.serialise(), "w", got).empty());
  const nmd::Matrix back = Eigen::Map<nmd::Matrix>(got.data(), 3, 2);
  REQUIRE(back == ramp(3, 2, 2.0f, 1.0f));
  REQUIRE_THAT(nmd::test::noexcept_read_f32(out.serialise(), "v", got),
               Contains("missing tensor 'v'"));
  std::vector<unsigned char> cut = out.serialise();
  cut.pop_back();
  REQUIRE_THAT(nmd::test::noexcept_read_f32(cut, "w", got), Contains("truncated"));
}

TEST_CASE("checkpoint errors name the file, the tensor and the shapes", "[io][safetensors]") {
  SafetensorsWriter out;
  out.add("main_decoder.out.weight", nmd::Matrix::Zero(124, 128));
  out.add_i64("step", {1}, {1});
  const Checkpoint c = Checkpoint::from_bytes(out.serialise(), "model.safetensors");
  REQUIRE_THROWS_WITH(c.matrix("main_decoder.out.weight", 84, 128),
                      "checkpoint model.safetensors: tensor 'main_decoder.out.weight' has shape "
                      "[124,128], expected [84,128]");
  REQUIRE_THROWS_WITH(
      c.matrix("main_decoder.gru.weight_hh_l0", 384, 128),
      "checkpoint model.safetensors: missing tensor 'main_decoder.gru.weight_hh_l0'");
  REQUIRE_THROWS_WITH(c.vector("main_decoder.out.weight", 124), Contains("expected [124]"));
  REQUIRE_THROWS_WITH(c.matrix("step", 1, 1), Contains("has shape [1], expected [1,1]"));
  REQUIRE_THROWS_WITH(c.int64s("main_decoder.out.weight"), Contains("dtype F32, expected I64"));
  REQUIRE_THROWS_WITH(c.metadata("config"), Contains("missing metadata key 'config'"));
  REQUIRE_THROWS_AS(Checkpoint::load("/nonexistent/dir/model.safetensors"), nmd::IoError);
  REQUIRE_THROWS_WITH(Checkpoint::load("/nonexistent/dir/model.safetensors"),
                      Contains("checkpoint /nonexistent/dir/model.safetensors: cannot open"));
}

TEST_CASE("safetensors writer refuses duplicate and reserved names", "[io][safetensors]") {
  SafetensorsWriter out;
  out.add("a", nmd::Matrix::Zero(1, 1));
  REQUIRE_THROWS_AS(out.add("a", nmd::Matrix::Zero(1, 1)), nmd::ValueError);
  REQUIRE_THROWS_AS(out.add("__metadata__", nmd::Matrix::Zero(1, 1)), nmd::ValueError);
  REQUIRE_THROWS_AS(out.add_i64("n", {1, 2, 3}, {2}), nmd::ShapeError);
}

TEST_CASE("safetensors reader rejects broken files with a clear message", "[io][safetensors]") {
  const std::string ok = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  REQUIRE(parse_error(raw_file(ok, 8)).empty());

  SECTION("truncated") {
    REQUIRE_THAT(parse_error({1, 2, 3}), Contains("too short"));
    std::vector<unsigned char> f = raw_file(ok, 8);
    f.resize(20);
    REQUIRE_THAT(parse_error(f), Contains("runs past the end"));
    REQUIRE_THAT(parse_error(raw_file(ok, 5)), Contains("truncated file"));
    REQUIRE_THAT(parse_error(raw_file(ok, 12)), Contains("trailing bytes"));
  }
  SECTION("huge header length") {
    std::vector<unsigned char> f = raw_file(ok, 8);
    f[7] = 0xff;
    REQUIRE_THAT(parse_error(f), Contains("exceeds the limit"));
  }
  SECTION("bad JSON") {
    const char* bad[] = {
        R"([])",
        R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]})",
        R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},})",
        R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}} x)",
        R"({"a":{"dtype":"F32","shape":[2.0],"data_offsets":[0,8]}})",
        R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})",
        R"({"a":{"dtype":"F32","shape":[02],"data_offsets":[0,8]}})",
        R"({"a":{"dtype":"F32","shape":[99999999999999999999],"data_offsets":[0,8]}})",
        R"({"a":{"dtype":F32,"shape":[2],"data_offsets":[0,8]}})",
        R"({"a\q":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
        R"({"a\ud800":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
        R"({"a)",
    };
    for (const char* h : bad) {
      CAPTURE(h);
      REQUIRE_THAT(parse_error(raw_file(h, 8)), Contains("header JSON at byte"));
    }
    std::string not_utf8 = ok;
    not_utf8[2] = '\xff';
    REQUIRE_THAT(parse_error(raw_file(not_utf8, 8)), Contains("not valid UTF-8"));
  }
  SECTION("fields") {
    REQUIRE_THAT(
        parse_error(raw_file(R"({"a":{"dtype":"F17","shape":[2],"data_offsets":[0,8]}})", 8)),
        Contains("unknown dtype 'F17'"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"shape":[2],"data_offsets":[0,8]}})", 8)),
                 Contains("missing dtype"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"dtype":"F32","data_offsets":[0,8]}})", 8)),
                 Contains("missing shape"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2]}})", 8)),
                 Contains("missing data_offsets"));
    REQUIRE_THAT(
        parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8,9]}})", 8)),
        Contains("must hold 2 integers"));
    REQUIRE_THAT(parse_error(raw_file(
                     R"({"a":{"dtype":"F32","shape":[2],"shape":[2],"data_offsets":[0,8]}})", 8)),
                 Contains("'shape' appears twice"));
    REQUIRE_THAT(parse_error(raw_file(
                     R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":[]}})", 8)),
                 Contains("unknown field 'x'"));
    REQUIRE_THAT(parse_error(raw_file(R"({"__metadata__":{"k":1}})", 0)),
                 Contains("must be a string"));
    REQUIRE_THAT(parse_error(raw_file(R"({"__metadata__":{"k":"a","k":"b"}})", 0)),
                 Contains("'k' appears twice"));
    REQUIRE_THAT(parse_error(raw_file(R"({"__metadata__":{},"__metadata__":{}})", 0)),
                 Contains("two '__metadata__'"));
  }
  SECTION("lengths and offsets") {
    REQUIRE_THAT(
        parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8)),
        Contains("needs 12 bytes, data_offsets give 8"));
    REQUIRE_THAT(
        parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", 8)),
        Contains("end before they begin"));
    REQUIRE_THAT(
        parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})", 12)),
        Contains("(gap)"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                      R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                      12)),
                 Contains("(overlap)"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                      R"("a":{"dtype":"F32","shape":[2],"data_offsets":[8,16]}})",
                                      16)),
                 Contains("'a' appears twice"));
    REQUIRE_THAT(parse_error(raw_file(R"({"a":{"dtype":"F64","shape":[4294967296,4294967296],)"
                                      R"("data_offsets":[0,8]}})",
                                      8)),
                 Contains("overflows"));
  }
}

TEST_CASE("a failing checkpoint write leaves the previous file intact", "[io][safetensors]") {
  const std::string dir = scratch_dir("atomic");
  const std::string path = dir + "/model.safetensors";
  SafetensorsWriter small;
  small.add("w", ramp(2, 2, 1.0f, 0.0f));
  small.write(path);
  const std::vector<unsigned char> before = read_bytes(path);

  // A file size limit below the new file's size makes write() fail with EFBIG
  // part-way, like a full disk would (SIGXFSZ ignored so the process survives).
  SafetensorsWriter big;
  big.add("w", nmd::Matrix::Ones(512, 512));  // 1 MiB
  struct rlimit old_limit;
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &old_limit) == 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit lim = old_limit;
  lim.rlim_cur = 64 * 1024;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &lim) == 0);
  std::string message;
  try {
    big.write(path);
  } catch (const nmd::IoError& e) {
    message = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  REQUIRE_THAT(message, Contains("cannot write " + path));
  REQUIRE(read_bytes(path) == before);
  REQUIRE(Checkpoint::load(path).matrix("w", 2, 2) == ramp(2, 2, 1.0f, 0.0f));
  // No temporary left behind: the directory holds the checkpoint alone.
  REQUIRE(std::system(("test \"$(ls -A '" + dir + "')\" = model.safetensors").c_str()) == 0);

  big.write(path);  // and without the limit the new file replaces the old one
  REQUIRE(Checkpoint::load(path).matrix("w", 512, 512) == nmd::Matrix::Ones(512, 512));
}
