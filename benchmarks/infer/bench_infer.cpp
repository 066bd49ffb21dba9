// Latency of the inference library on one thread (docs/embedding.md): transfer
// of one clip of T frames (batch 1, one window), style encoding of one clip, and
// the per-frame cost of a stream (every frame timed: the median, the mean, and
// the frames that run a window). Medians of many repetitions; the machine is
// shared, so torch_infer.py runs PyTorch in the same run and quotes ratios.
// Usage: nmd_bench_infer [--model PATH] [--reps N] [--frames F] [--json]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cxxopts.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "nmd/infer.hpp"

// The bench also builds against the library of commits before the SIMD
// products and StreamOptions::gather_below (to time a reference binary with the
// same driver): there the "even" stream is the default one.
#if __has_include("nmd/core/kernels/simd_product.hpp")
#define NMD_BENCH_HAS_GATHER 1
const char* product_isa() {
  return nmd::kernels::product_isa_name(nmd::kernels::best_product_isa());
}
#else
#define NMD_BENCH_HAS_GATHER 0
const char* product_isa() {
  return "eigen";
}
#endif

namespace {

using nmd::infer::Index;
using Clock = std::chrono::steady_clock;

double micros(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

struct Stats {
  double median = 0, mean = 0, min = 0, p99 = 0, max = 0;
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  Stats s;
  s.median = v[v.size() / 2];
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  s.min = v.front();
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  s.max = v.back();
  return s;
}

// Smoothly varying unit quaternions (the values do not change the cost).
std::vector<float> clip(Index frames, Index joints) {
  std::vector<float> c(static_cast<std::size_t>(frames * joints * 4));
  for (Index i = 0; i < frames * joints; ++i) {
    const float a = 0.05f * static_cast<float>(i);
    float* q = c.data() + 4 * i;
    q[0] = std::cos(a), q[1] = std::sin(a) * 0.6f, q[2] = std::sin(a) * 0.8f, q[3] = 0;
  }
  return c;
}

template <typename F>
std::vector<double> time_reps(int reps, F&& fn) {
  for (int i = 0; i < 10; ++i) fn();  // warm caches and branch predictors
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(reps));
  for (int i = 0; i < reps; ++i) {
    const auto t0 = Clock::now();
    fn();
    us.push_back(micros(t0, Clock::now()));
  }
  return us;
}

}  // namespace

