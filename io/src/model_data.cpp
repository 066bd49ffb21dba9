// The motion half of a checkpoint (model_data.hpp): statistics and layout as
// tensors, the skeleton (a one-frame BVH text), rotating joint names and label
// vocabularies as metadata.
#include "nmd/io/model_data.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/rig.hpp"

namespace nmd::io {
namespace {

std::vector<std::int64_t> to_i64(const std::vector<int>& v) {
  return {v.begin(), v.end()};
}

// Narrows checkpoint indices to int, refusing what does not fit.
std::vector<int> to_int(const std::vector<std::int64_t>& v, const std::string& name,
                        const std::string& path) {
  std::vector<int> out;
  out.reserve(v.size());
  for (std::int64_t x : v) {
    if (x < -1 || x > (std::int64_t(1) << 30))
      throw IoError(cat("checkpoint ", path, ": ", name, ": index ", x, " out of range"));
    out.push_back(static_cast<int>(x));
  }
  return out;
}

// The skeleton travels as a BVH text of one frame holding the constant channels.
std::string skeleton_bvh(const FeatureLayout& layout) {
  Motion m;
  m.skeleton = layout.skeleton;
  m.frame_time = 1.0 / 30.0;
  m.values = FrameMatrix::Zero(1, layout.skeleton.num_channels());
  for (std::size_t i = 0; i < layout.constant_columns.size(); ++i)
    m.values(0, layout.constant_columns[i]) = layout.constant_values[i];
  return format_bvh(m);
}

// The rig at rest of the rotating joints (io::derive_rig(layout), the one
// derivation), for embedders who lock feet without a BVH skeleton at hand.
// A skeleton without recognised legs has no foot lock, so no rig: the
// checkpoint is written as before.
void write_rig(SafetensorsWriter& w, const FeatureLayout& layout) {
  namespace s = nmd::schema;
  RigData rig;
  try {
    rig = derive_rig(layout);
  } catch (const ValueError&) {
    return;
  }
  const std::size_t J = rig.parents.size();
  MatrixD offsets(static_cast<Index>(J), 3), pre(static_cast<Index>(J), 4);
  for (std::size_t k = 0; k < J; ++k) {
    const Index r = static_cast<Index>(k);
    offsets.row(r) = rig.offsets[k].transpose();
    const Eigen::Quaterniond& q = rig.pre[k];
    pre.row(r) << q.w(), q.x(), q.y(), q.z();
  }
  VectorT<double> root(7);
  const Eigen::Quaterniond& q = rig.above_rotation;
  root << rig.above_translation.x(), rig.above_translation.y(), rig.above_translation.z(), q.w(),
      q.x(), q.y(), q.z();
  std::vector<std::int64_t> legs;
  for (const auto& l : rig.legs) legs.insert(legs.end(), l.begin(), l.end());
  w.add_i64(s::kRigParents, to_i64(rig.parents), {J});
  w.add(s::kRigOffsets, offsets);
  w.add(s::kRigPre, pre);
  w.add_vector(s::kRigRootTransform, root);
  w.add_i64(s::kRigLegs, legs, {rig.legs.size(), 4});
  w.set_metadata(s::kRigUp, std::to_string(rig.up));
  std::ostringstream scale;
  scale.precision(17);
  scale << rig.unit_scale;
  w.set_metadata(s::kRigUnitScale, scale.str());
}

// The joint map by names (the layout's rows, or the ones found by name), so
// that a model trained with --joints finds its roles again on load. A
// skeleton whose roles cannot be found has none (and no rig).
void write_joint_map(SafetensorsWriter& w, const FeatureLayout& layout) {
  JointMap map;
  try {
    map = joint_map_for(layout.skeleton, layout.joint_map);
  } catch (const ValueError&) {
    return;
  }
  w.set_metadata(nmd::schema::kJointMap,
                 format_joint_map_rows(joint_map_rows(map, layout.skeleton)));
}

}  // namespace

void write_model_data(SafetensorsWriter& w, const ModelData& data, Index features) {
  namespace s = nmd::schema;
  if (data.mean.size() != features || data.stddev.size() != features)
    throw ShapeError(cat("save_checkpoint: statistics of ", data.mean.size(), " and ",
                         data.stddev.size(), " channels for a model of ", features, " features"));
  if (data.layout.dim() != features)
    throw ShapeError(cat("save_checkpoint: feature layout of ", data.layout.dim(),
                         " features for a model of ", features));
  const FeatureLayout& l = data.layout;
  w.add_vector(s::kMean, data.mean);
  w.add_vector(s::kStd, data.stddev);
  w.add_i64(s::kRotating, to_i64(l.rotating), {l.rotating.size()});
  w.add_i64(s::kConstantColumns, to_i64(l.constant_columns), {l.constant_columns.size()});
  w.add_i64(s::kStaticJoints, to_i64(l.static_joints), {l.static_joints.size()});
  MatrixD values(static_cast<Index>(l.constant_values.size()), 1);
  for (Index i = 0; i < values.rows(); ++i)
    values(i, 0) = l.constant_values[static_cast<std::size_t>(i)];
  w.add_f64(s::kConstantValues, values);
  std::vector<std::string> names;
  for (int j : l.rotating) names.push_back(l.skeleton.joint(j).name);
  w.set_metadata(s::kSkeletonBvh, skeleton_bvh(l));
  w.set_metadata(s::kRotatingNames, join_metadata_list(names, "checkpoint"));
  w.set_metadata(s::kRoot, std::to_string(l.root));
  w.set_metadata(s::kStyles, join_metadata_list(data.styles, "checkpoint"));
  w.set_metadata(s::kContents, join_metadata_list(data.contents, "checkpoint"));
  w.set_metadata(s::kDataSet, data.data_set);
  if (data.std_floor > 0) {
    std::ostringstream floor;
    floor.precision(17);
    floor << data.std_floor;
    w.set_metadata(s::kStdFloor, floor.str());
  }
  const Index Q = l.rotation_dim();
  if (!l.sign_reference.empty()) {
    if (static_cast<Index>(l.sign_reference.size()) != Q)
      throw ShapeError(cat("save_checkpoint: ", l.sign_reference.size(),
                           " sign reference entries for ", Q, " quaternion features"));
    w.add_vector(s::kSignReference, Eigen::Map<const VectorT<double>>(l.sign_reference.data(), Q));
  }
  if (l.root_channels)
    w.set_metadata(s::kRootChannels, std::to_string(FeatureLayout::kRootChannels));
  if (!l.contact_joints.empty())
    w.add_i64(s::kContactJoints, to_i64(l.contact_joints), {l.contact_joints.size()});
  if (l.heading_joint >= 0) {
    w.add_vector(s::kSideAxis, VectorT<double>(l.side_axis));
    w.set_metadata(s::kHeadingJoint, std::to_string(l.heading_joint));
  }
  write_joint_map(w, l);
  write_rig(w, l);
}

FeatureOptions read_feature_options(const Checkpoint& c) {
  namespace s = nmd::schema;
  FeatureOptions o;
  o.canonical = c.has(s::kSignReference);
  o.grounded = c.has_metadata(s::kRootChannels) || c.has(s::kContactJoints);
  if (c.has_metadata(s::kStdFloor)) {
    const std::string& text = c.metadata(s::kStdFloor);
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !(v > 0) || !std::isfinite(v))
      throw IoError(cat("checkpoint ", c.path(), ": data.std_floor is '", text,
                        "', expected a positive number"));
    o.std_floor = v;
  }
  return o;
}

