// Small helpers the test files share: a file's bytes, and shell quoting for the CLI runs.
#pragma once
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace uvp_test {

// The whole file (empty when it cannot be read).
inline std::vector<unsigned char> readFileBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// `s` as one POSIX shell word: single-quoted, embedded quotes as '\''.
inline std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace uvp_test
