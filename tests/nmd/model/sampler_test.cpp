// The batch sampler on synthetic labels: every batch is a full style x content
// grid, every triplet obeys its heterogeneity rule, partners are uniform, and a
// seed (or a saved state) reproduces the batches.
#include <catch2/catch.hpp>

#include <limits>
#include <map>
#include <set>
#include <utility>

#include "nmd/core/error.hpp"
#include "nmd/model/sampler.hpp"

namespace {

using nmd::BatchSampler;
using nmd::Index;

struct Labels {
  std::vector<int> styles, contents;
};

// 6 styles x 7 contents with uneven cells: cell (s, c) holds (s + 2c) % 5 windows,
// so some cells are empty and some have fewer windows than a batch cell needs.
Labels synthetic_labels() {
  Labels l;
  for (int s = 0; s < 6; ++s)
    for (int c = 0; c < 7; ++c)
      for (int i = 0; i < (s + 2 * c) % 5; ++i) {
        l.styles.push_back(s);
        l.contents.push_back(c);
      }
  return l;
}

nmd::NmdConfig grid_config(Index batch, Index gs, Index gc, Index k) {
  nmd::NmdConfig c;
  c.batch = batch;
  c.grid_styles = gs;
  c.grid_contents = gc;
  c.triplets = k;
  return c;
}

void check_triplet_rules(const nmd::Batch& b) {
  const auto& t = b.triplets;
  const auto bs = static_cast<Index>(b.windows.size());
  REQUIRE(t.batch == bs);
  for (const auto* v : {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg})
    REQUIRE(static_cast<Index>(v->size()) == t.k * bs);
  auto st = [&](int i) { return b.styles[static_cast<std::size_t>(i)]; };
  auto ct = [&](int i) { return b.contents[static_cast<std::size_t>(i)]; };
  for (Index k = 0; k < t.k; ++k)
    for (int a = 0; a < static_cast<int>(bs); ++a) {
      const auto at = static_cast<std::size_t>(k * bs + a);
      for (const int p : {t.sty_pos[at], t.sty_neg[at], t.cont_pos[at], t.cont_neg[at]}) {
        REQUIRE(p >= 0);
        REQUIRE(p < static_cast<int>(bs));
      }
      // L_sty: positive same style / other content, negative same content / other style.
      REQUIRE(st(t.sty_pos[at]) == st(a));
      REQUIRE(ct(t.sty_pos[at]) != ct(a));
      REQUIRE(ct(t.sty_neg[at]) == ct(a));
      REQUIRE(st(t.sty_neg[at]) != st(a));
      // L_cont: positive same content / other style, negative same style / other content.
      REQUIRE(ct(t.cont_pos[at]) == ct(a));
      REQUIRE(st(t.cont_pos[at]) != st(a));
      REQUIRE(st(t.cont_neg[at]) == st(a));
      REQUIRE(ct(t.cont_neg[at]) != ct(a));
    }
}

}  // namespace

TEST_CASE("every batch is a full grid of real windows with valid triplets", "[nmd][sampler]") {
  const Labels l = synthetic_labels();
  const Index gs = GENERATE(2, 3);
  const Index gc = GENERATE(2, 4);
  const Index per_cell = 2;
  BatchSampler sampler(l.styles, l.contents, grid_config(gs * gc * per_cell, gs, gc, 3), 11);
  for (int n = 0; n < 40; ++n) {
    const nmd::Batch b = sampler.next();
    REQUIRE(static_cast<Index>(b.windows.size()) == gs * gc * per_cell);
    std::map<std::pair<int, int>, std::vector<int>> cells;
    for (std::size_t i = 0; i < b.windows.size(); ++i) {
      const auto w = static_cast<std::size_t>(b.windows[i]);
      REQUIRE(w < l.styles.size());
      // The batch's labels are the windows' own labels.
      REQUIRE(b.styles[i] == l.styles[w]);
      REQUIRE(b.contents[i] == l.contents[w]);
      cells[{b.styles[i], b.contents[i]}].push_back(b.windows[i]);
    }
    std::set<int> styles, contents;
    for (const auto& [key, windows] : cells) {
      styles.insert(key.first);
      contents.insert(key.second);
      REQUIRE(static_cast<Index>(windows.size()) == per_cell);
      // Distinct windows whenever the cell has enough of them.
      const std::set<int> distinct(windows.begin(), windows.end());
      const int cell_size = (key.first + 2 * key.second) % 5;
      REQUIRE(static_cast<int>(distinct.size()) == std::min(per_cell, Index{cell_size}));
    }
    REQUIRE(static_cast<Index>(styles.size()) == gs);
    REQUIRE(static_cast<Index>(contents.size()) == gc);
    REQUIRE(static_cast<Index>(cells.size()) == gs * gc);  // the whole grid
    REQUIRE(b.triplets.contents == b.contents);  // the supervised contrastive loss's labels
    check_triplet_rules(b);
  }
}

