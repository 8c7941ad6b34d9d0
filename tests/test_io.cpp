// The one file reader, the one atomic writer and the one progress bar: a file is replaced whole or
// not at all, no temporary is left behind, failures name the file; the bar draws only when
// enabled and shows the fraction and the time left.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <atomic>
#include <set>
#include <vector>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/support/checkpoint.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/progress.hpp"

namespace fs = std::filesystem;
using ntsu::InputError;
using ntsu::OutputError;
using ntsu::field_data::read_text_file;
using ntsu::field_data::write_file_atomically;
using ntsu::field_data::write_files_atomically;
using ntsu::studies::ProgressBar;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("ntsu-test-io-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void put(const fs::path& f, const std::string& text) {
  std::ofstream out(f, std::ios::binary);
  out << text;
}

/// The names in a directory.
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.insert(e.path().filename().string());
  return n;
}

/// The message of the OutputError thrown by f ("" when none is thrown: the test then fails on it).
template <typename F>
std::string output_error_of(F&& f) {
  try {
    f();
  } catch (const OutputError& e) {
    return e.what();
  }
  return "";
}

struct Cleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("ntsu-test-io-" + std::to_string(::getpid())), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const cleanup_env = ::testing::AddGlobalTestEnvironment(new Cleanup);

}  // namespace

// ---- the atomic writer ----------------------------------------------------------------------

TEST(AtomicWriter, ReplacesAFileCompletelyAndLeavesNoTemporaries) {
  const fs::path d = fresh_dir("replace");
  put(d / "a.csv", std::string(10000, 'x') + "\nold tail\n");
  write_files_atomically(d, {{"a.csv", "new\n"}, {"b.json", "{}\n"}});
  EXPECT_EQ(slurp(d / "a.csv"), "new\n");  // shorter than the old one: nothing of it is left
  EXPECT_EQ(slurp(d / "b.json"), "{}\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.csv", "b.json"}));

  // One file, into a directory created on the way; binary content kept byte for byte.
  const std::string bytes("a\0b\r\nc", 6);
  write_file_atomically(d / "sub" / "deeper" / "c.bin", bytes);
  EXPECT_EQ(slurp(d / "sub" / "deeper" / "c.bin"), bytes);
  EXPECT_EQ(names_in(d / "sub" / "deeper"), (std::set<std::string>{"c.bin"}));
  write_file_atomically(d / "sub" / "deeper" / "c.bin", "");
  EXPECT_TRUE(fs::is_regular_file(d / "sub" / "deeper" / "c.bin"));
  EXPECT_EQ(fs::file_size(d / "sub" / "deeper" / "c.bin"), 0u);
}

TEST(AtomicWriter, ADirectoryWhereAFileShouldGoFailsAndLeavesTheOldFilesUntouched) {
  const fs::path d = fresh_dir("dir-in-the-way");
  put(d / "a.txt", "old a\n");
  fs::create_directories(d / "b.txt");
  put(d / "b.txt" / "inside", "keep\n");
  const std::string m =
      output_error_of([&] { write_files_atomically(d, {{"a.txt", "new a\n"}, {"b.txt", "new b\n"}}); });
  EXPECT_NE(m.find((d / "b.txt").string()), std::string::npos) << m;
  // Nothing was renamed: the file written first keeps its old content too.
  EXPECT_EQ(slurp(d / "a.txt"), "old a\n");
  EXPECT_TRUE(fs::is_directory(d / "b.txt"));
  EXPECT_EQ(slurp(d / "b.txt" / "inside"), "keep\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.txt", "b.txt"}));
}

