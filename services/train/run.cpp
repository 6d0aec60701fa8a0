// The Torch-free half of isac_train: the "train" section, log formats and the logged,
// checkpointed run behind `isac train`.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "services/sim/json_reader.hpp"
#include "services/train/trainer.hpp"

namespace isac::train {

namespace fs = std::filesystem;

namespace {

// train.<key> as true or false, `fallback` when absent.
bool boolean_or(sim::JsonReader& r, const std::string& key, bool fallback) {
  if (!r.has(key)) return fallback;
  const nlohmann::json& v = r.raw(key);
  if (!v.is_boolean()) throw sim::ConfigError("train." + key + ": expected true or false");
  return v.get<bool>();
}

}  // namespace

TrainConfig parse_train_config(const sim::Config& config) {
  TrainConfig t;
  sim::JsonReader r(config.train, "train");
  t.optimizer = r.text_or("optimizer", t.optimizer, {"rmsprop"});
  t.learning_rate = r.number_or("learning_rate", t.learning_rate, 1e-8, 1.0);
  t.value_coef = r.number_or("value_coef", t.value_coef, 0.0, 1e6);
  t.entropy_coef = r.number_or("entropy_coef", t.entropy_coef, 0.0, 1e3);
  t.grad_clip_norm = r.number_or("grad_clip_norm", t.grad_clip_norm, 0.0, 1e9);
  t.rmsprop_alpha = r.number_or("rmsprop_alpha", t.rmsprop_alpha, 0.0, 0.999999);
  t.rmsprop_eps = r.number_or("rmsprop_eps", t.rmsprop_eps, 1e-12, 1.0);
  t.batch_episodes = r.integer_or("batch_episodes", t.batch_episodes, 1, 4096);
  t.episodes_per_epoch = r.integer_or("episodes_per_epoch", t.episodes_per_epoch, 1, 100000000);
  t.epochs = r.integer_or("epochs", t.epochs, 0, 1000000);
  t.reward_scale = r.number_or("reward_scale", t.reward_scale, 1e-12, 1e12);
  t.threads = r.integer_or("threads", t.threads, 1, 256);
  t.torch_threads = r.integer_or("torch_threads", t.torch_threads, 1, 256);
  t.rollout_threads = r.integer_or("rollout_threads", t.rollout_threads, 1, 256);
  t.normalize_advantage = boolean_or(r, "normalize_advantage", t.normalize_advantage);
  t.credit = r.text_or("credit", t.credit, {"team", "agent"});
  t.comm = r.text_or("comm", t.comm, {"channel", "perfect", "none"});
  t.comm_perfect_epochs = r.integer_or("comm_perfect_epochs", t.comm_perfect_epochs, 0, 1000000);
  t.gae_lambda = r.number_or("gae_lambda", t.gae_lambda, 0.0, 1.0);
  t.novelty_bonus = r.number_or("novelty_bonus", t.novelty_bonus, 0.0, 1e9);
  t.novelty_cell_m = r.number_or("novelty_cell_m", t.novelty_cell_m, 1.0, 1e6);
  t.comm_bonus = r.number_or("comm_bonus", t.comm_bonus, 0.0, 1e9);
  t.comm_bonus_power_only = boolean_or(r, "comm_bonus_power_only", t.comm_bonus_power_only);
  t.comm_bonus_team = boolean_or(r, "comm_bonus_team", t.comm_bonus_team);
  t.comm_bonus_start_epoch = r.integer_or("comm_bonus_start_epoch", t.comm_bonus_start_epoch, 0, 1000000);
  t.comm_bonus_power_weight = r.number_or("comm_bonus_power_weight", t.comm_bonus_power_weight, 0.0, 1e3);
  r.finish();
  if (t.episodes_per_epoch % t.batch_episodes != 0) {
    throw sim::ConfigError("train.episodes_per_epoch = " + std::to_string(t.episodes_per_epoch) +
                           ": must be a multiple of train.batch_episodes = " + std::to_string(t.batch_episodes));
  }
  if (config.uav.count < 2) throw sim::ConfigError("uav.count: training needs at least 2 UAVs");
  return t;
}

nlohmann::json train_config_json(const TrainConfig& t) {
  return {{"optimizer", t.optimizer},
          {"learning_rate", t.learning_rate},
          {"value_coef", t.value_coef},
          {"entropy_coef", t.entropy_coef},
          {"grad_clip_norm", t.grad_clip_norm},
          {"rmsprop_alpha", t.rmsprop_alpha},
          {"rmsprop_eps", t.rmsprop_eps},
          {"batch_episodes", t.batch_episodes},
          {"episodes_per_epoch", t.episodes_per_epoch},
          {"epochs", t.epochs},
          {"reward_scale", t.reward_scale},
          {"normalize_advantage", t.normalize_advantage},
          {"credit", t.credit},
          {"comm", t.comm},
          {"comm_perfect_epochs", t.comm_perfect_epochs},
          {"gae_lambda", t.gae_lambda},
          {"novelty_bonus", t.novelty_bonus},
          {"novelty_cell_m", t.novelty_cell_m},
          {"comm_bonus", t.comm_bonus},
          {"comm_bonus_power_only", t.comm_bonus_power_only},
          {"comm_bonus_power_weight", t.comm_bonus_power_weight},
          {"comm_bonus_start_epoch", t.comm_bonus_start_epoch},
          {"comm_bonus_team", t.comm_bonus_team},
          {"threads", t.threads},
          {"torch_threads", t.torch_threads},
          {"rollout_threads", t.rollout_threads}};
}

nlohmann::json epoch_stats_json(const EpochStats& s) {
  return {{"epoch", s.epoch},
          {"episodes", s.episodes},
          {"updates", s.updates},
          {"coverage", s.coverage},
          {"instant_coverage", s.instant_coverage},
          {"discounted_reward", s.discounted_reward},
          {"efficiency", s.efficiency},
          {"policy_loss", s.policy_loss},
          {"value_loss", s.value_loss},
          {"entropy", s.entropy},
          {"total_loss", s.total_loss},
          {"grad_norm", s.grad_norm},
          {"env_steps", s.env_steps},
          {"seconds", s.seconds},
          {"rollout_seconds", s.rollout_seconds},
          {"update_seconds", s.update_seconds},
          {"env_steps_per_s", s.env_steps_per_s}};
}

std::string epoch_stats_csv_header() {
  return "epoch,episodes,updates,coverage,instant_coverage,discounted_reward,efficiency,policy_loss,value_loss,"
         "entropy,total_loss,grad_norm,env_steps,seconds,rollout_seconds,update_seconds,env_steps_per_s";
}

std::string epoch_stats_csv_row(const EpochStats& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%d,%d,%d,%.6f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%ld,%.4f,%.4f,%.4f,%.1f",
                s.epoch, s.episodes, s.updates, s.coverage, s.instant_coverage, s.discounted_reward, s.efficiency,
                s.policy_loss, s.value_loss, s.entropy, s.total_loss, s.grad_norm, s.env_steps, s.seconds,
                s.rollout_seconds, s.update_seconds, s.env_steps_per_s);
  return buf;
}

