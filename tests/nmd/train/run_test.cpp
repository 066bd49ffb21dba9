// nmd::train: whole-model checkpoints and the training run (resume equals
// uninterrupted).
#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/fixture.hpp"
#include "io/xia_model_data.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/rig.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/train/foot_contacts.hpp"
#include "nmd/train/run.hpp"
#include "nmd/train/weight_average.hpp"

namespace {

namespace fs = std::filesystem;
using namespace nmd;

std::string temp_path(const std::string& name) {
  return test::scratch_path("nmd_pipeline_test", name);
}

// A Xia clip pair and the model data of its skeleton.
const test::XiaPair& xia() {
  static const test::XiaPair x = test::xia_pair();
  return x;
}

NmdConfig tiny_config(Index features) {
  NmdConfig c;
  c.features = features;
  c.frames = 8;
  c.hidden = 6;
  c.content_dim = 5;
  c.style_dim = 4;
  c.batch = 16;
  c.triplets = 2;
  c.epochs = 3;
  return c;
}

// 4 styles x 4 contents x 3 windows of random features.
TrainingData synthetic_data(const NmdConfig& c) {
  TrainingData d;
  auto windows = std::make_shared<std::vector<Matrix>>();
  Rng rng(11);
  for (int s = 0; s < 4; ++s)
    for (int k = 0; k < 4; ++k)
      for (int r = 0; r < 3; ++r) {
        d.styles.push_back(s);
        d.contents.push_back(k);
        Matrix w(c.features, c.frames);
        rng.fill_normal(w);
        windows->push_back(w);
      }
  const Index t = c.frames, dim = c.features;
  d.train_batch = [windows, t, dim](const std::vector<int>& ids) {
    const Index b = static_cast<Index>(ids.size());
    Matrix x(dim, t * b);
    for (Index j = 0; j < b; ++j)
      for (Index k = 0; k < t; ++k)
        x.col(k * b + j) =
            (*windows)[static_cast<std::size_t>(ids[static_cast<std::size_t>(j)])].col(k);
    return x;
  };
  d.validation.push_back(d.train_batch({0, 5, 9, 17}));
  d.model_data = xia().data;
  if (c.w_foot > 0) {
    // The foot-speed term on the Xia skeleton's feet, with contacts drawn per
    // window (about half the frames planted) and the data's statistics.
    d.foot = foot_skeleton(io::derive_rig(d.model_data.layout), d.model_data.mean,
                           d.model_data.stddev, 30.0);
    auto planted = std::make_shared<std::vector<Matrix>>();
    for (std::size_t w = 0; w < windows->size(); ++w) {
      Matrix m(4, t);
      for (Index i = 0; i < m.size(); ++i) m(i) = rng.uniform01() < 0.5 ? 1 : 0;
      planted->push_back(m);
    }
    d.train_contacts = [planted, t](const std::vector<int>& ids) {
      const Index b = static_cast<Index>(ids.size());
      Matrix x(4, t * b);
      for (Index j = 0; j < b; ++j)
        for (Index k = 0; k < t; ++k)
          x.col(k * b + j) =
              (*planted)[static_cast<std::size_t>(ids[static_cast<std::size_t>(j)])].col(k);
      return x;
    };
  }
  return d;
}

// A run that depends on its seed alone: one thread, no periodic checkpoints.
TrainOptions exact_options(std::uint64_t seed) {
  TrainOptions o;
  o.seed = seed;
  o.threads = 1;
  o.checkpoint_minutes = 0;
  return o;
}

std::vector<Matrix> values_of(Nmd& m) {
  std::vector<Matrix> v;
  for (ag::Param* p : m.params()) v.push_back(p->value);
  return v;
}

}  // namespace

