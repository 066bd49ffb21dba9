// A hand-written float matrix product for the inference products: C (m x n)
// = A (m x k) B (k x n), or C += A B, all column-major, with register-blocked
// micro-kernels for AVX-512 and AVX2 + FMA chosen at compile time (the
// flags the including program is built with), and Eigen's tiled product
// (StackProduct) as the portable path. No packing, no buffers: nothing is
// allocated and nothing large goes on the stack.
//
// Why not Eigen's GEMM here: at inference the products are thin (n = 1 to a
// few hundred columns, k = 84 to 256) and come once per step; Eigen packs both
// operands on every call (its packing was 7% of a stream batch's time) and,
// below 8 columns, StackProduct runs one GEMV per column, which reads the
// whole weight matrix once per column (a stream's 4 windows in flight read the
// 256 kB encoder W_hh 4 times a frame). The micro-kernel holds an mr x nr
// block of C in registers (mr = vectors of rows, nr columns) and, for each p
// < k, loads mr vectors of A's column p and broadcasts nr entries of B's row
// p: every A element is read once per block of nr columns, every B element
// once per block of mr rows. A is read in place: its columns are contiguous
// (the weights are stored column-major), so the mr-vector loads are
// contiguous; rows past a multiple of the vector width are masked.
//
// Shapes of the blocks (accumulators = mr x nr, enough independent FMA chains
// to cover the FMA latency, within the register file: 32 zmm / 16 ymm):
//   AVX-512 (16 floats a vector): n = 1: 8 x 1; n = 2: 6 x 2; n = 3, 4: 4 x 4;
//   n >= 5: 2 x 12 (24 accumulators), the last columns 2 x (n mod 12).
//   AVX2 (8 floats): n = 1: 8 x 1; n = 2: 4 x 2; n = 3, 4: 2 x 4; n >= 5: 2 x 6.
// Each C entry is one dot product summed in order p = 0 .. k-1 (then added to
// C's old value with accumulate): a different rounding from Eigen's, of the
// size of float's epsilon times the sum of |a b| terms.
#pragma once

#include <type_traits>

#include "nmd/core/kernels/common.hpp"

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#include <immintrin.h>
#endif

