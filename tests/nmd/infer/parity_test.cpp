// The inference library against the training-side forward on the tape
// (tape_reference.hpp, over nmd::Nmd) on real Bandai-Namco clips: style codes, content codes and
// whole-clip transfer to 1e-5, on the shipped model and on a small random
// model with 4 content segments per window; the stream with delay T - 1
// against whole-clip transfer; one session per thread gives what one alone does.
#include <catch2/catch.hpp>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <thread>
#include <tuple>

#include "io/motion_data.hpp"
#include "nmd/infer.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/features.hpp"
#include "nmd/train/checkpoint.hpp"
#include "tape_reference.hpp"

namespace {

namespace fs = std::filesystem;
using nmd::Index;
using nmd::Matrix;
using nmd::Vector;

constexpr float kTol = 1e-5f;

std::string shipped_model() {
  return nmd::test::repo_dir() + "/docs/models/nmd-bandai2.safetensors";
}
std::string legacy_model() {
  return nmd::test::repo_dir() + "/docs/models/legacy/nmd-bandai2.safetensors";
}

// The training side's model and its view of one clip: z-scored features (the
// tape's input) and raw quaternion features (the inference library's).
struct TrainingSide {
  nmd::LoadedModel loaded;
  std::unique_ptr<nmd::test::TapeReference> stylizer;
  Matrix z, raw;  // D x F each

