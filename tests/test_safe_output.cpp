// Tests of io/safe_output: a target is replaced only when it is absent or a regular file (never
// through a link, never a directory, FIFO or device), temporaries live in the target's directory and
// vanish on failure, on destruction and on a fatal signal, and an output directory admits one run.
#include <catch2/catch.hpp>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/safe_output.h"
#include "tests/cli_support.h"

using namespace sadfor::app;
using namespace sadfor_test;
namespace fs = std::filesystem;

namespace {

/// Files in dir whose name contains ".sadfor-tmp" (the temporaries' marker).
int temporaries_in(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().find(".sadfor-tmp") != std::string::npos;
  return n;
}

}  // namespace

TEST_CASE("safe output: a regular file is replaced atomically, leaving no temporary") {
  Scratch s("safe_regular");
  const std::string target = s.write("out.txt", "old\n");
  write_file_atomically(target, "new\n");
  CHECK(read(target) == "new\n");
  write_file_atomically(s.path("fresh.txt").string(), "x");
  CHECK(read(s.path("fresh.txt")) == "x");
  CHECK(temporaries_in(s.dir()) == 0);
  CHECK(live_temporaries() == 0);
}

TEST_CASE("safe output: a streamed file is written in chunks and appears whole at commit") {
  Scratch s("safe_streamed");
  const std::string target = s.write("rows.csv", "old\n");
  std::string expected;
  {
    StreamedFile f(target);
    // 3 MB of lines: the buffer is flushed to the temporary at least twice before the commit.
    for (int i = 0; i < 200000; ++i) {
      f.out() << "row " << i << ",0123456789\n";
      expected += "row " + std::to_string(i) + ",0123456789\n";
      f.line_done();
    }
    CHECK(read(target) == "old\n");
    f.commit();
  }
  CHECK(read(target) == expected);
  CHECK(temporaries_in(s.path(".")) == 0);
  {
    StreamedFile f(target);
    for (int i = 0; i < 200000; ++i) {
      f.out() << "never committed " << i << "\n";
      f.line_done();
    }
  }
  CHECK(read(target) == expected);
  CHECK(temporaries_in(s.path(".")) == 0);
}

TEST_CASE("safe output: links, directories, FIFOs and devices are refused and left as they are") {
  Scratch s("safe_refused");
  const std::string victim = s.write("victim", "precious\n");
  fs::create_symlink(victim, s.path("link.csv"));
  fs::create_directory(s.path("dir.csv"));
  REQUIRE(::mkfifo(s.path("fifo.csv").c_str(), 0644) == 0);
  std::vector<std::string> targets = {"link.csv", "dir.csv", "fifo.csv"};
  // A character device like /dev/null (needs root, which is how the tool runs in CI).
  if (::mknod(s.path("dev.csv").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) targets.push_back("dev.csv");
  for (const std::string& t : targets) {
    INFO(t);
    CHECK_THROWS_AS(check_output_target(s.path(t).string()), OutputError);
    CHECK_THROWS_AS(write_file_atomically(s.path(t).string(), "overwritten\n"), OutputError);
  }
  CHECK(read(victim) == "precious\n");
  CHECK(fs::is_symlink(s.path("link.csv")));
  CHECK(fs::is_directory(s.path("dir.csv")));
  CHECK(fs::is_fifo(s.path("fifo.csv")));
  if (targets.size() == 4) CHECK(fs::is_character_file(s.path("dev.csv")));
  CHECK(temporaries_in(s.dir()) == 0);
  CHECK_THROWS_AS(check_output_target(s.path("missing/x.csv").string()), OutputError);
}

TEST_CASE("safe output: a staged file that is not committed leaves nothing behind") {
  Scratch s("safe_discard");
  {
    StagedFile f(s.path("a.csv").string());
    f.write("partial");
    CHECK(fs::exists(f.temporary()));
    CHECK(fs::path(f.temporary()).parent_path() == s.dir());
    CHECK(live_temporaries() == 1);
  }
  CHECK(live_temporaries() == 0);
  CHECK(temporaries_in(s.dir()) == 0);
  CHECK_FALSE(fs::exists(s.path("a.csv")));
}

TEST_CASE("safe output: a target that turns into a link before the rename is still refused") {
  Scratch s("safe_race");
  const std::string victim = s.write("victim", "precious\n");
  StagedFile f(s.path("a.csv").string());
  f.write("data");
  fs::create_symlink(victim, s.path("a.csv"));
  CHECK_THROWS_AS(f.commit(), OutputError);
  CHECK(read(victim) == "precious\n");
  CHECK(temporaries_in(s.dir()) == 0);
}

TEST_CASE("safe output: a fatal signal removes the temporaries of files being written") {
  Scratch s("safe_signal");
  for (const int sig : {SIGTERM, SIGINT, SIGHUP}) {
    INFO("signal " << sig);
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
      // Catch2 has its own handlers; the tool starts from the default dispositions.
      for (const int d : {SIGTERM, SIGINT, SIGHUP, SIGQUIT}) std::signal(d, SIG_DFL);
      install_temporary_cleanup();
      StagedFile big(s.path("history.csv").string());
      big.write(std::string(1 << 20, 'x'));
      StagingDirectory plots(s.dir().string());
      std::ofstream(plots.path() + "/x.png") << "half an image";
      ::raise(sig);
      ::_exit(0);  // not reached: the handler re-raises with the default action
    }
    int status = 0;
    REQUIRE(::waitpid(child, &status, 0) == child);
    CHECK(WIFSIGNALED(status));
    if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == sig);
    CHECK(temporaries_in(s.dir()) == 0);
    CHECK_FALSE(fs::exists(s.path("history.csv")));
  }
}

