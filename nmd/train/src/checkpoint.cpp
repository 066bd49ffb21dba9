// Model checkpoints as safetensors: weights under their PyTorch names, the
// z-score statistics and feature layout as tensors, the configuration, skeleton
// and vocabularies as __metadata__ strings, optional training state.
#include "nmd/train/checkpoint.hpp"

#include <charconv>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <type_traits>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/safetensors.hpp"

namespace nmd {
namespace {

// One configuration field: its metadata key and how to print and parse it.
struct ConfigField {
  const char* key;
  std::function<std::string(const NmdConfig&)> get;
  std::function<void(NmdConfig&, const std::string&)> set;
};

template <typename T>
ConfigField field(const char* key, T NmdConfig::*member) {
  return {key,
          [member](const NmdConfig& c) {
            // Doubles in the shortest text that reads back as the same value
            // (0.1, not 0.10000000000000001), as the BVH writer does.
            if constexpr (std::is_floating_point_v<T>) {
              char buf[32];
              const auto end = std::to_chars(buf, buf + sizeof buf, c.*member).ptr;
              return std::string(buf, end);
            } else {
              std::ostringstream out;
              out << c.*member;
              return out.str();
            }
          },
          [member, key](NmdConfig& c, const std::string& text) {
            // The whole text, nothing after the number ("128abc" is refused).
            std::istringstream in(text);
            T value{};
            if (!(in >> value) || !(in >> std::ws).eof())
              throw IoError(cat("config.", key, ": cannot parse '", text, "'"));
            c.*member = value;
          }};
}

const std::vector<ConfigField>& config_fields() {
  static const std::vector<ConfigField> fields = {
      field(schema::kFeatures, &NmdConfig::features),
      field(schema::kFrames, &NmdConfig::frames),
      field(schema::kHidden, &NmdConfig::hidden),
      field(schema::kContentDim, &NmdConfig::content_dim),
      field(schema::kStyleDim, &NmdConfig::style_dim),
      field(schema::kContentSegments, &NmdConfig::content_segments),
      field("w_kl", &NmdConfig::w_kl),
      field("lambda_adv", &NmdConfig::lambda_adv),
      field("tau", &NmdConfig::tau),
      field("beta", &NmdConfig::beta),
      field("triplets", &NmdConfig::triplets),
      field("lr", &NmdConfig::lr),
      field("lr_neutral", &NmdConfig::lr_neutral),
      field("adam_beta1", &NmdConfig::adam_beta1),
      field("adam_beta2", &NmdConfig::adam_beta2),
      field("adam_eps", &NmdConfig::adam_eps),
      field("clip_norm", &NmdConfig::clip_norm),
      field("epochs", &NmdConfig::epochs),
      field("lr_step_epochs", &NmdConfig::lr_step_epochs),
      field("lr_gamma", &NmdConfig::lr_gamma),
      field("batch", &NmdConfig::batch),
      field("grid_styles", &NmdConfig::grid_styles),
      field("grid_contents", &NmdConfig::grid_contents),
      field("use_neutral_decoder", &NmdConfig::use_neutral_decoder),
      field("use_clustering", &NmdConfig::use_clustering),
      // Absent from checkpoints written before the levers: the defaults (off).
      field("content_temperature", &NmdConfig::content_temperature),
      field("content_cross_style", &NmdConfig::content_cross_style),
      field("w_vel", &NmdConfig::w_vel),
      field("kl_per_window", &NmdConfig::kl_per_window),
      field("w_swap", &NmdConfig::w_swap),
      field("swap_keep", &NmdConfig::swap_keep),
      field("swap_fixed_encoders", &NmdConfig::swap_fixed_encoders),
      field("rec_style_partner", &NmdConfig::rec_style_partner),
      field("w_style_adv", &NmdConfig::w_style_adv),
      field("style_adv_steps", &NmdConfig::style_adv_steps),
      field("style_classes", &NmdConfig::style_classes),
      field("w_foot", &NmdConfig::w_foot),
      field("confusable_contents", &NmdConfig::confusable_contents),
      field("contact_channels", &NmdConfig::contact_channels),
      field("w_contact", &NmdConfig::w_contact),
      field("ema_decay", &NmdConfig::ema_decay),
  };
  return fields;
}

void add_rng(io::SafetensorsWriter& w, const std::string& name, const Rng::State& s) {
  std::vector<std::int64_t> words;
  for (std::uint64_t x : s.s) words.push_back(static_cast<std::int64_t>(x));
  words.push_back(s.has_spare ? 1 : 0);
  w.add_i64(name, words, {words.size()});
  MatrixD spare(1, 1);
  spare(0, 0) = s.spare;
  w.add_f64(name + ".spare", spare);
}

Rng::State read_rng(const io::Checkpoint& c, const std::string& name) {
  const auto words = c.int64s(name, 5);
  Rng::State s{};
  for (int i = 0; i < 4; ++i)
    s.s[i] = static_cast<std::uint64_t>(words[static_cast<std::size_t>(i)]);
  s.has_spare = words[4] != 0;
  s.spare = c.matrix_f64(name + ".spare", 1, 1)(0, 0);
  return s;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> config_to_metadata(const NmdConfig& config) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const ConfigField& f : config_fields())
    out.emplace_back(schema::config_key(f.key), f.get(config));
  return out;
}

NmdConfig config_from_metadata(const std::vector<std::pair<std::string, std::string>>& metadata) {
  NmdConfig config;
  for (const auto& [key, value] : metadata)
    for (const ConfigField& f : config_fields())
      if (key == schema::config_key(f.key)) f.set(config, value);
  return config;
}

void save_checkpoint(const std::string& path, Nmd& model, const ModelData& data,
                     const TrainState* state) {
  io::SafetensorsWriter w;
  for (ag::Param* p : model.params()) w.add(p->name, p->value);
  io::write_model_data(w, data, model.config().features);
  w.set_metadata(schema::kFormatKey, schema::kFormat);
  for (const auto& [key, value] : config_to_metadata(model.config())) w.set_metadata(key, value);

  if (state != nullptr) {
    const ag::AdamState& a = state->adam;
    if (a.m.size() != a.v.size() || a.m.size() != a.steps.size())
      throw ValueError("save_checkpoint: inconsistent Adam state");
    for (std::size_t i = 0; i < a.m.size(); ++i) {
      const std::string idx = std::to_string(i);
      // The moments are float in the engine: F32 keeps them exactly.
      w.add("train.adam.m." + idx, a.m[i]);
      w.add("train.adam.v." + idx, a.v[i]);
    }
    w.add_i64("train.adam.steps", a.steps, {a.steps.size()});
    {
      MatrixD lrs(static_cast<Index>(a.lrs.size()), 1);
      for (Index i = 0; i < lrs.rows(); ++i) lrs(i, 0) = a.lrs[static_cast<std::size_t>(i)];
      w.add_f64("train.adam.lrs", lrs);
      MatrixD base(static_cast<Index>(state->scheduler.base_lrs.size()), 1);
      for (Index i = 0; i < base.rows(); ++i)
        base(i, 0) = state->scheduler.base_lrs[static_cast<std::size_t>(i)];
      w.add_f64("train.scheduler.base_lrs", base);
    }
    w.add_i64("train.counters",
              {state->epoch, state->step, state->iterations, state->scheduler.last_epoch,
               static_cast<std::int64_t>(state->seed)},
              {5});
    const std::vector<ag::Param*> params = model.params();
    if (!state->average.empty() && state->average.size() != params.size())
      throw ValueError("save_checkpoint: the weight average does not match the parameters");
    for (std::size_t i = 0; i < state->average.size(); ++i)
      w.add(cat("train.average.", i), state->average[i]);  // F32, as the weights
    add_rng(w, "train.sampler_rng", state->sampler_rng);
    add_rng(w, "train.noise_rng", state->noise_rng);
    MatrixD elapsed(1, 1);
    elapsed(0, 0) = state->elapsed_seconds;
    w.add_f64("train.elapsed_seconds", elapsed);
    w.set_metadata(schema::kTrainCommandLine, state->command_line);
    w.set_metadata(schema::kTrainRanks, std::to_string(state->ranks));
  }
  w.write(path);
}

LoadedModel load_checkpoint(const std::string& path) {
  const io::Checkpoint c = io::Checkpoint::load(path);
  auto fail = [&](const std::string& what) -> IoError {
    return IoError(cat("checkpoint ", path, ": ", what));
  };
  if (!c.has_metadata(schema::kFormatKey) || c.metadata(schema::kFormatKey) != schema::kFormat)
    throw fail(cat("not an NMD checkpoint (metadata 'format' is not '", schema::kFormat, "')"));

  std::vector<std::pair<std::string, std::string>> meta;
  for (const auto& [k, v] : c.all_metadata()) meta.emplace_back(k, v);
  NmdConfig config;
  try {
    config = config_from_metadata(meta);
    config.validate();
  } catch (const Error& e) {
    throw fail(e.what());
  }

  // Before the model is built from the config, the tensors that carry its
  // sizes must be in the file with those shapes: the model then allocates no
  // more than the file holds (config.hidden = 6000 in a 2 MB file asked for
  // gigabytes before any shape was checked).
  {
    using namespace schema;
    const auto H = static_cast<std::uint64_t>(config.hidden);
    const auto D = static_cast<std::uint64_t>(config.features);
    auto expect_shape = [&](const std::string& name, std::uint64_t rows, std::uint64_t cols) {
      const io::TensorInfo& t = c.info(name);
      if (t.shape != std::vector<std::uint64_t>{rows, cols})
        throw fail(cat("tensor '", name, "' has shape ", io::shape_string(t.shape), ", expected [",
                       rows, ",", cols, "] from the config (hidden ", config.hidden, ", features ",
                       config.features, ", codes ", config.content_dim, " and ", config.style_dim,
                       ")"));
    };
    expect_shape(param(kContentLstm, kWeightHh), 4 * H, H);
    expect_shape(param(kContentLstm, kWeightIh), 4 * H, D);
    expect_shape(param(kContentMu, kWeight), static_cast<std::uint64_t>(config.content_dim), H);
    expect_shape(param(kStyleOut, kWeight), static_cast<std::uint64_t>(config.style_dim), H);
  }

  LoadedModel out;
  out.model = std::make_unique<Nmd>(config, 0);
  for (ag::Param* p : out.model->params()) {
    p->value = c.matrix(p->name, p->rows(), p->cols());
    if (!p->value.allFinite()) throw fail(cat("tensor '", p->name, "' has non-finite entries"));
  }
  out.data = io::read_model_data(c, config.features);

  if (c.has("train.counters")) {
    TrainState s;
    const auto counters = c.int64s("train.counters", 5);
    s.epoch = counters[0];
    s.step = counters[1];
    s.iterations = counters[2];
    s.scheduler.last_epoch = counters[3];
    s.seed = static_cast<std::uint64_t>(counters[4]);
    const std::size_t num_params = out.model->params().size();
    s.adam.steps = c.int64s("train.adam.steps");
    const std::size_t n = s.adam.steps.size();
    if (n != num_params)
      throw fail(cat("train.adam.steps has ", n, " entries for ", num_params, " parameters"));
    // Adam's parameters are ordered by group (neutral first, then the rest,
    // then the style classifier D when there is one); the shapes come from
    // that order.
    std::vector<ag::Param*> ordered = out.model->neutral_params();
    for (ag::Param* p : out.model->coupled_params()) ordered.push_back(p);
    for (ag::Param* p : out.model->style_params()) ordered.push_back(p);
    for (std::size_t i = 0; i < n; ++i) {
      const std::string idx = std::to_string(i);
      const Index r = ordered[i]->rows(), cc = ordered[i]->cols();
      s.adam.m.push_back(c.matrix("train.adam.m." + idx, r, cc));
      s.adam.v.push_back(c.matrix("train.adam.v." + idx, r, cc));
    }
    const Index groups = out.model->style_params().empty() ? 2 : 3;
    const MatrixD lrs = c.matrix_f64("train.adam.lrs", groups, 1);
    const MatrixD base = c.matrix_f64("train.scheduler.base_lrs", groups, 1);
    for (Index g = 0; g < groups; ++g) {
      s.adam.lrs.push_back(lrs(g, 0));
      s.scheduler.base_lrs.push_back(base(g, 0));
    }
    if (c.has("train.average.0")) {  // shaped like the parameters, in their order
      const std::vector<ag::Param*> params = out.model->params();
      for (std::size_t i = 0; i < params.size(); ++i) {
        s.average.push_back(
            c.matrix(cat("train.average.", i), params[i]->rows(), params[i]->cols()));
        if (!s.average.back().allFinite())
          throw fail(cat("tensor 'train.average.", i, "' has non-finite entries"));
      }
    }
    s.sampler_rng = read_rng(c, "train.sampler_rng");
    s.noise_rng = read_rng(c, "train.noise_rng");
    s.elapsed_seconds = c.matrix_f64("train.elapsed_seconds", 1, 1)(0, 0);
    s.command_line =
        c.has_metadata(schema::kTrainCommandLine) ? c.metadata(schema::kTrainCommandLine) : "";
    if (c.has_metadata(schema::kTrainRanks)) {
      try {
        s.ranks = std::stoll(c.metadata(schema::kTrainRanks));
      } catch (const std::exception&) {
        throw fail(cat(schema::kTrainRanks, " is '", c.metadata(schema::kTrainRanks),
                       "', not a number of processes"));
      }
    }
    out.state = std::move(s);
  }
  return out;
}

}  // namespace nmd
