// Tests of pca(): data built with exactly known axes and variances, the sign
// convention, numpy's SVD on a committed fixture, and the errors.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>

#include "nmd/core/error.hpp"
#include "nmd/plot/pca.hpp"

using namespace nmd;
using nmd::plot::pca;

namespace {

// An axis flipped so its largest-magnitude entry is positive (pca's convention).
Eigen::Vector3d pinned(Eigen::Vector3d v) {
  Index i = 0;
  v.cwiseAbs().maxCoeff(&i);
  return v(i) < 0 ? Eigen::Vector3d(-v) : v;
}

}  // namespace

TEST_CASE("PCA recovers known axes and variances", "[plot][pca]") {
  // Three mutually orthogonal zero-mean signals (cosines and a sine over whole
  // periods) with amplitudes 3, 2, 0.5, mixed by a rotation and shifted: the
  // principal axes are the rotation's columns, the variances a^2/2 * N/(N-1).
  const int N = 40;
  const Eigen::Vector3d amp(3.0, 2.0, 0.5);
  Eigen::MatrixXd S(3, N);
  for (int i = 0; i < N; ++i) {
    const double t = 2 * M_PI * i / N;
    S.col(i) << amp(0) * std::cos(t), amp(1) * std::sin(t), amp(2) * std::cos(2 * t);
  }
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  const Eigen::MatrixXd X = (R * S).colwise() + Eigen::Vector3d(10, -4, 2);

  Vector explained;
  const Matrix P = pca(X.cast<Scalar>(), 3, &explained);
  REQUIRE(P.rows() == 3);
  REQUIRE(P.cols() == N);
  const double total = amp.squaredNorm();
  for (int a = 0; a < 3; ++a) {
    CHECK(explained(a) == Approx(amp(a) * amp(a) / total).margin(1e-5));
    // The projection on axis a is the signal a, with the sign the convention picks.
    const Eigen::Vector3d axis = pinned(R.col(a));
    const double sign = axis.dot(R.col(a)) > 0 ? 1 : -1;
    CHECK((P.row(a).cast<double>() - sign * S.row(a)).cwiseAbs().maxCoeff() < 1e-4);
  }
  // Fewer axes: the leading rows of the same answer.
  const Matrix P2 = pca(X.cast<Scalar>(), 2);
  CHECK((P2 - P.topRows(2)).cwiseAbs().maxCoeff() < 1e-5);
}

TEST_CASE("PCA sign convention: the largest loading is positive", "[plot][pca]") {
  // Samples along (1, -0.2): the axis is pinned to point to +x, so negating the
  // data negates every projection instead of flipping the axis.
  Matrix X(2, 5);
  X << -2, -1, 0, 1, 2, 0.4, 0.2, 0, -0.2, -0.4;
  const Matrix P = pca(X, 1);
  CHECK(P(0, 0) < 0);  // x = -2 projects negative: the axis points to +x
  CHECK(P(0, 4) > 0);
  CHECK(P(0, 4) == Approx(std::sqrt(4 + 0.16)).epsilon(1e-5));
  const Matrix Pneg = pca(-X, 1);
  CHECK(Pneg(0, 0) == Approx(-P(0, 0)).epsilon(1e-5));  // sample 0 is now at +2
}

TEST_CASE("PCA matches numpy's SVD on a fixture", "[plot][pca]") {
  std::ifstream in(std::string(NMD_PLOT_FIXTURE_DIR) + "/pca_fixture.txt");
  REQUIRE(in);
  int D = 0, N = 0, k = 0;
  in >> D >> N >> k;
  Eigen::MatrixXd X(D, N), proj(k, N);
  Eigen::VectorXd share(k);
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < N; ++c) in >> X(r, c);
  for (int r = 0; r < k; ++r)
    for (int c = 0; c < N; ++c) in >> proj(r, c);
  for (int r = 0; r < k; ++r) in >> share(r);
  REQUIRE(in);

  Vector explained;
  const Matrix P = pca(X.cast<Scalar>(), k, &explained);
  CHECK((P.cast<double>() - proj).cwiseAbs().maxCoeff() < 1e-3 * proj.cwiseAbs().maxCoeff());
  CHECK((explained.cast<double>() - share).cwiseAbs().maxCoeff() < 1e-5);
}

TEST_CASE("PCA errors and degenerate data", "[plot][pca]") {
  const Matrix X = Matrix::Random(4, 6);
  CHECK_THROWS_AS(pca(X, 5), ValueError);
  CHECK_THROWS_AS(pca(X, 0), ValueError);
  CHECK_THROWS_AS(pca(Matrix::Random(4, 1), 2), ValueError);
  Matrix bad = X;
  bad(1, 2) = std::nanf("");
  CHECK_THROWS_AS(pca(bad, 2), ValueError);
  // Identical samples: no variance, zero projections and shares, no NaN.
  Vector explained;
  const Matrix P = pca(Matrix::Ones(3, 4), 2, &explained);
  CHECK(P.isZero());
  CHECK(explained.isZero());
}
