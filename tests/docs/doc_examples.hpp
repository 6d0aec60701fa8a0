// DocExamples: the runnable examples of a markdown page and the check of what they print.
// The convention (docs/cli.md follows it):
//   - a fenced block opened with ```console holds examples; other blocks are never run;
//   - in it, a line starting with "$ " is a command (a line ending in "\" continues on the
//     next); the lines up to the next command or the block's end are what it prints, stdout
//     and stderr together, as a terminal shows them;
//   - commands run with /bin/sh from the repository root, `isac` being the built binary;
//     input files they need live in docs/examples/;
//   - a number in the doc may be a rounding of the printed one (-7.7255 for
//     -7.725467583341967): it matches when it equals the printed number rounded to the
//     doc's decimals; every other character must be equal;
//   - a line "..." stands for any number of printed lines (for output that varies).
#pragma once

#include <string>
#include <vector>

namespace isac::doc_examples {

// One command of a page and the output the page shows for it.
struct Example {
  int line = 0;          // 1-based line of the command in the page
  std::string command;   // without "$ ", continuation lines joined
  std::string expected;  // the shown output, each line ending in '\n'
};

// The examples of the ```console blocks of `markdown` (the page's text).
std::vector<Example> parse_examples(const std::string& markdown);

// Whether `actual` (what a command printed) is what `expected` shows, by the rules above.
bool output_matches(const std::string& expected, const std::string& actual);

// Whether one shown line matches one printed line (numbers may be rounded in the shown one).
bool line_matches(const std::string& expected, const std::string& actual);

}  // namespace isac::doc_examples
