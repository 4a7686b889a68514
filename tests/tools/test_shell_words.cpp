// tools/shell_words.h: the one quoting of words for a POSIX shell (job scripts and job files of
// `swarm experiment --emit`, runs' log lines, `swarm launch --hosts` over ssh). Each hard word
// goes through a real shell, `/bin/sh -c 'printf %s WORD'` (and bash, which runs the Slurm
// script and most GNU parallel job lines), and must come out as it went in; so must the paths
// in the job lines that `swarm experiment --emit parallel` writes (build/bin/swarm).
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli.h"
#include "support/files.h"
#include "support/sweep.h"
#include "shell_words.h"

extern char** environ;

namespace fs = std::filesystem;
using swarm::shell_line;
using swarm::shell_word;
using swarm_test::Result;
using swarm_test::slurp;

namespace {

// What `shell -c SCRIPT` writes to its stdout (SCRIPT passed as one argument, no shell between).
std::string run_shell(const std::string& shell, const std::string& script) {
  int out[2];
  REQUIRE(::pipe(out) == 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  std::vector<std::string> argv = {shell, "-c", script};
  std::vector<char*> cargs;
  for (auto& a : argv) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, shell.c_str(), &actions, nullptr, cargs.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out[1]);
  REQUIRE(rc == 0);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = ::read(out[0], buf, sizeof buf)) > 0;) text.append(buf, n);
  ::close(out[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  CHECK(WIFEXITED(status));
  return text;
}

constexpr std::size_t kSweepRuns = 6;  // swarm_test::small_sweep_text(): 2 grid points x 3

// The shells to try: /bin/sh always; bash (brace expansion, $'...') where it is installed.
std::vector<std::string> shells() {
  std::vector<std::string> s = {"/bin/sh"};
  if (::access("/bin/bash", X_OK) == 0) s.push_back("/bin/bash");
  return s;
}

}  // namespace

TEST_CASE("a quoted word reaches printf through a shell unchanged", "[shell_words]") {
  const std::vector<std::string> words = {"new\nline",
                                          "trailing\n",
                                          "back`tick`",
                                          "`echo no`",
                                          "$HOME",
                                          "$(echo no)",
                                          "${x:-y}",
                                          "it's",
                                          "''",
                                          "'",
                                          "~",
                                          "~/x",
                                          "a~b",
                                          "!bang",
                                          "a!b",
                                          "#comment",
                                          "a#b",
                                          "{a,b}",
                                          "x{1..3}",
                                          "",
                                          " ",
                                          "a b",
                                          "  two  ",
                                          "tab\there",
                                          "\"dq\"",
                                          "back\\slash",
                                          "*",
                                          "?",
                                          "[ab]",
                                          "a;b",
                                          "a&b",
                                          "a|b",
                                          "<in",
                                          ">out",
                                          "(sub)",
                                          "=x",
                                          "-n",
                                          "%s",
                                          "\xc3\xa9t\xc3\xa9"};
  for (const std::string& shell : shells()) {
    for (const std::string& w : words) {
      INFO(shell << ": word [" << w << "] quoted as [" << shell_word(w) << "]");
      CHECK(run_shell(shell, "printf %s " + shell_word(w)) == w);
    }
  }
}

TEST_CASE("words a shell leaves alone stay unquoted, any other is single-quoted", "[shell_words]") {
  CHECK(shell_word("plain/path-1.log") == "plain/path-1.log");
  CHECK(shell_word("--set") == "--set");
  CHECK(shell_word("robots.count=5") == "robots.count=5");
  CHECK(shell_word("user@host:/a,b+c%d") == "user@host:/a,b+c%d");
  CHECK(shell_word("") == "''");
  CHECK(shell_word("it's") == "'it'\\''s'");
  CHECK(shell_word("~") == "'~'");
  CHECK(shell_word("a{b") == "'a{b'");
  CHECK(shell_word("a#b") == "'a#b'");
  CHECK(shell_word("a!b") == "'a!b'");
  CHECK(shell_word("a`b") == "'a`b'");
  CHECK(shell_word("a\nb") == "'a\nb'");
}

TEST_CASE("a quoted line runs as exactly its words", "[shell_words]") {
  const std::vector<std::string> words = {"", "a b", "new\nline", "`x`", "$y", "~", "#", "{a,b}"};
  std::vector<std::string> line = {"printf", "[%s]"};
  std::string expected;
  for (const auto& w : words) {
    line.push_back(w);
    expected += "[" + w + "]";
  }
  for (const std::string& shell : shells()) {
    INFO(shell << ": " << shell_line(line));
    CHECK(run_shell(shell, shell_line(line)) == expected);
  }
}

TEST_CASE("the parallel job lines hand swarm the experiment's paths unchanged, whatever they hold",
          "[shell_words][sweep]") {
  swarm_test::TempDir dir;
  // A back-quote, braces (bash expands {a,b}), ~, ! and # in the experiment's directory, and no
  // blank, `$` or other character that once made the job lines quote a path.
  const fs::path awkward = dir.path / "in`x`{a,b}~!#";
  fs::create_directories(awkward);
  const std::string file = (awkward / "e.yaml").string();
  std::ofstream(file) << swarm_test::small_sweep_text();
  const fs::path out = awkward / "out";
  const Result e = swarm_test::swarm("experiment " + shell_word(file) + " --out " +
                                     shell_word(out.string()) + " --emit parallel");
  INFO(e.output);
  REQUIRE(e.code == 0);
  // Each line, run by sh and by bash with --dry-run added, plans its chunk of this experiment.
  for (const std::string sh : {"sh", "bash"}) {
    std::istringstream lines(slurp(out / "parallel_jobs.txt"));
    std::multiset<std::string> ids;
    for (std::string line; std::getline(lines, line);) {
      const Result r = swarm_test::shell(sh + " -c " + shell_word(line + " --dry-run"));
      INFO(sh << ": " << line << "\n" << r.output);
      REQUIRE(r.code == 0);
      std::istringstream printed(r.output);
      for (std::string l; std::getline(printed, l);) {
        if (l.rfind("c0", 0) == 0) ids.insert(l.substr(0, l.find(' ')));
      }
    }
    CHECK(ids.size() == kSweepRuns);
    CHECK(std::set<std::string>(ids.begin(), ids.end()).size() == kSweepRuns);
  }
}
