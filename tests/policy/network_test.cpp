// The Torch-level pieces: the fused LSTM and the Eigen linear against plain LibTorch
// autograd, step() against sequence() and against step_raw(), shapes, and the checkpoint file.
#include "agents/policy/network.hpp"

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "agents/policy/checkpoint.hpp"
#include "agents/policy/kernels.hpp"
#include "agents/policy/policy.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::policy {
namespace {

// The LSTM recurrence with plain LibTorch ops (autograd reference).
torch::Tensor reference_lstm(const torch::Tensor& x_proj, const torch::Tensor& w_hh) {
  const int64_t b = x_proj.size(1), s = w_hh.size(1);
  torch::Tensor h = torch::zeros({b, s}), c = torch::zeros({b, s});
  std::vector<torch::Tensor> hs;
  for (const auto& x : x_proj.unbind(0)) {
    const auto g = (x + torch::matmul(h, w_hh.t())).chunk(4, 1);
    c = torch::sigmoid(g[1]) * c + torch::sigmoid(g[0]) * torch::tanh(g[2]);
    h = torch::sigmoid(g[3]) * torch::tanh(c);
    hs.push_back(h);
  }
  return torch::stack(hs);
}

TEST(LstmSequence, MatchesLibTorchValuesAndGradients) {
  torch::manual_seed(3);
  const torch::Tensor x0 = torch::randn({7, 3, 16}), w0 = 0.5 * torch::randn({16, 4}), up = torch::randn({7, 3, 4});
  const torch::Tensor x1 = x0.clone().requires_grad_(), w1 = w0.clone().requires_grad_();
  const torch::Tensor x2 = x0.clone().requires_grad_(), w2 = w0.clone().requires_grad_();
  const torch::Tensor h1 = lstm_sequence(x1, w1), h2 = reference_lstm(x2, w2);
  EXPECT_TRUE(torch::allclose(h1, h2, 1e-5, 1e-5));
  (h1 * up).sum().backward();
  (h2 * up).sum().backward();
  EXPECT_TRUE(torch::allclose(x1.grad(), x2.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(w1.grad(), w2.grad(), 1e-4, 1e-5));
}

TEST(FastLinear, MatchesLibTorchValuesAndGradients) {
  torch::manual_seed(4);
  const torch::Tensor x0 = torch::randn({2, 5, 7}), w0 = torch::randn({3, 7}), b0 = torch::randn({3});
  auto x1 = x0.clone().requires_grad_(), w1 = w0.clone().requires_grad_(), b1 = b0.clone().requires_grad_();
  auto x2 = x0.clone().requires_grad_(), w2 = w0.clone().requires_grad_(), b2 = b0.clone().requires_grad_();
  const torch::Tensor y1 = fast_linear(x1, w1, b1), y2 = torch::nn::functional::linear(x2, w2, b2);
  ASSERT_EQ(y1.sizes(), y2.sizes());
  EXPECT_TRUE(torch::allclose(y1, y2, 1e-5, 1e-5));
  y1.pow(2).sum().backward();
  y2.pow(2).sum().backward();
  EXPECT_TRUE(torch::allclose(x1.grad(), x2.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(w1.grad(), w2.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(b1.grad(), b2.grad(), 1e-4, 1e-5));
}

PolicyConfig paper_policy() { return parse_policy_config(sim::parse_config(testing::paper_document())); }

TEST(Network, ShapesOfStepAndSequence) {
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 1);
  const int64_t rows = 10, slots = 4, t_len = 3;
  LstmStates st = net->zero_states(rows, slots);
  torch::NoGradGuard no_grad;
  const NetOutput a = net->step(torch::randn({rows, c.obs_size}),
                                torch::randn({rows, slots, sim::adapted_size_of(c.message_size)}), st);
  EXPECT_EQ(a.logits.sizes(), (std::vector<int64_t>{rows, 8 + c.num_powers + 1}));
  EXPECT_EQ(a.message.sizes(), (std::vector<int64_t>{rows, c.message_size}));
  EXPECT_EQ(st.msg_h.sizes(), (std::vector<int64_t>{rows * slots, c.message_size}));
  const NetOutput b = net->sequence(torch::randn({t_len, rows, c.obs_size}),
                                    torch::randn({t_len, rows, slots, sim::adapted_size_of(c.message_size)}));
  EXPECT_EQ(b.logits.sizes(), (std::vector<int64_t>{t_len * rows, 8 + c.num_powers + 1}));
}

TEST(Network, SequenceRecomputesTheSteps) {
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 2);
  const int64_t rows = 6, slots = 4, t_len = 5;
  const torch::Tensor obs = torch::randn({t_len, rows, c.obs_size});
  const torch::Tensor adapted = torch::randn({t_len, rows, slots, sim::adapted_size_of(c.message_size)});
  const NetOutput seq = net->sequence(obs, adapted);
  torch::InferenceMode guard;
  LstmStates st = net->zero_states(rows, slots);
  for (int64_t t = 0; t < t_len; ++t) {
    const NetOutput one = net->step(obs[t], adapted[t], st);
    EXPECT_TRUE(torch::allclose(one.logits, seq.logits.narrow(0, t * rows, rows).detach(), 1e-5, 1e-5)) << t;
    EXPECT_TRUE(torch::allclose(one.message, seq.message.narrow(0, t * rows, rows).detach(), 1e-5, 1e-5)) << t;
  }
}

TEST(Network, RawStepEqualsTheTorchStep) {
  // step_raw (what the actors run) against step (Torch operators), over several steps so the
  // in-place state update is checked too; one row (an agent process) and many, with and
  // without message slots.
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 3);
  torch::InferenceMode guard;
  for (const int rows : {1, 7}) {
    for (const int slots : {4, 0}) {
      LstmStates st = net->zero_states(rows, slots), raw = net->zero_states(rows, slots);
      std::vector<float> scratch, logits(static_cast<size_t>(rows) * (8 + c.num_powers + 1)),
          message(static_cast<size_t>(rows) * c.message_size);
      for (int t = 0; t < 4; ++t) {
        const torch::Tensor obs = torch::randn({rows, c.input_size()});
        const torch::Tensor adapted = torch::randn({rows, slots, sim::adapted_size_of(c.message_size)});
        const NetOutput ref = net->step(obs, adapted, st);
        net->step_raw(obs.data_ptr<float>(), adapted.data_ptr<float>(), rows, slots, raw.obs_h.data_ptr<float>(),
                      raw.obs_c.data_ptr<float>(), slots > 0 ? raw.msg_h.data_ptr<float>() : nullptr,
                      slots > 0 ? raw.msg_c.data_ptr<float>() : nullptr, logits.data(), message.data(), scratch);
        const std::string where =
            "rows " + std::to_string(rows) + " slots " + std::to_string(slots) + " t " + std::to_string(t);
        EXPECT_TRUE(torch::allclose(torch::from_blob(logits.data(), ref.logits.sizes()), ref.logits, 1e-5, 1e-5))
            << where;
        EXPECT_TRUE(torch::allclose(torch::from_blob(message.data(), ref.message.sizes()), ref.message, 1e-5, 1e-5))
            << where;
        EXPECT_TRUE(torch::allclose(raw.obs_h, st.obs_h, 1e-5, 1e-5)) << where;
        EXPECT_TRUE(torch::allclose(raw.obs_c, st.obs_c, 1e-5, 1e-5)) << where;
        if (slots > 0) {
          EXPECT_TRUE(torch::allclose(raw.msg_c, st.msg_c, 1e-5, 1e-5)) << where;
        }
      }
      // Not trivially equal: the outputs moved away from the zero-state ones.
      EXPECT_GT(st.obs_c.abs().sum().item<float>(), 0.0f);
    }
  }
}

TEST(Network, SameSeedSameWeights) {
  const PolicyConfig c = paper_policy();
  Network a = make_network(c, 7), b = make_network(c, 7), d = make_network(c, 8);
  const auto pa = a->parameters(), pb = b->parameters(), pd = d->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  bool differs = false;
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_TRUE(torch::equal(pa[i], pb[i]));
    differs = differs || !torch::equal(pa[i], pd[i]);
  }
  EXPECT_TRUE(differs);
}

