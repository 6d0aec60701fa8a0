// Figures of training curves (no Torch): per epoch the mean and the min-max band over several
// runs of a statistic, and horizontal reference levels (the scripted baselines), written as a
// CSV (epoch, <label>_mean, <label>_min, <label>_max, ..., then one column per reference
// level, the same value in every row) and, when gnuplot is installed, drawn to a PNG by a
// generated gnuplot script (bands filled, means solid, reference levels dashed).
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

// A horizontal reference line of a figure (a baseline's level).
struct Reference {
  // CSV column and plot key title ("q100_lawnmower").
  std::string label;
  // The level, in the figure's unit.
  double value = 0;
  // Index of the curve it belongs to (the line takes that curve's colour).
  int curve = 0;
  // gnuplot dash type (2, 3, ...: one per baseline).
  int dash_type = 2;
};

// A figure: one band per label, and its reference lines.
struct Figure {
  // File stem in the output folder ("fig1_coverage") and the plot's texts.
  std::string stem, title, ylabel;
  // One label and one band per curve.
  std::vector<std::string> labels;
  std::vector<Band> bands;
  // Horizontal reference lines, in CSV column order.
  std::vector<Reference> references;
  // What the curves measure, for the summary ("" when the title says it all).
  std::string measure;
};

// The figure's CSV text (header and one row per epoch; missing epochs of a curve left empty;
// each reference level repeated in every row).
std::string figure_csv(const Figure& figure);
// The gnuplot script drawing each mean with its band, and each reference level as a dashed
// line titled with its label, from <stem>.csv into <stem>.png.
std::string figure_gnuplot_script(const Figure& figure);
// True when gnuplot can be run.
bool gnuplot_available();
// Writes <dir>/<stem>.csv and, with `plot`, <stem>.gp and <stem>.png; returns the summary
// entry {"csv", "png" ("" when not drawn), "curves": {label: final_mean, final_min, final_max,
// best_mean}, "references": {label: value}, and "measure" when set}.
nlohmann::json write_figure(const std::string& dir, const Figure& figure, bool plot);

}  // namespace isac::report