namespace nmd::kernels {

// The instruction set of a product: the portable path (Eigen, StackProduct)
// or one of the micro-kernels. An ISA is available when the translation unit
// is compiled for it (-mavx512f, -mavx2 -mfma, or -march=native on such a CPU).
enum class ProductIsa { kPortable, kAvx2, kAvx512 };

constexpr bool product_isa_available(ProductIsa isa) noexcept {
  switch (isa) {
    case ProductIsa::kPortable:
      return true;
    case ProductIsa::kAvx2:
#if defined(__AVX2__) && defined(__FMA__)
      return true;
#else
      return false;
#endif
    case ProductIsa::kAvx512:
#if defined(__AVX512F__)
      return true;
#else
      return false;
#endif
  }
  return false;
}

// The best ISA this translation unit is compiled for.
constexpr ProductIsa best_product_isa() noexcept {
  return product_isa_available(ProductIsa::kAvx512) ? ProductIsa::kAvx512
         : product_isa_available(ProductIsa::kAvx2) ? ProductIsa::kAvx2
                                                    : ProductIsa::kPortable;
}

inline const char* product_isa_name(ProductIsa isa) noexcept {
  return isa == ProductIsa::kAvx512 ? "avx512" : isa == ProductIsa::kAvx2 ? "avx2" : "portable";
}

namespace simd {

#if defined(__AVX512F__)
struct Avx512 {
  using V = __m512;
  using Mask = __mmask16;
  static constexpr int W = 16;
  static V zero() noexcept { return _mm512_setzero_ps(); }
  static V load(const float* p) noexcept { return _mm512_loadu_ps(p); }
  static V set1(float x) noexcept { return _mm512_set1_ps(x); }
  static V fmadd(V a, V b, V c) noexcept { return _mm512_fmadd_ps(a, b, c); }
  static void store(float* p, V v) noexcept { _mm512_storeu_ps(p, v); }
  // The first rem (1 .. W-1) lanes.
  static Mask mask(int rem) noexcept { return static_cast<Mask>((1u << rem) - 1u); }
  static V load(const float* p, Mask m) noexcept { return _mm512_maskz_loadu_ps(m, p); }
  static void store(float* p, V v, Mask m) noexcept { _mm512_mask_storeu_ps(p, m, v); }
};
#endif

#if defined(__AVX2__) && defined(__FMA__)
struct Avx2 {
  using V = __m256;
  using Mask = __m256i;
  static constexpr int W = 8;
  static V zero() noexcept { return _mm256_setzero_ps(); }
  static V load(const float* p) noexcept { return _mm256_loadu_ps(p); }
  static V set1(float x) noexcept { return _mm256_set1_ps(x); }
  static V fmadd(V a, V b, V c) noexcept { return _mm256_fmadd_ps(a, b, c); }
  static void store(float* p, V v) noexcept { _mm256_storeu_ps(p, v); }
  // Lanes 0 .. rem-1 set (the sign bit is what maskload/maskstore read).
  static Mask mask(int rem) noexcept {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(rem), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  static V load(const float* p, Mask m) noexcept { return _mm256_maskload_ps(p, m); }
  static void store(float* p, V v, Mask m) noexcept { _mm256_maskstore_ps(p, m, v); }
};
#endif

// One MV-vector x NC-column block of C: C[0 : rows, 0 : NC] (=|+=) sum_p
// A[:, p] B[p, :], rows = MV W when !Tail, else (MV - 1) W + rem with
// 0 < rem < W (the last vector masked). A, B, C point at the block's corner.
template <typename X, int MV, int NC, bool Tail>
inline void block(Index k, const float* a, Index lda, const float* b, Index ldb, float* c,
                  Index ldc, int rem, bool accumulate) noexcept {
  using V = typename X::V;
  const typename X::Mask m = X::mask(Tail ? rem : 1);
  V acc[MV][NC];
  for (int j = 0; j < NC; ++j)
    for (int v = 0; v < MV; ++v) {
      const float* cp = c + j * ldc + v * X::W;
      acc[v][j] = !accumulate ? X::zero() : (Tail && v == MV - 1) ? X::load(cp, m) : X::load(cp);
    }
  for (Index p = 0; p < k; ++p) {
    const float* ap = a + p * lda;
    V av[MV];
    for (int v = 0; v < MV; ++v)
      av[v] = (Tail && v == MV - 1) ? X::load(ap + v * X::W, m) : X::load(ap + v * X::W);
    for (int j = 0; j < NC; ++j) {
      const V bv = X::set1(b[p + j * ldb]);
      for (int v = 0; v < MV; ++v) acc[v][j] = X::fmadd(av[v], bv, acc[v][j]);
    }
  }
  for (int j = 0; j < NC; ++j)
    for (int v = 0; v < MV; ++v) {
      float* cp = c + j * ldc + v * X::W;
      if (Tail && v == MV - 1)
        X::store(cp, acc[v][j], m);
      else
        X::store(cp, acc[v][j]);
    }
}

// The last rows of a strip: `vecs` (1 .. V) vectors, the last one holding
// rem rows (0: full).
template <typename X, int V, int NC>
inline void tail_rows(int vecs, int rem, Index k, const float* a, Index lda, const float* b,
                      Index ldb, float* c, Index ldc, bool accumulate) noexcept {
  if constexpr (V >= 1) {
    if (vecs == V) {
      if (rem == 0)
        block<X, V, NC, false>(k, a, lda, b, ldb, c, ldc, 0, accumulate);
      else
        block<X, V, NC, true>(k, a, lda, b, ldb, c, ldc, rem, accumulate);
      return;
    }
    tail_rows<X, V - 1, NC>(vecs, rem, k, a, lda, b, ldb, c, ldc, accumulate);
  }
}

// Rows [0, m) of an NC-column strip: blocks of MV vectors, then the rest
// (fewer than MV W rows) as one block of ceil(rest / W) vectors.
template <typename X, int MV, int NC>
inline void strip(Index m, Index k, const float* a, Index lda, const float* b, Index ldb, float* c,
                  Index ldc, bool accumulate) noexcept {
  Index i = 0;
  for (; i + MV * X::W <= m; i += MV * X::W)
    block<X, MV, NC, false>(k, a + i, lda, b, ldb, c + i, ldc, 0, accumulate);
  const Index rest = m - i;
  if (rest == 0) return;
  const int vecs = static_cast<int>((rest + X::W - 1) / X::W);
  const int rem = static_cast<int>(rest % X::W);
  tail_rows<X, MV, NC>(vecs, rem, k, a + i, lda, b, ldb, c + i, ldc, accumulate);
}

// The last nc (1 .. NC) columns.
template <typename X, int MV, int NC>
inline void tail_cols(Index nc, Index m, Index k, const float* a, Index lda, const float* b,
                      Index ldb, float* c, Index ldc, bool accumulate) noexcept {
  if constexpr (NC >= 1) {
    if (nc == NC) return strip<X, MV, NC>(m, k, a, lda, b, ldb, c, ldc, accumulate);
    tail_cols<X, MV, NC - 1>(nc, m, k, a, lda, b, ldb, c, ldc, accumulate);
  }
}

// All n columns in strips of NR, with MV-vector row blocks.
template <typename X, int MV, int NR>
inline void columns(Index m, Index n, Index k, const float* a, Index lda, const float* b, Index ldb,
                    float* c, Index ldc, bool accumulate) noexcept {
  Index j = 0;
  for (; j + NR <= n; j += NR)
    strip<X, MV, NR>(m, k, a, lda, b + j * ldb, ldb, c + j * ldc, ldc, accumulate);
  if (j < n)
    tail_cols<X, MV, NR - 1>(n - j, m, k, a, lda, b + j * ldb, ldb, c + j * ldc, ldc, accumulate);
}

// C (=|+=) A B with the block shapes of the header comment.
#if defined(__AVX512F__)
inline void gemm_avx512(Index m, Index n, Index k, const float* a, Index lda, const float* b,
                        Index ldb, float* c, Index ldc, bool accumulate) noexcept {
  if (n == 1) return columns<Avx512, 8, 1>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  if (n == 2) return columns<Avx512, 6, 2>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  if (n <= 4) return columns<Avx512, 4, 4>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  columns<Avx512, 2, 12>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
}
#endif

#if defined(__AVX2__) && defined(__FMA__)
inline void gemm_avx2(Index m, Index n, Index k, const float* a, Index lda, const float* b,
                      Index ldb, float* c, Index ldc, bool accumulate) noexcept {
  if (n == 1) return columns<Avx2, 8, 1>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  if (n == 2) return columns<Avx2, 4, 2>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  if (n <= 4) return columns<Avx2, 2, 4>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  columns<Avx2, 2, 6>(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
}
#endif

// Whether an Eigen operand is float, column-major, with contiguous columns.
template <typename M>
bool direct_float(const M& x) noexcept {
  using T = std::decay_t<M>;
  if constexpr (std::is_same_v<typename T::Scalar, float> && !T::IsRowMajor &&
                (static_cast<unsigned>(Eigen::internal::traits<T>::Flags) &
                 Eigen::DirectAccessBit)) {
    return x.innerStride() == 1;
  } else {
    return false;
  }
}

}  // namespace simd

// The product policy (common.hpp) of the inference code: the micro-kernel of
// `isa` when it is available and the operands are float, column-major with
// contiguous columns; StackProduct otherwise (double, the portable build,
// an expression without direct access). Never allocates.
struct SimdProduct {
  ProductIsa isa = best_product_isa();

