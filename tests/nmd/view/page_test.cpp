// Tests of nmd::view: labels from file names, the escaping of everything that
// goes into the page, refusal of a BVH that does not parse (nothing written),
// the bundle lookup, and the index page with its per-pair pages. A stand-in
// bundle is used here; the real one is exercised in a browser by browser_test.py.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "nmd/core/error.hpp"
#include "nmd/view/page.hpp"

namespace fs = std::filesystem;
using namespace nmd::view;

namespace {

// A tiny BVH with a root and one joint; `joint` names the second joint.
std::string bvh_text(const std::string& joint = "Foot_L", int frames = 3) {
  std::ostringstream s;
  s << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition "
       "Zrotation Xrotation Yrotation\n  JOINT "
    << joint
    << "\n  {\n    OFFSET 0 -80 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
       "    End Site\n    {\n      OFFSET 0 -10 0\n    }\n  }\n}\nMOTION\nFrames: "
    << frames << "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) s << f << " 90 0 0 0 0 0 0 " << f << "\n";
  return s.str();
}

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path =
        fs::temp_directory_path() / ("nmd_view_test_" + name + "_" + std::to_string(std::rand()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
};

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

// Reverses escape_script_text, as viewer.js does.
std::string unescape_block(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.compare(i, 4, "&lt;") == 0) {
      out += '<';
      i += 3;
    } else if (s.compare(i, 5, "&amp;") == 0) {
      out += '&';
      i += 4;
    } else {
      out += s[i];
    }
  }
  return out;
}

}  // namespace

TEST_CASE("labels come from Bandai-Namco file names only", "[view][labels]") {
  const auto a = labels_from_file_name("dataset-2_walk_elderly_001.bvh");
  REQUIRE(a);
  CHECK(a->content == "walk");
  CHECK(a->style == "elderly");
  const auto b = labels_from_file_name("dataset-1_raise-up-both-hands_active_012.BVH");
  REQUIRE(b);
  CHECK(b->content == "raise-up-both-hands");
  CHECK(b->style == "active");
  CHECK_FALSE(labels_from_file_name("walk_normal_as_elderly.bvh"));
  CHECK_FALSE(labels_from_file_name("dataset-2_walk_elderly.bvh"));
  CHECK_FALSE(labels_from_file_name("dataset-x_walk_elderly_001.bvh"));
  CHECK_FALSE(labels_from_file_name("dataset-2_walk_elderly_001.json"));
  CHECK_FALSE(labels_from_file_name("dataset-2_walk_elderly_0a1.bvh"));
}

TEST_CASE("escaping for HTML, script text and JSON", "[view][escape]") {
  CHECK(html_escape("a<b>&\"'") == "a&lt;b&gt;&amp;&quot;&#39;");
  CHECK(escape_script_text("x</script><!--&lt;") == "x&lt;/script>&lt;!--&amp;lt;");
  CHECK(unescape_block(escape_script_text("x</script><!--&lt;&amp;")) == "x</script><!--&lt;&amp;");
  CHECK(json_string("a\"b\\c\n</script>&") == "\"a\\\"b\\\\c\\n\\u003c/script\\u003e\\u0026\"");
  CHECK(json_string(std::string("\x01", 1)) == "\"\\u0001\"");
}

TEST_CASE("a viewer page embeds every clip so that nothing can close its script", "[view][page]") {
  TempDir dir("page");
  // A joint name and a file name that try to end the script block and the page.
  const std::string evil = "</script><script>alert(1)</script><!--";
  const std::string text = bvh_text(evil, 4);
  const std::string a = dir.file("dataset-2_walk_elderly_001.bvh", bvh_text());
  const std::string b = dir.file("x<!--<script>&'.bvh", text);
  const std::string bundle = dir.file("bundle.js", "window.nmdBundle = '</SCRIPT>';\n");
  PageOptions options;
  options.title = "t</title><b>";
  options.bundle_path = bundle;
  const std::string page = render_viewer_page({{a, "content", ""}, {b, "result", ""}}, options);

  // Five script blocks (data, two clips, bundle): exactly five closing tags.
  CHECK(count(page, "<script") == 4);
  CHECK(count(page, "</script>") == 4);
  CHECK(count(page, "<!--") == 1);  // the template's own comment, at the top
  CHECK(page.find("data-name=\"x&lt;!--&lt;script&gt;&amp;&#39;.bvh\"") != std::string::npos);
  CHECK(page.find("\"name\":\"x\\u003c!--\\u003cscript\\u003e\\u0026'.bvh\"") != std::string::npos);
  CHECK(page.find("</SCRIPT>") == std::string::npos);
  CHECK(page.find("window.nmdBundle = '<\\/SCRIPT>'") != std::string::npos);
  CHECK(page.find("<title>t&lt;/title&gt;&lt;b&gt;</title>") != std::string::npos);
  // The second clip's block gives back the file's exact text.
  const std::string open = "<script type=\"text/plain\" id=\"nmd-bvh-1\"";
  const std::size_t at = page.find(open);
  REQUIRE(at != std::string::npos);
  const std::size_t body = page.find('>', at) + 1;
  const std::size_t end = page.find("</script>", body);
  CHECK(unescape_block(page.substr(body, end - body)) == text);
  // The clips' description: labels from the Bandai-Namco name, counts from the parser.
  CHECK(page.find("\"labels\":{\"content\":\"walk\",\"style\":\"elderly\"}") != std::string::npos);
  CHECK(page.find("\"joints\":2,\"frames\":4") != std::string::npos);
  CHECK(page.find("\"position_channels\":[\"xyz\",\"\"]") != std::string::npos);
}

