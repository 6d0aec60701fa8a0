#include "tests/docs/doc_examples.hpp"

#include <cmath>
#include <cstdlib>
#include <regex>
#include <sstream>

namespace isac::doc_examples {

namespace {

// The lines of `text`, without their '\n'.
std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// A line cut into alternating text and number tokens; numbers at odd positions.
std::vector<std::string> tokens(const std::string& line) {
  static const std::regex number(R"(-?\d+(\.\d+)?([eE][-+]?\d+)?)");
  std::vector<std::string> out;
  auto begin = std::sregex_iterator(line.begin(), line.end(), number);
  size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    out.push_back(line.substr(last, it->position() - last));
    out.push_back(it->str());
    last = it->position() + it->length();
  }
  out.push_back(line.substr(last));
  return out;
}

// Digits after the decimal point of a number token without exponent; -1 with an exponent.
int decimals_of(const std::string& number) {
  if (number.find_first_of("eE") != std::string::npos) return -1;
  const auto dot = number.find('.');
  return dot == std::string::npos ? 0 : static_cast<int>(number.size() - dot - 1);
}

// Whether a shown number token is the printed one, or a rounding of it to fewer decimals.
bool number_matches(const std::string& shown, const std::string& printed) {
  if (shown == printed) return true;
  const int shown_decimals = decimals_of(shown);
  const int printed_decimals = decimals_of(printed);
  // Only a rounding to fewer decimals is allowed, never a different number or form.
  if (shown_decimals < 0 || (printed_decimals >= 0 && printed_decimals <= shown_decimals)) return false;
  const double s = std::strtod(shown.c_str(), nullptr);
  const double p = std::strtod(printed.c_str(), nullptr);
  const double half_unit = 0.5 * std::pow(10.0, -shown_decimals);
  return std::fabs(p - s) <= half_unit * (1 + 1e-9);
}

// Whether shown[i..] matches printed[j..], a "..." line standing for any number of lines.
bool lines_match(const std::vector<std::string>& shown, size_t i, const std::vector<std::string>& printed, size_t j) {
  if (i == shown.size()) return j == printed.size();
  if (shown[i] == "...") {
    for (size_t k = j; k <= printed.size(); ++k) {
      if (lines_match(shown, i + 1, printed, k)) return true;
    }
    return false;
  }
  return j < printed.size() && line_matches(shown[i], printed[j]) && lines_match(shown, i + 1, printed, j + 1);
}

}  // namespace

std::vector<Example> parse_examples(const std::string& markdown) {
  std::vector<Example> examples;
  const auto lines = split_lines(markdown);
  bool in_console = false, in_other = false;
  for (size_t n = 0; n < lines.size(); ++n) {
    const std::string& line = lines[n];
    if (line.rfind("```", 0) == 0) {
      if (in_console || in_other) {
        in_console = in_other = false;
      } else if (line == "```console") {
        in_console = true;
      } else {
        in_other = true;
      }
      continue;
    }
    if (!in_console) continue;
    if (line.rfind("$ ", 0) == 0) {
      Example e;
      e.line = static_cast<int>(n + 1);
      e.command = line.substr(2);
      while (!e.command.empty() && e.command.back() == '\\' && n + 1 < lines.size()) {
        e.command.pop_back();
        e.command += lines[++n];
      }
      examples.push_back(e);
    } else if (!examples.empty()) {
      examples.back().expected += line + "\n";
    }
  }
  return examples;
}

bool line_matches(const std::string& expected, const std::string& actual) {
  const auto shown = tokens(expected), printed = tokens(actual);
  if (shown.size() != printed.size()) return false;
  for (size_t k = 0; k < shown.size(); ++k) {
    if (k % 2 == 0 ? shown[k] != printed[k] : !number_matches(shown[k], printed[k])) return false;
  }
  return true;
}

bool output_matches(const std::string& expected, const std::string& actual) {
  return lines_match(split_lines(expected), 0, split_lines(actual), 0);
}

}  // namespace isac::doc_examples
