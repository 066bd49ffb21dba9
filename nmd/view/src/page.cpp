// The viewer and index pages: every BVH is read once and parsed with the
// project's parser (so the text embedded is the text validated), the page is
// filled from the compiled-in template, escaped, and written atomically.
// Order: read + parse every input -> render every page -> write them.
#include "nmd/view/page.hpp"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "nmd/core/error.hpp"
#include "nmd/core/read_file.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/bvh.hpp"

namespace nmd::view {

namespace {

namespace fs = std::filesystem;

const char kTemplate[] =
#include "page_template.inc"
    ;

// A whole file as text, through the guarded reader (IoError naming the path).
std::string read_text(const std::string& path, const char* what, std::uint64_t max_bytes) {
  std::vector<unsigned char> bytes;
  const Status s = read_file_bytes(path, bytes, max_bytes);
  if (!s) throw IoError(cat(path, ": ", what, ": ", s.message));
  return std::string(bytes.begin(), bytes.end());
}

// A clip read and validated: its text and what the parser saw.
struct LoadedClip {
  Clip clip;
  std::string text;
  int joints = 0;
  long long frames = 0;
  double frame_time = 0.0;
  std::vector<std::string> position_channels;  // per joint: which of "xyz" have a channel
};

LoadedClip load_clip(const Clip& c) {
  LoadedClip l;
  l.clip = c;
  l.text = read_text(c.path, "BVH file", io::kMaxBvhBytes);
  const io::Motion m = io::parse_bvh(l.text, c.path);  // throws "path:line: ..."
  l.joints = m.skeleton.num_joints();
  l.frames = static_cast<long long>(m.num_frames());
  l.frame_time = m.frame_time;
  for (const io::Joint& j : m.skeleton.joints()) {
    std::string mask;
    for (int k = 0; k < 3; ++k)
      if (j.position_column[static_cast<std::size_t>(k)] >= 0) mask += "xyz"[k];
    l.position_channels.push_back(mask);
  }
  return l;
}

std::string file_name(const std::string& path) {
  return fs::path(path).filename().string();
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The viewer script, checked and made safe to inline in <script>...</script>.
std::string load_bundle(const std::string& path_or_empty) {
  const std::string path = path_or_empty.empty() ? default_bundle_path() : path_or_empty;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw IoError(cat(path,
                      ": viewer bundle not found; build the target nmd_viewer_bundle "
                      "(its npm packages come from tools/install-deps.sh), or point "
                      "--bundle / NMD_VIEWER_BUNDLE at a built nmd-viewer.js"));
  std::string js = read_text(path, "viewer bundle", std::uint64_t(64) << 20);
  // "</script" would end the block: "<\/script" means the same in any JS string,
  // template or regular expression (esbuild already writes it so).
  std::string out;
  out.reserve(js.size());
  for (std::size_t i = 0; i < js.size(); ++i) {
    if (js[i] == '<' && i + 1 < js.size() && js[i + 1] == '/' && i + 7 < js.size()) {
      std::string word = js.substr(i + 2, 6);
      for (char& ch : word) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (word == "script") {
        out += "<\\/";
        ++i;
        continue;
      }
    }
    out += js[i];
  }
  if (out.find("<!--") != std::string::npos)
    throw IoError(cat(path, ": the viewer bundle contains \"<!--\", which cannot be inlined"));
  return out;
}

// Replaces each @NAME@ of the template in one pass (replacement text is never
// rescanned, so a file name containing "@NMD_DATA@" stays text).
std::string fill(std::string_view tpl, const std::map<std::string, std::string>& values) {
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t at = tpl.find("@NMD_", pos);
    if (at == std::string_view::npos) break;
    const std::size_t end = tpl.find('@', at + 1);
    if (end == std::string_view::npos) break;
    const std::string key(tpl.substr(at + 1, end - at - 1));
    const auto it = values.find(key);
    if (it == values.end()) throw Error(cat("viewer template: unknown placeholder @", key, "@"));
    out.append(tpl.substr(pos, at - pos));
    out += it->second;
    pos = end + 1;
  }
  out.append(tpl.substr(pos));
  return out;
}

std::string render(const std::vector<LoadedClip>& clips, const std::string& title,
                   const std::string& bundle) {
  // The clips' description, read by viewer.js (and by its #selftest).
  std::string data = "{\"title\":" + json_string(title) + ",\"clips\":[";
  std::string blocks;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const LoadedClip& l = clips[i];
    const std::string name = file_name(l.clip.path);
    const std::optional<NameLabels> labels = labels_from_file_name(name);
    const std::string id = "nmd-bvh-" + std::to_string(i);
    if (i) data += ',';
    data += "{\"id\":" + json_string(id) + ",\"name\":" + json_string(name) +
            ",\"title\":" + json_string(l.clip.title.empty() ? name : l.clip.title) +
            ",\"role\":" + json_string(l.clip.role) + ",\"labels\":";
    data += labels ? "{\"content\":" + json_string(labels->content) +
                         ",\"style\":" + json_string(labels->style) + "}"
                   : std::string("null");
    data += ",\"joints\":" + std::to_string(l.joints) + ",\"frames\":" + std::to_string(l.frames) +
            ",\"frame_time\":" + number(l.frame_time) + ",\"position_channels\":[";
    for (std::size_t j = 0; j < l.position_channels.size(); ++j)
      data += (j ? "," : "") + json_string(l.position_channels[j]);
    data += "]}";
    blocks += "<script type=\"text/plain\" id=\"" + id + "\" data-name=\"" + html_escape(name) +
              "\">" + escape_script_text(l.text) + "</script>\n";
  }
  data += "]}";
  return fill(kTemplate, {{"NMD_TITLE", html_escape(title)},
                          {"NMD_DATA", data},
                          {"NMD_CLIPS", blocks},
                          {"NMD_BUNDLE", bundle}});
}

void write_text(const std::string& path, const std::string& text) {
  write_file_atomic(path, text);
}

// A file-name-safe form of s: [A-Za-z0-9._-] kept, the rest '_'.
std::string safe_name(const std::string& s) {
  std::string out;
  for (const char ch : s)
    out += (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '_')
               ? ch
               : '_';
  return out.empty() ? std::string("pair") : out;
}

}  // namespace

