// The scripted teacher of train.imitation: its controllers, labels and flown moves.
#include "services/train/teacher.hpp"

namespace isac::train {

Teacher::Teacher(const TrainConfig& config, const sim::Model& model, int num_envs, int steps)
    : num_uavs_(model.num_uavs),
      rows_(static_cast<size_t>(num_envs) * model.num_uavs),
      obs_size_(model.obs_size),
      noise_(config.imitation_noise),
      moves_(static_cast<size_t>(steps) * rows_, 0),
      powers_(static_cast<size_t>(steps) * rows_, 0),
      noise_rngs_(num_envs) {
  const bool replanning =
      config.imitation == Imitation::kReplanningLawnmower || config.imitation == Imitation::kNearestCornerLawnmower;
  scripted::LawnmowerTeacher sweep;
  sweep.lane_spacing_m = config.imitation_lane_spacing_m;
  sweep.from_nearest_corner = config.imitation == Imitation::kNearestCornerLawnmower;
  for (size_t r = 0; r < rows_; ++r) {
    controllers_.push_back(replanning ? scripted::make_lawnmower_teacher(model, sweep)
                                      : scripted::make_scripted_policy(imitation_name(config.imitation), model));
  }
}

void Teacher::reset_env(int env, uint64_t seed, uint64_t episode) {
  for (int m = 0; m < num_uavs_; ++m) {
    controllers_[static_cast<size_t>(env) * num_uavs_ + m]->reset(m, sim::agent_seed(seed, episode, m));
  }
  noise_rngs_[env].reseed(sim::derive_seed(seed, episode, 0, 0xDA27));
}

void Teacher::label(int t, size_t row0, size_t row1, const sim::BatchState& state) {
  for (size_t r = row0; r < row1; ++r) {
    const scripted::Decision d = controllers_[r]->act(&state.obs[r * obs_size_]);
    moves_[t * rows_ + r] = d.move;
    powers_[t * rows_ + r] = d.power;
  }
}

void Teacher::fly(int t, size_t row0, size_t row1, sim::BatchActions& actions) {
  for (size_t r = row0; r < row1; ++r) {
    actions.move[r] = static_cast<int>(moves_[t * rows_ + r]);
    if (noise_ > 0) {
      sim::Rng& noise = noise_rngs_[r / num_uavs_];
      if (noise.uniform() < noise_) actions.move[r] = static_cast<int>(noise.below(sim::kNumMoves));
    }
  }
}

double Teacher::agreement(const std::vector<int64_t>& flown) const {
  size_t same = 0;
  for (size_t i = 0; i < moves_.size(); ++i) same += moves_[i] == flown[i];
  return static_cast<double>(same) / static_cast<double>(moves_.size());
}

}  // namespace isac::train
