// The guarded file path of core: read_file_bytes takes regular files only and
// within a size limit; write_file_atomic replaces regular files only, never
// writes through a planted symlink, and leaves the old file when it fails.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "nmd/core/read_file.hpp"
#include "nmd/core/write_file.hpp"

namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "nmd_file_test";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::error_code ec;
  fs::remove_all(p, ec);
  return p;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("read_file_bytes reads a regular file whole", "[core][file]") {
  const fs::path p = scratch("plain.bin");
  std::ofstream(p, std::ios::binary) << std::string("abc\0def", 7);
  std::vector<unsigned char> bytes;
  const nmd::Status s = nmd::read_file_bytes(p.string(), bytes, 100);
  REQUIRE(s.ok());
  REQUIRE(bytes.size() == 7);
  CHECK(bytes[4] == 'd');
}

TEST_CASE("read_file_bytes refuses what is not a regular file, or too large", "[core][file]") {
  std::vector<unsigned char> bytes;
  nmd::Status s = nmd::read_file_bytes(fs::temp_directory_path().string(), bytes, 100);
  CHECK(s.code == nmd::Code::kIoError);
  CHECK_THAT(s.message, Catch::Contains("directory"));

  // A FIFO would block a plain open forever; it is opened non-blocking and refused.
  const fs::path fifo = scratch("pipe");
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  s = nmd::read_file_bytes(fifo.string(), bytes, 100);
  CHECK(s.code == nmd::Code::kIoError);
  CHECK_THAT(s.message, Catch::Contains("not a regular file"));

  // A device that never ends.
  s = nmd::read_file_bytes("/dev/zero", bytes, 100);
  CHECK(s.code == nmd::Code::kIoError);
  CHECK_THAT(s.message, Catch::Contains("not a regular file"));

  const fs::path big = scratch("big.bin");
  std::ofstream(big, std::ios::binary) << std::string(101, 'x');
  s = nmd::read_file_bytes(big.string(), bytes, 100);
  CHECK(s.code == nmd::Code::kIoError);
  CHECK_THAT(s.message, Catch::Contains("101 bytes, over the limit of 100"));
  CHECK(bytes.empty());

  s = nmd::read_file_bytes(scratch("missing.bin").string(), bytes, 100);
  CHECK(s.code == nmd::Code::kIoError);
  CHECK_THAT(s.message, Catch::Contains("No such file"));
}

TEST_CASE("write_file_atomic replaces a regular file and leaves no temporary", "[core][file]") {
  const fs::path p = scratch("out.txt");
  nmd::write_file_atomic(p.string(), std::string("first"));
  nmd::write_file_atomic(p.string(), std::string("second"));
  CHECK(slurp(p) == "second");
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    CHECK(e.path().filename().string().find("out.txt.tmp") == std::string::npos);
}

TEST_CASE("write_file_atomic refuses to replace what is not a regular file", "[core][file]") {
  const fs::path fifo = scratch("out-pipe");
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  CHECK_THROWS_WITH(nmd::write_file_atomic(fifo.string(), std::string("x")),
                    Catch::Contains("not a regular file"));
  CHECK(fs::is_fifo(fifo));  // still the FIFO, not replaced by a file

  const fs::path dir = scratch("out-dir");
  fs::create_directories(dir);
  CHECK_THROWS_WITH(nmd::write_file_atomic(dir.string(), std::string("x")),
                    Catch::Contains("not a regular file"));
  CHECK(fs::is_directory(dir));

  // A symlink at the output is a name someone else controls: refused too.
  const fs::path target = scratch("victim.txt");
  std::ofstream(target) << "keep";
  const fs::path link = scratch("out-link");
  fs::create_symlink(target, link);
  CHECK_THROWS(nmd::write_file_atomic(link.string(), std::string("x")));
  CHECK(slurp(target) == "keep");
}

TEST_CASE("write_file_atomic does not follow a symlink planted at its temporary", "[core][file]") {
  const fs::path p = scratch("planted.txt");
  const fs::path victim = scratch("planted-victim.txt");
  std::ofstream(victim) << "keep";
  const fs::path tmp = p.string() + ".tmp." + std::to_string(::getpid());
  fs::create_symlink(victim, tmp);
  nmd::write_file_atomic(p.string(), std::string("new"));
  CHECK(slurp(p) == "new");
  CHECK(slurp(victim) == "keep");
  CHECK(fs::is_regular_file(fs::symlink_status(p)));
}

TEST_CASE("write_file_atomic into a missing folder fails and names the path", "[core][file]") {
  const fs::path p = scratch("no-such-folder") / "x.txt";
  CHECK_THROWS_WITH(nmd::write_file_atomic(p.string(), std::string("x")),
                    Catch::Contains(p.string()));
}

TEST_CASE("check_can_write refuses before the work what write_file_atomic would refuse after it",
          "[core][file]") {
  const fs::path ok = scratch("can-write.txt");
  nmd::check_can_write(ok.string());
  CHECK_FALSE(fs::exists(ok));  // the probe leaves nothing behind
  CHECK_FALSE(fs::exists(ok.string() + ".tmp." + std::to_string(::getpid())));

  const fs::path missing = scratch("can-write-missing") / "x.txt";
  CHECK_THROWS_WITH(nmd::check_can_write(missing.string()), Catch::Contains("folder"));

  const fs::path dir = scratch("can-write-dir");
  fs::create_directories(dir);
  CHECK_THROWS_WITH(nmd::check_can_write(dir.string()), Catch::Contains("not a regular file"));
  CHECK_THROWS_WITH(nmd::check_can_write(dir.string() + "/"), Catch::Contains("not a file name"));

  const fs::path file = scratch("can-write-file");
  std::ofstream(file) << "x";
  CHECK_THROWS_WITH(nmd::check_can_write((file / "y.txt").string()),
                    Catch::Contains("is not a folder"));

  // Something in the way of the temporary (a folder, which even root cannot
  // open as a file) is found by the probe.
  const fs::path blocked = scratch("can-write-blocked.txt");
  const fs::path in_way = blocked.string() + ".tmp." + std::to_string(::getpid());
  fs::create_directories(in_way);
  CHECK_THROWS_WITH(nmd::check_can_write(blocked.string()), Catch::Contains("cannot create"));
  fs::remove(in_way);
}
