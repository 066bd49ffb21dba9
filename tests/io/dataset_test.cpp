// The data set builder: labels from file names, splits by take, window steps
// and rebalancing on synthetic inputs; then whole builds on real data (Xia
// clips, Bandai-Namco set 1 extracted by the test, set 2 when extracted), the
// batch layout, the statistics, the cache, and broken inputs.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "io/scratch.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"

namespace fs = std::filesystem;
using nmd::Index;
using namespace nmd::io;
using Catch::Matchers::Contains;

namespace {

std::string data_dir() {
  const char* env = std::getenv("NMD_TEST_DATA");
  return env && *env ? env : NMD_DEFAULT_DATA_DIR;
}

std::string scratch(const std::string& name) {
  return nmd::test::scratch_dir(name);
}

// Bandai-Namco set 1 (174 takes, 7 MB archive) extracted once per process.
std::string bandai1_dir() {
  static const std::string dir = [] {
    const std::string d = scratch("bandai1");
    const std::string cmd = "tar -xJf '" + data_dir() + "/bandai-namco-1.tar.xz' -C '" + d + "'";
    REQUIRE(std::system(cmd.c_str()) == 0);
    return d + "/bandai-namco-1/data";
  }();
  return dir;
}

DatasetOptions no_cache() {
  DatasetOptions o;
  o.use_cache = false;
  return o;
}

}  // namespace

TEST_CASE("take labels come from file names", "[io][dataset]") {
  std::string why;
  auto b = parse_take_name("dataset-2_walk-turn-left_masculine_007", LabelPattern::BandaiNamco,
                           true, &why);
  REQUIRE(b);
  REQUIRE(b->content == "walk-turn-left");
  REQUIRE(b->style == "masculine");
  REQUIRE(b->take == "007");
  REQUIRE_FALSE(parse_take_name("dataset-2_walk_masculine", LabelPattern::BandaiNamco, true, &why));
  REQUIRE_THAT(why, Contains("dataset-N_{content}_{style}_{take}"));
  REQUIRE_FALSE(parse_take_name("set-2_walk_normal_001", LabelPattern::BandaiNamco, true, &why));
  REQUIRE_FALSE(parse_take_name("dataset-2_walk_normal_x1", LabelPattern::BandaiNamco, true, &why));
  REQUIRE_THAT(why, Contains("not a number"));

  auto x = parse_take_name("angry_01_000", LabelPattern::Xia, true, &why);
  REQUIRE(x);
  REQUIRE(x->style == "angry");
  REQUIRE(x->content == "walk");
  REQUIRE(parse_take_name("old_13_002", LabelPattern::Xia, true, &why)->content ==
          "walk");  // merged
  REQUIRE(parse_take_name("old_13_002", LabelPattern::Xia, false, &why)->content == "run");
  REQUIRE(parse_take_name("old_22_000", LabelPattern::Xia, true, &why)->content == "kick");
  REQUIRE(parse_take_name("old_17_000", LabelPattern::Xia, true, &why)->content == "jump");
  REQUIRE(parse_take_name("old_18_000", LabelPattern::Xia, true, &why)->content == "punch");
  REQUIRE_FALSE(parse_take_name("old_25_000", LabelPattern::Xia, true, &why));
  REQUIRE_THAT(why, Contains("transition"));
  REQUIRE_FALSE(parse_take_name("old_29_000", LabelPattern::Xia, true, &why));
  REQUIRE_THAT(why, Contains("outside 1-28"));
  REQUIRE_FALSE(parse_take_name("old_00_000", LabelPattern::Xia, true, &why));
}

