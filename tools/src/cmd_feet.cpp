// `nmd feet OUT.png A.bvh [B.bvh ...]`: the foot-height figure
// (nmd/eval/foot_figure.hpp) of clips of one action, the first being the
// content clip (its floor is the ground): each clip's foot height over time,
// the frames it plants that foot shaded. Every input is read before anything
// is written.
#include <cstdio>
#include <string>
#include <vector>

#include <cxxopts.hpp>
#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/eval/foot_figure.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/io/safetensors.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::tools {

int cmd_feet(int argc, char** argv) {
  cxxopts::Options o("nmd feet",
                     "Draw a foot's height over time for BVH clips of one action, the first the "
                     "content clip\n(its floor is the ground), with each clip's planted frames "
                     "shaded (docs/grounding.md).\n  nmd feet OUT.png CONTENT.bvh RESULT.bvh ... "
                     "[--foot left-toe] [--names content,result]");
  o.add_options()("h,help", "print this help")(
      "foot", "left-ankle, left-toe, right-ankle or right-toe",
      cxxopts::value<std::string>()->default_value("left-toe"))(
      "names", "comma-separated legend names (default: the file names)",
      cxxopts::value<std::string>()->default_value(""))(
      "title", "the figure's title", cxxopts::value<std::string>()->default_value(""))(
      "files", "OUT.png then the BVH files", cxxopts::value<std::vector<std::string>>());
  o.parse_positional({"files"});
  o.positional_help("OUT.png CONTENT.bvh [RESULT.bvh ...]");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return 0;
  const std::vector<std::string> files =
      a.count("files") ? a["files"].as<std::vector<std::string>>() : std::vector<std::string>{};
  if (files.size() < 2) throw UsageError("expected OUT.png and at least one BVH file");
  const std::string foot_name = a["foot"].as<std::string>();
  const char* feet[] = {"left-ankle", "left-toe", "right-ankle", "right-toe"};
  int foot = -1;
  for (int i = 0; i < 4; ++i)
    if (foot_name == feet[i]) foot = i;
  if (foot < 0)
    throw UsageError(
        cat("--foot '", foot_name, "': expected left-ankle, left-toe, right-ankle or right-toe"));
  // Comma-separated, as metadata lists are (io/safetensors.hpp).
  const std::vector<std::string> names = io::split_metadata_list(a["names"].as<std::string>());
  if (!names.empty() && names.size() != files.size() - 1)
    throw UsageError(
        cat("--names gives ", names.size(), " names for ", files.size() - 1, " clips"));
  for (std::size_t i = 1; i < files.size(); ++i)
    if (files[i] == files[0]) throw UsageError(cat("the output ", files[0], " is also an input"));
  std::vector<io::Motion> motions;
  for (std::size_t i = 1; i < files.size(); ++i) motions.push_back(io::read_bvh(files[i]));
  std::vector<eval::NamedMotion> clips;
  for (std::size_t i = 0; i < motions.size(); ++i)
    clips.push_back({names.empty() ? files[i + 1] : names[i], &motions[i]});
  const std::string title = a["title"].as<std::string>().empty()
                                ? std::string(feet[foot]) + " height"
                                : a["title"].as<std::string>();
  plot::write_png(files[0], eval::foot_height_figure(clips, foot, title));
  std::printf("wrote %s\n", files[0].c_str());
  return 0;
}

}  // namespace nmd::tools
