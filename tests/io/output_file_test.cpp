// Output files: atomic replace only for regular files; symlinks written through; devices,
// FIFOs written directly; outputs that are inputs or each other refused.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <thread>

#include "imucal/output_file.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = test::tmp_path(name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

bool only_entries(const fs::path& dir, std::size_t n) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator())) == n;
}

TEST(OutputFile, SymlinkIsWrittenThroughAndStaysALink) {
  const fs::path d = fresh_dir("out_symlink");
  fs::create_directories(d / "real");
  test::write_text((d / "real" / "r.json").string(), "old");
  fs::create_symlink("real/r.json", d / "link.json");
  ASSERT_TRUE(write_file_atomic((d / "link.json").string(), "new"));
  EXPECT_TRUE(fs::is_symlink(d / "link.json"));
  EXPECT_EQ(test::read_text((d / "real" / "r.json").string()), "new");
  EXPECT_TRUE(only_entries(d / "real", 1));  // the temporary went to the target's folder and away
  // A dangling symlink creates its target.
  fs::create_symlink("real/new.json", d / "dangling.json");
  ASSERT_TRUE(write_file_atomic((d / "dangling.json").string(), "x"));
  EXPECT_TRUE(fs::is_symlink(d / "dangling.json"));
  EXPECT_EQ(test::read_text((d / "real" / "new.json").string()), "x");
}

TEST(OutputFile, ExistingFileKeepsItsMode) {
  const fs::path d = fresh_dir("out_mode");
  const std::string f = (d / "r.json").string();
  test::write_text(f, "old");
  ::chmod(f.c_str(), 0600);
  ASSERT_TRUE(write_file_atomic(f, "new"));
  struct stat st {};
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0600u);
}

TEST(OutputFile, FifoIsWrittenNotReplaced) {
  const fs::path d = fresh_dir("out_fifo");
  const std::string f = (d / "pipe").string();
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = test::read_text(f); });
  ASSERT_TRUE(write_file_atomic(f, "{\"a\": 1}\n"));
  reader.join();
  EXPECT_EQ(got, "{\"a\": 1}\n");
  struct stat st {};
  ASSERT_EQ(::lstat(f.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_TRUE(only_entries(d, 1));
}

TEST(OutputFile, FifoWithoutReaderFailsInsteadOfBlocking) {
  const fs::path d = fresh_dir("out_fifo_noreader");
  const std::string f = (d / "pipe").string();
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  auto w = write_file_atomic(f, "x");
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("no process reads this FIFO"), std::string::npos) << w.error().message;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

TEST(OutputFile, CharacterDeviceStaysADevice) {
  if (::geteuid() != 0) GTEST_SKIP() << "mknod needs root";
  const fs::path d = fresh_dir("out_chardev");
  const std::string f = (d / "null").string();
  ASSERT_EQ(::mknod(f.c_str(), S_IFCHR | 0666, makedev(1, 3)), 0) << std::strerror(errno);  // as /dev/null
  ASSERT_TRUE(write_file_atomic(f, std::string(500000, 'x')));
  ASSERT_TRUE(check_writable(f));
  struct stat st {};
  ASSERT_EQ(::lstat(f.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  EXPECT_TRUE(only_entries(d, 1));
}

TEST(OutputFile, DirectoryAndMissingFolderAreClearErrors) {
  const fs::path d = fresh_dir("out_errors");
  auto w = write_file_atomic(d.string(), "x");
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("is a directory"), std::string::npos) << w.error().message;
  auto c = check_writable("/proc/nope/r.json");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("/proc/nope/r.json: cannot write in the folder /proc/nope"), std::string::npos)
      << c.error().message;
  EXPECT_TRUE(check_writable((d / "new.json").string()));
  EXPECT_TRUE(only_entries(d, 0));  // the probe is gone
}

TEST(OutputFile, OutputsThatAreInputsOrEachOtherAreRefused) {
  const fs::path d = fresh_dir("out_distinct");
  const std::string in = (d / "in.csv").string();
  test::write_text(in, "t,ax\n");
  fs::create_symlink("in.csv", d / "alias.csv");
  auto same = check_distinct_outputs({{"input", in}}, {{"--json", (d / "alias.csv").string()}});
  ASSERT_FALSE(same);
  EXPECT_NE(same.error().message.find("--json " + (d / "alias.csv").string() + " is the same file as input " + in),
            std::string::npos) << same.error().message;
  // Two new files by different spellings of one path.
  auto two = check_distinct_outputs({}, {{"--out", (d / "x.tlog").string()}, {"recording", (d / "." / "x.tlog").string()}});
  ASSERT_FALSE(two);
  EXPECT_NE(two.error().message.find("are the same file"), std::string::npos) << two.error().message;
  EXPECT_FALSE(check_distinct_outputs({}, {{"--json", "-"}, {"--report", "-"}}));
  EXPECT_TRUE(check_distinct_outputs({{"input", in}}, {{"--json", "/dev/null"}, {"--report", "/dev/null"}}));
  EXPECT_TRUE(check_distinct_outputs({{"input", in}}, {{"--json", (d / "r.json").string()}, {"--report", (d / "r.html").string()}}));
}

}  // namespace
}  // namespace imucal