TEST(AtomicWriter, AFileWhereTheDirectoryShouldBeFails) {
  const fs::path d = fresh_dir("file-as-dir");
  put(d / "out", "a file\n");
  const std::string m = output_error_of([&] { write_files_atomically(d / "out", {{"x.txt", "x"}}); });
  EXPECT_NE(m.find((d / "out").string()), std::string::npos) << m;
  EXPECT_EQ(slurp(d / "out"), "a file\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"out"}));
}

TEST(AtomicWriter, AFullDiskLeavesNoPartialFile) {
  // A file-size limit makes write() fail part way (EFBIG) like a full disk does (ENOSPC); it
  // holds for root too.
  const fs::path d = fresh_dir("full");
  put(d / "big.csv", "old content\n");
  rlimit old_limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old_limit;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string m = output_error_of([&] { write_file_atomically(d / "big.csv", std::string(100000, 'y')); });
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(m.find((d / "big.csv").string()), std::string::npos) << m;
  EXPECT_NE(m.find("too large"), std::string::npos) << m;  // strerror(EFBIG): "File too large"
  EXPECT_EQ(slurp(d / "big.csv"), "old content\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"big.csv"}));
}

TEST(AtomicWriter, ClearsTheTemporariesOfAKilledWriterButNotOfALiveOne) {
  // A writer killed between open() and rename() (SIGKILL, a power cut) leaves ".NAME.tmp-PID-N";
  // the next write of NAME removes it when PID no longer runs. The pid of a reaped child is dead.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) ::_exit(0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  const fs::path d = fresh_dir("stale");
  const std::string dead = ".a.csv.tmp-" + std::to_string(child) + "-3";
  const std::string live = ".a.csv.tmp-" + std::to_string(::getppid()) + "-0";  // the parent runs
  const std::string other = ".b.csv.tmp-" + std::to_string(child) + "-0";       // another file's
  put(d / dead, "torn");
  put(d / live, "being written");
  put(d / other, "torn b");
  write_file_atomically(d / "a.csv", "new\n");
  EXPECT_EQ(slurp(d / "a.csv"), "new\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.csv", live, other}));
}

