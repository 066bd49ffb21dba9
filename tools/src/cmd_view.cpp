// `nmd view`: one self-contained HTML page that plays BVH clips side by side in
// 3-D (docs/viewer.md), from --content/--style/--result and any list of files;
// or, with --index pairs.csv, one page per pair and an index.html over them.
// Every input is parsed first; a file that does not parse is refused (exit 1)
// and nothing is written.
#include <cstdio>
#include <string>
#include <vector>

#include <cxxopts.hpp>
#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/transfer/pairs.hpp"
#include "nmd/view/page.hpp"

namespace nmd::tools {

namespace {

struct ViewConfig {
  std::vector<view::Clip> clips;  // the page's clips, in order
  std::string out;                // the page (without --index)
  std::string index_csv;          // --index: the pairs CSV
  std::string out_dir;            // --index: where the pages go (and the results are)
  std::string title;
  std::string bundle;
};

bool parse_args(int argc, char** argv, ViewConfig& c) {
  cxxopts::Options o(
      "nmd view",
      "Write one self-contained HTML page that plays BVH clips side by side (docs/viewer.md).\n"
      "  nmd view --content C.bvh --style S.bvh --result O.bvh --out page.html\n"
      "  nmd view A.bvh B.bvh ... --out page.html\n"
      "  nmd view --index pairs.csv --out-dir D   (the CSV of nmd transfer --pairs: one page\n"
      "                                            per pair and D/index.html)");
  o.add_options()("h,help", "print this help")("content", "the content clip",
                                               cxxopts::value<std::string>())(
      "style", "the style clip", cxxopts::value<std::string>())("result", "the stylised clip",
                                                                cxxopts::value<std::string>())(
      "o,out", "the HTML page to write", cxxopts::value<std::string>())(
      "index", "pairs CSV (columns content,style,out): write an index page over them",
      cxxopts::value<std::string>())(
      "out-dir", "with --index: the folder of the results, and of the pages written",
      cxxopts::value<std::string>())("title", "the page's title", cxxopts::value<std::string>())(
      "bundle", "the viewer script (default: $NMD_VIEWER_BUNDLE, else the one built with nmd)",
      cxxopts::value<std::string>())("files", "more BVH files",
                                     cxxopts::value<std::vector<std::string>>());
  o.parse_positional({"files"});
  o.positional_help("[FILE.bvh...]");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  if (a.count("title")) c.title = a["title"].as<std::string>();
  if (a.count("bundle")) c.bundle = a["bundle"].as<std::string>();
  const bool roles = a.count("content") || a.count("style") || a.count("result");
  if (a.count("index")) {
    if (roles || a.count("files") || a.count("out"))
      throw UsageError("--index replaces the clips and --out (give --out-dir)");
    if (!a.count("out-dir")) throw UsageError("--index needs --out-dir");
    c.index_csv = a["index"].as<std::string>();
    c.out_dir = a["out-dir"].as<std::string>();
    return true;
  }
  if (a.count("out-dir")) throw UsageError("--out-dir goes with --index");
  for (const char* role : {"content", "style", "result"})
    if (a.count(role)) c.clips.push_back({a[role].as<std::string>(), role, ""});
  if (a.count("files"))
    for (const std::string& f : a["files"].as<std::vector<std::string>>())
      c.clips.push_back({f, "", ""});
  if (c.clips.empty()) throw UsageError("no clips: give --content/--style/--result or files");
  if (!a.count("out")) throw UsageError("--out page.html is required");
  c.out = a["out"].as<std::string>();
  return true;
}

}  // namespace

int cmd_view(int argc, char** argv) {
  ViewConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  if (!c.index_csv.empty()) {
    std::vector<view::IndexRow> rows;
    for (const PairFiles& p : read_pairs_csv(c.index_csv, c.out_dir))
      rows.push_back({p.content, p.style, p.out, "", "", {}, ""});
    view::IndexOptions options;
    if (!c.title.empty()) options.title = c.title;
    options.bundle_path = c.bundle;
    const std::string index = view::write_index_page(c.out_dir, rows, options);
    std::printf("%zu pairs -> %s\n", rows.size(), index.c_str());
    return 0;
  }
  view::PageOptions options;
  if (!c.title.empty()) options.title = c.title;
  options.bundle_path = c.bundle;
  view::write_viewer_page(c.out, c.clips, options);
  std::printf("%zu clips -> %s\n", c.clips.size(), c.out.c_str());
  return 0;
}

}  // namespace nmd::tools
