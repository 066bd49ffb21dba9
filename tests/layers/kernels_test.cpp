// The pure kernels (core/kernels): tuned versions against the plain reference
// versions, and finite-difference gradient checks in double (central
// differences, reduced through asymmetric random weights).
#include <catch2/catch.hpp>

#include <functional>

#include "common/fixture.hpp"
#include "layers/kernels_noexcept.hpp"
#include "nmd/core/kernels/gru.hpp"
#include "nmd/core/kernels/linear.hpp"
#include "nmd/core/kernels/lstm.hpp"
#include "nmd/core/kernels/simd_product.hpp"
#include "nmd/core/random.hpp"

namespace k = nmd::kernels;
using nmd::Index;
using nmd::MatrixD;
using nmd::test::max_rel_error;

namespace {

MatrixD randu(nmd::Rng& rng, Index r, Index c, double a = 0.5) {
  MatrixD m(r, c);
  rng.fill_uniform(m, -a, a);
  return m;
}

// Central-difference gradient of loss() with respect to every entry of m,
// compared with the analytic gradient; returns the worst relative error.
double fd_check(MatrixD& m, const MatrixD& analytic, const std::function<double()>& loss) {
  const double eps = 1e-6;
  MatrixD numeric(m.rows(), m.cols());
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i) {
      const double keep = m(i, j);
      m(i, j) = keep + eps;
      const double up = loss();
      m(i, j) = keep - eps;
      const double down = loss();
      m(i, j) = keep;
      numeric(i, j) = (up - down) / (2 * eps);
    }
  return max_rel_error(analytic, numeric, 1e-2);
}

struct RnnCase {
  Index I, H, B, T;
  bool state, constant;
};

// Everything one recurrent kernel test needs, in double.
struct RnnData {
  k::SeqShape s;
  MatrixD w_ih, w_hh, b_ih, b_hh, x, h0, c0, wy, wc;
  RnnData(const RnnCase& c, Index gates, std::uint64_t seed) {
    nmd::Rng rng(seed);
    s = {c.I, c.H, c.B, c.T, c.constant};
    w_ih = randu(rng, gates * c.H, c.I);
    w_hh = randu(rng, gates * c.H, c.H);
    b_ih = randu(rng, gates * c.H, 1);
    b_hh = randu(rng, gates * c.H, 1);
    x = randu(rng, c.I, s.x_cols(), 1.0);
    h0 = c.state ? randu(rng, c.H, c.B) : MatrixD();
    c0 = c.state ? randu(rng, c.H, c.B) : MatrixD();
    wy = randu(rng, c.H, c.T * c.B, 1.0);  // asymmetric weights of the reduction
    wc = randu(rng, c.H, c.B, 1.0);
  }
  const double* h0p() const { return h0.size() ? h0.data() : nullptr; }
  const double* c0p() const { return c0.size() ? c0.data() : nullptr; }
};

const RnnCase kCases[] = {{3, 4, 2, 3, true, false},
                          {5, 7, 1, 1, false, false},
                          {2, 3, 3, 5, true, true},
                          {4, 5, 2, 4, false, true}};

}  // namespace

TEST_CASE("LSTM kernel matches the plain reference", "[layers][lstm_kernel]") {
  const RnnCase c = GENERATE(RnnCase{3, 4, 2, 3, true, false}, RnnCase{5, 7, 1, 1, false, false},
                             RnnCase{6, 9, 5, 7, true, true}, RnnCase{8, 16, 3, 6, false, false});
  RnnData d(c, 4, 7);
  const k::LstmParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
  k::LstmWorkspace<double> ws;
  MatrixD y(c.H, c.T * c.B), c_last(c.H, c.B), y_ref, c_ref;
  k::lstm_forward<double>(p, d.x, d.s, d.h0p(), d.c0p(), y, c_last, ws);
  k::reference::lstm_forward<double>(p, d.x, d.s, d.h0, d.c0, y_ref, c_ref);
  CHECK(max_rel_error(y, y_ref) < 1e-12);
  CHECK(max_rel_error(c_last, c_ref) < 1e-12);

  MatrixD g[4], gr[4];
  for (int j = 0; j < 4; ++j) {
    const MatrixD& w = j == 0 ? d.w_ih : j == 1 ? d.w_hh : j == 2 ? d.b_ih : d.b_hh;
    g[j] = MatrixD::Zero(w.rows(), w.cols());
    gr[j] = g[j];
  }
  k::LstmGrads<double> grads{g[0], g[1], g[2], g[3]}, grads_ref{gr[0], gr[1], gr[2], gr[3]};
  MatrixD dx(c.I, d.s.x_cols()), dh0(c.H, c.B), dc0(c.H, c.B), dx_r, dh0_r, dc0_r;
  k::lstm_backward<double>(p, d.x, d.s, d.h0p(), d.c0p(), y, d.wy, d.wc.data(), grads, dx.data(),
                           dh0.data(), dc0.data(), ws);
  k::reference::lstm_backward<double>(p, d.x, d.s, d.h0, d.c0, d.wy, d.wc, grads_ref, dx_r, dh0_r,
                                      dc0_r);
  for (int j = 0; j < 4; ++j) CHECK(max_rel_error(g[j], gr[j]) < 1e-12);
  CHECK(max_rel_error(dx, dx_r) < 1e-12);
  CHECK(max_rel_error(dh0, dh0_r) < 1e-12);
  CHECK(max_rel_error(dc0, dc0_r) < 1e-12);
}

