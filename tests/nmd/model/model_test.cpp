// The NMD model and trainer in the float build: checkpoint names and shapes,
// forward shapes and unit style codes, clear errors, seeded determinism, the
// StepLR schedule, recovery from a non-finite loss, and learning on a fixed batch.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <tuple>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"
#include "nmd/model/train_step.hpp"

namespace {

using nmd::Index;
using nmd::Matrix;

nmd::NmdConfig tiny_config() {
  nmd::NmdConfig c;
  c.features = 12;
  c.frames = 6;
  c.hidden = 8;
  c.content_dim = 10;
  c.style_dim = 6;
  c.triplets = 2;
  c.batch = 8;
  c.grid_styles = 2;
  c.grid_contents = 2;
  c.epochs = 9;
  return c;
}

// A 2 x 2 grid of labels, two windows per cell.
const std::vector<int> kStyles = {0, 0, 0, 0, 1, 1, 1, 1};
const std::vector<int> kContents = {0, 0, 1, 1, 0, 0, 1, 1};

Matrix random_batch(const nmd::NmdConfig& c, std::uint64_t seed) {
  nmd::Rng rng(seed);
  Matrix m(c.features, c.frames * c.batch);
  rng.fill_normal(m);
  return m * nmd::Scalar(0.6);
}

}  // namespace

TEST_CASE("parameter names, shapes and order are PyTorch's state_dict", "[nmd][model]") {
  const nmd::NmdConfig c = tiny_config();
  nmd::Nmd model(c, 1);
  const Index d = c.features, h = c.hidden, zc = c.content_dim, zs = c.style_dim;
  using Row = std::tuple<std::string, Index, Index>;
  auto lstm = [&](const std::string& p) {
    return std::vector<Row>{{p + ".weight_ih_l0", 4 * h, d},
                            {p + ".weight_hh_l0", 4 * h, h},
                            {p + ".bias_ih_l0", 4 * h, 1},
                            {p + ".bias_hh_l0", 4 * h, 1}};
  };
  auto decoder = [&](const std::string& p, Index in) {
    return std::vector<Row>{{p + ".init.weight", h, in},
                            {p + ".init.bias", h, 1},
                            {p + ".gru.weight_ih_l0", 3 * h, in},
                            {p + ".gru.weight_hh_l0", 3 * h, h},
                            {p + ".gru.bias_ih_l0", 3 * h, 1},
                            {p + ".gru.bias_hh_l0", 3 * h, 1},
                            {p + ".out.weight", d, h},
                            {p + ".out.bias", d, 1}};
  };
  std::vector<Row> want = lstm("content_encoder.lstm");
  for (const Row& r : std::vector<Row>{{"content_encoder.mu.weight", zc, h},
                                       {"content_encoder.mu.bias", zc, 1},
                                       {"content_encoder.logvar.weight", zc, h},
                                       {"content_encoder.logvar.bias", zc, 1}})
    want.push_back(r);
  for (const Row& r : lstm("style_encoder.lstm")) want.push_back(r);
  want.push_back({"style_encoder.out.weight", zs, h});
  want.push_back({"style_encoder.out.bias", zs, 1});
  for (const Row& r : decoder("main_decoder", zc + zs)) want.push_back(r);
  const std::size_t rest = want.size();
  for (const Row& r : decoder("neutral_decoder", zc)) want.push_back(r);

  const auto params = model.params();
  REQUIRE(params.size() == want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    INFO(std::get<0>(want[i]));
    REQUIRE(params[i]->name == std::get<0>(want[i]));
    REQUIRE(params[i]->rows() == std::get<1>(want[i]));
    REQUIRE(params[i]->cols() == std::get<2>(want[i]));
    REQUIRE(&model.param(params[i]->name) == params[i]);
  }
  REQUIRE(model.coupled_params().size() == rest);
  REQUIRE(model.neutral_params().size() == want.size() - rest);
  REQUIRE_THROWS_WITH(model.param("style_encoder.mu.weight"),
                      Catch::Contains("style_encoder.mu.weight"));
}

