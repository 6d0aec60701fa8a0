// isac_twin._policy: the shipped learned policies for the Python package, on the C++ network of
// agents/policy (LibTorch, never Python Torch). A Network holds a checkpoint's weights; an Actor
// drives every UAV of N environments of one scenario with policy::BatchActor, which keeps the
// LSTM state of each environment and UAV and samples with agent_seed(seed, episode, uav):
// environments whose episode index changed are reset first, as `isac eval` resets them.
// Imported only when isac_twin.policy is used, so `import isac_twin` loads no LibTorch.
#include <memory>
#include <string>

#include "agents/policy/policy.hpp"
#include "python/src/bindings.hpp"
#include "python/src/controllers.hpp"
#include "services/sim/world.hpp"

namespace isac::python {

namespace {

// A BatchActor for N environments of one scenario, with the BatchState it reads.
class Actor {
 public:
  // The network `weights` for `num_envs` environments of the validated `config_document`, with
  // the comm, power and action modes of `isac eval` (by name).
  Actor(const policy::Policy& weights, const std::string& config_document, int num_envs, const std::string& comm,
        const std::string& power, const std::string& actions)
      : model_(sim::make_model(sim::parse_config(nlohmann::json::parse(config_document)))),
        state_(sim::make_batch_state(model_, num_envs)),
        actions_(sim::make_batch_actions(model_, num_envs)) {
    weights.check_compatible(model_);
    actor_ = std::make_unique<policy::BatchActor>(weights, model_, num_envs, policy::parse_comm_mode(comm),
                                                  policy::parse_power_mode(power));
    actor_->set_action_mode(policy::parse_action_mode(actions));
  }

  // Decides for every UAV; returns (move, power, message) as (E, M), (E, M), (E, M, s) arrays.
  py::tuple act(py::handle obs, py::handle msgs, py::handle episodes, uint64_t seed) {
    const py::ssize_t E = state_.num_envs, M = model_.num_uavs;
    auto o = checked_array<float>(obs, "obs", {E, M, model_.obs_size}, "f");
    auto a = checked_array<float>(msgs, "msgs", {E, M, model_.num_message_slots, model_.adapted_size}, "f");
    auto ep = checked_array<int64_t>(episodes, "episodes", {E}, "iu");
    const auto& started = tracker_.update(ep.data(), state_.num_envs);
    py::array_t<int32_t> move({E, M}), power({E, M});
    py::array_t<float> message({E, M, static_cast<py::ssize_t>(model_.message_size)});
    {
      py::gil_scoped_release release;
      for (int e = 0; e < state_.num_envs; ++e)
        if (started[e]) actor_->reset_env(e, seed, static_cast<uint64_t>(ep.data()[e]));
      std::copy(o.data(), o.data() + o.size(), state_.obs.begin());
      std::copy(a.data(), a.data() + a.size(), state_.adapted.begin());
      actor_->act(state_, actions_);
    }
    std::copy(actions_.move.begin(), actions_.move.end(), move.mutable_data());
    std::copy(actions_.power.begin(), actions_.power.end(), power.mutable_data());
    std::copy(actions_.message.begin(), actions_.message.end(), message.mutable_data());
    return py::make_tuple(move, power, message);
  }
  // Every environment starts afresh at the next act().
  void forget() { tracker_.forget(); }

 private:
  // The scenario, the batch the actor reads (obs and adapted copied in), the actions it writes.
  sim::Model model_;
  sim::BatchState state_;
  sim::BatchActions actions_;
  // The network with the LSTM states of every row, and the episode of each environment.
  std::unique_ptr<policy::BatchActor> actor_;
  EpisodeTracker tracker_;
};

}  // namespace

}  // namespace isac::python

PYBIND11_MODULE(_policy, m) {
  namespace py = pybind11;
  using namespace isac;
  m.doc() = "isac_twin._policy: the learned policies on the C++ network (LibTorch)";
  // sim::ConfigError becomes isac_twin.ConfigError: _core registers that translation for both.
  py::module_::import("isac_twin._core");
  py::class_<policy::Policy>(m, "Network", "A checkpoint's weights (agents/policy)")
      .def(py::init([](const std::string& path) { return policy::Policy::load(path); }), py::arg("path"))
      .def_property_readonly("num_parameters", &policy::Policy::num_parameters)
      .def_property_readonly("trained_config", [](const policy::Policy& p) { return p.trained_config().dump(); });
  py::class_<python::Actor>(m, "Actor", "The network acting for every UAV of N environments")
      .def(py::init<const policy::Policy&, const std::string&, int, const std::string&, const std::string&,
                    const std::string&>(),
           py::arg("network"), py::arg("config_document"), py::arg("num_envs"), py::arg("comm") = "channel",
           py::arg("power") = "learned", py::arg("actions") = "sampled")
      .def("act", &python::Actor::act, py::arg("obs"), py::arg("msgs"), py::arg("episodes"), py::arg("seed"))
      .def("forget", &python::Actor::forget);
}