TEST_CASE("GRU kernel matches the plain reference", "[layers][gru_kernel]") {
  const RnnCase c = GENERATE(RnnCase{3, 4, 2, 3, true, false}, RnnCase{5, 7, 1, 1, false, false},
                             RnnCase{6, 9, 5, 7, true, true}, RnnCase{8, 16, 3, 6, false, false});
  RnnData d(c, 3, 8);
  const k::GruParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
  k::GruWorkspace<double> ws;
  MatrixD y(c.H, c.T * c.B), y_ref;
  k::gru_forward<double>(p, d.x, d.s, d.h0p(), y, ws);
  k::reference::gru_forward<double>(p, d.x, d.s, d.h0, y_ref);
  CHECK(max_rel_error(y, y_ref) < 1e-12);

  MatrixD g[4], gr[4];
  for (int j = 0; j < 4; ++j) {
    const MatrixD& w = j == 0 ? d.w_ih : j == 1 ? d.w_hh : j == 2 ? d.b_ih : d.b_hh;
    g[j] = MatrixD::Zero(w.rows(), w.cols());
    gr[j] = g[j];
  }
  k::GruGrads<double> grads{g[0], g[1], g[2], g[3]}, grads_ref{gr[0], gr[1], gr[2], gr[3]};
  MatrixD dx(c.I, d.s.x_cols()), dh0(c.H, c.B), dx_r, dh0_r;
  k::gru_backward<double>(p, d.x, d.s, d.h0p(), y, d.wy, grads, dx.data(), dh0.data(), ws);
  k::reference::gru_backward<double>(p, d.x, d.s, d.h0, d.wy, grads_ref, dx_r, dh0_r);
  for (int j = 0; j < 4; ++j) CHECK(max_rel_error(g[j], gr[j]) < 1e-12);
  CHECK(max_rel_error(dx, dx_r) < 1e-12);
  CHECK(max_rel_error(dh0, dh0_r) < 1e-12);
}

TEST_CASE("LSTM kernel gradients match central differences", "[layers][lstm_kernel]") {
  for (const RnnCase& c : kCases) {
    RnnData d(c, 4, 11);
    k::LstmWorkspace<double> ws;
    MatrixD y(c.H, c.T * c.B), c_last(c.H, c.B);
    auto loss = [&] {  // L = sum(wy .* y) + sum(wc .* c_T)
      const k::LstmParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
      k::lstm_forward<double>(p, d.x, d.s, d.h0p(), d.c0p(), y, c_last, ws);
      return (d.wy.array() * y.array()).sum() + (d.wc.array() * c_last.array()).sum();
    };
    loss();
    MatrixD g[4] = {MatrixD::Zero(d.w_ih.rows(), d.w_ih.cols()),
                    MatrixD::Zero(d.w_hh.rows(), d.w_hh.cols()), MatrixD::Zero(d.b_ih.rows(), 1),
                    MatrixD::Zero(d.b_hh.rows(), 1)};
    k::LstmGrads<double> grads{g[0], g[1], g[2], g[3]};
    MatrixD dx(c.I, d.s.x_cols()), dh0(c.H, c.B), dc0(c.H, c.B);
    const k::LstmParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
    k::lstm_backward<double>(p, d.x, d.s, d.h0p(), d.c0p(), y, d.wy, d.wc.data(), grads, dx.data(),
                             c.state ? dh0.data() : nullptr, c.state ? dc0.data() : nullptr, ws);
    INFO("I=" << c.I << " H=" << c.H << " B=" << c.B << " T=" << c.T << " constant=" << c.constant);
    CHECK(fd_check(d.w_ih, g[0], loss) < 1e-6);
    CHECK(fd_check(d.w_hh, g[1], loss) < 1e-6);
    CHECK(fd_check(d.b_ih, g[2], loss) < 1e-6);
    CHECK(fd_check(d.b_hh, g[3], loss) < 1e-6);
    CHECK(fd_check(d.x, dx, loss) < 1e-6);
    if (c.state) {
      CHECK(fd_check(d.h0, dh0, loss) < 1e-6);
      CHECK(fd_check(d.c0, dc0, loss) < 1e-6);
    }
  }
}

