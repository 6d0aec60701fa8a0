#include "services/sim/radio.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/rng.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

// The paper's channel without antenna gains (P_r = P_t - PL), as the values below are worked.
CommConfig paper_comm() {
  CommConfig c = testing::paper_config().comm;
  c.antenna_gain_dbi = 0;
  return c;
}

TEST(Radio, AttenuationTableBySpectralDistance) {
  const CommConfig c = paper_comm();
  const int M = 10;
  EXPECT_EQ(attenuation_db(c, 3, 3, M), 0);
  EXPECT_EQ(attenuation_db(c, 3, 4, M), 20);
  EXPECT_EQ(attenuation_db(c, 4, 2, M), 40);
  EXPECT_EQ(attenuation_db(c, 0, 3, M), 50);
  EXPECT_EQ(attenuation_db(c, 5, 1, M), 60);
}

TEST(Radio, FivePercentRuleBeyondTheTable) {
  CommConfig c = paper_comm();
  // 60 GHz + 2.16 GHz over 6 channels: 5 channels apart is 1.8 GHz, 3 % of f_a -> 95 dB.
  EXPECT_EQ(attenuation_db(c, 0, 5, 6), 95);
  // With 20 GHz of bandwidth the same gap is 16.7 GHz, 27.8 % -> 110 dB.
  c.bandwidth_hz = 20e9;
  EXPECT_EQ(attenuation_db(c, 0, 5, 6), 110);
  // The rule is relative to the first channel's carrier: exactly 5 % is still "near".
  c.carrier_hz = 100e9;
  c.bandwidth_hz = 6e9;  // 6 channels 1 GHz apart: 5 apart is 5 GHz = 5.00 % of 100 GHz
  EXPECT_EQ(attenuation_db(c, 0, 5, 6), 95);
  EXPECT_EQ(attenuation_db(c, 5, 0, 6), 95);  // 5 GHz / 105 GHz = 4.8 %
}

TEST(Radio, ChannelCarriers) {
  const CommConfig c = paper_comm();
  EXPECT_DOUBLE_EQ(channel_carrier_hz(c, 0, 5), 60e9);
  EXPECT_DOUBLE_EQ(channel_carrier_hz(c, 2, 5), 60e9 + 2 * 2.16e9 / 5);
}

TEST(Radio, PathLoss) {
  const CommConfig c = paper_comm();
  EXPECT_NEAR(path_loss_db(c, 100, 0), 68.08 + 45.0, 1e-9);
  EXPECT_NEAR(path_loss_db(c, 1000, 2.5), 68.08 + 67.5 + 2.5, 1e-9);
}

TEST(Radio, StatusBoundaries) {
  const CommConfig c = paper_comm();
  EXPECT_EQ(link_status(c, 0.0), LinkStatus::kDecoded);
  EXPECT_EQ(link_status(c, 12.0), LinkStatus::kDecoded);
  EXPECT_EQ(link_status(c, -1e-9), LinkStatus::kDetected);
  EXPECT_EQ(link_status(c, -9.999), LinkStatus::kDetected);
  EXPECT_EQ(link_status(c, -10.0), LinkStatus::kLost);
  EXPECT_EQ(link_status(c, -30.0), LinkStatus::kLost);
}

TEST(Radio, TwoUavsNoInterference) {
  const CommConfig c = paper_comm();
  const RadioModel r = make_radio_model(c, 2, 1.0);
  const std::vector<double> xyz{0, 0, 25, 100, 0, 25}, power{20, 20}, shadow(4, 0);
  const std::vector<uint8_t> tx{1, 1};
  std::vector<double> rx(radio_scratch_doubles(2)), sinr(4);
  std::vector<LinkStatus> st(4);
  evaluate_radio(r, xyz.data(), power.data(), tx.data(), shadow.data(), rx.data(), sinr.data(), st.data());
  // 20 - (68.08 + 45) - (-99) = 5.92 dB.
  EXPECT_NEAR(sinr[0 * 2 + 1], 5.92, 1e-9);
  EXPECT_NEAR(sinr[1 * 2 + 0], 5.92, 1e-9);
  EXPECT_EQ(st[1], LinkStatus::kDecoded);
}

