// The batch sampler (see sampler.hpp): style x content grids and in-batch triplets.
#include "nmd/model/sampler.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "nmd/core/error.hpp"

namespace nmd {
namespace {

// Random grids are retried this often before the labels are declared unable to
// fill one (with S_b x C_b cells all present, a retry succeeds quickly).
constexpr int kMaxGridAttempts = 1000;

int pick(const std::vector<int>& from, Rng& rng) {
  return from[static_cast<std::size_t>(rng.below(from.size()))];
}

// The first n entries of a random permutation of v (partial Fisher-Yates; v is reordered).
void random_prefix(std::vector<int>& v, std::size_t n, Rng& rng) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = i + static_cast<std::size_t>(rng.below(v.size() - i));
    std::swap(v[i], v[j]);
  }
}

}  // namespace

Triplets draw_triplets(const std::vector<int>& styles, const std::vector<int>& contents, Index k,
                       Rng& rng) {
  if (styles.size() != contents.size())
    throw ShapeError(cat("draw_triplets: ", styles.size(), " style labels vs ", contents.size(),
                         " content labels"));
  if (k < 1) throw ValueError(cat("draw_triplets: K = ", k, ", needs at least 1"));
  const Index b = static_cast<Index>(styles.size());
  Triplets t;
  t.batch = b;
  t.k = k;
  t.contents = contents;
  t.styles = styles;
  for (auto* v : {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg})
    v->assign(static_cast<std::size_t>(b * k), -1);
  std::vector<int> same_style, same_content;  // the two partner sets of one anchor
  for (Index a = 0; a < b; ++a) {
    same_style.clear();
    same_content.clear();
    const auto sa = styles[static_cast<std::size_t>(a)];
    const auto ca = contents[static_cast<std::size_t>(a)];
    for (Index j = 0; j < b; ++j) {
      const auto sj = styles[static_cast<std::size_t>(j)];
      const auto cj = contents[static_cast<std::size_t>(j)];
      if (sj == sa && cj != ca) same_style.push_back(static_cast<int>(j));
      if (cj == ca && sj != sa) same_content.push_back(static_cast<int>(j));
    }
    if (same_style.empty() || same_content.empty())
      throw ValueError(
          cat("draw_triplets: anchor ", a, " (style ", sa, ", content ", ca, ") has no ",
              same_style.empty() ? "same-style/other-content" : "same-content/other-style",
              " partner in the batch"));
    for (Index kk = 0; kk < k; ++kk) {
      const auto at = static_cast<std::size_t>(kk * b + a);
      t.sty_pos[at] = pick(same_style, rng);
      t.sty_neg[at] = pick(same_content, rng);
      t.cont_pos[at] = pick(same_content, rng);
      t.cont_neg[at] = pick(same_style, rng);
    }
  }
  return t;
}

namespace {

// The partner of every member in the next cell along `change` with the same
// `keep` label, at the same place within its cell (swap_partners and
// style_partners, sampler.hpp). `who` names the caller, `changed` / `kept`
// the labels, `need` what is missing, in the messages.
std::vector<int> next_cell_partners(const std::vector<int>& change, const std::vector<int>& keep,
                                    Index parts, const char* who, const char* changed,
                                    const char* kept, const char* need) {
  if (change.size() != keep.size())
    throw ShapeError(cat(who, ": ", change.size(), " ", changed, " labels vs ", keep.size(), " ",
                         kept, " labels"));
  const auto b = static_cast<Index>(change.size());
  if (b < 1 || parts < 1 || b % parts != 0)
    throw ShapeError(cat(who, ": a batch of ", b, " in ", parts, " equal parts"));
  const Index part = b / parts;
  std::vector<int> out(static_cast<std::size_t>(b), -1);
  std::vector<int> order;  // the part's `change` labels, by their first member
  for (Index g = 0; g < parts; ++g) {
    const Index first = g * part, end = first + part;
    auto along = [&](Index i) { return change[static_cast<std::size_t>(i)]; };
    auto held = [&](Index i) { return keep[static_cast<std::size_t>(i)]; };
    order.clear();
    for (Index i = first; i < end; ++i)
      if (std::find(order.begin(), order.end(), along(i)) == order.end()) order.push_back(along(i));
    // The m-th member of cell (s, c) in the part, or -1.
    auto member = [&](int s, int c, Index m) {
      for (Index i = first; i < end; ++i)
        if (along(i) == s && held(i) == c && m-- == 0) return static_cast<int>(i);
      return -1;
    };
    for (Index a = first; a < end; ++a) {
      Index m = 0;  // a is the m-th member of its cell
      for (Index i = first; i < a; ++i) m += along(i) == along(a) && held(i) == held(a);
      const auto at =
          static_cast<std::size_t>(std::find(order.begin(), order.end(), along(a)) - order.begin());
      for (std::size_t step = 1; step < order.size() && out[static_cast<std::size_t>(a)] < 0;
           ++step)
        out[static_cast<std::size_t>(a)] = member(order[(at + step) % order.size()], held(a), m);
      if (out[static_cast<std::size_t>(a)] < 0)
        throw ValueError(cat(who, ": member ", a, " (", changed, " ", along(a), ", ", kept, " ",
                             held(a), ") has no partner of another ", changed, " and its ", kept,
                             " in ", parts > 1 ? cat("part ", g, " of the batch") : "the batch",
                             " (", need, ")"));
    }
  }
  return out;
}

}  // namespace