  explicit TrainingSide(const std::string& path, const nmd::io::Motion& motion)
      : loaded(nmd::load_checkpoint(path)) {
    stylizer = std::make_unique<nmd::test::TapeReference>(*loaded.model, loaded.data);
    z = stylizer->features(motion);
    raw = nmd::io::motion_to_features(motion, loaded.data.layout).cast<float>();
  }
  // The tape's transfer_features as raw quaternion features (a heading-free
  // root given the content frame's heading back).
  Matrix transfer(Index frames, const Vector& style, Index hop = 8) {
    nmd::test::TapeOptions options;
    options.hop = hop;
    const Matrix out = stylizer->transfer_features(z.leftCols(frames), style, options);
    Matrix y =
        ((out.array().colwise() * loaded.data.stddev.array()).colwise() + loaded.data.mean.array())
            .matrix();
    const nmd::io::FeatureLayout& l = loaded.data.layout;
    if (l.heading_joint >= 0) {
      const float side[3] = {float(l.side_axis[0]), float(l.side_axis[1]), float(l.side_axis[2])};
      for (Index f = 0; f < frames; ++f) {
        const float psi =
            nmd::io::convention::facing_yaw(raw.col(f).data() + 4 * l.heading_joint, side);
        nmd::io::convention::restore_heading(y.col(f).data() + 4 * l.heading_joint, psi);
      }
    }
    return y;
  }
};

const nmd::io::Motion& walk() {
  static const nmd::io::Motion m = nmd::io::read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  return m;
}
const nmd::io::Motion& wave() {
  static const nmd::io::Motion m =
      nmd::io::read_bvh(nmd::test::bandai_file(2, "wave-both-hands_elderly_001"));
  return m;
}

nmd::infer::Model load(const std::string& path) {
  nmd::infer::Model m;
  const nmd::infer::Status s = m.load_file(path.c_str());
  INFO(s.message);
  REQUIRE(s.ok());
  return m;
}

// A small random model with 4 content segments per window on the shipped
// model's skeleton and statistics (with `layout` changed by `adjust`), saved
// by the trainer's save_checkpoint once per name; with style_classes > 0 it
// also holds the style adversary's classifier (a training-only module).
template <class Adjust>
std::string small_model(const std::string& name, std::uint64_t seed, Adjust adjust,
                        Index style_classes = 0) {
  nmd::LoadedModel shipped = nmd::load_checkpoint(shipped_model());
  nmd::NmdConfig config;
  config.features = shipped.model->config().features;
  config.hidden = 16;
  config.content_dim = 12;
  config.style_dim = 10;
  config.content_segments = 4;
  config.style_classes = style_classes;
  config.w_style_adv = style_classes > 0 ? 0.5 : 0.0;
  nmd::Nmd model(config, seed);
  adjust(shipped.data.layout);
  const fs::path dir = fs::temp_directory_path() / "nmd_infer_test";
  fs::create_directories(dir);
  const std::string p = (dir / (name + ".safetensors")).string();
  nmd::save_checkpoint(p, model, shipped.data);
  return p;
}

const std::string& segments4_model() {
  static const std::string path = small_model("segments4", 7, [](nmd::io::FeatureLayout&) {});
  return path;
}

// The same small model on the canonical features (a heading-free root and a
// sign reference per joint, io/feature_convention.hpp), whose references come
// from a walk: the data set's conventions against the inference library's.
const std::string& canonical_model() {
  static const std::string path = small_model("canonical", 11, [](nmd::io::FeatureLayout& l) {
    l.heading_joint = 0;  // Hips
    l.side_axis = nmd::io::root_side_axis(l);
    l.sign_reference =
        nmd::io::sign_references(nmd::io::motion_to_features(walk(), l).cast<float>());
  });
  return path;
}

// Compares the library with the training side on clips of several lengths.
void check_parity(const std::string& path) {
  TrainingSide train(path, walk());
  TrainingSide style_side(path, wave());
  const nmd::infer::Model model = load(path);
  nmd::infer::Session session;
  REQUIRE(session.init(model).ok());
  const Index D = model.config().features, S = model.config().style_dim;

  // Style code of a whole clip (many windows, the mean re-normalised).
  const Vector want_style = train.stylizer->style_code(wave());
  Vector style(S);
  REQUIRE(session.encode_style(style_side.raw.data(), style_side.raw.cols(), style.data()).ok());
  CHECK((style - want_style).cwiseAbs().maxCoeff() < kTol);

  // Content codes of every window.
  std::vector<Index> starts;
  const Matrix want_codes = train.stylizer->content_codes(walk(), 8, &starts);
  const Index n = model.config().content_segments, C = model.config().content_dim;
  Matrix codes(C, n);
  for (std::size_t w = 0; w < starts.size(); ++w) {
    REQUIRE(
        session.content_codes(train.raw.data(), train.raw.cols(), starts[w], codes.data()).ok());
    const Eigen::Map<const Vector> stacked(codes.data(), n * C);  // segment k in rows [kC, (k+1)C)
    CHECK((stacked - want_codes.col(static_cast<Index>(w))).cwiseAbs().maxCoeff() < kTol);
  }

  // Whole-clip transfer: a short clip (padded), exactly one window, a clip whose
  // last window is extra, and the whole take.
  for (const Index frames : {Index(1), Index(20), Index(32), Index(77), train.raw.cols()}) {
    const Matrix want = train.transfer(frames, style);
    Matrix got(D, frames);
    REQUIRE(session.transfer(train.raw.data(), frames, style.data(), got.data()).ok());
    INFO("frames " << frames);
    CHECK((got - want).cwiseAbs().maxCoeff() < kTol);
  }
  // Another hop.
  nmd::infer::Session hop4;
  REQUIRE(hop4.init(model, {4}).ok());
  const Matrix want = train.transfer(90, style, 4);
  Matrix got(D, 90);
  REQUIRE(hop4.transfer(train.raw.data(), 90, style.data(), got.data()).ok());
  CHECK((got - want).cwiseAbs().maxCoeff() < kTol);
}

}  // namespace

TEST_CASE("the inference path equals the training-side forward on the shipped model",
          "[infer][parity]") {
  // The shipped model is trained on the canonical features (docs/grounding.md).
  const nmd::infer::Model shipped = load(shipped_model());
  CHECK(shipped.heading_joint() == 0);
  CHECK(shipped.sign_reference() != nullptr);
  check_parity(shipped_model());
}

TEST_CASE("a model of the legacy features loads with them and equals the training side",
          "[infer][parity]") {
  // The models shipped before the canonical features (docs/models/legacy).
  const nmd::infer::Model legacy = load(legacy_model());
  CHECK(legacy.heading_joint() == -1);
  CHECK(legacy.sign_reference() == nullptr);
  check_parity(legacy_model());
}

TEST_CASE("the inference path equals the training side with 4 content segments per window",
          "[infer][parity]") {
  REQUIRE(load(segments4_model()).config().content_segments == 4);
  check_parity(segments4_model());
}

