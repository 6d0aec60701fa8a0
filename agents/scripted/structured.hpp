// Scripted swarms for structured targets (issue 27): what an operator of the clustered and
// corridor scenarios would fly. "lanes" (corridors): each UAV watches its own stretch of one
// corridor lane, known from the scenario config (targets.corridor_lanes_m) as the lawnmower
// knows the area. "cluster_hunter" (clusters, whose centres are drawn per episode and unknown
// in advance): each UAV sweeps its own strip and flies over every target it senses there, so a
// cluster it finds holds it. Both decide from the UAV's own observation only; no Torch.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "services/sim/world.hpp"

namespace isac::scripted {

// The strongest target that observation `o` lists (its [x, y], m) that is not within 1 m of one
// in `visited` and that `wanted(x, y)` accepts (all, without it); a target on the way that lies
// within `visit_radius_m` of the UAV at (x_m, y_m) is added to `visited` and passed over. None
// when no such target is left. The greedy baseline and cluster_hunter hunt with it.
std::optional<std::array<double, 2>> strongest_unvisited_target(const sim::Model& model, const float* o, double x_m,
                                                                double y_m, double visit_radius_m,
                                                                std::vector<std::array<double, 2>>& visited,
                                                                const std::function<bool(double, double)>& wanted = {});

// A stretch of a corridor lane (m): from (x0_m, y0_m) to (x1_m, y1_m), in the lane's direction.
struct LaneSegment {
  double x0_m = 0, y0_m = 0, x1_m = 0, y1_m = 0;
};

// UAV `uav_id`'s stretch: lane uav_id mod L of the L lanes of targets.corridor_lanes_m (round
// robin), split into equal consecutive parts among the UAVs on that lane, part uav_id div L.
// Throws std::invalid_argument when the scenario has no corridor lanes (targets.motion is not
// "corridors").
LaneSegment lane_segment(const sim::Model& model, int uav_id);

// How a "lanes" UAV flies its stretch.
struct LanesOptions {
  // Share of the stretch patrolled back and forth, centred on its middle: 1 patrols the whole
  // stretch, 0 holds at its middle (flying one step off and back, as no move hovers).
  double patrol_fraction = 0.0;
  // Where the patrolled span is centred along the stretch, in [0, 1] (0.5: its middle); the
  // span is shifted to stay inside the stretch. The defaults (hold a quarter of the way along)
  // are the best measured on config/corridors.json (docs/results.md).
  double span_centre = 0.25;
};

// The "lanes" swarm: each UAV flies straight to the nearest point of its patrolled span of
// lane_segment(), then patrols it back and forth at full power. Throws std::invalid_argument
// (naming targets.corridor_lanes_m) on a scenario without corridors.
std::unique_ptr<ScriptedPolicy> make_lanes_policy(const sim::Model& model, const LanesOptions& options = {});

// How a "cluster_hunter" UAV searches and hunts. The defaults are the best instantaneous
// coverage measured on config/clusters.json (docs/results.md).
struct ClusterHunterOptions {
  // Lane spacing of the search sweep of the UAV's own vertical strip (m).
  double lane_spacing_m = 300;
  // How far beyond its strip, on either side, a target still draws the UAV (m).
  double strip_margin_m = 100;
  // A target counts as flown over once the UAV is this close to it horizontally (m).
  double visit_radius_m = 10;
};

// The "cluster_hunter" swarm: each UAV flies, at full power, to the strongest target it senses
// inside its own vertical strip (the lawnmower's, widened by strip_margin_m on each side) that
// it has not yet flown over (within visit_radius_m); with none such, it sweeps its strip back and
// forth (lanes lane_spacing_m apart). A cluster it finds holds it until it has flown over every
// target of it there that it senses; the strips keep the UAVs on different clusters.
std::unique_ptr<ScriptedPolicy> make_cluster_hunter_policy(const sim::Model& model,
                                                           const ClusterHunterOptions& options = {});

}  // namespace isac::scripted
