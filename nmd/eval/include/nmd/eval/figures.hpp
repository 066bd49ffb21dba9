// The report's figures (built with nmd::plot): PCA to 2-D of a model's content
// codes (every window of the evaluated clips, coloured by content) and style codes
// (one per evaluated clip, coloured by style), and a stick-figure filmstrip of a few
// transfers (content clip, style clip, result).
#pragma once

#include <string>
#include <vector>

#include "nmd/eval/pairs.hpp"
#include "nmd/eval/protocol.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::eval {

// Writes the two PCA plots of a model as PNG files and returns their paths.
// `tag` names the model in titles; file names are <prefix>content-pca.png and
// <prefix>style-pca.png.
std::vector<std::string> write_latent_figures(Stylizer& stylizer,
                                              const std::vector<EvalClip>& clips,
                                              const std::vector<std::string>& contents,
                                              const std::vector<std::string>& styles,
                                              const std::string& tag, const std::string& prefix,
                                              Index hop);

// Writes one filmstrip of the given pairs (rows: content clip, style clip,
// result; the first `frames` frames, a figure every `frame_step`) to `path`.
void write_filmstrip(Stylizer& stylizer, const std::vector<EvalClip>& clips,
                     const std::vector<ClipPair>& pairs, const std::vector<std::string>& contents,
                     const std::vector<std::string>& styles, const std::string& tag,
                     const std::string& path, const TransferOptions& options, Index frames = 96,
                     int frame_step = 8);

}  // namespace nmd::eval
