// Small helpers the test files share: a file's bytes, shell quoting for the CLI runs, a GLB
// taken apart into its JSON and BIN chunks and put together again, and the validator's verdict.
#pragma once
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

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

// GLB bytes: little-endian words, the JSON chunk and the BIN chunk.
inline uint32_t u32At(const std::vector<unsigned char>& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 | uint32_t(b[at + 3]) << 24;
}
inline void setU32(std::vector<unsigned char>& b, size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + size_t(k)] = (v >> (8 * k)) & 0xFF;
}

struct Glb {
  nlohmann::json doc;
  std::vector<unsigned char> bin;
};

inline Glb parseGlb(const std::vector<unsigned char>& bytes) {
  Glb g;
  const uint32_t jsonLength = u32At(bytes, 12);
  g.doc = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + jsonLength);
  const size_t binAt = 20 + jsonLength;
  if (binAt + 8 <= bytes.size()) {
    const uint32_t binLength = u32At(bytes, binAt);
    g.bin.assign(bytes.begin() + long(binAt + 8), bytes.begin() + long(binAt + 8 + binLength));
  }
  return g;
}

inline std::vector<unsigned char> makeGlb(const nlohmann::json& doc, const std::vector<unsigned char>& bin) {
  std::string text = doc.dump();
  while (text.size() % 4) text += ' ';
  std::vector<unsigned char> padded = bin;
  while (padded.size() % 4) padded.push_back(0);
  std::vector<unsigned char> out(12, 0);
  std::memcpy(out.data(), "glTF", 4);
  setU32(out, 4, 2);
  auto chunk = [&out](uint32_t type, const unsigned char* data, size_t n) {
    std::vector<unsigned char> header(8, 0);
    setU32(header, 0, uint32_t(n));
    setU32(header, 4, type);
    out.insert(out.end(), header.begin(), header.end());
    out.insert(out.end(), data, data + n);
  };
  chunk(0x4E4F534Au, reinterpret_cast<const unsigned char*>(text.data()), text.size());
  if (!padded.empty()) chunk(0x004E4942u, padded.data(), padded.size());
  setU32(out, 8, uint32_t(out.size()));
  return out;
}

// Runs the Khronos validator (tools/validate.js) on `outputs`, its log in dir/validator.txt:
// each file must come out with 0 errors and 0 warnings.
inline void checkOutputsValid(const std::vector<std::string>& outputs, const std::filesystem::path& dir) {
  const std::filesystem::path validator = std::filesystem::path(UVP_SOURCE_DIR) / "tools" / "validate.js";
  REQUIRE(std::filesystem::exists(validator));
  std::string cmd = "node " + shellQuote(validator.string());
  for (const std::string& o : outputs) cmd += " " + shellQuote(o);
  cmd += " > " + shellQuote((dir / "validator.txt").string()) + " 2>&1";
  CHECK(std::system(cmd.c_str()) == 0);
  std::ifstream report(dir / "validator.txt");
  size_t clean = 0;
  for (std::string line; std::getline(report, line);) {
    INFO(line);
    if (line.rfind("  ", 0) == 0) continue;  // an error message under its file
    CHECK(line.find(": 0 errors, 0 warnings") != std::string::npos);
    clean += line.find(": 0 errors, 0 warnings") != std::string::npos;
  }
  CHECK(clean == outputs.size());
}

}  // namespace uvp_test
