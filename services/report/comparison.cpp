// Evaluation rows, the scripted baselines and the comparison table's formats.
#include "services/report/comparison.hpp"

#include <cstdio>
#include <sstream>

#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"

namespace isac::report {

const std::vector<ComparisonMetric>& comparison_metrics() {
  using R = ComparisonRow;
  using E = sim::EpisodeResult;
  static const std::vector<ComparisonMetric> metrics{
      {"coverage", "coverage %", &R::coverage, &E::coverage, true},
      {"instant_coverage", "instant coverage %", &R::instant_coverage, &E::instant_coverage_mean, true},
      {"efficiency", "efficiency %", &R::efficiency, &E::efficiency, true},
      {"discounted_reward", "discounted reward", &R::discounted_reward, &E::discounted_reward, false},
  };
  return metrics;
}

ComparisonRow evaluate_row(const std::string& policy, uint64_t first_seed, int eval_seeds, const PlayEpisodes& play) {
  const auto& metrics = comparison_metrics();
  // Per metric, the mean of each seed's episodes.
  std::vector<std::vector<double>> seed_means(metrics.size());
  for (int s = 0; s < eval_seeds; ++s) {
    const std::vector<sim::EpisodeResult> results = play(first_seed + static_cast<uint64_t>(s));
    for (size_t k = 0; k < metrics.size(); ++k) {
      std::vector<double> values;
      for (const auto& e : results) values.push_back(e.*metrics[k].result);
      seed_means[k].push_back(sim::mean_std(values).mean);
    }
  }
  ComparisonRow row;
  row.policy = policy;
  for (size_t k = 0; k < metrics.size(); ++k) row.*metrics[k].member = sim::mean_std(seed_means[k]);
  return row;
}

std::vector<ComparisonRow> scripted_rows(const sim::Model& model, uint64_t first_seed, int eval_seeds,
                                         int eval_episodes) {
  std::vector<ComparisonRow> rows;
  for (const std::string& name : scripted::scripted_baseline_names()) {
    rows.push_back(evaluate_row(name, first_seed, eval_seeds, [&](uint64_t seed) {
      return scripted::run_scripted_episodes(model, name, eval_episodes, seed);
    }));
  }
  return rows;
}

std::vector<ScriptedLevel> scripted_levels(const sim::Model& model, uint64_t first_seed, int eval_seeds,
                                           int eval_episodes) {
  std::vector<ScriptedLevel> levels;
  for (const std::string& name : scripted::scripted_baseline_names()) {
    std::vector<double> coverage, instant;
    for (int s = 0; s < eval_seeds; ++s) {
      const auto results =
          scripted::run_scripted_episodes(model, name, eval_episodes, first_seed + static_cast<uint64_t>(s));
      std::vector<double> seed_coverage, seed_instant;
      for (const auto& e : results) {
        seed_coverage.push_back(e.coverage);
        seed_instant.push_back(e.instant_coverage_mean);
      }
      coverage.push_back(sim::mean_std(seed_coverage).mean);
      instant.push_back(sim::mean_std(seed_instant).mean);
    }
    levels.push_back({name, sim::mean_std(coverage).mean, sim::mean_std(instant).mean});
  }
  return levels;
}

std::string comparison_csv(const std::vector<ComparisonRow>& rows) {
  std::ostringstream csv;
  csv << "policy";
  for (const auto& m : comparison_metrics()) csv << "," << m.name << "_mean," << m.name << "_std";
  csv << "\n";
  for (const auto& r : rows) {
    csv << '"' << r.policy << '"';
    for (const auto& m : comparison_metrics()) csv << "," << (r.*m.member).mean << "," << (r.*m.member).std;
    csv << "\n";
  }
  return csv.str();
}

std::string comparison_markdown(const std::vector<ComparisonRow>& rows, const std::string& scenario) {
  std::string md = "| policy (" + scenario + ")";
  std::string rule = "|---";
  for (const auto& m : comparison_metrics()) {
    md += std::string(" | ") + m.markdown_header;
    rule += "|---";
  }
  md += " |\n" + rule + "|\n";
  for (const auto& r : rows) {
    md += "| " + r.policy;
    for (const auto& m : comparison_metrics()) {
      const double scale = m.percent ? 100 : 1;
      char cell[96];
      std::snprintf(cell, sizeof cell, " | %.1f ± %.1f", scale * (r.*m.member).mean, scale * (r.*m.member).std);
      md += cell;
    }
    md += " |\n";
  }
  return md;
}

nlohmann::json comparison_json(const std::vector<ComparisonRow>& rows) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : rows) {
    nlohmann::json row = {{"policy", r.policy}};
    for (const auto& m : comparison_metrics()) {
      row[std::string(m.name) + "_mean"] = (r.*m.member).mean;
      row[std::string(m.name) + "_std"] = (r.*m.member).std;
    }
    out.push_back(row);
  }
  return out;
}

}  // namespace isac::report