TEST_CASE("a model holding the style adversary's classifier loads, which inference ignores",
          "[infer][parity]") {
  const std::string path = small_model(
      "style_adv", 7, [](nmd::io::FeatureLayout&) {}, 3);
  REQUIRE(nmd::load_checkpoint(path).model->style_params().size() == 2);
  check_parity(path);
}

TEST_CASE("the inference path equals the training side on the canonical features",
          "[infer][parity]") {
  const nmd::infer::Model model = load(canonical_model());
  REQUIRE(model.heading_joint() == 0);
  REQUIRE(model.sign_reference() != nullptr);
  check_parity(canonical_model());
}

TEST_CASE("a heading-free model's output faces where its content clip faces", "[infer][parity]") {
  // The walk turned by 70 degrees about the up axis gives the same output turned by 70.
  const nmd::infer::Model model = load(canonical_model());
  TrainingSide train(canonical_model(), walk());
  const Index D = model.config().features, F = 120;
  Matrix turned = train.raw.leftCols(F);
  for (Index f = 0; f < F; ++f)
    nmd::io::convention::yaw_times(1.2217305f, turned.col(f).data(), turned.col(f).data());
  nmd::infer::Session session;
  REQUIRE(session.init(model).ok());
  Vector style(model.config().style_dim);
  REQUIRE(session.encode_style(train.raw.data(), F, style.data()).ok());
  Matrix a(D, F), b(D, F);
  REQUIRE(session.transfer(train.raw.data(), F, style.data(), a.data()).ok());
  REQUIRE(session.transfer(turned.data(), F, style.data(), b.data()).ok());
  for (Index f = 0; f < F; ++f) {
    nmd::io::convention::yaw_times(1.2217305f, a.col(f).data(), a.col(f).data());
    // q and -q are one rotation: compare up to sign.
    const float d = std::abs(a.col(f).head<4>().dot(b.col(f).head<4>()));
    CHECK(d > 1.0f - 1e-5f);
    CHECK((a.col(f).tail(D - 4) - b.col(f).tail(D - 4)).cwiseAbs().maxCoeff() < 1e-4f);
  }
}

TEST_CASE("a stream with delay T - 1 equals whole-clip transfer", "[infer][stream]") {
  // hop 5 does not divide T: encoder slots outlast their windows.
  const auto [path, hop] = GENERATE(std::make_pair(shipped_model(), Index(8)),
                                    std::make_pair(segments4_model(), Index(5)),
                                    std::make_pair(canonical_model(), Index(8)));
  const nmd::infer::Model model = load(path);
  TrainingSide train(path, walk());
  const Index D = model.config().features, T = model.config().frames;
  const Index F = T + 14 * hop;  // windows end exactly at the clip's end
  REQUIRE(train.raw.cols() >= F);
  nmd::infer::Session session;
  REQUIRE(session.init(model, {hop}).ok());
  Vector style(model.config().style_dim);
  REQUIRE(session.encode_style(train.raw.data() + 200 * D, 64, style.data()).ok());
  Matrix whole(D, F);
  REQUIRE(session.transfer(train.raw.data(), F, style.data(), whole.data()).ok());

  // Decoded a segment at a time as the frames come in, and on each window's last frame.
  for (const bool spread : {true, false}) {
    nmd::infer::Stream stream;
    REQUIRE(stream.init(model, {hop, T - 1, spread}).ok());
    REQUIRE(stream.set_style(style.data()).ok());
    Vector out(D);
    for (Index t = 0; t < F; ++t) {
      bool stylised = false;
      REQUIRE(stream.push_frame(train.raw.col(t).data(), out.data(), &stylised).ok());
      REQUIRE(stylised == (t >= T - 1));
      const Index e = t - (T - 1);
      if (e >= 0) {
        INFO("frame " << e << (spread ? ", spread" : ", on the window's last frame"));
        CHECK((out - whole.col(e)).cwiseAbs().maxCoeff() <
              kTol);  // the stream batches its encoders
      }
    }
  }
}