TEST_CASE("forward passes have the documented shapes and unit style codes", "[nmd][model]") {
  const nmd::NmdConfig c = tiny_config();
  nmd::Nmd model(c, 2);
  nmd::ag::Tape tape;
  const auto x = tape.constant(random_batch(c, 3));
  const nmd::ContentCode code = model.encode_content(x, c.batch);
  REQUIRE(code.mu.rows() == c.content_dim);
  REQUIRE(code.mu.cols() == c.batch);
  REQUIRE(code.logvar.rows() == c.content_dim);
  const auto z_s = model.encode_style(x, c.batch);
  REQUIRE(z_s.rows() == c.style_dim);
  REQUIRE(z_s.cols() == c.batch);
  for (Index b = 0; b < c.batch; ++b) REQUIRE(z_s.value().col(b).norm() == Approx(1).epsilon(1e-5));
  const auto y = model.decode_main(code.mu, z_s);
  REQUIRE(y.rows() == c.features);
  REQUIRE(y.cols() == c.frames * c.batch);
  const auto n = model.decode_neutral(code.mu);
  REQUIRE(n.rows() == c.features);
  REQUIRE(n.cols() == c.frames * c.batch);
  // Each clip is decoded from its own code: changing clip 0's code leaves clip 1's output.
  Matrix mu2 = code.mu.value();
  mu2.col(0).array() += 1;
  const auto n2 = model.decode_neutral(tape.constant(mu2));
  for (Index t = 0; t < c.frames; ++t) {
    REQUIRE(n2.value().col(t * c.batch + 1) == n.value().col(t * c.batch + 1));
    REQUIRE(n2.value().col(t * c.batch) != n.value().col(t * c.batch));
  }

  const auto short_clip = tape.constant(Matrix::Zero(c.features, (c.frames - 1) * c.batch));
  REQUIRE_THROWS_WITH(model.encode_content(short_clip, c.batch), Catch::Contains("encode_content"));
  REQUIRE_THROWS_AS(model.encode_style(tape.constant(Matrix::Zero(c.features + 1, c.frames)), 1),
                    nmd::ShapeError);
  REQUIRE_THROWS_AS(model.decode_main(code.mu, code.mu), nmd::ShapeError);
  REQUIRE_THROWS_AS(model.decode_neutral(z_s), nmd::ShapeError);
}

TEST_CASE("content segments: one code per segment, read and used where the segment is",
          "[nmd][model]") {
  nmd::NmdConfig c = tiny_config();
  c.content_segments = 3;  // T = 6: segments of 2 frames
  nmd::Nmd model(c, 2);
  nmd::ag::Tape tape;
  const Matrix clips = random_batch(c, 3);
  const nmd::ContentCode code = model.encode_content(tape.constant(clips), c.batch);
  REQUIRE(code.mu.rows() == c.content_dim);
  REQUIRE(code.mu.cols() == 3 * c.batch);
  REQUIRE(code.logvar.cols() == 3 * c.batch);
  // Segment 0's code reads frames 0-1 only: changing frame 4 leaves it and moves segment 2's.
  Matrix later = clips;
  later.col(4 * c.batch).array() += 1;
  const nmd::ContentCode moved = model.encode_content(tape.constant(later), c.batch);
  REQUIRE(moved.mu.value().col(0) == code.mu.value().col(0));
  REQUIRE(moved.mu.value().col(2 * c.batch) != code.mu.value().col(2 * c.batch));

  const auto z_s = model.encode_style(tape.constant(clips), c.batch);
  const auto y = model.decode_main(code.mu, z_s);
  REQUIRE(y.cols() == c.frames * c.batch);
  // Segment 2's code (clip 0) feeds steps 4-5 only: the steps before it are unchanged.
  Matrix mu2 = code.mu.value();
  mu2.col(2 * c.batch).array() += 1;
  const auto y2 = model.decode_main(tape.constant(mu2), z_s);
  for (Index t = 0; t < c.frames; ++t) {
    const bool after = t >= 4;
    REQUIRE((y2.value().col(t * c.batch) != y.value().col(t * c.batch)) == after);
    REQUIRE(y2.value().col(t * c.batch + 1) == y.value().col(t * c.batch + 1));
  }
  const auto flat = model.flatten_segments(code.mu);
  REQUIRE(flat.rows() == 3 * c.content_dim);
  REQUIRE(flat.cols() == c.batch);
  REQUIRE(flat.value().block(2 * c.content_dim, 1, c.content_dim, 1) ==
          code.mu.value().col(2 * c.batch + 1));
  // A code of the wrong column count, and a segment count that does not divide T, are refused.
  REQUIRE_THROWS_WITH(model.decode_neutral(tape.constant(Matrix::Zero(c.content_dim, 7))),
                      Catch::Contains("segments"));
  nmd::NmdConfig bad = c;
  bad.content_segments = 4;
  REQUIRE_THROWS_WITH(bad.validate(), Catch::Contains("content_segments = 4"));
  // The trainer's noise has one column per segment and clip.
  nmd::TrainStep trainer(model);
  nmd::Rng rng(1), labels(4);
  const auto losses = trainer.train_iteration(
      clips, nmd::draw_triplets(kStyles, kContents, c.triplets, labels), rng);
  REQUIRE(std::isfinite(losses.total));
}

