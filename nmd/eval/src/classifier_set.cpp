// Saving and loading the classifier set as safetensors: parameters as F32
// tensors, statistics as vectors, sizes, vocabularies and notes as metadata.
#include "nmd/eval/classifier_set.hpp"

#include "nmd/core/error.hpp"
#include "nmd/eval/position_features.hpp"
#include "nmd/io/safetensors.hpp"

namespace nmd::eval {
namespace {

constexpr const char* kFormat = "nmd-classifiers-1";
constexpr const char* kNets[] = {"content", "style", "style_dyn"};

Index parse_index(const io::Checkpoint& ck, const std::string& key) {
  const std::string& text = ck.metadata(key);
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used == text.size()) return static_cast<Index>(v);
  } catch (const std::exception&) {
  }
  throw IoError(
      cat("classifiers ", ck.path(), ": metadata ", key, " = '", text, "' is not an integer"));
}

const std::unique_ptr<MotionClassifier>& net_of(const ClassifierSet& set, int k) {
  return k == 0 ? set.content : k == 1 ? set.style : set.style_dyn;
}

void write_net(io::SafetensorsWriter& w, const std::string& n, MotionClassifier& net) {
  w.set_metadata(n + ".hidden", std::to_string(net.config().hidden));
  w.set_metadata(n + ".classes", std::to_string(net.config().classes));
  w.set_metadata(n + ".input", input_name(net.config().input));
  for (ag::Param* p : net.params()) w.add(p->name, p->value);
}

std::unique_ptr<MotionClassifier> read_net(const io::Checkpoint& ck, const std::string& n,
                                           Index features, Index frames, Index labels) {
  ClassifierConfig c;
  c.features = features;
  c.frames = frames;
  c.hidden = parse_index(ck, n + ".hidden");
  c.classes = parse_index(ck, n + ".classes");
  try {
    c.input = parse_input(ck.metadata(n + ".input"));
  } catch (const ValueError& e) {
    throw IoError(cat("classifiers ", ck.path(), ": ", e.what()));
  }
  if (c.classes != labels)
    throw IoError(cat("classifiers ", ck.path(), ": ", n, " has ", c.classes, " classes for ",
                      labels, " labels"));
  auto net = std::make_unique<MotionClassifier>(n, c, 0);
  for (ag::Param* p : net->params()) p->value = ck.matrix(p->name, p->rows(), p->cols());
  return net;
}

}  // namespace

std::vector<std::string> rotating_joint_names(const io::FeatureLayout& layout) {
  std::vector<std::string> out;
  for (int j : layout.rotating) out.push_back(layout.skeleton.joint(j).name);
  return out;
}

void save_classifiers(const std::string& path, const ClassifierSet& set) {
  io::SafetensorsWriter w;
  w.set_metadata("format", kFormat);
  w.set_metadata("data_set", set.data_set);
  w.set_metadata("frames", std::to_string(set.frames));
  w.set_metadata("hop", std::to_string(set.hop));
  w.set_metadata("contents", io::join_metadata_list(set.contents, "classifiers"));
  w.set_metadata("styles", io::join_metadata_list(set.styles, "classifiers"));
  w.set_metadata("rotating_joints", io::join_metadata_list(set.rotating_joints, "classifiers"));
  for (const auto& [key, value] : set.notes) w.set_metadata("note." + key, value);
  w.add_vector("stats.mean", set.stats.mean);
  w.add_vector("stats.stddev", set.stats.stddev);
  w.add_vector("stats.dyn_std", set.stats.dyn_std);
  for (int k = 0; k < 3; ++k) {
    const std::unique_ptr<MotionClassifier>& net = net_of(set, k);
    if (!net) throw ValueError(cat("save_classifiers: the ", kNets[k], " classifier is missing"));
    write_net(w, kNets[k], *net);
  }
  if (set.content_pos) {
    const Index p = position_feature_dim(static_cast<Index>(set.rotating_joints.size()));
    if (set.content_pos->config().features != p || set.pos_stats.mean.size() != p ||
        set.pos_stats.stddev.size() != p || set.pos_stats.dyn_std.size() != p)
      throw ValueError(cat("save_classifiers: content_pos reads ",
                           set.content_pos->config().features, " features with statistics of ",
                           set.pos_stats.mean.size(), ", expected ", p));
    w.set_metadata("content_pos.features", kPositionFeatures);
    w.add_vector("content_pos.stats.mean", set.pos_stats.mean);
    w.add_vector("content_pos.stats.stddev", set.pos_stats.stddev);
    w.add_vector("content_pos.stats.dyn_std", set.pos_stats.dyn_std);
    write_net(w, "content_pos", *set.content_pos);
  }
  w.write(path);
}

