// The anchor figures of ../shared/cases/README.md: its table of Blender's Data Transfer results,
// one row per case ("| jeep_dec35 | 2030 | 710 | ... | 4.29 / 279.7 | 73.4% | 37.4% |").
// Read by the quality test (tests/test_quality_cases.cpp) and the quality table
// (bench/quality_table.cpp), which both compare against it. Header-only.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace uvp_support {

struct BlenderFigures {
  std::string over1;  // share of samples over 1 texel, as printed ("73.4%")
  std::string p99;    // p99 texel error, as printed ("279.7")
  double over1Share() const { return std::atof(over1.c_str()) / 100.0; }  // 0..1
};

// case name -> its row; rows whose median / p99 or share cells do not parse are skipped.
inline std::map<std::string, BlenderFigures> readBlenderFigures(const std::filesystem::path& readme) {
  std::map<std::string, BlenderFigures> out;
  std::ifstream in(readme);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 2 || line[0] != '|') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|')) {
      const size_t a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
      cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
    }
    const size_t slash = cells.size() >= 8 ? cells[5].find('/') : std::string::npos;
    if (slash == std::string::npos || cells[6].find('%') == std::string::npos) continue;
    const size_t p99 = cells[5].find_first_not_of(' ', slash + 1);
    out[cells[0]] = {cells[6], p99 == std::string::npos ? "" : cells[5].substr(p99)};
  }
  return out;
}

}  // namespace uvp_support