// Every parameter's bytes, in registration order.
std::vector<float> flat_weights(const Network& net) {
  std::vector<float> out;
  for (const auto& p : net->parameters()) {
    const torch::Tensor c = p.detach().contiguous();
    out.insert(out.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  return out;
}

TEST(Network, ConcurrentConstructionGivesTheSequentialWeights) {
  // Networks built while another thread builds networks too (two trainers of `isac figures`)
  // get the weights that their seeds give when built one after the other.
  PolicyConfig c = paper_policy();
  c.decoder_hidden = 1024;  // long enough draws that the constructions overlap
  constexpr int kNetworks = 100;
  std::vector<std::vector<float>> sequential(kNetworks);
  for (int i = 0; i < kNetworks; ++i) sequential[i] = flat_weights(make_network(c, 100 + i));
  // The other thread builds networks of the same seeds, from the last one down, until the
  // main thread has built all of them.
  std::atomic<bool> finished{false};
  std::atomic<int> other_built{0}, other_differing{0};
  std::thread other([&] {
    for (int i = kNetworks - 1; !finished.load(); i = i > 0 ? i - 1 : kNetworks - 1) {
      other_differing += flat_weights(make_network(c, 100 + i)) != sequential[i];
      ++other_built;
    }
  });
  int differing = 0;
  for (int i = 0; i < kNetworks; ++i) differing += flat_weights(make_network(c, 100 + i)) != sequential[i];
  finished = true;
  other.join();
  EXPECT_EQ(differing, 0) << "of " << kNetworks << " networks built while the other thread built "
                          << other_built.load();
  EXPECT_EQ(other_differing.load(), 0) << "of " << other_built.load() << " built by the other thread";
}

TEST(Checkpoint, RoundTripsNetworkOptimizerAndMeta) {
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 5);
  torch::optim::RMSprop opt(net->parameters(), torch::optim::RMSpropOptions(1e-3));
  // One step so that the optimiser has state.
  const NetOutput out =
      net->sequence(torch::randn({2, 5, c.obs_size}), torch::randn({2, 5, 4, sim::adapted_size_of(c.message_size)}));
  out.logits.pow(2).sum().backward();
  opt.step();
  const std::string dir = ::testing::TempDir() + "/isac_ckpt_roundtrip";
  std::filesystem::remove_all(dir);
  const std::string path = dir + "/checkpoint.pt";
  save_checkpoint(path, {{"config", testing::paper_document()}, {"epoch", 3}}, net, &opt);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const CheckpointReader reader(path);
  EXPECT_EQ(reader.meta().at("epoch").get<int>(), 3);
  EXPECT_EQ(reader.meta().at("config"), testing::paper_document());
  EXPECT_EQ(reader.policy_config().num_heads, c.num_heads);
  Network loaded = reader.load_network();
  const auto pa = net->parameters(), pb = loaded->parameters();
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i]));
  Network other = make_network(c, 6);
  torch::optim::RMSprop opt2(other->parameters(), torch::optim::RMSpropOptions(1e-3));
  EXPECT_TRUE(reader.load_optimizer(opt2));
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, KeepsTheInitialWeightGeneratorState) {
  const PolicyConfig c = paper_policy();
  at::Generator generator = make_init_generator(3);
  Network net = make_network(c, generator);
  const std::string path = ::testing::TempDir() + "/isac_ckpt_generator.pt";
  save_checkpoint(path, {{"config", testing::paper_document()}}, net, nullptr, &generator);
  const torch::Tensor next = torch::empty({16}).uniform_(0, 1, generator);
  at::Generator restored = make_init_generator(99);
  ASSERT_TRUE(CheckpointReader(path).load_init_generator(restored));
  EXPECT_TRUE(torch::equal(torch::empty({16}).uniform_(0, 1, restored), next));
  save_checkpoint(path, {{"config", testing::paper_document()}}, net, nullptr);
  EXPECT_FALSE(CheckpointReader(path).load_init_generator(restored));
  std::filesystem::remove(path);
}

