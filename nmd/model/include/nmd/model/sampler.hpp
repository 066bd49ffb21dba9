// The batch sampler: batches in which every anchor has its clustering partners.
// The batch is ordered by cell: style-major, then content, per_cell windows each
// (with triplet groups: part by part, each part ordered so).
// A batch is a grid of S_b styles x C_b contents drawn at random among the
// (style, content) cells that have windows, with B / (S_b C_b) windows per cell;
// each anchor's K partners per role are drawn uniformly among the valid members
// of the same batch, so the clustering losses need no extra encoder passes.
// Dimensions: B batch, K triplets per anchor, N training windows.
#pragma once

#include <vector>

#include "nmd/core/random.hpp"
#include "nmd/core/types.hpp"
#include "nmd/model/config.hpp"

namespace nmd {

// In-batch partner indices for the two clustering losses; entry [k * B + a] is
// the k-th partner of anchor a (a, and the partner, index the batch's columns).
struct Triplets {
  Index batch = 0;            // B
  Index k = 0;                // K
  std::vector<int> sty_pos;   // same style, other content   (L_sty positive)
  std::vector<int> sty_neg;   // same content, other style   (L_sty negative)
  std::vector<int> cont_pos;  // same content, other style   (L_cont positive)
  std::vector<int> cont_neg;  // same style, other content   (L_cont negative)
  // The content label of every batch member (B): the supervised contrastive
  // content loss takes every same-content member as a positive and every
  // other-content member as a negative (losses.hpp).
  std::vector<int> contents;
  // The style label of every batch member (B): the swapped-code term pairs each
  // window with one of another style (swap_partners), and the cross-style
  // contrastive loss leaves a window's own cell out (NmdConfig::content_cross_style).
  std::vector<int> styles;
  // The batch's independent parts (BatchSampler::set_triplet_groups): every
  // partner, and every contrastive negative, lies in its anchor's part.
  Index parts = 1;
};

struct Batch {
  std::vector<int> windows;   // B indices into the sampler's windows
  std::vector<int> styles;    // the style label of each batch member
  std::vector<int> contents;  // the content label of each batch member
  Triplets triplets;
};

// Draws K partners per anchor and role, uniformly among the batch members that
// satisfy the role (same style and other content, or same content and other
// style). Throws ValueError naming the anchor when one has no valid partner.
Triplets draw_triplets(const std::vector<int>& styles, const std::vector<int>& contents, Index k,
                       Rng& rng);

// The swapped-code partner b(a) of every batch member a (B entries), for the
// lever w_swap (config.hpp): a member of the same content and the next style,
// at the same place within its cell. In each of the `parts` equal contiguous
// parts (Triplets::parts), the styles are ordered by their first member; a
// member a that is the m-th of its (style, content) cell takes the m-th member
// of cell (s', content), s' the first style after a's (cyclically) whose cell
// of a's content has that many members. On the sampler's grid (style-major,
// then content, per_cell windows each, in every part) that is the window at
// the same (content, member) position in the next style of the grid. No RNG:
// the same labels give the same partners (the PyTorch reference follows the
// same rule). Throws ShapeError for mismatched sizes or parts, and ValueError
// naming the member when it has no partner of another style in its part.
std::vector<int> swap_partners(const std::vector<int>& styles, const std::vector<int>& contents,
                               Index parts = 1);

// The style partner p(a) of every batch member a, for the lever
// rec_style_partner (config.hpp): the same rule with the roles of the labels
// exchanged, a member of the same style and the next content (contents ordered
// by their first member in each part), at the same place within its cell. On
// the sampler's grid: the window at the same (style, member) position in the
// next content. Throws as swap_partners does, ValueError when a member has no
// partner of another content and its style in its part.
std::vector<int> style_partners(const std::vector<int>& styles, const std::vector<int>& contents,
                                Index parts = 1);

// The triplets of the `count` batch members from `start` on, re-indexed from 0
// (the part of a batch one process of a data-parallel run trains on). Throws
// ValueError when a partner lies outside the part.
Triplets slice_triplets(const Triplets& t, Index start, Index count);

// The nearest other content of every content, by the squared Euclidean
// distance between the contents' centroids (D x contents, one column each: a
// content's mean window); ties go to the lower label. A column of NaN (a
// content without windows) is nobody's nearest and gets -1. For
// BatchSampler::set_content_partners. Throws ValueError for fewer than 2
// columns.
std::vector<int> nearest_contents(const Matrix& centroids);

// Throws UsageError unless config.batch splits into `parts` equal parts that
// each hold the whole grid: B a multiple of parts * S_b * C_b.
void check_batch_parts(const NmdConfig& config, Index parts);

class BatchSampler {
 public:
  // styles[w], contents[w]: the labels (>= 0) of training window w. Uses
  // config.batch, grid_styles, grid_contents and triplets. Throws ValueError when
  // the labels cannot fill a grid (too few styles or contents with windows) and
  // UsageError when B is not a multiple of S_b * C_b.
  BatchSampler(std::vector<int> styles, std::vector<int> contents, const NmdConfig& config,
               std::uint64_t seed);

  // Splits every batch into `groups` equal contiguous parts, each the whole
  // grid (part g holds members [g pc/G, (g+1) pc/G) of every cell, pc per cell;
  // the windows are those of the ungrouped batch, reordered), and draws each
  // anchor's partners within its part, so that N processes that each train on
  // one part (docs/distributed.md) compute their clustering losses without
  // each other's codes. groups = 1 (the default) is the ungrouped batch.
  // Throws UsageError as check_batch_parts.
  void set_triplet_groups(Index groups);
  Index triplet_groups() const { return groups_; }

  // Confusable pairs (NmdConfig::confusable_contents): partner[c] is the
  // content that content c brings into every batch it is drawn for (-1: none).
  // The grid's contents are then drawn as before, but each drawn content is
  // followed by its partner while the grid has room and the partner has
  // windows for every chosen style; a partner already in the grid is skipped.
  // With C_b = 4: two contents and their two partners (fewer when partners
  // coincide). Throws ShapeError unless partner has one entry per content
  // label, and ValueError for an entry outside [-1, contents) or c itself.
  // Empty: the independent draw (the default).
  void set_content_partners(std::vector<int> partner);

  // The next batch (deterministic for the seed and the number of calls so far).
  Batch next();
  // ceil(N / B): an epoch covers the training windows once on average.
  Index batches_per_epoch() const;
  Index windows() const { return static_cast<Index>(styles_.size()); }

  // For checkpoints: resuming from the state gives the same batches.
  Rng::State rng_state() const { return rng_.state(); }
  void set_rng_state(const Rng::State& state) { rng_.set_state(state); }

 private:
  // Picks S_b styles and C_b contents whose every cell has windows.
  void draw_grid(std::vector<int>& grid_styles, std::vector<int>& grid_contents);
  const std::vector<int>& cell(int style, int content) const;

  std::vector<int> styles_, contents_;
  Index batch_, grid_styles_, grid_contents_, k_;
  Index groups_ = 1;
  std::vector<int> partner_;               // content -> its confusable partner, or -1; empty: none
  int num_styles_ = 0, num_contents_ = 0;  // 1 + the largest label
  std::vector<std::vector<int>> cells_;    // [style * num_contents_ + content] -> windows
  std::vector<int> styles_present_;        // styles with at least one window
  Rng rng_;
};

}  // namespace nmd