std::optional<NameLabels> labels_from_file_name(std::string_view file_name) {
  // dataset-<digits>_<content>_<style>_<digits>.bvh; content and style use '-' not '_'.
  const std::string_view ext = ".bvh";
  if (file_name.size() <= ext.size()) return std::nullopt;
  std::string_view s = file_name.substr(0, file_name.size() - ext.size());
  std::string tail(file_name.substr(file_name.size() - ext.size()));
  for (char& ch : tail) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (tail != ext) return std::nullopt;
  std::vector<std::string_view> parts;
  for (std::size_t start = 0;;) {
    const std::size_t u = s.find('_', start);
    parts.push_back(s.substr(start, u == std::string_view::npos ? u : u - start));
    if (u == std::string_view::npos) break;
    start = u + 1;
  }
  const auto digits = [](std::string_view p) {
    if (p.empty()) return false;
    for (const char ch : p)
      if (!std::isdigit(static_cast<unsigned char>(ch))) return false;
    return true;
  };
  if (parts.size() != 4 || parts[0].substr(0, 8) != "dataset-" || !digits(parts[0].substr(8)) ||
      parts[1].empty() || parts[2].empty() || !digits(parts[3]))
    return std::nullopt;
  return NameLabels{std::string(parts[1]), std::string(parts[2])};
}

std::string default_bundle_path() {
  const char* env = std::getenv("NMD_VIEWER_BUNDLE");
  if (env && *env) return env;
  return NMD_VIEWER_BUNDLE_DEFAULT;
}

std::string render_viewer_page(const std::vector<Clip>& clips, const PageOptions& options) {
  if (clips.empty()) throw ValueError("viewer page: no clips");
  std::vector<LoadedClip> loaded;
  for (const Clip& c : clips) loaded.push_back(load_clip(c));
  return render(loaded, options.title, load_bundle(options.bundle_path));
}

void write_viewer_page(const std::string& out_path, const std::vector<Clip>& clips,
                       const PageOptions& options) {
  const std::string page = render_viewer_page(clips, options);
  write_text(out_path, page);
}