TEST(AtomicWriter, ClearsATemporaryOnceItsWriterHasDied) {
  // The directory is listed at its first write; a temporary whose writer still ran then is kept
  // and cleared by a later write of its file once the writer has died.
  int hold[2];
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(hold[1]);
    char c;
    (void)::read(hold[0], &c, 1);  // runs until the parent closes the pipe
    ::_exit(0);
  }
  ::close(hold[0]);
  const fs::path d = fresh_dir("stale_later");
  const std::string tmp = ".r.json.tmp-" + std::to_string(child) + "-0";
  put(d / tmp, "being written");
  write_file_atomically(d / "r.json", "1\n");
  write_file_atomically(d / "other.json", "x\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"r.json", "other.json", tmp}));
  ::close(hold[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  write_file_atomically(d / "other.json", "y\n");  // another file's write leaves it
  EXPECT_EQ(names_in(d), (std::set<std::string>{"r.json", "other.json", tmp}));
  write_file_atomically(d / "r.json", "2\n");
  EXPECT_EQ(slurp(d / "r.json"), "2\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"r.json", "other.json"}));
}

// ---- the reader -----------------------------------------------------------------------------

TEST(ReadTextFile, ReadsEveryByteAndNamesTheFileOnFailure) {
  const fs::path d = fresh_dir("read");
  const std::string bytes = std::string("x,y\r\n1,2\n", 9) + std::string(1, '\0') + std::string(200000, 'z');
  put(d / "f.csv", bytes);
  EXPECT_EQ(read_text_file(d / "f.csv"), bytes);

  const fs::path missing = d / "missing.toml";
  try {
    (void)read_text_file(missing, "card file");
    ADD_FAILURE() << "a missing file was read";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(missing.string() + ": cannot open card file for reading"), std::string::npos) << m;
  }
  try {
    (void)read_text_file(d, "card file");
    ADD_FAILURE() << "a directory was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(d.string() + ": is a directory, not a card file"), std::string::npos)
        << e.what();
  }
}

// ---- the progress bar -----------------------------------------------------------------------

TEST(ProgressBar, DisabledWritesNothing) {
  std::ostringstream out;
  {
    ProgressBar bar("ntsu doe", false, out);
    EXPECT_FALSE(bar.enabled());
    bar.update(0.5, "half");
    bar.update(1.0, "done");
    bar.finish();
  }
  EXPECT_EQ(out.str(), "");
}

TEST(ProgressBar, RendersFractionAndTimeLeftThrottledAndFinishes) {
  using Clock = ProgressBar::Clock;
  Clock::time_point now{};  // the bar's clock, moved by hand
  std::ostringstream out;
  ProgressBar bar("ntsu cone", true, out, [&] { return now; });
  ASSERT_TRUE(bar.enabled());

  now += std::chrono::seconds(10);
  bar.update(0.25, "settling 0.10 s");  // 10 s for a quarter: 30 s left
  const std::string first = out.str();
  EXPECT_EQ(first.front(), '\r');
  EXPECT_NE(first.find("ntsu cone [=======>"), std::string::npos) << first;
  EXPECT_NE(first.find("]  25%  settling 0.10 s  0m30s left"), std::string::npos) << first;

  now += std::chrono::milliseconds(50);
  bar.update(0.5, "too soon");  // within 0.1 s of the last redraw: not drawn
  EXPECT_EQ(out.str(), first);

  now = Clock::time_point{} + std::chrono::seconds(65);
  bar.update(0.5, "cone at 12.0 mm");  // 65 s for half: 1m05s left
  const std::string second = out.str().substr(first.size());
  EXPECT_NE(second.find("[===============>              ]  50%  cone at 12.0 mm  1m05s left"), std::string::npos)
      << second;

  now += std::chrono::seconds(1);
  bar.update(0.75, "late");  // drawn: a second after the last redraw
  now += std::chrono::milliseconds(10);
  bar.update(0.8, "last state");  // throttled, but finish() draws it
  bar.finish();
  const std::string rest = out.str().substr(first.size() + second.size());
  EXPECT_NE(rest.find(" 75%  late"), std::string::npos) << rest;
  EXPECT_NE(rest.find(" 80%  last state"), std::string::npos) << rest;
  EXPECT_EQ(rest.find("left", rest.find("last state")), std::string::npos) << "no time left once finished: " << rest;
  EXPECT_EQ(rest.back(), '\n');
  const std::size_t size = out.str().size();
  bar.update(0.9, "after the end");
  bar.finish();
  EXPECT_EQ(out.str().size(), size);
}

TEST(ProgressBar, RenderClampsTheFractionAndShowsHoursForLongWork) {
  EXPECT_EQ(ProgressBar::render("", 1.7, "", 10.0, false), "[==============================] 100%");
  EXPECT_EQ(ProgressBar::render("", -0.5, "", 10.0, false), "[>                             ]   0%");
  EXPECT_NE(ProgressBar::render("x", 0.1, "d", 3600.0, false).find("9h00m left"), std::string::npos);
  // Nothing about the time left before 1 % is done.
  EXPECT_EQ(ProgressBar::render("x", 0.005, "d", 3600.0, false).find("left"), std::string::npos);
}

// ---- the job pool ----------------------------------------------------------------------------

TEST(JobPool, ResultsGoByIndexWhateverTheJobCount) {
  auto square_all = [](int jobs) {
    std::vector<long> out(1000);
    ntsu::studies::parallel_for(out.size(), jobs, [&](std::size_t i) { out[i] = static_cast<long>(i * i); });
    return out;
  };
  const auto serial = square_all(1);
  EXPECT_EQ(square_all(2), serial);
  EXPECT_EQ(square_all(0), serial);
  EXPECT_EQ(serial[999], 999L * 999L);
}

TEST(JobPool, AWorkersExceptionReachesTheCallerInsteadOfTerminating) {
  std::atomic<int> ran{0};
  try {
    ntsu::studies::parallel_for(200, 2, [&](std::size_t i) {
      ++ran;
      if (i == 37) throw ntsu::InputError("job 37 failed");
    });
    FAIL() << "the exception was swallowed";
  } catch (const ntsu::InputError& e) {
    EXPECT_STREQ(e.what(), "job 37 failed");
  }
  EXPECT_GE(ran.load(), 1);
  EXPECT_EQ(ntsu::studies::resolve_jobs(3), 3);
  EXPECT_GE(ntsu::studies::resolve_jobs(0), 1);
}

TEST(AtomicWriter, AStreamedFileIsRenamedWithTheOthersAndAnAbandonedOneLeavesNothing) {
  using ntsu::field_data::Durability;
  using ntsu::field_data::StreamedFile;
  const fs::path d = fresh_dir("streamed");
  put(d / "a.csv", "old a\n");
  {
    StreamedFile f(d, "a.csv");
    f.append("new ");
    f.append("a\n");
    EXPECT_EQ(slurp(d / "a.csv"), "old a\n");  // the old file until the commit
    write_files_atomically(d, {{"b.txt", "b\n"}}, Durability::power_loss, {&f});
  }
  EXPECT_EQ(slurp(d / "a.csv"), "new a\n");
  EXPECT_EQ(slurp(d / "b.txt"), "b\n");
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.csv", "b.txt"}));

  {  // abandoned (its run failed): the temporary and the directories it made go
    StreamedFile g(d / "x" / "y", "t.csv");
    g.append("partial");
    EXPECT_TRUE(fs::is_directory(d / "x" / "y"));
  }
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.csv", "b.txt"}));

  fs::create_directory(d / "c.csv");  // a directory where the streamed file should go
  {
    StreamedFile h(d, "c.csv");
    h.append("c\n");
    const std::string m = output_error_of(
        [&] { write_files_atomically(d, {{"e.txt", "e\n"}}, Durability::process_death, {&h}); });
    EXPECT_NE(m.find((d / "c.csv").string()), std::string::npos) << m;
  }
  EXPECT_EQ(names_in(d), (std::set<std::string>{"a.csv", "b.txt", "c.csv"}));
  EXPECT_TRUE(fs::is_directory(d / "c.csv"));
}

TEST(JobPool, ABackgroundTaskRunsBesideTheCallerAndWaitRethrowsItsException) {
  std::atomic<int> done{0};
  {
    ntsu::studies::BackgroundTask t([&] { done = 1; });
    t.wait();
    EXPECT_EQ(done.load(), 1);
  }
  ntsu::studies::BackgroundTask failing([] { throw std::runtime_error("background failure"); });
  try {
    failing.wait();
    ADD_FAILURE() << "wait() did not rethrow";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "background failure");
  }
  {  // destroyed without wait(): it waits and keeps the exception to itself, never terminates
    ntsu::studies::BackgroundTask unwaited([] { throw std::runtime_error("nobody asks"); });
  }
}

TEST(Checkpoint, AKillBetweenTheTwoRenamesResumesFromTheEarlierStateAndADamagedOneIsRefused) {
  // save_checkpoint renames the record first, then the state: a process killed between the two
  // leaves the new record beside the previous state. That pair is the earlier checkpoint, whole,
  // and must resume; a state matching neither checksum must not.
  const fs::path dir = fs::temp_directory_path() / ("ntsu-checkpoint-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const ntsu::studies::CheckpointFiles f{dir / "checkpoint.bin", dir / "checkpoint.json"};
  const nlohmann::json inputs = {{"seed", 3}};
  ntsu::studies::save_checkpoint(f, inputs, "state one");
  EXPECT_EQ(ntsu::studies::load_checkpoint(f, inputs), "state one");
  ntsu::studies::save_checkpoint(f, inputs, "state two");
  EXPECT_EQ(ntsu::studies::load_checkpoint(f, inputs), "state two");
  // the interleaving of a kill: the new record, the old state
  { std::ofstream(f.state, std::ios::binary | std::ios::trunc) << "state one"; }
  EXPECT_EQ(ntsu::studies::load_checkpoint(f, inputs), "state one");
  // a third save from there records the state on disk as its previous one
  ntsu::studies::save_checkpoint(f, inputs, "state three");
  { std::ofstream(f.state, std::ios::binary | std::ios::trunc) << "state one"; }
  EXPECT_EQ(ntsu::studies::load_checkpoint(f, inputs), "state one");
  // a state older than that, or damaged, is refused naming the file
  { std::ofstream(f.state, std::ios::binary | std::ios::trunc) << "state two"; }
  try {
    (void)ntsu::studies::load_checkpoint(f, inputs);
    ADD_FAILURE() << "a state matching neither checksum was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("damaged"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(f.state.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)ntsu::studies::load_checkpoint(f, {{"seed", 4}}), InputError);  // other inputs
  fs::remove_all(dir);
}