TEST(Radio, AntennaGainsCountAtBothEnds) {
  // 11 dBi per UAV antenna: P_r = P_t + 2 G - PL, 22 dB more than the paper's P_t - PL.
  CommConfig c = paper_comm();
  c.antenna_gain_dbi = 11;
  const RadioModel r = make_radio_model(c, 2, 1.0);
  const std::vector<double> xyz{0, 0, 25, 1000, 0, 25}, power{0, 0}, shadow(4, 0);
  const std::vector<uint8_t> tx{1, 1};
  std::vector<double> rx(radio_scratch_doubles(2)), sinr(4);
  std::vector<LinkStatus> st(4);
  evaluate_radio(r, xyz.data(), power.data(), tx.data(), shadow.data(), rx.data(), sinr.data(), st.data());
  // 0 + 22 - (68.08 + 67.5) - (-99) = -14.58 dB: lost at 1 km and 0 dBm even with the gains.
  EXPECT_NEAR(sinr[0 * 2 + 1], -14.58, 1e-9);
  EXPECT_EQ(st[1], LinkStatus::kLost);
}

TEST(Radio, InterferenceInTheLinearDomain) {
  const CommConfig c = paper_comm();
  const int M = 3;
  const RadioModel r = make_radio_model(c, M, 1.0);
  // UAV 0 sends to UAV 1 (200 m); UAV 2 (channel 2, 2 away from channel 0) sits 50 m from 1.
  const std::vector<double> xyz{0, 0, 25, 200, 0, 25, 250, 0, 25}, power{30, 10, 30};
  std::vector<double> shadow(9, 0);
  shadow[0 * 3 + 1] = 1.5;   // ordered pair 0 -> 1
  shadow[2 * 3 + 1] = -2.0;  // ordered pair 2 -> 1
  const std::vector<uint8_t> tx{1, 1, 1};
  std::vector<double> rx(radio_scratch_doubles(3)), sinr(9);
  std::vector<LinkStatus> st(9);
  evaluate_radio(r, xyz.data(), power.data(), tx.data(), shadow.data(), rx.data(), sinr.data(), st.data());
  const double pr_01 = 30 - (68.08 + 22.5 * std::log10(200.0) + 1.5);
  const double pr_21 = 30 - (68.08 + 22.5 * std::log10(50.0) - 2.0);
  const double interference_mw = std::pow(10.0, (pr_21 - 40) / 10);  // T(C_0, C_2) = 40 dB
  const double expected = pr_01 - 10 * std::log10(interference_mw + std::pow(10.0, -99.0 / 10));
  EXPECT_NEAR(sinr[0 * 3 + 1], expected, 1e-9);
  // Without the interferer the SINR rises.
  const std::vector<uint8_t> tx2{1, 1, 0};
  std::vector<double> sinr2(9);
  evaluate_radio(r, xyz.data(), power.data(), tx2.data(), shadow.data(), rx.data(), sinr2.data(), st.data());
  EXPECT_GT(sinr2[0 * 3 + 1], sinr[0 * 3 + 1]);
  EXPECT_EQ(st[2 * 3 + 0], LinkStatus::kLost);  // silent sender
  EXPECT_TRUE(std::isinf(sinr2[2 * 3 + 0]));
}

TEST(Radio, MorePowerNeverHurtsOwnLink) {
  const CommConfig c = paper_comm();
  const RadioModel r = make_radio_model(c, 4, 1.0);
  const std::vector<double> xyz{0, 0, 25, 300, 0, 25, 300, 300, 25, 0, 300, 25}, shadow(16, 0);
  const std::vector<uint8_t> tx(4, 1);
  std::vector<double> rx(radio_scratch_doubles(4)), lo(16), hi(16);
  std::vector<LinkStatus> st(16);
  std::vector<double> p_lo{0, 20, 20, 20}, p_hi{30, 20, 20, 20};
  evaluate_radio(r, xyz.data(), p_lo.data(), tx.data(), shadow.data(), rx.data(), lo.data(), st.data());
  evaluate_radio(r, xyz.data(), p_hi.data(), tx.data(), shadow.data(), rx.data(), hi.data(), st.data());
  for (int j = 1; j < 4; ++j) EXPECT_NEAR(hi[0 * 4 + j] - lo[0 * 4 + j], 30, 1e-9);
  // ...and raises the interference others see.
  EXPECT_LT(hi[1 * 4 + 2], lo[1 * 4 + 2]);
}

