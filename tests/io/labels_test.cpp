// Labels from a file (`nmd train --labels`): any file names, the labels and
// splits the file gives, and every error naming its row or file: a file with
// no row, a row with no file, an unknown split, two skeletons in one set (the
// differing joints named), a content or style with too few takes to split.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "io/scratch.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"

namespace fs = std::filesystem;
using namespace nmd::io;
using Catch::Matchers::Contains;

namespace {

std::string xia(const std::string& stem) {
  const char* env = std::getenv("NMD_TEST_DATA");
  return std::string(env && *env ? env : NMD_DEFAULT_DATA_DIR) + "/xia-test/" + stem + ".bvh";
}

// A folder of four Xia clips under names no built-in pattern reads (kicks
// long enough for a window of 32 frames at 30 fps).
std::string own_folder(const std::string& name) {
  const std::string d = nmd::test::scratch_dir("labels_" + name);
  fs::copy_file(xia("angry_01_000"), d + "/clip-a.bvh");
  fs::copy_file(xia("angry_22_000"), d + "/clip-b.bvh");
  fs::copy_file(xia("strutting_01_000"), d + "/clip-c.bvh");
  fs::copy_file(xia("strutting_22_000"), d + "/clip-d.bvh");  // 129 frames: 33 at 30 fps
  return d;
}

std::string write(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string p = dir + "/" + name;
  std::ofstream(p) << text;
  return p;
}

DatasetOptions with_labels(const std::string& path) {
  DatasetOptions o;
  o.use_cache = false;
  o.labels = read_label_table(path);
  return o;
}

const char* kLabels =
    "file,content,style,split\n"
    "clip-a.bvh,stroll,furious,train\n"
    "clip-b,strike,furious,train\n"  // .bvh optional
    "clip-c.bvh,stroll,haughty,train\n"
    "clip-d.bvh,strike,haughty,validation\n";

}  // namespace

TEST_CASE("labels file: any file names, labels and splits from the file",
          "[io][dataset][labels][real]") {
  const std::string dir = own_folder("ok");
  const std::string csv = write(nmd::test::scratch_dir("labels_ok_csv"), "labels.csv", kLabels);
  const Dataset d = Dataset::build(dir, labels_data_set(), with_labels(csv));
  CHECK(d.styles() == std::vector<std::string>{"furious", "haughty"});
  CHECK(d.contents() == std::vector<std::string>{"strike", "stroll"});
  REQUIRE(d.sources().size() == 4);
  for (const DatasetTake& t : d.takes()) {
    INFO(t.name);
    CHECK(t.split == (t.name == "clip-d" ? Split::Validation : Split::Train));
    CHECK(d.contents()[static_cast<std::size_t>(t.content)] ==
          (t.name == "clip-a" || t.name == "clip-c" ? "stroll" : "strike"));
  }
  // 120 fps files resampled to the model's 30 fps.
  CHECK(d.sources()[0].fps == Approx(120).epsilon(1e-3));  // Frame Time: 0.008333
  CHECK(d.takes()[0].frames < d.sources()[0].frames / 3);
  CHECK_FALSE(d.window_ids(Split::Validation).empty());
}

TEST_CASE("labels file: errors name the row or the file", "[io][dataset][labels][real]") {
  const std::string csv_dir = nmd::test::scratch_dir("labels_err_csv");
  SECTION("a file with no row") {
    const std::string dir = own_folder("extra");
    fs::copy_file(xia("old_01_000"), dir + "/clip-e.bvh");
    const std::string csv = write(csv_dir, "labels.csv", kLabels);
    REQUIRE_THROWS_WITH(Dataset::build(dir, labels_data_set(), with_labels(csv)),
                        Contains("labels.csv: no row for the file") && Contains("clip-e.bvh"));
  }
  SECTION("a row with no file") {
    const std::string dir = own_folder("missing");
    const std::string csv =
        write(csv_dir, "labels.csv", std::string(kLabels) + "clip-x.bvh,stroll,furious,train\n");
    REQUIRE_THROWS_WITH(Dataset::build(dir, labels_data_set(), with_labels(csv)),
                        Contains("labels.csv:6: the file 'clip-x.bvh' is not in"));
  }
  SECTION("an unknown split, a repeated file, a missing column") {
    CHECK_THROWS_WITH(read_label_table(write(csv_dir, "labels.csv",
                                             "file,content,style,split\nclip-a.bvh,a,b,dev\n")),
                      Contains("labels.csv:2: unknown split 'dev'"));
    CHECK_THROWS_WITH(
        read_label_table(write(csv_dir, "labels.csv", "file,content,style\na.bvh,x,y\na,x,z\n")),
        Contains("labels.csv:3: the file 'a' has a row already (line 2)"));
    CHECK_THROWS_WITH(
        read_label_table(write(csv_dir, "labels.csv", "file,style\na.bvh,x\n")),
        Contains("labels.csv:1: expected a header with the columns file,content,style"));
    CHECK_THROWS_WITH(
        read_label_table(write(csv_dir, "labels.csv", "file,content,style\na.bvh,x\n")),
        Contains("labels.csv:2: expected 3 columns, got 2"));
  }
  SECTION("two skeletons in one set: the differing joints named") {
    const std::string dir = own_folder("skeletons");
    std::ifstream in(xia("old_01_000"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find("JOINT LeftFoot");
    REQUIRE(at != std::string::npos);
    text.replace(at, 14, "JOINT LeftAnkle");
    write(dir, "clip-e.bvh", text);
    const std::string csv =
        write(csv_dir, "labels.csv", std::string(kLabels) + "clip-e.bvh,stroll,haughty,train\n");
    REQUIRE_THROWS_WITH(
        Dataset::build(dir, labels_data_set(), with_labels(csv)),
        Contains("clip-e.bvh: skeleton") && Contains("is 'LeftAnkle' here, 'LeftFoot' there"));
  }
  SECTION("a content or style with too few takes to split") {
    const std::string dir = own_folder("few");
    // No split column: each style has 2 takes, too few for train, validation and test.
    const std::string csv = write(csv_dir, "labels.csv",
                                  "file,content,style\nclip-a.bvh,stroll,furious\n"
                                  "clip-b.bvh,strike,furious\nclip-c.bvh,stroll,haughty\n"
                                  "clip-d.bvh,strike,haughty\n");
    REQUIRE_THROWS_WITH(
        Dataset::build(dir, labels_data_set(), with_labels(csv)),
        Contains("labels.csv: the content 'strike' has 2 takes, too few to split into train, "
                 "validation, test (at least 3"));
    // Without held-out splits the same file trains.
    DatasetOptions o = with_labels(csv);
    o.splits.validation = 0;
    o.splits.test = 0;
    CHECK(Dataset::build(dir, labels_data_set(), o).takes().size() == 8);
    // A split column that leaves a style no training take.
    const std::string none =
        write(csv_dir, "labels.csv",
              "file,content,style,split\nclip-a.bvh,stroll,furious,train\n"
              "clip-b.bvh,strike,furious,train\nclip-c.bvh,stroll,haughty,test\n"
              "clip-d.bvh,strike,haughty,validation\n");
    REQUIRE_THROWS_WITH(Dataset::build(dir, labels_data_set(), with_labels(none)),
                        Contains("the style 'haughty' has 2 takes and none in the train split"));
  }
}
