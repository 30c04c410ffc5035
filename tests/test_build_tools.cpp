// The CLI in build systems: --depfile, --preview, the progress bar, the man page, and the example
// Makefile (examples/assets.mk) driven by make.
#include <doctest/doctest.h>
#include <stb/stb_image.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace fs = std::filesystem;

namespace {

fs::path freshDir(const std::string& name) {
  fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs `command` in `dir` with stdout and stderr into `log`; returns the exit code.
int sh(const std::string& command, const fs::path& dir, std::string* log = nullptr) {
  const fs::path out = dir / "sh-output.txt";
  const std::string cmd = "cd " + uvp_test::shellQuote(dir.string()) + " && (" + command + ") >" + uvp_test::shellQuote(out.string()) + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (log) *log = readText(out);
  fs::remove(out);
  return (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
}

const fs::path kScene = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
const fs::path kRemesh = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";

}  // namespace

TEST_CASE("cli: --depfile names the output and every file read with spaces escaped") {
  const fs::path dir = freshDir("cli-depfile") / "with space";
  fs::create_directories(dir);
  // A .gltf original with an external .bin and image: convert the sample to .gltf first.
  std::string log;
  REQUIRE(sh(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o first.gltf -q", dir, &log) == 0);
  std::vector<std::string> written;
  for (const auto& e : fs::directory_iterator(dir)) written.push_back(e.path().filename().string());
  REQUIRE(written.size() >= 3);  // first.gltf, its .bin, its image(s)

  REQUIRE(sh(uvp_test::shellQuote(UVP_CLI) + " first.gltf " + uvp_test::shellQuote(kRemesh.string()) + " -o 'out put.glb' --depfile out.d -q", dir, &log) == 0);
  CHECK(log.empty());
  const std::string dep = readText(dir / "out.d");
  MESSAGE(dep);
  CHECK(dep.rfind("out\\ put.glb:", 0) == 0);
  for (const std::string& f : written) {
    if (f == "sh-output.txt") continue;
    CHECK_MESSAGE(dep.find(f) != std::string::npos, f);
    CHECK_MESSAGE(dep.find("\n" + f + ":\n") != std::string::npos, f);  // the empty rule per input
  }
  std::string remeshEscaped;
  for (char c : kRemesh.string()) remeshEscaped += c == ' ' ? std::string("\\ ") : std::string(1, c);
  CHECK(dep.find(remeshEscaped) != std::string::npos);
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename().string().find(".tmp") == std::string::npos);

  // make reads it: the output is up to date, and touching the external .bin makes it stale.
  std::ofstream(dir / "Makefile") << "include out.d\nout\\ put.glb:\n\t@echo rebuild\n";
  CHECK(sh("env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -q", dir) == 0);
  for (const std::string& f : written)
    if (f.size() > 4 && f.substr(f.size() - 4) == ".bin")
      fs::last_write_time(dir / f, fs::file_time_type::clock::now() + std::chrono::seconds(5));
  CHECK(sh("env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -q", dir) == 1);

  // A failed conversion writes no depfile.
  fs::remove(dir / "out.d");
  CHECK(sh(uvp_test::shellQuote(UVP_CLI) + " missing.glb " + uvp_test::shellQuote(kRemesh.string()) + " -o x.glb --depfile out.d -q", dir) == 2);
  CHECK(!fs::exists(dir / "out.d"));
  CHECK(!fs::exists(dir / "x.glb"));
}

TEST_CASE("cli: --preview writes a PNG of the texture size scaled to 1024") {
  const fs::path dir = freshDir("cli-preview");
  std::string log;
  REQUIRE(sh(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o out.glb --preview p.png", dir, &log) == 0);
  CHECK(log.find("out.glb") != std::string::npos);
  const std::string png = readText(dir / "p.png");
  int w = 0, h = 0, comp = 0;
  REQUIRE(stbi_info_from_memory(reinterpret_cast<const unsigned char*>(png.data()), int(png.size()), &w, &h, &comp));
  CHECK(w == 1024);
  CHECK(h == 1024);
  CHECK(sh(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o out2.glb --preview out2.glb", dir) == 1);
  CHECK(sh(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o out2.glb --preview", dir) == 1);
}

TEST_CASE("cli: a report, preview or depfile that cannot be written fails the run and changes no file") {
  // make trusts a target's timestamp: a fresh output beside a failed exit would be taken as built.
  const fs::path dir = freshDir("cli-side-files");
  const std::string run = uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " +
                          uvp_test::shellQuote(kRemesh.string());
  std::ofstream(dir / "out.glb") << "the previous output";
  const std::vector<std::string> failing = {"--report missing/r.json", "--preview missing/p.png", "--depfile missing/o.d",
                                            "--report r.json --preview p.png --depfile missing/o.d",
                                            "--report missing/r.json --preview p.png --depfile o.d"};
  for (const std::string& side : failing) {
    for (const std::string output : {"out.glb", "new.gltf"}) {
      CAPTURE(side);
      CAPTURE(output);
      std::string log;
      CHECK(sh(run + " -o " + output + " -q " + side, dir, &log) == 4);
      CHECK(log.find("missing/") != std::string::npos);
      CHECK(std::count(log.begin(), log.end(), '\n') == 1);
      CHECK(readText(dir / "out.glb") == "the previous output");
      std::vector<std::string> left;
      for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
      CHECK(left == std::vector<std::string>{"out.glb"});  // no new output, .bin, image, side file or temporary
    }
  }
  // The same with the folder there: all four files, and the report gives the output's size.
  fs::create_directories(dir / "missing");
  REQUIRE(sh(run + " -o out.glb -q --report missing/r.json --preview missing/p.png --depfile missing/o.d", dir) == 0);
  CHECK(fs::file_size(dir / "out.glb") > 1000);
  CHECK(fs::file_size(dir / "missing" / "p.png") > 1000);
  CHECK(readText(dir / "missing" / "o.d").rfind("out.glb:", 0) == 0);
  CHECK(readText(dir / "missing" / "r.json").find("\"bytes\": " + std::to_string(fs::file_size(dir / "out.glb"))) !=
        std::string::npos);
}

TEST_CASE("cli: the progress bar appears only on a terminal and only after a second") {
  const fs::path dir = freshDir("cli-progress");
  std::string log;
  // Not a terminal: no carriage returns, ever (even for slow work).
  REQUIRE(sh(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o out.glb --method paper-scan --threads 1",
             dir, &log) == 0);
  CHECK(log.find('\r') == std::string::npos);
  CHECK(std::count(log.begin(), log.end(), '\n') == 1);
  // A terminal (script(1) gives the CLI a pseudo-terminal): a quick job prints no bar.
  if (sh("command -v script", dir) != 0) return;
  REQUIRE(sh("script -qec " + uvp_test::shellQuote(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(kScene.string()) + " " + uvp_test::shellQuote(kRemesh.string()) + " -o out.glb -q") +
                 " /dev/null",
             dir, &log) == 0);
  CHECK(log.find('[') == std::string::npos);
  // A slow one: a shared real case on one thread (about 3 s; skipped when the cases are absent
  // or this machine is fast enough to finish within 1.5 s).
  const fs::path slow = fs::path(UVP_SHARED_DIR) / "cases" / "mrfixit_vox10000";
  if (!fs::exists(slow / "scene.glb")) return;
  const auto start = std::chrono::steady_clock::now();
  REQUIRE(sh("script -qec " +
                 uvp_test::shellQuote(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote((slow / "scene.glb").string()) + " " + uvp_test::shellQuote((slow / "remesh.glb").string()) +
                   " -o out.glb --threads 1") +
                 " /dev/null",
             dir, &log) == 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  MESSAGE("slow conversion on a terminal: " << seconds << " s");
  if (seconds > 1.5) {
    CHECK(log.find("] ") != std::string::npos);
    CHECK(log.find('%') != std::string::npos);
    CHECK(log.find("\r\033[K") != std::string::npos);  // erased before the summary
    // The summary line comes after the erased bar, on a clean line.
    CHECK(log.find("\033[K", log.rfind('%')) != std::string::npos);
  }
  CHECK(log.find("out.glb") != std::string::npos);
}

TEST_CASE("cli: every option of --help is in the man page") {
  const fs::path dir = freshDir("cli-manpage");
  std::string help;
  REQUIRE(sh(uvp_test::shellQuote(UVP_CLI) + " --help", dir, &help) == 0);
  std::string man = readText(fs::path(UVP_SOURCE_DIR) / "docs" / "gltf-uvpreserve.1");
  REQUIRE(!man.empty());
  // roff writes a minus as "\-".
  std::string plain;
  for (size_t i = 0; i < man.size(); ++i) {
    if (man[i] == '\\' && i + 1 < man.size() && man[i + 1] == '-') continue;
    plain += man[i];
  }
  // Option lines of --help start with two spaces and a dash: "  -o, --output OUT", "  --seams S".
  std::set<std::string> options;
  const std::regex line(R"(^  (-[^ ].*)$)");
  const std::regex word(R"((^|[ ,])(--?[A-Za-z][-A-Za-z]*))");
  std::istringstream in(help);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (!std::regex_match(l, m, line)) continue;
    const std::string head = m[1].str().substr(0, 23);  // the option column
    for (auto it = std::sregex_iterator(head.begin(), head.end(), word); it != std::sregex_iterator(); ++it)
      options.insert((*it)[2].str());
  }
  CHECK(options.size() >= 18);
  for (const std::string& o : options) {
    const std::regex inMan("(^|[^-A-Za-z])" + std::regex_replace(o, std::regex("-"), "\\-") + "([^-A-Za-z]|$)");
    CHECK_MESSAGE(std::regex_search(plain, inMan), "not in docs/gltf-uvpreserve.1: " << o);
  }
  for (const char* code : {".B 0", ".B 1", ".B 2", ".B 3", ".B 4"}) CHECK(man.find(code) != std::string::npos);
}

TEST_CASE("make: examples/assets.mk builds pairs in parallel and incrementally with depfiles") {
  if (sh("command -v make", fs::temp_directory_path()) != 0) return;
  const fs::path dir = freshDir("make-assets");
  for (const char* name : {"alpha", "bravo", "charlie"}) {
    fs::create_directories(dir / "pairs" / name);
    fs::copy_file(kScene, dir / "pairs" / name / "scene.glb");
    fs::copy_file(kRemesh, dir / "pairs" / name / "remesh.glb");
  }
  fs::copy_file(fs::path(UVP_SOURCE_DIR) / "examples" / "assets.mk", dir / "assets.mk");
  const std::string make = "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -f assets.mk UVPRESERVE=" + uvp_test::shellQuote(UVP_CLI) + " ";
  const std::vector<std::string> names{"alpha", "bravo", "charlie"};
  auto mtimes = [&]() {
    std::vector<fs::file_time_type> t;
    for (const auto& n : names) t.push_back(fs::last_write_time(dir / "out" / (n + ".glb")));
    return t;
  };
  auto touch = [&](const fs::path& p) { fs::last_write_time(p, fs::file_time_type::clock::now()); };

  std::string log;
  REQUIRE_MESSAGE(sh(make + "-j3", dir, &log) == 0, log);
  for (const auto& n : names) {
    CHECK(fs::exists(dir / "out" / (n + ".glb")));
    const std::string dep = readText(dir / "out" / (n + ".d"));
    CHECK(dep.rfind("out/" + n + ".glb:", 0) == 0);
    CHECK(dep.find("pairs/" + n + "/scene.glb") != std::string::npos);
    CHECK(dep.find("pairs/" + n + "/remesh.glb") != std::string::npos);
  }
  const auto first = mtimes();

  // Second run: nothing to do.
  CHECK(sh(make + "-q", dir) == 0);
  REQUIRE(sh(make + "-j3", dir, &log) == 0);
  CHECK(mtimes() == first);
  CHECK(log.find("gltf-uvpreserve") == std::string::npos);

  // Touch one input: only that asset rebuilds.
  touch(dir / "pairs" / "bravo" / "remesh.glb");
  CHECK(sh(make + "-q", dir) == 1);
  REQUIRE(sh(make + "-j3", dir, &log) == 0);
  auto second = mtimes();
  CHECK(second[0] == first[0]);
  CHECK(second[1] != first[1]);
  CHECK(second[2] == first[2]);
  CHECK(sh(make + "-q", dir) == 0);

  // Break one input, touch another: the broken target fails, -k builds the other, and the broken
  // one is left with no output at all (neither partial nor stale) and no temporary files.
  std::ofstream(dir / "pairs" / "alpha" / "scene.glb", std::ios::binary | std::ios::trunc) << "garbage, not glTF";
  touch(dir / "pairs" / "charlie" / "scene.glb");
  const int rc = sh(make + "-k", dir, &log);
  CHECK(rc != 0);
  CHECK(log.find("pairs/alpha/scene.glb") != std::string::npos);
  CHECK(!fs::exists(dir / "out" / "alpha.glb"));
  CHECK(fs::last_write_time(dir / "out" / "bravo.glb") == second[1]);
  CHECK(fs::last_write_time(dir / "out" / "charlie.glb") != second[2]);
  for (const auto& e : fs::directory_iterator(dir / "out")) {
    const std::string f = e.path().filename().string();
    CHECK_MESSAGE(f.find("tmp") == std::string::npos, f);
  }
  // Still failing on the next run, and only alpha is attempted.
  CHECK(sh(make + "-q", dir) == 1);
  CHECK(sh(make + "-k", dir, &log) != 0);
  CHECK(log.find("pairs/bravo") == std::string::npos);
  CHECK(log.find("pairs/charlie") == std::string::npos);
}
