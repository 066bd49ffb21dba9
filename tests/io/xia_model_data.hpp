// Two Xia clips (120 fps) and the motion data of a model on their skeleton
// (a layout from both, statistics from the walk), for the tests that train,
// save or run tiny models without the whole data set.
#pragma once

#include <filesystem>
#include <string>

#include "io/motion_data.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/model_data.hpp"

namespace nmd::test {

struct XiaPair {
  io::Motion walk, kick;
  io::ModelData data;
};

inline XiaPair xia_pair() {
  XiaPair out;
  const std::string dir = data_dir() + "/xia-test/";
  out.walk = io::read_bvh(dir + "angry_01_000.bvh");
  out.kick = io::read_bvh(dir + "childlike_22_000.bvh");
  out.data.layout = io::make_feature_layout({&out.walk, &out.kick});
  const MatrixD f = io::motion_to_features(out.walk, out.data.layout);
  out.data.mean = f.rowwise().mean().cast<Scalar>();
  out.data.stddev =
      ((f.colwise() - f.rowwise().mean()).array().square().rowwise().mean().sqrt() + 0.1)
          .matrix()
          .cast<Scalar>();
  out.data.styles = {"angry", "childlike", "old", "proud"};
  out.data.contents = {"walk", "kick", "run", "punch"};
  out.data.data_set = "xia";
  return out;
}

// A path in a scratch folder of the system's temporary directory.
inline std::string scratch_path(const std::string& folder, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / folder;
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

}  // namespace nmd::test
