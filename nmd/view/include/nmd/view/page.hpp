// Self-contained HTML pages that play BVH clips side by side in 3-D (three.js,
// bundled into one inlined script; docs/viewer.md): a viewer page over any
// list of clips, and an index page over (content, style, result) pairs with
// one viewer page per pair beside it. Every input BVH is parsed with the
// project's parser before anything is written; pages are written atomically.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace nmd::view {

// One clip of a viewer page.
struct Clip {
  std::string path;   // the BVH file
  std::string role;   // "content", "style", "result" or "" (shown as a label)
  std::string title;  // shown above the clip; "" = the file name
};

struct PageOptions {
  std::string title = "nmd view";  // the page's title
  std::string bundle_path;         // the viewer script; "" = default_bundle_path()
};

// Content and style labels read from a Bandai-Namco file name,
// dataset-<n>_<content>_<style>_<NNN>.bvh (e.g. dataset-2_walk_elderly_001.bvh).
struct NameLabels {
  std::string content, style;
};
std::optional<NameLabels> labels_from_file_name(std::string_view file_name);

// The built viewer script: $NMD_VIEWER_BUNDLE when set, else the path compiled
// in (the build tree's viewer/nmd-viewer.js).
std::string default_bundle_path();

// The whole page as text. Throws IoError for a BVH that does not parse (the
// parser's "file:line: ..." message), a missing bundle, or no clips.
std::string render_viewer_page(const std::vector<Clip>& clips, const PageOptions& options);
// Renders, then writes atomically; on error nothing is written.
void write_viewer_page(const std::string& out_path, const std::vector<Clip>& clips,
                       const PageOptions& options);

// One pair of an index page: the clips, the labels a classifier predicted for
// the result (may be empty) and a few named metrics (e.g. "content p" 0.93).
struct Metric {
  std::string name;
  double value = 0.0;
};
struct IndexRow {
  std::string content, style, result;  // BVH paths
  std::string predicted_content, predicted_style;
  std::vector<Metric> metrics;
  std::string name;  // names the row and its page; "" = the result's file stem
};

struct IndexOptions {
  std::string title = "nmd pairs";
  std::string bundle_path;   // as PageOptions::bundle_path
  int embedded_players = 6;  // the first rows also play inline on the index (0: links only)
};

// Writes out_dir/view-<NNN>-<name>.html for each row (content, style, result
// side by side) and then out_dir/index.html, a table linking to them. Every
// BVH of every row is parsed before the first page is written. Returns the
// index page's path.
std::string write_index_page(const std::string& out_dir, const std::vector<IndexRow>& rows,
                             const IndexOptions& options);

// Escaping, public for the tests. Text or attribute values in HTML:
std::string html_escape(std::string_view s);
// Text inside <script type="text/plain">: '&' -> "&amp;", '<' -> "&lt;" (the
// viewer reverses it), so no "</script" or "<!--" can appear in the block.
std::string escape_script_text(std::string_view s);
// A JSON string literal that is also safe inside a <script> block: '<', '>'
// and '&' are written as \u003c, \u003e, \u0026.
std::string json_string(std::string_view s);

}  // namespace nmd::view