TEST_CASE("safe output: a staging directory publishes a file and is removed") {
  Scratch s("safe_staging");
  std::string dir;
  {
    StagingDirectory st(s.dir().string());
    dir = st.path();
    std::ofstream(st.path() + "/img.png") << "png";
    st.publish("img.png", s.path("fig.png").string());
    fs::create_symlink(s.path("fig.png"), s.path("link.svg"));
    std::ofstream(st.path() + "/img.svg") << "svg";
    CHECK_THROWS_AS(st.publish("img.svg", s.path("link.svg").string()), OutputError);
  }
  CHECK(read(s.path("fig.png")) == "png");
  CHECK_FALSE(fs::exists(dir));
}

TEST_CASE("safe output: an output directory admits one run at a time") {
  Scratch s("safe_lock");
  const std::string dir = s.path("out").string();
  {
    OutputDirectoryLock first(dir);
    CHECK(fs::is_directory(dir));
    CHECK_THROWS_AS(OutputDirectoryLock(dir), OutputError);
  }
  CHECK_NOTHROW(OutputDirectoryLock(dir));
  s.write("file", "x");
  CHECK_THROWS_AS(OutputDirectoryLock(s.path("file").string()), OutputError);
}

TEST_CASE("safe output: outputs go to the directory locked at start, whatever its path names later") {
  Scratch s("safe_bound");
  const std::string out = s.path("o").string();
  fs::create_directories(s.path("victim"));
  s.write("victim/summary.md", "VICTIM\n");
  {
    OutputDirectoryLock lock(out);
    fs::create_directories(s.path("o/sub"));
    fs::rename(s.path("o"), s.path("o.old"));
    fs::create_directory_symlink(s.path("victim"), s.path("o"));
    write_file_atomically(out + "/summary.md", "mine\n");
    StagedFile staged(out + "/samples.csv");
    staged.write("a,b\n");
    staged.commit();
    write_file_atomically(out + "/sub/x.csv", "sub\n");
    StagingDirectory plots(out);
    std::ofstream(plots.path() + "/img.png") << "png";
    plots.publish("img.png", out + "/img.png");
  }
  CHECK(read(s.path("victim/summary.md")) == "VICTIM\n");
  CHECK(std::distance(fs::directory_iterator(s.path("victim")), fs::directory_iterator()) == 1);
  CHECK(read(s.path("o.old/summary.md")) == "mine\n");
  CHECK(read(s.path("o.old/samples.csv")) == "a,b\n");
  CHECK(read(s.path("o.old/sub/x.csv")) == "sub\n");
  CHECK(read(s.path("o.old/img.png")) == "png");
}

TEST_CASE("safe output: a symbolic link as the output directory is refused") {
  Scratch s("safe_bound_link");
  fs::create_directories(s.path("real"));
  fs::create_directory_symlink(s.path("real"), s.path("link"));
  CHECK_THROWS_AS(OutputDirectoryLock(s.path("link").string()), OutputError);
}