TEST_CASE("GRU kernel gradients match central differences", "[layers][gru_kernel]") {
  for (const RnnCase& c : kCases) {
    RnnData d(c, 3, 12);
    k::GruWorkspace<double> ws;
    MatrixD y(c.H, c.T * c.B);
    auto loss = [&] {  // L = sum(wy .* y)
      const k::GruParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
      k::gru_forward<double>(p, d.x, d.s, d.h0p(), y, ws);
      return (d.wy.array() * y.array()).sum();
    };
    loss();
    MatrixD g[4] = {MatrixD::Zero(d.w_ih.rows(), d.w_ih.cols()),
                    MatrixD::Zero(d.w_hh.rows(), d.w_hh.cols()), MatrixD::Zero(d.b_ih.rows(), 1),
                    MatrixD::Zero(d.b_hh.rows(), 1)};
    k::GruGrads<double> grads{g[0], g[1], g[2], g[3]};
    MatrixD dx(c.I, d.s.x_cols()), dh0(c.H, c.B);
    const k::GruParams<double> p{d.w_ih, d.w_hh, d.b_ih, d.b_hh};
    k::gru_backward<double>(p, d.x, d.s, d.h0p(), y, d.wy, grads, dx.data(),
                            c.state ? dh0.data() : nullptr, ws);
    INFO("I=" << c.I << " H=" << c.H << " B=" << c.B << " T=" << c.T << " constant=" << c.constant);
    CHECK(fd_check(d.w_ih, g[0], loss) < 1e-6);
    CHECK(fd_check(d.w_hh, g[1], loss) < 1e-6);
    CHECK(fd_check(d.b_ih, g[2], loss) < 1e-6);
    CHECK(fd_check(d.b_hh, g[3], loss) < 1e-6);
    CHECK(fd_check(d.x, dx, loss) < 1e-6);
    if (c.state) CHECK(fd_check(d.h0, dh0, loss) < 1e-6);
  }
}

TEST_CASE("Linear kernel: reference agreement and central differences", "[layers][linear_kernel]") {
  const Index I = GENERATE(1, 3, 8), O = 5, N = GENERATE(1, 4);
  nmd::Rng rng(5);
  MatrixD w = randu(rng, O, I), b = randu(rng, O, 1), x = randu(rng, I, N, 1.0),
          wy = randu(rng, O, N, 1.0);
  MatrixD y(O, N);
  k::linear_forward<double>(w, b, x, y);
  CHECK(max_rel_error(y, k::reference::linear_forward<double>(w, b, x)) < 1e-12);
  MatrixD dw = MatrixD::Zero(O, I), db = MatrixD::Zero(O, 1), dx = MatrixD::Zero(I, N);
  k::linear_backward_weights<double>(x, wy, dw, db);
  k::linear_backward_input<double>(w, wy, dx);
  auto loss = [&] {
    k::linear_forward<double>(w, b, x, y);
    return (wy.array() * y.array()).sum();
  };
  CHECK(fd_check(w, dw, loss) < 1e-7);
  CHECK(fd_check(b, db, loss) < 1e-7);
  CHECK(fd_check(x, dx, loss) < 1e-7);
}