TEST(Checkpoint, RejectsMissingAndForeignFiles) {
  EXPECT_THROW(CheckpointReader("/nonexistent/checkpoint.pt"), std::runtime_error);
  const std::string path = ::testing::TempDir() + "/isac_not_a_checkpoint.pt";
  { std::ofstream(path) << "hello"; }
  EXPECT_THROW(CheckpointReader{path}, std::runtime_error);
  std::filesystem::remove(path);
}

TEST(Network, InitialWeightsAreThoseTheSeedGaveTorchsGlobalGenerator) {
  // The weights a seed draws from its own generator are the ones the same seed gave before
  // the generator was the caller's (torch::manual_seed, default-initialised layers, then the
  // LSTM and head overrides): models/paper.pt stays what `isac train` reproduces.
  for (const bool previous_move : {false, true}) {
    PolicyConfig c = paper_policy();
    c.previous_move = previous_move;
    for (const uint64_t seed : {0ull, 7ull, 0x9e3779b97f4a7c15ull}) {
      torch::manual_seed(seed);
      Network reference(c);
      {
        torch::NoGradGuard no_grad;
        auto p = reference->named_parameters();
        const double k = 1.0 / std::sqrt(static_cast<double>(c.message_size));
        for (const char* name : {"obs_lstm_ih.weight", "obs_lstm_ih.bias", "msg_lstm_ih.weight", "msg_lstm_ih.bias",
                                 "obs_lstm_hh", "msg_lstm_hh"}) {
          p[name].uniform_(-k, k);
        }
        p["heads.weight"].mul_(0.01);
        p["heads.bias"].zero_();
      }
      EXPECT_EQ(flat_weights(make_network(c, seed)), flat_weights(reference))
          << "seed " << seed << ", previous_move " << previous_move;
    }
  }
}

