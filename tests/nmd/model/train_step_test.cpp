// Whole NMD training iterations against PyTorch (tests/reference/gen_nmd_step.py):
// from the fixture's weights, batch, eps and triplets, every loss term, every
// gradient of both phases, the gradient norms and the parameters after the Adam
// steps must match. Built twice: in double (test_nmd_f64, tight tolerances) and in
// the shipping float build (test_nmd, tolerances of float rounding).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <type_traits>

#include "common/fixture.hpp"
#include "nmd/core/error.hpp"
#include "nmd/model/train_step.hpp"

namespace {

using nmd::Index;
using nmd::MatrixD;
using nmd::test::Fixture;

constexpr bool kDouble = std::is_same_v<nmd::Scalar, double>;
// Relative error of loss terms, norms and gradients (floored at 1e-3 of the
// tensor's largest entry, so entries near zero are judged on the tensor's scale).
constexpr double kTol = kDouble ? 1e-9 : 2e-4;
// The foot-speed case in float: its second iteration's gradients come through
// a quaternion chain of seven joints (foot_kinematics.hpp) after a first Adam
// step, all in float; the worst relative error measured 1.3e-4 at -O2 and
// 2.4e-4 at -O1 (the sanitizer build). Double keeps 1e-9.
constexpr double kFootTol = kDouble ? 1e-9 : 1e-3;
// The tolerance of the case run_case is checking (kTol unless it says otherwise).
double tol = kTol;
// Error of each Adam update, as a fraction of the learning rate: in float a
// parameter is rounded to about 3e-8 absolute, a few % of lr * 1e-3.
constexpr double kStepTol = kDouble ? 1e-7 : 5e-3;

nmd::NmdConfig config_of(const Fixture& f) {
  nmd::NmdConfig c;
  auto ix = [&](const char* k) { return static_cast<Index>(f.scalar(std::string("config.") + k)); };
  auto fl = [&](const char* k) { return f.scalar(std::string("config.") + k); };
  c.features = ix("features");
  c.frames = ix("frames");
  c.hidden = ix("hidden");
  c.content_dim = ix("content_dim");
  c.style_dim = ix("style_dim");
  c.triplets = ix("triplets");
  c.w_kl = fl("w_kl");
  c.lambda_adv = fl("lambda_adv");
  c.tau = fl("tau");
  c.beta = fl("beta");
  c.lr = fl("lr");
  c.lr_neutral = fl("lr_neutral");
  c.clip_norm = fl("clip_norm");
  c.use_neutral_decoder = fl("use_neutral_decoder") != 0;
  c.use_clustering = fl("use_clustering") != 0;
  c.batch = ix("batch");
  if (f.has("config.content_segments")) c.content_segments = ix("content_segments");
  c.content_temperature = fl("content_temperature");
  c.w_vel = fl("w_vel");
  c.kl_per_window = fl("kl_per_window") != 0;
  c.content_cross_style = fl("content_cross_style") != 0;
  c.w_swap = fl("w_swap");
  c.swap_keep = fl("swap_keep");
  c.swap_fixed_encoders = fl("swap_fixed_encoders") != 0;
  c.rec_style_partner = fl("rec_style_partner") != 0;
  c.w_style_adv = fl("w_style_adv");
  c.style_adv_steps = ix("style_adv_steps");
  c.style_classes = ix("style_classes");
  c.w_foot = fl("w_foot");
  c.contact_channels = ix("contact_channels");
  c.w_contact = fl("w_contact");
  c.grid_styles = 2;
  c.grid_contents = 2;
  return c;
}

std::vector<int> indices(const MatrixD& m) {  // K x B -> [k * B + a]
  std::vector<int> v;
  for (Index k = 0; k < m.rows(); ++k)
    for (Index a = 0; a < m.cols(); ++a) v.push_back(static_cast<int>(m(k, a)));
  return v;
}

nmd::Triplets triplets_of(const Fixture& f, const std::string& it) {
  nmd::Triplets t;
  t.batch = f.get(it + "sty_pos").cols();
  t.k = f.get(it + "sty_pos").rows();
  t.sty_pos = indices(f.get(it + "sty_pos"));
  t.sty_neg = indices(f.get(it + "sty_neg"));
  t.cont_pos = indices(f.get(it + "cont_pos"));
  t.cont_neg = indices(f.get(it + "cont_neg"));
  t.contents = indices(f.get(it + "contents"));
  t.styles = indices(f.get(it + "styles"));
  return t;
}

// The case's own initial weights where it has them (the style classifier D),
// else step_tiny.txt's.
void load_weights(nmd::Nmd& model, const Fixture& weights, const Fixture& own) {
  for (nmd::ag::Param* p : model.params()) {
    const std::string key = "param." + p->name;
    const MatrixD& w = own.has(key) ? own.get(key) : weights.get(key);
    INFO(p->name);
    REQUIRE(w.rows() == p->rows());
    REQUIRE(w.cols() == p->cols());
    p->value = w.cast<nmd::Scalar>();
  }
}

// The worst errors of a case, for the figures the swap case reports.
struct Worst {
  double rel = 0;   // losses, norms and gradients, as kTol measures them
  double step = 0;  // Adam updates, as a fraction of lr (kStepTol)
};
Worst worst;

double rel(double a, double b) {
  const double e = std::abs(a - b) / std::max(std::abs(b), 1e-6);
  worst.rel = std::max(worst.rel, e);
  return e;
}

// max |a - b| / max(|b|, 1e-3 max|b|) over a tensor.
double tensor_rel(const nmd::Matrix& a, const MatrixD& b) {
  const double e = nmd::test::max_rel_error(a, b, std::max(1e-3 * b.cwiseAbs().maxCoeff(), 1e-12));
  worst.rel = std::max(worst.rel, e);
  return e;
}

void check_losses(const nmd::IterationLosses& got, const Fixture& f, const std::string& it,
                  const nmd::NmdConfig& c) {
  const std::pair<const char*, double> terms[] = {{"rec", got.rec},
                                                  {"kl", got.kl},
                                                  {"adv", got.adv},
                                                  {"sty", got.sty},
                                                  {"cont", got.cont},
                                                  {"vel", got.vel},
                                                  {"swap", got.swap},
                                                  {"foot", got.foot},
                                                  {"style_clf", got.style_clf},
                                                  {"style_adv", got.style_adv},
                                                  {"total", got.total}};
  for (const auto& [name, value] : terms) {
    INFO(it << "loss." << name << ": C++ " << value << " vs torch "
            << f.scalar(it + "loss." + name));
    CHECK(rel(value, f.scalar(it + "loss." + name)) < tol);
  }
  // The contact term is in the fixtures that weigh it (step_tiny_contacts).
  if (c.w_contact > 0)
    CHECK(rel(got.contact, f.scalar(it + "loss.contact")) < tol);
  else
    CHECK(got.contact == 0);
  INFO(it << "norm_coupled " << got.norm_coupled);
  CHECK(rel(got.norm_coupled, f.scalar(it + "norm_rest")) < tol);
  if (c.w_style_adv > 0)
    CHECK(rel(got.norm_style, f.scalar(it + "norm_style")) < tol);
  else
    CHECK(got.norm_style == 0);
  if (c.use_neutral_decoder) {
    CHECK(rel(got.neutral, f.scalar(it + "loss.neutral")) < tol);
    CHECK(rel(got.neutral_coupled, f.scalar(it + "loss.neutral_coupled")) < tol);
    CHECK(rel(got.norm_neutral, f.scalar(it + "norm_neutral")) < tol);
  } else {
    CHECK(got.neutral == 0);
    CHECK(got.norm_neutral == 0);
  }
}

// After the iteration each parameter holds its phase's clipped gradient: the
// fixture's pre-clip gradient times min(1, clip / (norm + 1e-6)).
void check_grads(nmd::Nmd& model, const Fixture& f, const std::string& it,
                 const nmd::NmdConfig& c) {
  auto scale = [&](const char* norm) {
    return std::min(1.0, c.clip_norm / (f.scalar(it + norm) + 1e-6));
  };
  for (nmd::ag::Param* p : model.coupled_params()) {
    INFO(it << "grad." << p->name);
    CHECK(tensor_rel(p->grad, f.get(it + "grad." + p->name) * scale("norm_rest")) < tol);
  }
  for (nmd::ag::Param* p : model.neutral_params()) {
    INFO(it << "grad." << p->name);
    if (c.use_neutral_decoder)
      CHECK(tensor_rel(p->grad, f.get(it + "grad." + p->name) * scale("norm_neutral")) < tol);
    else
      CHECK(p->grad.isZero());  // G_N takes no part without the neutral phase
  }
  for (nmd::ag::Param* p : model.style_params()) {  // D: its own phase's gradient
    INFO(it << "grad." << p->name);
    CHECK(tensor_rel(p->grad, f.get(it + "grad." + p->name) * scale("norm_style")) < tol);
  }
}

// Each parameter's update (after - before) against PyTorch's, relative to its lr.
void check_steps(nmd::Nmd& model, const Fixture& f, const std::string& before,
                 const std::string& after, const nmd::NmdConfig& c) {
  for (nmd::ag::Param* p : model.params()) {
    // G_N and D learn at lr_neutral.
    const bool neutral =
        p->name.rfind("neutral_decoder.", 0) == 0 || p->name.rfind("style_classifier.", 0) == 0;
    const double lr = neutral ? c.lr_neutral : c.lr;
    const MatrixD want = f.get(after + p->name) - f.get(before + p->name);
    const MatrixD got = p->value.cast<double>() - f.get(before + p->name);
    const double err = (got - want).cwiseAbs().maxCoeff() / lr;
    worst.step = std::max(worst.step, err);
    INFO(after << p->name << ": worst update error " << err << " lr");
    CHECK(err < kStepTol);
  }
}

// The foot-speed term's skeleton of a fixture (gen_nmd_step.py, tiny_foot_skeleton).
nmd::FootSkeleton foot_skeleton_of(const Fixture& f) {
  nmd::FootSkeleton s;
  const MatrixD parents = f.get("foot.parents"), features = f.get("foot.features");
  const MatrixD pre = f.get("foot.pre"), offsets = f.get("foot.offsets");
  for (Index j = 0; j < parents.cols(); ++j) {
    nmd::FootSkeleton::Joint joint;
    joint.parent = static_cast<int>(parents(0, j));
    joint.feature = static_cast<int>(features(0, j));
    joint.pre = pre.row(j).transpose();
    joint.offset = offsets.row(j).transpose();
    s.joints.push_back(joint);
  }
  for (Index k = 0; k < f.get("foot.outputs").cols(); ++k)
    s.outputs.push_back(static_cast<int>(f.get("foot.outputs")(0, k)));
  s.mean = f.get("foot.mean").col(0);
  s.stddev = f.get("foot.std").col(0);
  s.velocity_scale = f.scalar("foot.velocity_scale");
  return s;
}

Worst run_case(const std::string& file, int iterations, double case_tol = kTol) {
  worst = Worst{};
  tol = case_tol;
  const Fixture f(nmd::test::fixture_path("nmd/" + file));
  const Fixture weights(nmd::test::fixture_path("nmd/step_tiny.txt"));
  const nmd::NmdConfig c = config_of(f);
  nmd::Nmd model(c, 0);
  load_weights(model, weights, f);
  nmd::TrainStep trainer(model);
  nmd::FootSkeleton foot;
  if (c.w_foot > 0) {
    foot = foot_skeleton_of(f);
    trainer.set_foot_skeleton(&foot);
  }
  for (int i = 1; i <= iterations; ++i) {
    const std::string it = "it" + std::to_string(i) + ".";
    const nmd::Triplets t = triplets_of(f, it);
    const nmd::Matrix contacts =
        c.w_foot > 0 ? f.getf(it + "contacts") : nmd::Matrix(nmd::Matrix::Zero(0, 0));
    const nmd::IterationLosses got = trainer.train_iteration(
        f.getf(it + "batch"), f.getf(it + "eps"), t, c.w_foot > 0 ? &contacts : nullptr);
    check_losses(got, f, it, c);
    if (f.has(it + "grad." + model.params().front()->name)) check_grads(model, f, it, c);
    if (f.has(it + "after." + model.params().front()->name))
      check_steps(model, f, i == 1 ? "param." : "it" + std::to_string(i - 1) + ".after.",
                  it + "after.", c);
  }
  return worst;
}

}  // namespace

