// The grounded channels (io/features.hpp, grounded_channels; docs/grounding.md):
// on a real walk, integrating its own root channels gives back its path and
// heading (what `nmd transfer --root model` does with the decoded ones), the
// contact channels are the planted-foot labels; a data set built with them
// keeps the quaternion rows of one built without, leaves the contacts 0/1,
// and a checkpoint keeps the layout.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>

#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/model_data.hpp"

using nmd::Index;
using namespace nmd::io;

namespace {

// The layout of one motion with the heading-free root and every grounded channel.
FeatureLayout grounded_layout(const Motion& m) {
  FeatureLayout l = make_feature_layout({&m});
  for (std::size_t k = 0; k < l.rotating.size(); ++k)
    if (l.rotating[k] == l.root) l.heading_joint = static_cast<int>(k);
  REQUIRE(l.heading_joint >= 0);
  l.side_axis = root_side_axis(l);
  l.root_channels = true;
  l.contact_joints = contact_joints(l.skeleton);
  return l;
}

double wrapped(double a) {
  return std::remainder(a, 2 * M_PI);
}

}  // namespace

TEST_CASE("a real walk's root channels integrate back to its own path and heading",
          "[io][grounded][real]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  const FeatureLayout l = grounded_layout(m);
  REQUIRE(l.contact_joints.size() == 4);  // Foot_L, Toes_L, Foot_R, Toes_R
  CHECK(l.skeleton.joint(l.contact_joints[0]).name == "Foot_L");
  CHECK(l.skeleton.joint(l.contact_joints[1]).name == "Toes_L");
  CHECK(l.dim() == l.rotation_dim() + 8);
  const Index F = m.num_frames();
  const nmd::MatrixD g = grounded_channels(m, l);
  REQUIRE(g.rows() == 8);
  REQUIRE(g.cols() == F);
  REQUIRE(g.allFinite());

  const Pose pose = forward_kinematics(m);
  auto facing = [&](Index f) {
    const Eigen::Quaterniond& q = pose.rotation(f, l.root);
    const double a[4] = {q.w(), q.x(), q.y(), q.z()};
    return convention::facing_yaw(a, l.side_axis.data());
  };
  const Eigen::Vector3d p0 = pose.position(0, l.root);
  std::vector<double> yaw(static_cast<std::size_t>(F));
  nmd::MatrixD path(3, F);
  convention::integrate_root(g.data(), static_cast<long>(g.rows()), static_cast<long>(F),
                             m.frame_time, facing(0), p0.x(), p0.z(), yaw.data(), path.data());
  double path_error = 0, yaw_error = 0, travelled = 0;
  for (Index f = 0; f < F; ++f) {
    path_error = std::max(path_error, (path.col(f) - pose.position(f, l.root)).norm());
    yaw_error =
        std::max(yaw_error, std::abs(wrapped(yaw[static_cast<std::size_t>(f)] - facing(f))));
    if (f > 0) travelled += (pose.position(f, l.root) - pose.position(f - 1, l.root)).norm();
  }
  INFO("path error " << path_error << " cm over " << travelled << " cm travelled, yaw error "
                     << yaw_error << " rad, " << F << " frames");
  CHECK(travelled > 100);    // a walk, not a pose standing still
  CHECK(path_error < 1e-6);  // centimetres: only the rounding of the sums
  CHECK(yaw_error < 1e-9);   // radians
  // A walk moves forward in its own facing frame, which puts the hip line on
  // +Z (its left): along -X (its front, Y up) at about a metre a second,
  // hardly sideways.
  const double forward = -g.row(1).mean(), sideways = g.row(2).mean();
  INFO("mean speed forward " << forward << " cm/s, sideways " << sideways << " cm/s");
  CHECK(forward > 50);
  CHECK(std::abs(sideways) < 0.1 * forward);

  // The contact rows are the planted-foot labels of core/foot_contacts.hpp.
  for (std::size_t c = 0; c < l.contact_joints.size(); ++c) {
    std::vector<double> p(static_cast<std::size_t>(3 * F));
    for (Index f = 0; f < F; ++f)
      for (int k = 0; k < 3; ++k)
        p[static_cast<std::size_t>(3 * f + k)] = pose.position(f, l.contact_joints[c])[k];
    std::vector<unsigned char> planted(static_cast<std::size_t>(F));
    nmd::contacts::label(p.data(), F, 1, m.frame_time, {}, planted.data());
    Index n = 0;
    for (Index f = 0; f < F; ++f) {
      CHECK(g(4 + static_cast<Index>(c), f) == planted[static_cast<std::size_t>(f)]);
      n += planted[static_cast<std::size_t>(f)];
    }
    // Each foot joint of a walk is planted for part of the take, not all of it.
    CHECK(n > F / 5);
    CHECK(n < 4 * F / 5);
  }
}