TEST_CASE("splits are by take, stratified per cell, seeded", "[io][dataset][split]") {
  // 3 styles x 4 contents with 1, 10 or 35 takes per cell.
  std::vector<int> style, content;
  const int sizes[] = {1, 10, 35};
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 4; ++c)
      for (int k = 0; k < sizes[(s + c) % 3]; ++k) style.push_back(s), content.push_back(c);
  SplitOptions o;
  o.validation = 0.1;
  o.test = 0.2;
  o.seed = 5;
  const std::vector<Split> a = split_takes(style, content, o);
  REQUIRE(a.size() == style.size());
  REQUIRE(split_takes(style, content, o) == a);  // deterministic
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 4; ++c) {
      int n = 0, val = 0, test = 0;
      for (std::size_t i = 0; i < a.size(); ++i) {
        if (style[i] != s || content[i] != c) continue;
        ++n;
        val += a[i] == Split::Validation;
        test += a[i] == Split::Test;
      }
      const int expect_test = n == 1 ? 0 : static_cast<int>(std::llround(n * 0.2));
      const int expect_val = n == 1 ? 0 : static_cast<int>(std::llround(n * 0.1));
      CAPTURE(s, c, n);
      REQUIRE(test == expect_test);
      REQUIRE(val == expect_val);
    }
  o.seed = 6;
  REQUIRE(split_takes(style, content, o) != a);

  // A cell's split does not depend on the other cells.
  std::vector<int> style2(style.begin(), style.begin() + 46),
      content2(content.begin(), content.begin() + 46);
  o.seed = 5;
  const std::vector<Split> b = split_takes(style2, content2, o);
  REQUIRE(std::equal(b.begin(), b.end(), a.begin()));

  o.validation = 0.6;
  o.test = 0.5;
  REQUIRE_THROWS_AS(split_takes(style, content, o), nmd::ValueError);
}

TEST_CASE("windows of T frames with step 8, step 4 for rare contents", "[io][dataset][windows]") {
  REQUIRE(window_starts(31, 32, 8).empty());
  REQUIRE(window_starts(32, 32, 8) == std::vector<Index>{0});
  REQUIRE(window_starts(55, 32, 8) == std::vector<Index>{0, 8, 16});
  REQUIRE(window_starts(56, 32, 8) == std::vector<Index>{0, 8, 16, 24});
  REQUIRE(window_starts(40, 32, 4) == std::vector<Index>{0, 4, 8});
  REQUIRE_THROWS_AS(window_starts(40, 32, 0), nmd::ValueError);

  // Content 0: 3 takes of 72 frames = 3 x 6 windows = 18; content 1: one take of
  // 40 frames = 2 windows; content 2: 2 takes of 96 = 2 x 9 = 18. The average
  // over present contents is 38/3 (content 3 has no takes), so content 1 is rare.
  const std::vector<Index> frames = {72, 72, 72, 40, 96, 96};
  const std::vector<int> content = {0, 0, 0, 1, 2, 2};
  WindowOptions w;
  REQUIRE(content_steps(frames, content, 4, w) == std::vector<int>{8, 4, 8, 8});
  // Equal counts: nobody is below the average.
  REQUIRE(content_steps({72, 72}, {0, 1}, 2, w) == std::vector<int>{8, 8});
  REQUIRE_THROWS_AS(content_steps({72}, {3}, 2, w), nmd::ValueError);
}