TEST_CASE("the sampler is deterministic for a seed and resumes from its state", "[nmd][sampler]") {
  const Labels l = synthetic_labels();
  const auto cfg = grid_config(16, 2, 4, 4);
  BatchSampler a(l.styles, l.contents, cfg, 3), b(l.styles, l.contents, cfg, 3);
  BatchSampler other(l.styles, l.contents, cfg, 4);
  bool any_difference = false;
  for (int n = 0; n < 10; ++n) {
    const nmd::Batch x = a.next(), y = b.next(), z = other.next();
    REQUIRE(x.windows == y.windows);
    REQUIRE(x.triplets.sty_pos == y.triplets.sty_pos);
    REQUIRE(x.triplets.cont_neg == y.triplets.cont_neg);
    any_difference = any_difference || x.windows != z.windows;
  }
  REQUIRE(any_difference);

  const auto state = a.rng_state();
  const nmd::Batch after = a.next();
  BatchSampler resumed(l.styles, l.contents, cfg, 999);
  resumed.set_rng_state(state);
  const nmd::Batch again = resumed.next();
  REQUIRE(again.windows == after.windows);
  REQUIRE(again.triplets.sty_neg == after.triplets.sty_neg);
  REQUIRE(again.triplets.cont_pos == after.triplets.cont_pos);
}

TEST_CASE("partners are drawn uniformly among the valid batch members", "[nmd][sampler]") {
  // Anchor 0 is (style 0, content 0); same style / other content: members 2, 3, 4;
  // same content / other style: members 5 and 6 (members 7 to 9 give the others partners).
  const std::vector<int> styles = {0, 0, 0, 0, 0, 1, 2, 1, 1, 2};
  const std::vector<int> contents = {0, 0, 1, 2, 1, 0, 0, 1, 2, 1};
  nmd::Rng rng(5);
  std::map<int, int> pos_count, neg_count;
  const int draws = 3000;
  const Index k = 3;
  for (int n = 0; n < draws / static_cast<int>(k); ++n) {
    const nmd::Triplets t = nmd::draw_triplets(styles, contents, k, rng);
    for (Index kk = 0; kk < k; ++kk) {
      ++pos_count[t.sty_pos[static_cast<std::size_t>(kk * 10)]];
      ++neg_count[t.sty_neg[static_cast<std::size_t>(kk * 10)]];
    }
  }
  REQUIRE(pos_count.size() == 3);
  for (const int m : {2, 3, 4}) REQUIRE(std::abs(pos_count[m] - draws / 3) < draws / 15);
  REQUIRE(neg_count.size() == 2);
  for (const int m : {5, 6}) REQUIRE(std::abs(neg_count[m] - draws / 2) < draws / 15);
}