TEST_CASE("two NMD iterations match PyTorch: losses, gradients, Adam steps", "[nmd][train_step]") {
  run_case("step_tiny.txt", 2);
}

TEST_CASE("the no-neutral-decoder ablation matches PyTorch", "[nmd][train_step]") {
  run_case("step_tiny_no_neutral.txt", 1);
}

TEST_CASE("the no-clustering ablation (adversarial clamp active) matches PyTorch",
          "[nmd][train_step]") {
  run_case("step_tiny_no_clustering.txt", 1);
}

TEST_CASE("four content segments per window match PyTorch", "[nmd][train_step]") {
  run_case("step_tiny_segments.txt", 1);
}

TEST_CASE(
    "the training levers match PyTorch: supervised contrastive L_cont, velocity term, "
    "KL per window",
    "[nmd][train_step]") {
  run_case("step_tiny_levers.txt", 1);
}

TEST_CASE("the cross-style supervised contrastive L_cont matches PyTorch", "[nmd][train_step]") {
  run_case("step_tiny_cross_style.txt", 1);
}

// One iteration of each swap, style-partner and style-adversary variant
// (tests/reference/gen_nmd_step.py says what each fixture trains).
TEST_CASE("the swap, style-partner and style-adversary variants match PyTorch",
          "[nmd][train_step][swap][style_adv][style_partner]") {
  const char* file =
      GENERATE("step_tiny_swap.txt",        // the swapped-code term, supervised contrastive L_cont
               "step_tiny_swap_keep.txt",   // its keep-the-content part weighed 0.25
               "step_tiny_swap_fixed.txt",  // its re-encoders fixed judges
               "step_tiny_style_partner.txt",     // a same-style window's style code in the decode
               "step_tiny_style_adv.txt",         // the style adversary's phase and confusion term
               "step_tiny_style_adv_steps.txt");  // three steps of D per iteration
  const Worst w = run_case(file, 1);
  INFO(file << ": worst relative error of losses, norms, gradients " << w.rel);
  CHECK(w.rel < kTol);
}