TEST_CASE("data location: option, then NMD_DATA, then beside the checkout", "[io][data_path]") {
  ::setenv("NMD_DATA", "/from/env", 1);
  REQUIRE(resolve_data_dir("/from/option") == "/from/option");
  REQUIRE(resolve_data_dir("") == "/from/env");
  ::unsetenv("NMD_DATA");
  REQUIRE(fs::path(resolve_data_dir("")) ==
          (fs::path(repo_data_dir()).parent_path().parent_path() / "shared" / "data"));
  REQUIRE(data_set_by_key("xia").folder == "xia-test");
  REQUIRE_THROWS_AS(data_set_by_key("cmu"), nmd::UsageError);

  REQUIRE(find_set_dir(data_dir(), data_set_by_key("xia")) ==
          fs::path(data_dir() + "/xia-test").lexically_normal().string());
  const std::string empty = scratch("empty");
  std::ofstream(empty + "/bandai-namco-2.tar.xz") << "x";
  // With nothing extracted anywhere this names the archive; when the checkout's
  // data/ holds the set, it is found there.
  try {
    const std::string found = find_set_dir(empty, data_set_by_key("bandai2"));
    REQUIRE(found == (fs::path(repo_data_dir()) / "bandai-namco-2" / "data").string());
  } catch (const nmd::IoError& e) {
    REQUIRE_THAT(e.what(), Contains("run tools/extract-data.sh"));
  }
  REQUIRE_THROWS_WITH(find_set_dir(empty + "/missing", data_set_by_key("xia")),
                      Contains("does not exist"));
  REQUIRE(list_bvh_files(data_dir() + "/xia-test").size() == 17);
}

TEST_CASE("Xia clips: 30 fps, mirrored, labelled, split by take, batches", "[io][dataset][real]") {
  DatasetOptions o = no_cache();
  const Dataset d = Dataset::build(data_dir() + "/xia-test", data_set_by_key("xia"), o);
  // 5 kicks are under 128 frames at 120 fps: fewer than 32 at 30 fps.
  REQUIRE(d.sources().size() == 12);
  REQUIRE(d.skipped().size() == 5);
  for (const SkippedFile& s : d.skipped()) {
    REQUIRE_THAT(s.file, Contains("_22_"));
    REQUIRE_THAT(s.reason, Contains("fewer than a window of 32"));
  }
  REQUIRE(d.takes().size() == 24);  // and their mirrors
  REQUIRE(d.styles().size() == 8);
  REQUIRE(d.contents() == std::vector<std::string>{"kick", "walk"});
  for (const SourceInfo& s : d.sources())
    REQUIRE(s.fps == Approx(120.0).epsilon(1e-4));  // Frame Time 0.008333
  REQUIRE(d.dim() == 4 * static_cast<Index>(d.layout().rotating.size()));
  REQUIRE(d.layout().rotating.size() <
          static_cast<std::size_t>(d.skeleton().num_joints()));  // static joints dropped

  // Each take at 30 fps: every 4th of the source frames.
  for (const DatasetTake& t : d.takes()) {
    const Index src = d.sources()[static_cast<std::size_t>(t.source)].frames;
    REQUIRE(t.frames == (src - 1) / 4 + 1);
  }
  // A mirror shares its source's take id, split and style; windows cover each take.
  for (const DatasetTake& t : d.takes()) {
    const DatasetTake& src = d.takes()[static_cast<std::size_t>(t.source)];
    REQUIRE_FALSE(src.mirrored);
    REQUIRE(t.split == src.split);
    REQUIRE(t.style == src.style);
  }
  std::set<int> train, other;
  for (std::size_t i = 0; i < d.windows().size(); ++i) {
    const WindowLabel l = d.label(static_cast<Index>(i));
    (d.takes()[static_cast<std::size_t>(d.windows()[i].take)].split == Split::Train ? train : other)
        .insert(l.take);
  }
  for (int t : other) REQUIRE(train.count(t) == 0);  // no take on both sides

  // Batch layout: window b's step t in column t*B + b, equal to window(b).
  const std::vector<Index> ids = {0, 5, 9};
  const nmd::Matrix batch = d.batch(ids);
  REQUIRE(batch.rows() == d.dim());
  REQUIRE(batch.cols() == 32 * 3);
  for (Index b = 0; b < 3; ++b) {
    const nmd::Matrix w = d.window(ids[static_cast<std::size_t>(b)]);
    for (Index t = 0; t < 32; ++t) REQUIRE(batch.col(t * 3 + b) == w.col(t));
  }
  // Unnormalised windows are unit quaternions.
  const nmd::Matrix raw = d.window(3, false);
  for (Index k = 0; k < d.dim() / 4; ++k)
    REQUIRE(raw.block(4 * k, 0, 4, 1).norm() == Approx(1.0).epsilon(1e-5));

  // Statistics: over the training frames the z-scored features have mean 0
  // and std 1 on every channel whose std is above the floor.
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(d.dim()), sq = Eigen::VectorXd::Zero(d.dim());
  double n = 0;
  for (const DatasetTake& t : d.takes()) {
    if (t.split != Split::Train) continue;
    for (Index f = 0; f < t.frames; ++f) {
      const Eigen::VectorXd z =
          ((d.frames().col(t.first_frame + f).cast<double>() - d.mean().cast<double>()).array() /
           d.stddev().cast<double>().array())
              .matrix();
      sum += z;
      sq += z.cwiseAbs2();
      n += 1;
    }
  }
  for (Index c = 0; c < d.dim(); ++c) {
    CAPTURE(c);
    REQUIRE(sum(c) / n == Approx(0.0).margin(1e-3));
    if (d.stddev()(c) > 1e-3) REQUIRE(std::sqrt(sq(c) / n) == Approx(1.0).epsilon(1e-3));
  }
}