std::vector<int> swap_partners(const std::vector<int>& styles, const std::vector<int>& contents,
                               Index parts) {
  return next_cell_partners(styles, contents, parts, "swap_partners", "style", "content",
                            "the swapped-code term needs a grid of at least 2 styles");
}

std::vector<int> style_partners(const std::vector<int>& styles, const std::vector<int>& contents,
                                Index parts) {
  return next_cell_partners(contents, styles, parts, "style_partners", "content", "style",
                            "the partner's style code needs a grid of at least 2 contents");
}

Triplets slice_triplets(const Triplets& t, Index start, Index count) {
  if (start < 0 || count < 1 || start + count > t.batch)
    throw ValueError(
        cat("slice_triplets: members [", start, ", ", start + count, ") of a batch of ", t.batch));
  Triplets out;
  out.batch = count;
  out.k = t.k;
  if (!t.contents.empty())
    out.contents.assign(t.contents.begin() + start, t.contents.begin() + start + count);
  if (!t.styles.empty())
    out.styles.assign(t.styles.begin() + start, t.styles.begin() + start + count);
  // The slice keeps the parts it holds whole (a process given two parts keeps both).
  const Index part = t.parts > 0 ? t.batch / t.parts : t.batch;
  if (t.parts > 1 && start % part == 0 && count % part == 0) out.parts = count / part;
  const std::vector<int>* from[] = {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg};
  std::vector<int>* to[] = {&out.sty_pos, &out.sty_neg, &out.cont_pos, &out.cont_neg};
  for (int role = 0; role < 4; ++role) {
    to[role]->resize(static_cast<std::size_t>(t.k * count));
    for (Index kk = 0; kk < t.k; ++kk)
      for (Index a = 0; a < count; ++a) {
        const int partner = (*from[role])[static_cast<std::size_t>(kk * t.batch + start + a)];
        if (partner < start || partner >= start + count)
          throw ValueError(cat("slice_triplets: anchor ", start + a, " has partner ", partner,
                               " outside members [", start, ", ", start + count, ")"));
        (*to[role])[static_cast<std::size_t>(kk * count + a)] = partner - static_cast<int>(start);
      }
  }
  return out;
}

BatchSampler::BatchSampler(std::vector<int> styles, std::vector<int> contents,
                           const NmdConfig& config, std::uint64_t seed)
    : styles_(std::move(styles)),
      contents_(std::move(contents)),
      batch_(config.batch),
      grid_styles_(config.grid_styles),
      grid_contents_(config.grid_contents),
      k_(config.triplets),
      rng_(seed) {
  if (styles_.size() != contents_.size())
    throw ShapeError(cat("BatchSampler: ", styles_.size(), " style labels vs ", contents_.size(),
                         " content labels"));
  if (styles_.empty()) throw ValueError("BatchSampler: no training windows");
  if (grid_styles_ < 2 || grid_contents_ < 2)
    throw UsageError(cat("BatchSampler: a batch grid of ", grid_styles_, " styles x ",
                         grid_contents_, " contents; both need at least 2 so partners exist"));
  if (batch_ < 1 || batch_ % (grid_styles_ * grid_contents_) != 0)
    throw UsageError(cat("BatchSampler: batch ", batch_, " is not a multiple of the ", grid_styles_,
                         " x ", grid_contents_, " grid of styles and contents"));
  if (k_ < 1) throw UsageError(cat("BatchSampler: triplets K = ", k_, ", needs at least 1"));
  for (std::size_t w = 0; w < styles_.size(); ++w) {
    if (styles_[w] < 0 || contents_[w] < 0)
      throw ValueError(cat("BatchSampler: window ", w, " has a negative label (style ", styles_[w],
                           ", content ", contents_[w], ")"));
    num_styles_ = std::max(num_styles_, styles_[w] + 1);
    num_contents_ = std::max(num_contents_, contents_[w] + 1);
  }
  cells_.assign(static_cast<std::size_t>(num_styles_) * static_cast<std::size_t>(num_contents_),
                {});
  for (std::size_t w = 0; w < styles_.size(); ++w)
    cells_[static_cast<std::size_t>(styles_[w] * num_contents_ + contents_[w])].push_back(
        static_cast<int>(w));
  std::vector<bool> content_present(static_cast<std::size_t>(num_contents_), false);
  for (int s = 0; s < num_styles_; ++s) {
    bool any = false;
    for (int c = 0; c < num_contents_; ++c) {
      if (cell(s, c).empty()) continue;
      any = true;
      content_present[static_cast<std::size_t>(c)] = true;
    }
    if (any) styles_present_.push_back(s);
  }
  const auto contents_with_windows =
      std::count(content_present.begin(), content_present.end(), true);
  if (static_cast<Index>(styles_present_.size()) < grid_styles_ ||
      contents_with_windows < grid_contents_)
    throw ValueError(cat("BatchSampler: the training windows have ", styles_present_.size(),
                         " styles and ", contents_with_windows, " contents; a batch grid needs ",
                         grid_styles_, " x ", grid_contents_));
}

