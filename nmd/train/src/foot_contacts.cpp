// The foot-speed term's skeleton and contact labels (foot_contacts.hpp).
#include "nmd/train/foot_contacts.hpp"

#include <memory>

#include "nmd/core/error.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/train/run.hpp"

namespace nmd {
namespace {

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond u = q.normalized();
  return {u.w(), u.x(), u.y(), u.z()};
}

}  // namespace

FootSkeleton foot_skeleton(const io::RigData& rig, const Vector& mean, const Vector& stddev,
                           double fps) {
  if (rig.legs.size() != 2)
    throw ValueError(cat("foot_skeleton: the rig has ", rig.legs.size(), " legs, expected 2"));
  if (!(fps > 0)) throw ValueError(cat("foot_skeleton: frame rate ", fps));
  FootSkeleton s;
  std::vector<int> at(rig.parents.size(), -1);  // rig joint -> index in s.joints
  // Adds rig joint k after its ancestors; returns its index in s.joints.
  auto add = [&](auto&& self, int k) -> int {
    if (at[static_cast<std::size_t>(k)] >= 0) return at[static_cast<std::size_t>(k)];
    const int parent = rig.parents[static_cast<std::size_t>(k)];
    FootSkeleton::Joint j;
    j.parent = parent < 0 ? -1 : self(self, parent);
    j.feature = k;
    // The root's static ancestors rotate it (rig.hpp); its translation drops
    // out of root-centred positions.
    j.pre = wxyz(parent < 0 ? rig.above_rotation : rig.pre[static_cast<std::size_t>(k)]);
    j.offset = parent < 0 ? Eigen::Vector3d::Zero() : rig.offsets[static_cast<std::size_t>(k)];
    s.joints.push_back(j);
    return at[static_cast<std::size_t>(k)] = static_cast<int>(s.joints.size()) - 1;
  };
  for (const auto& leg : rig.legs)
    for (int i : {2, 3}) s.outputs.push_back(add(add, leg[static_cast<std::size_t>(i)]));
  s.mean = mean.cast<double>();
  s.stddev = stddev.cast<double>();
  s.velocity_scale = fps / (100.0 * rig.unit_scale);
  s.validate(mean.size());
  return s;
}

std::vector<MatrixT<float>> take_foot_contacts(const io::Dataset& dataset) {
  const double fps = dataset.options().fps;
  const std::vector<io::DatasetTake>& takes = dataset.takes();
  std::vector<MatrixT<float>> by_source(dataset.sources().size());
  for (const io::DatasetTake& t : takes) {
    if (t.mirrored) continue;
    const std::string& file = dataset.sources()[static_cast<std::size_t>(t.source)].file;
    io::Motion m = io::read_bvh(file);
    if (std::abs(m.fps() - fps) > 1e-6 * fps) m = io::resample(m, fps);
    if (m.num_frames() != t.frames)
      throw ValueError(cat("foot contacts: ", file, " has ", m.num_frames(), " frames at ", fps,
                           " fps, the data set's take ", t.frames));
    const io::JointMap map = io::joint_map_for(m.skeleton, dataset.layout().joint_map);
    const io::Pose pose = io::forward_kinematics(m);
    contacts::Thresholds th;
    th.height *= map.unit_scale;
    th.speed *= map.unit_scale;
    MatrixT<float> labels(4, t.frames);
    std::vector<double> p(static_cast<std::size_t>(3 * t.frames));
    std::vector<unsigned char> c(static_cast<std::size_t>(t.frames));
    for (int leg = 0; leg < 2; ++leg)
      for (int i = 0; i < 2; ++i) {
        const io::LegJoints& l = map.legs[static_cast<std::size_t>(leg)];
        const int j = i == 0 ? l.foot : l.toe;
        for (Index f = 0; f < t.frames; ++f)
          for (int a = 0; a < 3; ++a)
            p[static_cast<std::size_t>(3 * f + a)] = pose.position(f, j)[a];
        contacts::label(p.data(), t.frames, map.up, 1.0 / fps, th, c.data());
        for (Index f = 0; f < t.frames; ++f)
          labels(2 * leg + i, f) = static_cast<float>(c[static_cast<std::size_t>(f)]);
      }
    by_source[static_cast<std::size_t>(t.source)] = std::move(labels);
  }
  std::vector<MatrixT<float>> out;
  out.reserve(takes.size());
  for (const io::DatasetTake& t : takes) {
    const MatrixT<float>& src = by_source[static_cast<std::size_t>(t.source)];
    if (!t.mirrored) {
      out.push_back(src);
      continue;
    }
    MatrixT<float> swapped(4, src.cols());  // the mirror's left leg is the source's right
    swapped.topRows(2) = src.bottomRows(2);
    swapped.bottomRows(2) = src.topRows(2);
    out.push_back(std::move(swapped));
  }
  return out;
}

void add_foot_contacts(TrainingData& data, const io::Dataset& dataset) {
  data.foot = foot_skeleton(io::derive_rig(dataset.layout()), dataset.mean(), dataset.stddev(),
                            dataset.options().fps);
  auto labels = std::make_shared<const std::vector<MatrixT<float>>>(take_foot_contacts(dataset));
  const std::vector<Index> train = dataset.window_ids(io::Split::Train);
  const io::Dataset* ds = &dataset;
  const Index frames = dataset.window_length();
  data.train_contacts = [ds, labels, train, frames](const std::vector<int>& windows) {
    const Index b = static_cast<Index>(windows.size());
    Matrix out(4, frames * b);
    for (Index k = 0; k < b; ++k) {
      const io::DatasetWindow& w = ds->windows()[static_cast<std::size_t>(
          train[static_cast<std::size_t>(windows[static_cast<std::size_t>(k)])])];
      const MatrixT<float>& take = (*labels)[static_cast<std::size_t>(w.take)];
      for (Index t = 0; t < frames; ++t) out.col(t * b + k) = take.col(w.start + t).cast<Scalar>();
    }
    return out;
  };
}

}  // namespace nmd