TEST_CASE("a seed builds the same model - configs out of range are refused", "[nmd][model]") {
  const nmd::NmdConfig c = tiny_config();
  nmd::Nmd a(c, 5), b(c, 5), other(c, 6);
  const auto pa = a.params(), pb = b.params(), po = other.params();
  bool differs = false;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    REQUIRE(pa[i]->value == pb[i]->value);
    differs = differs || pa[i]->value != po[i]->value;
  }
  REQUIRE(differs);

  nmd::NmdConfig bad = c;
  bad.batch = 10;
  REQUIRE_THROWS_WITH(nmd::Nmd(bad, 0), Catch::Contains("batch = 10"));
  bad = c;
  bad.tau = 0;
  REQUIRE_THROWS_AS(nmd::Nmd(bad, 0), nmd::UsageError);
  bad = c;
  bad.hidden = 0;
  REQUIRE_THROWS_WITH(bad.validate(), Catch::Contains("hidden"));
  REQUIRE(c.step_epochs() == 3);
  bad = c;
  bad.lr_step_epochs = 4;
  REQUIRE(bad.step_epochs() == 4);
}

TEST_CASE("training is deterministic for a seed and StepLR halves both rates", "[nmd][trainer]") {
  const nmd::NmdConfig c = tiny_config();
  nmd::Nmd a(c, 7), b(c, 7);
  nmd::TrainStep ta(a), tb(b);
  nmd::Rng ra(9), rb(9), labels(4);
  const Matrix batch = random_batch(c, 11);
  for (int it = 0; it < 3; ++it) {
    const nmd::Triplets t = nmd::draw_triplets(kStyles, kContents, c.triplets, labels);
    const auto la = ta.train_iteration(batch, t, ra);
    const auto lb = tb.train_iteration(batch, t, rb);
    REQUIRE(la.total == lb.total);
    REQUIRE(la.neutral == lb.neutral);
  }
  const auto pa = a.params(), pb = b.params();
  for (std::size_t i = 0; i < pa.size(); ++i) REQUIRE(pa[i]->value == pb[i]->value);

  for (int e = 1; e <= 7; ++e) {
    ta.end_epoch();
    const double factor = std::pow(0.5, e / 3);  // step_epochs() == 3
    REQUIRE(ta.optimizer().lr(nmd::TrainStep::kNeutralGroup) == Approx(c.lr_neutral * factor));
    REQUIRE(ta.optimizer().lr(nmd::TrainStep::kCoupledGroup) == Approx(c.lr * factor));
  }
}

TEST_CASE("a non-finite loss throws, updates nothing and leaves every parameter trainable",
          "[nmd][trainer]") {
  const nmd::NmdConfig c = tiny_config();
  nmd::Nmd model(c, 3);
  nmd::TrainStep trainer(model);
  nmd::Rng rng(1), labels(2);
  const nmd::Triplets t = nmd::draw_triplets(kStyles, kContents, c.triplets, labels);
  std::vector<Matrix> before;
  for (auto* p : model.params()) before.push_back(p->value);
  Matrix batch = random_batch(c, 5);
  batch(3, 7) = std::numeric_limits<nmd::Scalar>::quiet_NaN();
  REQUIRE_THROWS_AS(trainer.train_iteration(batch, t, rng), nmd::ValueError);
  const auto params = model.params();
  for (std::size_t i = 0; i < params.size(); ++i) {
    REQUIRE(params[i]->requires_grad);
    REQUIRE(params[i]->value == before[i]);
  }
  REQUIRE_THROWS_AS(trainer.train_iteration(Matrix::Zero(c.features, 5), t, rng), nmd::ShapeError);
  nmd::Triplets wrong = t;
  wrong.batch = 4;
  REQUIRE_THROWS_AS(trainer.train_iteration(random_batch(c, 5), wrong, rng), nmd::ShapeError);
}

TEST_CASE("repeated iterations on one batch lower both reconstruction losses", "[nmd][trainer]") {
  nmd::NmdConfig c = tiny_config();
  c.lambda_adv = 0;  // the adversarial term works against G_N; leave it out here
  nmd::Nmd model(c, 4);
  model.set_num_threads(1);  // a tiny batch: a second thread would only wait
  nmd::TrainStep trainer(model);
  nmd::Rng rng(6), labels(7);
  const Matrix batch = random_batch(c, 8);
  const nmd::Triplets t = nmd::draw_triplets(kStyles, kContents, c.triplets, labels);
  const nmd::IterationLosses first = trainer.train_iteration(batch, t, rng);
  nmd::IterationLosses last;
  for (int it = 0; it < 150; ++it) last = trainer.train_iteration(batch, t, rng);
  INFO("rec " << first.rec << " -> " << last.rec << ", neutral " << first.neutral << " -> "
              << last.neutral);
  REQUIRE(last.rec < 0.8 * first.rec);
  REQUIRE(last.neutral < 0.8 * first.neutral);
}
