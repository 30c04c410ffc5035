// The conversion report as JSON (the CLI's --report). Schema: README.md, "Report".
#pragma once
#include <string>

#include "uvpreserve/convert.h"

namespace uvp {

struct ReportFiles {
  std::string scene, remesh, output;  // paths as given
};

// Pretty-printed JSON, keys in a fixed order.
std::string reportToJson(const ConvertReport& report, const ReportFiles& files);

}  // namespace uvp