TEST_CASE("two iterations with the foot-speed term match PyTorch: losses, gradients, Adam steps",
          "[nmd][train_step][foot]") {
  const Worst w = run_case("step_tiny_foot.txt", 2, kFootTol);
  INFO("worst relative error of losses, norms, gradients " << w.rel << ", of the Adam updates "
                                                           << w.step << " lr");
  CHECK(w.rel < kFootTol);
}

TEST_CASE("the foot-speed term needs its skeleton and the batch's contacts",
          "[nmd][train_step][foot]") {
  const Fixture f(nmd::test::fixture_path("nmd/step_tiny_foot.txt"));
  const nmd::NmdConfig c = config_of(f);
  REQUIRE(c.w_foot > 0);
  nmd::Nmd model(c, 0);
  nmd::TrainStep trainer(model);
  const nmd::Triplets t = triplets_of(f, "it1.");
  const nmd::Matrix contacts = f.getf("it1.contacts");
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t, &contacts),
                    nmd::ShapeError);  // no skeleton
  const nmd::FootSkeleton foot = foot_skeleton_of(f);
  trainer.set_foot_skeleton(&foot);
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t),
                    nmd::ShapeError);  // no contacts
  const nmd::Matrix short_contacts = contacts.leftCols(8);
  REQUIRE_THROWS_AS(
      trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t, &short_contacts),
      nmd::ShapeError);
  nmd::FootSkeleton wrong = foot;
  wrong.mean.resize(8);
  REQUIRE_THROWS_AS(trainer.set_foot_skeleton(&wrong), nmd::ValueError);
  nmd::NmdConfig bad = c;
  bad.w_foot = -1;
  REQUIRE_THROWS_AS(bad.validate(), nmd::UsageError);
}