TEST_CASE("a checkpoint round trip keeps weights, data and config", "[nmd][pipeline][checkpoint]") {
  const test::XiaPair& x = xia();
  NmdConfig c = tiny_config(x.data.layout.dim());
  c.lambda_adv = 0.25;
  c.use_clustering = false;
  Nmd model(c, 5);
  const std::string path = temp_path("roundtrip.safetensors");
  save_checkpoint(path, model, x.data);
  const LoadedModel loaded = load_checkpoint(path);
  REQUIRE_FALSE(loaded.state.has_value());
  REQUIRE(loaded.model->config().lambda_adv == 0.25);
  REQUIRE_FALSE(loaded.model->config().use_clustering);
  REQUIRE(loaded.model->config().hidden == 6);
  std::vector<ag::Param*> a = model.params(), b = loaded.model->params();
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i]->name == b[i]->name);
    REQUIRE(a[i]->value == b[i]->value);
  }
  REQUIRE(loaded.data.mean == x.data.mean);
  REQUIRE(loaded.data.stddev == x.data.stddev);
  REQUIRE(loaded.data.layout.rotating == x.data.layout.rotating);
  REQUIRE(loaded.data.layout.constant_columns == x.data.layout.constant_columns);
  REQUIRE(loaded.data.layout.constant_values == x.data.layout.constant_values);
  REQUIRE(loaded.data.layout.root == x.data.layout.root);
  REQUIRE(loaded.data.layout.skeleton == x.data.layout.skeleton);
  REQUIRE(loaded.data.styles == x.data.styles);
  REQUIRE(loaded.data.contents == x.data.contents);
}