ClassifierSet load_classifiers(const std::string& path) {
  const io::Checkpoint ck = io::Checkpoint::load(path);
  if (!ck.has_metadata("format") || ck.metadata("format") != kFormat)
    throw IoError(cat("classifiers ", path, ": not a classifier file (metadata format is not ",
                      kFormat, "; train one with nmd train-classifiers)"));
  ClassifierSet set;
  set.data_set = ck.metadata("data_set");
  set.frames = parse_index(ck, "frames");
  set.hop = parse_index(ck, "hop");
  set.contents = io::split_metadata_list(ck.metadata("contents"));
  set.styles = io::split_metadata_list(ck.metadata("styles"));
  set.rotating_joints = io::split_metadata_list(ck.metadata("rotating_joints"));
  for (const auto& [key, value] : ck.all_metadata())
    if (key.rfind("note.", 0) == 0) set.notes[key.substr(5)] = value;
  const Index d = 4 * static_cast<Index>(set.rotating_joints.size());
  set.stats.mean = ck.vector("stats.mean", d);
  set.stats.stddev = ck.vector("stats.stddev", d);
  set.stats.dyn_std = ck.vector("stats.dyn_std", d);
  for (int k = 0; k < 3; ++k) {
    const Index want = static_cast<Index>(k == 0 ? set.contents.size() : set.styles.size());
    (k == 0   ? set.content
     : k == 1 ? set.style
              : set.style_dyn) = read_net(ck, kNets[k], d, set.frames, want);
  }
  if (ck.has_metadata("content_pos.hidden")) {
    const std::string features =
        ck.has_metadata("content_pos.features") ? ck.metadata("content_pos.features") : "";
    if (features != kPositionFeatures)
      throw IoError(cat("classifiers ", path, ": content_pos reads features '", features,
                        "', this build computes '", kPositionFeatures, "'"));
    const Index p = position_feature_dim(static_cast<Index>(set.rotating_joints.size()));
    set.pos_stats.mean = ck.vector("content_pos.stats.mean", p);
    set.pos_stats.stddev = ck.vector("content_pos.stats.stddev", p);
    set.pos_stats.dyn_std = ck.vector("content_pos.stats.dyn_std", p);
    set.content_pos =
        read_net(ck, "content_pos", p, set.frames, static_cast<Index>(set.contents.size()));
  }
  return set;
}

void check_layout(const ClassifierSet& set, const io::FeatureLayout& layout,
                  const std::string& what) {
  const std::vector<std::string> names = rotating_joint_names(layout);
  if (names == set.rotating_joints) return;
  std::string diff;
  const std::size_t n = std::max(names.size(), set.rotating_joints.size());
  for (std::size_t i = 0; i < n && diff.empty(); ++i) {
    const std::string a = i < set.rotating_joints.size() ? set.rotating_joints[i] : "(none)";
    const std::string b = i < names.size() ? names[i] : "(none)";
    if (a != b) diff = cat("feature joint ", i, " is '", b, "', the classifiers read '", a, "'");
  }
  throw ValueError(cat(what, ": not the feature layout of the classifiers (", names.size(),
                       " against ", set.rotating_joints.size(), " rotating joints; ", diff, ")"));
}

}  // namespace nmd::eval
