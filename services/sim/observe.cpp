#include "services/sim/observe.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "services/sim/normal_fill.hpp"
#include "services/sim/sensing.hpp"

namespace isac::sim::detail {

namespace {

size_t idx(int a, int n, int b) { return static_cast<size_t>(a) * n + b; }

// Writes one adapted message: the sender's message when decoded, else the next noise of
// `noise` (a NormalFiller); its status and sender.
template <typename Noise>
void write_adapted(const Model& model, Noise& noise, const float* messages, int env, int sender, LinkStatus st,
                   float* a) {
  const int sz = model.message_size;
  if (st == LinkStatus::kDecoded && messages != nullptr) {
    std::copy(messages + idx(env, model.num_uavs, sender) * sz, messages + idx(env, model.num_uavs, sender) * sz + sz,
              a);
  } else {
    noise.fill(a, sz);
  }
  a[adapted_status_offset(sz)] = static_cast<float>(static_cast<int>(st));
  a[adapted_sender_offset(sz)] = static_cast<float>(sender);
}

// Writes every receiver's M - 1 adapted messages, senders in order.
template <typename Noise>
void write_all_senders(const Model& model, BatchState& s, int env, const float* messages, Noise& noise) {
  const int M = model.num_uavs, as = model.adapted_size, slots = model.num_message_slots;
  const LinkStatus* status = &s.link_status[idx(env, M * M, 0)];
  for (int j = 0; j < M; ++j) {
    int slot = 0;
    for (int m = 0; m < M; ++m) {
      if (m == j) continue;
      write_adapted(model, noise, messages, env, m, status[m * M + j],
                    &s.adapted[(idx(env, M, j) * slots + slot++) * as]);
    }
  }
}

// Writes every receiver's M - 1 adapted messages, senders in order, when the step's
// `noise_messages` noise messages (s values each) were drawn in one fill at the front of the
// environment's adapted messages: from the back, each noise message moves to its slot. The
// k-th noise message lands in a slot p >= k of s + 2 values, so it only moves forward; when slot
// p is written, the noise still to move, [0, k s) with k <= p, ends before the slot begins.
void spread_noise_from_back(const Model& model, BatchState& s, int env, const float* messages, int noise_messages) {
  const int M = model.num_uavs, as = model.adapted_size, slots = model.num_message_slots, sz = model.message_size;
  const LinkStatus* status = &s.link_status[idx(env, M * M, 0)];
  float* adapted = s.adapted.data() + idx(env, M, 0) * slots * as;
  size_t noise_end = static_cast<size_t>(noise_messages) * sz;  // the noise not yet moved: [0, noise_end)
  for (int j = M - 1; j >= 0; --j) {
    for (int m = M - 1; m >= 0; --m) {
      if (m == j) continue;
      float* a = adapted + (static_cast<size_t>(j) * slots + (m < j ? m : m - 1)) * as;
      const LinkStatus st = status[m * M + j];
      if (st == LinkStatus::kDecoded && messages != nullptr) {
        std::copy(messages + idx(env, M, m) * sz, messages + idx(env, M, m) * sz + sz, a);
      } else {
        noise_end -= sz;
        std::memmove(a, adapted + noise_end, sizeof(float) * sz);
      }
      a[adapted_status_offset(sz)] = static_cast<float>(static_cast<int>(st));
      a[adapted_sender_offset(sz)] = static_cast<float>(m);
    }
  }
}

}  // namespace

void build_observations(const Model& model, BatchState& s, int env) {
  const int M = model.num_uavs, q = model.num_targets, qm = model.q_max;
  const double inv_w = 1.0 / model.config.area.width_m, inv_h = 1.0 / model.config.area.height_m;
  const double thr = model.config.sensing.threshold_db;
  const double inv_scale = 1.0 / model.config.observation.snr_scale_db;
  const double* t = &s.target_xyz[idx(env, q, 0) * 3];
  int* scratch_targets = &s.scratch_obs_targets[idx(env, qm, 0)];
  // Whether a target has an entry already, per target: all 0 between UAVs (each clears its own).
  uint8_t* listed_targets = &s.scratch_listed_targets[idx(env, q, 0)];
  const LinkSplitter split(model.num_bs, q);
  for (int m = 0; m < M; ++m) {
    float* o = &s.obs[idx(env, M, m) * model.obs_size];
    std::fill(o, o + model.obs_size, 0.0f);
    const double* u = &s.uav_xyz[idx(env, M, m) * 3];
    o[kObsOwnX] = static_cast<float>(u[0] * inv_w);
    o[kObsOwnY] = static_cast<float>(u[1] * inv_h);
    const int* links = &s.sensed_link[idx(env, M, m) * qm];
    const double* links_db = &s.sensed_snr_db[idx(env, M, m) * qm];
    const int n = s.sensed_count[idx(env, M, m)];
    int entries = 0;
    int* targets = scratch_targets;  // the target of each link so far
    for (int r = 0; r < n; ++r) {
      const int bs = split.bs(links[r]), target = links[r] - bs * q;
      targets[r] = target;
      // One entry per target, with its best BS: that link comes first in rank order. Without a
      // branch: every link writes the next free entry, which only a new target keeps.
      const bool listed = listed_targets[target] != 0;
      listed_targets[target] = 1;
      float* entry = o + obs_entry_offset(entries);
      const Vec3& b = model.config.base_stations[bs];
      entry[kEntrySnr] = static_cast<float>((links_db[r] - thr) * inv_scale);
      entry[kEntryTargetX] = static_cast<float>(t[3 * target] * inv_w);
      entry[kEntryTargetY] = static_cast<float>(t[3 * target + 1] * inv_h);
      entry[kEntryBsX] = static_cast<float>(b.x_m * inv_w);
      entry[kEntryBsY] = static_cast<float>(b.y_m * inv_h);
      entry[kEntryValid] = 1.0f;
      entries += listed ? 0 : 1;
    }
    // A repeated target's write after the last kept entry is cleared (entries < n <= q_max then).
    if (entries < n) std::fill(o + obs_entry_offset(entries), o + obs_entry_offset(entries + 1), 0.0f);
    for (int r = 0; r < n; ++r) listed_targets[targets[r]] = 0;
  }
}

void build_adapted_messages(const Model& model, BatchState& s, int env, const float* messages) {
  const int M = model.num_uavs, as = model.adapted_size, slots = model.num_message_slots;
  const LinkStatus* status = &s.link_status[idx(env, M * M, 0)];
  const int sz = model.message_size;
  // With every sender in the slots and at most kMessageNoiseBatch noise values a step, the
  // step's noise is one fill_normal at the front of the environment's adapted messages (no
  // scratch), the same draws in the same order as message by message.
  if (message_noise_in_one_fill(model)) {
    int noise_messages = 0;
    for (int j = 0; j < M; ++j) {
      for (int m = 0; m < M; ++m) noise_messages += m != j && !(status[m * M + j] == LinkStatus::kDecoded && messages);
    }
    fill_normal(s.rng[env], s.adapted.data() + idx(env, M, 0) * slots * as, noise_messages * sz);
    spread_noise_from_back(model, s, env, messages, noise_messages);
    return;
  }
  NormalFiller noise(s.rng[env]);  // the environment's generator, in registers until finish()
  if (slots == M - 1) {
    write_all_senders(model, s, env, messages, noise);
    noise.finish();
    return;
  }
  const double* sinr = &s.sinr_db[idx(env, M * M, 0)];
  int* ranked = &s.scratch_senders[idx(env, M, 0)];
  for (int j = 0; j < M; ++j) {
    // The best `slots` senders by (SINR descending, sender ascending), kept sorted.
    int n = 0;
    for (int m = 0; m < M; ++m) {
      if (m == j) continue;
      const double v = sinr[m * M + j];
      if (n == slots && !(v > sinr[ranked[n - 1] * M + j])) continue;
      int p = n < slots ? n++ : slots - 1;
      while (p > 0 && v > sinr[ranked[p - 1] * M + j]) {
        ranked[p] = ranked[p - 1];
        --p;
      }
      ranked[p] = m;
    }
    for (int slot = 0; slot < slots; ++slot) {
      const int m = ranked[slot];
      write_adapted(model, noise, messages, env, m, status[m * M + j],
                    &s.adapted[(idx(env, M, j) * slots + slot) * as]);
    }
  }
  noise.finish();
}

}  // namespace isac::sim::detail
