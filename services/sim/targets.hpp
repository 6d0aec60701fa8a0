// Targets with structure: where targets.placement = "clusters" places them at episode start
// (Gaussian clusters around centres fixed in the config or drawn per episode), and how
// targets.motion = "corridors" (straight lanes from an entry to an exit, re-entering) and
// "patrol" (circular loops) move them. Placement draws from the episode's world generator,
// motion from each target's own generator (target_motion_seed), as random waypoint does.
// Motion keeps its state in BatchState's random-waypoint fields: target_waypoint_xy (a
// corridor target's exit point), target_speed_mps (its speed) and target_rng.
#pragma once

#include <cmath>
#include <cstddef>

#include "services/sim/rng.hpp"
#include "services/sim/world.hpp"

namespace isac::sim {

// Moves the point `p` ([x, y], m) straight toward `w` by `reach_m`, or onto `w` when that is no
// farther (then true); `d_m` gets the distance from `p` to `w` before the move. Random waypoint
// and corridor legs both fly this way.
inline bool fly_toward(double* p, const double* w, double reach_m, double& d_m) {
  const double dx = w[0] - p[0], dy = w[1] - p[1];
  d_m = std::sqrt(dx * dx + dy * dy);
  if (d_m > reach_m) {
    p[0] += dx / d_m * reach_m;
    p[1] += dy / d_m * reach_m;
    return false;
  }
  p[0] = w[0];
  p[1] = w[1];
  return true;
}

// The cluster centres of one episode (m): count of them, [x, y] each.
struct ClusterCentres {
  int count = 0;
  double xy_m[2 * kMaxTargetClusters] = {};
};

// The episode's cluster centres: targets.cluster_centers_m when fixed, else drawn uniformly
// from `world_rng` in the target area shrunk by two spreads on each side (the whole area when
// that leaves nothing). Draws nothing unless placement is clusters with drawn centres.
ClusterCentres episode_cluster_centres(const Model& model, Rng& world_rng);

// Places one target horizontally ([x, y] into `xy_m`) in a cluster: a centre chosen uniformly,
// then a Gaussian of targets.cluster_spread_m per axis, clamped to the target area.
void place_in_cluster(const Model& model, const ClusterCentres& centres, Rng& world_rng, double* xy_m);

// Starts corridor or patrol target `target` (its flat index `flat` = env * q + target) from
// its own generator: a corridor target on a lane drawn uniformly, at a uniform point along
// it and a uniform lateral offset within corridor_width_m / 2, flying to the exit at a speed
// uniform in targets.speed_mps; a patrol target on loop target mod (number of loops), at a
// uniform angle, with a speed drawn the same way, kept for the episode.
void start_structured_motion(const Model& model, BatchState& s, size_t flat, int target);

// Advances a corridor or patrol target by `step_s` seconds: along its lane (at the exit it
// re-enters at the entry of a lane drawn anew, with a new offset and speed, and spends the
// rest of the step there), or counter-clockwise round its loop. The altitude stays as placed.
void advance_structured_motion(const Model& model, BatchState& s, size_t flat, int target, double step_s);

}  // namespace isac::sim