int main(int argc, char** argv) {
  cxxopts::Options opts("nmd_bench_infer", "latency of the NMD inference library, one thread");
  opts.add_options()("model", "checkpoint",
                     cxxopts::value<std::string>()->default_value(
                         std::string(NMD_SOURCE_DIR) + "/docs/models/nmd-bandai2.safetensors"))(
      "reps", "repetitions", cxxopts::value<int>()->default_value("2000"))(
      "frames", "frames streamed", cxxopts::value<int>()->default_value("4000"))(
      "batch-frames", "frames pushed to each stream batch",
      cxxopts::value<int>()->default_value("400"))(
      "batches", "stream batch sizes timed",
      cxxopts::value<std::vector<int>>()->default_value("1,8,64,256"))(
      "batch-gather-below",
      "StreamOptions::gather_below of the stream batches (-1: the library's default)",
      cxxopts::value<int>()->default_value("-1"))("json", "one JSON object instead of a table")(
      "h,help", "help");
  const auto args = opts.parse(argc, argv);
  if (args.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  nmd::infer::Model model;
  const nmd::infer::Status loaded = model.load_file(args["model"].as<std::string>().c_str());
  if (!loaded) {
    std::fprintf(stderr, "nmd_bench_infer: %s\n", loaded.message);
    return 1;
  }
  const int reps = args["reps"].as<int>();
  const Index T = model.config().frames, J = model.config().joints(), D = model.config().features;
  const Index stream_frames = args["frames"].as<int>();
  const std::vector<float> content = clip(std::max(T, stream_frames), J);
  std::vector<float> code(static_cast<std::size_t>(model.config().style_dim));
  std::vector<float> out(content.size());
  nmd::infer::Session session;
  nmd::infer::Stream stream;
  if (!session.init(model) || !stream.init(model) ||
      !session.encode_style(content.data(), T, code.data()) || !stream.set_style(code.data())) {
    std::fprintf(stderr, "nmd_bench_infer: init failed\n");
    return 1;
  }

  const Stats transfer =
      stats(time_reps(reps, [&] { session.transfer(content.data(), T, code.data(), out.data()); }));
  const Stats style =
      stats(time_reps(reps, [&] { session.encode_style(content.data(), T, code.data()); }));
  // 10 s of motion at 30 fps as one clip: 38 windows.
  const Stats long_clip = stats(time_reps(std::max(reps / 20, 20), [&] {
    session.transfer(content.data(), std::min<Index>(300, stream_frames), code.data(), out.data());
  }));

  // Every streamed frame timed, of the default stream (a window decoded a
  // segment at a time as segments become ready, the ready ones of all windows
  // in flight together: StreamOptions::spread and gather_below) and, interleaved
  // frame by frame so all see the same machine, of one decoding at most
  // ceil(n / hop) segments a frame (gather_below = 0, the previous default)
  // and of one decoding each window on its last frame (spread = false);
  // frames that end a window are every hop-th.
  nmd::infer::Stream burst, even;
  nmd::infer::StreamOptions burst_options, even_options;
  burst_options.spread = false;
#if NMD_BENCH_HAS_GATHER
  even_options.gather_below = 0;
#endif
  if (!burst.init(model, burst_options) || !burst.set_style(code.data()) ||
      !even.init(model, even_options) || !even.set_style(code.data())) {
    std::fprintf(stderr, "nmd_bench_infer: init failed\n");
    return 1;
  }
  for (Index t = 0; t < 2 * T; ++t) {
    stream.push_frame(content.data() + t * D, out.data());
    burst.push_frame(content.data() + t * D, out.data());
    even.push_frame(content.data() + t * D, out.data());
  }
  stream.reset();
  burst.reset();
  even.reset();
  struct Timed {
    std::vector<double> all, window_frames, plain_frames;
  } spread_us, burst_us, even_us;
  for (Index t = 0; t < stream_frames; ++t) {
    for (auto [s, timed] : {std::make_pair(&stream, &spread_us), std::make_pair(&burst, &burst_us),
                            std::make_pair(&even, &even_us)}) {
      const auto t0 = Clock::now();
      s->push_frame(content.data() + t * D, out.data());
      const double us = micros(t0, Clock::now());
      if (t < T) continue;  // warm-up frames run no window
      timed->all.push_back(us);
      ((t - (T - 1)) % stream.hop() == 0 ? timed->window_frames : timed->plain_frames)
          .push_back(us);
    }
  }
  // The cost per frame amortised over a hop (one window decode per hop
  // frames): the median over hop-frame cycles of their mean, robust to the
  // shared machine's outliers where the plain mean is not.
  const std::size_t hop = static_cast<std::size_t>(stream.hop());
  auto amortise = [hop](const std::vector<double>& all) {
    std::vector<double> cycles;
    for (std::size_t i = 0; i + hop <= all.size(); i += hop)
      cycles.push_back(std::accumulate(all.begin() + static_cast<std::ptrdiff_t>(i),
                                       all.begin() + static_cast<std::ptrdiff_t>(i + hop), 0.0) /
                       static_cast<double>(hop));
    return stats(cycles);
  };
  // The same mean per frame, estimated more robustly on a loaded machine (a
  // push descheduled for milliseconds spoils every hop cycle it falls in):
  // the mean over the hop frame phases (index mod hop) of each phase's median.
  // The work is periodic with the hop, so each phase's median is the cost of
  // that frame of the cycle.
  auto phased = [hop](const std::vector<double>& all) {
    std::vector<std::vector<double>> by(hop);
    for (std::size_t i = 0; i < all.size(); ++i) by[i % hop].push_back(all[i]);
    double sum = 0;
    for (const std::vector<double>& v : by) sum += stats(v).median;
    return sum / static_cast<double>(hop);
  };
  const Stats frame = stats(spread_us.all), win = stats(spread_us.window_frames),
              plain = stats(spread_us.plain_frames), amortised = amortise(spread_us.all);
  const Stats burst_frame = stats(burst_us.all), burst_win = stats(burst_us.window_frames),
              burst_plain = stats(burst_us.plain_frames), burst_amortised = amortise(burst_us.all);
  const Stats even_frame = stats(even_us.all), even_amortised = amortise(even_us.all);
  const double phase = phased(spread_us.all), even_phase = phased(even_us.all),
               burst_phase = phased(burst_us.all);

  // The stream's foot lock (infer/foot_lock_stream.hpp), timed per frame
  // behind the same stream. Its content is a standing pose (frame 0 held,
  // the root still): every foot joint is planted on every frame, so both
  // legs run their IK every frame, the lock's worst case. With the root
  // lowered (push's out_root, nmd_stream_push_locked_root), as recommended;
  // beside it, on a copy of each frame, a second lock on the content's root
  // (nmd_stream_push_locked), so the lowering's cost is a ratio of one run.
  Stats lock_frame, locked_stream, lock_content_root;
  Index lock_locked = 0, lock_timed = 0;
  const bool has_lock = model.has_rig();
  if (has_lock) {
    nmd::infer::FootLockStream lock, lock_kept;
    if (!lock.init(model.rig(), stream.delay(), 1.0 / 30.0) ||
        !lock_kept.init(model.rig(), stream.delay(), 1.0 / 30.0)) {
      std::fprintf(stderr, "nmd_bench_infer: foot lock init failed\n");
      return 1;
    }
    const float root[3] = {0.0f, 90.0f, 0.0f};
    std::vector<float> styled(static_cast<std::size_t>(D)), copy(styled.size());
    stream.reset();
    std::vector<double> lock_us, both_us, kept_us;
    for (Index t = 0; t < stream_frames; ++t) {
      const auto t0 = Clock::now();
      stream.push_frame(content.data() + t * D, styled.data());
      copy = styled;
      const auto t1 = Clock::now();
      float lowered[3];
      lock.push(root, content.data(), styled.data(), styled.data(), nullptr, lowered);
      const auto t2 = Clock::now();
      lock_kept.push(root, content.data(), copy.data(), copy.data());
      const auto t3 = Clock::now();
      if (t < T) continue;
      lock_us.push_back(micros(t1, t2));
      both_us.push_back(micros(t0, t1) + micros(t1, t2));
      kept_us.push_back(micros(t2, t3));
    }
    lock_frame = stats(lock_us);
    locked_stream = stats(both_us);
    lock_content_root = stats(kept_us);
    lock_locked = lock.locked_frames();
    lock_timed = stream_frames - stream.delay();  // the frames the lock emitted
  }

  // Stream batches: N characters, each its own stretch of the clip (so their
  // windows hold different frames), all with one style; a reset half-way for
  // every fourth character shifts its windows against the others', as cuts
  // in a game do. Each push is timed after the batch's warm-up.
  struct BatchRun {
    Index characters = 0;
    Stats frame, per_character, amortised;
    double phase = 0;  // per character: phased() over the pushes, / N
    std::size_t bytes = 0;
  };
  std::vector<BatchRun> batches;
  const Index batch_frames = args["batch-frames"].as<int>();
  for (const int characters : args["batches"].as<std::vector<int>>()) {
    const Index N = characters;
    nmd::infer::StreamBatch batch;
    nmd::infer::StreamOptions batch_options;
#if NMD_BENCH_HAS_GATHER
    const int gather_below = args["batch-gather-below"].as<int>();
    if (gather_below >= 0) batch_options.gather_below = gather_below;
#endif
    if (!batch.init(model, N, batch_options)) {
      std::fprintf(stderr, "nmd_bench_infer: batch init failed\n");
      return 1;
    }
    for (Index i = 0; i < N; ++i) batch.set_style(i, code.data());
    std::vector<float> in(static_cast<std::size_t>(D * N)), res(in.size());
    std::vector<double> us;
    const Index available = static_cast<Index>(content.size()) / D;
    for (Index t = 0; t < batch_frames + 2 * T; ++t) {
      for (Index i = 0; i < N; ++i) {
        const Index f = (t + 5 * i) % available;
        std::copy(content.begin() + f * D, content.begin() + (f + 1) * D, in.begin() + i * D);
        if (i % 4 == 3 && t == T + batch_frames / 2) batch.reset(i);
      }
      const auto t0 = Clock::now();
      batch.push(in.data(), res.data());
      const double elapsed = micros(t0, Clock::now());
      if (t >= 2 * T) us.push_back(elapsed);
    }
    BatchRun run;
    run.characters = N;
    run.frame = stats(us);
    run.amortised = amortise(us);  // over hop-frame cycles, as the stream's (and PyTorch's)
    run.amortised.median /= static_cast<double>(N);
    run.phase = phased(us) / static_cast<double>(N);
    for (double& u : us) u /= static_cast<double>(N);
    run.per_character = stats(us);
    run.bytes = batch.memory_bytes();
    batches.push_back(run);
  }

  if (args.count("json")) {
    std::printf(
        "{\"transfer_clip_us\": %.3f, \"transfer_clip_min_us\": %.3f, \"style_clip_us\": %.3f, "
        "\"style_clip_min_us\": %.3f, \"transfer_300_us\": %.3f, \"stream_frame_median_us\": %.3f, "
        "\"stream_frame_mean_us\": %.3f, \"stream_frame_amortised_us\": %.3f, "
        "\"stream_window_frame_us\": %.3f, "
        "\"stream_other_frame_us\": %.3f, \"stream_frame_p99_us\": %.3f, \"stream_frame_max_us\": "
        "%.3f, "
        "\"frames\": %lld, \"hop\": %lld, \"delay\": %lld, \"weight_bytes\": %zu, "
        "\"session_bytes\": %zu, \"stream_bytes\": %zu, \"lock_frame_median_us\": %.3f, "
        "\"lock_frame_p99_us\": %.3f, \"lock_frame_max_us\": %.3f, "
        "\"locked_stream_frame_median_us\": %.3f, \"locked_stream_frame_p99_us\": %.3f, "
        "\"lock_content_root_frame_median_us\": %.3f, "
        "\"burst_frame_median_us\": %.3f, \"burst_frame_amortised_us\": %.3f, "
        "\"burst_window_frame_us\": %.3f, \"burst_other_frame_us\": %.3f, "
        "\"burst_frame_p99_us\": %.3f, \"burst_frame_max_us\": %.3f, "
        "\"even_frame_median_us\": %.3f, \"even_frame_amortised_us\": %.3f, "
        "\"even_frame_p99_us\": %.3f, \"even_frame_max_us\": %.3f, \"product_isa\": \"%s\", "
        "\"stream_frame_phase_us\": %.3f, \"even_frame_phase_us\": %.3f, "
        "\"burst_frame_phase_us\": %.3f, "
        "\"batches\": [",
        transfer.median, transfer.min, style.median, style.min, long_clip.median, frame.median,
        frame.mean, amortised.median, win.median, plain.median, frame.p99, frame.max,
        static_cast<long long>(T), static_cast<long long>(stream.hop()),
        static_cast<long long>(stream.delay()), model.weight_bytes(), session.memory_bytes(),
        stream.memory_bytes(), lock_frame.median, lock_frame.p99, lock_frame.max,
        locked_stream.median, locked_stream.p99, lock_content_root.median, burst_frame.median,
        burst_amortised.median, burst_win.median, burst_plain.median, burst_frame.p99,
        burst_frame.max, even_frame.median, even_amortised.median, even_frame.p99, even_frame.max,
        product_isa(), phase, even_phase, burst_phase);
    for (std::size_t k = 0; k < batches.size(); ++k) {
      const BatchRun& b = batches[k];
      std::printf(
          "%s{\"characters\": %lld, \"frame_median_us\": %.3f, \"frame_p99_us\": %.3f, "
          "\"frame_max_us\": %.3f, \"character_median_us\": %.3f, \"character_mean_us\": %.3f, "
          "\"character_p99_us\": %.3f, \"character_max_us\": %.3f, \"character_amortised_us\": "
          "%.3f, \"character_phase_us\": %.3f, \"bytes\": %zu}",
          k ? ", " : "", static_cast<long long>(b.characters), b.frame.median, b.frame.p99,
          b.frame.max, b.per_character.median, b.per_character.mean, b.per_character.p99,
          b.per_character.max, b.amortised.median, b.phase, b.bytes);
    }
    std::printf("]}\n");
    return 0;
  }
  std::printf("NMD inference, one thread, %s (T=%lld, D=%lld), %d reps\n",
              args["model"].as<std::string>().c_str(), static_cast<long long>(T),
              static_cast<long long>(D), reps);
  std::printf("  transfer of one %lld-frame clip  median %8.1f us  (min %.1f)\n",
              static_cast<long long>(T), transfer.median, transfer.min);
  std::printf("  style code of one %lld-frame clip median %8.1f us  (min %.1f)\n",
              static_cast<long long>(T), style.median, style.min);
  std::printf("  transfer of a 300-frame clip    median %8.1f us\n", long_clip.median);
  std::printf("  products: %s\n", product_isa());
  std::printf(
      "  stream (hop %lld, delay %lld): per frame median %.2f us, amortised %.2f us, mean %.2f "
      "us; frames running a window %.1f us, the others %.2f us; p99 %.1f us, max %.1f us\n",
      static_cast<long long>(stream.hop()), static_cast<long long>(stream.delay()), frame.median,
      amortised.median, frame.mean, win.median, plain.median, frame.p99, frame.max);
  std::printf(
      "  the same, at most ceil(n / hop) segments a frame (gather_below = 0): per frame median "
      "%.2f us, amortised %.2f us; p99 %.1f us, max %.1f us\n",
      even_frame.median, even_amortised.median, even_frame.p99, even_frame.max);
  std::printf(
      "  the same, each window decoded on its last frame (spread = false): per frame median "
      "%.2f us, amortised %.2f us; frames running a window %.1f us, the others %.2f us; p99 "
      "%.1f us, max %.1f us\n",
      burst_frame.median, burst_amortised.median, burst_win.median, burst_plain.median,
      burst_frame.p99, burst_frame.max);
  if (has_lock)
    std::printf(
        "  stream foot lock (both legs locked on every frame, %lld of %lld ankle-frames fully): "
        "per frame median %.2f us, p99 %.2f us, max %.1f us; stream + lock median %.2f us, p99 "
        "%.1f us; the same lock on the content's root (no lowering) median %.2f us, p99 %.2f us\n",
        static_cast<long long>(lock_locked), static_cast<long long>(2 * lock_timed),
        lock_frame.median, lock_frame.p99, lock_frame.max, locked_stream.median, locked_stream.p99,
        lock_content_root.median, lock_content_root.p99);
  for (const BatchRun& b : batches)
    std::printf(
        "  stream batch of %3lld characters: per push median %9.1f us, p99 %9.1f us, max %9.1f "
        "us; per character per frame median %6.2f us, p99 %6.2f us, max %6.2f us, mean by "
        "phase %6.2f us (%zu bytes)\n",
        static_cast<long long>(b.characters), b.frame.median, b.frame.p99, b.frame.max,
        b.per_character.median, b.per_character.p99, b.per_character.max, b.phase, b.bytes);
  std::printf("  memory: model %zu bytes, a session %zu bytes, a stream %zu bytes\n",
              model.weight_bytes(), session.memory_bytes(), stream.memory_bytes());
  return 0;
}
