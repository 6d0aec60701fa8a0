// isac_twin._core: the Torch-free extension of the Python package. It binds the batched world
// model (VectorEnv), the scripted baselines acting on its observations (ScriptedSwarm), the
// episode statistics of `isac eval` (EpisodeRecorder) and the seeds of an episode. A bad config
// key or value raises ValueError with the message `isac` prints; a bad action raises ValueError
// naming the env, UAV and range. step() runs without the GIL.
#include <memory>
#include <string>

#include "agents/scripted/scripted.hpp"
#include "python/src/bindings.hpp"
#include "python/src/controllers.hpp"
#include "python/src/vector_env.hpp"
#include "services/cli/config_path.hpp"

namespace isac::python {

namespace {

// A VectorEnv as Python holds it, with its output views made once: the buffers never move, so
// every call returns the same array objects. The views' base is a capsule holding the
// environment (not this object, which holds the views: no reference cycle).
struct PyVectorEnv {
  // The environments (shared with every view's capsule).
  std::shared_ptr<VectorEnv> env;
  // Where the config came from (its path, or "config" for a dict).
  std::string origin;
  // The capsule, and the views of the observations, messages, reward, done and info fields.
  py::object owner, obs, msgs, reward, done;
  py::dict info;
  // True while a step or reset runs without the GIL (another Python thread is refused).
  bool busy = false;
};

// Marks `self` busy for a step or reset (under the GIL), or raises RuntimeError when another
// Python thread is stepping or resetting it now.
class BusyGuard {
 public:
  explicit BusyGuard(PyVectorEnv& self) : self_(self) {
    if (self.busy) throw std::runtime_error("VectorEnv: another thread is stepping or resetting this environment");
    self.busy = true;
  }
  ~BusyGuard() { self_.busy = false; }
  BusyGuard(const BusyGuard&) = delete;
  BusyGuard& operator=(const BusyGuard&) = delete;

