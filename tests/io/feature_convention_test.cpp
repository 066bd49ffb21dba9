// The canonical feature conventions (io/feature_convention.hpp): the
// heading-free root on constructed rotations, the sign references, and both on
// real data (Bandai-Namco set 1, and set 2 where extracted): no sign flip
// between consecutive frames of any take, every take's first frame on its
// reference's side, the root facing +Z, every other joint the legacy
// rotation up to sign.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "io/scratch.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/rotation.hpp"

namespace fs = std::filesystem;
using nmd::Index;
using namespace nmd::io;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string data_dir() {
  const char* env = std::getenv("NMD_TEST_DATA");
  return env && *env ? env : NMD_DEFAULT_DATA_DIR;
}

std::string bandai1_dir() {
  static const std::string dir = [] {
    const std::string d = nmd::test::scratch_dir("convention_bandai1");
    const std::string cmd = "tar -xJf '" + data_dir() + "/bandai-namco-1.tar.xz' -C '" + d + "'";
    REQUIRE(std::system(cmd.c_str()) == 0);
    return d + "/bandai-namco-1/data";
  }();
  return dir;
}

void to_array(const Eigen::Quaterniond& q, double* a) {
  a[0] = q.w(), a[1] = q.x(), a[2] = q.y(), a[3] = q.z();
}

// Checks a canonical data set against the legacy one built from the same files.
void check_conventions(const Dataset& legacy, const Dataset& canonical) {
  const FeatureLayout& l = canonical.layout();
  REQUIRE(l.heading_joint >= 0);
  REQUIRE(l.rotating[static_cast<std::size_t>(l.heading_joint)] == l.root);
  REQUIRE(static_cast<Index>(l.sign_reference.size()) == canonical.dim());
  REQUIRE_FALSE(legacy.layout().canonical());
  const float side[3] = {float(l.side_axis[0]), float(l.side_axis[1]), float(l.side_axis[2])};
  const Index D = canonical.dim();
  Index checked = 0;
  for (const DatasetTake& t : canonical.takes()) {
    const auto c = canonical.frames().middleCols(t.first_frame, t.frames);
    const auto g = legacy.frames().middleCols(t.first_frame, t.frames);
    for (Index j = 0; j < D; j += 4) {
      float ref[4];
      for (int i = 0; i < 4; ++i) ref[i] = float(l.sign_reference[static_cast<std::size_t>(j + i)]);
      INFO("take " << t.name << " joint " << j / 4);
      REQUIRE(convention::reference_sign(c.col(0).data() + j, ref) > 0);
      for (Index f = 1; f < t.frames; ++f)
        REQUIRE(c.col(f).segment<4>(j).dot(c.col(f - 1).segment<4>(j)) >= 0);
      if (j / 4 == l.heading_joint) continue;
      for (Index f = 0; f < t.frames; ++f)
        REQUIRE(std::abs(c.col(f).segment<4>(j).dot(g.col(f).segment<4>(j))) > 1 - 1e-5f);
    }
    for (Index f = 0; f < t.frames; ++f) {
      float h[3];
      convention::rotate(c.col(f).data() + 4 * l.heading_joint, side, h);
      // The hip line, where it is not vertical, lies in the Y-Z plane on +Z.
      if (std::hypot(h[0], h[2]) > 0.1f) {
        REQUIRE(std::abs(h[0]) < 1e-4f);
        REQUIRE(h[2] > 0);
      }
    }
    ++checked;
  }
  REQUIRE(checked == static_cast<Index>(canonical.takes().size()));
}

}  // namespace

