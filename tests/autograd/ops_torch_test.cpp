// The ops whose exact semantics come from PyTorch (clamp at its bounds, the eps
// clamps of normalize and cosine similarity, stable softmax on large logits, the
// VAE terms), against values and gradients from tests/reference/gen_autograd_ops.py.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "common/fixture.hpp"
#include "nmd/autograd/ops.hpp"

using nmd::Index;
using nmd::Matrix;
using nmd::ag::Param;
using nmd::ag::Tape;
using nmd::ag::Var;
using Vars = std::vector<Var>;

namespace {

struct TorchCase {
  const char* name;
  int inputs;
  std::function<Var(const Vars&)> op;
};

std::vector<int> labels_of(const nmd::test::Fixture& fx) {
  const Matrix& l = fx.get("cross_entropy_labels");
  std::vector<int> out;
  for (Index i = 0; i < l.rows(); ++i) out.push_back(static_cast<int>(l(i, 0)));
  return out;
}

}  // namespace

TEST_CASE("ops match PyTorch values and gradients", "[autograd][torch]") {
  const nmd::test::Fixture fx(nmd::test::fixture_path("autograd/ops_torch.txt"));
  const std::vector<int> labels = labels_of(fx);
  const std::vector<TorchCase> cases = {
      {"clamp", 1, [](const Vars& v) { return nmd::ag::clamp(v[0], -0.5, 0.75); }},
      {"normalize", 1, [](const Vars& v) { return nmd::ag::l2_normalize_cols(v[0], 0.5); }},
      {"normalize_default", 1, [](const Vars& v) { return nmd::ag::l2_normalize_cols(v[0]); }},
      {"cosine", 2,
       [](const Vars& v) { return nmd::ag::cosine_similarity_cols(v[0], v[1], 1e-8); }},
      {"cosine_big_eps", 2,
       [](const Vars& v) { return nmd::ag::cosine_similarity_cols(v[0], v[1], 2.0); }},
      {"log_softmax", 1, [](const Vars& v) { return nmd::ag::log_softmax_cols(v[0]); }},
      {"cross_entropy", 1,
       [&labels](const Vars& v) { return nmd::ag::cross_entropy(v[0], labels); }},
      {"mse", 2, [](const Vars& v) { return nmd::ag::mse(v[0], v[1]); }},
      {"kl_normal", 2, [](const Vars& v) { return nmd::ag::kl_normal(v[0], v[1]); }},
      {"reparameterize", 3,
       [](const Vars& v) { return nmd::ag::reparameterize(v[0], v[1], v[2]); }},
      {"sigmoid", 1, [](const Vars& v) { return nmd::ag::sigmoid(v[0]); }},
  };
  for (const TorchCase& c : cases) {
    const std::string name = c.name;
    SECTION(name) {
      std::vector<Param> params;
      for (int k = 0; k < c.inputs; ++k) {
        const Matrix& in = fx.get(name + "_in" + std::to_string(k));
        params.emplace_back("in" + std::to_string(k), in.rows(), in.cols());
        params.back().value = in;
      }
      Tape tape;
      Vars vars;
      for (Param& p : params) vars.push_back(tape.param(p));
      const Var y = c.op(vars);
      const double value_err = nmd::test::max_rel_error(y.value(), fx.get(name + "_y"));
      CHECK(value_err < 1e-12);
      tape.backward(nmd::ag::dot(y, tape.constant(fx.get(name + "_W"))));
      double grad_err = 0;
      for (int k = 0; k < c.inputs; ++k) {
        INFO("gradient of input " << k);
        const double e = nmd::test::max_rel_error(params[static_cast<std::size_t>(k)].grad,
                                                  fx.get(name + "_g" + std::to_string(k)));
        CHECK(e < 1e-10);
        grad_err = std::max(grad_err, e);
      }
      if (std::getenv("NMD_GRADCHECK_PRINT") != nullptr)
        std::printf("torch %-18s value %.3g, gradients %.3g\n", c.name, value_err, grad_err);
    }
  }
}