TEST_CASE("a stream decoded a segment at a time gives what decoding at the window's end gives",
          "[infer][stream]") {
  // The default delay (2 hop - 1) and a short one (hop - 1); hop 5 does not divide T.
  const auto [path, hop] = GENERATE(std::make_pair(shipped_model(), Index(8)),
                                    std::make_pair(segments4_model(), Index(5)),
                                    std::make_pair(legacy_model(), Index(8)));
  const nmd::infer::Model model = load(path);
  TrainingSide train(path, walk());
  const Index D = model.config().features, F = 200;
  Vector style(model.config().style_dim);
  nmd::infer::Session session;
  REQUIRE(session.init(model).ok());
  REQUIRE(session.encode_style(train.raw.data() + 200 * D, 64, style.data()).ok());
  for (const Index delay : {Index(-1), hop - 1}) {
    // gathered: a single stream's default (each segment as it becomes ready, the windows'
    // together); spread: at most ceil(n / hop) a frame; burst: unspread.
    nmd::infer::Stream gathered, spread, burst;
    REQUIRE(gathered.init(model, {hop, delay, true, 2}).ok());
    REQUIRE(spread.init(model, {hop, delay, true, 0}).ok());
    REQUIRE(burst.init(model, {hop, delay, false}).ok());
    REQUIRE(gathered.set_style(style.data()).ok());
    REQUIRE(spread.set_style(style.data()).ok());
    REQUIRE(burst.set_style(style.data()).ok());
    Vector a(D), b(D), g(D);
    float worst = 0, worst_gathered = 0;
    // Segments decoded on one frame.
    Index most_spread = 0, most_burst = 0, most_gathered = 0, total_gathered = 0, total_spread = 0;
    for (Index t = 0; t < F; ++t) {
      bool sa = false, sb = false, sg = false;
      REQUIRE(spread.push_frame(train.raw.col(t).data(), a.data(), &sa).ok());
      REQUIRE(burst.push_frame(train.raw.col(t).data(), b.data(), &sb).ok());
      REQUIRE(gathered.push_frame(train.raw.col(t).data(), g.data(), &sg).ok());
      REQUIRE(sa == sb);
      REQUIRE(sg == sb);
      worst = std::max(worst, (a - b).cwiseAbs().maxCoeff());
      worst_gathered = std::max(worst_gathered, (g - b).cwiseAbs().maxCoeff());
      most_spread = std::max(most_spread, spread.segments_decoded());
      most_burst = std::max(most_burst, burst.segments_decoded());
      most_gathered = std::max(most_gathered, gathered.segments_decoded());
      total_gathered += gathered.segments_decoded();
      total_spread += spread.segments_decoded();
    }
    const Index n = model.config().content_segments, T = model.config().frames;
    INFO("hop " << hop << ", delay " << spread.delay() << ", " << n << " segments");
    CHECK(worst < 1e-5f);
    CHECK(worst_gathered < 1e-5f);
    // On its last frame a window decodes all n segments unspread; spread, at
    // most the ceil(n / hop) a frame plus the one its last frame makes ready;
    // gathered, at most one per window in flight (a window's segments become
    // ready at least L >= 1 frames apart), and the same work in all.
    CHECK(most_burst == n);
    CHECK(most_spread <= (n == 1 ? 1 : (n + hop - 1) / hop + 1));
    CHECK(most_gathered <= (T + hop - 1) / hop);
    // When L divides hop every window in flight finishes a segment on the
    // same frames: gathered, they decode together (one pass, 4 columns).
    if (n > 1 && hop % (T / n) == 0) CHECK(most_gathered == (T + hop - 1) / hop);
    CHECK(total_gathered >= total_spread);
    CHECK(total_gathered <= total_spread + (T + hop - 1) / hop * n);
  }
}