  template <typename Dst, typename A, typename B>
  void operator()(Dst&& dst, const A& a, const B& b, bool accumulate) const noexcept {
    if constexpr (best_product_isa() != ProductIsa::kPortable) {
      if (isa != ProductIsa::kPortable && simd::direct_float(dst) && simd::direct_float(a) &&
          simd::direct_float(b)) {
        const Index m = a.rows(), k = a.cols(), n = b.cols();
        if (m == 0 || n == 0) return;
        if (k == 0) {
          if (!accumulate) dst.setZero();
          return;
        }
        float* c = const_cast<float*>(dst.data());
        // lda etc.: the distance between columns (a single column's is unused).
        const Index lda = a.outerStride(), ldb = b.outerStride(), ldc = dst.outerStride();
#if defined(__AVX512F__)
        if (isa == ProductIsa::kAvx512)
          return simd::gemm_avx512(m, n, k, a.data(), lda, b.data(), ldb, c, ldc, accumulate);
#endif
#if defined(__AVX2__) && defined(__FMA__)
        if (isa == ProductIsa::kAvx2)
          return simd::gemm_avx2(m, n, k, a.data(), lda, b.data(), ldb, c, ldc, accumulate);
#endif
      }
    }
    StackProduct{}(std::forward<Dst>(dst), a, b, accumulate);
  }
};

}  // namespace nmd::kernels
