// Bands over runs, their CSV, the gnuplot script and the figure's summary entry.
#include "services/report/figure.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace isac::report {

Band band_of(const std::vector<std::vector<double>>& curves) {
  Band b;
  if (curves.empty()) return b;
  size_t epochs = curves.front().size();
  for (const auto& c : curves) epochs = std::min(epochs, c.size());
  for (size_t e = 0; e < epochs; ++e) {
    double sum = 0, lo = 1e300, hi = -1e300;
    for (const auto& c : curves) {
      sum += c[e];
      lo = std::min(lo, c[e]);
      hi = std::max(hi, c[e]);
    }
    b.mean.push_back(sum / curves.size());
    b.min.push_back(lo);
    b.max.push_back(hi);
  }
  return b;
}

std::string figure_csv(const Figure& f) {
  std::ostringstream out;
  out << "epoch";
  for (const auto& l : f.labels) out << "," << l << "_mean," << l << "_min," << l << "_max";
  for (const auto& r : f.references) out << "," << r.label;
  out << "\n";
  size_t epochs = 0;
  for (const auto& b : f.bands) epochs = std::max(epochs, b.mean.size());
  for (size_t e = 0; e < epochs; ++e) {
    out << e + 1;
    for (const auto& b : f.bands) {
      if (e < b.mean.size()) {
        out << "," << b.mean[e] << "," << b.min[e] << "," << b.max[e];
      } else {
        out << ",,,";
      }
    }
    for (const auto& r : f.references) out << "," << r.value;
    out << "\n";
  }
  return out.str();
}

std::string figure_gnuplot_script(const Figure& f) {
  std::ostringstream g;
  g << "set terminal pngcairo size 900,600 font 'Sans,11'\n"
    << "set output '" << f.stem << ".png'\n"
    << "set datafile separator ','\n"
    << "set title '" << f.title << "'\nset xlabel 'epoch'\nset ylabel '" << f.ylabel << "'\n"
    << "set key outside right\nset grid\nset style fill transparent solid 0.18 noborder\n"
    << "plot ";
  for (size_t i = 0; i < f.labels.size(); ++i) {
    // Columns of curve i: mean, min, max after the epoch column.
    const size_t mean_column = 2 + 3 * i;
    g << (i ? ", " : "") << "'" << f.stem << ".csv' every ::1 using 1:" << mean_column + 1 << ":" << mean_column + 2
      << " with filledcurves lc " << i + 1 << " notitle, '" << f.stem << ".csv' every ::1 using 1:" << mean_column
      << " with lines lw 2 lc " << i + 1 << " title '" << f.labels[i] << "'";
  }
  for (size_t j = 0; j < f.references.size(); ++j) {
    const Reference& r = f.references[j];
    // Reference columns follow the three columns of every curve.
    const size_t column = 2 + 3 * f.labels.size() + j;
    std::string title = r.label;
    std::replace(title.begin(), title.end(), '_', ' ');
    g << (f.labels.empty() && j == 0 ? "" : ", ") << "'" << f.stem << ".csv' every ::1 using 1:" << column
      << " with lines lw 1.5 dt " << r.dash_type << " lc " << r.curve + 1 << " title '" << title << "'";
  }
  g << "\n";
  return g.str();
}

bool gnuplot_available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

nlohmann::json write_figure(const std::string& dir, const Figure& f, bool plot) {
  std::ofstream(dir + "/" + f.stem + ".csv") << figure_csv(f);
  bool png = false;
  if (plot) {
    std::ofstream(dir + "/" + f.stem + ".gp") << figure_gnuplot_script(f);
    const std::string cmd = "cd '" + dir + "' && gnuplot '" + f.stem + ".gp' 2>/dev/null";
    png = std::system(cmd.c_str()) == 0;
  }
  nlohmann::json finals = nlohmann::json::object();
  for (size_t i = 0; i < f.labels.size(); ++i) {
    const Band& b = f.bands[i];
    if (b.mean.empty()) continue;
    finals[f.labels[i]] = {{"final_mean", b.mean.back()},
                           {"final_min", b.min.back()},
                           {"final_max", b.max.back()},
                           {"best_mean", *std::max_element(b.mean.begin(), b.mean.end())}};
  }
  nlohmann::json references = nlohmann::json::object();
  for (const auto& r : f.references) references[r.label] = r.value;
  nlohmann::json entry = {
      {"csv", f.stem + ".csv"}, {"png", png ? f.stem + ".png" : ""}, {"curves", finals}, {"references", references}};
  if (!f.measure.empty()) entry["measure"] = f.measure;
  return entry;
}

}  // namespace isac::report