TEST_CASE("a stream warms up by passing frames through, then stylises - reset starts over",
          "[infer][stream]") {
  const nmd::infer::Model model = load(shipped_model());
  TrainingSide train(shipped_model(), walk());
  const Index D = model.config().features, T = model.config().frames;
  Vector style(model.config().style_dim);
  nmd::infer::Session session;
  REQUIRE(session.init(model).ok());
  REQUIRE(session.encode_style(train.raw.data(), 100, style.data()).ok());
  nmd::infer::Stream stream;
  REQUIRE(stream.init(model).ok());  // hop 8, delay 15
  REQUIRE(stream.delay() == 15);
  REQUIRE(stream.set_style(style.data()).ok());
  const Index frames = 80;
  Matrix first(D, frames), second(D, frames);
  for (Matrix* out : {&first, &second}) {
    stream.reset();
    for (Index t = 0; t < frames; ++t) {
      bool stylised = false;
      REQUIRE(stream.push_frame(train.raw.col(t).data(), out->col(t).data(), &stylised).ok());
      CHECK(stylised == (t >= T - 1));
      if (t < T - 1) {
        // The input frame t - delay (frame 0 before that), as the model reads
        // it and back: each rotation unchanged up to its sign (the shipped
        // model's heading is taken off its root and put back).
        const Index e = std::max<Index>(t - stream.delay(), 0);
        for (Index j = 0; j < D; j += 4)
          CHECK(std::abs(out->col(t).segment<4>(j).dot(train.raw.col(e).segment<4>(j))) >
                1 - 1e-6f);
      }
      for (Index j = 0; j < D; j += 4)
        CHECK(std::abs(out->col(t).segment<4>(j).norm() - 1) < 1e-5f);
    }
  }
  CHECK(first == second);
}

// N characters in one StreamBatch against N single Streams, frame by frame:
// each with its own style (codes of different clips), content (different
// stretches of the walk), delay, and resets at its own frames (so windows
// start on different frames for different characters). The batch runs its
// products as GEMMs (12 characters: 48 encoder columns, about 12 segments a
// decoding round), the single streams as GEMVs: the same sums in another
// order, so they agree to float rounding, not bit for bit. The tolerance is
// the one whole-clip transfer and the stream keep (1e-5 on unit quaternion
// components): a rounding of 1e-7 relative per product, carried through at
// most T = 32 encoder and L decoder steps of contractive gates.
TEST_CASE("a stream batch equals one stream per character", "[infer][stream][batch]") {
  // hop 5 does not divide T (slots outlast their windows); unspread decodes
  // n segments of one window on its last frame: n rounds.
  // (gather: the ready segments of all windows together, as a single stream
  // does by default; without, at most ceil(n / hop) segments a frame, as a
  // batch of 8 or more does by default.)
  const auto [path, hop, spread, gather] =
      GENERATE(std::make_tuple(shipped_model(), Index(8), true, true),
               std::make_tuple(shipped_model(), Index(8), true, false),
               std::make_tuple(shipped_model(), Index(8), false, true),
               std::make_tuple(segments4_model(), Index(5), true, true),
               std::make_tuple(segments4_model(), Index(5), true, false),
               std::make_tuple(canonical_model(), Index(8), true, true));
  const nmd::infer::Model model = load(path);
  TrainingSide train(path, walk());
  const Index D = model.config().features, T = model.config().frames;
  const Index S = model.config().style_dim, N = 12, F = 160;
  REQUIRE(train.raw.cols() >= F + 3 * N);
  nmd::infer::Session session;
  REQUIRE(session.init(model).ok());
  Matrix styles(S, N);
  for (Index i = 0; i < N; ++i)
    REQUIRE(
        session.encode_style(train.raw.data() + (20 + 9 * i) * D, 40, styles.col(i).data()).ok());
  // Delays: the default, the shortest, the longest and two between.
  const Index choices[] = {-1, hop - 1, T - 1, hop + 2, 2 * hop};
  std::vector<Index> delays(static_cast<std::size_t>(N));
  for (Index i = 0; i < N; ++i) delays[static_cast<std::size_t>(i)] = choices[i % 5];
  nmd::infer::StreamBatch batch;
  const Index gather_below = gather ? N + 1 : 0;  // the batch's and each single stream's
  REQUIRE(batch.init(model, N, {hop, -1, spread, gather_below}, delays.data()).ok());
  std::vector<nmd::infer::Stream> singles(static_cast<std::size_t>(N));
  for (Index i = 0; i < N; ++i) {
    nmd::infer::Stream& one = singles[static_cast<std::size_t>(i)];
    REQUIRE(one.init(model, {hop, delays[static_cast<std::size_t>(i)], spread, gather_below}).ok());
    REQUIRE(batch.set_style(i, styles.col(i).data()).ok());
    REQUIRE(one.set_style(styles.col(i).data()).ok());
    REQUIRE(batch.delay(i) == one.delay());
  }
  // A push before character N - 1 has a style is refused.
  nmd::infer::StreamBatch unstyled;
  REQUIRE(unstyled.init(model, 2, {hop, -1, spread, gather_below}).ok());
  REQUIRE(unstyled.set_style(0, styles.col(0).data()).ok());
  Matrix in(D, N), got(D, N), want(D, N);
  CHECK(unstyled.push(in.data(), got.data()).code == nmd::infer::Code::kNotReady);

  float worst = 0;
  Index stylised_frames = 0, resets = 0;
  for (Index t = 0; t < F; ++t) {
    for (Index i = 0; i < N; ++i) {
      // Character i plays the walk from frame 3 i on; every third one is cut
      // (reset) at a frame of its own, and the style of character 1 changes.
      if (i % 3 == 0 && t == 40 + 7 * i) {
        REQUIRE(batch.reset(i).ok());
        singles[static_cast<std::size_t>(i)].reset();
        ++resets;
      }
      if (i == 1 && t == 90) {
        REQUIRE(batch.set_style(i, styles.col(5).data()).ok());
        REQUIRE(singles[1].set_style(styles.col(5).data()).ok());
      }
      in.col(i) = train.raw.col(3 * i + t);
    }
    bool flags[N];
    REQUIRE(batch.push(in.data(), got.data(), flags).ok());
    for (Index i = 0; i < N; ++i) {
      nmd::infer::Stream& one = singles[static_cast<std::size_t>(i)];
      bool flag = false;
      REQUIRE(one.push_frame(in.col(i).data(), want.col(i).data(), &flag).ok());
      INFO("character " << i << ", frame " << t << ", delay " << one.delay());
      REQUIRE(flags[i] == flag);
      REQUIRE(batch.frames(i) == one.frames());
      stylised_frames += flag ? 1 : 0;
    }
    worst = std::max(worst, (got - want).cwiseAbs().maxCoeff());
  }
  INFO("hop " << hop << (spread ? ", spread" : ", unspread") << (gather ? ", gathered" : "")
              << ": worst " << worst);
  CHECK(worst < kTol);
  CHECK(resets == 4);
  CHECK(stylised_frames > N * (F - 2 * T));  // most frames were stylised, so compared
  // A non-finite frame refuses the push and advances no character.
  in(2, 5) = std::numeric_limits<float>::quiet_NaN();
  CHECK(batch.push(in.data(), got.data()).code == nmd::infer::Code::kNumericError);
  for (Index i = 0; i < N; ++i)
    CHECK(batch.frames(i) == singles[static_cast<std::size_t>(i)].frames());
  CHECK(batch.reset(N).code == nmd::infer::Code::kInvalidArgument);
}