void check_batch_parts(const NmdConfig& config, Index parts) {
  const Index batch = config.batch, cells = config.grid_styles * config.grid_contents;
  // Part r takes windows [r pc/parts, (r+1) pc/parts) of every cell (pc per cell),
  // so every part is the whole grid and every anchor has its partners in it.
  if (parts < 1 || batch % (parts * cells) != 0)
    throw UsageError(cat("batch ", batch, " cannot be split into ", parts,
                         " equal parts (one per process) that each hold the whole ",
                         config.grid_styles, " x ", config.grid_contents,
                         " grid of styles and contents: use a batch that is a multiple of ", parts,
                         " * ", cells, " = ", parts * cells));
}

void BatchSampler::set_triplet_groups(Index groups) {
  NmdConfig c;
  c.batch = batch_;
  c.grid_styles = grid_styles_;
  c.grid_contents = grid_contents_;
  check_batch_parts(c, groups);
  groups_ = groups;
}

void BatchSampler::set_content_partners(std::vector<int> partner) {
  if (partner.empty()) {
    partner_.clear();
    return;
  }
  if (static_cast<int>(partner.size()) != num_contents_)
    throw ShapeError(cat("BatchSampler: ", partner.size(), " content partners for ", num_contents_,
                         " content labels"));
  for (std::size_t c = 0; c < partner.size(); ++c)
    if (partner[c] < -1 || partner[c] >= num_contents_ || partner[c] == static_cast<int>(c))
      throw ValueError(cat("BatchSampler: content ", c, " has partner ", partner[c],
                           ", expected -1 or another of the ", num_contents_, " contents"));
  partner_ = std::move(partner);
}

std::vector<int> nearest_contents(const Matrix& centroids) {
  const Index n = centroids.cols();
  if (n < 2) throw ValueError(cat("nearest_contents: ", n, " contents, needs at least 2"));
  std::vector<int> nearest(static_cast<std::size_t>(n), -1);
  for (Index a = 0; a < n; ++a) {
    if (!centroids.col(a).allFinite()) continue;
    double best = std::numeric_limits<double>::infinity();
    for (Index b = 0; b < n; ++b) {
      if (b == a || !centroids.col(b).allFinite()) continue;
      const double d = (centroids.col(a) - centroids.col(b)).cast<double>().squaredNorm();
      if (d < best) {  // strict: a tie keeps the lower label
        best = d;
        nearest[static_cast<std::size_t>(a)] = static_cast<int>(b);
      }
    }
  }
  return nearest;
}

const std::vector<int>& BatchSampler::cell(int style, int content) const {
  return cells_[static_cast<std::size_t>(style * num_contents_ + content)];
}

Index BatchSampler::batches_per_epoch() const {
  return (windows() + batch_ - 1) / batch_;
}