TEST_CASE("a missing or corrupt model names the file and the fault",
          "[nmd][pipeline][checkpoint]") {
  REQUIRE_THROWS_WITH(load_checkpoint(temp_path("does-not-exist.safetensors")),
                      Catch::Contains("does-not-exist.safetensors"));
  const std::string path = temp_path("garbage.safetensors");
  {
    std::ofstream f(path, std::ios::binary);
    f << "this is not a checkpoint at all";
  }
  REQUIRE_THROWS_WITH(load_checkpoint(path), Catch::Contains("garbage.safetensors"));
  // A checkpoint with the weights of a model of another size.
  const test::XiaPair& x = xia();
  Nmd model(tiny_config(x.data.layout.dim()), 1);
  const std::string good = temp_path("good.safetensors");
  save_checkpoint(good, model, x.data);
  std::vector<unsigned char> bytes;
  {
    std::ifstream f(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  // Truncate the data area: the reader must say the file is short, naming it.
  const std::string cut = temp_path("truncated.safetensors");
  {
    std::ofstream f(cut, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size() - 100));
  }
  REQUIRE_THROWS_WITH(load_checkpoint(cut), Catch::Contains("truncated.safetensors"));
}

TEST_CASE("an interrupted and resumed run equals an uninterrupted one", "[nmd][pipeline][resume]") {
  NmdConfig c = tiny_config(xia().data.layout.dim());
  // Also with the swapped-code lever, whose partners come from the batch order, not an RNG.
  c.w_swap = GENERATE(0.0, 0.5);
  // And with the style adversary: its classifier D and D's Adam group are in the checkpoint.
  c.w_style_adv = GENERATE(0.0, 0.5);
  // And with the foot-speed term, whose contacts come with the batch's windows.
  c.w_foot = GENERATE(0.0, 0.5);
  // And with confusable content pairs, whose partners a resumed run recomputes from the data.
  c.confusable_contents = GENERATE(false, true);
  // And with a weight average, which the checkpoint carries beside the weights.
  c.ema_decay = GENERATE(0.0, 0.9);
  TrainOptions o = exact_options(3);

  o.out = temp_path("whole.safetensors");
  TrainingRun whole(synthetic_data(c), c, o);
  REQUIRE(whole.run() == RunEnd::Finished);  // 3 epochs of 3 batches
  REQUIRE(whole.state().iterations == 9);

  o.out = temp_path("part.safetensors");
  o.max_iterations = 4;  // stops inside the second epoch
  TrainingRun first(synthetic_data(c), c, o);
  REQUIRE(first.run() == RunEnd::IterationLimit);
  REQUIRE(first.state().iterations == 4);
  o.max_iterations = -1;
  TrainingRun second(synthetic_data(c), c, o, o.out);
  REQUIRE(second.state().epoch == 1);
  REQUIRE(second.state().step == 1);
  REQUIRE(second.run() == RunEnd::Finished);
  REQUIRE(second.state().iterations == 9);
  REQUIRE(second.model().config().w_swap == c.w_swap);  // stored in the checkpoint's config
  REQUIRE(second.model().config().w_style_adv == c.w_style_adv);
  REQUIRE(second.model().config().w_foot == c.w_foot);
  REQUIRE(second.model().config().confusable_contents == c.confusable_contents);
  REQUIRE(second.content_partners() == first.content_partners());
  REQUIRE(second.content_partners().size() == (c.confusable_contents ? 4u : 0u));
  // K from the data's style vocabulary (at least its 4 labels), when the adversary is on.
  const Index k = std::max<Index>(static_cast<Index>(xia().data.styles.size()), 4);
  REQUIRE(second.model().config().style_classes == (c.w_style_adv > 0 ? k : 0));
  REQUIRE(second.model().style_params().size() == (c.w_style_adv > 0 ? 2u : 0u));

  const std::vector<Matrix> a = values_of(whole.model()), b = values_of(second.model());
  for (std::size_t i = 0; i < a.size(); ++i) REQUIRE(a[i] == b[i]);  // bit for bit
  REQUIRE(second.model().config().ema_decay == c.ema_decay);
  REQUIRE(whole.state().average.size() == (c.ema_decay > 0 ? a.size() : 0u));
  REQUIRE(second.state().average.size() == whole.state().average.size());
  for (std::size_t i = 0; i < whole.state().average.size(); ++i)
    REQUIRE(second.state().average[i] == whole.state().average[i]);  // bit for bit too
  // And the run really trained: the weights moved from the initialisation.
  Nmd init(second.model().config(), 3);
  REQUIRE(values_of(init)[0] != a[0]);
  if (c.w_style_adv > 0) {  // D learned too, and a model-only copy still loads
    REQUIRE(values_of(init).back() != a.back());
    const std::string exported = temp_path("exported.safetensors");
    save_checkpoint(exported, second.model(), synthetic_data(c).model_data);
    const LoadedModel m = load_checkpoint(exported);
    REQUIRE(!m.state);
    REQUIRE(m.model->config().style_classes == k);
  }
}

TEST_CASE("the weight average follows its recurrence, and validation and export read it",
          "[nmd][pipeline][average]") {
  NmdConfig c = tiny_config(xia().data.layout.dim());
  c.ema_decay = 0.5;  // the warm-up's (1 + t) / (10 + t) until t = 8, then 0.5
  TrainOptions o = exact_options(5);
  o.out = temp_path("average.safetensors");
  TrainingRun run(synthetic_data(c), c, o);
  // The recurrence in double, from the weights after every iteration:
  // avg_1 = w_1, avg_t = d_t avg_{t-1} + (1 - d_t) w_t, d_t = min(d, (1 + t) / (10 + t)).
  std::vector<MatrixD> expected;
  double worst = 0;
  run.on_progress = [&](const Progress& p) {
    const std::vector<ag::Param*> params = run.model().params();
    const double d = std::min(0.5, (1.0 + static_cast<double>(p.iterations)) /
                                       (10.0 + static_cast<double>(p.iterations)));
    for (std::size_t i = 0; i < params.size(); ++i) {
      const MatrixD w = params[i]->value.cast<double>();
      if (expected.size() <= i)
        expected.push_back(w);
      else
        expected[i] = d * expected[i] + (1 - d) * w;
      const Matrix& got = run.state().average.at(i);
      worst = std::max(worst, (got.cast<double>() - expected[i]).cwiseAbs().maxCoeff());
    }
  };
  REQUIRE(run.run() == RunEnd::Finished);  // 9 iterations
  REQUIRE(expected.size() == run.model().params().size());
  CHECK(worst < 1e-6);
  // The average is not the weights: they moved over the iterations.
  const std::vector<Matrix> trained = values_of(run.model());
  REQUIRE(run.state().average[0] != trained[0]);

  // Validating the average leaves the trained weights in place, and scores other weights.
  const double rec = run.validation_loss(), rec_average = run.validation_loss_average();
  REQUIRE(rec_average > 0);
  REQUIRE(rec_average != rec);
  for (std::size_t i = 0; i < trained.size(); ++i) REQUIRE(values_of(run.model())[i] == trained[i]);

  // The checkpoint carries the average; an export with AveragedWeights writes it as the weights.
  const LoadedModel loaded = load_checkpoint(o.out);
  REQUIRE(loaded.state);
  REQUIRE(loaded.state->average.size() == trained.size());
  for (std::size_t i = 0; i < trained.size(); ++i)
    REQUIRE(loaded.state->average[i] == run.state().average[i]);
  const std::string exported = temp_path("average-export.safetensors");
  {
    const AveragedWeights averaged(loaded.model->params(), loaded.state->average);
    save_checkpoint(exported, *loaded.model, loaded.data);
  }
  for (std::size_t i = 0; i < trained.size(); ++i)
    REQUIRE(values_of(*loaded.model)[i] == trained[i]);  // restored after the export
  const LoadedModel shipped = load_checkpoint(exported);
  REQUIRE(!shipped.state);
  for (std::size_t i = 0; i < trained.size(); ++i)
    REQUIRE(values_of(*shipped.model)[i] == run.state().average[i]);

  // A mismatched average is refused, naming the parameter.
  std::vector<Matrix> wrong = run.state().average;
  wrong.back().resize(1, 1);
  REQUIRE_THROWS_WITH(AveragedWeights(run.model().params(), wrong), Catch::Contains("parameter"));
  wrong.pop_back();
  REQUIRE_THROWS_AS(update_average(wrong, run.model().params(), 0.5, 3), ValueError);
  NmdConfig bad = c;
  bad.ema_decay = 1;
  REQUIRE_THROWS_AS(bad.validate(), UsageError);
}

TEST_CASE("the foot-speed term needs the data's contacts", "[nmd][pipeline][foot]") {
  NmdConfig c = tiny_config(xia().data.layout.dim());
  c.w_foot = 0.5;
  TrainingData d = synthetic_data(c);
  d.train_contacts = nullptr;
  TrainOptions o;
  o.threads = 1;
  REQUIRE_THROWS_AS(TrainingRun(std::move(d), c, o), UsageError);
}

TEST_CASE("a stop request checkpoints and returns", "[nmd][pipeline][resume]") {
  const NmdConfig c = tiny_config(xia().data.layout.dim());
  TrainOptions o;
  o.out = temp_path("stopped.safetensors");
  o.threads = 1;
  fs::remove(o.out);
  TrainingRun run(synthetic_data(c), c, o);
  std::atomic<bool> stop{false};
  run.on_progress = [&](const Progress& p) {
    if (p.iterations == 2) stop = true;
  };
  REQUIRE(run.run(&stop) == RunEnd::Stopped);
  const LoadedModel m = load_checkpoint(o.out);
  REQUIRE(m.state.has_value());
  REQUIRE(m.state->iterations == 2);
}

TEST_CASE("checkpoint metadata is parsed strictly and sizes are bounded",
          "[nmd][pipeline][checkpoint]") {
  REQUIRE_THROWS_WITH(config_from_metadata({{"config.hidden", "128abc"}}),
                      Catch::Contains("config.hidden: cannot parse '128abc'"));
  REQUIRE_THROWS_WITH(config_from_metadata({{"config.w_kl", "0.1 0.2"}}),
                      Catch::Contains("config.w_kl"));
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).hidden == 64);
  // A checkpoint written before a lever has no key for it: the lever is off.
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).w_swap == 0);
  // ... or the swapped-code term as it was before --swap-keep: whole.
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).swap_keep == 1);
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).w_style_adv == 0);
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).style_classes == 0);
  REQUIRE(config_from_metadata({{"config.hidden", "64"}}).w_foot == 0);
  NmdConfig feet;
  feet.w_foot = 0.125;
  REQUIRE(config_from_metadata(config_to_metadata(feet)).w_foot == 0.125);
  NmdConfig swapped;
  swapped.w_swap = 0.25;
  swapped.swap_keep = 0;
  swapped.swap_fixed_encoders = true;
  REQUIRE(config_from_metadata(config_to_metadata(swapped)).w_swap == 0.25);
  REQUIRE(config_from_metadata(config_to_metadata(swapped)).swap_keep == 0);
  REQUIRE(config_from_metadata(config_to_metadata(swapped)).swap_fixed_encoders);
  REQUIRE_FALSE(config_from_metadata({{"config.hidden", "64"}}).swap_fixed_encoders);
  NmdConfig unswapped;
  unswapped.swap_fixed_encoders = true;  // without the term it would judge nothing
  REQUIRE_THROWS_AS(unswapped.validate(), nmd::UsageError);
  swapped.swap_keep = -0.5;
  REQUIRE_THROWS_AS(swapped.validate(), nmd::UsageError);
  NmdConfig adversary;
  adversary.w_style_adv = 0.5;
  adversary.style_classes = 7;
  const NmdConfig back = config_from_metadata(config_to_metadata(adversary));
  REQUIRE(back.w_style_adv == 0.5);
  REQUIRE(back.style_classes == 7);
  NmdConfig c = config_from_metadata({{"config.frames", "1000000000"}});
  REQUIRE_THROWS_WITH(c.validate(), Catch::Contains("frames = 1000000000 (in [1, 1024])"));
  c = NmdConfig{};
  c.batch = 1600000000;
  REQUIRE_THROWS_WITH(c.validate(), Catch::Contains("batch"));
}