// The message of what `f` throws (empty when it throws nothing).
template <typename F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Writes a checkpoint file whose meta object is `meta` and whose network is `net`'s.
void write_raw_checkpoint(const std::string& path, const nlohmann::json& meta, Network& net) {
  torch::serialize::OutputArchive archive, net_archive;
  archive.write("meta", c10::IValue(meta.dump()));
  net->save(net_archive);
  archive.write("network", net_archive);
  archive.save_to(path);
}

TEST(Checkpoint, MissingOrBadPolicyFieldNamesFileAndField) {
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 5);
  const std::string path = ::testing::TempDir() + "/isac_ckpt_missing_key.pt";
  nlohmann::json meta = {
      {"format", "isac-policy-checkpoint/1"}, {"config", testing::paper_document()}, {"policy", policy_config_json(c)}};
  meta["policy"].erase("obs_size");
  write_raw_checkpoint(path, meta, net);
  EXPECT_EQ(thrown_message([&] { Policy::load(path); }), path + ": policy.obs_size missing");
  meta["policy"]["obs_size"] = "62";
  write_raw_checkpoint(path, meta, net);
  EXPECT_EQ(thrown_message([&] { CheckpointReader(path).policy_config(); }),
            path + ": policy.obs_size = \"62\": expected an integer from 2 to 1000000");
  meta.erase("format");
  write_raw_checkpoint(path, meta, net);
  EXPECT_EQ(thrown_message([&] { CheckpointReader{path}; }),
            path + ": format = null: expected \"isac-policy-checkpoint/1\"");
  std::filesystem::remove(path);
}

TEST(Checkpoint, SizeMismatchNamesFileAndEachDifferingSize) {
  const PolicyConfig c = paper_policy();
  Network net = make_network(c, 5);
  const std::string path = ::testing::TempDir() + "/isac_ckpt_sizes.pt";
  save_checkpoint(path, {{"config", testing::paper_document()}}, net, nullptr);
  const Policy policy = Policy::load(path);
  nlohmann::json other = testing::paper_document();
  other["comm"]["message_size"] = 12;
  other["uav"]["q_max"] = 4;
  const sim::Model model = sim::make_model(sim::parse_config(other));
  EXPECT_EQ(thrown_message([&] { policy.check_compatible(model); }),
            path + ": policy.obs_size = " + std::to_string(c.obs_size) + ": the scenario has " +
                std::to_string(model.obs_size) + "; policy.message_size = 24: the scenario has 12");
  EXPECT_EQ(
      thrown_message([&] { policy.check_compatible(sim::make_model(sim::parse_config(testing::paper_document()))); }),
      "");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace isac::policy