ModelData read_model_data(const Checkpoint& c, Index features) {
  namespace s = nmd::schema;
  const std::string& path = c.path();
  auto fail = [&](const std::string& what) -> IoError {
    return IoError(cat("checkpoint ", path, ": ", what));
  };
  ModelData data;
  data.mean = c.vector(s::kMean, features);
  data.stddev = c.vector(s::kStd, features);
  if (!data.mean.allFinite() || !data.stddev.allFinite())
    throw fail("the normalization statistics have non-finite entries");
  if ((data.stddev.array() <= 0).any()) throw fail("normalization.std has a non-positive entry");
  FeatureLayout& l = data.layout;
  try {
    l.skeleton = parse_bvh(c.metadata(s::kSkeletonBvh), path + " (skeleton.bvh)").skeleton;
  } catch (const Error& e) {
    throw fail(cat("skeleton: ", e.what()));
  }
  l.rotating = to_int(c.int64s(s::kRotating), s::kRotating, path);
  l.constant_columns = to_int(c.int64s(s::kConstantColumns), s::kConstantColumns, path);
  l.static_joints = to_int(c.int64s(s::kStaticJoints), s::kStaticJoints, path);
  const Index nconst = static_cast<Index>(l.constant_columns.size());
  const MatrixD values = c.matrix_f64(s::kConstantValues, nconst, 1);
  l.constant_values.assign(values.data(), values.data() + nconst);
  {
    const std::string& text = c.metadata(s::kRoot);
    int root = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), root);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size())
      throw fail(cat("layout.root is '", text, "', expected an integer"));
    l.root = root;
  }
  data.styles = split_metadata_list(c.metadata(s::kStyles));
  data.contents = split_metadata_list(c.metadata(s::kContents));
  data.data_set = c.has_metadata(s::kDataSet) ? c.metadata(s::kDataSet) : "";
  data.std_floor = read_feature_options(c).std_floor;

  // The grounded channels (absent before them: D = 4 J, as before).
  if (c.has_metadata(s::kRootChannels)) {
    if (c.metadata(s::kRootChannels) != std::to_string(FeatureLayout::kRootChannels))
      throw fail(cat(s::kRootChannels, " is '", c.metadata(s::kRootChannels), "', expected '",
                     FeatureLayout::kRootChannels, "'"));
    l.root_channels = true;
  }
  if (c.has(s::kContactJoints))
    l.contact_joints = to_int(c.int64s(s::kContactJoints), s::kContactJoints, path);
  const Index Q = features - (l.dim() - l.rotation_dim());  // the quaternion rows, 4 J
  if (c.has(s::kSignReference)) {
    const Vector ref = c.vector(s::kSignReference, Q);
    if (!ref.allFinite()) throw fail("layout.sign_reference has non-finite entries");
    l.sign_reference.assign(ref.data(), ref.data() + Q);
  }
  if (c.has_metadata(s::kHeadingJoint)) {
    const std::string& text = c.metadata(s::kHeadingJoint);
    int k = -1;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), k);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size() || k < 0 ||
        k >= static_cast<int>(Q / 4))
      throw fail(cat("layout.heading_joint is '", text, "', expected a joint in [0, ", Q / 4, ")"));
    l.heading_joint = k;
    const Vector side = c.vector(s::kSideAxis, 3);
    if (!side.allFinite() || !(side.norm() > 0))
      throw fail("layout.side_axis is not a finite non-zero vector");
    l.side_axis = side.cast<double>();
  }

  // Checkpoints before the joint map was stored have no joints.map: their
  // roles are found by the naming schemes (an empty map), as they were when
  // those models were trained.
  if (c.has_metadata(s::kJointMap)) {
    try {
      l.joint_map = parse_joint_map_rows(c.metadata(s::kJointMap), path + " (joints.map)");
      (void)resolve_joint_map(l.joint_map, l.skeleton, path + " (joints.map)");
    } catch (const Error& e) {
      throw fail(e.what());
    }
  }

  const int joints = l.skeleton.num_joints();
  const int channels = l.skeleton.num_channels();
  if (l.dim() != features)
    throw fail(cat("layout.rotating lists ", l.rotating.size(), " joints and ",
                   l.dim() - l.rotation_dim(), " grounded channels, the model has ", features,
                   " features"));
  for (int j : l.contact_joints)
    if (j < 0 || j >= joints) throw fail(cat("layout.contact_joints: joint ", j, " out of range"));
  if (l.root_channels && l.heading_joint < 0)
    throw fail("layout.root_channels without a heading-free root (layout.heading_joint)");
  for (int j : l.rotating) {
    if (j < 0 || j >= joints) throw fail(cat("layout.rotating: joint ", j, " out of range"));
    if (l.skeleton.joint(j).num_rotations != 3)
      throw fail(cat("layout.rotating: joint '", l.skeleton.joint(j).name, "' has ",
                     l.skeleton.joint(j).num_rotations, " rotation channels, features need 3"));
  }
  for (int col : l.constant_columns)
    if (col < 0 || col >= channels)
      throw fail(cat("layout.constant_columns: ", col, " out of range"));
  for (int j : l.static_joints)
    if (j < 0 || j >= joints) throw fail(cat("layout.static_joints: joint ", j, " out of range"));
  if (l.root < -1 || l.root >= joints) throw fail(cat("layout.root: ", l.root, " out of range"));
  return data;
}

}  // namespace nmd::io