TEST_CASE("the feature cache is keyed by the inputs and reloads the same set",
          "[io][dataset][cache]") {
  const std::string dir = scratch("cache_src");
  for (const char* f : {"angry_01_000.bvh", "angry_22_000.bvh", "proud_01_000.bvh"})
    fs::copy_file(data_dir() + "/xia-test/" + f, dir + "/" + f);
  DatasetOptions o;
  o.cache_dir = scratch("cache");
  const Dataset a = Dataset::build(dir, data_set_by_key("xia"), o);
  REQUIRE_FALSE(a.loaded_from_cache());
  REQUIRE(fs::exists(a.cache_file()));
  const Dataset b = Dataset::build(dir, data_set_by_key("xia"), o);
  REQUIRE(b.loaded_from_cache());
  REQUIRE(b.cache_file() == a.cache_file());
  REQUIRE(b.frames() == a.frames());
  REQUIRE(b.skeleton() == a.skeleton());
  REQUIRE(b.layout().rotating == a.layout().rotating);
  REQUIRE(b.layout().constant_columns == a.layout().constant_columns);
  REQUIRE(b.layout().constant_values == a.layout().constant_values);
  REQUIRE(b.layout().static_joints == a.layout().static_joints);
  REQUIRE(b.layout().root == a.layout().root);
  REQUIRE(b.styles() == a.styles());
  REQUIRE(b.windows().size() == a.windows().size());
  REQUIRE(b.mean() == a.mean());
  REQUIRE(b.sources()[1].file == a.sources()[1].file);

  // Another option or a changed file is another key.
  o.mirror = false;
  const Dataset c = Dataset::build(dir, data_set_by_key("xia"), o);
  REQUIRE_FALSE(c.loaded_from_cache());
  REQUIRE(c.takes().size() == 3);
  o.mirror = true;
  std::ofstream(dir + "/angry_22_000.bvh", std::ios::app) << "\n";
  REQUIRE_FALSE(Dataset::build(dir, data_set_by_key("xia"), o).loaded_from_cache());
  // A damaged cache file is rebuilt, not an error.
  const Dataset e = Dataset::build(dir, data_set_by_key("xia"), o);
  REQUIRE(e.loaded_from_cache());
  fs::resize_file(e.cache_file(), fs::file_size(e.cache_file()) / 2);
  const Dataset f = Dataset::build(dir, data_set_by_key("xia"), o);
  REQUIRE_FALSE(f.loaded_from_cache());
  REQUIRE(f.frames() == e.frames());
}