TEST_CASE("heading removal: the hip line faces +Z, restore is its inverse", "[io][convention]") {
  const double side[3] = {0.0, -1.0, 0.0};  // Bandai-Namco's root-local hip line
  for (const double yaw : {-170.0, -60.0, 0.0, 45.0, 179.0}) {
    // A root bent forward 15 degrees and leaning 5, then turned by `yaw`.
    const Eigen::Quaterniond body =
        axis_rotation(2, 90.0) * axis_rotation(0, -15.0) * axis_rotation(1, 5.0);
    double q[4], original[4];
    to_array(axis_rotation(1, yaw) * body, q);
    std::copy(q, q + 4, original);
    double psi_body[4];
    to_array(body, psi_body);
    const double base = convention::facing_yaw(psi_body, side);
    const double psi = convention::remove_heading(q, side);
    INFO("yaw " << yaw);
    // The facing moves with the turn (modulo 360 degrees).
    const double d = std::remainder(psi - base - yaw * kPi / 180.0, 2 * kPi);
    CHECK(std::abs(d) < 1e-9);
    double h[3];
    convention::rotate(q, side, h);
    CHECK(std::abs(h[0]) < 1e-12);
    CHECK(h[2] > 0);
    // The same heading-free rotation whatever the yaw: the body without its facing.
    double q0[4];
    to_array(body, q0);
    convention::remove_heading(q0, side);
    CHECK(std::abs(q[0] * q0[0] + q[1] * q0[1] + q[2] * q0[2] + q[3] * q0[3]) > 1 - 1e-12);
    convention::restore_heading(q, psi);
    for (int i = 0; i < 4; ++i) CHECK(q[i] == Approx(original[i]).margin(1e-12));
  }
}

TEST_CASE("sign references are the principal rotation, blind to each frame's sign",
          "[io][convention]") {
  // Rotations scattered about one joint pose, with random signs.
  const Eigen::Quaterniond centre = axis_rotation(2, 100.0) * axis_rotation(0, 20.0);
  nmd::MatrixT<float> frames(4, 50);
  for (Index f = 0; f < 50; ++f) {
    const Eigen::Quaterniond q =
        centre * axis_rotation(static_cast<int>(f % 3), 10.0 * std::sin(0.7 * double(f)));
    const float sign = (f * 7919) % 3 == 0 ? -1.0f : 1.0f;
    frames.col(f) << sign * float(q.w()), sign * float(q.x()), sign * float(q.y()),
        sign * float(q.z());
  }
  const std::vector<double> r = sign_references(frames);
  REQUIRE(r.size() == 4);
  CHECK(r[0] >= 0);
  const double d = r[0] * centre.w() + r[1] * centre.x() + r[2] * centre.y() + r[3] * centre.z();
  CHECK(std::abs(d) > 0.99);
  nmd::MatrixT<float> flipped = -frames;
  const std::vector<double> r2 = sign_references(flipped);
  for (int i = 0; i < 4; ++i)
    CHECK(r2[static_cast<std::size_t>(i)] == Approx(r[static_cast<std::size_t>(i)]).margin(1e-9));
}

TEST_CASE("canonical features of Bandai-Namco set 1: one sign per joint, heading-free root",
          "[io][convention][real]") {
  DatasetOptions o;
  o.use_cache = false;
  const Dataset legacy = Dataset::build(bandai1_dir(), data_set_by_key("bandai1"), o);
  o.canonical = true;
  const Dataset canonical = Dataset::build(bandai1_dir(), data_set_by_key("bandai1"), o);
  check_conventions(legacy, canonical);
  // The root no longer holds the heading: its channels spread far less.
  const Index r = 4 * canonical.layout().heading_joint;
  CHECK(canonical.stddev().segment<4>(r).maxCoeff() <
        0.5f * legacy.stddev().segment<4>(r).maxCoeff());
}

TEST_CASE("canonical features of Bandai-Namco set 2", "[io][convention][real][slow]") {
  const std::string dir = repo_data_dir() + "/bandai-namco-2/data";
  if (!fs::exists(dir)) {
    WARN("bandai-namco-2 not extracted in " << dir << " (run tools/extract-data.sh); skipped");
    return;
  }
  DatasetOptions o;  // the repository's cache: the legacy frames, canonicalised after loading
  const Dataset legacy = Dataset::build(dir, data_set_by_key("bandai2"), o);
  o.canonical = true;
  const Dataset canonical = Dataset::build(dir, data_set_by_key("bandai2"), o);
  check_conventions(legacy, canonical);
  // UpperLeg_L sits near w = 0: with first-frame w >= 0 its takes began in
  // either hemisphere and its z channel spread over +-0.8; one reference
  // gives it the spread of the motion itself.
  const auto& names = canonical.layout().rotating;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (canonical.skeleton().joint(names[k]).name != "UpperLeg_L") continue;
    CHECK(legacy.stddev().segment<4>(4 * Index(k)).maxCoeff() > 0.5f);
    CHECK(canonical.stddev().segment<4>(4 * Index(k)).maxCoeff() < 0.2f);
  }
}