// StackProduct (the products inference runs) against Eigen's product as
// written: tiles of r = limit / (2 k sizeof(S)) rows and columns, a multiple
// of 16 (in double with k = 300: 131072 / 4800 = 27, so 16; with k = 7: 1168),
// on odd sizes so tile edges are ragged, written and accumulated, and the
// column-by-column path below min_cols = 8. The same products summed in
// another order (GEMVs against a GEMM, or another blocking of k): in double,
// |error| <= k eps sum_k |a||b| = 300 x 1.1e-16 x 75, under 3e-12 (seen:
// 6e-15). The inference tests check that it never allocates.
TEST_CASE("StackProduct equals Eigen's product, tiled or column by column", "[layers][product]") {
  const Index m = GENERATE(5, 131, 517), kk = GENERATE(7, 300), n = GENERATE(1, 7, 8, 77, 301);
  nmd::Rng rng(9);
  const MatrixD a = randu(rng, m, kk), b = randu(rng, kk, n), c0 = randu(rng, m, n);
  INFO(m << " x " << kk << " times " << kk << " x " << n);
  MatrixD want = c0, got = c0;
  k::EigenProduct{}(want, a, b, true);
  k::StackProduct{}(got, a, b, true);
  CHECK((got - want).cwiseAbs().maxCoeff() < 3e-12);
  k::EigenProduct{}(want, a, b, false);
  k::StackProduct{}(got, a, b, false);
  CHECK((got - want).cwiseAbs().maxCoeff() < 3e-12);
  CHECK((got - c0).cwiseAbs().maxCoeff() > 1e-3);  // written, not accumulated
  // A block of a larger matrix as the destination, as the kernels pass it.
  MatrixD big = MatrixD::Zero(m + 3, n + 2);
  k::StackProduct{}(big.block(1, 2, m, n), a, b, false);
  CHECK((big.block(1, 2, m, n) - want).cwiseAbs().maxCoeff() < 3e-12);
  CHECK(big.row(0).cwiseAbs().maxCoeff() == 0.0);
  CHECK(big.leftCols(2).cwiseAbs().maxCoeff() == 0.0);
}

// Every product path of SimdProduct this build has (the portable one is
// StackProduct; AVX2 and AVX-512 when the tests are compiled for them, as with
// -march=native on the development machine), in float, against the product
// in double: every block shape (1, 2, 3 to 4 and 5+ columns, row counts
// around the vector widths 8 and 16 and their multiples), operands that are
// blocks of larger matrices (strides), written and accumulated.
TEST_CASE("SimdProduct equals the product in double on every path it is built with",
          "[layers][product]") {
  using M = nmd::MatrixT<float>;
  const Index m = GENERATE(1, 7, 8, 9, 16, 17, 33, 84, 100, 384, 512);
  const Index kk = GENERATE(1, 84, 128, 256);
  const Index n = GENERATE(1, 2, 3, 4, 5, 6, 7, 11, 12, 13, 25, 64);
  nmd::Rng rng(17);
  // a and b as interior blocks of larger matrices, dst as one too.
  M abig(m + 5, kk + 1), bbig(kk + 3, n + 2), cbig(m + 4, n + 3);
  rng.fill_uniform(abig, -0.5, 0.5);
  rng.fill_uniform(bbig, -0.5, 0.5);
  rng.fill_uniform(cbig, -0.5, 0.5);
  const auto a = abig.block(2, 1, m, kk);
  const auto b = bbig.block(3, 2, kk, n);
  const MatrixD c0 = cbig.block(1, 3, m, n).cast<double>();
  const MatrixD want = a.cast<double>() * b.cast<double>();
  // float rounding of a k-term dot product of terms at most 0.25: a bound of
  // k eps 0.25 per entry, far above what sums of random signs reach.
  const double tol = 2e-7 * static_cast<double>(kk) * 0.25 + 1e-6;
  for (const k::ProductIsa isa :
       {k::ProductIsa::kPortable, k::ProductIsa::kAvx2, k::ProductIsa::kAvx512}) {
    if (!k::product_isa_available(isa)) continue;
    INFO(k::product_isa_name(isa) << ": " << m << " x " << kk << " times " << kk << " x " << n);
    M c = cbig;
    k::SimdProduct{isa}(c.block(1, 3, m, n), a, b, true);
    CHECK((c.block(1, 3, m, n).cast<double>() - (c0 + want)).cwiseAbs().maxCoeff() < tol);
    k::SimdProduct{isa}(c.block(1, 3, m, n), a, b, false);
    CHECK((c.block(1, 3, m, n).cast<double>() - want).cwiseAbs().maxCoeff() < tol);
    // Nothing outside the destination block is touched (the masked tails).
    c.block(1, 3, m, n) = cbig.block(1, 3, m, n);
    CHECK(c == cbig);
  }
}