TEST_CASE("an epoch covers the windows once on average", "[nmd][sampler]") {
  const Labels l = synthetic_labels();
  const auto n = static_cast<Index>(l.styles.size());
  BatchSampler s(l.styles, l.contents, grid_config(16, 2, 2, 1), 0);
  REQUIRE(s.windows() == n);
  REQUIRE(s.batches_per_epoch() == (n + 15) / 16);
  REQUIRE(s.batches_per_epoch() * 16 >= n);
  REQUIRE((s.batches_per_epoch() - 1) * 16 < n);
}

TEST_CASE("labels that cannot fill a grid, or a bad grid, are refused clearly", "[nmd][sampler]") {
  const Labels l = synthetic_labels();
  // Too many styles for the data (6 styles have windows).
  REQUIRE_THROWS_AS(BatchSampler(l.styles, l.contents, grid_config(7 * 2 * 2, 7, 2, 1), 0),
                    nmd::ValueError);
  REQUIRE_THROWS_WITH(BatchSampler(l.styles, l.contents, grid_config(7 * 2 * 2, 7, 2, 1), 0),
                      Catch::Contains("6 styles"));
  // B not a multiple of the grid.
  REQUIRE_THROWS_AS(BatchSampler(l.styles, l.contents, grid_config(10, 2, 2, 1), 0),
                    nmd::UsageError);
  // A grid of one style has no same-content/other-style partners.
  REQUIRE_THROWS_AS(BatchSampler(l.styles, l.contents, grid_config(4, 1, 4, 1), 0),
                    nmd::UsageError);
  // Labels of different lengths, negative labels.
  REQUIRE_THROWS_AS(BatchSampler({0, 1}, {0}, grid_config(4, 2, 2, 1), 0), nmd::ShapeError);
  REQUIRE_THROWS_AS(BatchSampler({0, 1, -1, 1}, {0, 1, 0, 0}, grid_config(4, 2, 2, 1), 0),
                    nmd::ValueError);
  // Two styles and two contents but only a diagonal of cells: no 2 x 2 grid exists.
  BatchSampler diagonal({0, 1}, {0, 1}, grid_config(4, 2, 2, 1), 0);
  REQUIRE_THROWS_WITH(diagonal.next(), Catch::Contains("found no 2 styles x 2 contents"));
  // An anchor without a partner.
  nmd::Rng rng(1);
  REQUIRE_THROWS_WITH(nmd::draw_triplets({0, 0, 1}, {0, 1, 1}, 2, rng),
                      Catch::Contains("anchor 0"));
}

TEST_CASE("triplet groups: each part is the whole grid, its partners its own",
          "[nmd][sampler][distributed]") {
  const Labels l = synthetic_labels();
  // 3 styles x 2 contents x 4 per cell = 24 clips.
  const nmd::NmdConfig cfg = grid_config(24, 3, 2, 3);
  const Index groups = GENERATE(1, 2, 4);
  BatchSampler sampler(l.styles, l.contents, cfg, 5);
  sampler.set_triplet_groups(groups);
  REQUIRE(sampler.triplet_groups() == groups);
  BatchSampler whole(l.styles, l.contents, cfg, 5);
  const Index part = 24 / groups;
  for (int n = 0; n < 30; ++n) {
    const nmd::Batch b = sampler.next();
    const nmd::Batch w = whole.next();
    check_triplet_rules(b);
    if (groups == 1) REQUIRE(b.triplets.sty_pos == w.triplets.sty_pos);
    if (n == 0) {  // the same windows as the ungrouped batch (the generators still agree)
      std::multiset<int> mine(b.windows.begin(), b.windows.end());
      REQUIRE(mine == std::multiset<int>(w.windows.begin(), w.windows.end()));
      if (groups > 1) REQUIRE(b.windows != w.windows);  // reordered
    }
    for (Index g = 0; g < groups; ++g) {
      std::set<std::pair<int, int>> cells;
      for (Index i = g * part; i < (g + 1) * part; ++i)
        cells.insert(
            {b.styles[static_cast<std::size_t>(i)], b.contents[static_cast<std::size_t>(i)]});
      REQUIRE(cells.size() == 6);  // the whole grid in every part
      const nmd::Triplets t = nmd::slice_triplets(b.triplets, g * part, part);
      REQUIRE(t.batch == part);
      for (const auto* v : {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg})
        for (const int p : *v) REQUIRE((p >= 0 && p < part));
      // Re-indexed, not copied: partner p of the part is member g * part + p.
      REQUIRE(t.sty_pos[0] + g * part == b.triplets.sty_pos[static_cast<std::size_t>(g * part)]);
      REQUIRE(b.triplets.parts == groups);
      REQUIRE(t.parts == 1);
      // The part's content labels are its members' own.
      REQUIRE(t.contents ==
              std::vector<int>(b.contents.begin() + g * part, b.contents.begin() + (g + 1) * part));
    }
  }
  if (groups == 2) {
    // Across the parts of an ungrouped batch some partner lies in the other part.
    bool crossed = false;
    for (int n = 0; n < 30 && !crossed; ++n) {
      try {
        nmd::slice_triplets(whole.next().triplets, 0, part);
      } catch (const nmd::ValueError&) {
        crossed = true;
      }
    }
    REQUIRE(crossed);
  }
}