// SINR of m -> j summed pair by pair with attenuation_db (the O(M^3) definition).
double reference_sinr_db(const CommConfig& c, const std::vector<double>& xyz, const std::vector<double>& power_dbm,
                         const std::vector<uint8_t>& transmits, const std::vector<double>& shadow, int M, int m,
                         int j) {
  const auto rx_dbm = [&](int from, int to) {
    const double dx = xyz[3 * from] - xyz[3 * to], dy = xyz[3 * from + 1] - xyz[3 * to + 1],
                 dz = xyz[3 * from + 2] - xyz[3 * to + 2];
    const double d = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), 1.0);
    return power_dbm[from] + 2 * c.antenna_gain_dbi - path_loss_db(c, d, shadow[from * M + to]);
  };
  double interference_mw = 0;
  for (int l = 0; l < M; ++l) {
    if (l == m || l == j || !transmits[l]) continue;
    interference_mw += std::pow(10.0, (rx_dbm(l, j) - attenuation_db(c, m, l, M)) / 10);
  }
  return rx_dbm(m, j) - 10 * std::log10(interference_mw + std::pow(10.0, c.noise_dbm / 10));
}

// A swarm size with the channel's bandwidth (how far the 5 % rule's near class reaches) and
// attenuation table.
struct ChannelCase {
  int num_uavs;
  double bandwidth_hz;
  std::vector<double> table_db;
};

// The paper's channel with the case's bandwidth and table.
CommConfig case_comm(const ChannelCase& k) {
  CommConfig c = testing::paper_config().comm;
  c.bandwidth_hz = k.bandwidth_hz;
  c.attenuation_db = k.table_db;
  return c;
}

