// A tiny NMD checkpoint built in memory for the fuzzers that need a model
// (fuzz_checkpoint_metadata, fuzz_transfer): a three-joint skeleton, T = 8,
// H = C = S = 2, about 8 KB. Its motion data is written by io (the writer of
// nmd train, write_model_data), its weights are random tensors under the
// schema's names (checkpoint_schema.hpp), so no training code is linked.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/model_data.hpp"
#include "nmd/io/safetensors.hpp"

namespace nmd::fuzz {

// The skeleton with `frames` frames of smooth motion at 30 fps.
inline std::string tiny_bvh(int frames) {
  std::string s =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
      " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT Spine\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT Head\n  {\n   OFFSET 0 1 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   End Site\n   {\n    OFFSET 0 1 0\n   }\n  }\n }\n}\nMOTION\n";
  s += "Frames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) {
    char line[256];
    const double a = 0.3 * f;
    std::snprintf(line, sizeof line, "%.3f 90 %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f\n",
                  0.5 * f, 0.2 * f, 10 * std::sin(a), 5 * std::cos(a), 3 * std::sin(2 * a),
                  20 * std::sin(a + 1), 7 * std::cos(a), 4 * std::sin(a), 15 * std::sin(a + 2),
                  6 * std::cos(2 * a), 2 * std::sin(3 * a));
    s += line;
  }
  return s;
}

// The checkpoint's bytes (built once).
inline const std::vector<unsigned char>& tiny_checkpoint() {
  static const std::vector<unsigned char> bytes = [] {
    const io::Motion clip = io::parse_bvh(tiny_bvh(24), "tiny.bvh");
    io::ModelData data;
    data.layout = io::make_feature_layout({&clip});
    const MatrixD f = io::motion_to_features(clip, data.layout);
    data.mean = f.rowwise().mean().cast<Scalar>();
    data.stddev =
        ((f.colwise() - f.rowwise().mean()).array().square().rowwise().mean().sqrt() + 0.1)
            .matrix()
            .cast<Scalar>();
    data.styles = {"calm", "brisk"};
    data.contents = {"walk", "wave"};
    data.data_set = "tiny";
    const Index D = data.layout.dim(), T = 8, H = 2, C = 2, S = 2;
    io::SafetensorsWriter w;
    using namespace schema;
    w.set_metadata(kFormatKey, kFormat);
    w.set_metadata(config_key(kFeatures), std::to_string(D));
    w.set_metadata(config_key(kFrames), std::to_string(T));
    w.set_metadata(config_key(kHidden), std::to_string(H));
    w.set_metadata(config_key(kContentDim), std::to_string(C));
    w.set_metadata(config_key(kStyleDim), std::to_string(S));
    w.set_metadata(config_key(kContentSegments), "1");
    Rng rng(1);
    auto add = [&](const std::string& name, Index rows, Index cols) {
      Matrix m(rows, cols);
      rng.fill_normal(m);
      m *= 0.5f;
      if (cols == 1)
        w.add_vector(name, Vector(m.col(0)));
      else
        w.add(name, m);
    };
    auto lstm = [&](const std::string& p) {
      add(param(p, kWeightIh), 4 * H, D);
      add(param(p, kWeightHh), 4 * H, H);
      add(param(p, kBiasIh), 4 * H, 1);
      add(param(p, kBiasHh), 4 * H, 1);
    };
    auto linear = [&](const std::string& p, Index in, Index out) {
      add(param(p, kWeight), out, in);
      add(param(p, kBias), out, 1);
    };
    auto decoder = [&](const std::string& p, Index code) {
      linear(p + kDecoderInit, code, H);
      const std::string g = p + kDecoderGru;
      add(param(g, kWeightIh), 3 * H, code);
      add(param(g, kWeightHh), 3 * H, H);
      add(param(g, kBiasIh), 3 * H, 1);
      add(param(g, kBiasHh), 3 * H, 1);
      linear(p + kDecoderOut, H, D);
    };
    lstm(kContentLstm);
    linear(kContentMu, H, C);
    linear(kContentLogvar, H, C);
    lstm(kStyleLstm);
    linear(kStyleOut, H, S);
    decoder(kMainDecoder, C + S);
    decoder(kNeutralDecoder, C);
    io::write_model_data(w, data, D);
    return w.serialise();
  }();
  return bytes;
}

}  // namespace nmd::fuzz
