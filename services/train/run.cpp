// The logged, checkpointed run behind `isac train` (no Torch).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "services/train/trainer.hpp"

namespace isac::train {

namespace fs = std::filesystem;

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
    parse_train_config(config, o.config_path);  // errors name the file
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
