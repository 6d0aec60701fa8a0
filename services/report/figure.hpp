// Figures of training curves (no Torch): per epoch the mean and the min-max band over several
// runs of a statistic, written as a CSV (epoch, <label>_mean, <label>_min, <label>_max, ...)
// and, when gnuplot is installed, drawn to a PNG by a generated gnuplot script.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::report {

// One curve: per epoch, the mean, min and max over runs.
struct Band {
  std::vector<double> mean, min, max;
};

// The band of curves[run][epoch] over runs, as long as the shortest run.
Band band_of(const std::vector<std::vector<double>>& curves);

// A figure: one band per label.
struct Figure {
  // File stem in the output folder ("fig1_coverage") and the plot's texts.
  std::string stem, title, ylabel;
  // One label and one band per curve.
  std::vector<std::string> labels;
  std::vector<Band> bands;
};

// The figure's CSV text (header and one row per epoch; missing epochs of a curve left empty).
std::string figure_csv(const Figure& figure);
// The gnuplot script drawing each mean with its band from <stem>.csv into <stem>.png.
std::string figure_gnuplot_script(const Figure& figure);
// True when gnuplot can be run.
bool gnuplot_available();
// Writes <dir>/<stem>.csv and, with `plot`, <stem>.gp and <stem>.png; returns the summary
// entry {"csv", "png" ("" when not drawn), "curves": {label: final_mean, final_min, final_max,
// best_mean}}.
nlohmann::json write_figure(const std::string& dir, const Figure& figure, bool plot);

}  // namespace isac::report
