// Scripted swarms: the baselines the learned policy is measured against. Each controls one
// UAV from its own observation only (as a decentralised agent must), with its own seeded
// generator: "random" (uniform move and power), "greedy" (toward the strongest sensed
// target not yet visited, else a straight-line exploration that turns at the border) and
// "lawnmower" (a boustrophedon sweep of its own vertical strip of the area); and, for the
// structured scenarios, "lanes" (corridors) and "cluster_hunter" (clusters), in structured.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "services/sim/rng.hpp"
#include "services/sim/world.hpp"

namespace isac::scripted {

// One UAV's decision.
struct Decision {
  // Move index in [0, 8).
  int move = 0;
  // Power index in [0, P).
  int power = 0;
};

// Controller of one UAV.
class ScriptedPolicy {
 public:
  virtual ~ScriptedPolicy() = default;
  // Starts an episode for UAV `uav_id`, reseeding the controller's generator with `seed`.
  virtual void reset(int uav_id, uint64_t seed) = 0;
  // Decides from the UAV's observation (Model::obs_size floats).
  virtual Decision act(const float* observation) = 0;
};

// The registry of scripted policy names, in listing order: the one list every tool, usage
// line and message uses.
const std::vector<std::string>& scripted_policy_names();

// The baselines among them, in listing order: "random", "greedy", "lawnmower", which fly any
// scenario unchanged and are the reference levels of `isac figures` and its comparison tables.
// The others are made for one kind of scenario (agents/scripted/structured.hpp).
const std::vector<std::string>& scripted_baseline_names();

// True when `name` is a scripted policy (one of scripted_policy_names()).
bool is_scripted_policy(const std::string& name);

// The names for a message, "random, greedy, lawnmower, lanes or cluster_hunter"; with
// `alternative` (e.g. "a checkpoint file") it comes last: "random, ..., cluster_hunter or a
// checkpoint file".
std::string scripted_policy_list(const std::string& alternative = "");

// The names for a usage line, joined by '|': "random|greedy|lawnmower|lanes|cluster_hunter".
std::string scripted_policy_choices();

// Builds one of scripted_policy_names(); throws std::invalid_argument naming the allowed ones otherwise.
std::unique_ptr<ScriptedPolicy> make_scripted_policy(const std::string& name, const sim::Model& model);

// How the lawnmower teacher of imitation departs from the baseline's sweep.
struct LawnmowerTeacher {
  // Lane spacing of the sweep (m); 0: the baseline's (baselines.lawnmower_lane_spacing_m).
  double lane_spacing_m = 0;
  // Start the sweep from the strip's corner nearest the UAV's first position (the baseline
  // always starts bottom-left of its strip).
  bool from_nearest_corner = false;
};

// The lawnmower as a teacher for imitation (not a baseline, not in the registry): the same
// sweep of the UAV's own strip, but a waypoint also counts as reached once the UAV is past it
// along its leg, so from a state off the sweep it goes on with the sweep instead of turning back
// to a missed point; `teacher` may change the lane spacing and the corner it starts from.
std::unique_ptr<ScriptedPolicy> make_lawnmower_teacher(const sim::Model& model, const LawnmowerTeacher& teacher = {});

// The lawnmower's boustrophedon sweep of the vertical strip [x_lo_m, x_hi_m] of the area, as
// waypoints (x, y) in metres: lanes at most `lane_spacing_m` apart, each running between
// y = lane_spacing_m / 2 (at most half the height) and the far side less that; from the
// strip's left lane (or, `from_right`, its right one), the first lane flown up (or, `from_top`,
// down). The baseline is (false, false) on strip m = [m W / M, (m + 1) W / M].
std::vector<std::array<double, 2>> sweep_waypoints(const sim::Model& model, double x_lo_m, double x_hi_m,
                                                   double lane_spacing_m, bool from_right, bool from_top);

// The move among the 8 whose direction is closest to (dx, dy).
int move_toward(const sim::Model& model, double dx, double dy);

}  // namespace isac::scripted