// Whole-clip transfer one window at a time, as Session::transfer ran it before
// it batched a clip's windows: every window through detail::WindowRunner
// (matrix-vector products), blended in clip order with nmd transfer's
// triangular weights. The same windowing as session.hpp, written out again
// here so that the batch is checked against an independent loop.
Matrix per_window_transfer(const nmd::infer::Model& m, const Matrix& raw, Index frames,
                           const Vector& style, Index hop) {
  namespace d = nmd::infer::detail;
  const Index D = m.config().features, T = m.config().frames;
  std::vector<Index> starts;
  if (frames <= T) {
    starts.push_back(0);
  } else {
    for (Index s = 0; s + T <= frames; s += hop) starts.push_back(s);
    if (starts.back() + T < frames) starts.push_back(frames - T);
  }
  // Every frame prepared once, in order (the sign chain runs from frame 0).
  Matrix z(D, std::max(frames, T));
  Vector prev(D), fixed(D);
  for (Index f = 0; f < frames; ++f) {
    float yaw;
    REQUIRE(
        d::prepare_frame(m, raw.col(f).data(), f > 0 ? prev.data() : nullptr, fixed.data(), &yaw));
    prev = fixed;
    d::zscore(fixed.data(), m.mean(), m.stddev(), z.col(f).data(), D);
  }
  for (Index i = frames; i < T; ++i) z.col(i) = z.col(d::reflected(i, frames));
  d::WindowRunner runner;
  runner.init(m);
  Matrix out = Matrix::Zero(D, frames);
  Vector weight = Vector::Zero(frames);
  for (const Index start : starts) {
    runner.encode_content(z.col(start).data());
    runner.decode(style.data());
    for (Index k = 0; k < std::min(T, frames - start); ++k) {
      const float w = static_cast<float>(std::min(k + 1, T - k));
      d::blend_add(runner.decoded().col(k).data(), w, out.col(start + k).data(), D);
      weight(start + k) += w;
    }
  }
  for (Index f = 0; f < frames; ++f) {
    d::blend_finish(out.col(f).data(), weight(f), D);
    if (m.heading_joint() >= 0) {
      const Index j = 4 * m.heading_joint();
      nmd::io::convention::restore_heading(
          out.col(f).data() + j,
          nmd::io::convention::facing_yaw(raw.col(f).data() + j, m.side_axis()));
    }
  }
  return out;
}

