// The pairs CSV of `nmd transfer --pairs` and `nmd view --index`.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "io/xia_model_data.hpp"
#include "nmd/transfer/pairs.hpp"

namespace {

namespace fs = std::filesystem;

std::string csv_file(const std::string& name, const std::string& text) {
  const std::string p = nmd::test::scratch_path("nmd_pairs_test", name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

}  // namespace

TEST_CASE("the pairs CSV: header in any order, comments, relative inputs", "[transfer][pairs]") {
  const std::string csv = csv_file("pairs.csv",
                                   "\xEF\xBB\xBF# comment\nstyle, content "
                                   ",out\ns.bvh,/abs/c.bvh,o.bvh\n\nx/s2.bvh,c2.bvh,d/o2.bvh\n");
  const std::vector<nmd::PairFiles> rows = nmd::read_pairs_csv(csv, "results");
  REQUIRE(rows.size() == 2);
  const fs::path dir = fs::path(csv).parent_path();
  CHECK(rows[0].content == "/abs/c.bvh");
  CHECK(rows[0].style == (dir / "s.bvh").string());
  CHECK(rows[0].out == (fs::path("results") / "o.bvh").string());
  CHECK(rows[1].out == (fs::path("results") / "d/o2.bvh").string());
}

TEST_CASE("the pairs CSV: errors name the file and line", "[transfer][pairs]") {
  using nmd::read_pairs_csv;
  CHECK_THROWS_WITH(read_pairs_csv(csv_file("bad.csv", "content,style\na,b\n"), "r"),
                    Catch::Contains("bad.csv:1") && Catch::Contains("content,style,out"));
  CHECK_THROWS_WITH(read_pairs_csv(csv_file("short.csv", "content,style,out\na,b\n"), "r"),
                    Catch::Contains("short.csv:2") && Catch::Contains("expected 3 columns"));
  CHECK_THROWS_WITH(read_pairs_csv(csv_file("up.csv", "content,style,out\na,b,../../x.bvh\n"), "r"),
                    Catch::Contains("up.csv:2") && Catch::Contains("inside the output folder"));
  CHECK_THROWS_WITH(read_pairs_csv(csv_file("abs.csv", "content,style,out\na,b,/tmp/x.bvh\n"), "r"),
                    Catch::Contains("abs.csv:2") && Catch::Contains("inside the output folder"));
  const std::string self = csv_file("self.csv", "content,style,out\na.bvh,b.bvh,a.bvh\n");
  CHECK_THROWS_WITH(read_pairs_csv(self, fs::path(self).parent_path().string()),
                    Catch::Contains("self.csv:2") && Catch::Contains("one of the pair's inputs"));
  CHECK_THROWS_WITH(read_pairs_csv(csv_file("empty.csv", "content,style,out\n# none\n"), "r"),
                    Catch::Contains("no pairs"));
  CHECK_THROWS_WITH(read_pairs_csv(fs::temp_directory_path().string(), "r"),
                    Catch::Contains("directory"));
}

TEST_CASE("the pairs CSV: quoted cells, and malformed quoting with its line", "[transfer][pairs]") {
  using nmd::parse_pairs_csv;
  const std::vector<nmd::PairFiles> rows =
      parse_pairs_csv("\"content\",style,out\n\"a, b.bvh\",\"say \"\"hi\"\".bvh\" , \" o.bvh\"\n",
                      "q.csv", "in", "r");
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].content == (fs::path("in") / "a, b.bvh").string());
  CHECK(rows[0].style == (fs::path("in") / "say \"hi\".bvh").string());
  CHECK(rows[0].out == (fs::path("r") / " o.bvh").string());  // quoted: kept as written
  CHECK_THROWS_WITH(parse_pairs_csv("content,style,out\n\n\"a,b,c\n", "q.csv", "in", "r"),
                    Catch::Contains("q.csv:3: a quote opened at column 1 does not close"));
  CHECK_THROWS_WITH(parse_pairs_csv("content,style,out\n\"a\"x,b,c\n", "q.csv", "in", "r"),
                    Catch::Contains("q.csv:2: text after a closing quote"));
  CHECK_THROWS_WITH(parse_pairs_csv("content,style,out\na\"x,b,c\n", "q.csv", "in", "r"),
                    Catch::Contains("q.csv:2: a quote inside an unquoted cell"));
  CHECK_THROWS_WITH(
      parse_pairs_csv(std::string("content,style,out\na,b,c\0d\n", 26), "q.csv", "in", "r"),
      Catch::Contains("q.csv:2: a path with a control character"));
}
