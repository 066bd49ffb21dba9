// nmd_bench_kernels: times the fused LSTM(124 -> 128) and GRU(256 -> 128) layers
// over T = 32 steps, forward and forward+backward, at several batch sizes on 1
// and 2 threads; reports median and minimum time, GFLOP/s of the matrix
// products, and the share of the machine's matrix-product peak measured at start
// (Eigen GEMMs on 1 and 2 threads). With --op nmd (or all) it also times one whole
// NMD training iteration (neutral + coupled phase) at the spec's defaults.
// Dimensions: I input, H hidden, B batch, T steps.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <cxxopts.hpp>

#ifdef __linux__
#include <unistd.h>
#endif

#include "nmd/core/error.hpp"
#include "nmd/core/kernels/gru.hpp"
#include "nmd/core/kernels/lstm.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/lstm.hpp"
#include "nmd/model/config.hpp"
#include "nmd/model/model.hpp"
#include "nmd/model/sampler.hpp"
#include "nmd/model/train_step.hpp"

namespace {

using nmd::Index;
using nmd::Matrix;

struct Config {
  std::vector<std::string> ops{"lstm", "gru", "nmd"};
  std::vector<Index> batches{1, 16, 32, 64, 256};
  std::vector<int> threads{1, 2};
  int reps = 50;
  Index steps = 32;
  bool json = false;
  bool breakdown = false;
  bool skip_peak = false;
};

template <typename T>
std::vector<T> parse_list(const std::string& text, const char* option) {
  std::vector<T> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::stringstream one(item);
    T v{};
    if (!(one >> v) || !one.eof())
      throw nmd::UsageError(nmd::cat("--", option, ": bad value '", item, "'"));
    out.push_back(v);
  }
  if (out.empty()) throw nmd::UsageError(nmd::cat("--", option, ": empty list"));
  return out;
}