TEST_CASE("a batch that cannot be split into whole grids is refused clearly",
          "[nmd][sampler][distributed]") {
  const Labels l = synthetic_labels();
  BatchSampler sampler(l.styles, l.contents, grid_config(24, 3, 2, 1), 0);
  REQUIRE_THROWS_WITH(sampler.set_triplet_groups(3),
                      Catch::Contains("batch 24 cannot be split into 3 equal parts"));
  REQUIRE_THROWS_WITH(sampler.set_triplet_groups(3), Catch::Contains("multiple of 3 * 6 = 18"));
  REQUIRE_THROWS_AS(sampler.set_triplet_groups(8), nmd::UsageError);
  REQUIRE_THROWS_AS(sampler.set_triplet_groups(0), nmd::UsageError);
  REQUIRE(sampler.triplet_groups() == 1);  // unchanged by the refusals
  REQUIRE_NOTHROW(nmd::check_batch_parts(grid_config(64, 4, 4, 1), 4));
  REQUIRE_THROWS_AS(nmd::check_batch_parts(grid_config(64, 4, 4, 1), 8), nmd::UsageError);
}

namespace {

// The partners p of a grid batch b of `part`-sized parts: each in range and in
// its anchor's part, of the anchor's style and another content (same_style)
// or of another style and the anchor's content (not), at grid_place(a), and a
// permutation (every window lends its code exactly once).
template <class Place>
void check_grid_partners(const nmd::Batch& b, const std::vector<int>& p, Index part,
                         bool same_style, Place grid_place) {
  const auto batch = static_cast<Index>(b.styles.size());
  REQUIRE(static_cast<Index>(p.size()) == batch);
  std::set<int> lent;
  for (Index a = 0; a < batch; ++a) {
    const auto at = static_cast<std::size_t>(a);
    const int q = p[at];
    REQUIRE((q >= 0 && q < static_cast<int>(batch)));
    const auto qt = static_cast<std::size_t>(q);
    REQUIRE((b.styles[qt] == b.styles[at]) == same_style);
    REQUIRE((b.contents[qt] == b.contents[at]) == !same_style);
    REQUIRE(q / part == a / part);  // in the anchor's part
    REQUIRE(q == grid_place(a));
    lent.insert(q);
  }
  REQUIRE(lent.size() == static_cast<std::size_t>(batch));
}

}  // namespace