TEST_CASE("the swapped-code term needs the batch's style labels", "[nmd][train_step][swap]") {
  const Fixture f(nmd::test::fixture_path("nmd/step_tiny_swap.txt"));
  const nmd::NmdConfig c = config_of(f);
  nmd::Nmd model(c, 0);
  nmd::TrainStep trainer(model);
  nmd::Triplets t = triplets_of(f, "it1.");
  t.styles.clear();
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t),
                    nmd::ShapeError);
  t.styles.assign(static_cast<std::size_t>(t.batch), 0);  // one style: no partner
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t),
                    nmd::ValueError);
}

TEST_CASE("the contact rows' own MSE (--w-contact) matches PyTorch", "[nmd][train_step][contact]") {
  const Worst w = run_case("step_tiny_contacts.txt", 1);
  INFO("worst relative error of losses, norms, gradients " << w.rel);
  CHECK(w.rel < kTol);
  // The weight needs contact channels, and they fit in the features.
  const Fixture f(nmd::test::fixture_path("nmd/step_tiny_contacts.txt"));
  nmd::NmdConfig c = config_of(f);
  REQUIRE(c.contact_channels == 3);
  c.contact_channels = 0;
  REQUIRE_THROWS_AS(c.validate(), nmd::UsageError);
  c.contact_channels = c.features + 1;
  REQUIRE_THROWS_AS(c.validate(), nmd::UsageError);
}

TEST_CASE("the style adversary needs a style label per clip within its K styles",
          "[nmd][train_step][style_adv]") {
  const Fixture f(nmd::test::fixture_path("nmd/step_tiny_style_adv.txt"));
  const nmd::NmdConfig c = config_of(f);
  REQUIRE(c.style_classes == 2);
  nmd::Nmd model(c, 0);
  REQUIRE(model.style_params().size() == 2);
  nmd::TrainStep trainer(model);
  REQUIRE(trainer.optimizer().num_groups() == 3);
  nmd::Triplets t = triplets_of(f, "it1.");
  t.styles.clear();
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t),
                    nmd::ShapeError);
  t.styles.assign(static_cast<std::size_t>(t.batch), 2);  // outside the 2 styles
  REQUIRE_THROWS_AS(trainer.train_iteration(f.getf("it1.batch"), f.getf("it1.eps"), t),
                    nmd::ValueError);
  // Off by default: no classifier, two groups.
  nmd::NmdConfig off = c;
  off.w_style_adv = 0;
  off.style_classes = 0;
  nmd::Nmd plain(off, 0);
  REQUIRE(plain.style_params().empty());
  nmd::TrainStep plain_trainer(plain);
  REQUIRE(plain_trainer.optimizer().num_groups() == 2);
  // The weight needs the classifier's K.
  off.w_style_adv = 0.5;
  REQUIRE_THROWS_AS(off.validate(), nmd::UsageError);
}