std::string write_index_page(const std::string& out_dir, const std::vector<IndexRow>& rows,
                             const IndexOptions& options) {
  if (rows.empty()) throw ValueError("index page: no rows");
  const std::string bundle = load_bundle(options.bundle_path);
  // Every input parsed and every page rendered before anything is written.
  struct Page {
    std::string file, text;
  };
  std::vector<Page> pages;
  std::string table;
  std::string players;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const IndexRow& row = rows[r];
    const std::string name = row.name.empty() ? fs::path(row.result).stem().string() : row.name;
    char num[32];
    std::snprintf(num, sizeof num, "%03zu", r + 1);
    const std::string file = std::string("view-") + num + "-" + safe_name(name) + ".html";
    const std::vector<LoadedClip> clips = {load_clip({row.content, "content", ""}),
                                           load_clip({row.style, "style", ""}),
                                           load_clip({row.result, "result", ""})};
    pages.push_back({file, render(clips, name, bundle)});

    const auto cell = [](const std::string& path) {
      return "<td title=\"" + html_escape(path) + "\">" + html_escape(file_name(path)) + "</td>";
    };
    std::string metrics;
    for (const Metric& m : row.metrics) {
      char v[32];
      std::snprintf(v, sizeof v, "%.4g", m.value);
      metrics += (metrics.empty() ? "" : ", ") + html_escape(m.name) + " " + v;
    }
    table += "<tr><td>" + std::string(num) + "</td><td><a href=\"" + html_escape(file) + "\">" +
             html_escape(name) + "</a></td>" + cell(row.content) + cell(row.style) +
             cell(row.result) + "<td>" + html_escape(row.predicted_content) + "</td><td>" +
             html_escape(row.predicted_style) + "</td><td>" + metrics + "</td><td>" +
             std::to_string(clips[0].frames) + " / " + std::to_string(clips[1].frames) + " / " +
             std::to_string(clips[2].frames) + "</td></tr>\n";
    if (static_cast<int>(r) < options.embedded_players)
      players += "<section><h2><a href=\"" + html_escape(file) + "\">" + html_escape(name) +
                 "</a></h2><iframe src=\"" + html_escape(file) + "\" title=\"" + html_escape(name) +
                 "\" loading=\"lazy\"></iframe></section>\n";
  }
  const std::string title = html_escape(options.title);
  const std::string index =
      "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + title +
      "</title>\n<style>\n"
      "body{font:14px system-ui,sans-serif;margin:16px;background:#16161b;color:#ddd}\n"
      "a{color:#7fb2ff}table{border-collapse:collapse;margin-bottom:16px}\n"
      "td,th{border:1px solid #444;padding:3px 8px;text-align:left}\n"
      "section{display:inline-block;margin:0 12px 12px 0;vertical-align:top}\n"
      "h2{font-size:14px;margin:4px 0}\n"
      "iframe{width:960px;height:420px;border:1px solid #444}\n"
      "</style>\n</head>\n<body>\n<h1>" +
      title + "</h1>\n<p>" + std::to_string(rows.size()) +
      " pairs. Each name opens a page that plays the content, the style and the result side by "
      "side.</p>\n<table id=\"nmd-index\">\n<tr><th>#</th><th>pair</th><th>content</th>"
      "<th>style</th><th>result</th><th>predicted content</th><th>predicted style</th>"
      "<th>metrics</th><th>frames</th></tr>\n" +
      table + "</table>\n" + players + "</body>\n</html>\n";

  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError(cat(out_dir, ": cannot create the folder: ", ec.message()));
  for (const Page& p : pages) write_text((fs::path(out_dir) / p.file).string(), p.text);
  const std::string index_path = (fs::path(out_dir) / "index.html").string();
  write_text(index_path, index);
  return index_path;
}

std::string html_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char ch : s) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string escape_script_text(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char ch : s) {
    if (ch == '&')
      out += "&amp;";
    else if (ch == '<')
      out += "&lt;";
    else
      out += ch;
  }
  return out;
}

std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      case '<':
        out += "\\u003c";
        break;
      case '>':
        out += "\\u003e";
        break;
      case '&':
        out += "\\u0026";
        break;
      default:
        if (u < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", u);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

}  // namespace nmd::view