// Session::transfer runs a clip's windows as the columns of one batch (GEMMs,
// in passes of up to 16 windows); one window at a time runs the same sums as
// matrix-vector products, in another order. They agree to float rounding (the
// stream batch's 1e-5 per quaternion component, for the same reason), on clip
// lengths that exercise the windowing: shorter than T (padded), exactly T (one
// window), T + 1 (a second window ending at the clip's end), lengths that are
// not T plus a multiple of the hop (an extra last window), and the whole take
// (more than 16 windows: several passes, the frames shared between passes
// carried over). hop 5 on the 4-segment model does not divide T.
TEST_CASE("batched whole-clip transfer equals the transfer one window at a time",
          "[infer][parity][batch]") {
  const auto [path, hop] = GENERATE(std::make_pair(shipped_model(), Index(8)),
                                    std::make_pair(segments4_model(), Index(5)),
                                    std::make_pair(canonical_model(), Index(8)));
  const nmd::infer::Model model = load(path);
  TrainingSide train(path, walk());
  const Index D = model.config().features, T = model.config().frames;
  nmd::infer::Session session;
  REQUIRE(session.init(model, {hop}).ok());
  Vector style(model.config().style_dim);
  REQUIRE(session.encode_style(train.raw.data() + 200 * D, 64, style.data()).ok());
  const Index take = train.raw.cols();
  REQUIRE(take > T + 16 * hop);  // the whole take needs more than one pass
  for (const Index frames :
       {Index(1), Index(7), T, T + 1, T + 3 * hop + 3, Index(131), T + 16 * hop, take}) {
    INFO("frames " << frames << ", hop " << hop);
    const Matrix want = per_window_transfer(model, train.raw, frames, style, hop);
    Matrix got(D, frames);
    REQUIRE(session.transfer(train.raw.data(), frames, style.data(), got.data()).ok());
    CHECK((got - want).cwiseAbs().maxCoeff() < kTol);
  }
}

TEST_CASE("sessions on two threads give what one session gives", "[infer][threads]") {
  const nmd::infer::Model model = load(shipped_model());
  TrainingSide train(shipped_model(), walk());
  const Index D = model.config().features, S = model.config().style_dim, F = 150;
  auto run = [&](Index offset, Vector& style, Matrix& out) {
    nmd::infer::Session s;
    if (!s.init(model).ok()) return;
    for (int rep = 0; rep < 20; ++rep) {
      s.encode_style(train.raw.data() + offset * D, 64, style.data());
      s.transfer(train.raw.data(), F, style.data(), out.data());
    }
  };
  Vector style_a(S), style_b(S), alone_a(S), alone_b(S);
  Matrix out_a(D, F), out_b(D, F), solo_a(D, F), solo_b(D, F);
  run(100, alone_a, solo_a);
  run(150, alone_b, solo_b);
  std::thread a([&] { run(100, style_a, out_a); });
  std::thread b([&] { run(150, style_b, out_b); });
  a.join();
  b.join();
  CHECK(style_a == alone_a);
  CHECK(style_b == alone_b);
  CHECK(out_a == solo_a);
  CHECK(out_b == solo_b);
  CHECK(style_a != style_b);
}
