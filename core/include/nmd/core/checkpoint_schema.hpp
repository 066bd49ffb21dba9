// The checkpoint schema, in one place: the format id, the tensor names (the
// model's PyTorch names, the statistics and the feature layout) and the
// metadata keys of an NMD checkpoint (docs/formats.md). The writer
// (nmd/train/src/checkpoint.cpp, io/src/model_data.cpp), the model that names
// its parameters (nmd/model/src/model.cpp) and the inference reader
// (nmd/infer/include/nmd/infer/model.hpp) all spell them from here.
// Header-only, standard library only: in core because the model, io and the
// inference library all sit above it.
#pragma once

#include <string>

namespace nmd::schema {

// Metadata "format": the version of this schema. A file without it, or with
// another value, is not read.
inline constexpr const char* kFormatKey = "format";
inline constexpr const char* kFormat = "nmd-checkpoint-1";

// ---- weights: module prefixes, then PyTorch's parameter names -------------------
inline constexpr const char* kContentLstm = "content_encoder.lstm";
inline constexpr const char* kContentMu = "content_encoder.mu";
inline constexpr const char* kContentLogvar = "content_encoder.logvar";
inline constexpr const char* kStyleLstm = "style_encoder.lstm";
inline constexpr const char* kStyleOut = "style_encoder.out";
inline constexpr const char* kMainDecoder = "main_decoder";
inline constexpr const char* kNeutralDecoder = "neutral_decoder";
// The style adversary D (config.style_classes > 0, training only: inference ignores it).
inline constexpr const char* kStyleClassifier = "style_classifier";
// A decoder's parts under its prefix: h0 = tanh(init(code)), the GRU, the output Linear.
inline constexpr const char* kDecoderInit = ".init";
inline constexpr const char* kDecoderGru = ".gru";
inline constexpr const char* kDecoderOut = ".out";
// nn.Linear and single-layer nn.LSTM / nn.GRU parameter names.
inline constexpr const char* kWeight = "weight";
inline constexpr const char* kBias = "bias";
inline constexpr const char* kWeightIh = "weight_ih_l0";
inline constexpr const char* kWeightHh = "weight_hh_l0";
inline constexpr const char* kBiasIh = "bias_ih_l0";
inline constexpr const char* kBiasHh = "bias_hh_l0";

// "<prefix>.<name>", the PyTorch state-dict name of a parameter.
inline std::string param(const std::string& prefix, const char* name) {
  return prefix.empty() ? std::string(name) : prefix + "." + name;
}

// ---- the motion data: statistics and feature layout -----------------------------
inline constexpr const char* kMean = "normalization.mean";   // F32 [D]
inline constexpr const char* kStd = "normalization.std";     // F32 [D], every entry > 0
inline constexpr const char* kRotating = "layout.rotating";  // I64 [J]: joint indices
inline constexpr const char* kConstantColumns = "layout.constant_columns";  // I64
inline constexpr const char* kStaticJoints = "layout.static_joints";        // I64
inline constexpr const char* kConstantValues = "layout.constant_values";    // F64 [K, 1]
// The canonical feature conventions (io/feature_convention.hpp), absent in
// checkpoints of the legacy features (which load and run as before):
inline constexpr const char* kSignReference = "layout.sign_reference";  // F32 [4 J]
inline constexpr const char* kSideAxis = "layout.side_axis";            // F32 [3], with:
inline constexpr const char* kHeadingJoint = "layout.heading_joint";    // metadata: k in [0, J)
// The grounded channels (io/features.hpp, grounded_channels; docs/grounding.md),
// rows of the D features after the 4 J quaternions, absent in checkpoints
// before them (D = 4 J: they load and run as before):
inline constexpr const char* kRootChannels = "layout.root_channels";  // metadata: "4"
inline constexpr const char* kContactJoints =
    "layout.contact_joints";  // I64 [K]: skeleton joints, one 0/1 channel each
// The foot lock's rig of the rotating joints (io/rig.hpp, infer/foot_lock.hpp),
// absent in checkpoints written before it and for skeletons without
// recognised legs (which load and run as before, without a foot lock):
inline constexpr const char* kRigParents =
    "rig.parents";  // I64 [J]: -1 for joint 0, else < own index
inline constexpr const char* kRigOffsets =
    "rig.offsets";                                 // F32 [J,3]: translation in the parent's frame
inline constexpr const char* kRigPre = "rig.pre";  // F32 [J,4]: fixed rotation (w,x,y,z) above each
inline constexpr const char* kRigRootTransform =
    "rig.root_transform";                            // F32 [7]: t (3), q (w,x,y,z)
inline constexpr const char* kRigLegs = "rig.legs";  // I64 [L,4]: upper, lower, foot, toe
inline constexpr const char* kRigUp = "rig.up";      // metadata: the up axis, 0, 1 or 2
// Metadata, optional: length units per centimetre (io/joint_map.hpp), which
// scales the foot lock's thresholds; absent (checkpoints before it): 1.
inline constexpr const char* kRigUnitScale = "rig.unit_scale";
// Metadata: the joint map's rows as CSV text "role,joint\n..." (io/joint_map.hpp).
// Absent in checkpoints written before it: the roles are then found by the
// naming schemes (find_joint_map), which is how those models were trained.
inline constexpr const char* kJointMap = "joints.map";
// Metadata: the skeleton as a one-frame BVH text, the root joint, the labels.
inline constexpr const char* kSkeletonBvh = "skeleton.bvh";
inline constexpr const char* kRotatingNames = "layout.rotating_names";  // comma-separated
inline constexpr const char* kRoot = "layout.root";
inline constexpr const char* kStyles = "labels.styles";
inline constexpr const char* kContents = "labels.contents";
inline constexpr const char* kDataSet = "data_set";
inline constexpr const char* kStdFloor = "data.std_floor";  // the floor applied to the std

// ---- the configuration: metadata "config.<key>" ---------------------------------
inline constexpr const char* kConfigPrefix = "config.";
// The keys inference reads (the sizes); the training keys are listed with their
// fields in nmd/train/src/checkpoint.cpp.
inline constexpr const char* kFeatures = "features";
inline constexpr const char* kFrames = "frames";
inline constexpr const char* kHidden = "hidden";
inline constexpr const char* kContentDim = "content_dim";
inline constexpr const char* kStyleDim = "style_dim";
inline constexpr const char* kContentSegments = "content_segments";  // absent: 1

inline std::string config_key(const char* key) {
  return std::string(kConfigPrefix) + key;
}

// The largest sizes a configuration may declare. Weights are bounded by the
// file's size (every tensor is checked against the config and the file tiles
// exactly), but the window length T sizes only buffers: without a bound, a
// crafted config.frames would make a loader allocate gigabytes before any
// check. Far above any model here (T = 32, H = 128, D = 84).
inline constexpr long kMaxFeatures = 4 * 1024;  // D: 1,024 rotating joints
inline constexpr long kMaxFrames = 1024;        // T
inline constexpr long kMaxHidden = 8192;        // H
inline constexpr long kMaxCode = 8192;          // C and S

// ---- the training state (training checkpoints only) -----------------------------
inline constexpr const char* kTrainPrefix = "train.";
inline constexpr const char* kTrainCommandLine = "train.command_line";
inline constexpr const char* kTrainRanks = "train.ranks";  // processes of the run (data parallel)

}  // namespace nmd::schema