// The recurrent kernels and the linear one with SimdProduct as their product
// policy, as the inference library runs them, against the plain references.
TEST_CASE("The forward kernels on SimdProduct match the references on every path",
          "[layers][product]") {
  using M = nmd::MatrixT<float>;
  const Index I = 84, H = 128, O = 84, B = GENERATE(1, 4, 13), T = 4;
  nmd::Rng rng(19);
  auto rnd = [&](Index r, Index c) {
    M m(r, c);
    rng.fill_uniform(m, -0.3, 0.3);
    return m;
  };
  const M lw_ih = rnd(4 * H, I), lw_hh = rnd(4 * H, H), lb_ih = rnd(4 * H, 1),
          lb_hh = rnd(4 * H, 1);
  const M gw_ih = rnd(3 * H, H), gw_hh = rnd(3 * H, H), gb_ih = rnd(3 * H, 1),
          gb_hh = rnd(3 * H, 1);
  const M w = rnd(O, H), bias = rnd(O, 1), x = rnd(I, T * B), h0 = rnd(H, B);
  const k::LstmParams<float> lp{lw_ih, lw_hh, lb_ih, lb_hh};
  const k::GruParams<float> gp{gw_ih, gw_hh, gb_ih, gb_hh};
  // The references in double, on the same (float) weights: what the float
  // kernels approximate, whatever order they sum in.
  const MatrixD dl_ih = lw_ih.cast<double>(), dl_hh = lw_hh.cast<double>(),
                dlb_ih = lb_ih.cast<double>(), dlb_hh = lb_hh.cast<double>();
  const MatrixD dg_ih = gw_ih.cast<double>(), dg_hh = gw_hh.cast<double>(),
                dgb_ih = gb_ih.cast<double>(), dgb_hh = gb_hh.cast<double>();
  const k::LstmParams<double> dlp{dl_ih, dl_hh, dlb_ih, dlb_hh};
  const k::GruParams<double> dgp{dg_ih, dg_hh, dgb_ih, dgb_hh};
  MatrixD ly, lc, gy;
  k::reference::lstm_forward<double>(dlp, x.cast<double>(), {I, H, B, T, false}, MatrixD(),
                                     MatrixD(), ly, lc);
  k::reference::gru_forward<double>(dgp, lc, {H, H, B, T, true}, h0.cast<double>(), gy);
  const MatrixD lin =
      k::reference::linear_forward<double>(w.cast<double>(), bias.cast<double>(), gy);
  auto err = [](const M& got, const MatrixD& want) {
    return (got.cast<double>() - want).cwiseAbs().maxCoeff();
  };
  for (const k::ProductIsa isa :
       {k::ProductIsa::kPortable, k::ProductIsa::kAvx2, k::ProductIsa::kAvx512}) {
    if (!k::product_isa_available(isa)) continue;
    INFO(k::product_isa_name(isa) << ", B = " << B);
    const k::SimdProduct mul{isa};
    const k::SeqShape ls{I, H, B, T, false}, gs{H, H, B, T, true};
    k::LstmWorkspace<float> lws;
    lws.size(ls);
    mul(lws.gates, lp.w_ih, x, false);
    M y(H, T * B), c(H, B);
    k::lstm_forward_recurrence<float>(lp, ls, nullptr, nullptr, y, c, lws, mul);
    CHECK(err(y, ly) < 2e-6);
    k::GruWorkspace<float> gws;
    gws.size(gs);
    M z(H, T * B);
    // The GRU reads the LSTM's final cell state, as the double reference does.
    const M lc_f = lc.cast<float>();
    k::gru_forward_sized<float>(gp, lc_f, gs, h0.data(), z, gws, mul);
    CHECK(err(z, gy) < 2e-6);
    M out(O, T * B);
    k::linear_forward<float>(w, bias, z, out, mul);
    CHECK(err(out, lin) < 1e-5);
  }
}

TEST_CASE("The forward kernels built without exceptions or RTTI match the references",
          "[layers][noexcept]") {
  using M = nmd::MatrixT<float>;
  const Index I = 5, H = 6, O = 3, B = 2, T = 4;
  nmd::Rng rng(13);
  auto rnd = [&](Index r, Index c) {
    M m(r, c);
    rng.fill_uniform(m, -0.6, 0.6);
    return m;
  };
  const M lw_ih = rnd(4 * H, I), lw_hh = rnd(4 * H, H), lb_ih = rnd(4 * H, 1),
          lb_hh = rnd(4 * H, 1);
  const M gw_ih = rnd(3 * H, H), gw_hh = rnd(3 * H, H), gb_ih = rnd(3 * H, 1),
          gb_hh = rnd(3 * H, 1);
  const M w = rnd(O, H), b = rnd(O, 1), x = rnd(I, T * B);
  const k::LstmParams<float> lp{lw_ih, lw_hh, lb_ih, lb_hh};
  const k::GruParams<float> gp{gw_ih, gw_hh, gb_ih, gb_hh};
  M out;
  nmd::test::chain_forward_noexcept(lp, gp, w, b, x, B, out);

  M y, c, z;
  k::reference::lstm_forward<float>(lp, x, {I, H, B, T, false}, M(), M(), y, c);
  k::reference::gru_forward<float>(gp, c, {H, H, B, T, true}, M(y.rightCols(B)), z);
  CHECK(max_rel_error(out, k::reference::linear_forward<float>(w, b, z)) < 1e-5);
}