// Swap partners: another style, the same content, the anchor's part, the next
// style. Style partners: the same style, another content, the anchor's part,
// the next content. Both on the sampler's grid batches.
TEST_CASE("swap and style partners on the grid: the anchor's part, the next cell along one label",
          "[nmd][sampler][swap][style_partner]") {
  const Labels l = synthetic_labels();
  // 3 styles x 2 contents x 4 per cell = 24 clips, in 1, 2 or 4 parts.
  const Index gs = 3, gc = 2, per_cell = 4, batch = gs * gc * per_cell;
  const Index groups = GENERATE(1, 2, 4);
  BatchSampler sampler(l.styles, l.contents, grid_config(batch, gs, gc, 2), 8);
  sampler.set_triplet_groups(groups);
  const Index part = batch / groups, share = per_cell / groups, block = gc * share;
  for (int n = 0; n < 20; ++n) {
    const nmd::Batch b = sampler.next();
    REQUIRE(b.triplets.styles == b.styles);
    const std::vector<int> p =
        nmd::swap_partners(b.triplets.styles, b.triplets.contents, b.triplets.parts);
    // On the grid: the same (content, member) place in the next style, cyclically.
    check_grid_partners(b, p, part, false, [&](Index a) {
      return (a / part) * part + (a % part + gc * share) % part;
    });
    // A process's slice holds its part's labels and gives the same partners, re-indexed.
    const nmd::Triplets t = nmd::slice_triplets(b.triplets, 0, part);
    REQUIRE(t.styles == std::vector<int>(b.styles.begin(), b.styles.begin() + part));
    const std::vector<int> local = nmd::swap_partners(t.styles, t.contents, t.parts);
    REQUIRE(local == std::vector<int>(p.begin(), p.begin() + part));
    // On the grid: the same (style, member) place in the next content of the
    // style's block, cyclically.
    check_grid_partners(
        b, nmd::style_partners(b.triplets.styles, b.triplets.contents, b.triplets.parts), part,
        true, [&](Index a) {
          const Index in_part = a % part, base = (a / part) * part + (in_part / block) * block;
          return base + (in_part % block + share) % block;
        });
  }
}

TEST_CASE("swap partners: labels in any order and degenerate batches", "[nmd][sampler][swap]") {
  // The PyTorch fixtures' 2 x 2 grid in its own order: the styles by first member are 0, 1.
  const std::vector<int> styles = {0, 0, 1, 1, 0, 0, 1, 1};
  const std::vector<int> contents = {0, 1, 0, 1, 1, 0, 1, 0};
  REQUIRE(nmd::swap_partners(styles, contents) == std::vector<int>{2, 3, 0, 1, 6, 7, 4, 5});
  // Three styles, style 2 without content 1: (1, 1) skips style 2 and takes style 0's.
  REQUIRE(nmd::swap_partners({0, 1, 2, 0, 1}, {0, 0, 0, 1, 1}) == std::vector<int>{1, 2, 0, 4, 3});
  // One style only, or a cell no other style has: no partner.
  REQUIRE_THROWS_AS(nmd::swap_partners({0, 0}, {0, 1}), nmd::ValueError);
  REQUIRE_THROWS_WITH(nmd::swap_partners({0, 0, 1}, {0, 1, 0}),
                      Catch::Contains("member 1 (style 0, content 1)"));
  // Each part on its own: parts {0, 1} and {0, 0} (the second has one style).
  REQUIRE(nmd::swap_partners({0, 1, 1, 0}, {0, 0, 0, 0}, 2) == std::vector<int>{1, 0, 3, 2});
  REQUIRE_THROWS_WITH(nmd::swap_partners({0, 1, 0, 0}, {0, 0, 0, 0}, 2), Catch::Contains("part 1"));
  REQUIRE_THROWS_AS(nmd::swap_partners({0, 1}, {0}), nmd::ShapeError);
  REQUIRE_THROWS_AS(nmd::swap_partners({0, 1, 0}, {0, 0, 0}, 2), nmd::ShapeError);
}

TEST_CASE("style partners: labels in any order and degenerate batches",
          "[nmd][sampler][style_partner]") {
  // One content only: no partner, and the message names the member.
  REQUIRE_THROWS_WITH(nmd::style_partners({0, 1}, {0, 0}),
                      Catch::Contains("member 0 (content 0, style 0)"));
  REQUIRE(nmd::style_partners({0, 0, 1, 1}, {0, 1, 0, 1}) == std::vector<int>{1, 0, 3, 2});
}

