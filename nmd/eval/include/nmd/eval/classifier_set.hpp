// The classifiers of the evaluation (content, style, style from the dynamics,
// and optionally a second content judge on joint positions) with their input
// statistics, label vocabularies and the feature layout they read, saved
// together as one safetensors file (docs/evaluation.md).
// Dimensions: D features, P position features, T window frames.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "nmd/eval/classifier.hpp"
#include "nmd/io/features.hpp"

namespace nmd::eval {

struct ClassifierSet {
  InputStats stats;
  std::vector<std::string> contents, styles;  // label vocabularies (ids = positions)
  std::vector<std::string> rotating_joints;   // D / 4 joint names in feature order
  std::string data_set;                       // e.g. "bandai2"
  Index frames = 32;                          // T
  Index hop = 8;                              // window hop when classifying a clip
  std::unique_ptr<MotionClassifier> content, style, style_dyn;
  // The second content judge (may be null: files before it lack it). It reads
  // position_features() of the motion's rotating_joints, P = 3 J + 3, with its
  // own statistics of the training split.
  std::unique_ptr<MotionClassifier> content_pos;
  InputStats pos_stats;                      // P each
  std::map<std::string, std::string> notes;  // free metadata: accuracies, command, date

  Index features() const { return stats.mean.size(); }  // D
};

// The names of the rotating joints of a layout, in feature order.
std::vector<std::string> rotating_joint_names(const io::FeatureLayout& layout);

// Writes atomically; the parameters are stored under "<net>.gru.*", "<net>.out.*"
// with net = content, style, style_dyn, and content_pos when present (its
// statistics as "content_pos.stats.*", its feature layout as metadata
// content_pos.features = kPositionFeatures).
void save_classifiers(const std::string& path, const ClassifierSet& set);
// Throws IoError naming the file and what is missing or mis-shaped; a file
// without content_pos loads with a null content_pos.
ClassifierSet load_classifiers(const std::string& path);

// Throws ValueError unless `layout` is the one the classifiers read (same
// rotating joints in the same order); `what` names the other side.
void check_layout(const ClassifierSet& set, const io::FeatureLayout& layout,
                  const std::string& what);

}  // namespace nmd::eval