TEST_CASE("root channels need the heading-free root", "[io][grounded]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  FeatureLayout l = grounded_layout(m);
  l.heading_joint = -1;
  REQUIRE_THROWS_AS(grounded_channels(m, l), nmd::ValueError);
  l.root_channels = false;  // contacts alone need no facing frame
  CHECK(grounded_channels(m, l).rows() == 4);
}

TEST_CASE("a data set with the grounded channels: the quaternions as without, contacts 0/1",
          "[io][grounded][real]") {
  const std::string dir = nmd::test::bandai_dir(1);
  DatasetOptions o;
  o.canonical = true;
  o.cache_dir = nmd::test::scratch_dir("grounded_cache");
  const Dataset plain = Dataset::build(dir, data_set_by_key("bandai1"), o);
  o.grounded = true;
  const Dataset ds = Dataset::build(dir, data_set_by_key("bandai1"), o);
  CHECK_FALSE(ds.loaded_from_cache());
  const Dataset again = Dataset::build(dir, data_set_by_key("bandai1"), o);
  CHECK(again.loaded_from_cache());
  CHECK(again.frames() == ds.frames());
  CHECK(again.layout().contact_joints == ds.layout().contact_joints);

  const FeatureLayout& l = ds.layout();
  const Index Q = l.rotation_dim();
  REQUIRE(ds.dim() == plain.dim() + 8);
  REQUIRE(Q == plain.dim());
  CHECK(l.root_channels);
  CHECK(l.contact_row() == Q + 4);
  CHECK(l.sign_reference == plain.layout().sign_reference);
  CHECK(ds.frames().topRows(Q) == plain.frames());
  // The same statistics (summed over other rows of the frames: to rounding).
  CHECK((ds.mean().head(Q) - plain.mean()).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((ds.stddev().head(Q) - plain.stddev()).cwiseAbs().maxCoeff() < 1e-6);
  // Not z-scored: mean 0, std 1, so a normalised batch holds them as 0/1.
  for (Index r = l.contact_row(); r < ds.dim(); ++r) {
    CHECK(ds.mean()[r] == 0);
    CHECK(ds.stddev()[r] == 1);
  }
  const nmd::Matrix batch = ds.batch({0, 1, 2, 3});
  for (Index r = l.contact_row(); r < ds.dim(); ++r)
    for (Index k = 0; k < batch.cols(); ++k) CHECK((batch(r, k) == 0 || batch(r, k) == 1));
  // The root channels are z-scored as every channel: their std is the data's.
  CHECK(ds.stddev()[Q + 1] > 10);  // forward speed, cm/s
  CHECK(ds.stddev()[Q + 3] > 1);   // height, cm

  // The checkpoint keeps the layout; one without the fields has D = 4 J.
  ModelData data;
  data.layout = l;
  data.mean = ds.mean();
  data.stddev = ds.stddev();
  data.styles = ds.styles();
  data.contents = ds.contents();
  SafetensorsWriter w;
  write_model_data(w, data, ds.dim());
  const Checkpoint c = Checkpoint::from_bytes(w.serialise(), "grounded.safetensors");
  CHECK(c.metadata(nmd::schema::kRootChannels) == "4");
  CHECK(read_feature_options(c).grounded);
  const ModelData back = read_model_data(c, ds.dim());
  CHECK(back.layout.root_channels);
  CHECK(back.layout.contact_joints == l.contact_joints);
  CHECK(back.layout.dim() == ds.dim());
  REQUIRE(back.layout.sign_reference.size() == static_cast<std::size_t>(Q));  // F32 in the file
  for (Index i = 0; i < Q; ++i)
    CHECK(back.layout.sign_reference[static_cast<std::size_t>(i)] ==
          Approx(l.sign_reference[static_cast<std::size_t>(i)]).margin(1e-7));
  REQUIRE_THROWS_AS(read_model_data(c, Q), nmd::IoError);

  ModelData old;
  old.layout = plain.layout();
  old.mean = plain.mean();
  old.stddev = plain.stddev();
  SafetensorsWriter w2;
  write_model_data(w2, old, plain.dim());
  const Checkpoint c2 = Checkpoint::from_bytes(w2.serialise(), "plain.safetensors");
  CHECK_FALSE(c2.has_metadata(nmd::schema::kRootChannels));
  CHECK_FALSE(read_feature_options(c2).grounded);
  const ModelData back2 = read_model_data(c2, plain.dim());
  CHECK_FALSE(back2.layout.root_channels);
  CHECK(back2.layout.contact_joints.empty());
  CHECK(back2.layout.dim() == Q);
}