TEST_CASE("confusable contents: every drawn content brings its partner, the grid stays whole",
          "[nmd][sampler][confusable]") {
  // A full 4 x 8 grid (every cell 3 windows); partners pair 0-1, 2-3, 4-5 and
  // give 6 the partner 7 but not 7 the partner 6.
  Labels l;
  for (int s = 0; s < 4; ++s)
    for (int c = 0; c < 8; ++c)
      for (int i = 0; i < 3; ++i) {
        l.styles.push_back(s);
        l.contents.push_back(c);
      }
  const std::vector<int> partner = {1, 0, 3, 2, 5, 4, 7, -1};
  BatchSampler sampler(l.styles, l.contents, grid_config(32, 2, 4, 2), 5);
  sampler.set_content_partners(partner);
  int with_pairs = 0;
  for (int n = 0; n < 200; ++n) {
    const nmd::Batch b = sampler.next();
    const std::set<int> contents(b.contents.begin(), b.contents.end());
    REQUIRE(contents.size() == 4);
    check_triplet_rules(b);
    // Every content whose partner is -1 or 7 may stand alone; every other
    // content of the batch has its partner beside it, except one drawn last
    // into the grid's final place (then its partner could not fit).
    int alone = 0;
    for (int c : contents) {
      const int p = partner[static_cast<std::size_t>(c)];
      if (p >= 0 && c != 7 && contents.count(p) == 0) ++alone;
    }
    REQUIRE(alone <= 1);
    if (alone == 0) ++with_pairs;
  }
  // Pairs are the rule (independent draws pair every content in about 1 batch in 20).
  CHECK(with_pairs > 150);

  // The same seed without partners draws independent contents: pairs are rare.
  BatchSampler plain(l.styles, l.contents, grid_config(32, 2, 4, 2), 5);
  int plain_pairs = 0;
  for (int n = 0; n < 200; ++n) {
    const nmd::Batch b = plain.next();
    const std::set<int> contents(b.contents.begin(), b.contents.end());
    bool all = true;
    for (int c : contents)
      if (partner[static_cast<std::size_t>(c)] >= 0 && c != 7 &&
          contents.count(partner[static_cast<std::size_t>(c)]) == 0)
        all = false;
    plain_pairs += all ? 1 : 0;
  }
  CHECK(plain_pairs < 60);

  // Bad partner tables are refused.
  CHECK_THROWS_AS(sampler.set_content_partners({1, 0}), nmd::ShapeError);
  CHECK_THROWS_AS(sampler.set_content_partners({0, 0, 3, 2, 5, 4, 7, -1}), nmd::ValueError);
  CHECK_THROWS_AS(sampler.set_content_partners({1, 0, 3, 2, 5, 4, 8, -1}), nmd::ValueError);
}

TEST_CASE("nearest contents: by centroid distance, ties to the lower label, NaN columns skipped",
          "[nmd][sampler][confusable]") {
  // 0 and 1 close, 2 far from both, 3 equidistant from 2 and 4, 4 missing.
  const nmd::Scalar x[] = {0, 0.1f, 5, 6, std::numeric_limits<nmd::Scalar>::quiet_NaN()};
  nmd::Matrix c = nmd::Matrix::Zero(2, 5);
  for (Index j = 0; j < 5; ++j) c(0, j) = x[j];
  const std::vector<int> n = nmd::nearest_contents(c);
  CHECK(n == std::vector<int>{1, 0, 3, 2, -1});
  nmd::Matrix tie = nmd::Matrix::Zero(1, 3);
  tie(0, 1) = -1;  // 0 is as far from 1 as from 2: the lower label wins
  tie(0, 2) = 1;
  CHECK(nmd::nearest_contents(tie)[0] == 1);
  CHECK_THROWS_AS(nmd::nearest_contents(nmd::Matrix::Zero(3, 1)), nmd::ValueError);
}