TEST_CASE("safe output: a temporary whose writer is gone is removed, a locked one is kept") {
  Scratch s("safe_stale");
  s.write(".sadfor-tmp.h.csv.Ab3dE9", "stale");
  s.write(".sadfor-tmp.other.csv.Ab3dE9", "stale, of another target");
  s.write(".sadfor-tmp.h.csv.notours", "not a temporary's suffix");
  {
    StagedFile live(s.path("h.csv").string());
    const std::string live_name = fs::path(live.temporary()).filename().string();
    CHECK(live_name.rfind(".sadfor-tmp.h.csv.", 0) == 0);
    remove_stale_temporaries(s.dir().string(), {"h.csv"});
    CHECK(fs::exists(s.path(live_name)));
  }
  CHECK_FALSE(fs::exists(s.path(".sadfor-tmp.h.csv.Ab3dE9")));
  CHECK(fs::exists(s.path(".sadfor-tmp.other.csv.Ab3dE9")));
  CHECK(fs::exists(s.path(".sadfor-tmp.h.csv.notours")));
  fs::create_directories(s.path(".sadfor-tmpQw3rTy"));
  s.write(".sadfor-tmpQw3rTy/x.png", "half");
  remove_stale_temporaries(s.dir().string());
  CHECK_FALSE(fs::exists(s.path(".sadfor-tmp.other.csv.Ab3dE9")));
  CHECK_FALSE(fs::exists(s.path(".sadfor-tmpQw3rTy")));
}

TEST_CASE("safe output: the sweep removes sadfor's stale temporary and never a user's file named like one (issue 22 review)") {
  Scratch s("safe_stale_user");
  s.write("notes.tmpAB12cd", "the user's notes");
  s.write("h.csv.tmpAb3dE9", "the user's copy");
  // A writer that is gone: a child process creates a temporary of h.csv and ends without removing it.
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    StagedFile f(s.path("h.csv").string());
    f.write("half");
    ::_exit(0);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE((WIFEXITED(status) && WEXITSTATUS(status) == 0));
  std::vector<std::string> stale;
  for (const auto& e : fs::directory_iterator(s.dir()))
    if (e.path().filename() != "notes.tmpAB12cd" && e.path().filename() != "h.csv.tmpAb3dE9") stale.push_back(e.path().filename().string());
  REQUIRE(stale.size() == 1);
  remove_stale_temporaries(s.dir().string(), {"h.csv"});
  remove_stale_temporaries(s.dir().string());
  CHECK_FALSE(fs::exists(s.path(stale.front())));
  CHECK(read(s.path("notes.tmpAB12cd")) == "the user's notes");
  CHECK(read(s.path("h.csv.tmpAb3dE9")) == "the user's copy");
}

TEST_CASE("safe output: an output that is the input is recognised by device and inode") {
  Scratch s("safe_same");
  const std::string in = s.write("in.json", "{}");
  fs::create_hard_link(in, s.path("hard.json"));
  fs::create_symlink(in, s.path("soft.json"));
  CHECK(is_same_file(in, in));
  CHECK(is_same_file(in, s.path("hard.json").string()));
  CHECK(is_same_file(in, s.path("soft.json").string()));
  CHECK_FALSE(is_same_file(in, s.path("absent.json").string()));
  CHECK_FALSE(is_same_file(in, s.write("other.json", "{}")));
}

TEST_CASE("safe output: once the bound directory's interrupt flag is set, no write, commit or publish goes on") {
  Scratch s("safe_interrupt");
  const std::string out = s.path("o").string();
  std::atomic<bool> flag{false};
  OutputDirectoryLock lock(out);
  bind_output_interrupt(out, &flag);
  CHECK(output_interrupt(out + "/a.txt") == &flag);
  CHECK(output_interrupt(s.path("elsewhere.txt").string()) == nullptr);
  write_file_atomically(out + "/a.txt", "before\n");
  StagedFile staged(out + "/b.txt");
  staged.write("half");
  flag = true;
  CHECK_THROWS_AS(staged.write(" and the rest"), OutputInterrupted);
  CHECK_THROWS_AS(write_file_atomically(out + "/c.txt", "after\n"), OutputInterrupted);
  StagedFile late(out + "/d.txt");
  CHECK_THROWS_AS(late.commit(), OutputInterrupted);
  {
    StagingDirectory staging(out);
    std::ofstream(staging.path() + "/e.txt") << "drawn\n";
    CHECK_THROWS_AS(staging.publish("e.txt", out + "/e.txt"), OutputInterrupted);
  }
  CHECK_THROWS_AS(check_output_interrupt(out + "/f.txt"), OutputInterrupted);
  CHECK(read(s.path("o/a.txt")) == "before\n");
  for (const char* name : {"b.txt", "c.txt", "d.txt", "e.txt"}) CHECK_FALSE(fs::exists(s.path(std::string("o/") + name)));
  CHECK(temporaries_in(s.path("o")) == 0);
  CHECK(live_temporaries() == 0);
  CHECK(committed_outputs(out) == std::vector<std::string>{"a.txt"});
}