TEST_CASE("broken inputs: unreadable BVH, other skeletons, unmatched names", "[io][dataset]") {
  const std::string dir = scratch("broken");
  fs::copy_file(data_dir() + "/xia-test/angry_01_000.bvh", dir + "/angry_01_000.bvh");
  std::ofstream(dir + "/notes_about_it.bvh")
      << "HIERARCHY\n";  // 3 fields, not numbers: skipped by name
  {
    std::ifstream in(data_dir() + "/xia-test/old_22_000.bvh");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir + "/old_22_000.bvh") << text.substr(0, text.size() / 2);  // truncated
  }
  REQUIRE_THROWS_WITH(Dataset::build(dir, data_set_by_key("xia"), no_cache()),
                      Contains("old_22_000.bvh"));
  fs::remove(dir + "/old_22_000.bvh");
  const Dataset d = Dataset::build(dir, data_set_by_key("xia"), no_cache());
  REQUIRE(d.skipped().size() == 1);
  REQUIRE_THAT(d.skipped()[0].file, Contains("notes_about_it.bvh"));

  // A Bandai-Namco file among Xia-named files: a different skeleton.
  fs::copy_file(bandai1_dir() + "/dataset-1_walk_normal_001.bvh", dir + "/normal_01_009.bvh");
  REQUIRE_THROWS_WITH(
      Dataset::build(dir, data_set_by_key("xia"), no_cache()),
      Contains("normal_01_009.bvh: skeleton (joint names, parents or channels) differs"));
  REQUIRE_THROWS_AS(Dataset::build(scratch("nothing"), data_set_by_key("xia"), no_cache()),
                    nmd::IoError);
}

TEST_CASE("Bandai-Namco set 1: short takes skipped, mirrored contents", "[io][dataset][real]") {
  const Dataset d = Dataset::build(bandai1_dir(), data_set_by_key("bandai1"), no_cache());
  REQUIRE(d.sources().size() + d.skipped().size() == list_bvh_files(bandai1_dir()).size());
  REQUIRE_FALSE(d.skipped().empty());  // the README: several run/dash takes are 20-31 frames
  for (const SkippedFile& s : d.skipped())
    REQUIRE_THAT(s.reason, Contains("fewer than a window of 32"));
  REQUIRE(d.styles().size() == 15);
  REQUIRE(d.skeleton().num_joints() == 22);
  REQUIRE(d.layout().rotating.size() == 21);  // joint_Root never moves
  // walk-left mirrored is walk-right, with the same style.
  const int left = d.content_id("walk-left"), right = d.content_id("walk-right");
  REQUIRE(left >= 0);
  REQUIRE(right >= 0);
  for (const DatasetTake& t : d.takes()) {
    const DatasetTake& src = d.takes()[static_cast<std::size_t>(t.source)];
    if (t.mirrored && src.content == left) REQUIRE(t.content == right);
    if (t.mirrored && d.contents()[static_cast<std::size_t>(src.content)] == "bow")
      REQUIRE(t.content == src.content);
  }
}

TEST_CASE("Bandai-Namco set 2 as extracted by tools/extract-data.sh", "[io][dataset][real][slow]") {
  const std::string dir = repo_data_dir() + "/bandai-namco-2/data";
  if (!fs::exists(dir)) {
    WARN("bandai-namco-2 not extracted in " << dir << " (run tools/extract-data.sh); skipped");
    return;
  }
  DatasetOptions o;
  o.cache_dir = scratch("bandai2_cache");
  const Dataset d = Dataset::build(dir, data_set_by_key("bandai2"), o);
  REQUIRE(d.sources().size() + d.skipped().size() == 2471);
  REQUIRE(d.skipped().size() == 2);  // the README's two takes under 32 frames
  REQUIRE(d.styles().size() == 7);
  REQUIRE(d.contents().size() == 10);
  REQUIRE(d.dim() == 84);
  const Dataset again = Dataset::build(dir, data_set_by_key("bandai2"), o);
  REQUIRE(again.loaded_from_cache());
  REQUIRE(again.frames() == d.frames());
}