std::string checkpoint_path(const std::string& out_dir) { return (fs::path(out_dir) / "checkpoint.pt").string(); }

namespace {

// Keeps the header and the rows of epochs <= `epoch` (rows a killed run logged after its
// last checkpoint are played again on resume).
void truncate_log(const fs::path& path, int epoch, bool csv) {
  if (!fs::exists(path)) return;
  std::ifstream in(path);
  std::ostringstream kept;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    int e = 0;
    if (csv) {
      if (first) {
        kept << line << "\n";
        first = false;
        continue;
      }
      e = std::atoi(line.c_str());
    } else {
      try {
        e = nlohmann::json::parse(line).at("epoch").get<int>();
      } catch (const std::exception&) {
        continue;  // a line cut by the kill
      }
    }
    if (e >= 1 && e <= epoch) kept << line << "\n";
  }
  in.close();
  const fs::path tmp = path.string() + ".tmp";
  std::ofstream(tmp) << kept.str();
  fs::rename(tmp, path);
}

}  // namespace

int run_training(const RunOptions& o) {
  const fs::path dir(o.out_dir);
  const std::string ckpt = checkpoint_path(o.out_dir);
  std::unique_ptr<Trainer> trainer;
  if (o.resume) {
    trainer = Trainer::resume(ckpt);
    truncate_log(dir / "log.csv", trainer->epoch(), true);
    truncate_log(dir / "log.jsonl", trainer->epoch(), false);
  } else {
    if (fs::exists(ckpt)) {
      throw std::runtime_error("\"" + o.out_dir + "\" already holds a run; use --resume " + o.out_dir +
                               " or another --out");
    }
    fs::create_directories(dir);
    const sim::Config config = sim::load_config(o.config_path);
    trainer = std::make_unique<Trainer>(config, o.seed);
    std::ofstream(dir / "config.json") << config.source.dump(2) << "\n";
    std::ofstream(dir / "log.csv") << epoch_stats_csv_header() << "\n";
    std::ofstream(dir / "log.jsonl");
  }
  if (o.epochs > 0) trainer->set_target_epochs(o.epochs);
  if (!o.resume) trainer->save_checkpoint(ckpt);  // epoch 0, so that --resume works at once
  std::ofstream csv(dir / "log.csv", std::ios::app), jsonl(dir / "log.jsonl", std::ios::app);
  int run = 0;
  double seconds = 0;
  while (trainer->epoch() < trainer->target_epochs()) {
    const EpochStats s = trainer->run_epoch();
    ++run;
    seconds += s.seconds;
    csv << epoch_stats_csv_row(s) << "\n" << std::flush;
    jsonl << epoch_stats_json(s).dump() << "\n" << std::flush;
    trainer->save_checkpoint(ckpt);
    if (o.on_epoch) {
      o.on_epoch(s, trainer->target_epochs(), seconds / run * (trainer->target_epochs() - trainer->epoch()));
    }
  }
  return run;
}

}  // namespace isac::train