void BatchSampler::draw_grid(std::vector<int>& grid_styles, std::vector<int>& grid_contents) {
  std::vector<int> candidates;
  for (int attempt = 0; attempt < kMaxGridAttempts; ++attempt) {
    grid_styles = styles_present_;
    random_prefix(grid_styles, static_cast<std::size_t>(grid_styles_), rng_);
    grid_styles.resize(static_cast<std::size_t>(grid_styles_));
    // Contents whose cell has windows for every chosen style.
    candidates.clear();
    for (int c = 0; c < num_contents_; ++c) {
      const bool all = std::all_of(grid_styles.begin(), grid_styles.end(),
                                   [&](int s) { return !cell(s, c).empty(); });
      if (all) candidates.push_back(c);
    }
    if (static_cast<Index>(candidates.size()) < grid_contents_) continue;
    if (partner_.empty()) {
      random_prefix(candidates, static_cast<std::size_t>(grid_contents_), rng_);
      grid_contents.assign(candidates.begin(), candidates.begin() + grid_contents_);
      return;
    }
    // Confusable pairs: a random order of the candidates, each taken with its
    // partner (when the partner is a candidate and not yet taken).
    random_prefix(candidates, candidates.size(), rng_);
    grid_contents.clear();
    const auto full = [&] { return static_cast<Index>(grid_contents.size()) == grid_contents_; };
    const auto taken = [&](int c) {
      return std::find(grid_contents.begin(), grid_contents.end(), c) != grid_contents.end();
    };
    for (const int c : candidates) {
      if (full()) break;
      if (taken(c)) continue;
      grid_contents.push_back(c);
      const int p = partner_[static_cast<std::size_t>(c)];
      if (p >= 0 && !full() && !taken(p) &&
          std::find(candidates.begin(), candidates.end(), p) != candidates.end())
        grid_contents.push_back(p);
    }
    return;
  }
  throw ValueError(cat("BatchSampler: found no ", grid_styles_, " styles x ", grid_contents_,
                       " contents with windows in every cell after ", kMaxGridAttempts,
                       " random tries; lower the grid size"));
}

Batch BatchSampler::next() {
  std::vector<int> gs, gc;
  draw_grid(gs, gc);
  const auto per_cell = static_cast<std::size_t>(batch_ / (grid_styles_ * grid_contents_));
  Batch out;
  out.windows.reserve(static_cast<std::size_t>(batch_));
  std::vector<int> pool;
  for (const int s : gs)
    for (const int c : gc) {
      // Without replacement while the cell has enough windows, then with replacement.
      pool = cell(s, c);
      const std::size_t distinct = std::min(per_cell, pool.size());
      random_prefix(pool, distinct, rng_);
      for (std::size_t i = 0; i < per_cell; ++i) {
        const int w = i < distinct ? pool[i] : pick(pool, rng_);
        out.windows.push_back(w);
        out.styles.push_back(s);
        out.contents.push_back(c);
      }
    }
  if (groups_ == 1) {
    out.triplets = draw_triplets(out.styles, out.contents, k_, rng_);
    return out;
  }
  // The same windows, part-major: part g holds members [g pc/G, (g+1) pc/G) of
  // every cell, cell by cell, so each part is the whole grid.
  const std::size_t share = per_cell / static_cast<std::size_t>(groups_);
  const std::size_t cells = out.windows.size() / per_cell;
  Batch ordered;
  for (auto* v : {&ordered.windows, &ordered.styles, &ordered.contents})
    v->reserve(out.windows.size());
  for (std::size_t g = 0; g < static_cast<std::size_t>(groups_); ++g)
    for (std::size_t cl = 0; cl < cells; ++cl)
      for (std::size_t i = g * share; i < (g + 1) * share; ++i) {
        const std::size_t from = cl * per_cell + i;
        ordered.windows.push_back(out.windows[from]);
        ordered.styles.push_back(out.styles[from]);
        ordered.contents.push_back(out.contents[from]);
      }
  out.windows = std::move(ordered.windows);
  out.styles = std::move(ordered.styles);
  out.contents = std::move(ordered.contents);
  // Each part's partners drawn within the part, then indexed in the whole batch.
  const Index part = batch_ / groups_;
  Triplets& t = out.triplets;
  t.batch = batch_;
  t.k = k_;
  for (auto* v : {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg})
    v->assign(static_cast<std::size_t>(batch_ * k_), -1);
  for (Index g = 0; g < groups_; ++g) {
    const auto first = out.styles.begin() + g * part;
    const auto first_c = out.contents.begin() + g * part;
    const Triplets local = draw_triplets(std::vector<int>(first, first + part),
                                         std::vector<int>(first_c, first_c + part), k_, rng_);
    const std::vector<int>* from[] = {&local.sty_pos, &local.sty_neg, &local.cont_pos,
                                      &local.cont_neg};
    std::vector<int>* to[] = {&t.sty_pos, &t.sty_neg, &t.cont_pos, &t.cont_neg};
    for (int role = 0; role < 4; ++role)
      for (Index kk = 0; kk < k_; ++kk)
        for (Index a = 0; a < part; ++a)
          (*to[role])[static_cast<std::size_t>(kk * batch_ + g * part + a)] =
              (*from[role])[static_cast<std::size_t>(kk * part + a)] + static_cast<int>(g * part);
  }
  t.contents = out.contents;
  t.styles = out.styles;
  t.parts = groups_;
  return out;
}

}  // namespace nmd