TEST_CASE("a BVH that does not parse is refused with its file and line, nothing written",
          "[view][refuse]") {
  TempDir dir("refuse");
  const std::string good = dir.file("good.bvh", bvh_text());
  std::string broken = bvh_text();
  const std::size_t at = broken.find("Frame Time");
  broken.replace(at, 10, "Frame Tme");
  const long line = 1 + std::count(broken.begin(), broken.begin() + static_cast<long>(at), '\n');
  const std::string bad = dir.file("bad.bvh", broken);
  const std::string bundle = dir.file("bundle.js", "1;\n");
  const std::string out = (dir.path / "page.html").string();
  PageOptions options;
  options.bundle_path = bundle;
  try {
    write_viewer_page(out, {{good, "content", ""}, {bad, "style", ""}}, options);
    FAIL("a broken BVH was accepted");
  } catch (const nmd::IoError& e) {
    CHECK_THAT(e.what(), Catch::Contains(bad + ":" + std::to_string(line) + ":"));
  }
  CHECK_FALSE(fs::exists(out));
  CHECK_THROWS_AS(write_viewer_page(out, {{(dir.path / "none.bvh").string(), "", ""}}, options),
                  nmd::IoError);
  CHECK_THROWS_AS(write_viewer_page(out, {}, options), nmd::ValueError);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("a missing bundle is a clear error, and the default honours NMD_VIEWER_BUNDLE",
          "[view][bundle]") {
  TempDir dir("bundle");
  const std::string clip = dir.file("a.bvh", bvh_text());
  PageOptions options;
  options.bundle_path = (dir.path / "missing.js").string();
  try {
    render_viewer_page({{clip, "", ""}}, options);
    FAIL("a missing bundle was accepted");
  } catch (const nmd::IoError& e) {
    CHECK_THAT(e.what(), Catch::Contains("missing.js") && Catch::Contains("viewer bundle"));
  }
  const std::string bundle = dir.file("b.js", "2;\n");
  ::setenv("NMD_VIEWER_BUNDLE", bundle.c_str(), 1);
  CHECK(default_bundle_path() == bundle);
  CHECK(render_viewer_page({{clip, "", ""}}, PageOptions{}).find("<script>2;\n</script>") !=
        std::string::npos);
  ::unsetenv("NMD_VIEWER_BUNDLE");
  CHECK(default_bundle_path() != bundle);
}

TEST_CASE("the index page links a viewer page per pair written beside it", "[view][index]") {
  TempDir dir("index");
  const std::string c = dir.file("dataset-2_walk_normal_001.bvh", bvh_text("Toes_L", 5));
  const std::string s = dir.file("dataset-2_run_elderly_002.bvh", bvh_text("Toes_L", 7));
  const std::string r = dir.file("walk<as>elderly.bvh", bvh_text("Toes_L", 5));
  const std::string bundle = dir.file("b.js", "3;\n");
  const fs::path out = dir.path / "pages";
  IndexRow row{c, s, r, "walk", "elderly", {{"content p", 0.875}, {"style p", 0.5}}, ""};
  IndexRow second = row;
  second.name = "second & last";
  IndexOptions options;
  options.bundle_path = bundle;
  options.embedded_players = 1;
  const std::string index = write_index_page(out.string(), {row, second}, options);
  CHECK(index == (out / "index.html").string());
  const std::string html = read(index);
  const std::string first_page = "view-001-walk_as_elderly.html";
  const std::string second_page = "view-002-second___last.html";
  REQUIRE(fs::exists(out / first_page));
  REQUIRE(fs::exists(out / second_page));
  CHECK(count(html, "<a href=\"" + first_page + "\">walk&lt;as&gt;elderly</a>") == 2);
  CHECK(count(html, "<a href=\"" + second_page + "\">second &amp; last</a>") == 1);
  CHECK(count(html, "<iframe") == 1);  // embedded_players
  CHECK(html.find("content p 0.875, style p 0.5") != std::string::npos);
  CHECK(html.find("<td>5 / 7 / 5</td>") != std::string::npos);
  // Each pair's page plays the three clips with their roles.
  const std::string page = read((out / first_page).string());
  CHECK(count(page, "<script type=\"text/plain\"") == 3);
  CHECK(page.find("\"role\":\"content\"") < page.find("\"role\":\"style\""));
  CHECK(page.find("\"role\":\"style\"") < page.find("\"role\":\"result\""));
}

TEST_CASE("the index refuses a bad row before writing any page", "[view][index][refuse]") {
  TempDir dir("index_bad");
  const std::string good = dir.file("a.bvh", bvh_text());
  const std::string bad = dir.file("b.bvh", "HIERARCHY\nROOT\n");
  const std::string bundle = dir.file("b.js", "4;\n");
  IndexOptions options;
  options.bundle_path = bundle;
  const fs::path out = dir.path / "pages";
  try {
    write_index_page(out.string(),
                     {{good, good, good, "", "", {}, "ok"}, {good, good, bad, "", "", {}, "bad"}},
                     options);
    FAIL("a broken BVH was accepted");
  } catch (const nmd::IoError& e) {
    CHECK_THAT(e.what(), Catch::Contains(bad + ":"));
  }
  CHECK_FALSE(fs::exists(out));
}
