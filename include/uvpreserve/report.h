// report.h -- the conversion report (convert.h) as JSON, the CLI's --report. Schema
// "gltf-uvpreserve-report/1", described in README.md, "Report".
#pragma once
#include <string>

#include "uvpreserve/convert.h"

namespace uvp {

struct ReportFiles {
  std::string scene, remesh, output;  // paths as given
  // The output's size in bytes when it is known but not on disk yet (a report written together
  // with the output, convert.h's SideFiles); -1: read from disk like the inputs'.
  long long outputBytes = -1;
};

// reportToJson: the report as pretty-printed JSON, keys in a fixed order, infinite values as
// null; `files` gives the three paths as the user named them (their sizes are read from disk,
// unless files.outputBytes gives the output's).
// Never fails; returns the text.
std::string reportToJson(const ConvertReport& report, const ReportFiles& files);

}  // namespace uvp