Config parse_args(int argc, char** argv) {
  cxxopts::Options opts("nmd_bench_kernels",
                        "Times the fused LSTM and GRU kernels and one NMD training iteration");
  opts.add_options()("op", "lstm, gru, nmd or all",
                     cxxopts::value<std::string>()->default_value("all"))(
      "batch", "comma-separated batch sizes",
      cxxopts::value<std::string>()->default_value("1,16,32,64,256"))(
      "threads", "comma-separated thread counts",
      cxxopts::value<std::string>()->default_value("1,2"))(
      "reps", "timed repetitions per case", cxxopts::value<int>()->default_value("50"))(
      "steps", "sequence length T", cxxopts::value<Index>()->default_value("32"))(
      "json", "print one JSON array instead of a table")(
      "breakdown", "1 thread: time the layer, the bare kernel and its GEMMs alone")(
      "skip-peak", "do not measure the matrix-product peak (for profiling runs)")("h,help",
                                                                                  "show this help");
  const auto r = opts.parse(argc, argv);
  if (r.count("help")) {
    std::cout << opts.help() << "\n";
    std::exit(0);
  }
  Config c;
  const std::string op = r["op"].as<std::string>();
  if (op == "lstm" || op == "gru" || op == "nmd")
    c.ops = {op};
  else if (op != "all")
    throw nmd::UsageError("--op: expected lstm, gru, nmd or all, got '" + op + "'");
  c.batches = parse_list<Index>(r["batch"].as<std::string>(), "batch");
  c.threads = parse_list<int>(r["threads"].as<std::string>(), "threads");
  c.reps = r["reps"].as<int>();
  c.steps = r["steps"].as<Index>();
  c.json = r.count("json") != 0;
  c.breakdown = r.count("breakdown") != 0;
  c.skip_peak = r.count("skip-peak") != 0;
  for (Index b : c.batches)
    if (b < 1) throw nmd::UsageError("--batch: sizes must be >= 1");
  for (int t : c.threads)
    if (t < 1) throw nmd::UsageError("--threads: counts must be >= 1");
  if (c.reps < 1 || c.steps < 1) throw nmd::UsageError("--reps and --steps must be >= 1");
  return c;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Timing {
  double median_ms, min_ms;
};

// Median and minimum milliseconds of fn over reps runs, after 3 warm-up runs
// (which size every buffer).
template <typename Fn>
Timing time_ms(int reps, Fn&& fn) {
  for (int i = 0; i < 3; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < reps; ++i) {
    const double t0 = now_s();
    fn();
    ms.push_back((now_s() - t0) * 1e3);
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms.front()};
}

// The median alone.
template <typename Fn>
double median_ms(int reps, Fn&& fn) {
  return time_ms(reps, std::forward<Fn>(fn)).median_ms;
}

// The matrix-product peak: each of n threads runs its own 512 x 256 x 1024 Eigen
// GEMM (the shape of an LSTM input projection at B = 32) repeatedly; the best
// aggregate GFLOP/s of several trials.
double measure_peak(int n) {
  const Index M = 512, K = 256, N = 1024, reps = 20;
  std::vector<Matrix> a(n, Matrix::Random(M, K)), b(n, Matrix::Random(K, N)), c(n, Matrix(M, N));
  double best = 0;
  for (int trial = 0; trial < 5; ++trial) {
    std::atomic<int> ready{0};
    std::vector<std::thread> pool;
    double t0 = 0;
    auto work = [&](int k) {
      ready.fetch_add(1);
      while (ready.load() < n) {
      }
      for (Index r = 0; r < reps; ++r) c[k].noalias() = a[k] * b[k];
    };
    t0 = now_s();
    for (int k = 1; k < n; ++k) pool.emplace_back(work, k);
    work(0);
    for (auto& t : pool) t.join();
    const double dt = now_s() - t0;
    best = std::max(best, 2.0 * M * N * K * reps * n / dt * 1e-9);
  }
  return best;
}

// L = sum(y .* w): the benchmark's loss, a node of its own (no generic ops needed).
class WeightedSum final : public nmd::ag::CustomOp {
 public:
  explicit WeightedSum(const Matrix& w) : w_(w) {}
  nmd::ag::Var apply(nmd::ag::Var y) {
    const nmd::ag::Var out = y.tape->push_custom("bench.wsum", 1, 1, {y}, this);
    y.tape->mutable_value(out)(0, 0) = (y.value().array() * w_.array()).sum();
    return out;
  }
  void backward(nmd::ag::Tape& tape, const nmd::ag::Node& self) override {
    tape.grad(self.inputs[0]) += self.grad(0, 0) * w_;  // dL/dy = g * w
  }

 private:
  const Matrix& w_;
};

struct Result {
  std::string op, pass;
  Index B, T, I, H;
  int threads;
  double median_ms, min_ms, gflops, peak_gflops;
  double clips_per_s() const { return static_cast<double>(B) / (median_ms * 1e-3); }
};

// GEMM FLOPs (2 M N K per product) of one pass over T steps without initial
// state and with an input that needs no gradient (as the PyTorch comparison):
// forward W_ih x (all steps) + W_hh h (T-1 steps); backward dW_ih, dW_hh and
// W_hh^T dgates (T-1 steps each).
double gemm_flops(Index G, Index I, Index H, Index B, Index T, bool backward) {
  const double fwd = 2.0 * G * I * T * B + 2.0 * G * H * (T - 1) * B;
  const double bwd = 2.0 * G * I * T * B + 2.0 * G * H * (T - 1) * B + 2.0 * H * G * (T - 1) * B;
  return backward ? fwd + bwd : fwd;
}

template <class Layer>
void run_case(const char* op, Index I, Index H, Index G, Index B, int threads, const Config& cfg,
              double peak, std::vector<Result>& out) {
  const Index T = cfg.steps;
  nmd::Rng rng(1);
  Layer layer("bench", I, H, rng);
  layer.set_num_threads(threads);
  nmd::ag::Param x("x", I, T * B);  // bound without a copy; needs no gradient
  x.requires_grad = false;
  rng.fill_uniform(x.value, -1, 1);
  Matrix w(H, T * B);
  rng.fill_uniform(w, -1, 1);
  WeightedSum loss(w);
  nmd::ag::Tape tape;
  for (int pass = 0; pass < 2; ++pass) {
    const bool bwd = pass == 1;
    auto step = [&] {
      tape.clear();
      if (bwd) {
        for (auto* p : layer.params()) p->zero_grad();
        tape.backward(loss.apply(layer.forward(tape.param(x), B).y));
      } else {
        nmd::ag::NoGradGuard guard(tape);
        layer.forward(tape.param(x), B);
      }
    };
    const Timing t = time_ms(cfg.reps, step);
    out.push_back({op, bwd ? "fwd_bwd" : "fwd", B, T, I, H, threads, t.median_ms, t.min_ms,
                   gemm_flops(G, I, H, B, T, bwd) / (t.median_ms * 1e-3) * 1e-9, peak});
  }
}

// 2 M N K: the FLOPs of one M x K times K x N product.
double mm(Index m, Index n, Index k) {
  return 2.0 * m * n * k;
}

// GEMM FLOPs of one encoder pass (Nmd::encode_content / encode_style): LSTM(D -> H)
// over T steps, input without gradient, then heads Linear(s) (H -> out) on the last
// step; backward adds the heads' dW and dh.
double encoder_flops(Index D, Index H, Index out, Index B, Index T, bool bwd) {
  return gemm_flops(4 * H, D, H, B, T, bwd) + mm(out, B, H) * (bwd ? 3 : 1);
}

// GEMM FLOPs of one decoder pass (Nmd::decode) on a code I x B: init(I -> H),
// GRU(I -> H) on the constant code over T steps from h0, out(H -> D) on every step.
// Backward, as the kernels run it (a frozen GRU's weight gradients still go to a
// scratch target, a frozen Linear's are skipped): out's dY and (trained) dW; the
// GRU's W_hh^T dgates and dW_hh over T steps (h0 included), dW_ih, and W_ih^T dgsum
// when the code needs a gradient; init's (trained) dW and (code) dx.
double decoder_flops(Index I, Index H, Index D, Index B, Index T, bool bwd, bool train,
                     bool dcode) {
  const Index G = 3 * H;
  double f = mm(H, B, I) + mm(G, B, I) + T * mm(G, B, H) + mm(D, T * B, H);
  if (!bwd) return f;
  f += mm(H, T * B, D) + 2 * T * mm(G, B, H) + mm(G, I, B);
  if (train) f += mm(D, H, T * B) + mm(H, I, B);
  if (dcode) f += mm(I, B, G) + mm(I, B, H);
  return f;
}

// GEMM FLOPs of TrainStep::train_iteration with both phases and the clustering
// losses (which need no products): neutral phase E_C forward, G_N forward+backward
// on a constant code; coupled phase E_C, E_S and G_M forward+backward, and the
// frozen G_N forward+backward to its code. Element-wise work is not counted.
double nmd_iteration_flops(const nmd::NmdConfig& c) {
  const Index D = c.features, H = c.hidden, B = c.batch, T = c.frames;
  const Index C = c.content_dim, S = c.style_dim;
  const double neutral =
      encoder_flops(D, H, 2 * C, B, T, false) + decoder_flops(C, H, D, B, T, true, true, false);
  const double coupled = encoder_flops(D, H, 2 * C, B, T, true) +
                         encoder_flops(D, H, S, B, T, true) +
                         decoder_flops(C + S, H, D, B, T, true, true, true) +
                         decoder_flops(C, H, D, B, T, true, false, true);
  return neutral + coupled;
}

// One whole NMD training iteration (neutral phase + coupled phase, Adam, clipping)
// at the spec's defaults (D = 84, T = 32, B = 64, H = 128, codes 128, K = 4) on a
// fixed random batch with fixed noise, and triplets drawn from a 4 styles x 4
// contents grid with B / 16 windows per cell (the sampler's layout). The model keeps
// training on the same batch, as torch_nmd_iteration.py does. GFLOP/s from
// nmd_iteration_flops.
void run_nmd(int threads, const Config& cfg, double peak, std::vector<Result>& out) {
  const nmd::NmdConfig c;
  nmd::Nmd model(c, 1);
  model.set_num_threads(threads);
  nmd::TrainStep trainer(model);
  const Index B = c.batch, T = c.frames, D = c.features;
  nmd::Rng rng(2);
  Matrix batch(D, T * B), eps(c.content_dim, B);
  rng.fill_normal(batch);
  rng.fill_normal(eps);
  const Index per_cell = B / (c.grid_styles * c.grid_contents);
  std::vector<int> styles(static_cast<std::size_t>(B)), contents(styles.size());
  for (Index i = 0; i < B; ++i) {
    styles[static_cast<std::size_t>(i)] = static_cast<int>(i / per_cell / c.grid_contents);
    contents[static_cast<std::size_t>(i)] = static_cast<int>(i / per_cell % c.grid_contents);
  }
  const nmd::Triplets triplets = nmd::draw_triplets(styles, contents, c.triplets, rng);
  const Timing t = time_ms(cfg.reps, [&] { trainer.train_iteration(batch, eps, triplets); });
  out.push_back({"nmd", "train_iter", B, T, D, c.hidden, threads, t.median_ms, t.min_ms,
                 nmd_iteration_flops(c) / (t.median_ms * 1e-3) * 1e-9, peak});
}

// The profile by subtraction, one thread, forward+backward: (a) the layer on the
// tape, (b) the bare kernels (no tape, no layer), (c) only the kernels' matrix
// products on buffers of the same shapes. (c) is the GEMM time, (b) - (c) the
// element-wise passes and copies, (a) - (b) the tape and layer overhead.
template <class Layer>
void breakdown(const char* op, Index I, Index H, Index G, Index B, const Config& cfg) {
  const Index T = cfg.steps;
  nmd::Rng rng(1);
  Layer layer("bench", I, H, rng);
  layer.set_num_threads(1);
  nmd::ag::Param x("x", I, T * B);
  x.requires_grad = false;
  rng.fill_uniform(x.value, -1, 1);
  Matrix w(H, T * B);
  rng.fill_uniform(w, -1, 1);
  WeightedSum loss(w);
  nmd::ag::Tape tape;
  const double t_layer = median_ms(cfg.reps, [&] {
    tape.clear();
    for (auto* p : layer.params()) p->zero_grad();
    tape.backward(loss.apply(layer.forward(tape.param(x), B).y));
  });

  const nmd::kernels::SeqShape s{I, H, B, T, false};
  Matrix y(H, T * B), c_last(H, B), g[4];
  for (int j = 0; j < 4; ++j)
    g[j] = Matrix::Zero(layer.params()[j]->rows(), layer.params()[j]->cols());
  double t_kernel = 0;
  if constexpr (std::is_same_v<Layer, nmd::layers::LSTM>) {
    const nmd::kernels::LstmParams<float> p{layer.weight_ih_l0.value, layer.weight_hh_l0.value,
                                            layer.bias_ih_l0.value, layer.bias_hh_l0.value};
    nmd::kernels::LstmGrads<float> gr{g[0], g[1], g[2], g[3]};
    nmd::kernels::LstmWorkspace<float> ws;
    t_kernel = median_ms(cfg.reps, [&] {
      nmd::kernels::lstm_forward<float>(p, x.value, s, nullptr, nullptr, y, c_last, ws);
      nmd::kernels::lstm_backward<float>(p, x.value, s, nullptr, nullptr, y, w, nullptr, gr,
                                         nullptr, nullptr, nullptr, ws);
    });
  } else {
    const nmd::kernels::GruParams<float> p{layer.weight_ih_l0.value, layer.weight_hh_l0.value,
                                           layer.bias_ih_l0.value, layer.bias_hh_l0.value};
    nmd::kernels::GruGrads<float> gr{g[0], g[1], g[2], g[3]};
    nmd::kernels::GruWorkspace<float> ws;
    t_kernel = median_ms(cfg.reps, [&] {
      nmd::kernels::gru_forward<float>(p, x.value, s, nullptr, y, ws);
      nmd::kernels::gru_backward<float>(p, x.value, s, nullptr, y, w, gr, nullptr, nullptr, ws);
    });
  }

  // The same products, nothing else.
  const Matrix& wih = layer.weight_ih_l0.value;
  const Matrix& whh = layer.weight_hh_l0.value;
  Matrix gates(G, T * B), dgates = Matrix::Random(G, T * B), dh(H, B);
  const double t_gemm = median_ms(cfg.reps, [&] {
    gates.noalias() = wih * x.value;
    for (Index t = 1; t < T; ++t)
      gates.middleCols(t * B, B).noalias() += whh * y.middleCols((t - 1) * B, B);
    for (Index t = T - 1; t > 0; --t) dh.noalias() = whh.transpose() * dgates.middleCols(t * B, B);
    g[1].noalias() += dgates.rightCols((T - 1) * B) * y.leftCols((T - 1) * B).transpose();
    g[0].noalias() += dgates * x.value.transpose();
  });
  const double flops = gemm_flops(G, I, H, B, T, true);
  std::printf("%-5s %5ld | %9.3f %9.3f %9.3f | %7.1f%% %7.1f%% %7.1f%% | %8.1f %8.1f\n", op,
              static_cast<long>(B), t_layer, t_kernel, t_gemm, 100 * t_gemm / t_layer,
              100 * (t_kernel - t_gemm) / t_layer, 100 * (t_layer - t_kernel) / t_layer,
              flops / (t_gemm * 1e-3) * 1e-9, flops / (t_layer * 1e-3) * 1e-9);
}

int run(int argc, char** argv) {
  const Config cfg = parse_args(argc, argv);
  if (cfg.breakdown) {
    std::printf("fwd_bwd, 1 thread, T=%ld, medians of %d runs (ms); shares of the layer's time\n",
                static_cast<long>(cfg.steps), cfg.reps);
    std::printf("%-5s %5s | %9s %9s %9s | %8s %8s %8s | %8s %8s\n", "op", "B", "layer", "kernel",
                "GEMMs", "GEMM", "elemwise", "tape", "GF/s GEMM", "GF/s all");
    for (const std::string& op : cfg.ops)
      for (Index B : cfg.batches) {
        if (op == "nmd") break;  // no breakdown of the whole iteration
        if (op == "lstm")
          breakdown<nmd::layers::LSTM>("lstm", 124, 128, 4 * 128, B, cfg);
        else
          breakdown<nmd::layers::GRU>("gru", 256, 128, 3 * 128, B, cfg);
      }
    return 0;
  }
  std::vector<double> peak(1 + *std::max_element(cfg.threads.begin(), cfg.threads.end()), 0.0);
  for (int t : cfg.threads)
    peak[static_cast<std::size_t>(t)] = cfg.skip_peak ? std::nan("") : measure_peak(t);
  std::vector<Result> results;
  for (const std::string& op : cfg.ops) {
    if (op == "nmd") {  // the spec's batch, not --batch
      for (int t : cfg.threads) run_nmd(t, cfg, peak[static_cast<std::size_t>(t)], results);
      continue;
    }
    for (Index B : cfg.batches)
      for (int t : cfg.threads) {
        const double pk = peak[static_cast<std::size_t>(t)];
        if (op == "lstm")
          run_case<nmd::layers::LSTM>("lstm", 124, 128, 4 * 128, B, t, cfg, pk, results);
        else
          run_case<nmd::layers::GRU>("gru", 256, 128, 3 * 128, B, t, cfg, pk, results);
      }
  }
  if (cfg.json) {
    std::printf("[\n");
    for (std::size_t k = 0; k < results.size(); ++k) {
      const Result& r = results[k];
      std::printf(
          "  {\"op\": \"%s\", \"pass\": \"%s\", \"B\": %ld, \"T\": %ld, \"I\": %ld, \"H\": %ld, "
          "\"threads\": %d, \"median_ms\": %.4f, \"min_ms\": %.4f, \"gflops\": %.2f, "
          "\"peak_gflops\": %.2f, \"peak_share\": %.4f, \"clips_per_s\": %.2f}%s\n",
          r.op.c_str(), r.pass.c_str(), static_cast<long>(r.B), static_cast<long>(r.T),
          static_cast<long>(r.I), static_cast<long>(r.H), r.threads, r.median_ms, r.min_ms,
          r.gflops, r.peak_gflops, r.gflops / r.peak_gflops, r.clips_per_s(),
          k + 1 < results.size() ? "," : "");
    }
    std::printf("]\n");
    return 0;
  }
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  std::printf("OMP_WAIT_POLICY=%s\n", policy ? policy : "(unset)");
  for (int t : cfg.threads)
    std::printf("matrix-product peak (Eigen GEMM 512x256x1024), %d thread(s): %.1f GFLOP/s\n", t,
                peak[static_cast<std::size_t>(t)]);
  std::printf("\n%-5s %-10s %5s %4s %4s %4s %8s %11s %9s %9s %7s %9s\n", "op", "pass", "B", "T",
              "I", "H", "threads", "median_ms", "min_ms", "GFLOP/s", "%peak", "clips/s");
  for (const Result& r : results)
    std::printf("%-5s %-10s %5ld %4ld %4ld %4ld %8d %11.3f %9.3f %9.1f %6.1f%% %9.1f\n",
                r.op.c_str(), r.pass.c_str(), static_cast<long>(r.B), static_cast<long>(r.T),
                static_cast<long>(r.I), static_cast<long>(r.H), r.threads, r.median_ms, r.min_ms,
                r.gflops, 100.0 * r.gflops / r.peak_gflops, r.clips_per_s());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef __linux__
  // The machine is shared: OpenMP threads that spin while they wait take the CPU
  // from the thread they wait for (measured: 2-thread runs 3x slower than 1-thread
  // under load). libgomp reads the policy at start-up, so re-run ourselves with
  // OMP_WAIT_POLICY=passive unless the caller chose a policy.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);  // returns only on failure: run as we are
  }
#endif
  try {
    return run(argc, argv);
  } catch (const nmd::UsageError& e) {
    std::fprintf(stderr, "nmd_bench_kernels: %s\n", e.what());
    return 2;
  } catch (const cxxopts::exceptions::exception& e) {
    std::fprintf(stderr, "nmd_bench_kernels: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nmd_bench_kernels: %s\n", e.what());
    return 1;
  }
}