TEST(Radio, ClassSumsEqualThePairByPairSum) {
  // Swarm sizes, bandwidths (how far the 5 % rule's near class reaches) and table lengths
  // that put every class boundary inside, at and beyond the swarm.
  const std::vector<ChannelCase> cases{{7, 2.16e9, {0, 20, 40, 50, 60}},
                                       {30, 2.16e9, {0, 20, 40, 50, 60}},
                                       {200, 2.16e9, {0, 20, 40, 50, 60}},
                                       {200, 30e9, {0, 20, 40, 50, 60}},
                                       {60, 2.16e9, {0}},
                                       {40, 2.16e9, std::vector<double>(50, 30.0)},
                                       {120, 5e9, {0, 3, 7}}};
  Rng rng(11);
  double max_abs_db = 0;
  int checked = 0;
  for (const ChannelCase& k : cases) {
    const CommConfig c = case_comm(k);
    const int M = k.num_uavs;
    const RadioModel r = make_radio_model(c, M, 1.0);
    std::vector<double> xyz, power, shadow(static_cast<size_t>(M) * M);
    std::vector<uint8_t> transmits;
    for (int m = 0; m < M; ++m) {
      xyz.insert(xyz.end(), {rng.uniform(0, 1000), rng.uniform(0, 1000), 25});
      power.push_back(rng.uniform(0, 30));
      transmits.push_back(rng.uniform() < 0.8);
      if (!transmits.back()) power.back() = -std::numeric_limits<double>::infinity();
    }
    for (auto& v : shadow) v = 3.56 * rng.normal();
    std::vector<double> scratch(radio_scratch_doubles(M)), sinr(shadow.size());
    std::vector<LinkStatus> status(shadow.size());
    evaluate_radio(r, xyz.data(), power.data(), transmits.data(), shadow.data(), scratch.data(), sinr.data(),
                   status.data());
    for (int m = 0; m < M; ++m) {
      for (int j = 0; j < M; ++j) {
        if (j == m) continue;
        if (!transmits[m]) {
          EXPECT_TRUE(std::isinf(sinr[m * M + j]));
          EXPECT_EQ(status[m * M + j], LinkStatus::kLost);
          continue;
        }
        const double expected = reference_sinr_db(c, xyz, power, transmits, shadow, M, m, j);
        ASSERT_NEAR(sinr[m * M + j], expected, 1e-9 * std::max(1.0, std::abs(expected)))
            << "M = " << M << ", bandwidth " << k.bandwidth_hz << ", link " << m << " -> " << j;
        EXPECT_EQ(status[m * M + j], link_status(c, expected));
        max_abs_db = std::max(max_abs_db, std::abs(sinr[m * M + j] - expected));
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 50000);
  RecordProperty("max_abs_sinr_difference_db", std::to_string(max_abs_db));
}

// evaluate_radio as it was before the receiver blocks (cd410cb): one receiver at a time, its
// row's prefix and suffix sums, the received powers receiver-major. The blocks must give its
// bits exactly, since the episodes rest on them.
void row_by_row_radio(const RadioModel& radio, const double* uav_xyz, const double* tx_power_dbm,
                      const uint8_t* transmits, const double* shadowing_db, double* sinr_db, LinkStatus* status) {
  const int M = radio.num_uavs;
  const CommConfig& comm = radio.comm;
  constexpr double kLn10Over10 = 0.23025850929940458;
  std::vector<double> rx(static_cast<size_t>(M) * M), prefix(M + 1), suffix(M + 1), row(M);
  for (int j = 0; j < M; ++j) {
    rx[j * M + j] = 1.5;
    for (int l = j + 1; l < M; ++l) {
      const double dx = uav_xyz[3 * l] - uav_xyz[3 * j];
      const double dy = uav_xyz[3 * l + 1] - uav_xyz[3 * j + 1];
      const double dz = uav_xyz[3 * l + 2] - uav_xyz[3 * j + 2];
      const double d = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), radio.min_distance_m);
      rx[j * M + l] = d;
      rx[l * M + j] = d;
    }
  }
  for (double& v : rx) v = std::log10(v);
  for (int j = 0; j < M; ++j) {
    for (int l = 0; l < M; ++l) {
      if (l == j) {
        rx[j * M + j] = -1.0;
        continue;
      }
      const double mean_loss_db = comm.path_loss_intercept_db + comm.path_loss_slope_db * rx[j * M + l];
      const double rx_from_l_dbm =
          tx_power_dbm[l] + 2 * comm.antenna_gain_dbi - (mean_loss_db + shadowing_db[l * M + j]);
      sinr_db[l * M + j] = rx_from_l_dbm;
      rx[j * M + l] = rx_from_l_dbm * kLn10Over10;
    }
  }
  for (double& v : rx) v = std::exp(v);
  for (int j = 0; j < M; ++j) {
    for (int l = 0; l < M; ++l) rx[j * M + l] = transmits[l] && l != j ? rx[j * M + l] : 0.0;
  }
  for (int j = 0; j < M; ++j) {
    const double* rx_j = &rx[j * M];
    prefix[0] = 0;
    for (int l = 0; l < M; ++l) prefix[l + 1] = prefix[l] + rx_j[l];
    suffix[M] = 0;
    for (int l = M - 1; l >= 0; --l) suffix[l] = suffix[l + 1] + rx_j[l];
    for (int m = 0; m < M; ++m) {
      if (m == j || !transmits[m]) {
        row[m] = 1.5;
        continue;
      }
      const double* att = &radio.attenuation_gain[static_cast<size_t>(m) * M];
      const int table_begin = radio.table_begin[m], table_end = radio.table_end[m];
      const int near_begin = radio.near_begin[m], near_end = radio.near_end[m];
      double interference_mw = 0;
      for (int l = table_begin; l < m; ++l) interference_mw += rx_j[l] * att[l];
      for (int l = m + 1; l < table_end; ++l) interference_mw += rx_j[l] * att[l];
      interference_mw +=
          radio.near_gain * ((prefix[table_begin] - prefix[near_begin]) + (suffix[table_end] - suffix[near_end]));
      interference_mw += radio.far_gain * (prefix[near_begin] + suffix[near_end]);
      row[m] = interference_mw + radio.noise_mw;
    }
    std::copy(row.begin(), row.end(), &rx[j * M]);
  }
  for (double& v : rx) v = std::log10(v);
  for (int j = 0; j < M; ++j) {
    for (int m = 0; m < M; ++m) {
      if (m == j) continue;
      if (!transmits[m]) {
        sinr_db[m * M + j] = -std::numeric_limits<double>::infinity();
        status[m * M + j] = LinkStatus::kLost;
        continue;
      }
      const double sinr = sinr_db[m * M + j] - 10.0 * rx[j * M + m];
      sinr_db[m * M + j] = sinr;
      status[m * M + j] = link_status(comm, sinr);
    }
  }
}