 private:
  PyVectorEnv& self_;
};

// Builds a VectorEnv from the Python arguments (config path or dict, overrides dict) and its views.
PyVectorEnv make_env(py::object config, int num_envs, uint64_t seed, py::object overrides, int num_threads,
                     bool autoreset) {
  if (num_envs < 1) throw py::value_error("num_envs = " + std::to_string(num_envs) + ": expected an integer >= 1");
  if (num_threads < 1 || num_threads > 256) {
    throw py::value_error("num_threads = " + std::to_string(num_threads) + ": expected an integer in [1, 256]");
  }
  if (num_threads > 1 && num_envs > StepPool::kMaxCount) {
    throw py::value_error("num_envs = " + std::to_string(num_envs) +
                          " with num_threads = " + std::to_string(num_threads) + ": expected at most " +
                          std::to_string(StepPool::kMaxCount) + " environments on several threads");
  }
  PyVectorEnv out;
  if (config.is_none()) config = py::str(cli::default_config_path());
  nlohmann::json document = config_document(config, out.origin);
  const sim::Config parsed = parse_config_with_overrides(std::move(document), out.origin, overrides_of(overrides));
  out.env = std::make_shared<VectorEnv>(parsed, num_envs, seed, num_threads, autoreset);
  out.owner = py::capsule(new std::shared_ptr<VectorEnv>(out.env),
                          [](void* p) { delete static_cast<std::shared_ptr<VectorEnv>*>(p); });
  const VectorEnv& env = *out.env;
  const sim::Model& m = env.model();
  const py::ssize_t E = env.num_envs(), M = m.num_uavs;
  const std::vector<py::ssize_t> e = {E};
  out.obs = view_of(env.state().obs.data(), {E, M, m.obs_size}, out.owner, false);
  out.msgs = view_of(env.state().adapted.data(), {E, M, m.num_message_slots, m.adapted_size}, out.owner, false);
  const StepInfo& i = env.info();
  out.reward = view_of(i.reward.data(), e, out.owner, false);
  out.done = view_of(reinterpret_cast<const bool*>(i.done.data()), e, out.owner, false);
  py::dict& d = out.info;
  d["reward"] = out.reward;
  d["reward_db_sum"] = view_of(i.reward_db_sum.data(), e, out.owner, false);
  d["instant_coverage"] = view_of(i.instant_coverage.data(), e, out.owner, false);
  d["episode_coverage"] = view_of(i.episode_coverage.data(), e, out.owner, false);
  d["transmitted"] = view_of(i.transmitted.data(), e, out.owner, false);
  d["decoded"] = view_of(i.decoded.data(), e, out.owner, false);
  d["detected"] = view_of(i.detected.data(), e, out.owner, false);
  d["lost"] = view_of(i.lost.data(), e, out.owner, false);
  d["sensed_links"] = view_of(i.sensed_links.data(), e, out.owner, false);
  d["new_targets"] = view_of(i.new_targets.data(), e, out.owner, false);
  d["episode"] = view_of(i.episode.data(), e, out.owner, false);
  d["step"] = view_of(i.step.data(), e, out.owner, false);
  return out;
}

// The view itself, or (copy) an independent copy of it.
py::object maybe_copy(const py::object& view, bool copy) { return copy ? view.attr("copy")() : view; }

// (obs, msgs) of the environments now: (E, M, obs_size) and (E, M, slots, s + 2) float32.
py::tuple observations(PyVectorEnv& self, bool copy) {
  return py::make_tuple(maybe_copy(self.obs, copy), maybe_copy(self.msgs, copy));
}

// The info dict of the last step: one (E,) array per StepMetrics field, plus episode and step.
py::dict info_of(PyVectorEnv& self, bool copy) {
  py::dict d;
  for (auto [key, value] : self.info) d[key] = maybe_copy(py::reinterpret_borrow<py::object>(value), copy);
  return d;
}

// VectorEnv.step: checks and copies the actions in, steps without the GIL, returns the views.
py::tuple step(PyVectorEnv& self, py::handle move, py::handle power, py::handle message, bool copy) {
  VectorEnv& env = *self.env;
  const sim::Model& m = env.model();
  const py::ssize_t E = env.num_envs(), M = m.num_uavs;
  auto mv = checked_array<int32_t>(move, "move", {E, M}, "iu");
  auto pw = checked_array<int32_t>(power, "power", {E, M}, "iu");
  py::array_t<float, py::array::c_style> msg;
  if (!message.is_none()) msg = checked_array<float>(message, "message", {E, M, m.message_size}, "fiu");
  BusyGuard guard(self);
  env.check_actions(mv.data(), pw.data());  // raises with the GIL held
  {
    py::gil_scoped_release release;
    env.step(mv.data(), pw.data(), message.is_none() ? nullptr : msg.data());
  }
  return py::make_tuple(maybe_copy(self.obs, copy), maybe_copy(self.msgs, copy), maybe_copy(self.reward, copy),
                        maybe_copy(self.done, copy), info_of(self, copy));
}

// Binds VectorEnv.
void bind_vector_env(py::module_& m) {
  py::class_<PyVectorEnv>(m, "VectorEnv", "N environments of one scenario, stepped together (docs/python.md)")
      .def(py::init(&make_env), py::arg("config") = py::none(), py::arg("num_envs") = 64, py::arg("seed") = 0,
           py::arg("overrides") = py::none(), py::arg("num_threads") = 1, py::arg("autoreset") = true)
      .def(
          "reset",
          [](PyVectorEnv& s, py::object seed, int64_t first_episode, bool copy) {
            if (first_episode < 0) throw py::value_error("first_episode must be >= 0");
            const uint64_t run_seed = seed.is_none() ? s.env->seed() : seed.cast<uint64_t>();
            BusyGuard guard(s);
            {
              py::gil_scoped_release release;
              s.env->reset(run_seed, first_episode);
            }
            return observations(s, copy);
          },
          py::arg("seed") = py::none(), py::arg("first_episode") = 0, py::arg("copy") = false)
      .def("step", &step, py::arg("move"), py::arg("power"), py::arg("message") = py::none(), py::arg("copy") = false)
      .def(
          "observations", [](PyVectorEnv& self, bool copy) { return observations(self, copy); },
          py::arg("copy") = false)
      .def(
          "positions",
          [](PyVectorEnv& self, bool copy) {
            const VectorEnv& env = *self.env;
            const sim::Model& md = env.model();
            const py::ssize_t E = env.num_envs();
            py::dict d;
            d["uavs"] = view_of(env.state().uav_xyz.data(), {E, md.num_uavs, 3}, self.owner, copy);
            d["targets"] = view_of(env.state().target_xyz.data(), {E, md.num_targets, 3}, self.owner, copy);
            d["covered"] = view_of(reinterpret_cast<const bool*>(env.state().covered.data()), {E, md.num_targets},
                                   self.owner, copy);
            py::list bs;
            for (const auto& b : md.config.base_stations) bs.append(py::make_tuple(b.x_m, b.y_m, b.z_m));
            d["base_stations"] = bs;
            return d;
          },
          py::arg("copy") = true)
      .def_property_readonly("num_envs", [](const PyVectorEnv& s) { return s.env->num_envs(); })
      .def_property_readonly("num_threads", [](const PyVectorEnv& s) { return s.env->num_threads(); })
      .def_property_readonly("seed", [](const PyVectorEnv& s) { return s.env->seed(); })
      .def_property_readonly("num_uavs", [](const PyVectorEnv& s) { return s.env->model().num_uavs; })
      .def_property_readonly("num_targets", [](const PyVectorEnv& s) { return s.env->model().num_targets; })
      .def_property_readonly("num_base_stations", [](const PyVectorEnv& s) { return s.env->model().num_bs; })
      .def_property_readonly("obs_size", [](const PyVectorEnv& s) { return s.env->model().obs_size; })
      .def_property_readonly("num_message_slots", [](const PyVectorEnv& s) { return s.env->model().num_message_slots; })
      .def_property_readonly("message_size", [](const PyVectorEnv& s) { return s.env->model().message_size; })
      .def_property_readonly("adapted_size", [](const PyVectorEnv& s) { return s.env->model().adapted_size; })
      .def_property_readonly("num_powers", [](const PyVectorEnv& s) { return s.env->model().num_powers; })
      .def_property_readonly("max_steps", [](const PyVectorEnv& s) { return s.env->model().config.episode.max_steps; })
      .def_property_readonly("discount", [](const PyVectorEnv& s) { return s.env->model().config.reward.discount; })
      .def_property_readonly("area_m",
                             [](const PyVectorEnv& s) {
                               const auto& a = s.env->model().config.area;
                               return py::make_tuple(a.width_m, a.height_m);
                             })
      .def_property_readonly("episodes",
                             [](const PyVectorEnv& s) {
                               const auto& e = s.env->episodes();
                               return py::array_t<int64_t>(static_cast<py::ssize_t>(e.size()), e.data());
                             })
      .def_property_readonly("config_origin", [](const PyVectorEnv& s) { return s.origin; })
      .def_property_readonly("config_document",
                             [](const PyVectorEnv& s) { return s.env->model().config.source.dump(); });
}

// Binds ScriptedSwarm and EpisodeRecorder.
void bind_controllers(py::module_& m) {
  py::class_<ScriptedSwarm>(m, "ScriptedSwarm", "A scripted baseline for every UAV of a VectorEnv")
      .def(py::init([](const std::string& name, const PyVectorEnv& env) {
             return std::make_unique<ScriptedSwarm>(name, env.env->model(), env.env->num_envs());
           }),
           py::arg("name"), py::arg("env"))
      .def(
          "act",
          [](ScriptedSwarm& self, py::handle obs, const PyVectorEnv& penv) {
            const VectorEnv& env = *penv.env;
            const sim::Model& md = env.model();
            const py::ssize_t E = env.num_envs(), M = md.num_uavs;
            auto o = checked_array<float>(obs, "obs", {E, M, md.obs_size}, "f");
            py::array_t<int32_t> move({E, M}), power({E, M});
            self.act(o.data(), env.episodes().data(), env.seed(), move.mutable_data(), power.mutable_data());
            return py::make_tuple(move, power);
          },
          py::arg("obs"), py::arg("env"))
      .def("forget", &ScriptedSwarm::forget)
      .def_property_readonly("name", &ScriptedSwarm::name);
  py::class_<EpisodeRecorder>(m, "EpisodeRecorder", "The episode statistics of isac eval from a VectorEnv's steps")
      .def(py::init<int, double>(), py::arg("episodes"), py::arg("discount"))
      .def(
          "record", [](EpisodeRecorder& self, const PyVectorEnv& env) { self.record(*env.env); }, py::arg("env"))
      .def_property_readonly("complete", &EpisodeRecorder::complete)
      .def("summary", &EpisodeRecorder::summary, py::arg("policy"));
}

}  // namespace

}  // namespace isac::python

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  using namespace isac;
  m.doc() = "isac_twin._core: the world model, the scripted baselines and the episode statistics (no Torch)";
  py::register_exception<sim::ConfigError>(m, "ConfigError", PyExc_ValueError);
  python::bind_vector_env(m);
  python::bind_controllers(m);
  m.def("scripted_policy_names", &scripted::scripted_policy_names);
  m.def("episode_world_seed", &sim::episode_world_seed, py::arg("seed"), py::arg("episode"));
  m.def("agent_seed", &sim::agent_seed, py::arg("seed"), py::arg("episode"), py::arg("uav"));
  m.def("default_config_path", &cli::default_config_path);
  m.attr("kNumMoves") = sim::kNumMoves;
  m.attr("kHoverMove") = sim::kHoverMove;
  m.attr("kSilentPower") = sim::kSilentPower;
}