TEST_CASE("a failed periodic checkpoint warns, keeps the last good one and retries",
          "[nmd][pipeline][checkpoint]") {
  const NmdConfig c = tiny_config(xia().data.layout.dim());
  TrainOptions o;
  o.out = temp_path("retry.safetensors");
  o.threads = 1;
  o.checkpoint_minutes = 1e-9;  // a checkpoint after every iteration
  o.max_iterations = 7;
  fs::remove(o.out);
  // A folder at the writer's temporary makes every write fail (for root too)
  // from iteration 2 until it is removed at iteration 5.
  const std::string in_way = o.out + ".tmp." + std::to_string(::getpid());
  fs::remove_all(in_way);
  TrainingRun run(synthetic_data(c), c, o);
  std::vector<std::int64_t> failed_at, on_disk_then;
  run.on_progress = [&](const Progress& p) {
    if (p.iterations == 2) fs::create_directory(in_way);
    if (p.iterations == 5) fs::remove(in_way);
  };
  run.on_checkpoint_failed = [&](const std::string& path, const std::string& why) {
    CHECK(path == o.out);
    CHECK_THAT(why, Catch::Contains("cannot create"));
    failed_at.push_back(run.state().iterations);
    on_disk_then.push_back(load_checkpoint(o.out).state->iterations);
  };
  REQUIRE(run.run() == RunEnd::IterationLimit);
  CHECK(failed_at == std::vector<std::int64_t>{2, 3, 4});
  CHECK(on_disk_then == std::vector<std::int64_t>{1, 1, 1});  // the last good one stayed
  CHECK(run.failed_checkpoints() == 3);
  CHECK(load_checkpoint(o.out).state->iterations == 7);  // retried and written again
}