TEST(Radio, ReceiverBlocksGiveTheRowByRowBits) {
  // Swarm sizes around the block of eight, class boundaries inside and beyond the swarm, silent
  // senders, UAVs closer than the distance floor; the portable and (where the CPU has it) the
  // AVX-512 code.
  const std::vector<ChannelCase> cases{{2, 2.16e9, {0, 20, 40, 50, 60}},
                                       {5, 2.16e9, {0, 20, 40, 50, 60}},
                                       {8, 2.16e9, {0, 20, 40, 50, 60}},
                                       {9, 2.16e9, {0, 20, 40, 50, 60}},
                                       {17, 2.16e9, {0, 20, 40, 50, 60}},
                                       {100, 2.16e9, {0, 20, 40, 50, 60}},
                                       {203, 30e9, {0, 20, 40, 50, 60}},
                                       {60, 2.16e9, {0}},
                                       {40, 2.16e9, std::vector<double>(50, 30.0)},
                                       {123, 5e9, {0, 3, 7}}};
  std::vector<bool> codes{false};
  if (radio_uses_avx512()) codes.push_back(true);
  Rng rng(29);
  int compared = 0;
  for (const ChannelCase& k : cases) {
    const CommConfig c = case_comm(k);
    const int M = k.num_uavs;
    const RadioModel r = make_radio_model(c, M, 1.0);
    for (int scene = 0; scene < 6; ++scene) {
      std::vector<double> xyz, power, shadow(static_cast<size_t>(M) * M);
      std::vector<uint8_t> transmits;
      for (int m = 0; m < M; ++m) {
        // Scene 0 packs the swarm into 2 m, below the floor for many pairs.
        const double side = scene == 0 ? 2.0 : 1000.0;
        xyz.insert(xyz.end(), {rng.uniform(0, side), rng.uniform(0, side), rng.uniform(20, 30)});
        transmits.push_back(rng.uniform() < (scene == 1 ? 1.0 : 0.7));
        power.push_back(transmits.back() ? rng.uniform(0, 30) : -std::numeric_limits<double>::infinity());
      }
      for (auto& v : shadow) v = 3.56 * rng.normal();
      std::vector<double> expected(shadow.size(), 7.0);
      std::vector<LinkStatus> expected_status(shadow.size(), LinkStatus::kDetected);
      row_by_row_radio(r, xyz.data(), power.data(), transmits.data(), shadow.data(), expected.data(),
                       expected_status.data());
      for (const bool avx512 : codes) {
        std::vector<double> scratch(radio_scratch_doubles(M), -3.0), sinr(shadow.size(), 7.0);
        std::vector<LinkStatus> status(shadow.size(), LinkStatus::kDetected);
        evaluate_radio(r, xyz.data(), power.data(), transmits.data(), shadow.data(), scratch.data(), sinr.data(),
                       status.data(), avx512);
        for (size_t i = 0; i < sinr.size(); ++i) {
          // Bit for bit, the diagonal's 7 and kDetected untouched included.
          ASSERT_EQ(std::memcmp(&sinr[i], &expected[i], sizeof(double)), 0)
              << "M = " << M << ", scene " << scene << ", avx512 " << avx512 << ", link " << i / M << " -> " << i % M
              << ": " << sinr[i] << " against " << expected[i];
          ASSERT_EQ(status[i], expected_status[i]) << "M = " << M << ", link " << i / M << " -> " << i % M;
        }
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, static_cast<int>(cases.size()) * 6 * static_cast<int>(codes.size()));
}

TEST(Radio, LinksExactlyAtTheThresholdsGetTheirStatus) {
  // Thresholds set to SINRs the scene itself gives: decoded at g2 (>=), lost at g1 (not >),
  // in both codes.
  const int M = 21;
  CommConfig c = testing::paper_config().comm;
  Rng rng(31);
  std::vector<double> xyz, power, shadow(static_cast<size_t>(M) * M);
  std::vector<uint8_t> transmits(M, 1);
  for (int m = 0; m < M; ++m) {
    xyz.insert(xyz.end(), {rng.uniform(0, 300), rng.uniform(0, 300), 25});
    power.push_back(rng.uniform(0, 30));
  }
  for (auto& v : shadow) v = 3.56 * rng.normal();
  std::vector<double> scratch(radio_scratch_doubles(M)), sinr(shadow.size());
  std::vector<LinkStatus> status(shadow.size());
  evaluate_radio(make_radio_model(c, M, 1.0), xyz.data(), power.data(), transmits.data(), shadow.data(), scratch.data(),
                 sinr.data(), status.data(), false);
  const size_t at_lost = 1 * M + 2, at_decoded = 3 * M + 4;  // links 1 -> 2 and 3 -> 4
  c.sinr_lost_db = std::min(sinr[at_lost], sinr[at_decoded]);
  c.sinr_decoded_db = std::max(sinr[at_lost], sinr[at_decoded]);
  ASSERT_LT(c.sinr_lost_db, c.sinr_decoded_db);
  const size_t lost_link = sinr[at_lost] < sinr[at_decoded] ? at_lost : at_decoded;
  const size_t decoded_link = lost_link == at_lost ? at_decoded : at_lost;
  std::vector<bool> codes{false};
  if (radio_uses_avx512()) codes.push_back(true);
  for (const bool avx512 : codes) {
    evaluate_radio(make_radio_model(c, M, 1.0), xyz.data(), power.data(), transmits.data(), shadow.data(),
                   scratch.data(), sinr.data(), status.data(), avx512);
    EXPECT_EQ(sinr[lost_link], c.sinr_lost_db);
    EXPECT_EQ(status[lost_link], LinkStatus::kLost) << "avx512 " << avx512;
    EXPECT_EQ(sinr[decoded_link], c.sinr_decoded_db);
    EXPECT_EQ(status[decoded_link], LinkStatus::kDecoded) << "avx512 " << avx512;
  }
}

TEST(Radio, ClassesMatchTheAttenuationTable) {
  CommConfig c = testing::paper_config().comm;
  for (const double bandwidth_hz : {2.16e9, 30e9, 200e9}) {
    c.bandwidth_hz = bandwidth_hz;
    const int M = 300;
    const RadioModel r = make_radio_model(c, M, 1.0);
    for (int m = 0; m < M; ++m) {
      for (int l = 0; l < M; ++l) {
        const double expected = r.attenuation_gain[m * M + l];
        double by_class = r.far_gain;
        if (l >= r.table_begin[m] && l < r.table_end[m]) {
          by_class = expected;  // weighed one by one
          EXPECT_LT(std::abs(m - l), static_cast<int>(c.attenuation_db.size()));
        } else if (l >= r.near_begin[m] && l < r.near_end[m]) {
          by_class = r.near_gain;
        }
        ASSERT_EQ(by_class, expected) << "bandwidth " << bandwidth_hz << ", channels " << m << ", " << l;
      }
    }
  }
}

}  // namespace
}  // namespace isac::sim
